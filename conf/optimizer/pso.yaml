# Global-best PSO of the seed paper (Eq. 16-20); vmax and bound are this project's choices (see metaopt/optimizers/pso.py).
defaults:
  - /signature/optimizer/pso@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: pso
