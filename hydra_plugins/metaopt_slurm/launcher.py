"""Makes Hydra's plugin scan find the launcher: the scan skips ``_launcher``, where its code is
(so the scan, which re-executes the modules it visits, leaves that one alone), but registers the
class it finds here under its own name, ``hydra_plugins.metaopt_slurm._launcher.MetaoptSlurmLauncher``."""

try:
    from hydra_plugins.metaopt_slurm._launcher import MetaoptSlurmLauncher
except ImportError:  # without the slurm extra there is no launcher (metaopt.cli.check says which extra)
    pass
else:
    __all__ = ["MetaoptSlurmLauncher"]
