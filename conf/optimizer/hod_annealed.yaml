# Annealed HOD (NOT the paper's): the paper's dynamics, noise = S_t x rank-gap consensus x box width,
# S_t decaying geometrically from strength to strength_end over the budget (see metaopt/optimizers/hod_annealed.py).
name: hod_annealed
popsize: 50
strength: 0.2
strength_end: 1.0e-8
tau: 0.25
