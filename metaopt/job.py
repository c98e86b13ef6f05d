"""One job of the command line: build, run, summarise, write ``result.json`` and ``history.csv``.

A job is described by a plain dict (the resolved Hydra config without ``hydra``):
``problem: {name, **params}``, ``optimizer: {name, **params}``, ``seed``, ``budget`` and
the run options of :func:`metaopt.minimize`. With ``job_timeout`` set, the job runs in a
forked child process that is cut after that many seconds, so a crash or a hang (nevergrad's
NGOpt hangs at exit under numpy >= 2.4) is recorded as a failed job, never a stalled sweep.
A problem's artifact hook that raises leaves the finished result in ``result.json``, with the
error in ``artifact_errors`` (:func:`save_artifacts`). A job whose directory already holds a
complete ``result.json`` for the same config is skipped, so an interrupted sweep re-runs only
what is missing or incomplete; the fingerprint covers the contents of the input files the
problem's options name (``inputs.json``: their SHA-256), so a job whose recording was edited
runs again, saying why. The config is type-checked against the constructors' signatures
(:func:`metaopt.config_types.check_job_config`) before anything runs or is written.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import sys
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from threadpoolctl import threadpool_limits

from metaopt.config_types import RUN_KEYS, job_identity
from metaopt.errors import MetaoptError, UnwritableError, reraise_ctrl_c
from metaopt.minimize import minimize
from metaopt.plain import to_plain
from metaopt.progress import progress_bar
from metaopt.record import HISTORY_FILE, RESULT_FILE, RunRecord, SolutionReport
from metaopt.registry import get_optimizer, get_problem, optimizers, problems
from metaopt.result import Result, write_atomic
from metaopt.run_dir import DISK_ERRNOS, unwritable

if TYPE_CHECKING:
    from metaopt.problem import Problem


class NoFiniteValue(RuntimeError):
    """A run in which the objective never returned a finite value: a failed run."""


_MAX_PARAMS_SHOWN = 12


INPUTS_FILE = "inputs.json"  # the input files a job read, with their SHA-256 (see input_fingerprint)


# -- the input files a job read -----------------------------------------------------------------
def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def input_fingerprint(config: dict[str, Any]) -> dict[str, str]:
    """``{"problem.data": "<path> sha256:<hex>"}`` for every problem option that names an existing file."""
    node = config.get("problem")
    out: dict[str, str] = {}
    if isinstance(node, dict):
        for key, value in node.items():
            if key != "name" and isinstance(value, str) and value and Path(value).is_file():
                out[f"problem.{key}"] = f"{value} sha256:{_sha256(Path(value))}"
    return out


def _previous_inputs(outdir: Path) -> dict[str, str] | None:
    try:
        data = json.loads((outdir / INPUTS_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else None


def stale_inputs(outdir: Path, config: dict[str, Any]) -> str | None:
    """Why a finished job must run again although its config is the same (its input files changed), or None."""
    now = input_fingerprint(config)
    before = _previous_inputs(outdir)
    if before is None:
        if not now:
            return None
        return f"{', '.join(now)}: the previous result has no record of its input files ({INPUTS_FILE})"
    changed = sorted(k for k in now.keys() | before.keys() if now.get(k) != before.get(k))
    if not changed:
        return None
    return "changed since the last run: " + ", ".join(
        f"{k} ({(now.get(k) or before[k]).split(' sha256:')[0]})" for k in changed
    )


def clean_stale_temporaries(outdir: Path) -> list[Path]:
    """Remove the ``.<name>.*.tmp`` files an interrupted atomic write left in ``outdir`` (only files)."""
    removed = []
    if outdir.is_dir():
        for p in outdir.glob(".*.tmp"):
            if p.is_file() and not p.is_symlink():
                p.unlink(missing_ok=True)
                removed.append(p)
    return removed


def previous_record(outdir: Path) -> RunRecord | None:
    """The record in ``outdir/result.json``, or None when there is none or it cannot be read."""
    if not (outdir / RESULT_FILE).is_file():
        return None
    try:
        return RunRecord.load(outdir / RESULT_FILE)
    except MetaoptError:
        return None


def already_done(outdir: Path, config: dict[str, Any], *, say: bool = False, complete: bool = True) -> bool:
    """True when ``outdir`` holds a complete result of the same job (its artifacts written too,
    :attr:`RunRecord.complete`), made from the same input files.

    With ``say``, a job that ran before with the same config but whose input files changed
    is named on stdout as it is run again. With ``complete=False``, a result whose artifacts failed counts too."""
    old = previous_record(outdir)
    if old is None or not (old.complete if complete else old.ok) or job_identity(old.config) != job_identity(config):
        return False
    stale = stale_inputs(outdir, config)
    if stale is not None and say:
        print(f"re-running: {outdir}: {stale}")
    return stale is None


def run_job(config: dict[str, Any], outdir: Path, *, brief: bool = False) -> RunRecord:
    """Run one job in this process; return the record written to ``result.json``.

    Raises :class:`MetaoptError` for bad input, before anything is written.
    """
    threads = config.get("blas_threads")
    with threadpool_limits(limits=None if threads is None else int(threads)):
        return _run_job(config, outdir, brief)


def _run_job(config: dict[str, Any], outdir: Path, brief: bool) -> RunRecord:
    inputs = input_fingerprint(config)  # the files as they were read, before the run
    prob_cfg = dict(config["problem"])
    opt_cfg = dict(config["optimizer"])
    problem = get_problem(prob_cfg.pop("name"), **prob_cfg)
    optimizer = get_optimizer(opt_cfg.pop("name"), **opt_cfg)
    budget, seed = config["budget"], config["seed"]
    run_opts = {k: config[k] for k in RUN_KEYS if config.get(k) is not None}
    threads = config.get("blas_threads")
    run_opts["blas_threads"] = None if threads is None else int(threads)  # the job's setting, not minimize's default
    desc = f"{problem.name}/{optimizer.name}"
    with progress_bar(int(budget) if isinstance(budget, int) else 0, desc, bool(config.get("progress", True))) as cb:
        result = minimize(problem, optimizer, budget=budget, seed=seed, callbacks=[cb] if cb else (), **run_opts)
    if not np.isfinite(result.f):  # only nan/inf: no parameters are better than any other
        raise NoFiniteValue(
            f"the objective returned no finite value in {result.n_evals} evaluations (only nan or inf): "
            "there is no result; check the problem"
        )
    from metaopt.polish import polish, resolve_polish

    method = resolve_polish(config.get("polish"), problem, optimizer)
    before: dict[str, Any] | None = None
    if method:
        alone = result
        result = polish(
            problem,
            alone,
            method=method,
            budget=config.get("polish_budget", 2000),
            seed=seed,
            blas_threads=run_opts["blas_threads"],
        )
        before = optimizer_stage(problem, alone, method)
    existing = _entries(outdir)
    try:  # a failed write (full disk, read-only, permission) leaves nothing of this run: complete or absent
        record = RunRecord.from_run(problem, result, optimizer=optimizer, config=config).replace(before_polish=before)
        record = save_artifacts(problem, record, outdir)
        if inputs:  # the files it read, so that a re-run notices when they change (already_done)
            write_atomic(outdir / INPUTS_FILE, json.dumps(inputs, indent=2) + "\n")
        else:
            (outdir / INPUTS_FILE).unlink(missing_ok=True)  # an earlier job's, which read files
        record.save(outdir)  # history.csv, then result.json: a result.json marks the job done
    except OSError as exc:
        _remove_new(outdir, existing)
        raise unwritable(outdir, exc) from None
    if brief:
        print(brief_line(result))
    else:
        print(summary(record))
        names = (RESULT_FILE, HISTORY_FILE, *record.artifacts, *([INPUTS_FILE] if inputs else []))
        print(f"written    {', '.join(str(outdir / n) for n in names)}")
    return record


def stage_label(optimizer: str | None, method: str | None = None) -> str:
    """How the console and the files name a stage: ``"hod alone"``, ``"after the LM polish"``."""
    return f"after the {method.upper()} polish" if method else f"{optimizer} alone"


def optimizer_stage(problem: Problem, alone: Result, method: str) -> dict[str, Any]:
    """The optimiser's own result before the polish (``RunRecord.before_polish``), with the problem's
    verdict on it when the problem judges its solutions (``verdict(x)``, the IMU problems)."""
    stage: dict[str, Any] = {
        "optimizer": alone.optimizer,
        "polish": method,
        "f": float(alone.f),
        "x": np.asarray(alone.x, dtype=float).tolist(),
        "params": dict(alone.params),
        "n_evals": int(alone.n_evals),
        "n_iterations": int(alone.n_iterations),
        "wall_time": float(alone.wall_time),
        "stop_reason": alone.stop_reason,
    }
    judge = getattr(problem, "verdict", None)
    if callable(judge):
        label = stage_label(alone.optimizer)
        try:
            v = judge(np.asarray(alone.x, dtype=float))
        except MetaoptError as exc:
            stage["headline"] = f"{label}: NO VERDICT: {exc}"
        else:
            stage["verdict"] = v.to_dict()
            stage["headline"] = v.headline(stage=label)
    return stage


def save_artifacts(problem: Problem, record: RunRecord, outdir: Path) -> RunRecord:
    """``record`` with the files the problem's artifact hook wrote; a hook that raises leaves the result
    as it is and says why in ``artifact_errors`` (one line on stderr): the job is then not complete."""
    hook = f"{record.problem or problem.name}.save_artifacts"
    try:
        artifacts = problem.save_artifacts(record, outdir)
    except OSError as exc:
        if exc.errno in DISK_ERRNOS:  # the directory cannot be written: the run's write fails (_run_job)
            raise
        error = " ".join(f"{hook}: {type(exc).__name__}: {exc}".split())
        print(f"error: artifact failed: {error} (the result is kept in {outdir / RESULT_FILE})", file=sys.stderr)
        return record.replace(artifact_errors=(error,))
    except Exception as exc:  # the result is finished: keep it, record the artifact's failure
        error = " ".join(f"{hook}: {type(exc).__name__}: {exc}".split())
        print(f"error: artifact failed: {error} (the result is kept in {outdir / RESULT_FILE})", file=sys.stderr)
        return record.replace(artifact_errors=(error,))
    return record.replace(artifacts=tuple(p.name for p in artifacts))


def _entries(outdir: Path) -> set[str]:
    try:
        return set(os.listdir(outdir))
    except OSError:
        return set()


def _remove_new(outdir: Path, before: set[str]) -> None:
    """Remove the files of ``outdir`` that were not there in ``before`` (what a failed write left)."""
    for name in _entries(outdir) - before:
        p = outdir / name
        try:
            if p.is_file() or p.is_symlink():
                p.unlink()
        except OSError:
            pass


def run_job_guarded(
    config: dict[str, Any], outdir: Path, *, raise_user_errors: bool, brief: bool = False, isolate: bool = False
) -> RunRecord:
    """Run a job, isolated in a child process when ``job_timeout`` is set or ``isolate`` (no time limit then);
    never lose a failure: a plugin's ``sys.exit``/``os._exit`` or a segfault is a failed job with its message.

    Failures (and, unless ``raise_user_errors``, bad input) are written as a failed
    ``result.json`` with the message, and returned.
    """
    timeout = config.get("job_timeout")
    timeout = None if timeout == "auto" else timeout  # the command line resolves auto; direct callers run in-process
    try:
        if (timeout is None and not isolate) or "fork" not in multiprocessing.get_all_start_methods():
            return run_job(config, outdir, brief=brief)
        return _run_in_child(config, outdir, None if timeout is None else float(timeout), brief)
    except UnwritableError:
        raise
    except MetaoptError as exc:
        if raise_user_errors:
            raise
        return write_failure(config, outdir, str(exc))
    except Exception as exc:  # a bug or a library crash: keep the sweep going, keep the traceback
        reraise_ctrl_c(exc)
        return write_failure(config, outdir, f"{type(exc).__name__}: {exc}", traceback.format_exc())


def write_failure(config: dict[str, Any], outdir: Path, message: str, detail: str | None = None) -> RunRecord:
    record = RunRecord(status="failed", config=config, message=message, traceback=detail)
    try:
        record.save(outdir)
    except OSError as exc:
        raise unwritable(outdir, exc) from None
    print(f"failed: {record.problem}/{record.optimizer} seed={record.seed}: {message}", file=sys.stderr)
    return record


def _run_in_child(config: dict[str, Any], outdir: Path, timeout: float | None, brief: bool) -> RunRecord:
    # Import every plugin here, once per process: a forked child's imports die with it.
    optimizers.load_plugins()
    problems.load_plugins()
    ctx = multiprocessing.get_context("fork")
    errors: multiprocessing.queues.SimpleQueue[tuple[str, str, str]] = ctx.SimpleQueue()
    reports: multiprocessing.queues.SimpleQueue[Any] = ctx.SimpleQueue()  # the typed solution report, for strict
    proc = ctx.Process(target=_child_main, args=(config, outdir, errors, brief, reports), daemon=False)
    proc.start()
    try:
        proc.join(timeout)
    except BaseException:  # Ctrl-C: the job's process goes with it, leaving no record
        proc.kill()
        proc.join()
        raise
    if proc.is_alive():
        proc.kill()
        proc.join()
        done = previous_record(outdir)
        if done is not None and already_done(outdir, config, complete=False):  # finished, then hung at exit
            return done
        return write_failure(config, outdir, f"timed out after {timeout:g} s (job_timeout)")
    if proc.exitcode == 130:  # interrupted (Ctrl-C reached the job's process too)
        raise KeyboardInterrupt
    if not errors.empty():
        kind, message, detail = errors.get()
        if kind == "user":
            raise MetaoptError(message)
        if kind == "unwritable":
            raise UnwritableError(message)
        return write_failure(config, outdir, message, detail)
    written = previous_record(outdir) if proc.exitcode == 0 else None
    if written is None:
        return write_failure(config, outdir, _death(proc.exitcode))
    if not reports.empty():  # the problem's own judgement, typed as the child had it (quality_failure reads it)
        written = written.replace(solution=reports.get())
    return written


def _death(code: int | None) -> str:
    """Why a job's process ended without a record."""
    import signal

    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"the job's process was killed by {name} (a crash in the problem or optimizer, e.g. a segfault)"
    return f"the job's process ended with exit code {code} without writing its result (os._exit in a plugin?)"


