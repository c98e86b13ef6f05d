"""Per-evaluation overhead of the HOD variants against the paper's ``hod``.

The same measurement as bench_core_overhead.py (its ``run_metaopt``: 10-D Rastrigin,
through :func:`metaopt.minimize`, overhead = (wall - time in the objective) / evaluations),
for ``hod`` and each registered ``hod_*`` variant, interleaved within each repeat so that
load on a shared machine affects them alike. Target: each variant at most 1.2x ``hod``.

Usage::

    python benchmarks/bench_hod_overhead.py [--popsize 50] [--budget 50000] [--repeats 5] [--out FILE]
"""

from __future__ import annotations

import argparse
import statistics

from _imu_common import header, table, write_output
from bench_core_overhead import run_metaopt

import metaopt

TARGET = 1.2


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--popsize", type=int, default=50)
    parser.add_argument("--budget", type=int, default=50_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    names = ["hod", *sorted(n for n in metaopt.list_optimizers() if n.startswith("hod_"))]
    budget = args.budget - args.budget % args.popsize
    runs: dict[str, list[tuple[float, float, int]]] = {n: [] for n in names}
    for seed in range(args.repeats):
        for n in names:
            runs[n].append(run_metaopt(metaopt.get_optimizer(n, popsize=args.popsize), args.popsize, budget, seed))
    over = {n: statistics.median((w - o) / e * 1e6 for w, o, e in rs) for n, rs in runs.items()}
    rows = []
    for n in names:
        ratio = over[n] / over["hod"]
        ok = "" if n == "hod" else ("pass" if ratio <= TARGET else "**FAIL**")
        wall = statistics.median(r[0] for r in runs[n])
        rows.append([n, args.popsize, budget, f"{wall:.3f}", f"{over[n]:.2f}", f"{ratio:.2f}", ok])
    parts = [
        header("Per-evaluation overhead of the HOD variants"),
        f"10-D Rastrigin, population {args.popsize}, {budget} evaluations, median of {args.repeats} repeats.\n",
        table(
            ["optimizer", "population", "evaluations", "median wall s", "overhead us/eval", "ratio to hod", "≤ 1.2x"],
            rows,
        ),
        "\nOverhead = (wall - objective time) / evaluations through metaopt.minimize "
        "(bench_core_overhead.run_metaopt).\n",
    ]
    print("\n".join(parts))
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
