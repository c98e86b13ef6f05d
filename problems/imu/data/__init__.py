"""Reading the data: file formats, recordings, static intervals, synthetic recordings, input checks.

* :mod:`~problems.imu.data.formats`: text, CSV, Xsens and Excel exports to named columns.
* :mod:`~problems.imu.data.recording`: :class:`ImuRecording` and :func:`load_recording` (units, checks).
* :mod:`~problems.imu.data.static`: static-interval detection (Tedaldi et al. 2014).
* :mod:`~problems.imu.data.synthetic`: generated recordings with a known truth.
* :mod:`~problems.imu.data.plausibility`: gravity and pose checks before any fit.
* :mod:`~problems.imu.data.subset`: a recording made of some of another recording's poses.
* :mod:`~problems.imu.data.dataset`: the problems' data options and the pipeline that applies them.
"""
