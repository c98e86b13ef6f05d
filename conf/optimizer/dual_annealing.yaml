# scipy dual_annealing with its local search, restarted when it returns.
defaults:
  - /signature/optimizer/dual_annealing@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: dual_annealing
