"""Shared test helpers."""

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


@pytest.fixture
def xsens():
    d = xsens_dir()
    if not (d / "xsens_acc.mat").is_file():
        pytest.skip(f"shared Xsens recording not found at {d} (set METAOPT_XSENS_DIR)")
    return d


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
