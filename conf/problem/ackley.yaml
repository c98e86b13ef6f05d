# Ackley on [-32.768, 32.768]^d, seeded shift of the optimum (problems/functions)
defaults:
  - /signature/problem/ackley@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: ackley
