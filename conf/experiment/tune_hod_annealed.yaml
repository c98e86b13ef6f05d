# @package _global_
# Tune the annealed HOD variant (NOT the paper's, metaopt/optimizers/hod_annealed.py): its start and end
# strengths S_0, S_end (optimizer.strength, optimizer.strength_end) and the width tau of its rank-gap
# kernel, by metaopt's optuna sweeper
# (hydra_plugins/metaopt_optuna, pip install "metaopt[tune]"), TPE sampler with a fixed seed, on the training set of tune_hod.yaml.
# One trial = one setting run on every training instance (tune:, metaopt/tuning.py), scored by the mean
# over the runs of log10(f - f_opt + 1e-8), lower is better.
#   python -m metaopt experiment=tune_hod_annealed
# The study: <sweep dir>/study.db (cut by Ctrl-C or a kill? the same command resumes it). The best setting:
# <sweep dir>/optimization_results.yaml; held-out evaluation: benchmarks/bench_tuning.py.
defaults:
  - override /optimizer: hod_annealed
  - override /hydra/sweeper: metaopt_optuna  # hydra_plugins/metaopt_optuna: pip install "metaopt[tune]"

budget: 10000
job_timeout: 1800
polish: null          # the optimisers alone: an experiment that compares optimisers compares them, not optimiser + LM
progress: false
tune:  # the training set: shifted standard functions, 10-D, shifts (instances) 1 and 2, one optimiser seed
  problems: [sphere, ellipsoid, rastrigin, rosenbrock, ackley, griewank]
  params: {dim: 10}
  instances: [1, 2]
  seeds: [0]
hydra:
  mode: MULTIRUN  # a sweep: runs as one without -m too
  sweep:
    dir: multirun/tune_hod_annealed
  job:
    config:
      override_dirname:
        exclude_keys: [progress, strict, job_timeout, blas_threads, hydra.sweep.dir, hydra.run.dir, hydra/launcher, hydra.launcher.n_jobs,
                       experiment, hydra.sweeper.n_trials, hydra.sweeper.sampler.seed]
  sweeper:
    direction: minimize
    study_name: tune_hod_annealed
    n_trials: 30
    n_jobs: 2  # trials per batch, run in parallel by the launcher
    timeout: null  # seconds for the whole study (this run asks no new trial after it); n_trials is the study's total
    sampler:  # optuna.samplers.TPESampler
      seed: 1
      n_startup_trials: 10
    params:
      optimizer.strength: tag(log, interval(1e-3, 10))
      optimizer.strength_end: tag(log, interval(1e-10, 1e-2))
      optimizer.tau: interval(0.05, 1.0)
