"""``python -m metaopt problem=<name> optimizer=<name> [seed=N] [budget=N] [key=value ...]``.

Hydra composes the config from ``conf/`` (shipped inside the wheel as ``metaopt/conf``).
Every plugin's constructor defaults are generated from its signature into Hydra's
ConfigStore (``signature/<group>/<name>``); the YAML files extend them and carry only
what differs, and a plugin without a YAML file gets the generated config as it is.
Before Hydra starts, the command line is read with Hydra's own override parser and
checked against the config tree (config-group options, settings, plugin parameters, in
an experiment's sweep too), so a mistake is one clear line with the closest matches,
not a traceback; the configs of ``--config-dir DIR`` and ``hydra.searchpath`` are checked as
metaopt's own. ``experiment=NAME`` needs no ``+`` (a group the defaults list lacks is appended), a
sweep experiment (``hydra.mode: MULTIRUN``) no ``-m``. ``--help`` and ``--version`` are metaopt's
(Hydra's help: ``--hydra-help``); Hydra's shell completion works for ``python -m metaopt`` too.
``python -m metaopt list`` lists every registered problem and optimiser.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import inspect
import io
import itertools
import math
import os
import re
import sys
import textwrap
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, NoReturn

import yaml

from metaopt.errors import MetaoptError
from metaopt.registry import did_you_mean, optimizers, problems

if TYPE_CHECKING:
    from hydra.core.config_loader import ConfigLoader
    from hydra.core.override_parser.types import Override

    from metaopt.record import RunRecord

GROUPS = {"problem": problems, "optimizer": optimizers}
SIGNATURE_GROUP = "signature"  # ConfigStore group signature/<group>/<plugin>: {name, every constructor default}
SWEEP_JOB_TIMEOUT = 3600.0  # seconds, for job_timeout=auto in a multirun
_STARTED = time.time()
_UNKNOWN = object()
# the run directory of a single run as it was before Hydra started: resolved path -> its entries (None: absent)
_RUN_DIR_BEFORE: dict[str, frozenset[str] | None] = {}
_CREATED_TOP: dict[str, Path] = {}  # parent of a run directory -> the highest of its parents that did not exist
_MAX_DIRNAME = 200  # bytes of a job directory's name; a longer one is cut and ends in a hash
# a sweep's sweeper when its config keeps Hydra's default (basic): the same, composing each set of config-group
# choices once (hydra_plugins/metaopt_sweeper); a command-line override, as an experiment's would be overruled
# by one in config.yaml's defaults list (CheckedCommand.metaopt_sweeper, with_metaopt_sweeper).
METAOPT_SWEEPER = "hydra/sweeper=metaopt"


def config_dir() -> Path:
    """``metaopt/conf`` in an installed wheel, else ``conf/`` of the source tree."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "conf", here.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return candidate
    raise MetaoptError(f"cannot find metaopt's Hydra configs (looked in {here / 'conf'} and {here.parent / 'conf'})")


def _fail(message: str) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


# -- configs generated from constructor signatures ------------------------------------------
def _primitive(value: Any) -> bool:
    if isinstance(value, list | tuple):
        return all(_primitive(v) for v in value)
    return value is None or isinstance(value, bool | int | float | str)


def signature_config(group: str, name: str) -> dict[str, Any]:
    """``{name, **defaults}`` of the constructor of plugin ``name``, read by ``inspect.signature``
    at run time (so a changed signature, or a ``__signature__``, is followed without a YAML edit).

    A parameter without a default, or whose default is no YAML value (an array, an object), is null.
    """
    node: dict[str, Any] = {"name": name}
    for p in inspect.signature(GROUPS[group].get(name)).parameters.values():
        if p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        default = None if p.default is inspect.Parameter.empty else p.default
        node[p.name] = (list(default) if isinstance(default, tuple) else default) if _primitive(default) else None
    return node


def register_generated_configs() -> None:
    """Store every plugin's signature config in Hydra's ConfigStore, for Hydra to compose.

    ``signature/problem/<name>`` holds the constructor's defaults of every registered plugin;
    ``conf/problem/*.yaml`` extend it (``- /signature/problem/<name>@_here_`` first in their
    defaults list) and carry only what differs. A plugin without a YAML file is stored as
    ``problem/<name>`` too, so ``problem=<name>`` selects it with its defaults.
    """
    from hydra.core.config_store import ConfigStore

    _share_config_store()
    cs = ConfigStore.instance()
    conf = config_dir()
    for group, registry in GROUPS.items():
        have = {p.stem for p in (conf / group).glob("*.yaml")}
        for name in registry.names():
            node = signature_config(group, name)
            cs.store(group=f"{SIGNATURE_GROUP}/{group}", name=name, node=node)
            if name not in have:
                cs.store(group=group, name=name, node=node)


def _share_config_store() -> None:
    """Let Hydra's config repositories share the ConfigStore instead of deep-copying it.

    Hydra deep-copies its whole config repository for every composition and every group listing
    (``CachingConfigRepository``), and with it every config in the ConfigStore (Hydra's own and
    metaopt's generated ones): most of a composition's time. The store is only read while
    composing, and ``ConfigStore.load`` hands out deep copies of what it holds, so sharing it
    changes no result (``benchmarks/bench_vs_imutk.py`` measures the start-up)."""
    from hydra._internal.sources_registry import SourcesRegistry
    from hydra.core.plugins import Plugins

    def share_store(self: Any, memo: dict[int, Any]) -> Any:
        clone = copy.copy(self)  # the same ConfigStore; nothing else in the source is mutable
        memo[id(self)] = clone
        return clone

    Plugins.instance()  # Hydra's plugin scan registers the config-source classes it uses (its own copies)
    SourcesRegistry.instance().resolve("structured").__deepcopy__ = share_store  # type: ignore[attr-defined]


