"""``python -m metaopt problem=<name> optimizer=<name> [seed=N] [budget=N] [key=value ...]``.

Hydra composes the config from ``conf/`` (shipped inside the wheel as ``metaopt/conf``);
plugins without a YAML file get a config generated from their constructor's signature.
Before Hydra starts, the registry names and parameter keys on the command line are
checked, so a typo is one clear line with the closest matches, not a traceback.
``python -m metaopt list`` lists every registered problem and optimiser.
"""

from __future__ import annotations

import difflib
import inspect
import sys
from pathlib import Path
from typing import Any

import yaml

from metaopt.errors import MetaoptError
from metaopt.registry import optimizers, problems

GROUPS = {"problem": problems, "optimizer": optimizers}
SWEEP_JOB_TIMEOUT = 3600.0  # seconds, for job_timeout=auto in a multirun


def config_dir() -> Path:
    """``metaopt/conf`` in an installed wheel, else ``conf/`` of the source tree."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "conf", here.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return candidate
    raise MetaoptError(f"cannot find metaopt's Hydra configs (looked in {here / 'conf'} and {here.parent / 'conf'})")


def _fail(message: str) -> None:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


# -- command-line checks before Hydra ------------------------------------------------------
def _split_choices(value: str) -> list[str] | None:
    """``a,b`` -> [a, b]; Hydra sweep functions (glob(...), range(...)) are left to Hydra."""
    if "(" in value or "$" in value:
        return None
    return [v.strip() for v in value.split(",") if v.strip()]


def _default_choice(group: str) -> str:
    cfg = yaml.safe_load((config_dir() / "config.yaml").read_text())
    for item in cfg.get("defaults", []):
        if isinstance(item, dict) and group in item:
            return str(item[group])
    raise MetaoptError(f"conf/config.yaml has no default for {group}")


def config_variants(group: str) -> dict[str, str]:
    """YAML files of a group -> the plugin they configure (``imu_accel_tri9`` -> ``imu_accel``)."""
    out = {}
    for path in sorted((config_dir() / group).glob("*.yaml")):
        node = yaml.safe_load(path.read_text()) or {}
        out[path.stem] = str(node.get("name", path.stem))
    return out


def _experiment(argv: list[str]) -> dict[str, Any]:
    """The file chosen by ``+experiment=NAME``: its top-level keys are settings, its swept plugins the choices."""
    for arg in argv:
        key, _, value = arg.partition("=")
        path = config_dir() / "experiment" / f"{value}.yaml"
        if key.lstrip("+") == "experiment" and path.is_file():
            return yaml.safe_load(path.read_text()) or {}
    return {}


def _swept_plugins(experiment: dict[str, Any]) -> dict[str, list[str]]:
    """Plugins an experiment's sweep chooses: swept ``problem``/``optimizer`` values, or the
    ``override /problem: NAME`` defaults of the files of another swept config group."""
    swept = ((experiment.get("hydra") or {}).get("sweeper") or {}).get("params") or {}
    out: dict[str, list[str]] = {}
    for key, value in swept.items():
        group, names = str(key).lstrip("+~"), _split_choices(str(value)) or []
        if group in GROUPS:
            out.setdefault(group, []).extend(names)
            continue
        for name in names:
            path = config_dir() / group / f"{name}.yaml"
            node = (yaml.safe_load(path.read_text()) or {}) if path.is_file() else {}
            for item in node.get("defaults") or []:
                for k, v in item.items() if isinstance(item, dict) else ():
                    g = str(k).replace("override", "").strip().lstrip("/")
                    if g in GROUPS:
                        out.setdefault(g, []).append(str(v))
    return out


def check_arguments(argv: list[str]) -> None:
    """Reject unknown plugin names and parameter keys with the closest matches."""
    experiment = _experiment(argv)
    top_keys = set(yaml.safe_load((config_dir() / "config.yaml").read_text())) | set(experiment)
    top_keys -= {"defaults", "hydra"}
    chosen: dict[str, list[str]] = {}
    implied = _swept_plugins(experiment)
    argv = [f"{g}={','.join(v)}" for g, v in implied.items() if not any(a.startswith(f"{g}=") for a in argv)] + argv
    keys: dict[str, list[str]] = {"problem": [], "optimizer": []}
    for arg in argv:
        if arg.startswith("-") or "=" not in arg:
            continue
        key, _, value = arg.partition("=")
        key = key.lstrip("+~")
        if key in GROUPS:
            names = _split_choices(value)
            if names is None:
                continue
            variants = config_variants(key)
            plugins = []
            for name in names:
                if name in variants:
                    plugins.append(variants[name])
                elif name not in GROUPS[key]:
                    GROUPS[key].get(name)  # raises UnknownNameError with suggestions
                else:
                    plugins.append(name)
            chosen[key] = plugins
        elif "." in key and key.split(".", 1)[0] in GROUPS and not arg.startswith("+"):
            keys[key.split(".", 1)[0]].append(key.split(".", 1)[1])
        elif "." not in key and "/" not in key and key not in top_keys and not arg.startswith("+"):
            close = difflib.get_close_matches(key, sorted(top_keys | set(GROUPS)), n=3, cutoff=0.5)
            hint = f" Did you mean {', '.join(close)}?" if close else ""
            raise MetaoptError(f"unknown setting {key!r}.{hint} Settings: {', '.join(sorted(top_keys | set(GROUPS)))}")
    for group, params in keys.items():
        names = chosen.get(group) or [config_variants(group).get(_default_choice(group), _default_choice(group))]
        for name in names:
            cls = GROUPS[group].get(name)
            valid = [p for p in inspect.signature(cls).parameters if p not in ("args", "kwargs")]
            for param in params:
                top = param.split(".", 1)[0]
                if top not in valid and top != "name":
                    close = difflib.get_close_matches(top, valid, n=3, cutoff=0.5)
                    hint = f" Did you mean {', '.join(close)}?" if close else ""
                    raise MetaoptError(
                        f"{group} {name!r} has no parameter {top!r}.{hint} Its parameters: {', '.join(valid)}"
                    )


# -- configs for plugins without a YAML file ---------------------------------------------
def _primitive(value: Any) -> bool:
    if isinstance(value, list | tuple):
        return all(_primitive(v) for v in value)
    return value is None or isinstance(value, bool | int | float | str)


def register_generated_configs() -> None:
    """Store a config node ``{name, **defaults}`` for every plugin that has no YAML file."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    conf = config_dir()
    for group, registry in GROUPS.items():
        have = {p.stem for p in (conf / group).glob("*.yaml")}
        for name in registry.names():
            if name in have:
                continue
            params = inspect.signature(registry.get(name)).parameters.values()
            node: dict[str, Any] = {"name": name}
            for p in params:
                if p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
                    continue
                default = None if p.default is inspect.Parameter.empty else p.default
                node[p.name] = list(default) if isinstance(default, tuple) else default
                if not _primitive(default):
                    node[p.name] = None
            cs.store(group=group, name=name, node=node)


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
def _task(cfg: Any) -> None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from metaopt.job import already_done, run_job_guarded

    hc = HydraConfig.get()
    outdir = Path(hc.runtime.output_dir)
    config = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(config, dict)
    multirun = hc.mode == RunMode.MULTIRUN
    if config.get("job_timeout") == "auto":  # a sweep must survive a hanging job; a single run need not fork
        config["job_timeout"] = SWEEP_JOB_TIMEOUT if multirun else None
    if already_done(outdir, config):  # type: ignore[arg-type]
        print(f"skipped: {outdir} already holds this job's result")
        return
    try:
        record = run_job_guarded(config, outdir, raise_user_errors=not multirun, brief=multirun)  # type: ignore[arg-type]
    except MetaoptError as exc:
        _remove_if_only_hydra_files(outdir)
        _fail(str(exc))
        return
    if not multirun and not record.ok:
        raise SystemExit(1)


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
        check_arguments(args)
        register_generated_configs()
        conf = config_dir()
    except MetaoptError as exc:
        _fail(str(exc))
        return

    import hydra

    sys.argv = [sys.argv[0], *args]
    hydra.main(config_path=str(conf), config_name="config", version_base="1.3")(_task)()
