"""Shared test helpers."""

import contextlib
import io
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def xsens_dir() -> Path:
    """The shared Xsens recording: $METAOPT_XSENS_DIR, else ../shared/data/xsens beside the repo."""
    return Path(os.environ.get("METAOPT_XSENS_DIR", REPO.parent / "shared" / "data" / "xsens"))


def run_cli(
    *args: str, cwd: Path, python: str = sys.executable, timeout: float = 300, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """``python -m metaopt ARGS`` in ``cwd`` with output captured (stderr is not a terminal)."""
    env = {k: v for k, v in (os.environ if env is None else env).items() if k != "HYDRA_FULL_ERROR"}
    return subprocess.run(
        [python, "-m", "metaopt", *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )


def run_cli_in_process(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """What :func:`run_cli` returns, from ``metaopt.cli.main(ARGS)`` called in this process (the function
    ``python -m metaopt`` calls): no interpreter start, for tests whose subject is what the command line
    checks, not the process itself. The working directory, ``sys.argv``, the environment and the root
    logger's handlers are restored after it."""
    from metaopt.cli import main

    out, err = io.StringIO(), io.StringIO()
    saved = (os.getcwd(), sys.argv[:], dict(os.environ), logging.getLogger().handlers[:])
    code = 0
    try:
        os.chdir(cwd)
        sys.argv = ["metaopt", *args]
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main(list(args))
            except SystemExit as exc:  # as python -m metaopt turns it into the exit code
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                if isinstance(exc.code, str):
                    print(exc.code, file=sys.stderr)
    finally:
        os.chdir(saved[0])
        sys.argv = saved[1]
        os.environ.clear()
        os.environ.update(saved[2])
        logging.getLogger().handlers[:] = saved[3]
    return subprocess.CompletedProcess(["metaopt", *args], code, out.getvalue(), err.getvalue())


# The main command and HOD alone on the accelerometer, each run once for the tests that read what it printed
# and wrote (test_imu_polish.py, test_imu_verdict.py, test_readme.py); a test must not write into them.
MAIN_COMMAND = ("problem=imu_accel", "optimizer=hod")
HOD_ALONE = (*MAIN_COMMAND, "polish=null")


@pytest.fixture(scope="session")
def main_command_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    """``python -m metaopt problem=imu_accel optimizer=hod hydra.run.dir=run``: its run directory and process."""
    cwd = tmp_path_factory.mktemp("main_command")
    return cwd / "run", run_cli(*MAIN_COMMAND, "hydra.run.dir=run", cwd=cwd)


@pytest.fixture(scope="session")
def hod_alone_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    """The same with ``polish=null`` (the paper's HOD alone)."""
    cwd = tmp_path_factory.mktemp("hod_alone")
    return cwd / "run", run_cli(*HOD_ALONE, "hydra.run.dir=run", cwd=cwd)


@pytest.fixture
def xsens():
    d = xsens_dir()
    if not (d / "xsens_acc.mat").is_file():
        pytest.skip(f"shared Xsens recording not found at {d} (set METAOPT_XSENS_DIR)")
    return d


# -- emulated CPUs (tests/test_cpu_independence*.py) -------------------------------------------
_AVX = "AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR AVX2 FMA3 F16C AVX"
EMULATED_CPUS: dict[str, dict[str, str]] = {
    "this CPU": {},
    "OpenBLAS Prescott kernels (no FMA, SSE3)": {"OPENBLAS_CORETYPE": "Prescott"},
    "OpenBLAS Sandybridge kernels (AVX, no FMA)": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "numpy SSE3 loops, libm without FMA": {
        "NPY_DISABLE_CPU_FEATURES": _AVX,
        "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX",
    },
}
"""Environment switches that make this machine take another CPU's code paths (they act when the libraries load)."""


def probe_under_cpus(settings: dict[str, dict[str, str]], probe: str, *args: str) -> dict[str, dict[str, str]]:
    """Run the Python ``probe`` (it prints one JSON line) once per setting, side by side; its output per setting."""
    import json
    import platform

    if platform.machine().lower() not in ("x86_64", "amd64"):
        pytest.skip("the CPU switches emulated here (OpenBLAS core types, AVX, FMA) are x86-64's")
    procs = {}
    for label, extra in settings.items():
        env = {**os.environ, **extra, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
        procs[label] = subprocess.Popen(
            [sys.executable, "-c", probe, *args],
            env=env,
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
    out = {}
    for label, proc in procs.items():
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"{label}: {stderr[-2000:]}"
        out[label] = json.loads(stdout.strip().splitlines()[-1])
    return out


@pytest.fixture
def loader():
    """Hydra's config loader for metaopt's configs, and metaopt's sweeper's reusing loader around it."""
    from hydra.core.global_hydra import GlobalHydra

    from hydra_plugins.metaopt_sweeper._sweeper import ReusingConfigLoader
    from metaopt.cli.generated import register_generated_configs
    from metaopt.cli.hydra_door import create_app
    from metaopt.configs import config_dir

    register_generated_configs()
    GlobalHydra.instance().clear()
    hydra = create_app(str(config_dir()), None, None)
    try:
        inner = hydra.config_loader
        yield inner, ReusingConfigLoader(inner)  # type: ignore[arg-type]
    finally:
        GlobalHydra.instance().clear()


def pytest_terminal_summary(terminalreporter):
    """One line for the bad-input catalogue of tests/test_bad_inputs.py, when it ran."""
    name = "test_bad_inputs.py::test_catalogue"
    outcome = {}
    for key in ("passed", "failed", "error", "skipped"):
        for r in terminalreporter.stats.get(key, []):
            if name in getattr(r, "nodeid", "") and (r.when == "call" or r.outcome != "passed"):
                outcome[r.nodeid] = key if outcome.get(r.nodeid) in (None, "passed") else outcome[r.nodeid]
    if outcome:
        bad = sum(v != "passed" for v in outcome.values())
        verdict = "all handled" if not bad else f"{bad} not handled"
        terminalreporter.write_line(f"bad-input catalogue: {len(outcome)} cases, {verdict}")
