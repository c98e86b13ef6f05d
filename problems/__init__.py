"""Built-in problems; importing this package registers them (as a plugin's import would)."""

from problems import bbob, cec2013, functions, imu

__all__ = ["bbob", "cec2013", "functions", "imu"]
