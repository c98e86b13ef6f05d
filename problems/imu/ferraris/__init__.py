"""Ferraris calibration (six faces, three turns) beside imucal: the problem ``imu_ferraris`` and its pieces.

* ``session.py``: reading a session (imucal's CSV and section list, or the sections found in the data).
* ``model.py``: imucal's model ``R^-1 K^-1 (y - b)`` (and ``- K_ga a``) with named parameters.
* ``evidence.py``: the session reduced to the sums the residuals need.
* ``judge.py``: calibrated residuals, verdicts against their floors, the uncertainty.
* ``problem.py``: the problem ``imu_ferraris`` (registered on import).
* ``output.py``, ``interchange.py``: ``calibration.yaml``, imucal's JSON both ways.

``data/`` holds imucal's example session (MIT, its licence beside it). docs/IMU.md section 15.
"""

from problems.imu.ferraris.problem import FerrarisSolution, ImuFerraris
from problems.imu.ferraris.session import FerrarisSession, find_sections, load_session

__all__ = ["FerrarisSession", "FerrarisSolution", "ImuFerraris", "find_sections", "load_session"]
