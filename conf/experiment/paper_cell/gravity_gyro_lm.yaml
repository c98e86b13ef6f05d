# @package _global_
# One cell of the paper_tables experiment: problem imu_gyro_gravity by lm.
defaults:
  - override /problem: imu_gyro_gravity
  - override /optimizer: lm
polish: null  # a cell of the paper's tables: the optimiser alone
