"""Does today's code give a finished sweep's results to the last bit? Re-run one optimiser's jobs of a sweep.

Usage::

    python benchmarks/rerun_identity.py multirun/bbob_paper --optimizer hod_scaled

Each job of that optimiser (``SWEEP/*/result.json``) is run again from the config it saved, in this process
(:func:`metaopt.job.run_job`, into a temporary directory: the sweep is not touched), and its best value and
evaluation count are compared with the saved ones. Prints the jobs that differ and the count of each; exit
code 1 when any differs. For a code change that should not alter a sweep (or alters only some of its jobs):
the jobs it lists are the ones to run again.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

from metaopt.job import run_job


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("sweep", type=Path)
    ap.add_argument("--optimizer", required=True)
    args = ap.parse_args(argv)
    saved = [json.loads(p.read_text()) for p in sorted(args.sweep.glob("*/result.json"))]
    jobs = [r for r in saved if r.get("optimizer") == args.optimizer and r.get("status") == "ok"]
    if not jobs:
        print(f"no finished {args.optimizer} job in {args.sweep}", file=sys.stderr)
        return 2
    differ = []
    said = time.monotonic()
    for k, r in enumerate(jobs, 1):
        with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):  # its "done:" line
            now = run_job(r["config"], Path(tmp), brief=True).result
        if now is None or now.f != r["f"] or now.n_evals != r["n_evals"]:
            differ.append(r)
            print(f"differs: {r['problem']} seed={r['seed']} {r['config']['problem']}: "
                  f"{r['f']!r} then, {None if now is None else now.f!r} now", flush=True)  # fmt: skip
        if time.monotonic() - said >= 5:  # never silent for long
            print(f"{k}/{len(jobs)} re-run", file=sys.stderr, flush=True)
            said = time.monotonic()
    same = len(jobs) - len(differ)
    print(f"{args.optimizer} in {args.sweep}: {same} of {len(jobs)} jobs identical, {len(differ)} differ")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
