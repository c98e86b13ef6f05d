"""Hydra's task function: one job of a run or a sweep, from its composed config to its record,
and the cleaning up after bad input that leaves a user's directory as it was."""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from metaopt.cli.overrides import one_line
from metaopt.config_types import SWEEP_JOB_TIMEOUT
from metaopt.configs import safe_dirname
from metaopt.errors import UNWRITABLE_EXIT_CODE, MetaoptError, UnwritableError, fail, reraise_ctrl_c
from metaopt.tuning import check_job, run_trial

if TYPE_CHECKING:
    from metaopt.record import RunRecord

_STARTED = time.time()
MAIN_PID = "METAOPT_MAIN_PID"  # the command line's process (metaopt.cli.run.main), inherited by a sweep's workers
_UNKNOWN = object()
# the run directory of a single run as it was before Hydra started: resolved path -> its entries (None: absent)
_RUN_DIR_BEFORE: dict[str, frozenset[str] | None] = {}
_CREATED_TOP: dict[str, Path] = {}  # parent of a run directory -> the highest of its parents that did not exist


def note_run_dir(cfg: Any) -> None:
    """Remember whether a single run's directory exists before Hydra creates it, and what it holds:
    after bad input only what this run added is removed (:func:`remove_if_only_hydra_files`).
    Called with the config Hydra composed for the run, just before Hydra creates the directory."""
    try:
        run_dir = Path(str(cfg.hydra.run.dir)).resolve()
    except Exception:  # a directory name only Hydra can resolve: nothing is known about it
        return
    _claim(run_dir, cfg, f"hydra.run.dir={cfg.hydra.run.dir}")
    _RUN_DIR_BEFORE[str(run_dir)] = frozenset(os.listdir(run_dir)) if run_dir.is_dir() else None
    top = run_dir
    while not top.parent.exists():
        top = top.parent
    if top != run_dir:  # the parents that Hydra will create (by the parent: ${now} may tick in between)
        _CREATED_TOP[str(run_dir.parent)] = top


def _claim(run_dir: Path, cfg: Any, what: str) -> None:
    """Refuse (one line, exit 2) a run directory that holds what this run did not write, or that another
    process runs into (:mod:`metaopt.run_dir`); before Hydra writes anything into it."""
    from omegaconf import OmegaConf

    from metaopt.run_dir import check_job_dir, check_writable, lock

    job = {k: v for k, v in cfg.items() if k != "hydra"}
    try:
        raw: Any = OmegaConf.to_container(OmegaConf.create(job), resolve=False)
    except Exception:
        raw = None
    try:
        config: Any = OmegaConf.to_container(OmegaConf.create(job), resolve=True)
    except Exception:  # a bad value: the task refuses it, the directory must not hold another run's files
        config = None
    try:
        resolved = config if isinstance(config, dict) else None
        check_job_dir(run_dir, resolved, raw if isinstance(raw, dict) else None, what)
        check_writable(run_dir, what)
        lock(run_dir, what)
    except UnwritableError as exc:
        fail(str(exc), UNWRITABLE_EXIT_CODE)
    except MetaoptError as exc:
        fail(str(exc))


