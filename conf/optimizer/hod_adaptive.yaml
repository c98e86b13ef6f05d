# Adaptive HOD (NOT the paper's): Eq. 21-22 kept, noise = S_t x rank-gap consensus x the society's spread (covariance),
# greedy selection of opinions, S_t tuned by a success rule (see metaopt/optimizers/hod_adaptive.py).
name: hod_adaptive
popsize: 50
strength: 2.5
tau: 0.1
target_success: 0.2
adaptation: 1.0
noise: covariance
spread_floor: 1.0e-12
