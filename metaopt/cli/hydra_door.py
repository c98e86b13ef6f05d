"""Every use of Hydra's non-public API, behind one door.

metaopt drives Hydra a little more closely than ``hydra.main`` allows, for speed and for one-line
errors. Each such use is a *feature* below: the door checks, when it is imported, that what the
feature needs is there and has the signature it was written against (hydra-core
:data:`CHECKED_WITH`). A feature whose assumptions do not hold is off: metaopt then does what
Hydra itself does, and says so once on stderr (``metaopt: ... with hydra-core X: ...``). Nothing
here turns a newer Hydra into an exit 1.

============  =====================================================  =========================================
feature       what it uses                                           without it
============  =====================================================  =========================================
arguments     ``hydra._internal.utils.get_args_parser``              ``hydra.main`` runs everything, unchecked
app           ``hydra._internal.hydra.Hydra``,                       ``hydra.main`` runs the run or sweep
              ``create_config_search_path``, ``run_and_report``
one_compose   ``ConfigLoaderImpl.load_configuration`` is what         a plain run is composed twice
              ``Hydra.compose_config`` calls (its parameters)
repository    ``ConfigLoaderImpl._parse_overrides_and_create_         group options through the public
              caching_repo``                                         ``ConfigLoader.get_group_options``
shared_store  ``SourcesRegistry.types["structured"]``                 Hydra deep-copies the ConfigStore per use
sweep_reuse   ``BasicSweeper``, ``ConfigLoaderImpl._apply_           Hydra's basic sweeper
              overrides_to_config``, ``get_overrides_dirname``
============  =====================================================  =========================================
"""

from __future__ import annotations

import copy
import importlib
import inspect
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

# hydra-core releases this module was checked with (CI runs the command-line tests on the lowest)
CHECKED_WITH = ("1.3.0", "1.3.2", "1.3.8")

_WITHOUT = {
    "arguments": "running Hydra's own command line, without metaopt's argument check",
    "app": "running through hydra.main",
    "one_compose": "a single run's config is composed twice",
    "repository": "listing config groups through Hydra's public loader (slower)",
    "shared_store": "Hydra copies its config store for every composition (slower start)",
    "sweep_reuse": "sweeping with Hydra's basic sweeper (every job composed in full)",
}
COMPOSE_PARAMETERS: tuple[str, ...] = ("self", "config_name", "overrides", "run_mode", "with_log_configuration")
COMPOSE_PARAMETERS += ("from_shell", "validate_sweep_overrides")
LOAD_PARAMETERS = ("self", "config_name", "overrides", "run_mode", "from_shell", "validate_sweep_overrides")


def _parameters(fn: Any) -> tuple[str, ...]:
    return tuple(inspect.signature(fn).parameters)


def _need(condition: bool, what: str) -> None:
    if not condition:
        raise LookupError(what)


def _check_arguments() -> None:
    from hydra._internal.utils import get_args_parser

    flags = {a.dest for a in get_args_parser()._actions}
    wanted = {"overrides", "help", "hydra_help", "cfg", "multirun", "shell_completion", "config_dir", "config_name"}
    _need(wanted <= flags, f"hydra's argument parser lacks {sorted(wanted - flags)}")


def _check_app() -> None:
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_config_search_path, run_and_report

    _need(callable(create_config_search_path) and callable(run_and_report), "run_and_report")
    _need({"task_name", "config_loader"} <= set(_parameters(Hydra.__init__)), "Hydra(task_name, config_loader)")
    for method in ("run", "multirun", "compose_config"):
        _need(callable(getattr(Hydra, method, None)), f"Hydra.{method}")


def _check_one_compose() -> None:
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.hydra import Hydra

    # Hydra 1.4 composes a run through another, private, loader method (activate_config_repository)
    _need(_parameters(Hydra.compose_config) == COMPOSE_PARAMETERS, "Hydra.compose_config's parameters")
    _need(_parameters(ConfigLoaderImpl.load_configuration) == LOAD_PARAMETERS, "load_configuration's parameters")


