"""The HOD rows of issue 22's table: ``hod`` / ``hod_adaptive`` per evaluation against a bare numpy PSO.

10-D sphere, population 50, 50,000 evaluations. Each side is one whole run, timed in CPU
seconds of this process (objective included); the bare PSO and the two optimisers are
interleaved within each repeat, so load on a shared machine affects them alike, and the
ratio is the median of the per-repeat ratios (spread: min-max over repeats). A third row
checks issue 21 section 3: the first ``hod`` run of a fresh process against its second,
so an import inside the timed run (scipy.spatial, 1.6-1.9 s cold) would show.

``rows()`` returns the rows for the lean benchmark of issue 22; run this file to print them::

    python benchmarks/_lean_hod.py [--repeats 7] [--out benchmarks/results/lean_hod.md]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from _bare_pso import BUDGET, LOWER, POPSIZE, UPPER, bare_hod, bare_pso, sphere
from _imu_common import header, table, write_output
from _loop_profile import hod_profile

from metaopt import FunctionProblem, minimize
from metaopt.optimizers import hod as H
from metaopt.optimizers.hod import HOD

POP = POPSIZE
TARGET = 2.0
REPO = Path(__file__).resolve().parents[1]


class MachineDependentHOD(HOD):
    """``hod`` with the kernel it had before it was made CPU-independent: BLAS drift, numpy's ``exp``.

    Only to measure what the CPU independence costs; same Eq. 21-23, other last bits.
    """

    def _tell(self, X: np.ndarray, f: np.ndarray) -> None:
        rank = H.social_rank(f)
        W = H.influence_weights(rank, H.opinion_distances(X), self._neighbours)
        with np.errstate(invalid="ignore"):
            gap = np.abs(f[:, None] - f[None, :])
        if not np.isfinite(f).all():
            gap = np.where(np.isnan(gap), 0.0, gap)
        sigma = float(self.strength) * np.where(self._neighbours, np.exp(-gap), 0.0).sum(axis=1)
        z = self.rng.standard_normal(X.shape)
        self.O = H.opinion_update(X, H.opinion_drift(X, W), sigma, z, H.moving_mask(f), self.lower, self.upper)


def cpu_seconds(run: Any) -> float:
    t = time.process_time()
    run()
    return time.process_time() - t


def _first_and_second_run() -> tuple[float, float]:
    """``Result.wall_time`` (the run's clock, which reports divide) of a fresh process's first and second ``hod`` run.

    Set-up (where ``hod`` imports scipy.spatial and builds its exp table) is outside that clock.
    """
    code = (
        "import json, numpy as np\n"
        "from metaopt import FunctionProblem, minimize\n"
        "p = FunctionProblem(lambda X: np.sum(X * X, axis=1), np.full(10, -5.0), np.full(10, 5.0))\n"
        "out = []\n"
        "for s in (0, 1):\n"
        "    out.append(minimize(p, 'hod', budget=5000, seed=s).wall_time)\n"
        "print(json.dumps(out))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    first, second = json.loads(proc.stdout.strip().splitlines()[-1])
    return first, second


def _ratio_text(ratios: list[float]) -> str:
    return f"{statistics.median(ratios):.2f}x (CPU; {min(ratios):.2f}-{max(ratios):.2f})"


def rows(repeats: int = 7) -> list[dict[str, Any]]:
    """The HOD rows: what / today (median ratio with its spread) / target / ratio (the median)."""
    problem = FunctionProblem(sphere, LOWER, UPPER)
    names = ("hod", "hod_adaptive")
    optimizers: dict[str, Any] = {"hod": "hod", "hod_adaptive": "hod_adaptive", "before": MachineDependentHOD()}
    for opt in optimizers.values():  # warm: imports and first-call costs are not what is compared
        minimize(problem, opt, budget=2 * POP, seed=0)
    bare_pso(budget=2 * POP)
    bare_hod(budget=2 * POP)
    ratios: dict[str, list[float]] = {n: [] for n in optimizers}
    before: list[float] = []
    own: list[float] = []  # the bare HOD against the bare PSO
    for seed in range(repeats):
        base = cpu_seconds(lambda s=seed: bare_pso(seed=s))
        own.append(cpu_seconds(lambda s=seed: bare_hod(seed=s)) / base)
        secs = {}
        for name in list(optimizers) if seed % 2 == 0 else list(optimizers)[::-1]:
            opt = optimizers[name]
            secs[name] = cpu_seconds(lambda o=opt, s=seed: minimize(problem, o, budget=BUDGET, seed=s))
            ratios[name].append(secs[name] / base)
        before.append(secs["hod"] / secs["before"])
    out = [
        {
            "what": f"`{name}` per evaluation, 10-D sphere, pop 50, 50k evaluations, against a bare 20-line numpy PSO",
            "today": _ratio_text(ratios[name]),
            "target": f"<= {TARGET:.1f}x",
            "ratio": statistics.median(ratios[name]),
        }
        for name in names
    ]
    hod_vs_bare = [h / b for h, b in zip(ratios["hod"], own, strict=True)]
    out += [
        {
            "what": "a bare 20-line numpy HOD (np.exp, BLAS, cdist; no framework) against the bare PSO: "
            "HOD's own arithmetic",
            "today": _ratio_text(own),
            "target": "-",
            "ratio": statistics.median(own),
        },
        {
            "what": "`hod` against that bare numpy HOD: the framework and the CPU-independent kernels",
            "today": _ratio_text(hod_vs_bare),
            "target": "-",
            "ratio": statistics.median(hod_vs_bare),
        },
    ]
    out.append(
        {
            "what": "`hod`, CPU-independent kernel, against its kernel before (BLAS drift, numpy exp): the cost",
            "today": _ratio_text(before),
            "target": "small",
            "ratio": statistics.median(before),
        }
    )
    firsts = [_first_and_second_run() for _ in range(3)]
    first_ratio = [a / b for a, b in firsts]
    out.append(
        {
            "what": "`hod`'s first run in a fresh process against its second (5k evals, run clock): no import timed",
            "today": f"{statistics.median(first_ratio):.2f}x (wall; {min(first_ratio):.2f}-{max(first_ratio):.2f})",
            "target": "<= 1.2x",
            "ratio": statistics.median(first_ratio),
        }
    )
    return out


READING = """
Reading. The 2.0x target is below what HOD's own arithmetic costs: the bare 20-line numpy
HOD (np.exp, a BLAS product, cdist, no framework; `benchmarks/_bare_pso.py`) already takes
about 3x the bare PSO, since a HOD generation does O(n^2 d) work (the distances d_ij and
Eq. 22's sum, 25,000 products each for n = 50, d = 10) and 1,225 exponentials (Eq. 23),
where PSO does O(n d). `hod` itself adds the run loop's books and the CPU independence:
`portable_exp` builds exp from about 20 rounded numpy operations where np.exp is one call
(whose bits depend on the CPU), and Eq. 22's sum in index order is a (50, 10, 50) product
and an ordered reduction where BLAS does one call. The profile above gives each part's
microseconds per generation.
"""


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    result = rows(args.repeats)
    parts = [
        header("HOD per evaluation against a bare numpy PSO (issue 22)"),
        f"Median of {args.repeats} interleaved repeats (min-max in brackets); CPU seconds of whole runs.\n",
        table(["what", "today", "target"], [[r["what"], r["today"], r["target"]] for r in result]),
        "\nWhere one `hod` generation goes (population 50, 10-D, a mid-run state; CPU us, fastest of 40 rounds):\n",
        table(["step", "us", "of a bare PSO generation"], hod_profile()),
        READING,
    ]
    print("\n".join(parts))
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
