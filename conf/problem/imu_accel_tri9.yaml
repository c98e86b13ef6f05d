# imu_accel with the identifiable upper-triangular model (Tedaldi et al. 2014) and the squared norm cost
# computed from data moments (cost: moments: the same value as cost: squared, O(1) per evaluation, 10 residuals for lm).
name: imu_accel
data: synthetic
data_seed: 0
gyro_data: null
format: auto
model: tri9
cost: moments
samples: static
gravity: null
t_init: 50.0
static_k: 6.0
window: 101
min_length: 100
min_intervals: 12
bounds: data
