"""A report build that is never silent: a line on stderr at least every few seconds, whatever it is doing.

:class:`Heartbeat` is the stream the report's :class:`~metaopt.progress.Progress` lines go through, so it
knows when the last line was printed; while a phase prints nothing (importing pandas, scipy and
matplotlib; the statistics; one slow figure), a thread says which phase runs and for how long.
"""

from __future__ import annotations

import sys
import threading
import time
from types import TracebackType
from typing import TextIO

from metaopt.progress import EVERY, Progress, duration


class Heartbeat:
    """``what: phase [elapsed]`` on ``stream`` (stderr) whenever nothing was written for ``every`` seconds.

    Pass it as the ``stream`` of the phase's :class:`~metaopt.progress.Progress` lines (and set
    :attr:`progress` to say which step runs); set :attr:`phase` as the work moves on. Use it as a
    context manager: the thread runs inside the ``with`` block.
    """

    def __init__(self, what: str, phase: str, *, every: float = EVERY, stream: TextIO | None = None) -> None:
        self.what, self.phase, self.every = what, phase, every
        self._stream = stream
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.progress: Progress | None = None  # while set, the heartbeat says which of its steps runs
        self.t0 = self.last = time.monotonic()

    @property
    def stream(self) -> TextIO:
        return self._stream or sys.stderr

    def write(self, text: str) -> int:
        with self._lock:
            self.last = time.monotonic()
            return self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()

    def beat(self) -> None:
        """The ``what: phase [elapsed]`` line (or which step of :attr:`progress` runs), now."""
        p = self.progress
        if p is not None and p.k < p.total:  # not a k/N line: those count the steps done, one line per step
            elapsed = duration(time.monotonic() - self.t0)
            print(f"{self.what}: drawing figure {p.k + 1} of {p.total} [{elapsed} elapsed]", file=self, flush=True)
            return
        print(f"{self.what}: {self.phase} [{duration(time.monotonic() - self.t0)} elapsed]", file=self, flush=True)

    def _run(self) -> None:
        while not self._stop.wait(0.2):
            if time.monotonic() - self.last >= self.every:
                self.beat()

    def __enter__(self) -> Heartbeat:
        self._thread = threading.Thread(target=self._run, name="metaopt-report-heartbeat", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


__all__ = ["Heartbeat"]
