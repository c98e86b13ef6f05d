# @package _global_
# The standard-function suite: every shifted function at 10 and 30 dimensions, 15 seeds,
# every registered optimiser (lm is left out: it needs a least-squares problem; ng is the
# generic nevergrad adapter, run here through its named presets).
#   python -m metaopt -m +experiment=standard_suite
#   python -m metaopt.report multirun/standard_suite      # rebuild the tables later
budget: 20000
job_timeout: 1800
polish: null          # the optimisers alone: an experiment that compares optimisers compares them, not optimiser + LM
progress: false
hydra:
  mode: MULTIRUN  # a sweep: runs as one without -m too
  sweep:
    dir: multirun/standard_suite
  sweeper:
    params:
      problem: sphere,ellipsoid,bent_cigar,rastrigin,rosenbrock,ackley,griewank,schwefel,styblinski_tang
      problem.dim: 10,30
      optimizer: pso,hod,hod_adaptive,hod_annealed,random_search,pyswarms_gbest,pyswarms_lbest,ng_cma,ng_de,ng_pso,ng_oneplusone,ng_ngopt,pymoo_ga,pymoo_de,pymoo_pso,pymoo_cmaes,nelder_mead,lbfgsb,scipy_de,dual_annealing
      seed: range(15)
