# Scaled HOD (NOT the paper's): hod_adaptive's dynamics with the population sized from the dimension
# (clip(4 d, 10, 50)) and, once the cap leaves fewer than 4 d individuals, a covariance shrunk toward its
# diagonal so the noise stays full-rank, and a new random society when one has stopped (restart: true;
# see metaopt/optimizers/hod_scaled.py).
defaults:
  - /signature/optimizer/hod_scaled@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: hod_scaled
