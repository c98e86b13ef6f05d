# Hydra's own logging in the process that launches the jobs (conf/config.yaml: `- override
# hydra/hydra_logging: metaopt`): Hydra's default, without the font subsetting chatter of the report's
# PDF figures (fontTools logs each table at INFO: a few hundred lines at the end of every sweep).
defaults:
  - default

loggers:
  fontTools:
    level: WARNING
