# @package _global_
# One cell of the paper_tables experiment: problem imu_gyro by hod.
defaults:
  - override /problem: imu_gyro
  - override /optimizer: hod
polish: null  # a cell of the paper's tables: the optimiser alone
