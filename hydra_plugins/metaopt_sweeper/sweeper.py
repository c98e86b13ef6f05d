"""Makes Hydra's plugin scan find the sweeper: the scan skips ``_sweeper``, where its code (and the
cache of composed configs) is, so the scan, which re-executes the modules it visits, leaves that
module's state alone, but registers the class it finds here under its own name,
``hydra_plugins.metaopt_sweeper._sweeper.MetaoptSweeper``."""

from hydra_plugins.metaopt_sweeper._sweeper import MetaoptSweeper

__all__ = ["MetaoptSweeper"]
