# Adaptive HOD (NOT the paper's): Eq. 21-22 kept, noise = S_t x rank-gap consensus x the society's spread (covariance),
# greedy selection of opinions, S_t tuned by a success rule (see metaopt/optimizers/hod_adaptive.py).
defaults:
  - /signature/optimizer/hod_adaptive@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: hod_adaptive
