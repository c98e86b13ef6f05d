# @package _global_
# One cell of the paper_tables experiment: problem imu_accel by pso.
defaults:
  - override /problem: imu_accel
  - override /optimizer: pso
polish: null  # a cell of the paper's tables: the optimiser alone
