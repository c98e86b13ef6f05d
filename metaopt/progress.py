"""Progress of what takes long: a bar for one run, ``k/N`` lines for a sweep's phases.

:func:`progress_bar` is a :func:`metaopt.minimize` callback: tqdm on stderr, shown only when
stderr is a terminal and only once the run has taken about a second; log records are routed
through tqdm meanwhile so Hydra's log lines are not garbled by the bar.

:class:`Progress` prints ``what: k/N [elapsed, ~left]`` lines on stderr for a phase of ``N``
steps (composing a sweep's jobs, drawing a report's figures), so that no phase is silent for
more than a few seconds; :func:`watch_files` does it from a thread for steps that happen in
other processes (a sweep's jobs, each done when its ``result.json`` is written).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:
    from metaopt.minimize import Callback, RunState

EVERY_ENV = "METAOPT_PROGRESS_EVERY"
"""Seconds between two progress lines (default :data:`EVERY`; 0: a line at each step, as the tests use)."""
EVERY = 4.0  # under the 5 s a phase may stay silent
QUIET_MAX = 60.0  # while nothing advances, the repeated line's interval doubles up to this


def _every() -> float:
    try:
        return max(0.0, float(os.environ.get(EVERY_ENV, EVERY)))
    except ValueError:
        return EVERY


def duration(seconds: float) -> str:
    """``0:42``, ``3:05``, ``1:02:09`` (as the SLURM launcher's lines)."""
    m, s = divmod(round(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """``what: k/N [elapsed, ~left]`` lines for a phase of ``total`` steps: the first once the phase has
    taken ``every`` seconds, then at most one per ``every`` seconds, and the last (``N/N``) when any was
    printed. ``left`` extrapolates the steps done in this phase (``start`` of them were done before it)."""

    def __init__(
        self, what: str, total: int, *, start: int = 0, every: float | None = None, stream: TextIO | None = None
    ) -> None:
        self.what, self.total, self.start, self.k = what, total, start, start
        self.every = _every() if every is None else every
        self.stream = stream
        self.t0 = self.last = time.monotonic()
        self.printed = 0

    def line(self) -> str:
        elapsed = time.monotonic() - self.t0
        text = f"{self.what}: {self.k}/{self.total} [{duration(elapsed)} elapsed"
        if 0 < self.k - self.start and self.k < self.total:
            left = elapsed / (self.k - self.start) * (self.total - self.k)
            text += f", ~{duration(left)} left"
        return text + "]"

    def emit(self) -> None:
        print(self.line(), file=self.stream or sys.stderr, flush=True)
        self.last = time.monotonic()
        self.printed += 1

    def step(self, k: int | None = None) -> None:
        """One more step done (or ``k`` in all); a line if ``every`` seconds passed since the last."""
        self.k = self.k + 1 if k is None else k
        if time.monotonic() - self.last >= self.every and self.k < self.total:
            self.emit()

    def close(self) -> None:
        """The ``N/N`` line, when the phase printed any."""
        if self.printed or time.monotonic() - self.t0 >= self.every:
            self.emit()


@contextlib.contextmanager
def watch_files(what: str, files: Sequence[Path] | tuple[Path, str, int], poll_s: float = 0.5) -> Iterator[Progress]:
    """:class:`Progress` of ``files`` written (created, or rewritten since the watch began: a skipped job's
    ``result.json`` is touched), from a thread while the body runs; ``files`` may be ``(root, name, total)``:
    the files of that name anywhere below ``root``, ``total`` of them expected (job directories that only the
    launcher can name). A line when the count changed and ``every`` seconds passed; while it does not
    change, again after 5 s, then at doubling intervals."""

    def current() -> Sequence[Path]:
        if isinstance(files, tuple):
            root, name, _ = files
            return list(Path(root).rglob(name))
        return files

    before = {p: _mtime(p) for p in current()}
    progress = Progress(what, files[2] if isinstance(files, tuple) else len(files))
    stop = threading.Event()

    def count() -> int:
        return sum(1 for p in current() if (m := _mtime(p)) is not None and m != before.get(p))

    def run() -> None:
        quiet = 5.0
        while not stop.wait(poll_s):
            k = count()
            since = time.monotonic() - progress.last
            if k != progress.k and since >= progress.every:
                progress.k, quiet = k, 5.0
                progress.emit()
            elif since >= max(quiet, progress.every):  # nothing advanced: still say where it is
                progress.k, quiet = k, min(2 * quiet, QUIET_MAX)
                progress.emit()

    thread = threading.Thread(target=run, name="metaopt-progress", daemon=True)
    thread.start()
    try:
        yield progress
    finally:
        stop.set()
        thread.join()
        progress.k = count()
        progress.close()  # the N/N line, as every phase ends: when any was printed or the phase took `every`


def _mtime(path: Path) -> int | None:
    try:
        return path.stat().st_mtime_ns
    except OSError:
        return None


@contextlib.contextmanager
def progress_bar(total: int, desc: str, enabled: bool = True) -> Iterator[Callback | None]:
    """Yield a callback that advances a bar to ``n_evals``; ``None`` when disabled."""
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm
    from tqdm.contrib.logging import logging_redirect_tqdm

    bar = tqdm(total=total, desc=desc, unit="eval", delay=1.0, file=sys.stderr, leave=False, dynamic_ncols=True)

    def update(state: RunState) -> None:
        bar.update(state.n_evals - bar.n)
        bar.set_postfix_str(f"best={state.best_f:.6g}", refresh=False)

    with logging_redirect_tqdm():
        try:
            yield update
        finally:
            bar.close()


__all__ = ["EVERY_ENV", "Progress", "duration", "progress_bar", "watch_files"]
