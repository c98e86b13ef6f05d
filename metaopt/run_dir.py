"""Whose is a run directory: a run never writes over files it did not write.

The rule (README, "Command line"): a run or a sweep's job goes into its directory only when that
directory is absent, empty, or holds an earlier run of *the same job* (same config, output options
aside: :func:`metaopt.job.job_identity`), by its ``result.json`` or, for a run cut before it wrote
one, by its ``.hydra/config.yaml``. Such a directory is resumed: a finished job is skipped, an
unfinished or failed one runs again. Any other directory is refused in one line (exit 2) before
Hydra writes anything into it: one that holds the result of another run, or files no run of
metaopt wrote. A sweep's directory is refused the same way when it holds files that are not a
sweep's (its ``multirun.yaml``, its job directories, ``report/``); an earlier sweep's
``multirun.yaml`` with other overrides is moved aside to ``multirun.<its time>.yaml`` (the report,
``report/``, is rebuilt from every job of the directory); each job's directory is checked as a
run's is, before any job of its batch runs.

Two processes never run into one directory at once: :func:`lock` takes an exclusive ``flock``
on a file named after the directory in the system's temporary directory (not in the user's
directory; released by the kernel when the process dies, even by ``kill -9``). A second run or
sweep into a directory that is in use is refused in one line (exit 2). The lock is per host: two
hosts sharing a filesystem are not kept apart.
"""

from __future__ import annotations

import errno
import hashlib
import os
import re
import tempfile
from pathlib import Path
from typing import Any

from metaopt.config_types import job_identity
from metaopt.errors import MetaoptError, UnwritableError
from metaopt.record import RESULT_FILE, RunRecord

# what sweeps write into their directory besides their jobs' directories: Hydra's multirun.yaml, the report,
# the tuning sweeper's optimization_results.yaml and study (study.db, sqlite's journal beside it while it writes),
# the SLURM launcher's .submitit/, a Hydra log
SWEEP_FILES = {"multirun.yaml", "report", "optimization_results.yaml", "study.db", "study.db-journal", ".submitit"}
SWEEP_FILES |= {"metaopt.log", "cli.log"}
SWEEP_FILES |= {"coco"}  # what python -m metaopt.coco writes into a bbob sweep (the gathered COCO data, cocopp's pages)
_KEPT = re.compile(r"^multirun\.[0-9_-]+(\.[0-9]+)?\.yaml$")  # an earlier sweep's multirun.yaml, moved aside
_HELD: dict[str, int] = {}  # resolved directory -> the file descriptor of its lock, held until the process ends


MIN_FREE_BYTES = 1 << 20  # a run directory on a disk with less free space is refused before anything is written
# the errors of a write that say the directory cannot be written (not a bug)
DISK_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOTDIR})


def unwritable(d: Path, exc: OSError) -> UnwritableError:
    """The one-line error for a write into ``d`` that failed with ``exc``."""
    why = exc.strerror or type(exc).__name__
    hint = {errno.ENOSPC: "free some space", errno.EDQUOT: "free some space (disk quota)"}.get(
        exc.errno or 0, "choose a directory you can write"
    )
    where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
    return UnwritableError(f"cannot write into {d}: {why}{where}; {hint} and run the same command again")


def check_writable(d: Path, what: str) -> None:
    """Raise :class:`UnwritableError` when ``d`` cannot be created or written: a file in the way, no write
    permission or a read-only mount on the nearest existing directory, or a full disk."""
    top = d
    while not top.exists() and not top.is_symlink() and top.parent != top:
        top = top.parent
    if not top.is_dir():
        raise UnwritableError(f"{what}: {top} is a file in the way of {d}; choose another directory")
    if not os.access(top, os.W_OK | os.X_OK):
        raise UnwritableError(
            f"{what}: {top} is not writable (permission denied or read-only); choose another directory"
        )
    try:
        st = os.statvfs(top)
    except (OSError, AttributeError):
        return
    if st.f_bavail * st.f_frsize < MIN_FREE_BYTES:
        raise UnwritableError(f"{what}: the disk holding {top} is full; free some space and run the same command again")


def _identity(config: dict[str, Any]) -> dict[str, Any]:
    return job_identity({k: v for k, v in config.items() if k != "hydra"})


def _hydra_config(d: Path) -> dict[str, Any] | None:
    """The job config an earlier run left in ``d/.hydra/config.yaml`` (unresolved), or None."""
    path = d / ".hydra" / "config.yaml"
    if not path.is_file():
        return None
    try:
        from omegaconf import OmegaConf

        data: Any = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    except Exception:
        return None
    return data if isinstance(data, dict) else None


def _shown(d: Path, names: list[str]) -> str:
    listed = ", ".join(sorted(names)[:4])
    return listed + (f" and {len(names) - 4} more" if len(names) > 4 else "")


