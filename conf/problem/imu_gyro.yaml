# Gyroscope calibration: method paper = Eq. 11-15 Earth-rate fitness (degenerate for MEMS); gravity / gravity_bias = Tedaldi et al. 2014.
name: imu_gyro
data: synthetic
data_seed: 0
gyro_data: null
format: auto
method: paper
samples: static
gravity: null
acc_params: null
t_init: 50.0
static_k: 6.0
window: 101
min_length: 100
min_intervals: 12
bounds: data
