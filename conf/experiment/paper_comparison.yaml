# @package _global_
# The seed paper's comparison, PSO against HOD, with the convergent HOD variants and the baselines beside them, many seeds:
# on the IMU calibration problems (the paper's 12-parameter accelerometer fitness, and the
# identifiable accelerometer and gyroscope formulations) and on shifted standard functions.
# The report at the end (<sweep dir>/report/report.md) says which optimiser ranks where.
#   python -m metaopt -m +experiment=paper_comparison
#   python -m metaopt -m +experiment=paper_comparison 'seed=range(3)' budget=3000    # a quick look
# The paper's gyroscope fitness is left out: it is degenerate (docs/IMU.md section 3),
# so ranking optimisers on it would rank how fast they shrink the scale.
budget: 10000
job_timeout: 1800
polish: null          # the optimisers alone: an experiment that compares optimisers compares them, not optimiser + LM
progress: false
hydra:
  mode: MULTIRUN  # a sweep: runs as one without -m too
  sweep:
    dir: multirun/paper_comparison
  sweeper:
    params:
      problem: imu_accel,imu_accel_tri9,imu_gyro_gravity,rastrigin,sphere,rosenbrock,ackley,griewank,schwefel
      optimizer: pso,hod,hod_adaptive,hod_annealed,hod_scaled,pyswarms_gbest,ng_cma,ng_de,pymoo_de,scipy_de,random_search
      seed: range(10)
