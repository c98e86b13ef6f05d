"""The Hydra callback of the paper-tables sweep: :mod:`problems.imu.tables` when the multirun ends.

Only ``conf/experiment/paper_tables.yaml`` refers to it (``hydra.callbacks.paper_tables._target_``);
it is kept apart so that the tables, and everything else under ``problems/imu/``, import no Hydra.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

from problems.imu.tables import DEFAULT_OUT, build_tables

log = logging.getLogger("problems.imu.tables")  # the tables' logger, as before the callback moved here


class PaperTablesCallback(Callback):
    """Build the paper's tables in ``<sweep dir>/<out>`` when a multirun ends (never fails the sweep).

    Register under ``hydra.callbacks`` (``conf/experiment/paper_tables.yaml`` does).
    """

    def __init__(self, out: str = DEFAULT_OUT) -> None:
        self.out = out

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        sweep = Path(str(config.hydra.sweep.dir))
        try:
            files = build_tables(sweep, sweep / self.out)
            log.info("paper tables written to %s", files[0])
        except Exception as exc:  # the results are on disk; python -m problems.imu.tables rebuilds the tables
            log.warning(
                "could not build the paper tables (%s: %s); rebuild them with python -m problems.imu.tables %s",
                type(exc).__name__,
                exc,
                sweep,
            )


__all__ = ["PaperTablesCallback"]
