# SLURM clusters through submitit: python -m metaopt -m hydra/launcher=slurm ...
# Adjust partition, time and resources to your cluster (hydra.launcher.partition=...).
defaults:
  - submitit_slurm

timeout_min: 120
cpus_per_task: 1
mem_gb: 4
nodes: 1
tasks_per_node: 1
array_parallelism: 256
partition: null
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
