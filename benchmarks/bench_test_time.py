"""Test-suite time, before and after a change to the tests (issue 22): the changed tests of each file, run
by pytest from a checkout of BEFORE (a git revision, extracted to a temporary directory) and from this
working tree, interleaved (before, after, before, after, ...) under the same load.

Each spec is ``FILE[,FILE...][@KEYWORDS]`` (``-k KEYWORDS``). CPU = user + sys of pytest and of every
process it waited for (the ``python -m metaopt`` subprocesses): on a machine shared with other jobs it
moves less than the wall time, which is printed beside it.

    python benchmarks/bench_test_time.py --before ba24f29 --out benchmarks/results/test_time.md \\
        "tests/test_cli.py@bad_input" "tests/test_tuning.py@bad_study or bad_tuning_input"
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import cpu_model, utc_now

REPO = Path(__file__).resolve().parents[1]


def run_pytest(root: Path, files: list[str], keywords: str) -> dict:
    """One pytest run of ``files`` (``-k keywords``) in ``root``: wall, CPU, tests, its summary line."""
    # the shared Xsens recording beside this checkout, for the extracted one too (else its tests skip there)
    xsens = os.environ.get("METAOPT_XSENS_DIR", str(REPO.parent / "shared" / "data" / "xsens"))
    env = {**os.environ, "PYTHONPATH": str(root), "MPLBACKEND": "Agg", "METAOPT_XSENS_DIR": xsens}
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *files]
    cmd += ["-k", keywords] if keywords else []
    before, t0, load0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter(), os.getloadavg()[0]
    p = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True)
    wall, after = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    lines = p.stdout.strip().splitlines()
    return {"wall": wall, "cpu": cpu, "load": (load0 + os.getloadavg()[0]) / 2, "rc": p.returncode,
            "summary": lines[-1].strip("= ") if lines else p.stderr[-300:]}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("specs", nargs="+", help="FILE[,FILE...][@KEYWORDS]")
    ap.add_argument("--before", required=True, help="git revision of the tests before the change")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--append", action="store_true", help="add this run's section to --out instead of replacing it")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="metaopt-before-") as tmp:
        before_root = Path(tmp)
        archive = subprocess.run(["git", "archive", args.before], cwd=REPO, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(before_root)], input=archive, check=True)
        load_start = os.getloadavg()
        rows = []
        for spec in args.specs:
            files, _, keywords = spec.partition("@")
            runs: dict[str, list[dict]] = {"before": [], "after": []}
            for _ in range(args.repeats):
                for label, root in (("before", before_root), ("after", REPO)):
                    r = run_pytest(root, files.split(","), keywords)
                    runs[label].append(r)
                    print(f"{label:6} {spec}: wall {r['wall']:.1f} s, CPU {r['cpu']:.1f} s, load {r['load']:.1f}, "
                          f"{r['summary']}", flush=True)  # fmt: skip
            rows.append((files, keywords, runs))
        load_end = os.getloadavg()
    table = [
        "| file | tests (-k) | before: wall s | after: wall s | before: CPU s | after: CPU s | CPU after/before "
        "| load | pytest's line (after) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    total = {"bw": 0.0, "aw": 0.0, "bc": 0.0, "ac": 0.0}
    for files, keywords, runs in rows:
        med = {k: {m: statistics.median(r[m] for r in v) for m in ("wall", "cpu", "load")} for k, v in runs.items()}
        b, a = med["before"], med["after"]
        total["bw"], total["aw"] = total["bw"] + b["wall"], total["aw"] + a["wall"]
        total["bc"], total["ac"] = total["bc"] + b["cpu"], total["ac"] + a["cpu"]
        ok = all(r["rc"] == 0 for v in runs.values() for r in v)
        table.append(
            f"| {files.replace(',', ', ')} | `{keywords or 'all'}` | {b['wall']:.1f} | {a['wall']:.1f} "
            f"| {b['cpu']:.1f} | {a['cpu']:.1f} | {a['cpu'] / b['cpu']:.2f} | {(b['load'] + a['load']) / 2:.1f} "
            f"| {runs['after'][-1]['summary']}{'' if ok else ' (A RUN FAILED)'} |"
        )
    table.append(
        f"| **total** | | {total['bw']:.1f} | {total['aw']:.1f} | {total['bc']:.1f} | {total['ac']:.1f} "
        f"| {total['ac'] / total['bc']:.2f} | | |"
    )
    command = "python benchmarks/bench_test_time.py " + " ".join(
        shlex.quote(a) for a in sys.argv[1:] if a not in ("--out", "--append") and not a.endswith(".md")
    )
    text = "\n".join(
        [
            f"<!-- generated by: {command} -->",
            "",
            "# Test time before and after sharing runs and running refusals in-process (issue 22)",
            "",
            f"Command: `{command}`",
            "",
            f"Machine: {cpu_model()}, {os.cpu_count()} cores; Python {platform.python_version()}; {utc_now()}; "
            f"load average at the start {' '.join(f'{x:.2f}' for x in load_start)}, "
            f"at the end {' '.join(f'{x:.2f}' for x in load_end)} (2 cores shared with other engineers' jobs).",
            "",
            f"The changed tests of each file (`-k`), before ({args.before}) and after (this tree), interleaved, "
            f"{args.repeats} run(s) each (medians). CPU = user + sys of pytest and of every process it waited for.",
            "",
            *table,
            "",
        ]
    )
    print(text)
    if args.out:
        earlier = args.out.read_text() + "\n" if args.append and args.out.is_file() else ""
        args.out.write_text(earlier + text)


if __name__ == "__main__":
    main()
