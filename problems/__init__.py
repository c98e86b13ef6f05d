"""Built-in problems; importing this package registers them (as a plugin's import would)."""

from problems import cec2013, functions, imu

__all__ = ["cec2013", "functions", "imu"]
