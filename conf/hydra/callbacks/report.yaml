# Build the benchmark report in <hydra.sweep.dir>/report when a multirun ends.
# Enable in conf/config.yaml defaults: `- override hydra/callbacks: report`, or on the
# command line `hydra/callbacks=report`. Rebuild later with `python -m metaopt.report <sweep dir>`.
report:
  _target_: metaopt.analysis.callback.ReportCallback
  out: report        # relative to the sweep directory
  latex: false
  targets: null      # null = 1e2 ... 1e-8
