"""``calibrate()`` before and after, side by side: the same call in fresh processes on two source trees, interleaved.

``--before`` is a checkout of the code before (e.g. ``git worktree add /tmp/before main``); each round
runs one process on it and one on this tree (CPU of the call after a first warm-up call for the Xsens
recording, of the only call for a synthetic one; ``ru_maxrss``), and the table gives medians with
their min-max and the median ratio after/before.

Usage::

    python benchmarks/bench_calib_before_after.py --before /tmp/before [--samples 0|1000000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _imu_common import GRAVITY, REPO, header, table, write_output

CHILD = """
import json, resource, sys, time
from problems.imu.calibrate import calibrate
acc, gyro, g, warm = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4] == "1"
if warm:
    calibrate(acc, gyro_data=gyro, gravity=g)
c0 = time.process_time()
fit = calibrate(acc, gyro_data=gyro, gravity=g)
cpu = time.process_time() - c0
print(json.dumps({"cpu": cpu, "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}))
"""


def _run(tree: Path, args: list[str]) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    proc = subprocess.run([sys.executable, "-c", CHILD, *args], capture_output=True, text=True, env=env, cwd=tree)
    if proc.returncode != 0:
        raise RuntimeError(f"calibrate() in {tree} failed: {proc.stderr[-500:]}")
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", type=Path, required=True, help="a checkout of the code before")
    ap.add_argument("--samples", type=int, default=0, help="0: the shared Xsens recording; else a cached synthetic")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/metaopt_lean_imu"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out")
    args = ap.parse_args()
    if args.samples:
        acc, gyro = (args.cache / f"synthetic_{args.samples}_{k}.txt" for k in ("acc", "gyro"))
        child = [str(acc), str(gyro), "9.80665", "0"]
        what = f"{acc.name} (fresh process, one call)"
    else:
        d = REPO.parent / "shared" / "data" / "xsens"
        child = [str(d / "xsens_acc.mat"), str(d / "xsens_gyro.mat"), str(GRAVITY), "1"]
        what = "the shared Xsens recording (second call in its process)"
    runs: dict[str, list[dict[str, float]]] = {"before": [], "after": []}
    for i in range(args.rounds):  # interleaved, the order alternating
        order = (("before", args.before), ("after", REPO)) if i % 2 == 0 else (("after", REPO), ("before", args.before))
        for name, tree in order:
            runs[name].append(_run(tree, child))
    ratio = [a["cpu"] / b["cpu"] for a, b in zip(runs["after"], runs["before"], strict=True)]
    rows = []
    for name in ("before", "after"):
        cpu = [r["cpu"] for r in runs[name]]
        rss = [r["rss"] for r in runs[name]]
        rows.append([name, f"{statistics.median(cpu):.3f} ({min(cpu):.3f}-{max(cpu):.3f})", f"{max(rss):,.0f}"])
    rows.append(["after / before", f"{statistics.median(ratio):.2f}x ({min(ratio):.2f}-{max(ratio):.2f})", ""])
    text = "\n".join(
        [
            header(f"calibrate() before and after, {what}"),
            f"{args.rounds} interleaved rounds; before: `{args.before}`.\n",
            table(["code", "CPU s of calibrate(), median (min-max)", "peak MB"], rows),
        ]
    )
    print(text)
    write_output([text], args.out)


if __name__ == "__main__":
    main()
