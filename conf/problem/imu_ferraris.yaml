# Ferraris calibration (six faces, three turns; imucal's model) of the accelerometer and gyroscope together,
# on imucal's example session by default (docs/IMU.md section 15).
defaults:
  - /signature/problem/imu_ferraris@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: imu_ferraris
