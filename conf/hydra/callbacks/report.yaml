# Build the benchmark report in <hydra.sweep.dir>/report when a multirun ends.
# On by default (conf/config.yaml: `- override hydra/callbacks: report`); `~hydra/callbacks` turns it off.
# Rebuild later with `python -m metaopt.report <sweep dir>`.
report:
  _target_: metaopt.analysis.callback.ReportCallback
  out: report        # relative to the sweep directory
  latex: false
  targets: null      # null = 1e2 ... 1e-8
  formats: [png]     # figure formats among png, svg, pdf (each one redraws every figure)
  dpi: 150           # PNG resolution (300 for print)
  tie_floor: 1.0e-8  # final errors below this count as equal in rankings and tests (0: exact)
  ioh: null          # e.g. ioh: write the runs in IOHprofiler's format to <sweep dir>/ioh
