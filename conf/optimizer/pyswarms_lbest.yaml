# pyswarms LocalBestPSO (dynamic ring of the k nearest, p-norm) stepped through pyswarms.backend; c1, c2, w of Clerc and Kennedy (2002).
name: pyswarms_lbest
popsize: 50
c1: 1.49618
c2: 1.49618
w: 0.7298
k: 3
p: 2
velocity_clamp: null
bound_handler: periodic
velocity_handler: unmodified