def note_sweep_dir(cfg: Any) -> None:
    """The sweep's counterpart of :func:`note_run_dir`: refuse a sweep directory that holds what no sweep
    of these overrides wrote, or that another process sweeps into (:mod:`metaopt.run_dir`)."""
    from metaopt.config_types import OUTPUT_OPTIONS
    from metaopt.run_dir import check_sweep_dir, check_writable, keep_other_sweep, lock

    try:
        sweep_dir = Path(str(cfg.hydra.sweep.dir)).resolve()
        task_overrides = [str(o) for o in cfg.hydra.overrides.task]
    except Exception:
        return
    ignored = (*OUTPUT_OPTIONS, "hydra")  # hydra/callbacks, hydra/launcher: how the sweep runs, not its jobs
    mine = [o for o in task_overrides if o.split("=", 1)[0].lstrip("+~").split("/")[0] not in ignored]
    what = f"hydra.sweep.dir={cfg.hydra.sweep.dir}"
    try:
        check_sweep_dir(sweep_dir, what)
        check_writable(sweep_dir, what)
        lock(sweep_dir, what)
        kept = keep_other_sweep(sweep_dir, mine, ignored)
        if kept is not None:
            print(f"note: {sweep_dir} held a sweep with other overrides: its multirun.yaml is kept as {kept.name}")
    except UnwritableError as exc:
        fail(str(exc), UNWRITABLE_EXIT_CODE)
    except MetaoptError as exc:
        fail(str(exc))


def _register_resolvers() -> None:
    from omegaconf import OmegaConf

    OmegaConf.register_new_resolver("metaopt_dirname", safe_dirname, replace=True)
    # budget: ${metaopt_times:${budget_per_dim},${problem.dim}}: COCO's budget in evaluations per dimension
    OmegaConf.register_new_resolver("metaopt_times", lambda a, b: int(a) * int(b), replace=True)


_register_resolvers()  # at import: a launcher's worker process resolves the job directory too


def objective(record: RunRecord | None) -> float:
    """A job's value for Hydra's optimizing sweepers (optuna, nevergrad): its best f, nan if it failed
    (a tuning trial, ``tune`` set, returns its score over a problem set instead: :mod:`metaopt.tuning`)."""
    if record is None or record.result is None:
        return math.nan
    f = float(record.result.f)
    return f if math.isfinite(f) else math.nan


def task(cfg: Any) -> float:
    """Hydra's task function: run one job and return its objective value (:func:`objective`), or,
    with ``tune`` set, run a tuning trial and return its score (:func:`metaopt.tuning.run_trial`).

    A Ctrl-C leaves it as KeyboardInterrupt, even where a library's cleanup replaced it with another error:
    Hydra records any Exception as a failed job and a sweep would go on."""
    try:
        return _task(cfg)
    except Exception as exc:
        reraise_ctrl_c(exc)
        raise


def _task(cfg: Any) -> float:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from metaopt.job import (
        already_done,
        clean_stale_temporaries,
        previous_record,
        quality_failure,
        run_job_guarded,
        write_failure,
    )

    hc = HydraConfig.get()
    outdir = Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    if multirun and os.environ.get(MAIN_PID, str(os.getpid())) != str(os.getpid()):
        from metaopt.job import exit_with_parent

        exit_with_parent()  # a sweep's worker process: it ends with the sweep's (kill -9 included)
    config: Any = None
    try:
        config = OmegaConf.to_container(cfg, resolve=True)
        assert isinstance(config, dict)
        check_job(config)
    except Exception as exc:
        reraise_ctrl_c(exc)
        message = str(exc) if isinstance(exc, MetaoptError) else f"the config cannot be resolved: {one_line(exc)}"
        if multirun:  # the sweep goes on; the failure is recorded
            write_failure(config if isinstance(config, dict) else {}, outdir, message)
            return math.nan
        remove_if_only_hydra_files(outdir, hc.job.name)
        fail(message)
    isolate = False
    if config.get("job_timeout") == "auto":  # a sweep must survive a hanging job; a single run a crashing one
        config["job_timeout"] = SWEEP_JOB_TIMEOUT if multirun else None
        isolate = not multirun and _writes_to_a_file(sys.stdout)  # a child's output must reach the same place
    clean_stale_temporaries(outdir)  # left by a job killed during a write
    if config.get("tune") is not None:  # a tuning trial: one score over a problem set (metaopt.tuning)
        try:
            return run_trial(config, outdir, raise_user_errors=not multirun)
        except MetaoptError as exc:
            fail(str(exc))
    if already_done(outdir, config, say=True):
        print(f"skipped: {outdir} already holds this job's result")
        if multirun:
            _touch(outdir / "result.json")  # a sweep's job, for a sweeper that returns no jobs (metaopt.outcome)
        return objective(previous_record(outdir))
    try:
        record = run_job_guarded(config, outdir, raise_user_errors=not multirun, brief=multirun, isolate=isolate)
    except UnwritableError as exc:  # nothing of the job is left; a sweep's job counts as failed (no record)
        remove_if_only_hydra_files(outdir, hc.job.name)
        if multirun:
            print(f"error: {exc}", file=sys.stderr)
            return math.nan
        fail(str(exc), UNWRITABLE_EXIT_CODE)
    except MetaoptError as exc:
        remove_if_only_hydra_files(outdir, hc.job.name)
        fail(str(exc))
    except KeyboardInterrupt:  # the command line says it in one line (metaopt.cli.run.main)
        if not (outdir / "result.json").is_file():
            remove_if_only_hydra_files(outdir, hc.job.name)
        raise
    if not multirun and not record.ok:
        raise SystemExit(1)
    if not multirun and record.artifact_errors:  # the result is written, a file the problem writes is not
        raise SystemExit(4)
    failure = quality_failure(record) if config.get("strict") and not multirun else None
    if failure is not None:  # the results are written; the exit code tells a script they are not good enough
        print(f"error: {failure}", file=sys.stderr)
        raise SystemExit(3)
    return objective(record)