def _check_repository() -> None:
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    method = ConfigLoaderImpl._parse_overrides_and_create_caching_repo
    _need(_parameters(method) == ("self", "config_name", "overrides"), "_parse_overrides_and_create_caching_repo")


def _check_shared_store() -> None:
    from hydra._internal.core_plugins.structured_config_source import StructuredConfigSource
    from hydra._internal.sources_registry import SourcesRegistry

    _need(isinstance(getattr(SourcesRegistry.instance(), "types", None), dict), "SourcesRegistry.types")
    _need(StructuredConfigSource.scheme() == "structured", "the structured config source")


def _check_sweep_reuse() -> None:
    from hydra._internal import config_loader_impl
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    _need(hasattr(config_loader_impl, "get_overrides_dirname"), "config_loader_impl.get_overrides_dirname")
    apply = config_loader_impl.ConfigLoaderImpl._apply_overrides_to_config
    _need(_parameters(apply) == ("overrides", "cfg"), "ConfigLoaderImpl._apply_overrides_to_config")
    _need({"max_batch_size", "params"} <= set(_parameters(BasicSweeper.__init__)), "BasicSweeper(max_batch_size)")
    _need(
        _parameters(config_loader_impl.ConfigLoaderImpl.load_sweep_config)
        == ("self", "master_config", "sweep_overrides"),
        "load_sweep_config",
    )


_CHECKS: dict[str, Callable[[], None]] = {
    "arguments": _check_arguments,
    "app": _check_app,
    "one_compose": _check_one_compose,
    "repository": _check_repository,
    "shared_store": _check_shared_store,
    "sweep_reuse": _check_sweep_reuse,
}


FORCE_OFF = "METAOPT_HYDRA_OFF"  # features to turn off, comma-separated: how the tests try the fallbacks


def _assess() -> dict[str, str]:
    """feature -> why it is off, for every feature whose assumptions do not hold."""
    forced = {f.strip() for f in os.environ.get(FORCE_OFF, "").split(",") if f.strip()}
    off = {feature: f"turned off by {FORCE_OFF}" for feature in _CHECKS if feature in forced}
    for feature, check in _CHECKS.items():
        if feature in off:
            continue
        try:
            check()
        except Exception as exc:  # an import error, a missing name, another signature: the feature is off
            off[feature] = f"{type(exc).__name__}: {exc}"
    return off


_OFF: dict[str, str] | None = None
_TOLD: set[str] = set()


def off() -> dict[str, str]:
    """feature -> why it is off with this Hydra; assessed once, on first use (``list`` and
    ``--version`` never import Hydra)."""
    global _OFF
    if _OFF is None:
        _OFF = _assess()
    return _OFF


def hydra_version() -> str:
    from hydra import __version__

    return str(__version__)


def available(feature: str) -> bool:
    """Whether ``feature`` works with this Hydra; the first ``False`` answer prints its notice."""
    if feature not in off():
        return True
    if feature not in _TOLD:
        _TOLD.add(feature)
        print(
            f"metaopt: with hydra-core {hydra_version()} (checked with {', '.join(CHECKED_WITH)}), "
            f"{_WITHOUT[feature]} ({off()[feature]})",
            file=sys.stderr,
        )
    return False


# -- arguments ------------------------------------------------------------------------------
def parse_arguments(argv: Sequence[str]) -> Any:
    """The command line as ``hydra.main`` reads it: Hydra's flags, then the overrides."""
    from hydra._internal.utils import get_args_parser

    return get_args_parser().parse_args(list(argv))


# -- app: metaopt runs Hydra's run and multirun itself ---------------------------------------
COMPOSITIONS = {"run": 0}  # a single run's compositions in this process (tests: a plain run composes once)


