"""Built-in problems; importing this package registers them."""

from problems import cec2013 as cec2013  # registers the "cec2013" problem
from problems import functions

__all__ = ["functions"]