def exit_with_parent() -> None:
    """End this process when its parent dies (``kill -9`` of the command line): a daemon thread that sees
    the process re-parented. A sweep's worker (joblib) and a job's child process call it, so that nothing
    of a killed run keeps running (or holding its directory's lock)."""
    import threading
    import time

    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(137)

    threading.Thread(target=watch, name="metaopt-exit-with-parent", daemon=True).start()


def _child_main(config: dict[str, Any], outdir: Path, errors: Any, brief: bool, reports: Any = None) -> None:
    exit_with_parent()
    code = 0
    try:
        record = run_job(config, outdir, brief=brief)
        if reports is not None and isinstance(record.solution, SolutionReport):
            reports.put(record.solution)
    except UnwritableError as exc:
        errors.put(("unwritable", str(exc), ""))
        code = 5
    except MetaoptError as exc:
        errors.put(("user", str(exc), ""))
        code = 2
    except KeyboardInterrupt:
        code = 130
    except SystemExit as exc:  # a plugin ending the process: a failed job, not a quiet exit
        errors.put(("crash", f"the problem or optimizer called sys.exit({exc.code!r}) during the run", ""))
        code = 1
    except BaseException as exc:
        errors.put(("crash", f"{type(exc).__name__}: {exc}", traceback.format_exc()))
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    # os._exit skips interpreter shutdown, which would wait for any non-daemon thread a
    # library left running (the NGOpt hang).
    os._exit(code)