def _plugin_of(group: str, path: Path) -> str:
    """The plugin a YAML file of ``group`` configures: its ``name``, else the signature config it
    extends (``- /signature/problem/sphere@_here_``), else the file's own name."""
    node = yaml.safe_load(path.read_text()) or {}
    if not isinstance(node, dict):
        return path.stem
    if "name" in node:
        return str(node["name"])
    extends = re.compile(rf"/?{SIGNATURE_GROUP}/{group}/([^@\s]+)(@_here_)?")
    for entry in node.get("defaults") or []:
        m = extends.fullmatch(entry.strip()) if isinstance(entry, str) else None
        if m:
            return m.group(1)
    return path.stem


def config_variants(group: str, dirs: Sequence[Path] | None = None) -> dict[str, str]:
    """YAML files of a group -> the plugin they configure (``imu_accel_tri9`` -> ``imu_accel``).

    ``dirs`` are the config directories of the search path, the first winning (a user's
    ``--config-dir`` or ``hydra.searchpath`` among them); by default metaopt's own."""
    out: dict[str, str] = {}
    for d in reversed(list(dirs or [config_dir()])):
        for path in sorted((d / group).glob("*.yaml")):
            out[path.stem] = _plugin_of(group, path)
    return out


def config_variant(group: str, name: str) -> tuple[str, dict[str, Any]] | None:
    """The plugin a YAML variant configures and the values it sets (``imu_accel_tri9`` ->
    ``("imu_accel", {"model": "tri9", "cost": "moments"})``); None when ``name`` has no YAML of its own."""
    path = config_dir() / group / f"{name}.yaml"
    if not path.is_file():
        return None
    node = yaml.safe_load(path.read_text()) or {}
    plugin = str(node.pop("name", name))
    node.pop("defaults", None)
    return (None if plugin == name else (plugin, node)) if isinstance(node, dict) else None


# -- command-line checks before Hydra ------------------------------------------------------
def _one_line(exc: Exception) -> str:
    """A Hydra error message on one line (its config search path left out)."""
    text = str(exc).split("\nConfig search path:")[0]
    return "; ".join(line.strip() for line in text.splitlines() if line.strip())


def _hydra_error(exc: Exception) -> MetaoptError:
    """A Hydra composition error as one line; a missing config names the closest options."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException) and exc.options and exc.missing_cfg_file:
        name = exc.missing_cfg_file.rpartition("/")[2]
        first = str(exc).split("\n")[0]
        return MetaoptError(f"{first}.{did_you_mean(name, exc.options)} Available: {', '.join(exc.options)}")
    return MetaoptError(_one_line(exc))


def parse_overrides(strings: list[str], loader: ConfigLoader | None = None) -> list[Override]:
    """Hydra's own parser of its override grammar; a grammar error is a one-line :class:`MetaoptError`.

    With a ``loader``, ``glob(...)`` sweeps can be expanded against the config groups.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import OverrideParseException

    try:
        return OverridesParser.create(config_loader=loader).parse_overrides(strings)
    except OverrideParseException as exc:
        raise MetaoptError(_one_line(exc)) from None


def _text(value: Any) -> str:
    from hydra.core.override_parser.types import QuotedString

    return value.text if isinstance(value, QuotedString) else str(value)


def _options(o: Override) -> list[str]:
    """The values an override sets: one, or each of a discrete sweep (``a,b``, ``choice``, ``range``, ``glob``)."""
    if o.is_delete() or o.value_type is None:
        return []
    if o.is_discrete_sweep():
        return [str(v) for v in o.sweep_iterator(transformer=_text)]
    if o.is_sweep_override():  # interval(...): for an optimizing sweeper to sample, no list of values
        return []
    return [_text(o.value())]


def _key(o: Override) -> str:
    """What an override sets; a later override of the same key replaces it, as in Hydra's sweeper."""
    return o.key_or_group if o.package is None else f"{o.key_or_group}@{o.package}"


SEARCH_KEYS = ("hydra.searchpath", "hydra.mode")  # hydra settings that change what composes, and how


def config_repository(loader: ConfigLoader, config_name: str, overrides: list[str]) -> Any:
    """Hydra's config repository for the search path of ``config_name`` and ``overrides`` (its
    ``hydra.searchpath``): what ``loader.get_group_options`` builds anew on every call."""
    _, repo = loader._parse_overrides_and_create_caching_repo(config_name, overrides)  # type: ignore[attr-defined]
    return repo


def group_options(repo: Any, group: str) -> list[str]:
    """The configs of ``group`` in ``repo`` (YAML files and stored configs); [] for no group."""
    from hydra.core.object_type import ObjectType

    return list(repo.get_group_options(group, ObjectType.CONFIG))


