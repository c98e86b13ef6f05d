# Separable ellipsoid, condition 1e6 (BBOB f2), on [-5, 5]^d, seeded shift (problems/functions)
defaults:
  - /signature/problem/ellipsoid@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: ellipsoid
