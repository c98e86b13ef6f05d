# Gyroscope calibration: method paper = Eq. 11-15 Earth-rate fitness (degenerate for MEMS); gravity / gravity_bias = Tedaldi et al. 2014.
defaults:
  - /signature/problem/imu_gyro@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: imu_gyro