class _CommandLine:
    """The overrides of one command line (and of its sweep), read against the config tree by Hydra's loader."""

    def __init__(self, loader: ConfigLoader, overrides: list[str], multirun: bool, config_name: str = "config") -> None:
        self.loader = loader
        self.multirun = multirun
        self.config_name = config_name
        self.dirs: list[Path] = [config_dir()]  # the config directories of the search path, once composed
        self._options: dict[str, list[str]] = {}
        self._repo: tuple[tuple[str, ...], Any] | None = None  # (search lines, Hydra's config repository)
        self._composed: tuple[list[str], Any, Any] | None = None  # (group lines, run mode, config) composed last
        self.overrides = self._merge(parse_overrides(overrides, loader))

    @staticmethod
    def _merge(overrides: list[Override]) -> dict[str, Override]:
        return {_key(o): o for o in overrides}

    def _search_lines(self) -> list[str]:
        """``hydra.searchpath=[...]`` and ``hydra.mode=...`` of the command line: a user's config
        directories must be searched for group options, and the mode decides whether a sweep is one."""
        return [
            o.input_line or o.get_key_element()
            for o in self.overrides.values()
            if o.key_or_group in SEARCH_KEYS and not o.is_sweep_override()
        ]

    def options(self, group: str) -> list[str]:
        """The options of a config group (YAML files and stored configs); [] for a config key.

        One config repository answers for every group: ``loader.get_group_options`` builds a new
        one (reading the primary config) per call, for every key of the command line."""
        search = tuple(self._search_lines())
        if self._repo is None or self._repo[0] != search:
            self._repo = (search, config_repository(self.loader, self.config_name, list(search)))
            self._options = {}
        if group not in self._options:
            self._options[group] = group_options(self._repo[1], group)
        return self._options[group]

    def append_missing_groups(self) -> set[str]:
        """``experiment=x`` is ``+experiment=x``: a config group the defaults list has no entry for is
        appended to it, as Hydra's own error message suggests; returns the overrides so changed."""
        from hydra.errors import HydraException
        from hydra.types import RunMode

        try:
            defaults = self.loader.compute_defaults_list(self.config_name, self._search_lines(), RunMode.RUN)
        except HydraException as exc:
            raise _hydra_error(exc) from None
        known = defaults.overrides.known_choices
        changed = set()
        for key, o in list(self.overrides.items()):
            if o.is_add() or o.is_force_add() or o.is_delete() or o.package is not None or o.is_hydra_override():
                continue
            if o.key_or_group in known or not self.is_group(o) or o.input_line is None:
                continue
            self.overrides[key] = parse_overrides([f"+{o.input_line}"], self.loader)[0]
            changed.add(o.input_line)
        return changed

    def is_group(self, o: Override) -> bool:
        return "/" in o.key_or_group or bool(self.options(o.key_or_group))

    def groups(self) -> list[Override]:
        return [o for o in self.overrides.values() if self.is_group(o)]

    def check_options(self) -> None:
        """Every config-group option chosen exists (``problem=rastrign`` names the closest)."""
        from hydra.core.override_parser.types import ValueType

        for o in self.groups():
            options = self.options(o.key_or_group)
            chosen = _options(o)
            if o.value_type is ValueType.GLOB_CHOICE_SWEEP and not chosen:
                raise MetaoptError(f"{o.input_line} matches no {o.key_or_group}. Available: {', '.join(options)}")
            for name in chosen:
                if name not in options:
                    hint = did_you_mean(name, options)
                    raise MetaoptError(f"unknown {o.key_or_group} {name!r}.{hint} Available: {', '.join(options)}")

    def group_lines(self, chosen: dict[str, str] | None = None) -> list[str]:
        """The config-group overrides of one job: a sweep stands for its first option unless ``chosen``
        (and ``hydra.searchpath`` / ``hydra.mode``, which decide what composes)."""
        chosen = chosen or {}
        lines = self._search_lines()
        for key, o in self.overrides.items():
            if not self.is_group(o):
                continue
            options = [chosen[key]] if key in chosen else _options(o)
            if o.is_delete() or not options:
                lines.append(o.input_line or o.get_key_element())
            else:
                lines.append(f"{o.get_key_element()}={options[0]}")
        return lines

    def compose(self) -> Any:
        """The config of the first job as Hydra composes it from the group choices, ``hydra`` node included."""
        from hydra.errors import HydraException
        from hydra.types import RunMode

        mode = RunMode.MULTIRUN if self.multirun else RunMode.RUN
        lines = self.group_lines()
        if self._composed is not None and self._composed[:2] == (lines, mode):
            return self._composed[2]  # the same group choices (a command-line sweep's first job): composed already
        try:
            cfg = self.loader.load_configuration(self.config_name, lines, run_mode=mode)
        except HydraException as exc:
            raise _hydra_error(exc) from None
        self._composed = (lines, mode, cfg)
        self._note_sources(cfg)
        return cfg

    def _note_sources(self, cfg: Any) -> None:
        """The config directories a composed config came from (``--config-dir``, ``hydra.searchpath``)."""
        self.dirs = [Path(s.path) for s in cfg.hydra.runtime.config_sources if s.schema == "file"] or self.dirs

    def plain_run(self) -> bool:
        """One job whose command line chooses only problem and optimizer configs and sets values: no
        sweep, no other config group, no search-path or mode change. Hydra composes such a run from
        the command line as it stands, so the check can compose it that way too (:meth:`compose_run`)."""
        if self.multirun:
            return False
        for o in self.overrides.values():
            if o.is_sweep_override() or o.key_or_group in SEARCH_KEYS or o.key_or_group == "hydra.mode":
                return False
            if self.is_group(o) and (o.key_or_group not in GROUPS or o.is_add() or o.is_force_add() or o.is_delete()):
                return False
        return True

    def compose_run(self, overrides: list[str]) -> Any | None:
        """The config of a :meth:`plain_run` as Hydra composes it for the run (``overrides`` are
        Hydra's), or None when Hydra refuses it: the checks of the group choices then say why."""
        from hydra.errors import HydraException
        from hydra.types import RunMode

        try:
            cfg = self.loader.load_configuration(self.config_name, overrides, run_mode=RunMode.RUN)
        except HydraException:
            return None
        self._note_sources(cfg)
        return cfg

    def added_keys(self) -> set[str]:
        """The top-level keys that ``+key=value`` overrides add (not settings of the config)."""
        return {
            o.key_or_group.split(".", 1)[0]
            for o in self.overrides.values()
            if (o.is_add() or o.is_force_add()) and not self.is_group(o)
        }

    def add_sweep(self, params: dict[str, Any]) -> None:
        """The ``hydra.sweeper.params`` of the config (an experiment's sweep); the command line wins a clash.

        Values are override grammar (basic and optuna sweepers); a list is a choice and a mapping
        a search-space spec whose key alone is checked (nevergrad sweeper)."""
        lines = []
        for key, value in params.items():
            if isinstance(value, dict):
                lines.append(f"{key}=interval(0,1)")  # stands for any continuous search space
            elif isinstance(value, list):
                lines.append(f"{key}=choice({','.join(map(str, value))})")
            else:
                lines.append(f"{key}={value}")
        swept = parse_overrides(lines, self.loader)
        self.overrides = self._merge(swept + list(self.overrides.values()))

    def _choices(self, lines: list[str]) -> dict[str, Any]:
        """The config-group choices of one job's defaults list (``problem`` -> ``imu_accel``)."""
        from hydra.errors import HydraException
        from hydra.types import RunMode

        if self._composed is not None and lines == self._composed[0]:
            return dict(self._composed[2].hydra.runtime.choices)
        try:
            return dict(self.loader.compute_defaults_list(self.config_name, lines, RunMode.RUN).overrides.known_choices)
        except HydraException as exc:
            raise _hydra_error(exc) from None

    def plugin_options(self) -> dict[str, set[str]]:
        """The problem and optimizer configs the jobs compose: those chosen, else those the defaults
        lists choose, for each option of every other swept group (``+experiment/paper_cell=a,b``)."""
        out = {group: set(_options(o)) for group, o in self.overrides.items() if group in GROUPS}
        if len(out) < len(GROUPS):
            swept = [o for o in self.groups() if o.is_discrete_sweep() and not o.is_hydra_override()]
            swept = [o for o in swept if o.key_or_group not in GROUPS]
            combos = itertools.product(*([(_key(o), v) for v in _options(o)] for o in swept))
            implied = [self._choices(self.group_lines(dict(combo))) for combo in combos]
            for group in GROUPS:
                out.setdefault(group, {str(choices[group]) for choices in implied if choices.get(group)})
        return out

    def plugins(self) -> dict[str, list[str]]:
        """The registered plugins behind :meth:`plugin_options` (``imu_accel_tri9`` -> ``imu_accel``)."""
        variants = {group: config_variants(group, self.dirs) for group in GROUPS}
        return {
            group: sorted({variants[group].get(option, option) for option in options})
            for group, options in self.plugin_options().items()
        }

    def check_keys(self, settings: set[str]) -> None:
        """Unknown settings and unknown plugin parameters, with the closest matches."""
        for o in self.overrides.values():
            if o.is_hydra_override() or self.is_group(o):
                continue  # a ``+key=value`` is checked too: a job has no use for a key nothing reads
            head, _, rest = o.key_or_group.partition(".")
            if head in GROUPS and rest:
                param = rest.split(".", 1)[0]
                for name in self.cached_plugins()[head]:
                    if param != "name":
                        GROUPS[head].check_parameters(name, [param])
            elif head not in settings:
                hint = did_you_mean(head, settings)
                raise MetaoptError(f"unknown setting {head!r}.{hint} Settings: {', '.join(sorted(settings))}")

    def cached_plugins(self) -> dict[str, list[str]]:
        """:meth:`plugins`, computed once (it may compose every cell of a sweep)."""
        if not hasattr(self, "_plugins"):
            self._plugins = self.plugins()
        return self._plugins

    def check_types(self) -> None:
        """Every value set on the command line (each of a sweep too) has the type its constructor's
        signature (or :func:`metaopt.minimize`'s) gives it: ``problem.lower=abc`` is one line here."""
        from metaopt.config_types import check_job_timeout, check_value, plugin_types, setting_types

        settings = setting_types()
        for o in self.overrides.values():
            if o.key_or_group == "hydra.launcher.n_jobs" and self.multirun:
                for v in _values(o):
                    _check_n_jobs(v)
            if o.key_or_group in SWEEPER_TRIALS and self.multirun:
                for v in _values(o):
                    _check_trials(o.key_or_group, v)
            if o.is_hydra_override() or self.is_group(o) or o.is_delete():
                continue
            values = _values(o)
            head, _, rest = o.key_or_group.partition(".")
            if head in GROUPS and rest and "." not in rest and rest != "name":
                for name in self.cached_plugins()[head]:
                    found = plugin_types(head, name)
                    if found is not None and rest in found[1]:
                        for v in values:
                            check_value(f"{head} {found[0]!r} parameter {rest}", v, found[1][rest])
            elif not rest and head in settings:
                for v in values:
                    check_value(head, v, settings[head])
                    if head == "job_timeout":
                        check_job_timeout(v)


