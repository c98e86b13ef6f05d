"""The ``metaopt_optuna`` sweeper config (``hydra.sweeper`` of ``hydra/sweeper=metaopt_optuna``).

Hydra imports this module at start-up (plugin discovery), so it stays light: no optuna here.
"""

# no ``from __future__ import annotations``: Hydra's plugin scan runs this module before it is in
# sys.modules, where dataclasses would look string annotations up

from dataclasses import dataclass, field
from typing import Any, Dict, Optional  # noqa: UP035 (see the note on annotations above)

from hydra.core.config_store import ConfigStore


def _tpe() -> Dict[str, Any]:  # noqa: UP006
    return {"_target_": "optuna.samplers.TPESampler", "seed": 0}


@dataclass
class OptunaSweeperConf:
    """A study of ``n_trials`` trials (in total, over every run of the same command into the same sweep
    directory), asked ``n_jobs`` at a time and launched as one batch by ``hydra/launcher``; ``timeout``:
    seconds after which this run asks for no new trial (read after each batch: one batch at least). The
    study is kept in ``<hydra.sweep.dir>/study.db`` under ``study_name``. ``params``: the search space, in
    the override grammar of Hydra's optuna sweeper (``tag(log, interval(1e-4, 100))``, ``interval(0, 1)``,
    ``choice(a, b)``, ``range(1, 10)``). ``sampler``: an optuna sampler to instantiate (TPE, seeded, by
    default)."""

    _target_: str = "hydra_plugins.metaopt_optuna._sweeper.OptunaSweeper"
    _recursive_: bool = False  # the sampler is made by the sweeper, its seed offset on a resumed study
    study_name: str = "metaopt"
    direction: str = "minimize"
    n_trials: int = 20
    timeout: Optional[float] = None  # noqa: UP045 (see the note on annotations above)
    n_jobs: int = 1
    sampler: Dict[str, Any] = field(default_factory=_tpe)  # noqa: UP006
    params: Optional[Dict[str, str]] = None  # noqa: UP006, UP045


ConfigStore.instance().store(group="hydra/sweeper", name="metaopt_optuna", node=OptunaSweeperConf, provider="metaopt")
