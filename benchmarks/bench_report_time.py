"""Issue 22's report row and issue 21's "a report that builds in a time proportional to what it shows".

CPU seconds (user + sys) of ``python -m metaopt.report SWEEP`` as a whole process, for sweeps of 8, 32 and 128
jobs (rastrigin and sphere 10-D x pso and random_search x 2, 8, 32 seeds, budget 2000: bench_lean's report
row is the 32-job one), against the target 3 s + 0.05 s per job. With ``--before TREE`` (a checkout of the
code before this work) the same reports are built by that tree too, interleaved with these, so the ratio
compares the same moment's load. Medians over ``--repeats`` rounds, each round every (size, tree) once in a
rotated order; the fit ``a + b * jobs`` is least squares on the medians. Then where the time goes: CPU seconds
per part of one 32-job build (each part's functions wrapped with a process-time clock, no profiler).

    python benchmarks/bench_report_time.py --repeats 3 --before /work/main --out benchmarks/results/report_time.md
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import cpu_model, utc_now

REPO = Path(__file__).resolve().parents[1]
SIZES = (8, 32, 128)
FIXED_S, PER_JOB_S = 3.0, 0.05  # issue 22's target: 3 s + 0.05 s per job


def _cpu(args: list[str], tree: Path, cwd: Path) -> float:
    """CPU seconds (user + sys) of ``python ARGS`` run with ``tree``'s code."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, env=env)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"python {' '.join(args)} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime


def make_sweep(work: Path, jobs: int) -> Path:
    sweep = work / f"sweep-{jobs}"
    if len(list(sweep.glob("*/result.json"))) == jobs:  # --work of an earlier run: the same sweep
        return sweep
    args = ["-m", "metaopt", "-m", "problem=rastrigin,sphere", "optimizer=pso,random_search"]
    args += [f"seed=range({jobs // 4})", "budget=2000", "progress=false", "hydra/launcher=basic"]
    args += ["job_timeout=null", "~hydra/callbacks", f"hydra.sweep.dir={sweep}"]
    _cpu(args, REPO, REPO)
    found = len(list(sweep.glob("*/result.json")))
    assert found == jobs, (found, jobs)
    return sweep


def machine_line(load_start: str) -> str:
    import platform

    import matplotlib

    load_end = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return (
        f"{cpu_model()}, {os.cpu_count()} cores (load average {load_start} at the start, {load_end} at the end, "
        f"shared with other jobs); Python {platform.python_version()}, numpy {np.__version__}, "
        f"matplotlib {matplotlib.__version__}; {utc_now()}."
    )


def _spread(xs: list[float]) -> str:
    return f"{statistics.median(xs):.2f} ({min(xs):.2f}-{max(xs):.2f}, n={len(xs)})"


