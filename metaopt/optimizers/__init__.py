"""Built-in optimisers; importing this package registers them."""

from metaopt.optimizers import hod, pso, random_search

__all__ = ["hod", "pso", "random_search"]
