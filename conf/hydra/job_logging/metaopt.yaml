# The jobs' Python logging (conf/config.yaml: `- override hydra/job_logging: metaopt`): Hydra's
# default (console and <run dir>/metaopt.log), but the log file is created only when a record is
# written to it, so a run that logs nothing leaves no empty log file beside its results.
# hydra/job_logging=default restores Hydra's, hydra/job_logging=disabled turns logging off.
defaults:
  - default

handlers:
  file:
    delay: true

loggers:
  fontTools:  # a job that saves PDF figures: no line per font table
    level: WARNING
