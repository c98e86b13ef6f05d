# Human Opinion Dynamics of the seed paper (Eq. 21-23); topology lattice = the authors' CODO.m (needs popsize 49).
defaults:
  - /signature/optimizer/hod@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: hod
