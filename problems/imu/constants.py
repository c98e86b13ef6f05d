"""Physical constants of the IMU problems, named once.

``STANDARD_GRAVITY`` is the unit g (9.80665 m/s^2 by definition, 3rd CGPM 1901): it converts
data recorded in g or mg to m/s^2 and is the fallback when no local gravity is known. The
*local* gravity of a recording (9.81744 m/s^2 for the shared Xsens one) is a different
number, always passed explicitly as ``gravity`` to the code that fits against it.
"""

STANDARD_GRAVITY = 9.80665  # m/s^2, the unit g
EARTH_RATE = 7.292115e-5  # rad/s, the Earth's rotation rate (IERS)

__all__ = ["EARTH_RATE", "STANDARD_GRAVITY"]
