# Accelerometer calibration against the gravity norm: the paper's Eq. 6-10 (paper12, mean sqrt cost) or tri9/squared/moments.
defaults:
  - /signature/problem/imu_accel@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: imu_accel
