"""The types of a job's config, read from the constructors' signatures, and the checks that use them.

A value of the wrong type (``problem.gravity=abc``, ``optimizer.w_max=abc``, ``budget=2.5``) is
refused with one line naming the option and the type wanted, before anything runs or is written:
by the command line before Hydra starts, by the job before it writes, by the report for the
fields of a ``result.json``. The types come from the annotations of the plugins' constructors and
of :func:`metaopt.minimize`, so a new parameter is checked without being listed here.
"""

from __future__ import annotations

import collections.abc
import inspect
import sys
import types
import typing
from typing import Any, Literal, Union

from metaopt.configs import config_variant
from metaopt.errors import MetaoptError
from metaopt.minimize import minimize
from metaopt.registry import optimizers, problems
from metaopt.text import shown  # re-exported: the command line's checks and tests import it from here

RUN_KEYS = ("space", "target", "max_iterations", "stagnation", "time_limit")  # minimize's options a job passes on

# the settings of a job besides problem and optimizer, with their types (minimize's own are read from its signature)
_JOB_SETTINGS: dict[str, Any] = {
    "polish": str | None,
    "polish_budget": int,
    "progress": bool,
    "strict": bool,
    "blas_threads": int | None,
    "job_timeout": float | Literal["auto"] | None,
    "tune": dict | None,  # a tuning trial's problem set (metaopt.tuning)
}


def parameter_types(fn: Any) -> dict[str, Any]:
    """The annotations of ``fn``'s parameters (a class: its constructor), string annotations evaluated;
    one that cannot be evaluated is left out (anything goes)."""
    init = fn.__init__ if inspect.isclass(fn) else fn
    namespace = dict(getattr(init, "__globals__", {}) or vars(sys.modules.get(fn.__module__, sys)))
    out: dict[str, Any] = {}
    for p in inspect.signature(fn).parameters.values():
        ann = p.annotation
        if ann is p.empty or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        if isinstance(ann, str):
            try:
                ann = eval(ann, namespace)
            except Exception:
                continue
        out[p.name] = ann
    return out


def setting_types() -> dict[str, Any]:
    """The type of every top-level job setting (seed, budget, the run options, the job options)."""
    run = parameter_types(minimize)
    out = {k: run[k] for k in ("budget", *RUN_KEYS) if k in run}
    out["seed"] = int
    return {**out, **_JOB_SETTINGS}


def conforms(value: Any, tp: Any) -> bool:
    """Whether a config value (a plain YAML value) fits the annotation ``tp``; an annotation of
    no plain type (a class, a protocol, ``Any``) accepts anything: its constructor checks it."""
    if isinstance(value, str) and "${" in value:
        return True  # an interpolation, resolved later
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is None or tp is type(None):
        return value is None
    if origin in (Union, types.UnionType):
        return any(conforms(value, a) for a in args)
    if origin is Literal:
        return any(value == a and type(value) is type(a) for a in args)
    if tp is bool:
        return isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if tp is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if tp is str:  # a number is a fine name (a file called 2024)
        return isinstance(value, str | int | float) and not isinstance(value, bool)
    if tp in (list, tuple) or origin in (list, tuple, collections.abc.Sequence):
        if not isinstance(value, list | tuple):
            return False
        if origin is tuple and args and args[-1] is not Ellipsis:
            return len(value) == len(args) and all(conforms(v, a) for v, a in zip(value, args, strict=True))
        return not args or all(conforms(v, args[0]) for v in value)
    if tp is dict or origin in (dict, collections.abc.Mapping):
        return isinstance(value, dict) and (len(args) < 2 or all(conforms(v, args[1]) for v in value.values()))
    return True


