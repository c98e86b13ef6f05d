# Ferraris calibration of the accelerometer alone (12 parameters from the six faces; docs/IMU.md section 15).
defaults:
  - /signature/problem/imu_ferraris@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: imu_ferraris
sensor: accelerometer
