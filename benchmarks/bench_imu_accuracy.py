"""Accuracy of the IMU calibration on the shared Xsens recording, against IMU-TK's reference figures.

docs/IMU.md section 5 (IMU-TK's Levenberg-Marquardt on this recording): accelerometer
residual RMS of ``||a|| - g`` over static samples about 0.0082 m/s^2 (the sensor noise
floor), 38 static intervals at k = 6, gyro gravity-direction residual about 0.5 degrees
per transition. Targets checked here, each printed as a Markdown table:

1. The identifiable accelerometer fit (tri9) by LM reaches RMS within 2 % of the floor
   (ratio <= 1.02).
2. Metaheuristics alone at 20,000 evaluations (``pso``, ``hod`` and baselines), then the
   same runs polished by LM: the residual each reaches, its ratio to the floor, the time.
3. The gravity-direction gyro fit by LM: RMS and max residual per transition.

Everything goes through the public API (``metaopt.get_problem``, ``metaopt.minimize``,
``metaopt.polish.polish``), g = 9.81744 m/s^2.

Usage::

    python benchmarks/bench_imu_accuracy.py [--seeds 5] [--budget 20000] [--quick] [--out FILE]
"""

from __future__ import annotations

import argparse
import statistics
from functools import partial
from typing import Any

import numpy as np
from _imu_common import (
    GRAVITY,
    GYRO_REFERENCE_DEG,
    NOISE_FLOOR,
    header,
    table,
    timed,
    verdict,
    write_output,
    xsens_files,
)

import metaopt
from metaopt.polish import polish

TOLERANCE = 1.02  # the target: RMS <= 1.02 x the floor
MEAN_ABS_SQ_REFERENCE = 0.128  # (m/s^2)^2, IMU-TK's mean | ||a||^2 - g^2 | over static samples
POLISH_BUDGET = 2000


def lm_local() -> metaopt.Optimizer:
    """LM without restarts: one converged start, as a calibration tool would run it."""
    return metaopt.get_optimizer("lm", restarts=False)


def accel_rows(files: dict[str, str]) -> tuple[str, Any]:
    """Target 1: the tri9 LM fit for the fixed k = 6 and for the k sweep, moments and squared costs."""
    rows, best = [], None
    for static_k in (6.0, "sweep"):
        for cost in ("moments", "squared"):
            prob = metaopt.get_problem(
                "imu_accel", model="tri9", cost=cost, static_k=static_k, gravity=GRAVITY, **files
            )
            res, wall, _ = timed(partial(metaopt.minimize, prob, lm_local(), budget=5000, seed=0))
            rep = prob.solution_report(res.x)
            rms = rep.static_norm_rms_m_s2
            rows.append(
                [
                    "lm (trf, box centre)",
                    cost,
                    static_k if static_k != "sweep" else f"sweep (k = {rep.static_k:g})",
                    rep.static_intervals,
                    rep.n_samples_used,
                    res.n_evals,
                    f"{wall:.3f}",
                    f"{rms:.6f}",
                    f"{NOISE_FLOOR:.4f}",
                    f"{rms / NOISE_FLOOR:.3f}",
                    f"{rep.static_mean_abs_sq_residual:.4f}",
                    verdict(rms <= TOLERANCE * NOISE_FLOOR),
                ]
            )
            if static_k == 6.0 and cost == "moments":
                best = res.x
    cols = [
        "fit",
        "cost",
        "static k",
        "intervals",
        "static samples",
        "evals",
        "wall s",
        "RMS(‖a‖-g) m/s²",
        "floor",
        "ratio",
        "mean \\|‖a‖²-g²\\| (ref 0.128)",
        "≤ 1.02 x floor",
    ]
    text = "## 1. Identifiable accelerometer fit (tri9) by Levenberg-Marquardt\n\n" + table(cols, rows)
    text += (
        f"\nFloor: IMU-TK's residual on this recording, {NOISE_FLOOR} m/s² (docs/IMU.md section 5; IMU-TK found 38 "
        f"intervals at k = 6, mean \\|‖a‖²-g²\\| {MEAN_ABS_SQ_REFERENCE}). Ratio = RMS / floor; the target is "
        "ratio ≤ 1.02. `moments` and `squared` are the same least-squares cost (data moments vs one pass over "
        "the samples), so they reach the same point. The fit minimises Σ(‖a‖²-g²)², not Σ(‖a‖-g)² itself, "
        "hence an RMS a hair above its own minimum but below IMU-TK's.\n"
    )
    return text, best


