"""The ``metaopt_sweeper`` sweeper config: Hydra's basic sweeper's settings plus ``reuse_compositions``.

Hydra imports this module at start-up (plugin discovery), so it stays light.
"""

# no ``from __future__ import annotations``: Hydra's plugin scan runs this module before it is in
# sys.modules, where dataclasses would look string annotations up

from dataclasses import dataclass
from typing import Dict, Optional  # noqa: UP035 (see the note on annotations above)

from hydra.core.config_store import ConfigStore


@dataclass
class MetaoptSweeperConf:
    """``hydra.sweeper`` of ``hydra/sweeper=metaopt``: the basic sweeper's ``max_batch_size`` and
    ``params``; ``reuse_compositions: false`` composes every job's config in full, twice, as Hydra's does."""

    _target_: str = "hydra_plugins.metaopt_sweeper._sweeper.MetaoptSweeper"
    max_batch_size: Optional[int] = None  # noqa: UP045 (see the note on annotations above)
    params: Optional[Dict[str, str]] = None  # noqa: UP006, UP045
    reuse_compositions: bool = True


ConfigStore.instance().store(group="hydra/sweeper", name="metaopt_sweeper", node=MetaoptSweeperConf, provider="metaopt")
