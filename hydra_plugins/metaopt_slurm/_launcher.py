"""A SLURM launcher for metaopt sweeps: submitit's, made to survive what a real cluster does.

Compared with hydra-submitit-launcher's ``SlurmLauncher``, which it extends:

* only the missing jobs are submitted: a job whose directory already holds its successful
  ``result.json`` (:func:`metaopt.job.already_done`) is reported done without a queue round trip;
* SLURM's time limit follows ``job_timeout`` (or the other way round), with one margin
  (:func:`time_limits`), so the job's own timeout fires before SLURM's;
* the launcher waits on the jobs itself, from ``squeue`` (no job accounting needed; ``sacct``
  only tells the state of a job that already left the queue, when accounting exists), and
  prints ``k/N done`` lines as jobs finish;
* a job that SLURM ends without a result (``scancel``, time limit, preemption without requeue,
  node failure, a crash of the job's own Python) is written as a failed ``result.json`` with its
  SLURM state, and the sweep goes on to its report.

The submitting process must stay alive until the sweep ends (it collects the results and builds
the report); jobs already submitted run on if it dies, and re-running the same command into the
same ``hydra.sweep.dir`` collects them.

The code lives in this underscored module, which Hydra's plugin scan skips (it re-executes every
other module of ``hydra_plugins`` at each start, which would make new copies of these classes);
:mod:`.launcher` imports the class so that the scan registers it.
"""

from __future__ import annotations

import logging
import math
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, JobStatus, filter_overrides
from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf
from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher
from omegaconf import OmegaConf, open_dict

log = logging.getLogger(__name__)

# our settings, not submitit's
_OWN_KEYS = ("startup_s", "poll_s")
# hydra-submitit-launcher's settings for the executor's constructor, not its parameters (1.2: max_num_timeout;
# its main branch adds python)
EXECUTOR_INIT_KEYS = ("max_num_timeout", "python")
# job states after which SLURM runs the job no more (squeue --states=all / sacct)
_ENDED = {
    "BOOT_FAIL",
    "CANCELLED",
    "COMPLETED",
    "DEADLINE",
    "FAILED",
    "NODE_FAIL",
    "OUT_OF_MEMORY",
    "PREEMPTED",
    "REVOKED",
    "SPECIAL_EXIT",
    "TIMEOUT",
}
_RUNNING = {"RUNNING", "COMPLETING", "CONFIGURING", "STAGE_OUT", "SIGNALING", "RESIZING", "SUSPENDED", "STOPPED"}
# a job that ended without a result pickle gets this long for the file to appear (shared filesystems)
RESULT_GRACE_S = 15.0
# a job absent from squeue for this long (and without result) has left the queue unseen
ABSENT_GRACE_S = 30.0
HEARTBEAT_S = 600.0
MIN_JOB_TIMEOUT_S = 60.0


class SlurmSetupError(ValueError):
    """Settings that cannot work on SLURM, found before anything is submitted."""


def time_limits(
    job_timeouts: Sequence[float | str | None],
    *,
    timeout_min: int | None,
    startup_s: float,
    signal_delay_s: float,
    auto_s: float = 3600.0,
) -> tuple[int, list[float | None]]:
    """SLURM's time limit (minutes) for an array, and each job's ``job_timeout`` (seconds) to run with.

    ``job_timeouts`` holds each job's setting: seconds, ``"auto"``, or None for a job run in-process
    (no timeout of its own). The margin is ``startup_s + signal_delay_s``. Without ``timeout_min``,
    ``auto`` is ``auto_s`` and the limit is ``ceil((longest job_timeout + margin) / 60)``. With it,
    ``auto`` becomes ``timeout_min * 60 - margin`` and an explicit ``job_timeout`` must fit in that.
    """
    margin = float(startup_s) + float(signal_delay_s)
    if timeout_min is None:
        resolved = [float(auto_s) if t == "auto" else None if t is None else float(t) for t in job_timeouts]
        longest = max((t for t in resolved if t is not None), default=None)
        if longest is None:
            raise SlurmSetupError(
                "job_timeout=null runs jobs without a timeout of their own: set hydra.launcher.timeout_min "
                "(minutes) for SLURM's time limit"
            )
        return max(1, math.ceil((longest + margin) / 60)), resolved
    room = timeout_min * 60 - margin
    if room < MIN_JOB_TIMEOUT_S:
        need = math.ceil((MIN_JOB_TIMEOUT_S + margin) / 60)
        raise SlurmSetupError(
            f"hydra.launcher.timeout_min={timeout_min} leaves {room:g} s for a job after the margin of {margin:g} s "
            f"(startup_s + signal_delay_s): use timeout_min >= {need}, or leave it null to follow job_timeout"
        )
    resolved = [room if t == "auto" else None if t is None else float(t) for t in job_timeouts]
    too_long = [t for t in resolved if t is not None and t > room]
    if too_long:
        raise SlurmSetupError(
            f"job_timeout={max(too_long):g} s does not fit hydra.launcher.timeout_min={timeout_min} "
            f"({room:g} s after the margin of {margin:g} s): raise timeout_min to "
            f"{math.ceil((max(too_long) + margin) / 60)} or more, or leave it null to follow job_timeout"
        )
    return int(timeout_min), resolved


