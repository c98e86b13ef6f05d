# pymoo PSO (fuzzy adaptive w, c1, c2) via pymoo's ask/tell.
defaults:
  - /signature/optimizer/pymoo_pso@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: pymoo_pso
