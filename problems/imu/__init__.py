"""IMU calibration: the problems ``imu_accel``, ``imu_gyro`` and ``imu_ferraris`` and everything they stand on.

Importing this package registers both problems (``problems/__init__.py``, the ``metaopt.problems``
entry point). One room per concept (docs/IMU.md names what lives where):

* :mod:`problems.imu.data`: reading the data (formats, recordings, static intervals, synthetic data).
* :mod:`problems.imu.model`: the sensor models (the triad's ``K (y - b)``, rotations, noise).
* :mod:`problems.imu.fit`: the fits (the two problems, their costs, gyro methods, boxes, reports).
* :mod:`problems.imu.judge`: how good a fit is (verdict, uncertainty, Cramér-Rao bounds).
* :mod:`problems.imu.output`: what is written (the calibration file, the Allan plot).
* :mod:`problems.imu.ferraris`: the Ferraris protocol (six faces, three turns) beside imucal.

At the top: the entry points (``python -m problems.imu.apply``, ``python -m problems.imu.tables``
and its Hydra callback, :mod:`problems.imu.calibrate` for scripts) and the physical constants.
"""

from problems.imu.data.recording import ImuRecording, load_recording
from problems.imu.data.static import StaticIntervals, detect_static, detect_static_sweep
from problems.imu.data.synthetic import ImuTruth, default_truth, make_synthetic
from problems.imu.ferraris import ImuFerraris
from problems.imu.fit.accel import ImuAccel
from problems.imu.fit.gyro import ImuGyro

__all__ = [
    "ImuAccel",
    "ImuFerraris",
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
