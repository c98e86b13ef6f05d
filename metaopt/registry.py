"""Name -> class registries for optimisers and problems, with entry-point plugins.

Third-party packages declare entry points in the groups ``metaopt.optimizers`` and
``metaopt.problems``. An entry point may name a module (importing it runs its
``@register_*`` decorators) or a class (registered under the entry point's name).
The built-in plugins are declared the same way in this project's ``pyproject.toml``.
"""

from __future__ import annotations

import difflib
import importlib
import inspect
import re
import warnings
from collections.abc import Callable, Iterable
from importlib.metadata import entry_points
from typing import Any, Generic, TypeVar

from metaopt.configs import config_variant  # the variants are the YAML files of conf/
from metaopt.errors import MetaoptError, UnknownNameError

T = TypeVar("T", bound=type)

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")

# Imported when metaopt runs from a source tree that was never installed, so its
# entry points do not exist; an installed copy loads the same modules through them.
_BUILTIN_MODULES = {
    "metaopt.optimizers": ("metaopt.optimizers", "metaopt.baselines"),
    "metaopt.problems": ("problems",),
}


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """`` Did you mean a, b?`` naming the closest of ``choices`` to a mistyped ``name``, or ``""``.

    The one place where metaopt guesses what a typo meant (plugin names, parameters, settings,
    config-group options on the command line)."""
    close = difflib.get_close_matches(name, sorted(set(choices)), n=3, cutoff=0.5)
    return f" Did you mean {', '.join(close)}?" if close else ""


def parameter_names(cls: type) -> list[str]:
    """The keyword parameters of a plugin's constructor, from ``inspect.signature`` (honours ``__signature__``)."""
    params = inspect.signature(cls).parameters.values()
    return [p.name for p in params if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]


class Registry(Generic[T]):
    """A name -> class map that refuses clashes and loads plugins on first use."""

    def __init__(self, kind: str, group: str, base: type) -> None:
        self.kind = kind
        self.group = group
        self.base = base
        self._items: dict[str, type] = {}
        self._loaded = False

    def register(self, name: str | None = None) -> Callable[[T], T]:
        """Class decorator: ``@register_optimizer("pso")``. A clash is an error."""

        def deco(cls: T) -> T:
            self.add(name or cls.__name__.lower(), cls)
            return cls

        return deco

    def add(self, name: str, cls: type) -> None:
        if not _NAME.match(name):
            raise MetaoptError(f"{self.kind} name {name!r} must be lower-case letters, digits and underscores")
        if not (inspect.isclass(cls) and issubclass(cls, self.base)):
            raise TypeError(f"{self.kind} {name!r} must be a subclass of {self.base.__name__}, got {cls!r}")
        old = self._items.get(name)
        if old is not None and _qualname(old) != _qualname(cls):
            raise MetaoptError(
                f"{self.kind} name {name!r} is already registered by {_qualname(old)}; "
                f"choose another name for {_qualname(cls)}"
            )
        self._items[name] = cls
        cls.name = name  # type: ignore[attr-defined]

    def get(self, name: str) -> type:
        """The class registered as ``name``; unknown names list the choices."""
        self.load_plugins()
        try:
            return self._items[name]
        except KeyError:
            raise UnknownNameError(
                f"unknown {self.kind} {name!r}.{did_you_mean(name, self._items)} Available: {', '.join(self.names())}"
            ) from None

    def check_parameters(self, name: str, keys: Iterable[str]) -> None:
        """Refuse a keyword that the constructor of ``name`` does not take, naming the closest."""
        cls = self.get(name)
        if any(p.kind is p.VAR_KEYWORD for p in inspect.signature(cls).parameters.values()):
            return
        valid = parameter_names(cls)
        for key in keys:
            if key not in valid:
                raise MetaoptError(
                    f"{self.kind} {name!r} has no parameter {key!r}.{did_you_mean(key, valid)} "
                    f"Its parameters: {', '.join(valid)}"
                )

    def create(self, name: str, **kwargs: Any) -> Any:
        """Instantiate ``name`` with keyword arguments; an unknown keyword is a clear error."""
        cls = self.get(name)
        self.check_parameters(name, kwargs)
        try:
            return cls(**kwargs)
        except TypeError as exc:
            raise MetaoptError(f"cannot create {self.kind} {name!r}: {exc}") from exc

    def names(self) -> list[str]:
        self.load_plugins()
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        self.load_plugins()
        return name in self._items

    def load_plugins(self) -> None:
        """Import every entry point of the group once (built-ins included)."""
        if self._loaded:
            return
        self._loaded = True
        eps = entry_points(group=self.group)
        seen: set[str] = set()
        for ep in eps:
            if ep.value in seen:  # the same distribution visible twice (venv + system)
                continue
            seen.add(ep.value)
            try:
                obj = ep.load()
            except Exception as exc:  # a broken plugin must not break the others
                warnings.warn(f"could not load {self.kind} plugin {ep.name!r} ({ep.value}): {exc}", stacklevel=2)
                continue
            if inspect.isclass(obj) and obj not in self._items.values():
                self.add(ep.name, obj)
        for module in _BUILTIN_MODULES[self.group]:
            if module not in seen:
                importlib.import_module(module)


def _qualname(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _make_registries() -> tuple[Registry[Any], Registry[Any]]:
    from metaopt.optimizer import Optimizer
    from metaopt.problem import Problem

    return (
        Registry("optimizer", "metaopt.optimizers", Optimizer),
        Registry("problem", "metaopt.problems", Problem),
    )


optimizers, problems = _make_registries()
register_optimizer = optimizers.register
register_problem = problems.register


def list_optimizers() -> list[str]:
    """Names of every registered optimiser, plugins included."""
    return optimizers.names()


def list_problems() -> list[str]:
    """Names of every registered problem, plugins included."""
    return problems.names()


def _create(registry: Registry, group: str, name: str, params: dict[str, Any]) -> Any:
    """Create ``name``, or the plugin a config variant of that name configures (its values under ``params``)."""
    if name not in registry:
        variant = config_variant(group, name)
        if variant is not None:
            plugin, values = variant
            return registry.create(plugin, **{**values, **params})
    return registry.create(name, **params)


def get_optimizer(name: str, **params: Any) -> Any:
    """Create the optimiser registered as ``name`` (or a config variant's) with hyperparameters ``params``."""
    return _create(optimizers, "optimizer", name, params)


def get_problem(name: str, **params: Any) -> Any:
    """Create the problem registered as ``name`` with parameters ``params``.

    ``name`` may also be a config variant of ``conf/problem/`` (``imu_accel_tri9`` is ``imu_accel``
    with ``model="tri9", cost="moments"``); ``params`` override the variant's values.
    """
    return _create(problems, "problem", name, params)
