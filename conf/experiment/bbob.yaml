# @package _global_
# COCO's bbob suite as COCO runs it: the 24 functions x instances 1-15 x dimensions 2, 3, 5, 10, 20, one run per
# instance, the budget in evaluations per dimension (budget_per_dim x dim), for the optimiser(s) chosen on the
# command line. Each job writes COCO's data into <job dir>/coco (problems/bbob.py); needs pip install "metaopt[coco]".
#   python -m metaopt +experiment=bbob optimizer=pso,ng_cma
#   python -m metaopt.coco multirun/bbob        # cocopp's output beside best-2009, and the aRT/ECDF table against it
# The metaopt report at the end ranks the optimisers with COCO's 51 targets (1e2 ... 1e-8).
budget_per_dim: 1000
budget: ${metaopt_times:${budget_per_dim},${problem.dim}}
job_timeout: 1800
polish: null          # the optimisers alone, as COCO benchmarks them
progress: false
defaults:
  - override /problem: bbob
hydra:
  mode: MULTIRUN  # a sweep: runs as one without -m too
  sweep:
    dir: multirun/bbob
  sweeper:
    params:
      problem.dim: 2,3,5,10,20        # first: the dimensions run in turn (an interrupted sweep has whole dimensions)
      problem.function: range(1,25)
      problem.instance: range(1,16)
      seed: "0"       # COCO: one run per instance; the instances are the repetitions
