"""``python -m metaopt problem=<name> optimizer=<name> [seed=N] [budget=N] [key=value ...]``.

Hydra composes the config from ``conf/`` (shipped inside the wheel as ``metaopt/conf``).
Every plugin's constructor defaults are generated from its signature into Hydra's
ConfigStore (``signature/<group>/<name>``); the YAML files extend them and carry only
what differs, and a plugin without a YAML file gets the generated config as it is.
Before Hydra starts, the command line is read with Hydra's own override parser and
checked against the config tree (config-group options, settings, plugin parameters, in
an experiment's sweep too), so a mistake is one clear line with the closest matches,
not a traceback. ``python -m metaopt list`` lists every registered problem and optimiser.
"""

from __future__ import annotations

import inspect
import itertools
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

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

    cs = ConfigStore.instance()
    conf = config_dir()
    for group, registry in GROUPS.items():
        have = {p.stem for p in (conf / group).glob("*.yaml")}
        for name in registry.names():
            node = signature_config(group, name)
            cs.store(group=f"{SIGNATURE_GROUP}/{group}", name=name, node=node)
            if name not in have:
                cs.store(group=group, name=name, node=node)


def config_variants(group: str) -> dict[str, str]:
    """YAML files of a group -> the plugin they configure (``imu_accel_tri9`` -> ``imu_accel``)."""
    out = {}
    for path in sorted((config_dir() / group).glob("*.yaml")):
        node = yaml.safe_load(path.read_text()) or {}
        out[path.stem] = str(node.get("name", path.stem))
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


class _CommandLine:
    """The overrides of one command line (and of its sweep), read against the config tree by Hydra's loader."""

    def __init__(self, loader: ConfigLoader, overrides: list[str], multirun: bool) -> None:
        self.loader = loader
        self.multirun = multirun
        self._options: dict[str, list[str]] = {}
        self._composed: tuple[list[str], dict[str, Any]] = ([], {})
        self.overrides = self._merge(parse_overrides(overrides, loader))

    @staticmethod
    def _merge(overrides: list[Override]) -> dict[str, Override]:
        return {_key(o): o for o in overrides}

    def options(self, group: str) -> list[str]:
        """The options of a config group (YAML files and stored configs); [] for a config key."""
        if group not in self._options:
            self._options[group] = self.loader.get_group_options(group)
        return self._options[group]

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
        """The config-group overrides of one job: a sweep stands for its first option unless ``chosen``."""
        chosen = chosen or {}
        lines = []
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
        try:
            cfg = self.loader.load_configuration("config", lines, run_mode=mode)
        except HydraException as exc:
            raise _hydra_error(exc) from None
        self._composed = (lines, dict(cfg.hydra.runtime.choices))
        return cfg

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

        if lines == self._composed[0]:
            return self._composed[1]
        try:
            return dict(self.loader.compute_defaults_list("config", lines, RunMode.RUN).overrides.known_choices)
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
        variants = {group: config_variants(group) for group in GROUPS}
        return {
            group: sorted({variants[group].get(option, option) for option in options})
            for group, options in self.plugin_options().items()
        }

    def check_keys(self, settings: set[str]) -> None:
        """Unknown settings and unknown plugin parameters, with the closest matches."""
        plugins: dict[str, list[str]] = {}  # computed when a plugin parameter is set (it may compose every cell)
        for o in self.overrides.values():
            if o.is_hydra_override() or self.is_group(o) or o.is_add() or o.is_force_add():
                continue  # ``+key=value`` adds a key on purpose; the job's constructor checks it
            head, _, rest = o.key_or_group.partition(".")
            if head in GROUPS and rest:
                param = rest.split(".", 1)[0]
                plugins = plugins or self.plugins()
                for name in plugins[head]:
                    if param != "name":
                        GROUPS[head].check_parameters(name, [param])
            elif head not in settings:
                hint = did_you_mean(head, settings)
                raise MetaoptError(f"unknown setting {head!r}.{hint} Settings: {', '.join(sorted(settings))}")