def parts(sweep: str, out: str) -> None:
    """Print CPU seconds per part of one ``python -m metaopt.report`` build, as JSON (run in a child)."""
    t0 = time.process_time()
    spent: dict[str, float] = defaultdict(float)
    import metaopt.analysis.build as build
    from metaopt.analysis import export, plots, tuning_summary

    spent["imports: pandas, scipy.stats, matplotlib, metaopt"] = time.process_time() - t0

    def wrap(mod: object, name: str, key: str) -> None:
        f = getattr(mod, name)

        def timed(*a: object, **k: object) -> object:
            t = time.process_time()
            try:
                return f(*a, **k)
            finally:
                spent[key] += time.process_time() - t

        setattr(mod, name, timed)

    wrap(build, "load_results", "reading the result.json files")
    for name in ("_compute", "ecdf_targets", "_write_tables"):
        wrap(build, name, "statistics and tables (CSV)")
    wrap(tuning_summary, "tuning_summaries", "statistics and tables (CSV)")
    for name in ("convergence", "fixed_budget_ecdf", "ert_vs_target", "runtime_ecdf", "cd_diagram", "win_rate_heatmap"):
        wrap(plots, name, "figures: building the artists")
    wrap(plots, "save", "figures: savefig (draw, rasterise, PNG)")
    wrap(export, "write_tidy", "tidy table (CSV + parquet, pyarrow's import)")
    wrap(build, "markdown_page", "report.md")
    from metaopt.report import main

    main([sweep, "--out", out])
    spent["the rest (argument checks, heartbeat, file writes)"] = time.process_time() - sum(spent.values())
    print(json.dumps(dict(spent)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--before", type=Path, default=None, help="a checkout of the code before (e.g. /work/main)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--work", type=Path, default=None, help="keep (and reuse) the sweeps here")
    ap.add_argument("--parts-of", nargs=2, metavar=("SWEEP", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.parts_of:
        parts(*args.parts_of)
        return
    load_start = " ".join(f"{x:.2f}" for x in os.getloadavg())
    trees = {"after": REPO, **({"before": args.before.resolve()} if args.before else {})}
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        work = args.work.resolve() if args.work else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        sweeps = {n: make_sweep(work, n) for n in SIZES}
        cells = [(n, t) for n in SIZES for t in trees]
        cpu: dict[tuple[int, str], list[float]] = defaultdict(list)
        for r in range(args.repeats):
            for n, t in cells[r % len(cells) :] + cells[: r % len(cells)]:
                out = work / f"report-{n}-{t}-{r}"
                cpu[n, t].append(_cpu(["-m", "metaopt.report", str(sweeps[n]), "--out", str(out)], trees[t], work))
                print(f"round {r + 1}: {n} jobs, {t}: {cpu[n, t][-1]:.2f} s CPU", file=sys.stderr, flush=True)
        figures = {n: len(list((work / f"report-{n}-after-0" / "figures").glob("*.png"))) for n in SIZES}
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        probe = [sys.executable, __file__, "--parts-of", str(sweeps[32]), str(work / "parts")]
        done = subprocess.run(probe, capture_output=True, text=True, env=env, cwd=work, check=True)
        spent = json.loads(done.stdout.strip().splitlines()[-1])
    lines = _table(cpu, trees, figures, spent)
    cmd = "python benchmarks/bench_report_time.py " + " ".join(sys.argv[1:])
    text = "\n".join(
        [
            f"<!-- generated by: {cmd} -->",
            "",
            "# Building the report: CPU time against the number of jobs (issue 22, issue 21 section 3)",
            "",
            f"Command: `{cmd}`",
            "",
            f"Machine: {machine_line(load_start)}",
            "",
            *lines,
        ]
    )
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


def _table(
    cpu: dict[tuple[int, str], list[float]], trees: dict[str, Path], figures: dict[int, int], spent: dict[str, float]
) -> list[str]:
    before = "before" in trees
    head = "| jobs | figures | target (3 s + 0.05 s/job) | after: CPU s, median (min-max, n) | after / target |"
    rule = "|---:|---:|---:|---:|---:|"
    if before:
        head += " before: CPU s | after / before |"
        rule += "---:|---:|"
    out = [
        "Whole processes (`python -m metaopt.report SWEEP --out DIR`, default options: PNG figures), CPU seconds "
        "(user + sys), medians over interleaved rounds.",
        "",
        head,
        rule,
    ]
    for n in SIZES:
        a = cpu[n, "after"]
        target = FIXED_S + PER_JOB_S * n
        row = f"| {n} | {figures[n]} | {target:.2f} | {_spread(a)} | {statistics.median(a) / target:.2f}x |"
        if before:
            b = cpu[n, "before"]
            ratios = [x / y for x, y in zip(a, b, strict=True)]
            row += f" {_spread(b)} | {statistics.median(ratios):.2f}x ({min(ratios):.2f}-{max(ratios):.2f}) |"
        out.append(row)
    out.append("")
    for t in trees:
        med = [statistics.median(cpu[n, t]) for n in SIZES]
        b, a = np.polyfit(np.asarray(SIZES, dtype=float), np.asarray(med), 1)
        out.append(f"- fit, {t}: {a:.2f} s + {b:.4f} s per job (target: {FIXED_S:g} s + {PER_JOB_S:g} s per job)")
    out += [
        "",
        "Where one 32-job build's CPU goes (after; parts wrapped with a process-time clock, interpreter start "
        "not included):",
        "",
        "| part | CPU s | share |",
        "|---|---:|---:|",
    ]
    total = sum(spent.values())
    for k, v in sorted(spent.items(), key=lambda kv: -kv[1]):
        out.append(f"| {k} | {v:.2f} | {v / total:.0%} |")
    out.append(f"| total | {total:.2f} | 100% |")
    return out


if __name__ == "__main__":
    main()