def _writes_to_a_file(stream: Any) -> bool:
    """Whether ``stream`` writes to a file descriptor (a forked child's writes reach it; not an in-memory capture)."""
    try:
        stream.fileno()
    except (AttributeError, OSError, ValueError):
        return False
    return True


def _touch(path: Path) -> None:
    try:
        os.utime(path)
    except OSError:
        pass


def undo_started_runs(job_name: str = "metaopt") -> None:
    """After a run that could not start (Hydra's own ``.hydra/`` could not be written, Ctrl-C before the
    task): remove what it created of the run directories noted by :func:`note_run_dir`."""
    for run_dir in list(_RUN_DIR_BEFORE):
        if not (Path(run_dir) / "result.json").is_file():
            remove_if_only_hydra_files(Path(run_dir), job_name)


def remove_if_only_hydra_files(outdir: Path, job_name: str = "cli") -> None:
    """After bad input, leave no run directory that looks like a result, and remove only what this
    run created: the ``.hydra`` directory and the ``<job>.log`` Hydra wrote, when neither was there
    before, and the run directory itself only when it did not exist before and is left empty.

    A directory the user named (``hydra.run.dir=.``) and everything that was in it stay."""
    import shutil

    if not outdir.is_dir():
        return
    before = _RUN_DIR_BEFORE.get(str(outdir.resolve()), _UNKNOWN)
    if before is _UNKNOWN:  # not known before Hydra started: only what was written since this process started
        fresh = {".hydra", f"{job_name}.log"}
        if {p.name for p in outdir.iterdir()} - fresh:
            return
        if not all(_written_since_start(p) for p in outdir.iterdir()):
            return
        before = None
    existed = before is not None
    ours = [outdir / ".hydra", outdir / f"{job_name}.log"]
    for p in ours:
        if existed and p.name in before:  # type: ignore[operator]
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        elif p.is_file():
            p.unlink(missing_ok=True)
    if not existed:
        d = outdir.resolve()
        top = _CREATED_TOP.get(str(d.parent), d)
        while True:  # only empty directories: anything else written there stays
            try:
                d.rmdir()
            except OSError:
                break
            if d == top or top not in d.parents:
                break
            d = d.parent


def _written_since_start(p: Path) -> bool:
    paths = [p, *p.rglob("*")] if p.is_dir() else [p]
    try:
        return all(q.stat().st_mtime >= _STARTED - 1 for q in paths)
    except OSError:
        return False
