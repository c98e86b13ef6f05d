# A sweep's sweeper (hydra_plugins/metaopt_sweeper): Hydra's basic sweeper (the same jobs in the same order,
# every job's config validated before any runs), but the config groups of each distinct set of group choices
# are composed once and each job's values applied to a copy, where Hydra composes every job twice
# (benchmarks/results/sweep_overhead.md). python -m metaopt -m ... selects it when the config keeps Hydra's
# default (basic) sweeper; an experiment may choose another (defaults: - override /hydra/sweeper: metaopt_optuna),
# and hydra/sweeper=basic on the command line is Hydra's own.
defaults:
  - metaopt_sweeper

max_batch_size: null       # jobs per launch; null: all at once
reuse_compositions: true   # false: every job composed in full, twice, as Hydra's basic sweeper does