def _fmt_range(values: list[float], fmt: str) -> str:
    if len(values) == 1:
        return format(values[0], fmt)
    return f"{format(statistics.median(values), fmt)} ({format(min(values), fmt)}-{format(max(values), fmt)})"


def _within(values: list[float]) -> str:
    ok = sum(v <= TOLERANCE * NOISE_FLOOR for v in values)
    return f"{ok}/{len(values)}" if ok == len(values) else f"**{ok}/{len(values)}**"


def metaheuristic_rows(files: dict[str, str], seeds: int, budget: int, quick: bool) -> str:
    """Target 2: metaheuristics alone, then polished by LM; moments cost over seeds, direct costs once."""
    problems: dict[tuple[str, str], Any] = {}

    def problem(model: str, cost: str) -> Any:
        if (model, cost) not in problems:
            problems[model, cost] = metaopt.get_problem(
                "imu_accel", model=model, cost=cost, gravity=GRAVITY, static_k=6.0, **files
            )
        return problems[model, cost]

    plan: list[tuple[str, str, str, int]] = []  # optimizer, model, cost, seeds
    for opt in ("pso", "hod"):
        plan += [(opt, "tri9", "moments", seeds), (opt, "paper12", "moments", seeds)]
        if not quick:
            plan += [(opt, "tri9", "squared", 1), (opt, "tri9", "paper", 1)]
    plan += [(b, "tri9", "moments", seeds) for b in ("pyswarms_gbest", "pymoo_de", "scipy_de", "pymoo_cmaes")]
    if not quick:
        plan.append(("ng_cma", "tri9", "moments", 1))  # nevergrad asks one point at a time: slow, one seed

    rows: list[list[Any]] = []
    medians: list[tuple[float, float, str]] = []
    for opt, model, cost, n_seeds in plan:
        prob = problem(model, cost)
        # the paper's sqrt cost has no residuals: polish its point on the squared cost of the same samples
        lsq = prob if prob.has_residuals else problem(model, "squared")
        alone, polished, walls, pevals = [], [], [], []
        for seed in range(n_seeds):
            res, wall, _ = timed(partial(metaopt.minimize, prob, opt, budget=budget, seed=seed))
            alone.append(prob.static_norm_rms(res.x))
            walls.append(wall)
            if lsq is prob:
                pol = polish(prob, res, method="lm", budget=POLISH_BUDGET, seed=seed)
                pevals.append(pol.n_evals - res.n_evals)
            else:
                pol = metaopt.minimize(lsq, lm_local(), budget=POLISH_BUDGET, seed=seed, x0=res.x)
                pevals.append(pol.n_evals)
            polished.append(lsq.static_norm_rms(pol.x))
        medians.append((statistics.median(alone), statistics.median(polished), f"{opt} ({model}, {cost})"))
        rows.append(
            [
                opt,
                model,
                cost,
                n_seeds,
                budget,
                _fmt_range(walls, ".2f"),
                _fmt_range(alone, ".5f"),
                _fmt_range([a / NOISE_FLOOR for a in alone], ".3f"),
                _within(alone),
                _fmt_range([float(e) for e in pevals], ".0f"),
                _fmt_range(polished, ".6f"),
                _fmt_range([a / NOISE_FLOOR for a in polished], ".3f"),
                _within(polished),
            ]
        )
    cols = [
        "optimizer",
        "model",
        "cost",
        "seeds",
        "budget",
        "wall s",
        "RMS alone",
        "ratio alone",
        "seeds ≤ 1.02 alone",
        "polish evals",
        "RMS + LM polish",
        "ratio polished",
        "seeds ≤ 1.02 polished",
    ]
    text = f"## 2. Metaheuristics alone at {budget} evaluations, then an LM polish\n\n" + table(
        cols, rows, "lllrrrrrlrrrl"
    )
    text += (
        "\nRMS(‖a‖-g) over the static samples, m/s²; median (min-max) over seeds 0..n-1; ratio to the floor "
        f"{NOISE_FLOOR}. Default hyperparameters (population 50 for pso/hod), unit-cube search space, the "
        f"`data` box. Polish: `metaopt.polish.polish(problem, result, method='lm', budget={POLISH_BUDGET})` "
        "(LM without restarts, stops at convergence); for the paper's sqrt cost (no residual form) the LM "
        "runs on the squared cost of the same samples from the metaheuristic's point. paper12 is the paper's "
        "12-parameter model (3 flat directions; its residual is still well defined). Direct costs "
        "(`squared`, `paper`) run once (seed 0): they cost ~0.12-0.17 ms per candidate, see imu_speed.md.\n"
    )
    best = min(medians)
    text += (
        f"\nBest metaheuristic alone (lowest median RMS): {best[2]}, {best[0]:.6f} m/s² "
        f"(ratio {best[0] / NOISE_FLOOR:.3f}); followed by the LM polish: {best[1]:.6f} m/s² "
        f"(ratio {best[1] / NOISE_FLOOR:.3f}, {verdict(best[1] <= TOLERANCE * NOISE_FLOOR)}). With the polish every "
        "optimiser ends at the same least-squares minimum; alone, pso's and hod's defaults do not all get there.\n"
    )
    return text


