# imu_gyro by gravity directions between static poses (Tedaldi et al. 2014, IMU-TK) with the gyro bias fitted too:
# 12 parameters in the paper's order, the bias box the still-period mean +- 3 noise standard deviations.
name: imu_gyro
data: synthetic
data_seed: 0
gyro_data: null
format: auto
method: gravity_bias
samples: static
gravity: null
acc_params: null
t_init: 50.0
static_k: 6.0
window: 101
min_length: 100
min_intervals: 12
bounds: data
