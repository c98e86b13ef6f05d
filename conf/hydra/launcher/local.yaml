# Local parallel sweeps (the default): joblib worker processes on this machine.
#   python -m metaopt -m ... hydra.launcher.n_jobs=4
defaults:
  - joblib

n_jobs: -1          # one worker per core
backend: loky
prefer: processes
