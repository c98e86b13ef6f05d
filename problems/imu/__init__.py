"""IMU calibration: recordings, static-interval detection, synthetic data (and the problems built on them)."""

from problems.imu.data.recording import ImuRecording, load_recording
from problems.imu.data.static import StaticIntervals, detect_static, detect_static_sweep
from problems.imu.data.synthetic import ImuTruth, default_truth, make_synthetic
from problems.imu.fit.accel import ImuAccel
from problems.imu.fit.gyro import ImuGyro

__all__ = [
    "ImuAccel",
    "ImuGyro",
    "ImuRecording",
    "ImuTruth",
    "StaticIntervals",
    "default_truth",
    "detect_static",
    "detect_static_sweep",
    "load_recording",
    "make_synthetic",
]
