"""Built-in optimisers; importing this package registers them."""

from metaopt.optimizers import hod, lm, pso, random_search

__all__ = ["hod", "lm", "pso", "random_search"]
