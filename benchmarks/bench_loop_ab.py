"""``pso``, ``hod`` and ``hod_adaptive`` against their own code at an earlier commit: same bits, time per run.

The optimisers' modules of ``--base`` (a git commit; default ``main``) are loaded beside the
current ones (``git show``, registered under no name), and both versions run the bench_lean
workload (10-D sphere, population 50, ``--budget`` evaluations) with the same seed:
their histories and results must be the same bits, and their CPU times, with the bare PSO's,
are taken in turns within each repeat (order alternated), so that a shared machine's load
falls on both alike. The ratio of each repeat is ``current / base``; the table gives the
median with the lowest and highest.

    python benchmarks/bench_loop_ab.py [--base main] [--repeats 7] [--budget 20000] [--out FILE]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # as bench_lean
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import types  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

from _bare_pso import LOWER, POPSIZE, UPPER, bare_pso, sphere  # noqa: E402
from _imu_common import header, table, write_output  # noqa: E402

from metaopt import FunctionProblem, minimize  # noqa: E402
from metaopt.optimizers.hod import HOD  # noqa: E402
from metaopt.optimizers.hod_adaptive import HODAdaptive  # noqa: E402
from metaopt.optimizers.pso import PSO  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
MODULES = {"pso": "PSO", "hod": "HOD", "hod_adaptive": "HODAdaptive"}


def base_module(commit: str, name: str) -> types.ModuleType:
    """``metaopt/optimizers/<name>.py`` at ``commit`` as a module ``base_<name>`` (its registration left out)."""
    path = f"metaopt/optimizers/{name}.py"
    src = subprocess.run(["git", "show", f"{commit}:{path}"], cwd=REPO, capture_output=True, text=True, check=True)
    code = re.sub(r"^@register_optimizer\(.*\)\n", "", src.stdout, flags=re.M)
    code = code.replace("from metaopt.optimizers.hod import", "from base_hod import")  # hod_adaptive's kernels
    module = types.ModuleType(f"base_{name}")
    module.__file__ = f"{commit}:{path}"
    sys.modules[module.__name__] = module
    exec(compile(code, module.__file__, "exec"), module.__dict__)
    return module


def cpu(fn: Any) -> float:
    t = time.process_time()
    fn()
    return time.process_time() - t


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default="main", help="the git commit to compare with (default: main)")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--budget", type=int, default=20_000)
    ap.add_argument("--out", help="write the Markdown here too")
    args = ap.parse_args(argv)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", args.base], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.strip()
    base_module(commit, "hod")
    current = {"pso": PSO, "hod": HOD, "hod_adaptive": HODAdaptive}
    base = {name: getattr(base_module(commit, name), cls) for name, cls in MODULES.items()}
    problem = FunctionProblem(sphere, LOWER, UPPER)

    def run(cls: Any, seed: int) -> Any:
        return minimize(problem, cls(popsize=POPSIZE), budget=args.budget, seed=seed)

    same = {}
    for name in MODULES:
        a, b = run(current[name], 1), run(base[name], 1)
        same[name] = a.history.tobytes() == b.history.tobytes() and a.x.tobytes() == b.x.tobytes()
    bare_pso(budget=2 * POPSIZE)
    times: dict[str, list[float]] = {k: [] for k in ["bare", *(f"{n} {s}" for n in MODULES for s in ("new", "base"))]}
    for rep in range(args.repeats):
        times["bare"].append(cpu(lambda s=rep: bare_pso(budget=args.budget, seed=s)))
        for name in MODULES:
            pair = [("new", current[name]), ("base", base[name])]
            for side, cls in pair if rep % 2 == 0 else pair[::-1]:
                times[f"{name} {side}"].append(cpu(lambda c=cls, s=rep: run(c, s)))

    def spread(values: list[float]) -> str:
        return f"{statistics.median(values):.2f}x ({min(values):.2f}-{max(values):.2f})"

    body = []
    for name in MODULES:
        new, old, bare = times[f"{name} new"], times[f"{name} base"], times["bare"]
        body.append(
            [
                f"`{name}`",
                "yes" if same[name] else "**no**",
                spread([n / o for n, o in zip(new, old, strict=True)]),
                spread([o / b for o, b in zip(old, bare, strict=True)]),
                spread([n / b for n, b in zip(new, bare, strict=True)]),
            ]
        )
    text = "\n".join(
        [
            header(f"pso, hod, hod_adaptive: this code against commit {commit}"),
            f"10-D sphere, population 50, {args.budget} evaluations per run, seed per repeat; CPU seconds of whole "
            f"runs (objective included), {args.repeats} repeats, the two versions in alternating order; "
            "median (lowest-highest) of the per-repeat ratios.\n",
            table(
                ["optimizer", "same bits as the base", "this / base", "base / bare PSO", "this / bare PSO"],
                body,
                align="llrrr",
            ),
        ]
    )
    print(text)
    write_output([text], args.out)


if __name__ == "__main__":
    main()