def _values(o: Override) -> list[Any]:
    """The typed values an override sets (each of a discrete sweep); [] for an interval."""
    if o.is_discrete_sweep():
        return list(o.sweep_iterator())
    if o.is_sweep_override():
        return []
    return [o.value()]


def _check_composed(cfg: Any, multirun: bool) -> None:
    """The first job's config as composed (YAML defaults, experiment values) has the right types,
    and a sweep's launcher settings make sense."""
    from omegaconf import OmegaConf

    from metaopt.config_types import check_job_config

    config: dict[str, Any] = {}
    for key in cfg:
        if key == "hydra":
            continue
        try:
            config[str(key)] = (
                OmegaConf.to_container(cfg[key], resolve=True) if OmegaConf.is_config(cfg[key]) else cfg[key]
            )
        except Exception:  # an interpolation only the job can resolve: the job checks it
            return
    check_job_config(config)
    if multirun:
        n_jobs = OmegaConf.select(cfg, "hydra.launcher.n_jobs", default=None)
        if n_jobs is not None:
            _check_n_jobs(n_jobs)
        for key in SWEEPER_TRIALS:
            _check_trials(key, OmegaConf.select(cfg, key, default=None))


def _check_tune_overrides(line: _CommandLine) -> None:
    """``tune=...`` / ``tune.seeds=...`` change a tuning trial's problem set (metaopt.tuning): check
    it as the jobs will see it, the first job's config composed with those overrides."""
    from hydra.errors import HydraException
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from metaopt.tuning import check_tune

    tune = [o for o in line.overrides.values() if o.key_or_group.split(".")[0] == "tune" and not o.is_sweep_override()]
    if not tune:
        return
    lines = line.group_lines() + [o.input_line for o in tune if o.input_line]
    mode = RunMode.MULTIRUN if line.multirun else RunMode.RUN
    try:
        cfg = line.loader.load_configuration(line.config_name, lines, run_mode=mode)
        node = cfg.get("tune")
        value = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node
        seed = cfg.get("seed")
    except HydraException as exc:
        raise _hydra_error(exc) from None
    except Exception:  # an interpolation only the job can resolve: the job checks it
        return
    check_tune(value, seed if isinstance(seed, int) else 0)


