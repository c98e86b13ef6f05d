# pymoo GA (tournament, SBX, polynomial mutation) via pymoo's ask/tell; n_offsprings null = popsize.
defaults:
  - /signature/optimizer/pymoo_ga@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: pymoo_ga