def _loader_class() -> type:
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    class OnceLoader(ConfigLoaderImpl):
        """Hydra's loader, handing a single run's config composed for metaopt's argument check
        (:func:`keep_for_run`) to Hydra's run instead of composing it again (once)."""

        kept: tuple[tuple[Any, ...], Any] | None = None

        def load_configuration(
            self,
            config_name: str | None,
            overrides: list[str],
            run_mode: Any,
            from_shell: bool = True,
            validate_sweep_overrides: bool = True,
        ) -> Any:
            from hydra.types import RunMode

            key = (config_name, tuple(overrides), from_shell, validate_sweep_overrides)
            if run_mode == RunMode.RUN and self.kept is not None and self.kept[0] == key:
                cfg, self.kept = self.kept[1], None
                return cfg
            if run_mode == RunMode.RUN:
                COMPOSITIONS["run"] += 1
            return super().load_configuration(config_name, overrides, run_mode, from_shell, validate_sweep_overrides)

        def keep(self, config_name: str | None, overrides: list[str], cfg: Any) -> None:
            self.kept = ((config_name, tuple(overrides), True, True), cfg)

    return OnceLoader


def keep_for_run(loader: Any, config_name: str | None, overrides: list[str], cfg: Any) -> None:
    """Hand ``cfg``, a single run's config composed (with Hydra's defaults) from ``overrides``, to
    Hydra's run of them; without the ``one_compose`` feature Hydra composes it again."""
    if hasattr(loader, "keep") and available("one_compose"):
        loader.keep(config_name, overrides, cfg)


def create_app(
    config_dir: str,
    extra_dir: str | None,
    on_run_config: Callable[[Any], None] | None,
    on_sweep_config: Callable[[Any], None] | None = None,
) -> Any:
    """Hydra with the search path ``hydra.main`` builds for ``config_path=config_dir`` (and
    ``--config-dir``, before the generated configs, as Hydra adds it), registered as the global
    Hydra. ``on_run_config`` sees a single run's config before the run directory is created,
    ``on_sweep_config`` a sweep's before the sweep directory is; a sweep's composed config is kept as
    ``multirun_config``."""
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_config_search_path
    from hydra.core.config_search_path import SearchPathQuery
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode

    class MetaoptHydra(Hydra):
        multirun_config: Any = None  # a sweep's config as composed for it (its outcome reads the sweep directory)

        def compose_config(self, *a: Any, **kw: Any) -> Any:
            cfg = super().compose_config(*a, **kw)
            if on_run_config is not None and kw.get("run_mode") == RunMode.RUN:
                on_run_config(cfg)
            if kw.get("run_mode") == RunMode.MULTIRUN and self.multirun_config is None:
                if on_sweep_config is not None:
                    on_sweep_config(cfg)
                self.multirun_config = cfg
            return cfg

    search_path = create_config_search_path(config_dir)
    if extra_dir is not None:
        search_path.prepend(
            provider="command-line", path=f"file://{extra_dir}", anchor=SearchPathQuery(provider="schema")
        )
    loader = _loader_class()(config_search_path=search_path)
    app = MetaoptHydra(task_name="cli", config_loader=loader)  # "cli": the task name hydra.main gave metaopt
    GlobalHydra.instance().initialize(app)
    return app


def run_and_report(fn: Callable[[], Any]) -> Any:
    """Hydra's way of ending a run that raised: the error without Hydra's frames (HYDRA_FULL_ERROR=1: all);
    an OSError of writing (Hydra's own ``.hydra/``, ``multirun.yaml``) passes through, for the command line's
    one line (:func:`metaopt.cli.run.main`), and so does a Ctrl-C that a library's cleanup turned into
    another error (:func:`metaopt.errors.cut_by_ctrl_c`)."""
    from hydra._internal.utils import run_and_report as hydra_run_and_report

    from metaopt.errors import reraise_ctrl_c
    from metaopt.run_dir import DISK_ERRNOS

    caught: list[OSError] = []

    def run() -> Any:
        try:
            return fn()
        except Exception as exc:
            reraise_ctrl_c(exc)
            if not (isinstance(exc, OSError) and exc.errno in DISK_ERRNOS):
                raise
            caught.append(exc)
            return None

    out = hydra_run_and_report(run)
    if caught:
        raise caught[0]
    return out