def _check_plugin_parameters(cfg: Any) -> None:
    """The problem and optimizer of a job's composed config take every parameter it gives them
    (an experiment's ``problem.data`` reaching ``problem=sphere`` is refused here, not in each job)."""
    from metaopt.config_types import plugin_types

    for group, registry in GROUPS.items():
        node = cfg.get(group)
        if node is None or not hasattr(node, "keys") or "name" not in node:
            continue
        found = plugin_types(group, str(node["name"]))
        if found is not None:
            registry.check_parameters(found[0], [str(k) for k in node.keys() if k != "name"])


# the number of trials of an optimizing sweeper (optuna's, nevergrad's)
SWEEPER_TRIALS = ("hydra.sweeper.n_trials", "hydra.sweeper.budget")


def _check_trials(key: str, value: Any) -> None:
    if value is None or (isinstance(value, str) and "${" in value):
        return
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise MetaoptError(f"{key} must be a positive integer (the trials the sweeper runs), got {value!r}")


def _check_n_jobs(n_jobs: Any) -> None:
    if isinstance(n_jobs, str) and "${" in n_jobs:
        return
    if not isinstance(n_jobs, int) or isinstance(n_jobs, bool) or n_jobs == 0:
        raise MetaoptError(
            f"hydra.launcher.n_jobs must be a non-zero integer (jobs in parallel; -1: one per core), got {n_jobs!r}"
        )


def _note_run_dir(cfg: Any) -> None:
    """Remember whether a single run's directory exists before Hydra creates it, and what it holds:
    after bad input only what this run added is removed (:func:`_remove_if_only_hydra_files`).
    Called with the config Hydra composed for the run, just before Hydra creates the directory."""
    try:
        run_dir = Path(str(cfg.hydra.run.dir)).resolve()
    except Exception:  # a directory name only Hydra can resolve: nothing is known about it
        return
    _RUN_DIR_BEFORE[str(run_dir)] = frozenset(os.listdir(run_dir)) if run_dir.is_dir() else None
    top = run_dir
    while not top.parent.exists():
        top = top.parent
    if top != run_dir:  # the parents that Hydra will create (by the parent: ${now} may tick in between)
        _CREATED_TOP[str(run_dir.parent)] = top


def safe_dirname(name: Any) -> str:
    """A job's sub-directory name that stays inside the sweep directory (the resolver
    ``metaopt_dirname`` of ``hydra.sweep.subdir``): path separators and ``..`` of path-valued
    overrides (``problem.data=../../acc.txt``) are replaced, and a changed or over-long name ends
    in a short hash of the original, so two jobs never share a directory."""
    text = str(name)
    safe = text.replace("/", "_").replace("\\", "_").replace("..", "__")
    if safe.startswith("."):
        safe = "_" + safe[1:]
    if safe != text or len(safe.encode()) > _MAX_DIRNAME:
        digest = hashlib.sha256(text.encode()).hexdigest()[:8]
        safe = safe.encode()[: _MAX_DIRNAME - 9].decode(errors="ignore") + "-" + digest
    return safe


def _register_resolvers() -> None:
    from omegaconf import OmegaConf

    OmegaConf.register_new_resolver("metaopt_dirname", safe_dirname, replace=True)


_register_resolvers()  # at import: a launcher's worker process resolves the job directory too


def _hydra_arguments(argv: list[str]) -> Any:
    """The command line as ``hydra.main`` reads it: Hydra's flags, then the overrides."""
    from hydra._internal.utils import get_args_parser

    return get_args_parser().parse_args(argv)


@contextlib.contextmanager
def _hydra_app(args: Any, note_run_dir: bool = False) -> Iterator[Any]:
    """Hydra (``hydra._internal.hydra.Hydra``) with the search path ``hydra.main`` builds:
    metaopt's configs, and the directory of ``--config-dir`` before the generated ones (as Hydra
    adds it). With ``note_run_dir``, the config it composes for a single run is handed to
    :func:`_note_run_dir` before the run directory is created."""
    from hydra import version
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_config_search_path
    from hydra.core.config_search_path import SearchPathQuery
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode

    class _Hydra(Hydra):
        def compose_config(self, *a: Any, **kw: Any) -> Any:
            cfg = super().compose_config(*a, **kw)
            if note_run_dir and kw.get("run_mode") == RunMode.RUN:
                _note_run_dir(cfg)
            return cfg

    search_path = create_config_search_path(str(config_dir()))
    if args.config_dir is not None:
        extra = os.path.abspath(args.config_dir)
        if not os.path.isdir(extra):
            raise MetaoptError(f"--config-dir {args.config_dir}: no such directory ({extra})")
        search_path.prepend(provider="command-line", path=f"file://{extra}", anchor=SearchPathQuery(provider="schema"))
    version.setbase("1.3")
    GlobalHydra.instance().clear()
    try:
        app = _Hydra.create_main_hydra2("cli", search_path)  # "cli": the task name hydra.main gives this module
        _reuse_run_composition(app.config_loader)
        yield app
    finally:
        GlobalHydra.instance().clear()


def _reuse_run_composition(loader: Any) -> None:
    """A single run's config, composed by the argument check, is handed to Hydra's run instead of
    being composed again (once: the entry is removed when used). Sweeps compose as Hydra does."""
    from hydra.types import RunMode

    compose = loader.load_configuration
    last: dict[tuple[Any, ...], Any] = {}

    def load_configuration(config_name: Any, overrides: list[str], run_mode: Any, **kw: Any) -> Any:
        kw = {"from_shell": True, "validate_sweep_overrides": True, **kw}  # Hydra's run passes these
        key = (config_name, tuple(overrides), run_mode, tuple(sorted(kw.items())))
        if run_mode != RunMode.RUN:
            return compose(config_name, overrides, run_mode, **kw)
        if key in last:
            return last.pop(key)
        cfg = compose(config_name, overrides, run_mode, **kw)
        last.clear()
        last[key] = cfg
        return cfg

    loader.load_configuration = load_configuration


@contextlib.contextmanager
def _hydra_loader(args: Any) -> Iterator[ConfigLoader]:
    """The config loader of :func:`_hydra_app`."""
    with _hydra_app(args) as app:
        yield app.config_loader


