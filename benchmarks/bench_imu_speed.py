"""Speed of the IMU calibration on the shared Xsens recording.

Targets (from the project's issue), each printed as a Markdown table:

1. The whole accelerometer + gyroscope calibration by Levenberg-Marquardt takes under
   1 s from loaded data (accelerometer fit + gyro fit, with the gyro problem's set-up:
   still-period bias, motion steps, scale scan). File loading and static detection are
   timed separately; every ``get_problem`` call loads and detects once, so they are
   subtracted to give the "from loaded data" figure.
2. Per-candidate evaluation cost of the ``paper``, ``squared`` and ``moments`` costs at a
   batch of 50 (the issue's prototype: 3.6 us per candidate with moments vs 3.9 ms direct,
   relative difference 6.5e-12), and the relative difference of the moments cost to the
   direct squared cost here.
3. 20,000-evaluation ``pso`` and ``hod`` runs on the accelerometer: under 10 s with the
   direct costs (paper, squared; evaluation vectorised over the population), under 0.5 s
   with the moments cost; side by side, same seed, same budget.

Both wall time and CPU time of this process are printed: the machine is shared, and the
CPU time is less affected by other jobs (numpy may use two threads, so CPU can exceed wall).

Usage::

    python benchmarks/bench_imu_speed.py [--repeats 5] [--budget 20000] [--out FILE]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
from _imu_common import GRAVITY, NOISE_FLOOR, header, table, timed, verdict, write_output, xsens_files

import metaopt
from problems.imu.data.recording import load_recording
from problems.imu.data.static import detect_static

BATCH = 50
DEFAULT_THREADS = "default"


def blas(threads: int | str) -> contextlib.AbstractContextManager[Any]:
    """Limit the BLAS threads (threadpoolctl) for ``threads`` an int; ``"default"``: numpy's own setting."""
    if threads == DEFAULT_THREADS:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=int(threads))


def blas_default() -> str:
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return "unknown (threadpoolctl not installed)"
    return ", ".join(f"{i['internal_api']} {i['num_threads']} threads" for i in threadpool_info()) or "none found"


def thread_options() -> list[int | str]:
    """The BLAS settings compared: numpy's default, and 1 thread when threadpoolctl is available."""
    try:
        import threadpoolctl  # noqa: F401
    except ImportError:
        return [DEFAULT_THREADS]
    return [DEFAULT_THREADS, 1]


PROTOTYPE = "3.6 us (moments) vs 3.9 ms (direct), relative difference 6.5e-12"


def lm_local() -> metaopt.Optimizer:
    return metaopt.get_optimizer("lm", restarts=False)


def _median_times(fn: Callable[[], Any], repeats: int) -> tuple[Any, float, float]:
    out, walls, cpus = None, [], []
    for _ in range(repeats):
        out, w, c = timed(fn)
        walls.append(w)
        cpus.append(c)
    return out, statistics.median(walls), statistics.median(cpus)


STEPS = ("load", "detect", "acc_build", "acc_fit", "gyro_build", "gyro_fit")
Config = tuple[int | str, float]  # (BLAS threads, LM ftol = xtol = gtol)


def _step(fn: Callable[[], Any]) -> tuple[Any, tuple[float, float]]:
    out, wall, cpu = timed(fn)
    return out, (wall, cpu)


