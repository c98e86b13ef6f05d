"""Seconds per TAB: the installed bash function answering from the cache, against Hydra answering the query.

Both measured as a user's shell runs them (bash sources the installed function, then calls it as a TAB
would), interleaved, ``--repeats`` rounds; medians with min-max. The cache is filled by ``-sc install=bash``
in a private ``XDG_CACHE_HOME`` first. Target (issue 21): under 0.5 s per TAB.

    python benchmarks/bench_completion.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import cpu_model, utc_now

REPO = Path(__file__).resolve().parents[1]
LINES = (
    "optimizer=ng_",
    "problem=imu_accel problem.mo",
    "problem=imu_accel_tri9 optimizer=hod seed=3 optimizer.",
)


def _tab(line: str) -> str:
    return (
        f'COMP_LINE="{sys.executable} -m metaopt {line}"; COMP_POINT=${{#COMP_LINE}}\n'
        'read -ra COMP_WORDS <<< "$COMP_LINE"; COMP_CWORD=$(( ${#COMP_WORDS[@]} - 1 ))\n'
        "hydra_bash_completion\n"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "XDG_CACHE_HOME": tmp, "PYTHONPATH": str(REPO)}
        env.pop("HYDRA_FULL_ERROR", None)
        t0 = time.perf_counter()
        script = subprocess.run(
            [sys.executable, "-m", "metaopt", "-sc", "install=bash"],
            capture_output=True,
            text=True,
            env=env,
            check=True,
        ).stdout
        install_s = time.perf_counter() - t0
        (Path(tmp) / "install.sh").write_text(script)
        rows = []
        for line in LINES:
            cached, hydra = [], []
            for _ in range(args.repeats):  # interleaved: the same load for both
                t = time.perf_counter()
                subprocess.run(["bash", "-c", f"source {tmp}/install.sh\n{_tab(line)}"], env=env, check=True)
                cached.append(time.perf_counter() - t)
                comp = f"metaopt {line}"
                t = time.perf_counter()
                subprocess.run(
                    [sys.executable, "-m", "metaopt", "-sc", "query=bash"],
                    env={**env, "COMP_LINE": comp, "COMP_POINT": str(len(comp))},
                    capture_output=True,
                    check=True,
                )
                hydra.append(time.perf_counter() - t)
            rows.append((line, cached, hydra))
    load = os.getloadavg()
    print(f"## Seconds per TAB: the cache against Hydra's query, {args.repeats} interleaved rounds\n")
    print(
        f"Machine: {cpu_model()}, {os.cpu_count()} cores; Python {sys.version.split()[0]}; {utc_now()}; "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (after the run). "
        f"Command: `python benchmarks/bench_completion.py --repeats {args.repeats}`.\n"
    )
    print(f"`-sc install=bash` (asks Hydra once per stem, fills the cache): {install_s:.1f} s.\n")
    print("| line before TAB (after `python -m metaopt`) | cached TAB s, median (min-max) | Hydra query s | ratio |")
    print("|---|---:|---:|---:|")
    for line, cached, hydra in rows:
        c, h = statistics.median(cached), statistics.median(hydra)
        print(
            f"| `{line}` | {c:.3f} ({min(cached):.3f}-{max(cached):.3f}) | "
            f"{h:.2f} ({min(hydra):.2f}-{max(hydra):.2f}) | {h / c:.1f}x |"
        )


if __name__ == "__main__":
    main()