def run_overrides(args: Any, config_mode: str | None, multirun: bool) -> list[str]:
    """The overrides Hydra composes a run or a sweep with: the command line's, and ``hydra.mode``
    when the config does not set the mode it runs in (as Hydra's ``_run_app`` adds it)."""
    mode = "MULTIRUN" if multirun else "RUN"
    return [*args.overrides, f"hydra.mode={mode}"] if config_mode != mode else list(args.overrides)


def _run(app: Any, args: Any, checked: CheckedCommand) -> None:
    """What ``hydra.main`` does for a run or a sweep, without its extra composition to learn the
    mode (:func:`check_command` knows it)."""
    from hydra._internal.utils import run_and_report

    overrides = run_overrides(args, checked.config_mode, checked.multirun)
    config_name = args.config_name or "config"
    if checked.multirun:
        # -- a sweep's outcome (metaopt.outcome), decided from its jobs' records whether the report runs or not
        from metaopt.outcome import SweepWatch

        watch = SweepWatch.start(app)  # the start time, and the sweep's config as Hydra composes it
        returns = run_and_report(
            lambda: app.multirun(config_name=config_name, task_function=_task, overrides=overrides)
        )
        watch.finish(returns)  # a failed job: "N of M jobs failed ..." on stderr, SystemExit(1)
        # -- end of the sweep's outcome
    else:
        run_and_report(lambda: app.run(config_name=config_name, task_function=_task, overrides=overrides))


class CheckedCommand(NamedTuple):
    """A command line :func:`check_command` accepted: ``argv`` for Hydra (``experiment=x`` as
    ``+experiment=x``), whether it is a sweep, and the ``hydra.mode`` the config sets (RUN,
    MULTIRUN or None)."""

    argv: list[str]
    multirun: bool
    config_mode: str | None
    metaopt_sweeper: bool = False  # a sweep on Hydra's default sweeper: with_metaopt_sweeper gives it metaopt's


def check_arguments(argv: list[str]) -> list[str]:
    """:func:`check_command`'s command line for ``hydra.main``."""
    return check_command(argv).argv


def check_command(argv: list[str], app: Any = None) -> CheckedCommand:
    """Refuse, before Hydra runs anything, what Hydra or a job would refuse later: bad override
    grammar (Hydra's own parser), a sweep without ``-m`` (unless the config sets ``hydra.mode:
    MULTIRUN``, as the sweep experiments do), unknown config-group options, settings and plugin
    parameters (the closest named), on the command line and in an experiment's sweep, with the
    configs of ``--config-dir`` and ``hydra.searchpath`` too.

    ``experiment=x`` becomes ``+experiment=x`` (a group the defaults list has no entry for is
    appended to it). One composition serves every check: of a plain single run, the one Hydra
    runs (with ``app``, the :func:`_hydra_app` that will run it, Hydra reuses it); otherwise that of
    the group choices of the first job. Registers the generated configs
    (:func:`register_generated_configs`) as a side effect.
    """
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    args = _hydra_arguments(argv)
    register_generated_configs()
    if args.shell_completion:
        return CheckedCommand(argv, bool(args.multirun), None)
    with contextlib.ExitStack() as stack:
        loader = (app or stack.enter_context(_hydra_app(args))).config_loader
        line = _CommandLine(loader, args.overrides, args.multirun, args.config_name or "config")
        line.check_options()
        appended: set[str] = set()
        # a plain run is composed as Hydra will compose it (the run then reuses it: _hydra_app)
        cfg = line.compose_run(run_overrides(args, None, False)) if line.plain_run() and not args.config_dir else None
        fast = cfg is not None
        added = line.added_keys() if fast else set()
        if cfg is None:
            try:
                cfg = line.compose()
            except MetaoptError:  # perhaps experiment=x without +: append such groups, else the error stands
                appended = line.append_missing_groups()
                if not appended:
                    raise
                cfg = line.compose()
        mode = None if fast else cfg.hydra.get("mode")  # a plain run is composed with hydra.mode=RUN added
        if not line.multirun and mode == RunMode.MULTIRUN:
            line.multirun = True  # hydra.mode: MULTIRUN (a sweep experiment): Hydra runs the sweep without -m
        if not line.multirun:
            for o in line.overrides.values():
                if o.is_sweep_override():
                    raise MetaoptError(
                        f"{o.input_line} is a sweep: add -m (--multirun) for one job per value "
                        "(a string with commas is key='a,b', a list key=[a,b])"
                    )
        else:
            node = cfg.hydra.sweeper.get("params")
            params = {} if node is None else OmegaConf.to_container(node, resolve=False)
            assert isinstance(params, dict)
            line.add_sweep({str(k): v for k, v in params.items()})
            line.check_options()
        line.check_keys({str(k) for k in cfg if k != "hydra"} - added)
        line.check_types()
        _check_composed(cfg, line.multirun)
        swept_groups = line.multirun and any(
            line.is_group(o) and o.is_sweep_override() for o in line.overrides.values()
        )
        # the first job as it composes (a sweep over config groups, an experiment's cells, composes it anew)
        _check_plugin_parameters(line.compose() if swept_groups else cfg)
        chosen = cfg.hydra.runtime.choices.get("hydra/sweeper")  # "basic": Hydra's default, unless asked for
        default_sweeper = chosen == "basic" and all(o.key_or_group != "hydra/sweeper" for o in line.overrides.values())
        if not fast:  # a plain run was composed with every override: tune was checked with it
            _check_tune_overrides(line)
    argv = [f"+{a}" if a in appended else a for a in argv]
    mode_name = None if mode is None else str(mode.name)
    return CheckedCommand(argv, line.multirun, mode_name, line.multirun and default_sweeper)


def with_metaopt_sweeper(checked: CheckedCommand) -> CheckedCommand:
    """``checked`` with :data:`METAOPT_SWEEPER` before the first override of its command line when it is a
    sweep on Hydra's default sweeper (before an override: never after a flag that would take it as its value)."""
    if not checked.metaopt_sweeper:
        return checked
    argv = checked.argv
    overrides = set(_hydra_arguments(argv).overrides)
    first = next((i for i, a in enumerate(argv) if a in overrides), 0)
    return checked._replace(argv=[*argv[:first], METAOPT_SWEEPER, *argv[first:]])


