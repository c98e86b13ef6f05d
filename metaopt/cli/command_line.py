"""One command line read against metaopt's config tree, by Hydra's own loader and parser: which
overrides choose config groups, which set values, what a sweep's jobs compose, and whether every
option, setting and plugin parameter named exists with a value of the right type."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import TYPE_CHECKING, Any

from metaopt.cli.generated import GROUPS
from metaopt.cli.hydra_door import config_repository, keep_for_run
from metaopt.cli.overrides import (
    SEARCH_KEYS,
    SWEEPER_TRIALS,
    check_batch_size,
    check_n_jobs,
    check_trials,
    group_options,
    hydra_error,
    override_key,
    override_options,
    override_values,
    parse_overrides,
)
from metaopt.config_types import check_job_timeout, check_value, plugin_types, setting_types
from metaopt.configs import config_dir, config_variants
from metaopt.errors import MetaoptError
from metaopt.registry import did_you_mean

if TYPE_CHECKING:
    from hydra.core.config_loader import ConfigLoader
    from hydra.core.override_parser.types import Override


class CommandLine:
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
        return {override_key(o): o for o in overrides}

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
            raise hydra_error(exc) from None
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
            chosen = override_options(o)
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
            options = [chosen[key]] if key in chosen else override_options(o)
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
            raise hydra_error(exc) from None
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
        keep_for_run(self.loader, self.config_name, overrides, cfg)  # Hydra's run of the same overrides reuses it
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
            raise hydra_error(exc) from None

    def plugin_options(self) -> dict[str, set[str]]:
        """The problem and optimizer configs the jobs compose: those chosen, else those the defaults
        lists choose, for each option of every other swept group (``+experiment/paper_cell=a,b``)."""
        out = {group: set(override_options(o)) for group, o in self.overrides.items() if group in GROUPS}
        if len(out) < len(GROUPS):
            swept = [o for o in self.groups() if o.is_discrete_sweep() and not o.is_hydra_override()]
            swept = [o for o in swept if o.key_or_group not in GROUPS]
            combos = itertools.product(*([(override_key(o), v) for v in override_options(o)] for o in swept))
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
        settings = setting_types()
        for o in self.overrides.values():
            if o.key_or_group == "hydra.launcher.n_jobs" and self.multirun:
                for v in override_values(o):
                    check_n_jobs(v)
            if o.key_or_group == "hydra.sweeper.max_batch_size" and self.multirun:
                for v in override_values(o):
                    check_batch_size(v)
            if o.key_or_group in SWEEPER_TRIALS and self.multirun:
                for v in override_values(o):
                    check_trials(o.key_or_group, v)
            if o.is_hydra_override() or self.is_group(o) or o.is_delete():
                continue
            values = override_values(o)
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
