"""Built-in optimisers; importing this package registers them."""

from metaopt.optimizers import hod, hod_adaptive, hod_annealed, hod_scaled, lm, pso, random_search

__all__ = ["hod", "hod_adaptive", "hod_annealed", "hod_scaled", "lm", "pso", "random_search"]