def list_plugins() -> str:
    lines = []
    for group, registry in GROUPS.items():
        lines.append(f"{group}s:")
        for name in registry.names():
            cls = registry.get(name)
            doc = (getattr(cls, "description", "") or (cls.__doc__ or "")).strip().split("\n")[0]
            lines.append(f"  {name:<18} {doc}")
    return "\n".join(lines)


# -- entry point ----------------------------------------------------------------------------
def objective(record: RunRecord | None) -> float:
    """A job's value for Hydra's optimizing sweepers (optuna, nevergrad): its best f, nan if it failed
    (a tuning trial, ``tune`` set, returns its score over a problem set instead: :mod:`metaopt.tuning`)."""
    if record is None or record.result is None:
        return math.nan
    f = float(record.result.f)
    return f if math.isfinite(f) else math.nan


def _task(cfg: Any) -> float:
    """Hydra's task function: run one job and return its objective value (:func:`objective`), or,
    with ``tune`` set, run a tuning trial and return its score (:func:`metaopt.tuning.run_trial`)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from metaopt.config_types import check_job_config
    from metaopt.job import (
        already_done,
        clean_stale_temporaries,
        previous_record,
        quality_failure,
        run_job_guarded,
        write_failure,
    )

    hc = HydraConfig.get()
    outdir = Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    config: Any = None
    try:
        config = OmegaConf.to_container(cfg, resolve=True)
        assert isinstance(config, dict)
        check_job_config(config)
    except Exception as exc:
        message = str(exc) if isinstance(exc, MetaoptError) else f"the config cannot be resolved: {_one_line(exc)}"
        if multirun:  # the sweep goes on; the failure is recorded
            write_failure(config if isinstance(config, dict) else {}, outdir, message)
            return math.nan
        _remove_if_only_hydra_files(outdir, hc.job.name)
        _fail(message)
    if config.get("job_timeout") == "auto":  # a sweep must survive a hanging job; a single run need not fork
        config["job_timeout"] = SWEEP_JOB_TIMEOUT if multirun else None
    clean_stale_temporaries(outdir)  # left by a job killed during a write
    if config.get("tune") is not None:  # a tuning trial: one score over a problem set (metaopt.tuning)
        from metaopt.tuning import run_trial

        try:
            return run_trial(config, outdir, raise_user_errors=not multirun)
        except MetaoptError as exc:
            _fail(str(exc))
    if already_done(outdir, config, say=True):
        print(f"skipped: {outdir} already holds this job's result")
        if multirun:
            _touch(outdir / "result.json")  # a sweep's job, for a sweeper that returns no jobs (metaopt.outcome)
        return objective(previous_record(outdir))
    try:
        record = run_job_guarded(config, outdir, raise_user_errors=not multirun, brief=multirun)
    except MetaoptError as exc:
        _remove_if_only_hydra_files(outdir, hc.job.name)
        _fail(str(exc))
    if not multirun and not record.ok:
        raise SystemExit(1)
    if not multirun and record.artifact_errors:  # the result is written, a file the problem writes is not
        raise SystemExit(4)
    failure = quality_failure(record) if config.get("strict") and not multirun else None
    if failure is not None:  # the results are written; the exit code tells a script they are not good enough
        print(f"error: {failure}", file=sys.stderr)
        raise SystemExit(3)
    return objective(record)


def _touch(path: Path) -> None:
    try:
        os.utime(path)
    except OSError:
        pass


def _remove_if_only_hydra_files(outdir: Path, job_name: str = "cli") -> None:
    """After bad input, leave no run directory that looks like a result, and remove only what this
    run created: the ``.hydra`` directory and the ``<job>.log`` Hydra wrote, when neither was there
    before, and the run directory itself only when it did not exist before and is left empty.

    A directory the user named (``hydra.run.dir=.``) and everything that was in it stay."""
    import shutil

    if not outdir.is_dir():
        return
    before = _RUN_DIR_BEFORE.get(str(outdir.resolve()), _UNKNOWN)
    if before is _UNKNOWN:  # not known before Hydra started: only what was written since this process started
        fresh = {".hydra", f"{job_name}.log"}
        if {p.name for p in outdir.iterdir()} - fresh:
            return
        if not all(_written_since_start(p) for p in outdir.iterdir()):
            return
        before = None
    existed = before is not None
    ours = [outdir / ".hydra", outdir / f"{job_name}.log"]
    for p in ours:
        if existed and p.name in before:  # type: ignore[operator]
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        elif p.is_file():
            p.unlink(missing_ok=True)
    if not existed:
        d = outdir.resolve()
        top = _CREATED_TOP.get(str(d.parent), d)
        while True:  # only empty directories: anything else written there stays
            try:
                d.rmdir()
            except OSError:
                break
            if d == top or top not in d.parents:
                break
            d = d.parent


def _written_since_start(p: Path) -> bool:
    paths = [p, *p.rglob("*")] if p.is_dir() else [p]
    try:
        return all(q.stat().st_mtime >= _STARTED - 1 for q in paths)
    except OSError:
        return False


def _program() -> str:
    """How the user started metaopt: ``metaopt`` (the console script) or ``python -m metaopt``."""
    return "python -m metaopt" if Path(sys.argv[0]).name == "__main__.py" else Path(sys.argv[0]).name or "metaopt"


def _settings(path: Path) -> list[tuple[str, str, str]]:
    """The top-level settings of the primary config with their defaults and comments."""
    out: list[tuple[str, str, str]] = []
    for text in path.read_text().splitlines():
        m = re.fullmatch(r"(\w+):\s*([^#]*?)\s*(?:#\s*(.*))?", text)
        if m and m.group(1) not in ("defaults", "hydra"):
            out.append((m.group(1), m.group(2), m.group(3) or ""))
        elif out and re.fullmatch(r"\s+#.*", text):  # a comment continued on the next line
            key, value, comment = out[-1]
            out[-1] = (key, value, f"{comment} {text.strip().lstrip('#').strip()}")
        elif text.startswith("hydra:"):
            break
    return out


def help_text(args: Any) -> str:
    """metaopt's ``--help``: how to run it, its problems, optimizers, experiments and settings,
    where its configs are; the internal groups (``signature/``, ``experiment/paper_cell``) left out."""
    from metaopt import __version__

    prog = _program()
    with _hydra_loader(args) as loader:
        repo = config_repository(loader, args.config_name or "config", [])

        def options(group: str) -> str:
            # the generated configs of plugins without a YAML file are not stored for --help (storing
            # them is a third of its time): their names are the registry's
            names = sorted(set(group_options(repo, group)) | set(GROUPS[group].names() if group in GROUPS else ()))
            return textwrap.fill(", ".join(names), width=100, initial_indent=" " * 14, subsequent_indent=" " * 14)[14:]

        groups = {group: options(group) for group in ("problem", "optimizer", "experiment")}
        dirs = [s.path for s in loader.get_sources() if s.scheme() == "file"]
    settings = "\n".join(
        textwrap.fill(f"{f'{k}={v}':<20} {c}", width=100, subsequent_indent=" " * 23, initial_indent="  ")
        for k, v, c in _settings(config_dir() / "config.yaml")
    )
    lists = "\n".join(f"  {group + ':':<11} {names}" for group, names in groups.items())
    configs = "\n".join(f"  {d}" for d in dirs)
    return f"""metaopt {__version__}: metaheuristic optimisation; a job: one problem, optimizer, seed and budget.

