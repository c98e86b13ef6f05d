# Annealed HOD (NOT the paper's): the paper's dynamics, noise = S_t x rank-gap consensus x box width,
# S_t decaying geometrically from strength to strength_end over the budget (see metaopt/optimizers/hod_annealed.py).
defaults:
  - /signature/optimizer/hod_annealed@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: hod_annealed
