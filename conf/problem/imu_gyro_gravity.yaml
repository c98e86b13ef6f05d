# imu_gyro by gravity directions between static poses (Tedaldi et al. 2014, IMU-TK): 9 parameters, the bias is the
# initial still period's mean. Identifiable, unlike the paper's Earth-rate fitness (method: paper).
defaults:
  - /signature/problem/imu_gyro@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: imu_gyro
method: gravity
