"""The sensor models: the triad's deterministic error model, its rotations, its stochastic noise.

* :mod:`~problems.imu.model.triad`: ``K (y - b)`` for the paper12 and tri9 parameterisations.
* :mod:`~problems.imu.model.kinematics`: rotations integrated from gyro rates between static poses.
* :mod:`~problems.imu.model.allan`: the Allan deviation estimator.
* :mod:`~problems.imu.model.periodic`: periodic components of a still series (a bump, not a flicker floor).
* :mod:`~problems.imu.model.noise`: white noise, bias instability and random walk from the still period.
"""
