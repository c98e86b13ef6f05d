# Bent cigar (BBOB f12) on [-5, 5]^d, seeded shift of the optimum (problems/functions)
defaults:
  - /signature/problem/bent_cigar@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: bent_cigar