def parse_squeue(text: str) -> dict[str, str]:
    """``JOBID|STATE`` lines of ``squeue -h -r -o %i|%T`` -> {job id: state}."""
    states = {}
    for line in text.splitlines():
        job_id, sep, state = line.strip().partition("|")
        if sep and job_id:
            states[job_id] = state.strip().split()[0] if state.strip() else "UNKNOWN"
    return states


def parse_sacct(text: str) -> dict[str, str]:
    """``JobID|State`` lines of ``sacct -X -n -P -o JobID,State`` -> {job id: state} (``CANCELLED by 0``: CANCELLED)."""
    return parse_squeue(text)


def _run(cmd: list[str], timeout: float = 60) -> tuple[int, str]:
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return 1, str(exc)
    return p.returncode, p.stdout if p.returncode == 0 else (p.stderr.strip() or p.stdout.strip())


@dataclass
class _Planned:
    """One job of the sweep as the launcher sees it before and after submission."""

    idx: int
    overrides: list[str]
    outdir: Path | None
    config: dict[str, Any] | None
    done: bool = False
    job: Any = None  # submitit.slurm.slurm.SlurmJob once submitted
    state: str = "PENDING"
    ended_at: float | None = None  # when SLURM was first seen to be done with it, without a result
    absent_since: float | None = None
    outcome: str | None = None  # "ok", "failed" once collected
    ret: JobReturn | None = None
    notes: list[str] = field(default_factory=list)


