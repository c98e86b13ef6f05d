# metaopt: one job = one problem, one optimizer, one seed, one evaluation budget.
#   python -m metaopt problem=imu_accel optimizer=hod seed=1 budget=20000
#   python -m metaopt -m optimizer=pso,hod problem=rastrigin,sphere seed='range(10)'
#   python -m metaopt experiment=paper_tables budget=2000   # a prepared sweep (conf/experiment): no -m needed
#   python -m metaopt --help     # problems, optimizers, experiments, settings; --config-dir DIR for your own configs
defaults:
  - problem: rastrigin
  - optimizer: pso
  - _self_
  - override hydra/launcher: local    # sweeps run in parallel; hydra/launcher=slurm for a cluster
  - override hydra/callbacks: report  # a sweep ends with ranking tables and plots in <sweep dir>/report
  - override hydra/job_logging: metaopt  # <run dir>/metaopt.log only when the job logs something
  - override hydra/hydra_logging: metaopt  # Hydra's, without the report figures' font chatter

seed: 0               # non-negative integer; the only source of randomness of the run
budget: 10000         # exact number of objective evaluations
space: unit           # unit: the optimizer searches [0,1]^d mapped onto the box; native: the box itself
target: null          # stop once f <= target
max_iterations: null  # stop after this many ask/tell rounds
stagnation: null      # stop after this many rounds without improvement
time_limit: null      # seconds
polish: auto          # a local solver run after the optimizer from its best point: lm, null (none), or auto:
                      # lm for a problem that asks for it (the IMU calibrations) after an optimizer that is
                      # not itself a local solver (metaopt/polish.py)
polish_budget: 2000   # evaluations for the polish, on top of budget
progress: true        # a progress bar on stderr (only on a terminal, after about a second)
strict: false         # exit 3 when the problem's own quality check fails (an IMU calibration not at the noise floor)
blas_threads: 1       # BLAS threads per job (small products on many threads are slower; null: library default)
job_timeout: auto     # seconds: the job runs in a child process cut after this long; null: in-process;
                      # auto: in-process for a single run, 3600 s for each job of a sweep
tune: null            # a problem set: the job runs the optimizer on each and returns one score, for
                      # hydra/sweeper=metaopt_optuna to tune it (metaopt/tuning.py, conf/experiment/tune_hod.yaml)

hydra:
  run:
    # named by the configs chosen (problem=imu_gyro_gravity: ..._imu_gyro_gravity_lm_s0), not the plugins they set
    dir: outputs/${now:%Y-%m-%d_%H-%M-%S}_${hydra.runtime.choices.problem}_${hydra.runtime.choices.optimizer}_s${seed}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    # one directory per job, named by its overrides: re-running a sweep into the same
    # hydra.sweep.dir finds finished jobs and runs only the missing ones; metaopt_dirname (metaopt/configs.py)
    # keeps path-valued overrides (problem.data=../acc.txt) from reaching outside the sweep directory
    subdir: ${metaopt_dirname:${hydra.job.override_dirname}}
  job:
    name: metaopt   # the log file's and the SLURM job's name (else Hydra's: the module, cli)
    chdir: false
    config:
      override_dirname:
        kv_sep: "="
        item_sep: ","
        exclude_keys: [progress, strict, job_timeout, blas_threads, hydra.sweep.dir, hydra.run.dir, hydra/launcher, hydra.launcher.n_jobs]
