# @package _global_
# A quick look at COCO's bbob suite (a couple of minutes on one core): 6 functions, one from each group and f1,
# instances 1-3, 2-D and 5-D, 100 evaluations per dimension, pso and random_search (override optimizer= to change).
#   python -m metaopt +experiment=bbob_quick
#   python -m metaopt.coco multirun/bbob_quick
budget_per_dim: 100
budget: ${metaopt_times:${budget_per_dim},${problem.dim}}
job_timeout: 600
polish: null
progress: false
defaults:
  - override /problem: bbob
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/bbob_quick
  sweeper:
    params:
      optimizer: pso,random_search
      problem.function: 1,3,8,10,15,21
      problem.instance: 1,2,3
      problem.dim: 2,5
      seed: "0"
