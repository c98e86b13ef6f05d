"""Why the paper's HOD stalls: its noise sigma, the society's spread and the best value per generation.

For ``hod`` (as published, Eq. 23: ``sigma_i = S sum_j exp(-|f_i - f_j|)``) and each variant
(``hod_adaptive``, ``hod_annealed``), on the IMU accelerometer problem (shared recording,
tri9, moments cost), shifted 10-D Sphere and shifted 10-D Rastrigin, one seed, the
optimiser is driven by hand (ask/tell in the unit cube, as :func:`metaopt.minimize` does)
and after every generation this records:

* sigma: the mean over individuals (and dimensions) of the noise standard deviation used
  for the next move, in unit-cube coordinates (for ``hod`` recomputed from Eq. 23 with
  the kernel of :mod:`metaopt.optimizers.hod`);
* spread: the mean over dimensions of the population's standard deviation;
* best: the best value seen so far.

It prints a Markdown table at a few generations and saves a PNG of the three curves.

Usage::

    python benchmarks/bench_hod_diagnosis.py [--budget 20000] [--seed 0] [--out FILE.md] [--png FILE.png]
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
from _imu_common import GRAVITY, header, table, write_output, xsens_files

import metaopt
from metaopt.minimize import make_rng
from metaopt.optimizers.hod import noise_sigma

OPTIMIZERS = ("hod", "hod_adaptive", "hod_annealed")


def trace(problem: Any, name: str, budget: int, seed: int) -> dict[str, np.ndarray]:
    """Run ``name`` on ``problem`` for ``budget`` evaluations; per generation sigma, spread, best."""
    opt = metaopt.get_optimizer(name)
    d = problem.dim
    opt.setup(np.zeros(d), np.ones(d), make_rng(seed), budget=budget)
    lo, width = problem.lower, problem.upper - problem.lower
    sig, spr, best = [], [], []
    n_evals, b = 0, np.inf
    while n_evals + opt.popsize <= budget:
        X = opt.ask()
        f = problem.evaluate(lo + X * width)
        f = np.where(np.isfinite(f), f, np.inf)
        n_evals += len(f)
        b = min(b, float(f.min()))
        opt.tell(X, f)
        # hod: Eq. 23 recomputed from the values just told; the variants keep the sigma they used
        s = noise_sigma(f, float(opt.strength), ~np.eye(len(f), dtype=bool)) if name == "hod" else opt.sigma
        # hod_adaptive: the spread of the opinions held (its noise scale); else of the population told
        spread = opt.spread.mean() if hasattr(opt, "spread") else X.std(axis=0).mean()
        sig.append(float(np.mean(s)))
        spr.append(float(spread))
        best.append(b)
    return {"sigma": np.array(sig), "spread": np.array(spr), "best": np.array(best)}


def problems() -> dict[str, tuple[Any, float]]:
    """name -> (problem, f_opt)."""
    out: dict[str, tuple[Any, float]] = {}
    try:
        files = xsens_files()
    except SystemExit as exc:  # the recording is optional here: the synthetic functions still run
        print(exc)
    else:
        p = metaopt.get_problem("imu_accel", model="tri9", cost="moments", gravity=GRAVITY, static_k=6.0, **files)
        out["imu_accel (tri9, moments)"] = (p, 0.0)
    for fn in ("sphere", "rastrigin"):
        p = metaopt.get_problem(fn, dim=10)
        out[f"{fn} 10-D (shifted)"] = (p, float(p.f_opt or 0.0))
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--budget", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", help="also write the Markdown to this file")
    parser.add_argument("--png", help="save the plot here")
    args = parser.parse_args(argv)
    parts = [header("Diagnosis: HOD's disintegrating force against the society's spread")]
    traces: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    for label, (prob, f_opt) in problems().items():
        traces[label] = {}
        rows = []
        for name in OPTIMIZERS:
            tr = trace(prob, name, args.budget, args.seed)
            tr["best"] = tr["best"] - f_opt
            traces[label][name] = tr
            n = len(tr["best"])
            for g in sorted(g for g in {0, 9, 49, 99, n // 2, n - 1} if g < n):
                rows.append(
                    [
                        name,
                        g + 1,
                        f"{tr['sigma'][g]:.3g}",
                        f"{tr['spread'][g]:.3g}",
                        f"{tr['sigma'][g] / tr['spread'][g]:.3g}" if tr["spread"][g] > 0 else "inf",
                        f"{tr['best'][g]:.4g}",
                    ]
                )
        text = f"## {label}, seed {args.seed}, {args.budget} evaluations (population 50)\n\n"
        text += table(["optimizer", "generation", "sigma", "spread", "sigma / spread", "best - f_opt"], rows)
        parts.append(text)
        print(text, flush=True)
    parts.append(
        "sigma: mean noise standard deviation of the next move (unit cube); for hod Eq. 23 with S = 0.1, "
        "sigma_i = S sum_j exp(-|f_i - f_j|), which tends to S (n - 1) = 4.9 as the values agree. spread: mean "
        "over dimensions of the population's standard deviation (for hod_adaptive: of the opinions held).\n\n"
        "Reading: in hod the noise is tiny while the values differ by much more than 1 (IMU, generation 1) and "
        "grows as they agree, so it settles where the noise keeps them just apart: sigma stays at about a tenth "
        "of the box and the spread with it, and the best stops improving once the noise is larger than the "
        "distance still to go. The level is set by S and by the scale of f, not by progress. hod_adaptive keeps "
        "sigma a fixed multiple of the spread (the success rule sets it) and both shrink together "
        "geometrically while the best follows; hod_annealed's sigma decays on its schedule and the spread "
        "follows it, so its precision is bounded by the schedule (IMU: it slows down before reaching the "
        "minimum).\n"
    )
    if args.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(len(traces), 3, figsize=(13, 3.2 * len(traces)), squeeze=False)
        for r, (label, by_opt) in enumerate(traces.items()):
            for c, key in enumerate(("sigma", "spread", "best")):
                ax = axes[r][c]
                for name, tr in by_opt.items():
                    y = np.maximum(tr[key], 1e-300)
                    ax.semilogy(np.arange(1, len(y) + 1), y, label=name)
                ax.set_title(f"{label}: {key if key != 'best' else 'best - f_opt'}", fontsize=9)
                ax.set_xlabel("generation")
                if r == 0 and c == 0:
                    ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.png, dpi=100)
        print(f"plot saved to {args.png}")
        parts.append(f"\nPlot: `{args.png}`.\n")
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
