# Scaled HOD (NOT the paper's): hod_annealed's dynamics and schedule, with the population sized from the budget
# (clip(budget // min_generations, min_popsize, 50)) so the schedule gets enough generations (see metaopt/optimizers/hod_scaled.py).
defaults:
  - /signature/optimizer/hod_scaled@_here_  # the constructor's defaults, from its signature (metaopt/cli/generated.py)
  - _self_

name: hod_scaled