def describe_type(tp: Any) -> str:
    """``float | None`` as 'a number or null'."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is None or tp is type(None):
        return "null"
    if origin in (Union, types.UnionType):
        parts = [describe_type(a) for a in args if a is not type(None)] + (["null"] if type(None) in args else [])
        return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " or " + parts[-1]
    if origin is Literal:
        return repr(args[0]) if len(args) == 1 else "one of " + ", ".join(map(repr, args))
    names = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}
    if tp in names:
        return names[tp]
    if tp in (list, tuple) or origin in (list, tuple, collections.abc.Sequence):
        inner = describe_type(args[0]) if (args and args[-1] is not Ellipsis) or len(args) == 2 else "values"
        return f"a list of {inner.removeprefix('a ').removeprefix('an ')}s" if args else "a list"
    if tp is dict or origin in (dict, collections.abc.Mapping):
        return "a mapping"
    return getattr(tp, "__name__", str(tp))


_WANTED = {"seed": "a non-negative integer", "budget": "a positive integer"}


def check_value(what: str, value: Any, tp: Any) -> None:
    """Refuse a value that does not fit its annotation, naming the option and the type wanted."""
    if not conforms(value, tp):
        raise MetaoptError(f"{what} must be {_WANTED.get(what) or describe_type(tp)}, got {shown(value)}")


def plugin_types(group: str, name: str) -> tuple[str, dict[str, Any]] | None:
    """The registered plugin behind a config name (a YAML variant's plugin) and its parameter types."""
    registry = problems if group == "problem" else optimizers
    if name not in registry:
        variant = config_variant(group, name)
        if variant is None:
            return None  # an unknown name: the registry says so with the closest matches
        name = variant[0]
    return name, parameter_types(registry.get(name))


def check_plugin_values(group: str, node: dict[str, Any]) -> None:
    """The types of a plugin's parameters in its config node (``{name, **params}``)."""
    found = plugin_types(group, str(node.get("name")))
    if found is None:
        return
    plugin, types_ = found
    for key, value in node.items():
        if key != "name" and key in types_:
            check_value(f"{group} {plugin!r} parameter {key}", value, types_[key])


def check_job_config(config: dict[str, Any]) -> None:
    """Refuse, before anything runs or is written, a job config with a value of the wrong type
    (types from the constructors' and :func:`metaopt.minimize`'s signatures)."""
    settings = setting_types()
    for key, value in config.items():
        if key in ("problem", "optimizer", "hydra"):
            if not isinstance(value, dict) or "name" not in value:
                raise MetaoptError(f"{key} must be a mapping with a name, got {shown(value)}")
            check_plugin_values(key, value)
        elif key in settings:
            check_value(key, value, settings[key])
        # any other key is an experiment's own variable (data: in paper_tables), read through interpolations
    check_job_timeout(config.get("job_timeout"))


OUTPUT_OPTIONS = ("progress", "strict", "job_timeout", "blas_threads")  # change how a job runs, not its result


def job_identity(config: dict[str, Any]) -> dict[str, Any]:
    """The part of a config that decides a job's outcome (output options excluded)."""
    return {k: v for k, v in config.items() if k not in OUTPUT_OPTIONS}


SWEEP_JOB_TIMEOUT = 3600.0  # seconds: what job_timeout=auto is in a sweep (a single run forks, no limit)


def check_job_timeout(timeout: Any) -> None:
    """``job_timeout`` is a positive number of seconds, ``auto`` or null."""
    if isinstance(timeout, int | float) and not isinstance(timeout, bool) and not (timeout > 0 and timeout == timeout):
        raise MetaoptError(f"job_timeout must be a positive number of seconds, 'auto' or null, got {shown(timeout)}")


__all__ = [
    "OUTPUT_OPTIONS",
    "RUN_KEYS",
    "SWEEP_JOB_TIMEOUT",
    "check_job_config",
    "check_job_timeout",
    "check_plugin_values",
    "check_value",
    "conforms",
    "describe_type",
    "job_identity",
    "parameter_types",
    "plugin_types",
    "setting_types",
    "shown",
]
