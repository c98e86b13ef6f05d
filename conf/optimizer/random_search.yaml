# Uniform random search in the box: the floor every optimiser must beat.
defaults:
  - /signature/optimizer/random_search@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: random_search
