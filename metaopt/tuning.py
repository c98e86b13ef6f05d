"""A tuning trial: one job scores an optimiser's hyperparameters over a set of problem instances.

An optimizing sweeper of Hydra (metaopt's own on optuna, ``hydra/sweeper=metaopt_optuna`` in
hydra_plugins/metaopt_optuna; or the nevergrad sweeper) tunes what a job returns, one job per
trial. To tune over a *problem set*, a job whose config sets ``tune`` runs the optimiser, as
configured, on every instance of the set, in this process one after the other, and returns one
number, :func:`score`. The ``tune`` setting (``conf/config.yaml``, null by default;
``conf/experiment/tune_*.yaml`` set it)::

    tune:
      problems: [sphere, rastrigin]    # names (registered, or a conf/problem YAML), or {name, **params}
      params: {dim: 10}                # set on every problem (optional)
      instances: [1, 2]                # problem instances (the seeded shift of problems/functions), optional
      seeds: [0, 1]                    # the optimiser's seeds (optional; default: the job's seed)
      floor: 1.0e-8                    # of the score (optional)

Every problem x instance x seed is one instance run, a job as the command line runs it (its
``budget``, ``space``, ``polish``, ``job_timeout`` ... are the trial's), written to
``<trial dir>/<problem>_<params>_s<seed>/`` (``result.json``, ``history.csv``), so nothing is
hidden and a re-run of the sweep skips the instances already done. The trial's own record is
``<trial dir>/tuning.json``: ``kind: tuning_trial``, the score, how it is defined, and one row
per instance run. A trial with a failed instance run scores nan (the sweeper then
marks the trial failed and the sampler ignores it): a hyperparameter that crashes the optimiser
is no candidate.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from metaopt.config_types import check_job_config, check_plugin_values
from metaopt.configs import config_variant, config_variants, safe_dirname
from metaopt.errors import MetaoptError
from metaopt.registry import did_you_mean, problems
from metaopt.result import write_atomic

TUNE_KEY = "tune"
TRIAL_FILE = "tuning.json"
TRIAL_KIND = "tuning_trial"
DEFAULT_FLOOR = 1e-8  # the report's tie floor: errors below it count as equal
_TUNE_FIELDS = ("problems", "params", "instances", "seeds", "floor")


@dataclass(frozen=True)
class Instance:
    """One run of a tuning trial: a problem config ``{name, **params}`` and the optimiser's seed."""

    problem: dict[str, Any]
    seed: int

    @property
    def dirname(self) -> str:
        """``rastrigin_dim=10_instance=2_s0``: the problem, the parameters set on it, the seed."""
        params = "_".join(f"{k}={v}" for k, v in self.problem.items() if k != "name")
        return safe_dirname("_".join(p for p in (str(self.problem["name"]), params, f"s{self.seed}") if p))


def _int_list(what: str, value: Any, *, minimum: int) -> list[int]:
    ok = (
        isinstance(value, list | tuple) and value and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    )
    if not ok or min(value) < minimum:
        raise MetaoptError(
            f"tune.{what} must be a non-empty list of integers >= {minimum} (e.g. tune.{what}=[1,2]), got {value!r}"
        )
    return [int(v) for v in value]


def _problem_node(entry: Any, params: Mapping[str, Any]) -> dict[str, Any]:
    """A ``tune.problems`` entry as a problem config ``{name, **params}`` of a registered problem."""
    if isinstance(entry, Mapping):
        if "name" not in entry:
            raise MetaoptError(
                f"tune.problems: a mapping needs the problem's name ({{name: sphere, dim: 10}}), got {entry!r}"
            )
        node = {str(k): v for k, v in entry.items()}
    elif isinstance(entry, str):
        node = {"name": entry}
    else:
        raise MetaoptError(f"tune.problems: each entry is a problem name or a mapping with a name, got {entry!r}")
    name = str(node.pop("name"))
    if name not in problems:
        variant = config_variant("problem", name)
        if variant is None:
            known = sorted(set(problems.names()) | set(config_variants("problem")))
            raise MetaoptError(
                f"tune.problems: unknown problem {name!r}.{did_you_mean(name, known)} Available: {', '.join(known)}"
            )
        name, values = variant
        node = {**values, **node}
    node = {"name": name, **dict(params), **node}  # an entry's own parameters win over tune.params
    try:
        problems.check_parameters(name, [k for k in node if k != "name"])
        check_plugin_values("problem", node)
    except MetaoptError as exc:
        raise MetaoptError(f"tune.problems: {exc}") from None
    return node


