# Levenberg-Marquardt (scipy least_squares) on the problem's residuals; batched Jacobian, random restarts until the budget ends.
defaults:
  - /signature/optimizer/lm@_here_  # the constructor's defaults, from its signature (metaopt/cli.py)
  - _self_

name: lm
