"""What is written: the calibration file, its contents from a solution, the Allan plot.

* :mod:`~problems.imu.output.calibration`: the ``calibration.yaml`` format (save, load, validate, apply).
* :mod:`~problems.imu.output.artifacts`: a solution's calibration file and noise model.
* :mod:`~problems.imu.output.allan_plot`: the figure of the Allan deviations.
"""
