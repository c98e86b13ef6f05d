# Any nevergrad optimizer: method is a name of nevergrad.optimizers.registry; popsize candidates per ask (num_workers).
defaults:
  - /signature/optimizer/ng@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: ng
