"""The fits: the registered problems ``imu_accel`` and ``imu_gyro``, their costs, boxes and reports.

* :mod:`~problems.imu.fit.accel`: ``imu_accel`` (gravity norm, paper Eq. 6-10 and its fixes).
* :mod:`~problems.imu.fit.gyro`: ``imu_gyro`` (Earth-rate fitness or gravity directions).
* :mod:`~problems.imu.fit.moments`: the norm cost from data moments; the accelerometer's LM step.
* :mod:`~problems.imu.fit.bounds`: search boxes from the data or the paper.
* :mod:`~problems.imu.fit.reports`: the typed solution reports.
"""
