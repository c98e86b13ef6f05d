# Sphere sum z_i^2 on [-5.12, 5.12]^d, seeded shift of the optimum (problems/functions)
defaults:
  - /signature/problem/sphere@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: sphere
