"""The ``metaopt_slurm`` launcher config: submitit's SLURM settings plus metaopt's time and progress ones.

Hydra imports this module at start-up (plugin discovery), so it stays light.
"""

# no ``from __future__ import annotations``: Hydra's plugin scan runs this module before it is in
# sys.modules, where dataclasses would look string annotations up

from dataclasses import dataclass
from typing import Optional

from hydra.core.config_store import ConfigStore

try:
    from hydra_plugins.hydra_submitit_launcher.config import SlurmQueueConf
except ImportError:  # without the slurm extra: hydra/launcher=slurm composes, and the command check names the extra
    SlurmQueueConf = object

SLURM_EXTRA_MISSING = "hydra/launcher=slurm needs the slurm extra: pip install 'metaopt[slurm]'"


@dataclass
class MetaoptSlurmConf(SlurmQueueConf):
    """``hydra.launcher`` of ``hydra/launcher=slurm``.

    ``timeout_min`` null (the default): SLURM's time limit is derived from the jobs'
    ``job_timeout`` (``auto`` = 3600 s in a sweep) plus ``startup_s`` and ``signal_delay_s``.
    Set it (minutes) to fit a partition's limit instead: ``job_timeout=auto`` then becomes
    ``timeout_min*60 - startup_s - signal_delay_s``, and an explicit ``job_timeout`` that does not
    fit is an error before anything is submitted.
    """

    _target_: str = "hydra_plugins.metaopt_slurm._launcher.MetaoptSlurmLauncher"
    timeout_min: Optional[int] = None  # noqa: UP045 (see the note on annotations above)
    name: str = "metaopt"
    # seconds SLURM sends USR2 before its time limit (submitit's warning); within the margin
    signal_delay_s: int = 60
    # seconds a job needs beyond job_timeout: interpreter and imports, config, writing the result
    startup_s: int = 120
    # the longest wait between two queue polls (squeue), seconds; results are looked for every 2 s
    poll_s: float = 30.0


if SlurmQueueConf is object:  # submitit's settings unknown: any key, the launcher refused before it starts
    ConfigStore.instance().store(
        group="hydra/launcher", name="metaopt_slurm", node={"_target_": MetaoptSlurmConf._target_}, provider="metaopt"
    )
else:
    ConfigStore.instance().store(
        group="hydra/launcher", name="metaopt_slurm", node=MetaoptSlurmConf(), provider="metaopt"
    )
