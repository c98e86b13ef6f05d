# imu_gyro by gravity directions between static poses (Tedaldi et al. 2014, IMU-TK): 9 parameters, the bias is the
# initial still period's mean. Identifiable, unlike the paper's Earth-rate fitness (method: paper).
name: imu_gyro
data: synthetic
data_seed: 0
gyro_data: null
format: auto
method: gravity
samples: static
gravity: null
acc_params: null
t_init: 50.0
static_k: 6.0
window: 101
min_length: 100
min_intervals: 12
bounds: data