def instances(tune: Mapping[str, Any], default_seed: int = 0) -> list[Instance]:
    """The runs of a tuning trial: every problem x instance x seed of ``tune``; bad input is a
    :class:`MetaoptError` saying what is wrong (nothing is run)."""
    if not isinstance(tune, Mapping):
        raise MetaoptError(f"tune must be a mapping with a list of problems (tune.problems), got {tune!r}")
    unknown = [k for k in tune if k not in _TUNE_FIELDS]
    if unknown:
        raise MetaoptError(
            f"tune has no field {unknown[0]!r}.{did_you_mean(str(unknown[0]), _TUNE_FIELDS)} "
            f"Its fields: {', '.join(_TUNE_FIELDS)}"
        )
    entries = tune.get("problems")
    if not isinstance(entries, list | tuple) or not entries:
        raise MetaoptError(
            f"tune.problems must be a non-empty list of problems (e.g. [sphere, rastrigin]), got {entries!r}"
        )
    params = tune.get("params") or {}
    if not isinstance(params, Mapping):
        raise MetaoptError(f"tune.params must be a mapping of problem parameters (e.g. {{dim: 10}}), got {params!r}")
    floor_of(tune)
    shifts = None if tune.get("instances") is None else _int_list("instances", tune["instances"], minimum=0)
    seeds = [default_seed] if tune.get("seeds") is None else _int_list("seeds", tune["seeds"], minimum=0)
    out: list[Instance] = []
    shift_list: list[int | None] = list(shifts) if shifts else [None]
    for entry in entries:
        for shift in shift_list:
            extra = {} if shift is None else {"instance": shift}
            node = _problem_node(entry, {**params, **extra})
            out.extend(Instance(node, seed) for seed in seeds)
    names = [i.dirname for i in out]
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise MetaoptError(f"tune: the run {twice} is in the problem set twice; list each problem once")
    return out


def floor_of(tune: Mapping[str, Any]) -> float:
    floor = tune.get("floor", DEFAULT_FLOOR)
    floor = DEFAULT_FLOOR if floor is None else floor
    if not isinstance(floor, int | float) or isinstance(floor, bool) or not floor > 0 or not math.isfinite(floor):
        raise MetaoptError(f"tune.floor must be a positive number (e.g. 1e-8), got {floor!r}")
    return float(floor)


def check_tune(tune: Any, default_seed: int = 0) -> None:
    """Refuse a bad ``tune`` setting with one line."""
    if tune is not None:
        instances(tune, default_seed)


def check_job(config: dict[str, Any]) -> None:
    """:func:`metaopt.config_types.check_job_config`, and a ``tune`` setting's problem set: a job's
    whole config checked before anything runs or is written."""
    check_job_config(config)
    if config.get("tune") is not None:
        seed = config.get("seed")
        check_tune(config["tune"], seed if isinstance(seed, int) else 0)


def instance_error(f: float, error: float | None) -> float:
    """What an instance run scores by: ``f - f_opt`` when the problem knows its optimum, else ``f``
    (a cost whose ideal is 0, such as a residual); nan when neither is a finite value >= 0."""
    value = error if error is not None else f
    return float(value) if math.isfinite(value) and value >= 0 else math.nan


def score(errors: Sequence[float], floor: float = DEFAULT_FLOOR) -> float:
    """The trial's value: the mean over its instance runs of ``log10(error + floor)`` (lower is better).

    Why this aggregate: the errors of different problems differ by orders of magnitude
    (Rosenbrock's 1e4 beside Ackley's 20 beside Sphere's 1e-3 after the same budget), so a mean
    of raw errors would be decided by the problem of the largest scale alone; in log10 every
    instance counts by the orders of magnitude it gains, in the same unit, whatever its scale.
    ``floor`` (default 1e-8, the report's tie floor) bounds how much an instance already solved
    can contribute (without it, 1e-30 against 1e-12 on Sphere would outweigh everything else).
    A rank-based score (mean rank over instances) would need the other trials' results, which a
    trial, one job run alone, does not have; and a single value comparable between trials is
    what the sweeper's sampler models. nan (a failed run) anywhere gives nan.
    """
    if not errors:
        raise MetaoptError("a tuning score needs at least one instance run")
    if not floor > 0:
        raise MetaoptError(f"the floor of the tuning score must be positive, got {floor!r}")
    if any(not (math.isfinite(e) and e >= 0) for e in errors):
        return math.nan
    return sum(math.log10(e + floor) for e in errors) / len(errors)


