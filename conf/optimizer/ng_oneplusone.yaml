# nevergrad OnePlusOne (1+1 ES, one-fifth rule); popsize 1 = sequential.
defaults:
  - /signature/optimizer/ng_oneplusone@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: ng_oneplusone
