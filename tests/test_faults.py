"""Issue 18: faults at random points of a run and of a sweep, and the invariants that must hold after each.

* nothing of the user's is lost (a file beside the run, an earlier run's directory);
* what a run leaves is complete or absent: a ``result.json`` that loads, with the artifacts it names,
  or no ``result.json``, ``history.csv``, ``calibration.yaml``, ``inputs.json`` or temporary file at all;
* the exit code says what happened (0 done, 1 a sweep's job failed, 5 the directory could not be
  written, 130 interrupted), in one line without a traceback;
* the same command afterwards finishes the run (resume).

Faults: a full disk (ENOSPC) and a permission taken away (EACCES) at the Nth write into the working
directory, *simulated* by ``tests/fault_inject/sitecustomize.py`` (a real tiny tmpfs needs root, and
permissions do not hold for root); ``kill -9`` and Ctrl-C (SIGINT) are real, at seeded random times.
The points are sampled with a fixed seed, a few per test, to keep the suite fast.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from metaopt.record import RESULT_FILE, RunRecord

TESTS = Path(__file__).parent
REPO = TESTS.parent
INJECT = TESTS / "fault_inject"
FAULT_PLUGIN = TESTS / "fault_plugin"
RNG = random.Random(18)
SINGLE = ("problem=imu_accel_tri9", "optimizer=lm", "budget=300", "progress=false", "hydra.run.dir=run")
SWEEP = ("-m", "problem=sphere", "budget=200", "seed=0,1", "~hydra/callbacks", "hydra/launcher=basic",
         "hydra.sweep.dir=sweep", "progress=false")  # fmt: skip
LEFT_BY_A_RUN = ("history.csv", "calibration.yaml", "inputs.json", "allan.png")

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals and fork")


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "METAOPT_INJECT")}
    paths = [str(INJECT), str(FAULT_PLUGIN), str(REPO), env.get("PYTHONPATH", "")]
    return {**env, "PYTHONPATH": os.pathsep.join(p for p in paths if p), **extra}


def _metaopt(args: tuple[str, ...], cwd: Path, **extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "metaopt", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        env=_env(**extra),
    )


def _user_files(work: Path) -> dict[str, bytes]:
    return {str(p.relative_to(work)): p.read_bytes() for p in sorted((work / "mine").rglob("*")) if p.is_file()}


def _work(tmp_path: Path) -> Path:
    work = tmp_path / "work"
    (work / "mine").mkdir(parents=True)
    (work / "mine" / "notes.txt").write_text("the user's own file\n")
    return work


def _complete_or_absent(job: Path) -> bool:
    """Check one job directory; True when it holds a complete result."""
    assert not list(job.glob(".*.tmp")) if job.is_dir() else True, sorted(job.iterdir())
    if (job / RESULT_FILE).is_file():
        record = RunRecord.load(job / RESULT_FILE)  # never half-written
        for name in record.artifacts:
            assert (job / name).is_file(), name
        return record.complete
    if job.is_dir():
        left = [n for n in LEFT_BY_A_RUN if (job / n).exists()]
        assert not left, f"{job}: {left} left without a result.json"
    return False


def _one_line(p: subprocess.CompletedProcess) -> str:
    err = p.stderr.strip()
    assert "Traceback" not in err, err
    return err.splitlines()[-1] if err else ""


@pytest.mark.parametrize("fault", ["ENOSPC", "EACCES"])
def test_a_write_that_fails_at_any_point_of_a_run_leaves_it_complete_or_absent(tmp_path, fault):
    work = _work(tmp_path)
    user = _user_files(work)
    for n in sorted(RNG.sample(range(1, 16), 3)):
        p = _metaopt(SINGLE, work, METAOPT_INJECT=f"{fault}:{n}", METAOPT_INJECT_UNDER=str(work))
        line = _one_line(p)
        assert p.returncode in (0, 5), (n, p.returncode, p.stderr)
        if p.returncode == 5:
            assert len(p.stderr.strip().splitlines()) == 1 and line.startswith("error: cannot write"), line
            assert not _complete_or_absent(work / "run"), n
        else:
            assert _complete_or_absent(work / "run"), n
        assert _user_files(work) == user
        done = _metaopt(SINGLE, work)  # the disk has room again: the same command finishes the run
        assert done.returncode == 0, done.stderr
        assert _complete_or_absent(work / "run")
        shutil.rmtree(work / "run")  # the next point starts afresh


def test_a_write_that_fails_at_any_point_of_a_sweep_leaves_each_job_complete_or_absent(tmp_path):
    work = _work(tmp_path)
    user = _user_files(work)
    for n in sorted(RNG.sample(range(1, 30), 3)):
        p = _metaopt(SWEEP, work, METAOPT_INJECT=f"ENOSPC:{n}", METAOPT_INJECT_UNDER=str(work))
        _one_line(p)
        assert p.returncode in (0, 1, 5), (n, p.returncode, p.stderr)
        jobs = [d for d in (work / "sweep").iterdir() if d.is_dir()] if (work / "sweep").is_dir() else []
        complete = [_complete_or_absent(j) for j in jobs]
        if p.returncode == 0:
            assert len(jobs) == 2 and all(complete), n
        assert _user_files(work) == user
        done = _metaopt(SWEEP, work)
        assert done.returncode == 0, done.stderr
        assert all(_complete_or_absent(j) for j in (work / "sweep").iterdir() if j.is_dir())


def _descendants(pid: int) -> set[int]:
    out = subprocess.run(["ps", "-eo", "pid=,ppid="], capture_output=True, text=True).stdout.split()
    children: dict[int, list[int]] = {}
    for a, b in zip(out[::2], out[1::2], strict=True):
        children.setdefault(int(b), []).append(int(a))
    found, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            found.add(c)
            todo.append(c)
    return found


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        stat = Path(f"/proc/{pid}/stat")
        if stat.is_file() and stat.read_text().split(") ")[-1].startswith("Z"):
            continue  # a zombie: dead, waiting to be reaped
        alive.add(pid)
    return alive


@pytest.mark.parametrize("launcher", ["basic", "joblib"])
def test_kill_9_of_a_sweep_leaves_no_process_and_complete_or_absent_jobs(tmp_path, launcher):
    work = _work(tmp_path)
    hold = work / "hold"
    hold.write_text("")
    args = ("-m", "problem=fault_hold", "budget=30", "seed=0,1", "~hydra/callbacks", f"hydra/launcher={launcher}",
            "hydra.sweep.dir=sweep", "progress=false")  # fmt: skip
    args = (*args, "hydra.launcher.n_jobs=2") if launcher == "joblib" else args
    proc = subprocess.Popen(
        [sys.executable, "-m", "metaopt", *args], cwd=work, env=_env(METAOPT_FAULT_HOLD=str(hold)),
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not list((work / "sweep").glob("*/.hydra")):
        time.sleep(0.2)
    time.sleep(RNG.uniform(0.5, 2.0))
    family = _descendants(proc.pid)
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 15
    while _alive(family) and time.monotonic() < deadline:
        time.sleep(0.3)
    assert not _alive(family), f"still running after kill -9 of the sweep: {_alive(family)}"
    hold.unlink()
    for job in (work / "sweep").iterdir():
        if job.is_dir():
            _complete_or_absent(job)
    done = _metaopt(args, work)
    assert done.returncode == 0, done.stderr
    assert all(_complete_or_absent(j) for j in (work / "sweep").iterdir() if j.is_dir())


@pytest.mark.parametrize("sweep", [False, True])
def test_ctrl_c_is_one_line_exit_130_and_leaves_nothing_half_written(tmp_path, sweep):
    work = _work(tmp_path)
    user = _user_files(work)
    hold = work / "hold"
    hold.write_text("")
    args = ("problem=fault_hold", "budget=30", "progress=false")
    if sweep:
        args = ("-m", *args, "seed=0,1", "~hydra/callbacks", "hydra/launcher=basic", "hydra.sweep.dir=sweep")
    else:
        args = (*args, "hydra.run.dir=run")
    proc = subprocess.Popen(
        [sys.executable, "-m", "metaopt", *args], cwd=work, env=_env(METAOPT_FAULT_HOLD=str(hold)),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not list(work.glob("*/.hydra" if not sweep else "sweep/*/.hydra")):
        time.sleep(0.2)
    time.sleep(RNG.uniform(0.3, 1.0))
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole foreground group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("interrupted (Ctrl-C)"), err
    assert len([ln for ln in err.strip().splitlines() if ln.strip()]) <= 2, err  # Hydra may log the job's start
    assert _user_files(work) == user
    jobs = [work / "run"] if not sweep else [d for d in (work / "sweep").iterdir() if d.is_dir()]
    for job in jobs:
        assert not _complete_or_absent(job)
    hold.unlink()
    done = _metaopt(args, work)
    assert done.returncode == 0, done.stderr


def test_two_identical_sweeps_on_one_directory_do_not_both_run(tmp_path):
    work = _work(tmp_path)
    hold = work / "hold"
    hold.write_text("")
    args = ("-m", "problem=fault_hold", "budget=30", "seed=0,1", "~hydra/callbacks", "hydra/launcher=basic",
            "hydra.sweep.dir=sweep", "progress=false")  # fmt: skip
    first = subprocess.Popen(
        [sys.executable, "-m", "metaopt", *args], cwd=work, env=_env(METAOPT_FAULT_HOLD=str(hold)),
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (work / "sweep" / "multirun.yaml").is_file():
        time.sleep(0.2)
    second = _metaopt(args, work)
    assert second.returncode == 2, second.stderr
    assert "another metaopt process" in _one_line(second) and len(second.stderr.strip().splitlines()) == 1
    hold.unlink()
    _, err = first.communicate(timeout=120)
    assert first.returncode == 0, err


# A Ctrl-C that a library's cleanup turns into another error, as omegaconf's does when the interrupt lands
# inside it ("'NoneType' object has no attribute '_invalidate_flags_cache'", seen once in CI): a resolver
# that raises KeyboardInterrupt and then fails in its ``finally``, inside the job only (Hydra's config set).
MANGLED_CTRL_C = """
import sys
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