usage:
  {prog} problem=NAME optimizer=NAME [seed=N] [budget=N] [KEY=VALUE ...]   one job
  {prog} -m problem=A,B optimizer=C,D 'seed=range(5)'                      a sweep: a job per combination
  {prog} experiment=NAME [KEY=VALUE ...]                                   a prepared sweep (conf/experiment)
  {prog} list                                                              problems and optimizers, described

example:
  {prog} problem=imu_accel optimizer=hod seed=1 budget=20000

{lists}
  a plugin's own parameters: problem.PARAM=VALUE, optimizer.PARAM=VALUE (e.g. problem.dim=30)
  a sweep's launcher: hydra/launcher=local (parallel on this machine, the default) or slurm (a cluster)

settings (default and meaning):
{settings}

configs (problem/, optimizer/, experiment/ in):
{configs}
  your own directory of them: --config-dir DIR (DIR/problem/mine.yaml, DIR/experiment/mine.yaml)

  {prog} ... --cfg job       the composed config of the job, without running it
  {prog} --hydra-help        Hydra's own help: its flags and the hydra.* settings
  {prog} --version           metaopt's version
  eval "$({prog} -sc install=bash)"   tab completion of problems, optimizers and settings in bash (zsh: bashcompinit)
"""


_MODULE_LINE = re.compile(r"^\s*(\S*/)?python[\w.]*\s+-m\s+metaopt(?=\s|$)")
_BASH_PYTHON_BRANCH = '    if [ "${words[0]}" == "python" ]; then\n'
_BASH_MODULE_BRANCH = (
    '    if [[ "${words[0]}" == *python* && "${words[1]}" == "-m" && "${words[2]}" == "metaopt" ]]; then\n'
    '        helper="${words[0]} -m metaopt"\n'
    '    elif [ "${words[0]}" == "python" ]; then\n'
)


def _shell_completion(run: Callable[[], Any], overrides: list[str]) -> None:
    """Hydra's shell completion (``-sc install=bash``, ``-sc query=bash``), for ``python -m metaopt``
    too: the installed function also completes ``python -m metaopt ...``, whose command line a query
    reads as ``metaopt ...``; the generated ``signature/`` configs are not offered."""
    query = any(o.startswith("query=") for o in overrides)
    if query and "COMP_LINE" in os.environ:
        os.environ["COMP_LINE"] = _MODULE_LINE.sub("metaopt", os.environ["COMP_LINE"], count=1)
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            run()
    finally:
        text = out.getvalue()
        if query:
            words = [w for w in text.split() if not w.lstrip("+~").startswith(f"{SIGNATURE_GROUP}/")]
            text = " ".join(words) + "\n"
        else:
            text = text.replace(_BASH_PYTHON_BRANCH, _BASH_MODULE_BRANCH, 1)
        sys.stdout.write(text)


def main(argv: list[str] | None = None) -> None:
    """Console entry point (``metaopt`` and ``python -m metaopt``)."""
    args = sys.argv[1:] if argv is None else argv
    try:
        if args[:1] in (["list"], ["--list"]):
            print(list_plugins())
            return
        if "--version" in args:
            from metaopt import __version__

            print(f"metaopt {__version__}")
            return
        parsed = _hydra_arguments(args)
        if parsed.help:
            print(help_text(parsed), end="")
            return
        if _run_or_sweep(parsed):  # one Hydra for the check and the run: the run reuses the check's composition
            with _hydra_app(parsed, note_run_dir=True) as app:
                checked = with_metaopt_sweeper(check_command(args, app))  # registers the generated configs too
                sys.argv = [sys.argv[0], *checked.argv]
                _run(app, _hydra_arguments(checked.argv), checked)
            return
        checked = with_metaopt_sweeper(check_command(args))
        conf = config_dir()
    except MetaoptError as exc:
        _fail(str(exc))

    import hydra

    sys.argv = [sys.argv[0], *checked.argv]
    run = hydra.main(config_path=str(conf), config_name="config", version_base="1.3")(_task)
    if parsed.shell_completion:
        _shell_completion(run, parsed.overrides)
    else:
        from metaopt.outcome import watching_hydra_main

        with watching_hydra_main():  # a sweep's outcome (metaopt.outcome), as in _run
            run()


def _run_or_sweep(args: Any) -> bool:
    """A run or a sweep, none of Hydra's other commands or flags (those go through ``hydra.main``)."""
    return not (
        args.cfg
        or args.info
        or args.shell_completion
        or args.hydra_help
        or args.resolve
        or args.config_path is not None
        or args.experimental_rerun is not None
    )
