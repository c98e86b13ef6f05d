# pyswarms GlobalBestPSO (star topology) stepped through pyswarms.backend; c1, c2, w of Clerc and Kennedy (2002); velocity_clamp is a fraction of the box width.
defaults:
  - /signature/optimizer/pyswarms_gbest@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: pyswarms_gbest
