"""The judges: how good a calibration is, from plain arrays (they know no problem class).

* :mod:`~problems.imu.judge.verdict`: :class:`Verdict` and :class:`Uncertainty`, the words and their one format.
* :mod:`~problems.imu.judge.accel`: the accelerometer's uncertainty and verdict.
* :mod:`~problems.imu.judge.gyro`: the gyroscope's uncertainty and verdict.
* :mod:`~problems.imu.judge.coverage`: what the poses cover, the pose count, what one more pose would give.
* :mod:`~problems.imu.judge.gravity`: the gravity's own sd in the accelerometer's scales.
* :mod:`~problems.imu.judge.crb`: Cramér-Rao bounds, Jacobians and residual covariances.
"""
