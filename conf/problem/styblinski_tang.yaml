# Styblinski-Tang on [-5, 5]^d, seeded shift of the optimum (problems/functions)
defaults:
  - /signature/problem/styblinski_tang@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: styblinski_tang
