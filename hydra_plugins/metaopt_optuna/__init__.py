"""metaopt's tuning sweeper for Hydra (``hydra/sweeper=metaopt_optuna``): optuna's ask-and-tell API,
a persistent study (sqlite) in the sweep directory, study-level limits. Found by Hydra's plugin
discovery; optuna (``pip install "metaopt[tune]"``) is imported only when a study starts."""