def _hydra_arguments(argv: list[str]) -> Any:
    """The command line as ``hydra.main`` reads it: Hydra's flags, then the overrides."""
    from hydra._internal.utils import get_args_parser

    return get_args_parser().parse_args(argv)


def check_arguments(argv: list[str]) -> None:
    """Refuse, before Hydra runs anything, what Hydra or a job would refuse later: bad override
    grammar (Hydra's own parser), a sweep without ``-m``, unknown config-group options, settings
    and plugin parameters (the closest named), on the command line and in an experiment's sweep.

    Registers the generated configs (:func:`register_generated_configs`) as a side effect.
    """
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    args = _hydra_arguments(argv)
    if args.shell_completion:
        return
    if not args.multirun:
        for o in parse_overrides(args.overrides):
            if o.is_sweep_override():
                raise MetaoptError(
                    f"{o.input_line} is a sweep: add -m (--multirun) for one job per value "
                    "(a string with commas is key='a,b', a list key=[a,b])"
                )
    register_generated_configs()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        line = _CommandLine(GlobalHydra.instance().config_loader(), args.overrides, args.multirun)
        line.check_options()
        cfg = line.compose()
        if args.multirun:
            node = cfg.hydra.sweeper.get("params")
            params = {} if node is None else OmegaConf.to_container(node, resolve=False)
            assert isinstance(params, dict)
            line.add_sweep({str(k): v for k, v in params.items()})
            line.check_options()
        line.check_keys({str(k) for k in cfg if k != "hydra"})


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
    """A job's value for Hydra's optimizing sweepers (optuna, nevergrad): its best f, nan if it failed."""
    if record is None or record.result is None:
        return math.nan
    f = float(record.result.f)
    return f if math.isfinite(f) else math.nan


def _task(cfg: Any) -> float:
    """Hydra's task function: run one job and return its objective value (:func:`objective`)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from metaopt.job import already_done, previous_record, quality_failure, run_job_guarded

    hc = HydraConfig.get()
    outdir = Path(hc.runtime.output_dir)
    config = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(config, dict)
    multirun = hc.mode == RunMode.MULTIRUN
    if config.get("job_timeout") == "auto":  # a sweep must survive a hanging job; a single run need not fork
        config["job_timeout"] = SWEEP_JOB_TIMEOUT if multirun else None
    if already_done(outdir, config):  # type: ignore[arg-type]
        print(f"skipped: {outdir} already holds this job's result")
        return objective(previous_record(outdir))
    try:
        record = run_job_guarded(config, outdir, raise_user_errors=not multirun, brief=multirun)  # type: ignore[arg-type]
    except MetaoptError as exc:
        _remove_if_only_hydra_files(outdir)
        _fail(str(exc))
    if not multirun and not record.ok:
        raise SystemExit(1)
    failure = quality_failure(record) if config.get("strict") and not multirun else None
    if failure is not None:  # the results are written; the exit code tells a script they are not good enough
        print(f"error: {failure}", file=sys.stderr)
        raise SystemExit(3)
    return objective(record)


def _remove_if_only_hydra_files(outdir: Path) -> None:
    """After bad input, leave no run directory that looks like a result."""
    import shutil

    if outdir.is_dir() and all(p.name == ".hydra" or p.suffix == ".log" for p in outdir.iterdir()):
        shutil.rmtree(outdir, ignore_errors=True)


def main(argv: list[str] | None = None) -> None:
    """Console entry point (``metaopt`` and ``python -m metaopt``)."""
    args = sys.argv[1:] if argv is None else argv
    try:
        if args[:1] in (["list"], ["--list"]):
            print(list_plugins())
            return
        check_arguments(args)  # registers the generated configs too
        conf = config_dir()
    except MetaoptError as exc:
        _fail(str(exc))

    import hydra

    sys.argv = [sys.argv[0], *args]
    hydra.main(config_path=str(conf), config_name="config", version_base="1.3")(_task)()
