# @package _global_
# One cell of the paper_tables experiment: problem imu_accel_tri9 by pso.
defaults:
  - override /problem: imu_accel_tri9
  - override /optimizer: pso
polish: null  # a cell of the paper's tables: the optimiser alone
