# scipy differential_evolution, one generation per ask (popsize is scipy's multiplier: popsize * d points).
defaults:
  - /signature/optimizer/scipy_de@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: scipy_de
