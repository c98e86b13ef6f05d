# Accelerometer calibration against the gravity norm: the paper's Eq. 6-10 (paper12, mean sqrt cost) or tri9/squared/moments.
name: imu_accel
data: synthetic
data_seed: 0
gyro_data: null
format: auto
model: paper12
cost: paper
samples: static
gravity: null
t_init: 50.0
static_k: 6.0
window: 101
min_length: 100
min_intervals: 12
bounds: data
