"""Per-job overhead of the sweep runner: what a job costs beyond its optimisation.

Runs real Hydra multiruns of ``n`` trivial jobs (random search, 10 evaluations on a 2-D
sphere) and divides the wall time by ``n``, for each launcher (sequential ``basic``,
parallel ``local`` = joblib) with jobs in-process and isolated in a child process
(``job_timeout`` set). Also times ``run_job`` alone (build, run, write files) in-process.

    python benchmarks/bench_runner_overhead.py [--jobs 24]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _machine import cpu_model, utc_now

import metaopt
from metaopt.job import run_job


def machine() -> str:
    return (
        f"{cpu_model()}, {os.cpu_count()} cores; Python {platform.python_version()}, numpy {np.__version__}, "
        f"metaopt {metaopt.__version__}; {utc_now()}"
    )


def sweep_seconds(jobs: int, launcher: str, timeout: str, workdir: Path) -> float:
    sweep = workdir / f"{launcher}-{timeout}"
    cmd = [
        sys.executable,
        "-m",
        "metaopt",
        "-m",
        "problem=sphere",
        "problem.dim=2",
        "optimizer=random_search",
        "budget=10",
        f"seed=range({jobs})",
        f"hydra/launcher={launcher}",
        f"job_timeout={timeout}",
        "progress=false",
        f"hydra.sweep.dir={sweep}",
        "~hydra/callbacks",
    ]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, cwd=workdir)
    return time.perf_counter() - t0


def startup_seconds(workdir: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "metaopt", "list"], check=True, capture_output=True, cwd=workdir)
    return time.perf_counter() - t0


def run_job_seconds(workdir: Path, repeats: int = 50) -> float:
    config = {
        "problem": {"name": "sphere", "dim": 2},
        "optimizer": {"name": "random_search"},
        "seed": 0,
        "budget": 10,
        "progress": False,
    }
    import contextlib
    import io

    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        for i in range(repeats):
            run_job({**config, "seed": i}, workdir / f"job{i}")
    return (time.perf_counter() - t0) / repeats


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=24)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        startup = startup_seconds(work)
        in_proc = run_job_seconds(work)
        rows = []
        for launcher in ("basic", "local"):
            for timeout in ("null", "600"):
                total = sweep_seconds(args.jobs, launcher, timeout, work)
                rows.append((launcher, "child process" if timeout != "null" else "in-process", total))
    print(f"## Runner overhead per job ({args.jobs} trivial jobs per sweep)\n")
    print(f"Machine: {machine()}.\n")
    print("| launcher | job runs | sweep wall s | per job ms |")
    print("|---|---|---:|---:|")
    for launcher, mode, total in rows:
        print(f"| {launcher} | {mode} | {total:.2f} | {1000 * total / args.jobs:.0f} |")
    print(
        f"\n`python -m metaopt list` (interpreter start-up, imports, plugin loading): {startup:.2f} s, "
        "paid once per sweep (basic) or once per worker (local)."
    )
    print(
        f"`run_job` alone, in-process (build problem and optimizer, run, write result.json and "
        f"history.csv): {1000 * in_proc:.1f} ms per job."
    )


if __name__ == "__main__":
    main()
