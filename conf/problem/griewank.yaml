# Griewank on [-600, 600]^d, seeded shift of the optimum (problems/functions)
defaults:
  - /signature/problem/griewank@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: griewank