def quality_failure(record: RunRecord) -> str | None:
    """Why a successful run fails its problem's own quality check (``strict=true``), or None."""
    sol = record.solution
    if isinstance(sol, SolutionReport) and sol.acceptable() is False:
        return f"the solution failed {record.problem}'s quality check (strict=true): {sol.headline()}"
    return None


def brief_line(result: Result) -> str:
    err = "" if result.error is None else f" error={result.error:.6g}"
    return (
        f"done: {result.problem}/{result.optimizer} seed={result.seed} f={result.f:.10g}{err} "
        f"evals={result.n_evals} time={result.wall_time:.3g}s"
    )


def summary(record: RunRecord) -> str:
    """A short human-readable account of a successful run."""
    result = record.result
    assert result is not None
    info = record.problem_info or {}
    head = record.solution.headline() if isinstance(record.solution, SolutionReport) else None
    before = record.before_polish or {}
    lines = [f"verdict    {before['headline']}"] if before.get("headline") else []
    if head is not None:
        lines.append(f"verdict    {stage_label(None, before.get('polish')) + ': ' if lines else ''}{head}")
    if isinstance(record.solution, SolutionReport):
        lines += [f"verdict    {h}" for h in record.solution.more_headlines()]
    if isinstance(record.solution, SolutionReport):
        lines += [f"warning    {w}" for w in record.solution.warnings()]
    lines += [
        f"problem    {result.problem} (dim {info.get('dim', result.x.size)})",
        f"optimizer  {result.optimizer}",
        f"seed       {result.seed}    budget {result.budget}",
        f"best f     {result.f:.10g}",
    ]
    if result.error is not None:
        lines.append(f"error      {result.error:.6g}  (f - f_opt, f_opt = {result.f_opt:.10g})")
    lines.append(
        f"evals      {result.n_evals} in {result.n_iterations} iterations, {result.wall_time:.3g} s "
        f"(stop: {result.stop_reason})"
    )
    if before:
        lines.append(
            f"before     {before['optimizer']} alone: best f {before['f']:.10g} in {before['n_evals']} evals, "
            f"then polish={before['polish']}"
        )
    lines += [f"note       {n}" for n in result.notes]
    names = list(result.params)
    width = max((len(n) for n in names[:_MAX_PARAMS_SHOWN]), default=0)
    lines.append("parameters")
    lines += [f"  {n:<{width}} = {result.params[n]: .8g}" for n in names[:_MAX_PARAMS_SHOWN]]
    if len(names) > _MAX_PARAMS_SHOWN:
        lines.append(f"  ... {len(names) - _MAX_PARAMS_SHOWN} more in {RESULT_FILE}")
    sol = record.solution
    solution = to_plain(sol.printable() if isinstance(sol, SolutionReport) else sol) or {}
    if solution:
        lines.append("solution")
        lines += _format_mapping(solution, indent=2)
    return "\n".join(lines)


def _format_mapping(d: dict[str, Any], indent: int) -> list[str]:
    """Aligned ``key  value`` lines; nested mappings and matrices indented below their key."""
    pad = " " * indent
    width = max((len(str(k)) for k in d), default=0)
    lines = []
    for key, value in d.items():
        if isinstance(value, dict):
            lines.append(f"{pad}{key}")
            lines += _format_mapping(value, indent + 2)
        elif isinstance(value, list) and value and all(isinstance(row, list) for row in value):
            lines.append(f"{pad}{key}")
            lines += [f"{pad}  {_format_scalar(row)}" for row in value]
        else:
            lines.append(f"{pad}{key!s:<{width}}  {_format_scalar(value)}")
    return lines


def _format_scalar(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.8g}"
    if isinstance(v, list) and v and all(isinstance(x, int | float) for x in v):
        return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"
    return str(v)


__all__ = [
    "INPUTS_FILE",
    "already_done",
    "clean_stale_temporaries",
    "input_fingerprint",
    "run_job",
    "run_job_guarded",
    "save_artifacts",
    "summary",
    "write_failure",
]
