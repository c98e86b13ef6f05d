# SLURM clusters: python -m metaopt -m hydra/launcher=slurm hydra.launcher.partition=NAME ...
# metaopt's launcher (hydra_plugins/metaopt_slurm, on submitit): submits only the jobs whose
# result.json is missing, records a job that SLURM kills as failed, prints k/N done lines.
# Keep the submitting process alive until the sweep ends (tmux, screen or nohup).
# Change any setting on the command line, e.g. hydra.launcher.partition=short
# hydra.launcher.account=proj42 'hydra.launcher.setup=["module load python/3.11"]'.
defaults:
  - metaopt_slurm

name: metaopt
timeout_min: null     # minutes; null: job_timeout (auto = 3600 s) + startup_s + signal_delay_s
signal_delay_s: 60    # SLURM's USR2 warning, seconds before its time limit
startup_s: 120        # seconds a job needs beyond job_timeout (imports, config, writing the result)
cpus_per_task: 1
mem_gb: 4
nodes: 1
tasks_per_node: 1
array_parallelism: 256
partition: null       # the cluster's default partition
account: null         # sbatch --account, where the cluster bills projects
setup: null           # shell lines run before the job in its batch script (module load, source venv/bin/activate)
poll_s: 30            # longest wait between two squeue polls
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
