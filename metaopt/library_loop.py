"""Ask/tell for libraries that own their loop (``scipy.optimize.minimize`` and friends).

The library runs in a worker thread and calls an objective; each call hands its points
to the main thread as an ``ask`` and blocks until the matching ``tell``. Exactly one of
the two threads runs at any time, so runs stay deterministic. When the run loop stops
(budget, target, ...), :meth:`close` wakes the worker with a stop signal that unwinds
the library's call stack.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from metaopt.optimizer import Optimizer
from metaopt.space import FloatArray


class _StopRun(BaseException):
    """Raised inside the library's call stack to end the worker (BaseException: libraries
    that catch ``Exception`` around the objective must not swallow it)."""


class LibraryLoopOptimizer(Optimizer):
    """Base class: implement ``_run_library(evaluate)``.

    ``evaluate(X: (k, d)) -> (k,)`` (or ``(k, m)`` residuals for optimisers with
    ``wants_residuals``) blocks until the run loop has the values. ``_run_library`` may
    loop (restarts) until ``evaluate`` stops it; if it returns, the optimiser reports
    ``stop() == "library finished"``.
    """

    _thread: threading.Thread | None = None

    def _run_library(self, evaluate: Callable[[FloatArray], FloatArray]) -> None:
        raise NotImplementedError

    # -- Optimizer hooks ---------------------------------------------------------------
    def _setup(self) -> None:
        self.close()
        self._requests: queue.Queue[tuple[str, Any]] = queue.Queue(maxsize=1)
        self._replies: queue.Queue[Any] = queue.Queue(maxsize=1)
        self._thread = threading.Thread(target=self._worker, name=f"metaopt-{self.name}", daemon=True)
        self._thread.start()
        self._pending = self._requests.get()
        self._raise_if_failed()

    def _ask(self) -> FloatArray:
        kind, payload = self._pending
        if kind != "ask":
            raise RuntimeError(f"{type(self).__name__}: the library has finished; check stop() before ask()")
        return np.asarray(payload, dtype=float)

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        self._reply(f)

    def _tell_residuals(self, X: FloatArray, f: FloatArray, R: FloatArray) -> None:
        self._reply(R)

    def stop(self) -> str | None:
        return "library finished" if self._pending[0] == "done" else None

    def close(self) -> None:
        thread = self._thread
        if thread is None:
            return
        self._thread = None
        if thread.is_alive():
            self._replies.put(_StopRun)
            thread.join(timeout=10)

    # -- worker side ---------------------------------------------------------------------
    def _reply(self, values: FloatArray) -> None:
        self._replies.put(values)
        self._pending = self._requests.get()
        self._raise_if_failed()

    def _raise_if_failed(self) -> None:
        kind, payload = self._pending
        if kind == "error":
            raise payload

    def _evaluate_in_worker(self, X: FloatArray) -> FloatArray:
        self._requests.put(("ask", np.array(X, dtype=float, ndmin=2)))
        reply = self._replies.get()
        if reply is _StopRun:
            raise _StopRun
        return np.asarray(reply)

    def _worker(self) -> None:
        try:
            self._run_library(self._evaluate_in_worker)
        except _StopRun:
            return
        except Exception as exc:  # handed to the main thread, raised from tell()/setup()
            self._requests.put(("error", exc))
            return
        self._requests.put(("done", None))
