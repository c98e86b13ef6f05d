"""A sweep's outcome (metaopt/outcome.py), an artifact hook that fails, and the one validation of a record.

The sweeps run as a user runs them (``python -m metaopt -m ...`` in a subprocess, :func:`conftest.run_cli`);
a job fails by bad input (``problem.dim=0``), an artifact hook by the fault plugin (``tests/fault_plugin``).
"""

import json
import os
import time

import pytest

from conftest import REPO, run_cli
from metaopt.analysis import load_results
from metaopt.errors import MetaoptError
from metaopt.job import run_job
from metaopt.outcome import SweepOutcome, sweep_outcome
from metaopt.record import RunRecord
from metaopt.report import main as report_main

FAULT_PLUGIN = REPO / "tests" / "fault_plugin"
FAILED_LINE = "1 of {} jobs failed (their result.json holds the message)"
REPORT_OFF = ("~hydra/callbacks",)


def _sweep(tmp_path, *overrides, report=False):
    sweep = tmp_path / "sweep"
    args = ["-m", *overrides, "budget=100", f"hydra.sweep.dir={sweep}", *(() if report else REPORT_OFF)]
    return sweep, run_cli(*args, cwd=tmp_path)


def _last_line(p):
    lines = p.stderr.strip().splitlines()
    return lines[-1] if lines else ""


@pytest.mark.parametrize("report", [False, True], ids=["report-off", "report-on"])
def test_a_sweep_with_a_failed_job_exits_1_and_one_without_exits_0_report_on_or_off(tmp_path, report):
    sweep, p = _sweep(tmp_path, "problem=sphere", "problem.dim=0,2", report=report)
    assert p.returncode == 1, p.stderr
    assert _last_line(p).startswith(FAILED_LINE.format(2))
    assert (sweep / "report").is_dir() is report  # the callback ran (or not); the outcome is the same
    # a record under the sweep directory that is no job of this sweep, written "now": not counted
    stale = sweep / "stale"
    stale.mkdir()
    (stale / "result.json").write_text(next(sweep.glob("*dim=0*/result.json")).read_text())
    future = time.time() + 3600
    os.utime(stale / "result.json", (future, future))
    _, p = _sweep(tmp_path, "problem=sphere", "problem.dim=2,3", report=report)
    assert p.returncode == 0, p.stderr
    assert "jobs failed" not in p.stderr


def test_a_resumed_sweep_counts_the_jobs_it_skipped_as_done(tmp_path):
    overrides = ("problem=sphere", "problem.dim=0,2", "seed=0,1")
    _, first = _sweep(tmp_path, *overrides)
    assert first.returncode == 1 and _last_line(first).startswith("2 of 4 jobs failed"), first.stderr
    _, again = _sweep(tmp_path, *overrides)  # the failed jobs run again, the done ones are skipped and counted
    assert again.returncode == 1, again.stderr
    assert again.stdout.count("skipped:") == 2
    assert _last_line(again).startswith("2 of 4 jobs failed")


def test_a_sweeper_that_returns_no_jobs_counts_the_records_written_since_it_started(tmp_path):
    started = time.time()
    config = {"problem": {"name": "sphere", "dim": 2}, "optimizer": {"name": "random_search"}, "seed": 0}
    run_job({**config, "budget": 20, "progress": False}, tmp_path / "a", brief=True)
    RunRecord(status="failed", config=config, message="it failed").save(tmp_path / "b")
    old = tmp_path / "a" / "result.json"
    os.utime(old, (started - 60, started - 60))  # a job of an earlier sweep
    outcome = sweep_outcome(None, sweep_dir=tmp_path, started=started)
    assert (len(outcome.records), len(outcome.failed), outcome.exact) == (1, 1, False)
    assert outcome.exit_code == 1 and outcome.message().startswith(FAILED_LINE.format(1))
    assert sweep_outcome([], sweep_dir=None, started=started) == SweepOutcome(exact=False)


def test_an_artifact_hook_that_raises_keeps_the_result_and_fails_the_run_and_the_sweep(tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(REPO), str(FAULT_PLUGIN)]))
    run = tmp_path / "run"
    p = run_cli("problem=fault_artifact", "budget=100", f"hydra.run.dir={run}", cwd=tmp_path)
    assert p.returncode == 4, p.stderr
    assert _last_line(p) == (
        "error: artifact failed: fault_artifact.save_artifacts: OSError: fault injected: the artifact cannot "
        f"be written (the result is kept in {run / 'result.json'})"
    )
    data = json.loads((run / "result.json").read_text())
    assert data["status"] == "ok" and data["n_evals"] == 100 and len(data["x"]) == 2
    assert data["artifact_errors"] == [
        "fault_artifact.save_artifacts: OSError: fault injected: the artifact cannot be written"
    ]
    record = RunRecord.load(run)
    assert record.ok and not record.complete and record.result.f == pytest.approx(data["f"])
    # in a sweep it is a failed job whose result the report counts; a re-run runs it again
    sweep, p = _sweep(tmp_path, "problem=fault_artifact", "problem.fail=true,false", report=True)
    assert p.returncode == 1, p.stderr
    assert _last_line(p).startswith(FAILED_LINE.format(2))
    assert (sweep / "report" / "report.md").is_file()
    assert sorted(load_results(sweep).runs["status"]) == ["ok", "ok"]
    _, p = _sweep(tmp_path, "problem=fault_artifact", "problem.fail=true,false")
    assert p.returncode == 1 and p.stdout.count("skipped:") == 1 and p.stdout.count("done:") == 1, p.stdout


def test_a_malformed_record_is_refused_with_the_same_message_by_every_reader(tmp_path, capsys):
    run_job(
        {"problem": {"name": "sphere", "dim": 2}, "optimizer": {"name": "random_search"}, "seed": 0, "budget": 20},
        tmp_path / "job",
        brief=True,
    )
    path = tmp_path / "job" / "result.json"
    data = json.loads(path.read_text())
    path.write_text(json.dumps({**data, "n_evals": "abc"}))
    message = f"{path}: field 'n_evals' must be an integer, got 'abc'"
    with pytest.raises(MetaoptError) as exc:
        RunRecord.load(path)
    assert str(exc.value) == message
    capsys.readouterr()
    assert report_main([str(tmp_path), "--out", str(tmp_path / "report")]) == 2
    assert capsys.readouterr().err.strip() == f"error: {message}"


def test_a_sweep_through_hydras_own_entry_point_has_the_same_outcome(tmp_path):
    """``--config-path`` goes through ``hydra.main``, which keeps the sweeper's return to itself."""
    _, p = _sweep(tmp_path, "--config-path", str(REPO / "conf"), "problem=sphere", "problem.dim=0,2")
    assert p.returncode == 1, p.stderr
    assert _last_line(p).startswith(FAILED_LINE.format(2))
