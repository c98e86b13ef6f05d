# pyswarms GlobalBestPSO (star topology) stepped through pyswarms.backend; velocity_clamp is a fraction of the box width.
name: pyswarms_gbest
popsize: 50
c1: 0.5
c2: 0.3
w: 0.9
velocity_clamp: null
bound_handler: periodic
velocity_handler: unmodified
