"""metaopt's SLURM launcher for Hydra (``hydra/launcher=slurm``), found by Hydra's plugin discovery.

:mod:`.config` registers the ``metaopt_slurm`` launcher config; :mod:`.launcher` is the launcher,
a :class:`hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher` that submits only
the missing jobs, derives SLURM's time limit from ``job_timeout``, shows progress, and records a
job that SLURM killed as failed instead of ending the sweep.
"""