def _calibrate_once(files: dict[str, str], tol: float) -> tuple[dict[str, tuple[float, float]], dict[str, Any]]:
    """One whole calibration, each step timed ``(wall, CPU)``, and what it found."""
    lm = partial(metaopt.get_optimizer, "lm", restarts=False, ftol=tol, xtol=tol, gtol=tol)
    t: dict[str, tuple[float, float]] = {}
    rec, t["load"] = _step(partial(load_recording, files["data"], files["gyro_data"]))
    _, t["detect"] = _step(partial(detect_static, rec.t, rec.acc, k=6.0))
    acc, t["acc_build"] = _step(
        partial(metaopt.get_problem, "imu_accel", model="tri9", cost="moments", gravity=GRAVITY, **files)
    )
    ra, t["acc_fit"] = _step(partial(metaopt.minimize, acc, lm(), budget=5000, seed=0))
    gyro, t["gyro_build"] = _step(
        partial(metaopt.get_problem, "imu_gyro", method="gravity", gravity=GRAVITY, acc_params=list(ra.x), **files)
    )
    rg, t["gyro_fit"] = _step(partial(metaopt.minimize, gyro, lm(), budget=5000, seed=0, x0=gyro.initial_guess()))
    ang = gyro.direction_residuals_deg(rg.x)
    facts = {
        "acc_evals": ra.n_evals,
        "gyro_evals": rg.n_evals,
        "acc_rms": acc.static_norm_rms(ra.x),
        "gyro_rms": float(np.sqrt(np.mean(ang**2))),
    }
    return t, facts


def _label(cfg: Config) -> str:
    threads, tol = cfg
    return f"{'BLAS default' if threads == DEFAULT_THREADS else f'BLAS {threads} thread'}, tol {tol:g}"


def whole_calibration(files: dict[str, str], repeats: int) -> str:
    """Target 1: accelerometer fit + gyro fit by LM, step by step, median of ``repeats``, side by side configs."""
    threads = thread_options()
    configs: list[Config] = [(th, 1e-10) for th in threads] + [(threads[-1], 1e-6)]
    runs: dict[Config, list[dict[str, tuple[float, float]]]] = {c: [] for c in configs}
    facts: dict[Config, dict[str, Any]] = {}
    for _ in range(repeats):
        for cfg in configs:  # interleaved, so that load from other jobs affects all alike
            with blas(cfg[0]):
                t, facts[cfg] = _calibrate_once(files, cfg[1])
            runs[cfg].append(t)

    def med(cfg: Config, key: str, i: int) -> float:
        return statistics.median(r[key][i] for r in runs[cfg])

    def evals(key: str) -> str:
        return " / ".join(str(facts[c][key]) for c in configs)

    labels = {
        "load": "read both files (`load_recording`)",
        "detect": "static detection k = 6 (`detect_static`)",
        "acc_build": "`get_problem('imu_accel', tri9, moments)`: load + detect + moments",
        "acc_fit": f"accelerometer LM (evaluations: {evals('acc_evals')})",
        "gyro_build": "`get_problem('imu_gyro', gravity, acc_params)`: load + detect + bias, motions, scale scan",
        "gyro_fit": f"gyro LM (evaluations: {evals('gyro_evals')})",
    }
    rows = [[labels[k], *[f"{med(c, k, i):.3f}" for c in configs for i in (0, 1)]] for k in STEPS]
    total = {c: [sum(med(c, k, i) for k in STEPS[2:]) for i in (0, 1)] for c in configs}
    net = {c: [total[c][i] - 2 * (med(c, "load", i) + med(c, "detect", i)) for i in (0, 1)] for c in configs}
    rows.append(
        ["**end to end through the API** (the four calls above)", *[f"{v:.3f}" for c in configs for v in total[c]]]
    )
    rows.append(["minus 2 x (load + detect): **from loaded data**", *[f"{v:.3f}" for c in configs for v in net[c]]])
    rows.append(["target: from loaded data < 1 s", *[verdict(v < 1.0) for c in configs for v in net[c]]])
    cols = ["step", *[f"{kind} s ({_label(c)})" for c in configs for kind in ("wall", "CPU")]]
    text = f"## 1. Whole calibration by Levenberg-Marquardt (median of {repeats})\n\n" + table(cols, rows)
    res = " / ".join(f"{facts[c]['acc_rms']:.7f}" for c in configs)
    gres = " / ".join(f"{facts[c]['gyro_rms']:.5f}" for c in configs)
    text += (
        f"\nIMU-TK: 0.8-1.8 s (docs/IMU.md section 5). BLAS default here: {blas_default()}; '1 thread' limits it "
        "with threadpoolctl (on this loaded 2-core machine a 2-thread BLAS often waits for a core: see table 2). "
        "'tol' is LM's ftol = xtol = gtol for both fits (1e-10 is the `lm` default). Included in 'from loaded "
        "data': the accelerometer moments (one pass over the static samples and a 10x10 QR), its LM fit (tri9, "
        "10 moment residuals, box centre start), the gyro set-up (gravity directions, still-period bias, motion "
        "steps, and the isotropic scale scan over 118 candidates that starts the fit) and the gyro LM (9 "
        "parameters, 37 transitions, batched Jacobian). Not included: reading the files and static detection "
        "(rows 1-2, done once per `get_problem` call, so subtracted twice). CPU time is this process's (less "
        "sensitive to the other jobs on the machine). Results, in column order: accelerometer RMS "
        f"{res} m/s² (floor {NOISE_FLOOR}), gyro direction residual RMS {gres}°.\n"
    )
    return text


