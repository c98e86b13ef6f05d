# CEC-2013 F1-F28 on [-100, 100]^dim via opfunu (problems/cec2013.py); dim in 2, 5, 10, 20, ..., 100
defaults:
  - /signature/problem/cec2013@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: cec2013
