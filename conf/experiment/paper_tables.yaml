# @package _global_
# The seed paper's Tables 2 (PSO) and 3 (HOD): its 12-parameter accelerometer (Eq. 6-10) and
# gyroscope (Eq. 11-15) problems by pso and hod, beside the identifiable formulations
# (accelerometer tri9, gyroscope by gravity directions) by pso, hod and lm, several seeds each.
# When the multirun ends, problems.imu.tables writes <sweep dir>/paper_tables/paper_tables.md
# (+ one CSV per table); the generic benchmark report is still written to <sweep dir>/report.
# 10 cells x 5 seeds x 20000 evaluations: about 19 min on 2 cores for the synthetic data (the gyro
# gravity-direction cells dominate); budget=... and seed=... shrink it.
#   python -m metaopt -m +experiment=paper_tables                        # built-in synthetic data (with truth)
#   python -m metaopt -m +experiment=paper_tables data=rec.csv hydra.sweep.dir=multirun/paper_tables_rec
#   python -m metaopt -m +experiment=paper_tables data=acc.mat gyro_data=gyro.mat gravity=9.81744 \
#       hydra.sweep.dir=multirun/paper_tables_xsens
#   python -m problems.imu.tables multirun/paper_tables                  # rebuild the tables later
# data / gyro_data / gravity reach every IMU job (problem.data=... does too); they are left out of the
# job directory names (paths have slashes), so give each recording its own hydra.sweep.dir.
data: synthetic       # "synthetic" (problems.imu.data.synthetic, seed 0) or the path of a recording
gyro_data: null       # a separate gyroscope file with the same timestamps (the Xsens sample recording)
gravity: null         # local gravity, m/s^2; null: the synthetic truth's, else 9.80665
problem:
  data: ${data}
  gyro_data: ${gyro_data}
  gravity: ${gravity}
budget: 20000
job_timeout: 1800
polish: null          # the optimisers alone: an experiment that compares optimisers compares them, not optimiser + LM
progress: false
hydra:
  mode: MULTIRUN  # a sweep: runs as one without -m too
  sweep:
    dir: multirun/paper_tables
    subdir: ${hydra:runtime.choices.experiment/paper_cell}/${hydra.job.override_dirname}  # e.g. paper_accel_pso/seed=0
  job:
    config:
      override_dirname:
        exclude_keys: [progress, strict, job_timeout, blas_threads, hydra.sweep.dir, hydra.run.dir, hydra/launcher, hydra.launcher.n_jobs,
                       experiment, experiment/paper_cell,
                       data, gyro_data, gravity, problem.data, problem.gyro_data, problem.gravity]
  sweeper:
    params:
      # one cell = one problem and one optimiser (conf/experiment/paper_cell/): lm needs residuals, so it runs
      # only on the identifiable formulations
      +experiment/paper_cell: paper_accel_pso,paper_accel_hod,paper_gyro_pso,paper_gyro_hod,tri9_accel_pso,tri9_accel_hod,tri9_accel_lm,gravity_gyro_pso,gravity_gyro_hod,gravity_gyro_lm
      seed: range(5)
  callbacks:
    paper_tables:
      _target_: problems.imu.tables_callback.PaperTablesCallback
      out: paper_tables
