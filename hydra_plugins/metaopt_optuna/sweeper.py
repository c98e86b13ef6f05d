"""Makes Hydra's plugin scan find the sweeper (the scan skips ``_sweeper``, where its code is, and
registers the class it finds here under its own name, ``hydra_plugins.metaopt_optuna._sweeper.OptunaSweeper``).
Nothing here imports optuna: Hydra scans plugins at every start."""

from hydra_plugins.metaopt_optuna._sweeper import OptunaSweeper

__all__ = ["OptunaSweeper"]
