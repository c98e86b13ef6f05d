# Global-best PSO of the seed paper (Eq. 16-20); vmax and bound are this project's choices (see metaopt/optimizers/pso.py).
name: pso
popsize: 50
w_max: 0.9
w_min: 0.4
c1: 2.0
c2: 2.0
vmax: 0.2
bound: clip
