"""For plugin authors: ``new-optimizer NAME`` writes a plugin to start from, ``check TARGET`` runs the
conformance checks of :mod:`metaopt.testing` on one and says what passed."""

from __future__ import annotations

import importlib
import re
import sys
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from metaopt.errors import MetaoptError

_TEMPLATES = Path(__file__).resolve().parents[1] / "templates"
_TEMPLATE_NAME, _TEMPLATE_CLASS = "my_opt", "MyOpt"


def class_name(name: str) -> str:
    """``my_opt`` -> ``MyOpt``."""
    return "".join(part.capitalize() for part in name.split("_"))


def new_optimizer(name: str, where: str | Path = ".") -> Path:
    """Write ``<where>/<name>/`` with ``<name>.py`` (an optimizer that passes the checks, to replace with
    yours) and ``pyproject.toml`` (its entry point); return the directory."""
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name) or name in {"metaopt", "problems"}:
        raise MetaoptError(f"new-optimizer {name!r}: the name must be a lowercase Python identifier, e.g. my_search")
    out = Path(where) / name
    if out.exists():
        raise MetaoptError(f"new-optimizer {name}: {out} already exists; remove it or choose another name")
    out.mkdir(parents=True)
    for template, target in (("optimizer.py", f"{name}.py"), ("pyproject.toml", "pyproject.toml")):
        text = (_TEMPLATES / template).read_text()
        text = text.replace(_TEMPLATE_CLASS, class_name(name)).replace(_TEMPLATE_NAME, name)
        (out / target).write_text(text)
    return out


def resolve(target: str) -> Any:
    """``module:Class`` (imported from the current directory too), else a registered optimizer or problem name."""
    from metaopt.registry import optimizers, problems

    if ":" in target:
        module_name, _, attr = target.partition(":")
        sys.path.insert(0, str(Path.cwd()))
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise MetaoptError(f"check {target}: cannot import {module_name} ({exc}); run from its directory") from None
        finally:
            sys.path.pop(0)
        if not hasattr(module, attr):
            raise MetaoptError(f"check {target}: {module_name} has no {attr}")
        return getattr(module, attr)
    for registry in (optimizers, problems):
        if target in registry.names():
            return registry.get(target)
    raise MetaoptError(f"check {target}: not a registered optimizer or problem; give module:Class (e.g. my_opt:MyOpt)")


def check(target: str) -> int:
    """Run the conformance checks on ``target`` (built with its defaults), a line per check; the exit code."""
    from metaopt.optimizer import Optimizer
    from metaopt.problem import Problem
    from metaopt.testing import OPTIMIZER_CHECKS, PROBLEM_CHECKS, check_line

    cls = resolve(target)
    if not (isinstance(cls, type) and issubclass(cls, Optimizer | Problem)):
        raise MetaoptError(f"check {target}: {cls!r} is not a metaopt.Optimizer or metaopt.Problem subclass")
    kind = "optimizer" if issubclass(cls, Optimizer) else "problem"
    checks: tuple[Callable[..., None], ...] = OPTIMIZER_CHECKS if kind == "optimizer" else PROBLEM_CHECKS
    try:
        plugin = cls()  # type: ignore[call-arg]  # a Problem subclass with defaults for its own parameters
    except Exception as exc:
        raise MetaoptError(
            f"check {target}: {cls.__name__}() failed ({type(exc).__name__}: {exc}); every parameter needs a default"
        ) from None
    print(f"checking {kind} {target} ({cls.__module__}.{cls.__qualname__}): {len(checks)} checks", flush=True)
    for i, rule in enumerate(checks):
        try:
            rule(plugin)
        except Exception as exc:
            where = traceback.extract_tb(exc.__traceback__)[-1]
            print(f"FAILED  {check_line(rule)}", flush=True)
            print(f"        {type(exc).__name__}: {exc or '(no message)'} ({where.filename}:{where.lineno})")
            print(f"{i} of {len(checks)} checks passed before this one; {len(checks) - i - 1} not run")
            return 1
        print(f"passed  {check_line(rule)}", flush=True)
    print(f"all {len(checks)} checks passed: {target} conforms")
    return 0
