"""Built-in optimisers; importing this package registers them."""

from metaopt.optimizers import random_search

__all__ = ["random_search"]
