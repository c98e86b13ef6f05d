# scipy L-BFGS-B with a batched forward-difference gradient (d + 1 points per ask), random restarts.
defaults:
  - /signature/optimizer/lbfgsb@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: lbfgsb