def per_candidate(problems: dict[tuple[str, str], Any], repeats: int) -> str:
    """Target 2: evaluation time per candidate at a batch of 50, and moments vs direct agreement."""
    rng = np.random.default_rng(0)
    rows = []
    n_samples: dict[str, int] = {}
    for model in ("tri9", "paper12"):
        sq, mo = problems[model, "squared"], problems[model, "moments"]
        X_box = sq.lower + rng.random((BATCH, sq.dim)) * (sq.upper - sq.lower)
        x_lm = metaopt.minimize(mo, lm_local(), budget=5000, seed=0).x
        n_samples[model] = sq.solution_report(x_lm).n_samples_used
        X_near = x_lm + 1e-3 * (sq.upper - sq.lower) * rng.standard_normal((BATCH, sq.dim))
        diffs = {}
        for label, X in (("random in the box", X_box), ("near the optimum", X_near)):
            fs, fm = sq.evaluate(X), mo.evaluate(X)
            diffs[label] = float(np.max(np.abs(fm - fs) / np.abs(fs)))
        threads = thread_options()
        per: dict[tuple[str, int | str], float] = {}
        for cost in ("paper", "squared", "moments"):
            prob = problems[model, cost]
            n_inner = 3 if cost != "moments" else 200
            for th in threads:
                ts = []
                with blas(th):
                    for _ in range(repeats):
                        t0 = time.perf_counter()
                        for _ in range(n_inner):
                            prob.evaluate(X_box)
                        ts.append((time.perf_counter() - t0) / (n_inner * BATCH))
                per[cost, th] = statistics.median(ts)
        for cost in ("paper", "squared", "moments"):
            rows.append(
                [
                    model,
                    cost,
                    n_samples[model] if cost != "moments" else "10 x 10 moments",
                    *[f"{per[cost, th] * 1e6:.2f}" for th in threads],
                    *[f"{per[cost, th] / per['moments', th]:.0f}" for th in threads],
                    "-" if cost != "moments" else f"{diffs['random in the box']:.1e}",
                    "-" if cost != "moments" else f"{diffs['near the optimum']:.1e}",
                ]
            )
    names = ["BLAS default" if th == DEFAULT_THREADS else f"BLAS {th} thread" for th in thread_options()]
    cols = [
        "model",
        "cost",
        "samples per evaluation",
        *[f"us per candidate, {n}" for n in names],
        *[f"x moments, {n}" for n in names],
        "rel. diff. to squared (random)",
        "rel. diff. (near optimum)",
    ]
    text = f"## 2. Evaluation cost per candidate, batch of {BATCH} (median of {repeats})\n\n" + table(cols, rows)
    text += (
        f"\nThe issue's prototype: {PROTOTYPE}. Relative difference = max over the batch of "
        "\\|f_moments - f_squared\\| / f_squared, the same candidates (random in the `data` box, and the LM "
        "optimum plus 0.1 % of the box width). Direct costs: one matrix product of the candidates' 10 "
        "coefficients with cached sample features (chunked), then sqrt\\|.\\| (paper) or the square. The matrix "
        "product is small ((50 x 10) x (10 x N)); with BLAS's default 2 threads on this shared 2-core machine "
        "it waits for the second core, which the 1-thread column avoids.\n"
    )
    return text


