# pyswarms GlobalBestPSO (star topology) stepped through pyswarms.backend; c1, c2, w of Clerc and Kennedy (2002); velocity_clamp is a fraction of the box width.
name: pyswarms_gbest
popsize: 50
c1: 1.49618
c2: 1.49618
w: 0.7298
velocity_clamp: null
bound_handler: periodic
velocity_handler: unmodified
