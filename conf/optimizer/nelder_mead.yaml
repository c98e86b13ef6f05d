# scipy Nelder-Mead in the box, restarted from a random point when it converges.
defaults:
  - /signature/optimizer/nelder_mead@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: nelder_mead
