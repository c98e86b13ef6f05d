# imu_gyro by gravity directions between static poses with a g-sensitivity matrix G: the gyro bias is
# b0 + G (a(t) - a0), a(t) the calibrated specific force; 18 parameters (the gravity method's 9, then G row by row).
defaults:
  - /signature/problem/imu_gyro@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: imu_gyro
method: gravity_gsens