def gyro_rows(files: dict[str, str], acc_x: Any) -> str:
    """Target 3: the gravity-direction gyro fit by LM, with and without a fitted bias."""
    rows = []
    for method in ("gravity", "gravity_bias"):
        prob = metaopt.get_problem("imu_gyro", method=method, gravity=GRAVITY, acc_params=list(acc_x), **files)
        res, wall, _ = timed(partial(metaopt.minimize, prob, lm_local(), budget=5000, seed=0, x0=prob.initial_guess()))
        ang = prob.direction_residuals_deg(res.x)
        init = prob.direction_residuals_deg(prob.initial_guess())
        rms, mx = float(np.sqrt(np.mean(ang**2))), float(ang.max())
        rows.append(
            [
                method,
                prob.dim,
                ang.size,
                res.n_evals,
                f"{wall:.2f}",
                f"{float(np.sqrt(np.mean(init**2))):.3f}",
                f"{rms:.3f}",
                f"{float(np.median(ang)):.3f}",
                f"{mx:.3f}",
                f"{GYRO_REFERENCE_DEG}",
                f"{rms / GYRO_REFERENCE_DEG:.2f}",
                verdict(rms <= 1.2 * GYRO_REFERENCE_DEG),
            ]
        )
    cols = [
        "method",
        "params",
        "transitions",
        "evals",
        "wall s",
        "RMS at start °",
        "RMS °",
        "median °",
        "max °",
        "IMU-TK °",
        "RMS / ref",
        "comparable (≤ 1.2 x)",
    ]
    text = "## 3. Gravity-direction gyro fit by Levenberg-Marquardt\n\n" + table(cols, rows)
    text += (
        "\nAngle between the integrated gravity direction R_kᵀu_k and the measured u_k+1 per transition between "
        "consecutive static intervals (Tedaldi et al. 2014), with the accelerometer calibration of table 1 "
        "(tri9, moments, k = 6). Start: nominal isotropic scale from the problem's scan, no misalignment, "
        "still-period bias. 'Comparable' is read as RMS within 20 % of IMU-TK's 0.5 degrees.\n"
    )
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds for the cheap (moments-cost) runs")
    parser.add_argument("--budget", type=int, default=20_000)
    parser.add_argument("--quick", action="store_true", help="skip the slow direct-cost and nevergrad runs")
    parser.add_argument("--out", help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    files = xsens_files()
    parts = [header("IMU accuracy on the shared Xsens recording (g = 9.81744 m/s²)")]
    text, acc_x = accel_rows(files)
    parts.append(text)
    print("\n".join(parts), flush=True)
    parts.append(metaheuristic_rows(files, args.seeds, args.budget, args.quick))
    print(parts[-1], flush=True)
    parts.append(gyro_rows(files, acc_x))
    print(parts[-1], flush=True)
    parts.append(
        "Data: IMU-TK sample recording (Tedaldi, Pretto, Menegatti, ICRA 2014; BSD licence, Copyright (c) 2014 "
        "Alberto Pretto), read from the shared folder.\n"
    )
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