def _entries(d: Path, what: str) -> list[str]:
    """The names in directory ``d``; [] when it does not exist; a file in its place or an unreadable
    directory is a one-line :class:`MetaoptError`."""
    if not d.is_dir():
        if d.exists() or d.is_symlink():
            raise MetaoptError(f"{what}: {d} is a file, not a directory; nothing written: choose another directory")
        return []
    try:
        return os.listdir(d)
    except OSError as exc:
        raise MetaoptError(f"{what}: cannot read {d}: {exc.strerror or exc}; choose another directory") from None


def check_job_dir(d: Path, config: dict[str, Any] | None, raw: dict[str, Any] | None, what: str) -> None:
    """Raise :class:`MetaoptError` unless ``d`` may hold this job: absent, empty, or an earlier run of it.

    ``config``: the job's resolved config (None when it cannot be resolved); ``raw``: the same unresolved
    (as Hydra saves it in ``.hydra/config.yaml``); ``what``: how the directory was named (``hydra.run.dir=...``)."""
    entries = _entries(d, what)
    if not entries:  # absent or empty
        return
    result = d / RESULT_FILE
    if result.is_file():
        try:
            old = RunRecord.load(result)
        except MetaoptError:
            old = None
        if old is not None and config is not None and _identity(old.config) == _identity(config):
            return
        if old is not None:
            job = f"{old.problem}/{old.optimizer} seed={old.seed}"
            raise MetaoptError(
                f"{what}: {d} holds the result of another run ({job}, {old.status}); nothing written: "
                "choose a new directory, or remove that one to replace its run"
            )
    hydra = _hydra_config(d)
    if result.is_file() is False and hydra is not None and raw is not None and _identity(hydra) == _identity(raw):
        return  # this job, cut before it wrote its result: it runs again
    if hydra is not None and not result.is_file():
        raise MetaoptError(
            f"{what}: {d} holds an unfinished run of another job (.hydra/config.yaml); nothing written: "
            "choose a new directory, or remove that one"
        )
    raise MetaoptError(
        f"{what}: {d} already holds files this run did not write ({_shown(d, entries)}); nothing written: "
        "choose a new or empty directory"
    )


def check_sweep_dir(d: Path, what: str) -> None:
    """Raise :class:`MetaoptError` unless ``d`` is absent, empty, or holds only what sweeps write."""
    entries = _entries(d, what)
    if not entries:  # absent or empty
        return
    foreign = [n for n in entries if n not in SWEEP_FILES and not _is_job_dir(d / n) and not _KEPT.match(n)]
    if foreign or "multirun.yaml" not in entries:
        raise MetaoptError(
            f"{what}: {d} already holds files no sweep of metaopt wrote ({_shown(d, foreign or entries)}); "
            "nothing written: choose a new or empty directory"
        )


def keep_other_sweep(d: Path, task_overrides: list[str], ignored: tuple[str, ...] = ()) -> Path | None:
    """Move the ``multirun.yaml`` of an earlier sweep with other overrides aside (``multirun.<time>.yaml``),
    before this sweep writes its own; return where it went (None: nothing to keep)."""
    import time

    path = d / "multirun.yaml"
    before = _sweep_overrides(path) if path.is_file() else None
    if before is None:
        return None
    before = [o for o in before if o.split("=", 1)[0].lstrip("+~").split("/")[0] not in ignored]
    if sorted(before) == sorted(task_overrides):
        return None
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S", time.localtime(path.stat().st_mtime))
    target = d / f"multirun.{stamp}.yaml"
    n = 1
    while target.exists():
        n += 1
        target = d / f"multirun.{stamp}.{n}.yaml"
    os.replace(path, target)
    return target


def _is_job_dir(p: Path) -> bool:
    if not p.is_dir() or p.is_symlink():
        return False
    return (p / RESULT_FILE).is_file() or (p / ".hydra").is_dir() or any(p.rglob(RESULT_FILE))


def _sweep_overrides(path: Path) -> list[str] | None:
    try:
        from omegaconf import OmegaConf

        cfg = OmegaConf.load(path)
        return [str(x) for x in cfg.hydra.overrides.task]
    except Exception:
        return None


def lock(d: Path, what: str) -> None:
    """Hold an exclusive lock on directory ``d`` (see the module's docstring) until this process ends;
    raise :class:`MetaoptError` when another process holds it."""
    import fcntl

    key = str(d.resolve())
    if key in _HELD:
        return
    name = f"metaopt-{os.getuid() if hasattr(os, 'getuid') else 0}-{hashlib.sha256(key.encode()).hexdigest()[:24]}.lock"
    path = Path(tempfile.gettempdir()) / name
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    except OSError:
        return  # no lock to be had (a read-only /tmp): run unlocked
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
            os.close(fd)
            return
        try:
            pid = os.pread(fd, 32, 0).decode(errors="replace").strip()
        except OSError:
            pid = "?"
        os.close(fd)
        raise MetaoptError(
            f"{what}: another metaopt process (pid {pid or '?'}) is running into {d}; wait for it to end, "
            "or choose another directory"
        ) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, str(os.getpid()).encode(), 0)
    _HELD[key] = fd


__all__ = ["check_job_dir", "check_sweep_dir", "check_writable", "keep_other_sweep", "lock", "unwritable"]
