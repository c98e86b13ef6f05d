# Schwefel 2.26 on [-500, 500]^d, walled outside its domain, seeded shift (problems/functions)
defaults:
  - /signature/problem/schwefel@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: schwefel
