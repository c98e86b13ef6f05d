"""Ask/tell for libraries that own their loop (``scipy.optimize.minimize`` and friends).

The library runs in a greenlet (a coroutine with its own C stack, from the ``greenlet``
package): each objective call switches back to the run loop with its points as an
``ask``, and the matching ``tell`` switches in again with the values. Nothing runs
concurrently, so runs stay deterministic, and a round trip costs 0.5 us, against 19 us
for the same handoff through a worker thread and two queues (the design this replaced;
``python benchmarks/bench_micro_claims.py``, section 1 of
``benchmarks/results/micro_claims.md``). When the run loop stops
(budget, target, ...), :meth:`close` throws a stop signal into the library's call stack,
which unwinds it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import greenlet
import numpy as np

from metaopt.optimizer import Optimizer
from metaopt.space import FloatArray


class _StopRun(BaseException):
    """Thrown into the library's call stack to end it (BaseException: libraries that catch
    ``Exception`` around the objective must not swallow it)."""


class LibraryLoopOptimizer(Optimizer):
    """Base class: implement ``_run_library(evaluate)``.

    ``evaluate(X: (k, d)) -> (k,)`` (or ``(k, m)`` residuals for optimisers with
    ``wants_residuals``) suspends the library until the run loop has the values.
    ``_run_library`` may loop (restarts) until the run loop stops it; if it returns, the
    optimiser reports ``stop() == "library finished"``. An exception it raises reaches
    the caller of ``setup``/``tell``.
    """

    _library: greenlet.greenlet | None = None

    def _run_library(self, evaluate: Callable[[FloatArray], FloatArray]) -> None:
        raise NotImplementedError

    # -- Optimizer hooks ---------------------------------------------------------------
    def _setup(self) -> None:
        self.close()
        self._library = greenlet.greenlet(self._library_main)
        self._pending: tuple[str, Any] = self._library.switch()

    def _ask(self) -> FloatArray:
        kind, payload = self._pending
        if kind != "ask":
            raise RuntimeError(f"{type(self).__name__}: the library has finished; check stop() before ask()")
        return np.asarray(payload, dtype=float)

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        self._resume(f)

    def _tell_residuals(self, X: FloatArray, f: FloatArray, R: FloatArray) -> None:
        self._resume(R)

    def stop(self) -> str | None:
        return "library finished" if self._pending[0] == "done" else None

    def close(self) -> None:
        library, self._library = self._library, None
        if library is not None and not library.dead:
            library.throw(_StopRun)

    # -- the library's side ----------------------------------------------------------------
    def _resume(self, values: FloatArray) -> None:
        assert self._library is not None
        self._pending = self._library.switch(values)

    def _evaluate_in_library(self, X: FloatArray) -> FloatArray:
        assert self._library is not None and self._library.parent is not None
        return np.asarray(self._library.parent.switch(("ask", np.array(X, dtype=float, ndmin=2))))

    def _library_main(self) -> tuple[str, Any]:
        try:
            self._run_library(self._evaluate_in_library)
        except _StopRun:
            return ("stopped", None)
        return ("done", None)
