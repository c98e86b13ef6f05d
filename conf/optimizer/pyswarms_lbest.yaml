# pyswarms LocalBestPSO (dynamic ring of the k nearest, p-norm) stepped through pyswarms.backend; c1, c2, w of Clerc and Kennedy (2002).
defaults:
  - /signature/optimizer/pyswarms_lbest@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: pyswarms_lbest
