"""The argument check: what Hydra or a job would refuse later is refused before Hydra runs
anything, as one line (:func:`check_command`)."""

from __future__ import annotations

import contextlib
from typing import Any, NamedTuple

from metaopt.cli.app import hydra_app, run_overrides
from metaopt.cli.command_line import CommandLine
from metaopt.cli.generated import GROUPS, register_generated_configs
from metaopt.cli.hydra_door import available, parse_arguments
from metaopt.cli.overrides import SWEEPER_TRIALS, check_batch_size, check_n_jobs, check_trials, hydra_error
from metaopt.config_types import plugin_types
from metaopt.errors import MetaoptError, reraise_ctrl_c
from metaopt.tuning import check_job, check_tune, require_optuna

# a sweep's sweeper when its config keeps Hydra's default (basic): the same, composing each set of config-group
# choices once (hydra_plugins/metaopt_sweeper); a command-line override, as an experiment's would be overruled
# by one in config.yaml's defaults list (CheckedCommand.metaopt_sweeper, with_metaopt_sweeper).
METAOPT_SWEEPER = "hydra/sweeper=metaopt"


def check_launcher_installed(target: object) -> None:
    """A sweep on the SLURM launcher has the ``slurm`` extra (hydra-submitit-launcher) installed."""
    from hydra_plugins.metaopt_slurm.config import SLURM_EXTRA_MISSING, MetaoptSlurmConf

    if target != MetaoptSlurmConf._target_:
        return
    try:
        import hydra_plugins.hydra_submitit_launcher  # noqa: F401
    except ImportError:
        raise MetaoptError(SLURM_EXTRA_MISSING) from None


def check_composed(cfg: Any, multirun: bool) -> None:
    """The first job's config as composed (YAML defaults, experiment values) has the right types,
    and a sweep's launcher settings make sense."""
    from omegaconf import OmegaConf

    config: dict[str, Any] = {}
    for key in cfg:
        if key == "hydra":
            continue
        try:
            config[str(key)] = (
                OmegaConf.to_container(cfg[key], resolve=True) if OmegaConf.is_config(cfg[key]) else cfg[key]
            )
        except Exception as exc:  # an interpolation only the job can resolve: the job checks it
            reraise_ctrl_c(exc)
            return
    check_job(config)
    if multirun:
        check_launcher_installed(OmegaConf.select(cfg, "hydra.launcher._target_", default=None))
        n_jobs = OmegaConf.select(cfg, "hydra.launcher.n_jobs", default=None)
        if n_jobs is not None:
            check_n_jobs(n_jobs)
        for key in SWEEPER_TRIALS:
            check_trials(key, OmegaConf.select(cfg, key, default=None))
        check_batch_size(OmegaConf.select(cfg, "hydra.sweeper.max_batch_size", default=None))


def check_study(cfg: Any, line: CommandLine) -> None:
    """A tuning study's (``hydra/sweeper=metaopt_optuna``): its settings, as the config sets them and the command
    line overrides them, and optuna installed (the tune extra), checked after everything else a user wrote."""
    from omegaconf import OmegaConf

    if OmegaConf.select(cfg, "hydra.runtime.choices", default={}).get("hydra/sweeper") != "metaopt_optuna":
        return
    from hydra_plugins.metaopt_optuna._sweeper import check_settings

    keys = ("n_trials", "n_jobs", "timeout", "direction", "study_name")
    values = {k: OmegaConf.select(cfg, f"hydra.sweeper.{k}", default=None) for k in keys}
    for k in keys:
        o = line.overrides.get(f"hydra.sweeper.{k}")
        if o is not None and not o.is_sweep_override() and not o.is_delete():
            values[k] = o.value()
    if not any(isinstance(v, str) and "${" in v for v in values.values()):
        check_settings(*values.values())
    require_optuna()


def check_tune_overrides(line: CommandLine) -> None:
    """``tune=...`` / ``tune.seeds=...`` change a tuning trial's problem set (metaopt.tuning): check
    it as the jobs will see it, the first job's config composed with those overrides."""
    from hydra.errors import HydraException
    from hydra.types import RunMode
    from omegaconf import OmegaConf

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
        raise hydra_error(exc) from None
    except Exception as exc:  # an interpolation only the job can resolve: the job checks it
        reraise_ctrl_c(exc)
        return
    check_tune(value, seed if isinstance(seed, int) else 0)


def check_plugin_parameters(cfg: Any) -> None:
    """The problem and optimizer of a job's composed config take every parameter it gives them
    (an experiment's ``problem.data`` reaching ``problem=sphere`` is refused here, not in each job)."""
    for group, registry in GROUPS.items():
        node = cfg.get(group)
        if node is None or not hasattr(node, "keys") or "name" not in node:
            continue
        found = plugin_types(group, str(node["name"]))
        if found is not None:
            registry.check_parameters(found[0], [str(k) for k in node.keys() if k != "name"])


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
    runs (with ``app``, the :func:`hydra_app` that will run it, Hydra reuses it); otherwise that of
    the group choices of the first job. Registers the generated configs
    (:func:`register_generated_configs`) as a side effect.
    """
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    args = parse_arguments(argv)
    register_generated_configs()
    if args.shell_completion:
        return CheckedCommand(argv, bool(args.multirun), None)
    with contextlib.ExitStack() as stack:
        loader = (app or stack.enter_context(hydra_app(args))).config_loader
        line = CommandLine(loader, args.overrides, args.multirun, args.config_name or "config")
        line.check_options()
        appended: set[str] = set()
        # a plain run is composed as Hydra will compose it (the run then reuses it: hydra_app)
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
        check_composed(cfg, line.multirun)
        swept_groups = line.multirun and any(
            line.is_group(o) and o.is_sweep_override() for o in line.overrides.values()
        )
        # the first job as it composes (a sweep over config groups, an experiment's cells, composes it anew)
        check_plugin_parameters(line.compose() if swept_groups else cfg)
        chosen = cfg.hydra.runtime.choices.get("hydra/sweeper")  # "basic": Hydra's default, unless asked for
        default_sweeper = chosen == "basic" and all(o.key_or_group != "hydra/sweeper" for o in line.overrides.values())
        if not fast:  # a plain run was composed with every override: tune was checked with it
            check_tune_overrides(line)
        if line.multirun:
            check_study(cfg, line)
    argv = [f"+{a}" if a in appended else a for a in argv]
    mode_name = None if mode is None else str(mode.name)
    return CheckedCommand(argv, line.multirun, mode_name, line.multirun and default_sweeper)


def with_metaopt_sweeper(checked: CheckedCommand) -> CheckedCommand:
    """``checked`` with :data:`METAOPT_SWEEPER` before the first override of its command line when it is a
    sweep on Hydra's default sweeper (before an override: never after a flag that would take it as its value).
    When this Hydra lacks what metaopt's sweeper builds on, the sweep keeps Hydra's basic sweeper (one notice)."""
    if not checked.metaopt_sweeper or not available("sweep_reuse"):
        return checked
    argv = checked.argv
    overrides = set(parse_arguments(argv).overrides)
    first = next((i for i, a in enumerate(argv) if a in overrides), 0)
    return checked._replace(argv=[*argv[:first], METAOPT_SWEEPER, *argv[first:]])