def mangled_ctrl_c(*_):
    if not HydraConfig.initialized():
        return 100
    try:
        raise KeyboardInterrupt
    finally:
        None._invalidate_flags_cache()

OmegaConf.register_new_resolver("mangled_ctrl_c", mangled_ctrl_c)
from metaopt.cli.run import main
main(sys.argv[1:])
"""


@pytest.mark.parametrize("tune", [False, True])
def test_a_ctrl_c_that_a_library_turned_into_another_error_still_ends_the_sweep_in_one_line(tmp_path, tune):
    work = _work(tmp_path)
    (work / "mangled.py").write_text(MANGLED_CTRL_C)
    common = ("budget=${mangled_ctrl_c:}", "hydra/launcher=basic", "hydra.sweep.dir=sweep", "~hydra/callbacks")
    if tune:
        args = ("-m", "experiment=tune_hod", "tune.problems=[sphere]", "tune.params={dim:2}", "job_timeout=null",
                "hydra.sweeper.n_trials=2", "hydra.sweeper.n_jobs=1", *common)  # fmt: skip
    else:
        args = ("-m", "problem=sphere", "optimizer=pso", "seed=0,1", "progress=false", *common)
    p = subprocess.run(
        [sys.executable, "mangled.py", *args], cwd=work, capture_output=True, text=True, timeout=300, env=_env()
    )
    assert p.returncode == 130, p.stderr  # before: each job recorded as failed, the sweep went on, exit 1
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("interrupted (Ctrl-C)"), p.stderr
    if tune:
        assert "0 of 2 trials of study tune_hod are saved" in lines[0]
    assert not list((work / "sweep").glob(f"*/{RESULT_FILE}"))  # no job ran, none recorded as failed