class MetaoptSlurmLauncher(SlurmLauncher):
    """``hydra/launcher=slurm``: see the module docstring."""

    prints_progress = True  # its own k/N done lines (metaopt's sweeper adds none)

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        try:
            return self._launch(job_overrides, initial_job_idx)
        except SlurmSetupError as exc:  # one clear line, as the command line reports bad input
            print(f"error: {exc}", file=sys.stderr)
            raise SystemExit(2) from None

    def _launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        import submitit
        from submitit.core.utils import FailedJobError

        from metaopt.config_types import SWEEP_JOB_TIMEOUT

        assert self.config is not None and self.hydra_context is not None
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        if "mode" in self.config.hydra.sweep:
            sweep_dir.chmod(int(str(self.config.hydra.sweep.mode), 8))
        if shutil.which("sbatch") is None or shutil.which("squeue") is None:
            raise SlurmSetupError("hydra/launcher=slurm needs SLURM's sbatch and squeue on PATH (run on a login node)")

        planned = [self._plan(initial_job_idx + i, list(o)) for i, o in enumerate(job_overrides)]
        todo = [p for p in planned if not p.done]
        n_done = len(planned) - len(todo)
        log.info(f"metaopt slurm: sweep of {_jobs(len(planned))} in {sweep_dir}")
        if n_done:
            log.info(f"metaopt slurm: {n_done} already done there (result.json), not submitted")
        if not todo:
            log.info("metaopt slurm: nothing to submit")
            return [self._skipped_return(p) for p in planned]

        params = dict(self.params)
        own = {k: params.pop(k) for k in _OWN_KEYS if k in params}
        timeout_min, timeouts = time_limits(
            [(p.config or {}).get("job_timeout", "auto") for p in todo],
            timeout_min=params.get("timeout_min"),
            startup_s=float(own.get("startup_s", 120)),
            signal_delay_s=float(params.get("signal_delay_s", 120)),
            auto_s=SWEEP_JOB_TIMEOUT,  # what the task makes of auto
        )
        params["timeout_min"] = timeout_min
        for p, t in zip(todo, timeouts, strict=True):
            if t is not None:
                p.overrides = [o for o in p.overrides if o.split("=", 1)[0].lstrip("+~") != "job_timeout"]
                p.overrides.append(f"job_timeout={int(t) if float(t).is_integer() else t}")

        # the executor as submitit's own launcher builds it (the keys it gives the executor's constructor, the
        # rest as parameters): upstream's launch cannot be called, as it blocks on each job's result and raises
        # on the first job SLURM ended without one; tests/test_slurm.py checks every key of its config is taken
        init = {f"slurm_{k}": params.pop(k) for k in EXECUTOR_INIT_KEYS if k in params}
        executor = submitit.AutoExecutor(cluster="slurm", folder=params.pop("submitit_folder"), **init)
        base = set(OmegaConf.structured(BaseQueueConf).keys())
        executor.update_parameters(**{k if k in base else f"slurm_{k}": v for k, v in params.items()})

        job_params = []
        for p in todo:
            log.info(f"\t#{p.idx} : {' '.join(filter_overrides(p.overrides))}")
            job_params.append((p.overrides, "hydra.sweep.dir", p.idx, f"job_id_for_{p.idx}", Singleton.get_state()))
        try:
            jobs = executor.map_array(self, *zip(*job_params, strict=True))
        except FailedJobError as exc:  # sbatch refused: a partition, account or resource the cluster lacks
            raise SlurmSetupError(f"sbatch refused the jobs: {' '.join(str(exc).split())}") from None
        for p, job in zip(todo, jobs, strict=True):
            p.job = job
        array_id = str(jobs[0].job_id).split("_")[0]
        log.info(
            f"metaopt slurm: submitted {_jobs(len(todo))} as SLURM job {array_id} "
            f"(name {params.get('name')}, time limit {timeout_min} min); keep this process running until the "
            f"sweep ends (tmux, screen or nohup): it collects the results and builds the report"
        )
        try:
            self._wait(todo, array_id, float(own.get("poll_s", 30.0)), n_done, len(planned))
        except KeyboardInterrupt:
            log.warning(
                f"metaopt slurm: interrupted; the submitted jobs run on in SLURM job {array_id} "
                f"(scancel {array_id} stops them). Re-run the same command with hydra.sweep.dir={sweep_dir} "
                "once they ended: finished jobs are kept, the others are submitted again"
            )
            raise
        return [p.ret if p.ret is not None else self._skipped_return(p) for p in planned]

    # -- before submission ------------------------------------------------------------------
    def _plan(self, idx: int, overrides: list[str]) -> _Planned:
        """The job's directory and config as its task will see them, and whether it is already done."""
        from metaopt.job import already_done

        assert self.config is not None and self.hydra_context is not None
        try:
            cfg = self.hydra_context.config_loader.load_sweep_config(self.config, overrides)
            with open_dict(cfg.hydra.job):
                cfg.hydra.job.num = idx
            outdir = Path(str(cfg.hydra.sweep.dir)) / str(cfg.hydra.sweep.subdir)
            with open_dict(cfg):
                del cfg["hydra"]
            config = OmegaConf.to_container(cfg, resolve=True)
        except Exception as exc:  # a subdir that needs the job id, an interpolation of the job side
            log.debug(f"cannot tell job #{idx}'s directory before it runs: {exc}")
            return _Planned(idx, overrides, None, None)
        assert isinstance(config, dict)
        done = already_done(outdir, config)  # type: ignore[arg-type]
        return _Planned(idx, overrides, outdir, config, done=done)  # type: ignore[arg-type]

    def _skipped_return(self, p: _Planned) -> JobReturn:
        ret = JobReturn(overrides=p.overrides, working_dir=None if p.outdir is None else str(p.outdir))
        ret.status = JobStatus.COMPLETED
        ret.return_value = None
        return ret

    # -- waiting ------------------------------------------------------------------------------
    def _wait(self, todo: list[_Planned], array_id: str, poll_s: float, n_done: int, n_total: int) -> None:
        last_poll = -math.inf
        started = time.monotonic()
        interval = 2.0
        last_line = ""
        last_print = started
        squeue_failing = False
        while True:
            now = time.monotonic()
            for p in todo:  # a pending job has no result: spare a shared filesystem the look
                look = p.state != "PENDING" or squeue_failing
                if p.outcome is None and look and p.job.paths.result_pickle.exists():
                    self._collect(p)
            if now - last_poll >= interval:
                code, out = _run(["squeue", "-h", "-r", "--states=all", "-j", array_id, "-o", "%i|%T"])
                if code == 0:
                    squeue_failing = False
                    self._update_states(todo, parse_squeue(out), now)
                elif not squeue_failing:
                    squeue_failing = True
                    log.warning(f"metaopt slurm: squeue failed ({out}); still waiting for results")
                last_poll = now
                interval = min(poll_s, interval * 1.5)
            for p in todo:
                if p.outcome is None and p.ended_at is not None:
                    if p.job.paths.result_pickle.exists():  # ended since the look above
                        self._collect(p)
                    else:
                        self._maybe_lost(p, now)
            ok = n_done + sum(p.outcome == "ok" for p in todo)
            failed = sum(p.outcome == "failed" for p in todo)
            waiting = [p for p in todo if p.outcome is None]
            running = sum(p.state in _RUNNING or p.state in _ENDED for p in waiting)
            line = f"{ok + failed}/{n_total} done" + (f" ({failed} failed)" if failed else "")
            if waiting:
                line += f", {running} running, {len(waiting) - running} pending"
            if line != last_line or now - last_print > HEARTBEAT_S:
                elapsed = time.monotonic() - started
                log.info(f"metaopt slurm: {line} [{_duration(elapsed)}]")
                last_line, last_print = line, now
            if not waiting:
                return
            time.sleep(2.0)

    def _update_states(self, todo: list[_Planned], states: dict[str, str], now: float) -> None:
        gone = []
        for p in todo:
            if p.outcome is not None:
                continue
            state = states.get(str(p.job.job_id))
            if state is None:
                gone.append(p)
                if p.absent_since is None:
                    p.absent_since = now
                continue
            p.absent_since = None
            p.state = state
            if state in _ENDED and p.ended_at is None:
                p.ended_at = now
        lost = [p for p in gone if now - (p.absent_since or now) >= ABSENT_GRACE_S and p.ended_at is None]
        if lost:  # left the queue before we saw its end (MinJobAge passed, or a controller restart)
            known = _sacct_states([str(p.job.job_id) for p in lost])
            for p in lost:
                p.state = known.get(str(p.job.job_id), "UNKNOWN")
                p.ended_at = now - RESULT_GRACE_S  # it is long gone: no further grace
                if p.state == "UNKNOWN":
                    p.notes.append("it left the queue and no job accounting (sacct) knows it")

    def _maybe_lost(self, p: _Planned, now: float) -> None:
        if p.ended_at is None or now - p.ended_at < RESULT_GRACE_S:
            return
        self._record_failure(p, f"SLURM state {p.state} (job {p.job.job_id}) without a result", tail=True)

    # -- results --------------------------------------------------------------------------------
    def _collect(self, p: _Planned) -> None:
        """Read a finished job's result pickle; a submitit-level error becomes a failed record."""
        from submitit.core.utils import UncompletedJobError

        try:
            ret = p.job.results()[0]
        except UncompletedJobError as exc:  # FailedJobError included: the job's Python raised outside the task
            first = _last_error_line(str(exc))
            self._record_failure(p, f"SLURM state {p.state} (job {p.job.job_id}): {first}", tail=False)
            return
        p.ret = ret
        p.outcome = "ok"
        record = _read_record(p.outdir) if p.outdir is not None else None
        if record is not None and not record.complete:
            p.outcome = "failed"
        if ret.status == JobStatus.FAILED:  # the task itself raised: Hydra's own handling (the sweep stops)
            p.outcome = "failed"

    def _record_failure(self, p: _Planned, message: str, *, tail: bool) -> None:
        from metaopt.job import already_done, write_failure

        p.outcome = "failed"
        p.ret = self._skipped_return(p)
        if p.notes:
            message += "; " + "; ".join(p.notes)
        if tail:
            err = _tail(p.job.paths.stderr)
            if err:
                message += f"; job log: {err}"
        if p.outdir is None or p.config is None:
            log.warning(f"metaopt slurm: job #{p.idx} failed ({message}); its directory is unknown, nothing written")
            return
        if already_done(p.outdir, p.config, complete=False):  # finished its work, then was killed: the result stands
            p.outcome = "ok"
            return
        p.outdir.mkdir(parents=True, exist_ok=True)
        write_failure(p.config, p.outdir, message)  # prints the failed: line


