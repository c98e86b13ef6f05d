"""Built-in problems; importing this package registers them."""

from problems import functions

__all__ = ["functions"]
