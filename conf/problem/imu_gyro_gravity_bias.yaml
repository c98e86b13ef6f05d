# imu_gyro by gravity directions between static poses (Tedaldi et al. 2014, IMU-TK) with the gyro bias fitted too:
# 12 parameters in the paper's order, the bias box the still-period mean +- 3 noise standard deviations.
defaults:
  - /signature/problem/imu_gyro@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: imu_gyro
method: gravity_bias
