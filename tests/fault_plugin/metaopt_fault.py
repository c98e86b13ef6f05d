"""Fault injection for the SLURM tests: problems that misbehave on purpose.

Found through an entry point when this directory is on PYTHONPATH (the ``metaopt_fault-0.1.dist-info``
beside this file declares it, so no install is needed and SLURM jobs inherit it with the environment).

``fault`` is a sphere on [0, 1]^dim whose evaluation does what ``mode`` says:

* ``ok``: nothing special;
* ``hold``: wait while the file named by ``$METAOPT_FAULT_HOLD`` exists (at most ``seconds``);
* ``sleep``: sleep ``seconds`` per evaluation;
* ``raise``: raise RuntimeError;
* ``segfault``: kill its own process with SIGSEGV;
* ``nans``: return NaN values (not ``nan``, which Hydra reads as a float);
* ``exit0``, ``os_exit0``: end the process with ``sys.exit(0)``, ``os._exit(0)``.

``fault_hold`` is ``fault`` with ``mode=hold``, so a sweep can mix it with other problems.
``fault_artifact`` is the plain sphere of ``fault`` whose artifact hook raises (after writing a file)
when ``fail`` is true.
"""

import os
import signal
import time
from pathlib import Path

import numpy as np

from metaopt import Problem, register_problem

MODES = ("ok", "hold", "sleep", "raise", "segfault", "nans", "exit0", "os_exit0")


@register_problem("fault")
class Fault(Problem):
    """A sphere that hangs, sleeps, raises, crashes or returns NaN on purpose (tests only)."""

    def __init__(self, dim: int = 2, mode: str = "ok", seconds: float = 600.0) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        super().__init__(np.zeros(dim), np.ones(dim), x_opt=np.full(dim, 0.5), f_opt=0.0)
        self.mode = mode
        self.seconds = float(seconds)

    def _evaluate(self, X):
        if self.mode == "hold":
            hold = os.environ.get("METAOPT_FAULT_HOLD")
            end = time.monotonic() + self.seconds
            while hold and Path(hold).exists() and time.monotonic() < end:
                time.sleep(0.2)
        elif self.mode == "sleep":
            time.sleep(self.seconds)
        elif self.mode == "raise":
            raise RuntimeError("fault injected: raise")
        elif self.mode == "segfault":
            os.kill(os.getpid(), signal.SIGSEGV)
        elif self.mode == "exit0":
            raise SystemExit(0)
        elif self.mode == "os_exit0":
            os._exit(0)
        elif self.mode == "nans":
            return np.full(X.shape[0], np.nan)
        return np.sum((X - 0.5) ** 2, axis=1)


@register_problem("fault_hold")
class FaultHold(Fault):
    """``fault`` with ``mode=hold``: waits while ``$METAOPT_FAULT_HOLD`` exists."""

    def __init__(self, dim: int = 2, seconds: float = 600.0) -> None:
        super().__init__(dim=dim, mode="hold", seconds=seconds)


@register_problem("fault_artifact")
class FaultArtifact(Fault):
    """``fault`` whose artifact hook writes ``artifact.txt`` and then, with ``fail``, raises OSError."""

    def __init__(self, dim: int = 2, fail: bool = True) -> None:
        super().__init__(dim=dim, mode="ok")
        self.fail = bool(fail)

    def save_artifacts(self, record, outdir):
        path = Path(outdir) / "artifact.txt"
        path.write_text(f"f = {record.result.f}\n")
        if self.fail:
            raise OSError("fault injected: the artifact cannot be written")
        return [path]
