# @package _global_
# Tune the paper's HOD: its strength S of the disintegrating force (optimizer.strength, Eq. 23; the
# paper: "one of 1e-4 ... 100 as suitable") by metaopt's optuna sweeper
# (hydra_plugins/metaopt_optuna, pip install "metaopt[tune]"), TPE sampler with a fixed seed.
# One trial = one value of S run on every instance of the training set below (tune:, metaopt/tuning.py),
# scored by the mean over the runs of log10(f - f_opt + 1e-8), lower is better.
#   python -m metaopt experiment=tune_hod
#   python -m metaopt experiment=tune_hod hydra.sweeper.n_trials=12 budget=3000   # a quick look
# The study: <sweep dir>/study.db (cut by Ctrl-C or a kill? the same command resumes it; optuna-dashboard
# sqlite:///<sweep dir>/study.db shows it). The best S: <sweep dir>/optimization_results.yaml; a trial's
# score and runs: <sweep dir>/<trial>/tuning.json and one directory per run beside it. benchmarks/bench_tuning.py runs this and evaluates the tuned S
# against the default on held-out instances (other shifts, other functions, 20-D).
defaults:
  - override /optimizer: hod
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
    dir: multirun/tune_hod
  job:
    config:
      override_dirname:
        exclude_keys: [progress, strict, job_timeout, blas_threads, hydra.sweep.dir, hydra.run.dir, hydra/launcher, hydra.launcher.n_jobs,
                       experiment, hydra.sweeper.n_trials, hydra.sweeper.sampler.seed]
  sweeper:
    direction: minimize
    study_name: tune_hod
    n_trials: 24
    n_jobs: 2  # trials per batch, run in parallel by the launcher
    timeout: null  # seconds for the whole study (this run asks no new trial after it); n_trials is the study's total
    sampler:  # optuna.samplers.TPESampler
      seed: 1
      n_startup_trials: 8
    params:
      optimizer.strength: tag(log, interval(1e-4, 100))
