# nevergrad CMA, popsize candidates per ask (num_workers).
defaults:
  - /signature/optimizer/ng_cma@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: ng_cma
