"""Progress lines: no phase of a sweep (composing its jobs, running them, building its report) is silent."""

from __future__ import annotations

import io
import os
import re
import time
from pathlib import Path

import pytest

from conftest import REPO, run_cli
from metaopt.progress import EVERY_ENV, Progress, duration, watch_files


def test_progress_lines_count_steps_and_extrapolate() -> None:
    out = io.StringIO()
    p = Progress("composing jobs", 3, every=0.0, stream=out)
    for _ in range(3):
        p.step()
    p.close()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("composing jobs: 1/3 [0:00 elapsed, ~0:00 left]"), lines
    assert lines[-1] == "composing jobs: 3/3 [0:00 elapsed]", lines  # the last has no estimate
    assert duration(5) == "0:05" and duration(125) == "2:05" and duration(3725) == "1:02:05"


def test_a_fast_phase_prints_nothing() -> None:
    out = io.StringIO()
    p = Progress("report: figures", 5, every=60.0, stream=out)
    for _ in range(5):
        p.step()
    p.close()
    assert out.getvalue() == ""


def test_watch_files_counts_files_written_during_the_watch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(EVERY_ENV, "0")
    files = [tmp_path / f"{i}" / "result.json" for i in range(3)]
    for f in files:
        f.parent.mkdir()
    files[0].write_text("{}")  # there before (a job done earlier): counts once rewritten (touched)
    with watch_files("jobs done", files, poll_s=0.05) as progress:
        files[1].write_text("{}")
        time.sleep(0.3)
        assert progress.k == 1
        os.utime(files[0], ns=(time.time_ns() + 10**9,) * 2)
        files[2].write_text("{}")
    assert progress.k == 3 and progress.line().startswith("jobs done: 3/3")


@pytest.mark.slow
def test_a_sweep_and_its_report_print_k_of_n(tmp_path: Path) -> None:
    env = {**os.environ, EVERY_ENV: "0", "PYTHONPATH": str(REPO)}
    p = run_cli(
        "-m",
        "problem=sphere",
        "optimizer=random_search,pso",
        "budget=60",
        "problem.dim=2",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
        "hydra.launcher.n_jobs=1",
        cwd=tmp_path,
        env=env,
    )
    assert p.returncode == 0, p.stderr
    err = p.stderr
    assert "composing jobs: 1/2 [" in err and "composing jobs: 2/2 [" in err, err
    assert "jobs done: 2/2 [" in err, err
    figures = re.findall(r"report: figures: (\d+)/(\d+) \[", err)
    assert figures and figures[-1][0] == figures[-1][1] and int(figures[-1][1]) >= 4, err  # the count is exact
    assert [int(k) for k, _ in figures] == list(range(1, len(figures) + 1)), err


def test_watch_files_below_a_root_when_the_job_dirs_are_unknown(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(EVERY_ENV, "0")
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "result.json").write_text("{}")  # from before: not counted until touched
    with watch_files("jobs done", (tmp_path, "result.json", 2), poll_s=0.05) as progress:
        (tmp_path / "a" / "b").mkdir(parents=True)
        (tmp_path / "a" / "b" / "result.json").write_text("{}")
        time.sleep(0.3)
        assert progress.k == 1
    assert progress.line().startswith("jobs done: 1/2")
