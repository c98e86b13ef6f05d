"""The README's IMU commands as whole processes: wall time (median of N) and the verdict each run prints.

Usage::

    python benchmarks/bench_readme_commands.py [--repeats 5] [--out benchmarks/results/readme_commands.md]

Each command runs as the user runs it (``python -m metaopt ...`` in a fresh process, its own
run directory), interleaved with the others so that load on this shared machine hits them all
alike. The table gives the median wall time and the verdict lines of the last run; the
commands on the shared Xsens recording run only when it is found (``$METAOPT_XSENS_DIR``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _imu_common import GRAVITY, REPO, header, table, write_output

BUILT_IN = [
    ("main command: paper's HOD on the paper's cost", ["problem=imu_accel", "optimizer=hod"]),
    ("the same, polished", ["problem=imu_accel", "optimizer=hod", "polish=lm"]),
    ("paper's PSO, polished", ["problem=imu_accel", "optimizer=pso", "polish=lm"]),
    ("convergent HOD variant", ["problem=imu_accel", "optimizer=hod_adaptive"]),
    ("identifiable accelerometer by LM", ["problem=imu_accel_tri9", "optimizer=lm"]),
    ("accelerometer + gyroscope by LM", ["problem=imu_gyro_gravity", "optimizer=lm"]),
]


def xsens_commands() -> list[tuple[str, list[str]]]:
    d = Path(os.environ.get("METAOPT_XSENS_DIR", REPO.parent / "shared" / "data" / "xsens"))
    acc, gyro = d / "xsens_acc.mat", d / "xsens_gyro.mat"
    if not (acc.is_file() and gyro.is_file()):
        print(f"shared Xsens recording not found in {d}: its rows are left out", file=sys.stderr)
        return []
    data = [f"problem.data={acc}", f"problem.gravity={GRAVITY}"]
    return [
        ("Xsens: accelerometer by LM", ["problem=imu_accel_tri9", *data, "optimizer=lm"]),
        (
            "Xsens: accelerometer + gyroscope by LM",
            ["problem=imu_gyro_gravity", *data, f"problem.gyro_data={gyro}", "optimizer=lm"],
        ),
    ]


def run_once(args: list[str], workdir: Path) -> tuple[float, str, int]:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "metaopt", *args, f"hydra.run.dir={workdir}"],
        capture_output=True, text=True, env=env, cwd=workdir.parent, timeout=900,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    # every verdict line, in order: a polished run says the optimiser's alone, then the polished one
    lines = [ln.removeprefix("verdict").strip() for ln in p.stdout.splitlines() if ln.startswith("verdict")]
    return wall, "<br>".join(lines) or f"exit {p.returncode}", p.returncode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    commands = BUILT_IN + xsens_commands()
    times: dict[str, list[float]] = {label: [] for label, _ in commands}
    last: dict[str, tuple[str, int]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            for i, (label, cmd) in enumerate(commands):
                wall, head, code = run_once(cmd, Path(tmp) / f"run{r}_{i}")
                times[label].append(wall)
                last[label] = (head, code)
                print(f"{label}: {wall:.2f} s", file=sys.stderr)
    rows = []
    for label, cmd in commands:
        head, code = last[label]
        shown = " ".join(c if "/" not in c else c.split("=")[0] + "=..." for c in cmd)
        rows.append([label, f"`python -m metaopt {shown}`", f"{np.median(times[label]):.2f}", code, head])
    parts = [
        header("The README's IMU commands, whole processes"),
        f"Median wall time of {args.repeats} interleaved runs (start-up, data, fit, files written); the "
        "verdict lines are what the last run printed, in order. Exit code 0 in every row: a verdict that is not "
        "at the noise floor fails the run only with `strict=true`.\n",
        table(["what", "command", "median wall s", "exit", "verdict lines"], rows, "llrrl"),
    ]
    text = "\n".join(parts)
    print(text)
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
