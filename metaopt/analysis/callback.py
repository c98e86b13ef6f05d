"""Hydra callback: build the benchmark report when a multirun sweep ends.

It is configured in ``conf/hydra/callbacks/report.yaml`` and on by default: the defaults list
of ``conf/config.yaml`` holds ``- override hydra/callbacks: report`` (Hydra already has a
``hydra/callbacks`` default, hence ``override``); ``~hydra/callbacks`` on the command line turns
it off. The report goes to ``<hydra.sweep.dir>/report``. A failure to build it is logged as a warning
and never fails the sweep: the results are already on disk and ``python -m metaopt.report``
rebuilds the report from them.

The callback only builds the report: whether the sweep failed (the line ``N of M jobs failed``
and exit code 1) is decided by :mod:`metaopt.outcome` from the sweep's run records, with the
report on or off.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from metaopt.outcome import SweepOutcome, SweepWatch, sweep_dir_of

log = logging.getLogger(__name__)


class ReportCallback(Callback):
    """Build the report in the sweep directory after all jobs of a multirun returned.

    Parameters
    ----------
    out
        Output directory; relative paths are taken inside the sweep directory. Default ``report``.
    latex
        Also write the main tables as LaTeX.
    targets
        Target errors dF of the fixed-target view (default 1e2 ... 1e-8).
    formats
        Figure formats among ``png``, ``svg``, ``pdf`` (a list or a comma-separated string;
        default ``png`` and ``pdf``).
    dpi
        Resolution of the PNG figures (default 150).
    tie_floor
        Final errors below it count as equal in rankings and tests (default 1e-8).
    ioh
        Also export the runs in IOHprofiler's format into this directory (relative paths
        inside the sweep directory); ``None``: no export.
    """

    def __init__(
        self,
        out: str = "report",
        latex: bool = False,
        targets: Sequence[float] | None = None,
        formats: Sequence[str] | str | None = None,
        dpi: int | None = None,
        tie_floor: float | None = 1e-8,
        ioh: str | None = None,
    ) -> None:
        self.out = out
        self.latex = latex
        self.targets = targets
        self.formats = formats
        self.dpi = dpi
        self.tie_floor = tie_floor
        self.ioh = ioh

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._build_report(config)

    def _build_report(self, config: DictConfig) -> None:
        try:
            from metaopt.analysis.build import DEFAULT_DPI, DEFAULT_FORMATS, build_report  # not at import: see above
            from metaopt.analysis.metrics import DEFAULT_TARGETS

            sweep = Path(str(config.hydra.sweep.dir))
            targets = tuple(float(t) for t in self.targets) if self.targets else DEFAULT_TARGETS
            formats = self.formats.split(",") if isinstance(self.formats, str) else self.formats
            rep = build_report(
                sweep,
                sweep / self.out,
                targets=targets,
                latex=bool(self.latex),
                formats=[str(f) for f in formats] if formats else DEFAULT_FORMATS,
                dpi=int(self.dpi) if self.dpi else DEFAULT_DPI,
                tie_floor=float(self.tie_floor) if self.tie_floor is not None else None,
                ioh=sweep / self.ioh if self.ioh else None,
            )
            log.info("benchmark report written to %s", rep.markdown)
        except Exception as exc:  # a report must never fail a finished sweep
            log.warning(
                "could not build the benchmark report (%s: %s); rebuild it with python -m metaopt.report",
                type(exc).__name__,
                exc,
            )


class OutcomeCallback(Callback):
    """The outcome of a sweep that Hydra's own entry point runs (``hydra.main``: the command line's
    ``--config-path``), which keeps the sweeper's return to itself: the records of the sweep
    directory written since the sweep started. The command line adds it to such a sweep only, and
    ends the process as :data:`OUTCOMES` says once Hydra returned (Hydra calls the callbacks' ends in
    reverse: exiting here would skip the report)."""

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        self.watch = SweepWatch(lambda: sweep_dir_of(config))

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        watch = getattr(self, "watch", None)
        if watch is not None:
            OUTCOMES.append(watch.outcome(None))


OUTCOMES: list[SweepOutcome] = []  # the outcomes OutcomeCallback saw in this process, oldest first

__all__ = ["OUTCOMES", "OutcomeCallback", "ReportCallback"]
