"""Tuning HOD and its variants by metaopt's optuna sweeper, evaluated on held-out instances.

For each tuning experiment (``conf/experiment/tune_*.yaml``) this runs the command a user runs,
``python -m metaopt experiment=NAME hydra.sweep.dir=DIR`` (a subprocess: the real optuna study,
TPE with the experiment's fixed sampler seed), reads the best parameters from
``DIR/optimization_results.yaml`` and the training set, budget and optimiser from a trial's
``tuning.json``, then runs the optimiser with its default and with its tuned parameters on
instances the tuning never saw, several seeds each, in-process through ``metaopt.minimize`` (the
unit-cube search space, as the command line):

* ``other shifts``: the training functions at the training dimension, other instances (shifts);
* ``other functions``: standard functions not in the training set, at the training dimension;
* ``20-D``: every standard function at 20 dimensions (one shift not used for training), budget
  scaled with the dimension (the training budget per dimension).

Errors are ``f - f_opt``; the held-out score is the tuning score (:func:`metaopt.tuning.score`,
mean log10(error + 1e-8)) over the held-out runs; *tuned better* counts the paired runs (same
instance and seed) where the tuned setting reaches the lower error.

Usage::

    python benchmarks/bench_tuning.py --out benchmarks/results/tuning.md
    python benchmarks/bench_tuning.py --experiments tune_hod --seeds 2 --trials 6   # a quick look
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml
from _imu_common import REPO, header, table, write_output

import metaopt
from metaopt.tuning import TRIAL_FILE, instance_error, instances, read_trial, score
from problems.functions import STANDARD_FUNCTIONS

EXPERIMENTS = ("tune_hod", "tune_hod_annealed", "tune_hod_adaptive")
HELD_OUT_SHIFTS = (3, 4, 5)  # training uses other instances (checked below)
HIGH_DIM = 20


def optuna_version() -> str:
    from importlib.metadata import version

    return version("optuna")


def run_experiment(name: str, sweep: Path, trials: int | None) -> tuple[str, float]:
    """The tuning experiment through the command line; returns the command and its wall time."""
    cmd = [sys.executable, "-m", "metaopt", f"experiment={name}", f"hydra.sweep.dir={sweep}"]
    if trials is not None:
        cmd.append(f"hydra.sweeper.n_trials={trials}")
    shown = "python " + " ".join(shlex.quote(a) for a in cmd[1:])
    print(f"running: {shown}", file=sys.stderr, flush=True)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p)}
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=sweep.parent, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"{shown} failed with exit code {p.returncode}:\n{p.stderr[-3000:]}")
    return shown, wall


def held_out_sets(tune: dict[str, Any], dim: int) -> dict[str, list[tuple[dict[str, Any], int]]]:
    """The held-out problem configs, by group, with the budget factor; none is a training instance."""
    trained = {p.get("name") if isinstance(p, dict) else p for p in tune["problems"]}
    shifts = set(tune.get("instances") or [1])
    shifts_out = [s for s in HELD_OUT_SHIFTS if s not in shifts]
    assert shifts_out, "every held-out shift is a training shift"
    others = [f for f in STANDARD_FUNCTIONS if f not in trained]
    return {
        f"other shifts ({dim}-D, instances {','.join(map(str, shifts_out))})": [
            ({"name": f, "dim": dim, "instance": s}, 1) for f in sorted(trained) for s in shifts_out
        ],
        f"other functions ({dim}-D, instances {','.join(map(str, sorted(shifts)))})": [
            ({"name": f, "dim": dim, "instance": s}, 1) for f in others for s in sorted(shifts)
        ],
        f"{HIGH_DIM}-D (instance {shifts_out[0]})": [
            ({"name": f, "dim": HIGH_DIM, "instance": shifts_out[0]}, HIGH_DIM // dim) for f in STANDARD_FUNCTIONS
        ],
    }


def error_of(problem: dict[str, Any], optimizer: str, params: dict[str, Any], budget: int, seed: int) -> float:
    prob = metaopt.get_problem(problem["name"], **{k: v for k, v in problem.items() if k != "name"})
    r = metaopt.minimize(prob, metaopt.get_optimizer(optimizer, **params), budget=budget, seed=seed)
    return instance_error(float(r.f), r.error)


def fmt(x: float) -> str:
    return "failed" if not math.isfinite(x) else f"{x:.3g}"


def evaluate(name: str, sweep: Path, seeds: int) -> tuple[list[Any], list[list[Any]], dict[str, Any]]:
    best = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    trials = [read_trial(p) for p in sorted(sweep.glob(f"*/{TRIAL_FILE}"))]
    trial = trials[0]
    config = trial["config"]
    tune, budget = config["tune"], int(config["budget"])
    optimizer = str(config["optimizer"]["name"])
    tuned = {k.removeprefix("optimizer."): v for k, v in best["best_params"].items()}
    defaults = {k: v for k, v in metaopt.get_optimizer(optimizer).get_params().items() if k in tuned}
    train = instances(tune, int(config.get("seed") or 0))
    train_keys = {(i.problem["name"], i.problem.get("dim"), i.problem.get("instance")) for i in train}
    dim = int(train[0].problem.get("dim", 10))
    default_train = score(
        [error_of(i.problem, optimizer, defaults, budget, i.seed) for i in train], float(tune.get("floor") or 1e-8)
    )
    summary = [
        name,
        f"`{optimizer}`",
        ", ".join(f"{k} = {defaults[k]:.4g}" for k in tuned),
        ", ".join(f"{k} = **{v:.4g}**" for k, v in tuned.items()),
        str(len(trials)),
        f"{default_train:.3f}",
        f"{best['best_value']:.3f}",
    ]
    rows: list[list[Any]] = []
    all_d: list[float] = []
    all_t: list[float] = []
    for group, problems in held_out_sets(tune, dim).items():
        for problem, factor in problems:
            key = (problem["name"], problem["dim"], problem["instance"])
            assert key not in train_keys, f"{key} is a training instance"
            d = [error_of(problem, optimizer, defaults, budget * factor, s) for s in range(seeds)]
            t = [error_of(problem, optimizer, tuned, budget * factor, s) for s in range(seeds)]
            wins = sum(b < a for a, b in zip(d, t, strict=True))
            rows.append(
                [
                    group,
                    f"{problem['name']} i{problem['instance']}",
                    fmt(statistics.median(d)),
                    fmt(statistics.median(t)),
                    f"{wins}/{seeds}",
                ]
            )
            all_d += d
            all_t += t
        print(f"{name}: {group} done", file=sys.stderr, flush=True)
    wins = sum(b < a for a, b in zip(all_d, all_t, strict=True))
    total = {
        "default": score(all_d),
        "tuned": score(all_t),
        "wins": f"{wins}/{len(all_d)}",
        "training": f"{', '.join(sorted({i.problem['name'] for i in train}))} at {dim}-D, "
        f"instances {', '.join(map(str, tune.get('instances') or ['default']))}, "
        f"seeds {', '.join(map(str, sorted({i.seed for i in train})))} ({len(train)} runs per trial), budget {budget}",
        "budget": budget,
    }
    return summary, rows, total


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--experiments", default=",".join(EXPERIMENTS), help="comma-separated tune_* experiments")
    parser.add_argument("--seeds", type=int, default=5, help="optimiser seeds per held-out instance")
    parser.add_argument("--trials", type=int, default=None, help="hydra.sweeper.n_trials (default: the experiment's)")
    parser.add_argument("--sweep-root", help="where the sweeps go (default: a temporary directory)")
    parser.add_argument("--out", help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    names = [n for n in args.experiments.split(",") if n]
    parts = [header("Tuning HOD and its variants with metaopt's optuna sweeper, checked on held-out instances")]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(args.sweep_root or tmp).resolve()
        root.mkdir(parents=True, exist_ok=True)
        summaries, details, commands = [], [], []
        for name in names:
            sweep = root / name
            cmd, wall = run_experiment(name, sweep, args.trials)
            summary, rows, total = evaluate(name, sweep, args.seeds)
            commands.append(f"- `{cmd}` ({wall:.0f} s wall; `hydra.sweep.dir` is where this benchmark put it)")
            summaries.append([*summary, f"{total['default']:.3f}", f"{total['tuned']:.3f}", total["wins"]])
            details.append(
                f"\n## {name}\n\nTraining set: {total['training']}. Held-out: median error f - f_opt over "
                f"{args.seeds} seeds per instance, the training budget per dimension "
                f"({total['budget']} at the training dimension).\n\n"
                + table(["held-out set", "instance", "default", "tuned", "tuned better"], rows, "llrrr")
            )
    parts.append(
        f"Each experiment was run as `python -m metaopt experiment=NAME` (optuna {optuna_version()}, TPE sampler, "
        "fixed sampler seed); the tuned values are `best_params` of its `optimization_results.yaml`. "
        "*Score*: mean over runs of log10(f - f_opt + 1e-8) (metaopt/tuning.py; lower is better), on the "
        "training set (the default's computed here with the same runs) and on every held-out run below. "
        "*Tuned better*: paired held-out runs (same instance, same seed) where the tuned setting ends lower.\n\n"
        + "\n".join(commands)
        + "\n"
    )
    parts.append(
        table(
            [
                "experiment",
                "optimizer",
                "default",
                "tuned",
                "trials",
                "training score, default",
                "training score, tuned",
                "held-out score, default",
                "held-out score, tuned",
                "tuned better",
            ],
            summaries,
            "lllllrrrrr",
        )
    )
    parts += details
    print("\n".join(parts))
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
