# Rosenbrock on [-5, 10]^d, dim >= 2, seeded shift of the optimum (problems/functions)
defaults:
  - /signature/problem/rosenbrock@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: rosenbrock
