# pymoo DE via pymoo's ask/tell; variant DE/<selection>/<n_diffs>/<crossover>.
defaults:
  - /signature/optimizer/pymoo_de@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: pymoo_de
