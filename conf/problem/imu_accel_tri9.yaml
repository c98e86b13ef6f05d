# imu_accel with the identifiable upper-triangular model (Tedaldi et al. 2014) and the squared norm cost
# computed from data moments (cost: moments: the same value as cost: squared, O(1) per evaluation, 10 residuals for lm).
defaults:
  - /signature/problem/imu_accel@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: imu_accel
model: tri9
cost: moments
