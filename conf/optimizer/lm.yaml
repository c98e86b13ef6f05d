# Levenberg-Marquardt (scipy least_squares) on the problem's residuals; batched Jacobian; restarts until the budget ends except on single-basin problems (the IMU calibrations).
defaults:
  - /signature/optimizer/lm@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: lm
