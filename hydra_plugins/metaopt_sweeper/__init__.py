"""metaopt's sweeper for Hydra (``hydra/sweeper=metaopt``, the default), found by Hydra's plugin discovery.

Hydra's basic sweeper composes every job's config twice: once to validate the batch, once more
in the launcher (in the worker, with joblib). :mod:`._sweeper` keeps the sweep and its checks
as they are but composes the config groups of each distinct set of group choices once and
applies each job's values to a copy (:class:`._sweeper.ReusingConfigLoader`).
"""