# -- repository: one config repository answers every group listing ---------------------------
class _PublicRepository:
    """The two questions metaopt asks of a config repository, through Hydra's public loader."""

    def __init__(self, loader: Any, config_name: str | None, overrides: list[str]) -> None:
        self.loader, self.config_name, self.overrides = loader, config_name, overrides

    def get_group_options(self, group: str, results_filter: Any = None) -> list[str]:
        return list(self.loader.get_group_options(group, results_filter, self.config_name, self.overrides))

    def group_exists(self, group: str) -> bool:
        parent, _, name = group.rpartition("/")
        return name in self.loader.list_groups(parent)


def config_repository(loader: Any, config_name: str | None, overrides: list[str]) -> Any:
    """Hydra's config repository for the search path of ``config_name`` and ``overrides`` (their
    ``hydra.searchpath``): what ``loader.get_group_options`` builds anew on every call."""
    inner = getattr(loader, "inner", loader)  # metaopt's sweeper wraps the loader
    if available("repository") and hasattr(inner, "_parse_overrides_and_create_caching_repo"):
        return inner._parse_overrides_and_create_caching_repo(config_name, overrides)[1]
    return _PublicRepository(loader, config_name, overrides)


# -- shared_store: the ConfigStore is read, never written, while composing -------------------
def share_config_store() -> None:
    """Let Hydra's config repositories share the ConfigStore instead of deep-copying it.

    Hydra deep-copies its whole config repository for every composition and every group listing
    (``CachingConfigRepository``), and with it every config in the ConfigStore: most of a
    composition's time. The store is only read while composing, and ``ConfigStore.load`` hands
    out deep copies of what it holds, so sharing it changes no result."""
    if not available("shared_store"):
        return
    from hydra._internal.core_plugins import structured_config_source
    from hydra._internal.sources_registry import SourcesRegistry
    from hydra.core.plugins import Plugins

    hydras: type = structured_config_source.StructuredConfigSource

    class StructuredConfigSource(structured_config_source.StructuredConfigSource):  # Hydra checks it by this name
        shared_by_metaopt = True

        def __deepcopy__(self, memo: dict[int, Any]) -> Any:
            clone = copy.copy(self)  # the same ConfigStore; nothing else in the source is mutable
            memo[id(self)] = clone
            return clone

    Plugins.instance()  # Hydra's plugin scan registers the config-source classes first
    types = SourcesRegistry.instance().types
    registered = types.get("structured")
    if registered is hydras or (registered is not None and registered.__name__ == hydras.__name__):
        if not getattr(registered, "shared_by_metaopt", False):
            types["structured"] = StructuredConfigSource


# -- sweep_reuse: what metaopt's sweeper takes from Hydra's ----------------------------------
def basic_sweeper(**params: Any) -> Any:
    """Hydra's basic sweeper, of the class its module holds now (Hydra's plugin scan re-executes
    that module, so a class imported earlier may be a stale copy)."""
    module = importlib.import_module("hydra._internal.core_plugins.basic_sweeper")
    return module.BasicSweeper(**params)


def compose_sweep_config(inner: Any, master_config: Any, structural: list[str]) -> Any:
    """Hydra's composition of a sweep job from its config-group and ``hydra.*`` overrides."""
    return inner.load_sweep_config(master_config, structural)


def apply_job_values(values: list[Any], app_overrides: list[Any], cfg: Any) -> None:
    """What the end of Hydra's composition does with a job's values
    (``ConfigLoaderImpl._load_configuration_impl``): apply them, then record the job's overrides."""
    from hydra._internal import config_loader_impl

    config_loader_impl.ConfigLoaderImpl._apply_overrides_to_config(values, cfg)
    cfg.hydra.overrides.task = [o.input_line for o in app_overrides]
    dirname = cfg.hydra.job.config.override_dirname
    cfg.hydra.job.override_dirname = config_loader_impl.get_overrides_dirname(
        overrides=app_overrides, kv_sep=dirname.kv_sep, item_sep=dirname.item_sep, exclude_keys=dirname.exclude_keys
    )


def is_hydras_loader(loader: Any) -> bool:
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    return isinstance(loader, ConfigLoaderImpl)
