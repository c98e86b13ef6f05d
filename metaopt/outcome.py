"""A sweep's outcome, decided from its run records: which of its jobs failed, and the exit code.

A sweep whose jobs all finished complete (:attr:`metaopt.record.RunRecord.complete`) exits 0; one
in which a job failed, or finished but its problem's artifact hook raised, ends with the line
``N of M jobs failed ...`` on stderr and exit code 1. This is decided here, after Hydra's multirun
returned, whether the report callback (:mod:`metaopt.analysis.callback`) ran or not.

The jobs of a sweep are known exactly from what the sweeper returned: Hydra's ``multirun`` hands
back the sweeper's return, for the basic sweeper and metaopt's own (``hydra_plugins/metaopt_sweeper``)
a list of batches of ``JobReturn``, each job's directory in its ``hydra_cfg``
(``hydra.runtime.output_dir``; metaopt's SLURM launcher gives a job it skipped as done its
``working_dir``). A job's record is ``<job dir>/result.json`` (a tuning trial's are the
``result.json`` files below its directory). A job skipped because it was already done counts
among the sweep's jobs, as done. A sweeper that returns nothing (optuna) leaves the records of
the sweep directory written or touched since the sweep started (a skipped job's ``result.json``
is touched, :func:`metaopt.cli.task.task`). A record that cannot be read is not counted; a job the
sweeper returned that left no record at all (it could not write one) counts as failed.

The command line makes a :class:`SweepWatch` before ``app.multirun`` and hands what it returned
to :meth:`SweepWatch.finish` (:func:`metaopt.cli.app.run_hydra`); a sweep through ``hydra.main``
(``--config-path``) gets :class:`metaopt.analysis.callback.OutcomeCallback`, by Hydra's public callback API.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from metaopt.errors import MetaoptError
from metaopt.record import RESULT_FILE, RunRecord

FAILED_EXIT_CODE = 1  # a job of the sweep failed (or its artifacts did)
_CLOCK_SLACK = 1.0  # seconds: file times of a coarse filesystem may lag the clock


@dataclass(frozen=True)
class SweepOutcome:
    """The ``result.json`` files of a sweep's jobs and those of them that failed.

    ``exact``: the jobs are the ones the sweeper returned, not those found by file times.
    """

    records: tuple[Path, ...] = ()
    failed: tuple[Path, ...] = ()
    exact: bool = True

    @property
    def exit_code(self) -> int:
        return FAILED_EXIT_CODE if self.failed else 0

    def message(self) -> str | None:
        """The one line a sweep with failed jobs ends with; None when none failed."""
        if not self.failed:
            return None
        return (
            f"{len(self.failed)} of {len(self.records)} jobs failed (their result.json holds the message); "
            f"re-running the same command runs only those"
        )


def job_dirs(returns: Any) -> list[Path] | None:
    """The directories of the jobs a sweeper returned (a sequence of batches of ``JobReturn``);
    None when it returned none, or a job whose directory it does not say."""
    if not isinstance(returns, Sequence) or isinstance(returns, str) or not returns:
        return None
    dirs: list[Path] = []
    for batch in returns:
        if not isinstance(batch, Sequence) or isinstance(batch, str):
            return None
        for ret in batch:
            d = _job_dir(ret)
            if d is None:
                return None
            dirs.append(d)
    return dirs


def _job_dir(ret: Any) -> Path | None:
    hydra_cfg = getattr(ret, "hydra_cfg", None)
    if hydra_cfg is not None:
        try:
            return Path(str(hydra_cfg.hydra.runtime.output_dir))
        except Exception:  # a config without it (a launcher of its own)
            return None
    working_dir = getattr(ret, "working_dir", None)  # a job a launcher did not run (metaopt's SLURM: done)
    return None if working_dir is None else Path(str(working_dir))


def records_of(dirs: Iterable[Path]) -> list[Path]:
    """``<dir>/result.json`` of each job directory that has one, else the ``result.json`` files below it
    (a tuning trial's runs); each once, in order."""
    out: dict[Path, None] = {}
    for d in dirs:
        own = d / RESULT_FILE
        for path in [own] if own.is_file() else sorted(d.rglob(RESULT_FILE)) if d.is_dir() else []:
            out.setdefault(path, None)
    return list(out)


def _has_record(d: Path) -> bool:
    return (d / RESULT_FILE).is_file() or (d.is_dir() and any(d.rglob(RESULT_FILE)))


def records_since(sweep_dir: Path, since: float) -> list[Path]:
    """The ``result.json`` files under ``sweep_dir`` written or touched since ``since`` (a time.time())."""
    out = []
    for path in sorted(sweep_dir.rglob(RESULT_FILE)):
        try:
            if path.stat().st_mtime >= since - _CLOCK_SLACK:
                out.append(path)
        except OSError:
            continue
    return out


def outcome_of(records: Iterable[Path], *, exact: bool = True) -> SweepOutcome:
    """Read each record: a failed run, or one whose artifacts failed, is a failed job; an unreadable one
    is not counted."""
    counted: list[Path] = []
    failed: list[Path] = []
    for path in records:
        try:
            record = RunRecord.load(path)
        except MetaoptError:
            continue
        counted.append(path)
        if not record.complete:
            failed.append(path)
    return SweepOutcome(tuple(counted), tuple(failed), exact)


def sweep_outcome(returns: Any, *, sweep_dir: Path | None, started: float) -> SweepOutcome:
    """The outcome of the sweep that started at ``started`` (a time.time()) and returned ``returns``:
    its jobs exactly when the sweeper returned them, else the records of ``sweep_dir`` since ``started``."""
    dirs = job_dirs(returns)
    if dirs is not None:
        found = outcome_of(records_of(dirs))
        # a job the sweeper ran that left no record at all (its directory could not be written) failed too
        missing = tuple(d / RESULT_FILE for d in dict.fromkeys(dirs) if not _has_record(d))
        return SweepOutcome(found.records + missing, found.failed + missing, True)
    if sweep_dir is None:
        return SweepOutcome(exact=False)
    return outcome_of(records_since(sweep_dir, started), exact=False)


class SweepWatch:
    """One sweep as the command line runs it: made before ``app.multirun``, :meth:`finish` with what
    it returned. ``sweep_dir`` tells where the sweep wrote when the sweeper returns no jobs (the
    directory of the config Hydra composed for it, whose ``${now:...}`` the sweeper resolved)."""

    def __init__(self, sweep_dir: Callable[[], Path | None] = lambda: None, started: float | None = None) -> None:
        self.started = time.time() if started is None else started
        self.sweep_dir = sweep_dir

    def outcome(self, returns: Any) -> SweepOutcome:
        return sweep_outcome(returns, sweep_dir=self.sweep_dir(), started=self.started)

    def finish(self, returns: Any) -> None:
        """Print ``N of M jobs failed ...`` on stderr and exit 1 when a job of the sweep failed; else return."""
        outcome = self.outcome(returns)
        message = outcome.message()
        if message is not None:
            print(message, file=sys.stderr)
            raise SystemExit(outcome.exit_code)


def sweep_dir_of(config: Any) -> Path | None:
    """``hydra.sweep.dir`` of a composed sweep config; None when it cannot be resolved."""
    try:
        return None if config is None else Path(str(config.hydra.sweep.dir))
    except Exception:
        return None


OUTCOME_CALLBACK = "+hydra.callbacks.metaopt_outcome._target_=metaopt.analysis.callback.OutcomeCallback"


__all__ = [
    "FAILED_EXIT_CODE",
    "OUTCOME_CALLBACK",
    "SweepOutcome",
    "SweepWatch",
    "job_dirs",
    "outcome_of",
    "records_of",
    "records_since",
    "sweep_dir_of",
    "sweep_outcome",
]
