# pymoo PSO (fuzzy adaptive w, c1, c2) via pymoo's ask/tell.
name: pymoo_pso
popsize: 25
w: 0.9
c1: 2.0
c2: 2.0
adaptive: true
max_velocity_rate: 0.2
pertube_best: true