def metaheuristic_runs(problems: dict[tuple[str, str], Any], budget: int, repeats: int) -> str:
    """Target 3: 20,000-evaluation pso/hod runs on each cost, same seed and budget."""
    rows = []
    moments_wall: dict[tuple[str, str, int | str], float] = {}
    for model in ("tri9", "paper12"):
        for opt in ("pso", "hod"):
            for cost in ("moments", "squared", "paper"):
                if model == "paper12" and cost != "moments":
                    continue  # the direct costs of paper12 cost the same per sample as tri9 (shown once)
                prob = problems[model, cost]
                n_rep = repeats if cost == "moments" else 1
                for th in thread_options():
                    with blas(th):
                        res, wall, cpu = _median_times(
                            partial(metaopt.minimize, prob, opt, budget=budget, seed=0), n_rep
                        )
                    limit = 0.5 if cost == "moments" else 10.0
                    if cost == "moments":
                        moments_wall[model, opt, th] = wall
                    rows.append(
                        [
                            opt,
                            model,
                            cost,
                            "default" if th == DEFAULT_THREADS else th,
                            n_rep,
                            res.n_evals,
                            f"{wall:.3f}",
                            f"{cpu:.3f}",
                            f"{res.eval_time:.3f}",
                            f"{(wall - res.eval_time) / res.n_evals * 1e6:.1f}",
                            f"{wall / moments_wall[model, opt, th]:.0f}",
                            f"< {limit:g} s: wall {verdict(wall < limit)}, CPU {verdict(cpu < limit)}",
                            f"{prob.static_norm_rms(res.x):.5f}",
                        ]
                    )
    cols = [
        "optimizer",
        "model",
        "cost",
        "BLAS threads",
        "repeats",
        "evals",
        "wall s",
        "CPU s",
        "in objective s",
        "overhead us/eval",
        "wall / moments",
        "target",
        "RMS(‖a‖-g) reached",
    ]
    text = f"## 3. {budget}-evaluation metaheuristic runs, seed 0, side by side\n\n" + table(
        cols, rows, "lllrrrrrrrrlr"
    )
    text += (
        "\nSame seed, same budget, default hyperparameters (population 50): only the cost's implementation "
        "differs between `moments` and `squared` (they are the same function to ~1e-12, so pso follows the "
        "same trajectory), while `paper` is the paper's sqrt cost (a different function, hence a different "
        "residual). Wall time of `metaopt.minimize` (moments: median of the repeats); 'in objective' is the "
        "run's own eval_time; overhead = (wall - objective) / evaluations. The residual column shows what the "
        "fast cost buys: see imu_accuracy.md for the accuracy over seeds. The direct costs spend over 95 % of "
        "the run in the objective (one (50 x 10) x (10 x N) product and an elementwise pass over N = 32820 "
        "static samples per batch), so their wall time moves with the machine's load and with BLAS threading "
        "(see table 2); CPU time is the steadier figure here.\n"
    )
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--budget", type=int, default=20_000)
    parser.add_argument("--out", help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    files = xsens_files()
    parts = [header("IMU calibration speed on the shared Xsens recording")]
    print(parts[0], flush=True)
    parts.append(whole_calibration(files, args.repeats))
    print(parts[-1], flush=True)
    problems = {
        (m, c): metaopt.get_problem("imu_accel", model=m, cost=c, gravity=GRAVITY, static_k=6.0, **files)
        for m in ("tri9", "paper12")
        for c in ("paper", "squared", "moments")
    }
    parts.append(per_candidate(problems, args.repeats))
    print(parts[-1], flush=True)
    parts.append(metaheuristic_runs(problems, args.budget, args.repeats))
    print(parts[-1], flush=True)
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
