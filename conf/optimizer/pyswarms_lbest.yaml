# pyswarms LocalBestPSO (dynamic ring of the k nearest, p-norm) stepped through pyswarms.backend.
name: pyswarms_lbest
popsize: 50
c1: 0.5
c2: 0.3
w: 0.9
k: 3
p: 2
velocity_clamp: null
bound_handler: periodic
velocity_handler: unmodified