def _sacct_states(job_ids: list[str]) -> dict[str, str]:
    """States from job accounting, when there is any (without it: empty, quietly)."""
    if shutil.which("sacct") is None:
        return {}
    code, out = _run(["sacct", "-X", "-n", "-P", "-o", "JobID,State", *[f"--jobs={j}" for j in job_ids]])
    return parse_sacct(out) if code == 0 else {}


def _read_record(outdir: Path) -> Any:
    from metaopt.job import previous_record

    return previous_record(outdir)


def _tail(path: Path) -> str:
    """The job log's line that says why SLURM ended it (``*** JOB 12 ... CANCELLED AT ... ***``), else its last line."""
    try:
        lines = [line.strip() for line in path.read_text(errors="replace").splitlines() if line.strip()]
    except OSError:
        return ""
    said = [line for line in lines if "***" in line]
    return (said[-1] if said else lines[-1] if lines else "")[:300]


def _last_error_line(text: str) -> str:
    lines = [line.strip() for line in text.splitlines() if line.strip() and not set(line.strip()) <= {"-"}]
    errors = [line for line in lines if "Error" in line or "error" in line]
    return (errors[-1] if errors else lines[0] if lines else "no output")[:300]


def _jobs(n: int) -> str:
    return f"{n} job" if n == 1 else f"{n} jobs"


def _duration(seconds: float) -> str:
    m, s = divmod(int(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


__all__ = ["MetaoptSlurmLauncher", "SlurmSetupError", "parse_squeue", "time_limits"]
