# @package _global_
# One cell of the paper_tables experiment: problem imu_accel_tri9 by lm.
defaults:
  - override /problem: imu_accel_tri9
  - override /optimizer: lm
polish: null  # a cell of the paper's tables: the optimiser alone