def score_definition(floor: float) -> str:
    return f"mean over the instance runs of log10(f - f_opt + {floor:g}) (f where f_opt is unknown); lower is better"


def run_trial(config: dict[str, Any], outdir: Path, *, raise_user_errors: bool) -> float:
    """Run every instance run of ``config["tune"]`` into sub-directories of ``outdir``, write
    ``outdir/tuning.json`` and return the trial's :func:`score` (nan if a run failed)."""
    from metaopt.job import already_done, previous_record, run_job_guarded

    tune = config[TUNE_KEY]
    runs = instances(tune, int(config.get("seed") or 0))
    floor = floor_of(tune)
    base = {k: v for k, v in config.items() if k != TUNE_KEY}
    rows: list[dict[str, Any]] = []
    errors: list[float] = []
    for inst in runs:
        job = {**base, "problem": inst.problem, "seed": inst.seed}
        rundir = outdir / inst.dirname
        record = previous_record(rundir) if already_done(rundir, job) else None
        if record is None:
            record = run_job_guarded(job, rundir, raise_user_errors=raise_user_errors, brief=True)
        row: dict[str, Any] = {"dir": inst.dirname, "problem": inst.problem, "seed": inst.seed, "status": record.status}
        if record.result is not None:
            err = instance_error(float(record.result.f), record.result.error)
            row |= {
                "f": float(record.result.f),
                "error": err,
                "log_error": math.log10(err + floor) if err == err else None,
            }
        else:
            err = math.nan
            row["message"] = record.message
        errors.append(err)
        rows.append(row)
    value = score(errors, floor)
    failed = [r["dir"] for r in rows if r["status"] != "ok" or r.get("error") != r.get("error")]
    trial = {
        "kind": TRIAL_KIND,
        "status": "ok" if not failed else "failed",
        "score": None if math.isnan(value) else value,
        "score_definition": score_definition(floor),
        "n_runs": len(rows),
        "failed": failed,
        "optimizer": config.get("optimizer"),
        "budget": config.get("budget"),
        "config": config,
        "runs": rows,
    }
    write_atomic(outdir / TRIAL_FILE, json.dumps(trial, indent=2, allow_nan=False, default=str) + "\n")
    shown = "nan" if math.isnan(value) else f"{value:.6g}"
    print(f"tuning trial: score {shown} (mean log10 error over {len(rows)} runs); written {outdir / TRIAL_FILE}")
    if failed:
        print(f"tuning trial: {len(failed)} of {len(rows)} runs failed ({', '.join(failed)})", file=sys.stderr)
    return value


TUNE_INSTALL = 'pip install "metaopt[tune]"'
MIN_OPTUNA = (4, 0)


def require_optuna() -> Any:
    """optuna (>= 4), which the tuning sweeper needs (``hydra/sweeper=metaopt_optuna``); without it a
    :class:`MetaoptError` that says how to install it."""
    try:
        import optuna
    except ImportError:
        raise MetaoptError(f"tuning needs optuna (>= 4), which is not installed: {TUNE_INSTALL}") from None
    found = tuple(int(p) for p in str(optuna.__version__).split(".")[:2] if p.isdigit())
    if found < MIN_OPTUNA:
        raise MetaoptError(f"tuning needs optuna >= 4, found optuna {optuna.__version__}: {TUNE_INSTALL}")
    return optuna


def read_trial(path: str | Path) -> dict[str, Any]:
    """A ``tuning.json`` (or the trial directory holding one); errors name the file."""
    p = Path(path)
    p = p / TRIAL_FILE if p.is_dir() else p
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise MetaoptError(f"{p}: cannot read the tuning trial ({exc})") from None
    if not isinstance(data, dict) or data.get("kind") != TRIAL_KIND:
        raise MetaoptError(f"{p}: not a tuning trial record (kind: {TRIAL_KIND})")
    return data


__all__ = [
    "DEFAULT_FLOOR",
    "TRIAL_FILE",
    "TUNE_KEY",
    "Instance",
    "check_tune",
    "instance_error",
    "instances",
    "read_trial",
    "require_optuna",
    "run_trial",
    "score",
]
