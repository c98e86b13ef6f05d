"""A progress bar for long runs, as a :func:`metaopt.minimize` callback.

tqdm on stderr, shown only when stderr is a terminal and only once the run has taken
about a second; log records are routed through tqdm meanwhile so Hydra's log lines
are not garbled by the bar.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from metaopt.minimize import Callback, RunState


@contextlib.contextmanager
def progress_bar(total: int, desc: str, enabled: bool = True) -> Iterator[Callback | None]:
    """Yield a callback that advances a bar to ``n_evals``; ``None`` when disabled."""
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    bar = tqdm(total=total, desc=desc, unit="eval", delay=1.0, file=sys.stderr, leave=False, dynamic_ncols=True)

    def update(state: RunState) -> None:
        bar.update(state.n_evals - bar.n)
        bar.set_postfix_str(f"best={state.best_f:.6g}", refresh=False)

    with logging_redirect_tqdm():
        try:
            yield update
        finally:
            bar.close()
