"""conf/: every composed problem and optimizer config is its constructor's defaults, except what a YAML
file deliberately changes; the YAML files repeat no default (they are generated from the signature)."""

import inspect

import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from metaopt.cli.generated import GROUPS, register_generated_configs
from metaopt.configs import config_dir


def constructor_defaults(cls: type) -> dict:
    """What a config must hold for ``cls``: each keyword's default (null if none, or if no YAML value)."""
    out = {}
    for p in inspect.signature(cls).parameters.values():
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        value = None if p.default is p.empty else p.default
        value = list(value) if isinstance(value, tuple) else value
        out[p.name] = value if yaml.safe_load(yaml.safe_dump(value)) == value else None
    return out


def yaml_file(group: str, option: str) -> dict | None:
    path = config_dir() / group / f"{option}.yaml"
    return yaml.safe_load(path.read_text()) if path.is_file() else None


def all_options() -> list[tuple[str, str]]:
    """Every config a user can choose: each YAML file (variants included) and each registered plugin."""
    out = set()
    for group, registry in GROUPS.items():
        out |= {(group, p.stem) for p in (config_dir() / group).glob("*.yaml")}
        out |= {(group, name) for name in registry.names()}
    return sorted(out)


@pytest.fixture(scope="module")
def composed():
    register_generated_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        yield lambda group, option: OmegaConf.to_container(compose("config", overrides=[f"{group}={option}"])[group])
    GlobalHydra.instance().clear()


@pytest.mark.parametrize(("group", "option"), all_options(), ids=lambda v: v)
def test_composed_config_is_the_constructor_defaults_but_for_what_the_yaml_changes(composed, group, option):
    node = yaml_file(group, option) or {"name": option}
    name = node["name"]
    changed = {k: v for k, v in node.items() if k not in ("defaults", "name")}
    defaults = constructor_defaults(GROUPS[group].get(name))
    config = composed(group, option)
    assert config == {"name": name, **defaults, **changed}
    built = GROUPS[group].create(config.pop("name"), **config)  # what a job does with it
    assert type(built) is GROUPS[group].get(name)


PLUGIN_YAMLS = [path for group in GROUPS for path in sorted((config_dir() / group).glob("*.yaml"))]


@pytest.mark.parametrize("path", PLUGIN_YAMLS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_yaml_files_extend_the_signature_and_carry_only_differences(path):
    group = path.parent.name
    node = yaml.safe_load(path.read_text())
    name = node.pop("name")
    assert node.pop("defaults") == [f"/signature/{group}/{name}@_here_", "_self_"]
    defaults = constructor_defaults(GROUPS[group].get(name))
    assert set(node) <= set(defaults), f"{path.name} sets keys its constructor does not take"
    same = sorted(k for k, v in node.items() if v == defaults[k])
    assert not same, f"{path.name} repeats the constructor's defaults of {same}"


def test_a_changed_signature_reaches_the_composed_config_without_a_yaml_edit(monkeypatch):
    """The defaults are read from ``inspect.signature`` at start-up (``__signature__`` honoured)."""
    cls = GROUPS["problem"].get("imu_accel")
    sig = inspect.signature(cls)
    extra = inspect.Parameter("new_option", inspect.Parameter.KEYWORD_ONLY, default="m/s^2")
    changed = [p.replace(default="all") if p.name == "samples" else p for p in sig.parameters.values()]
    monkeypatch.setattr(cls, "__signature__", sig.replace(parameters=[*changed, extra]), raising=False)
    try:
        register_generated_configs()
        GlobalHydra.instance().clear()
        with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
            cfg = compose("config", overrides=["problem=imu_accel_tri9", "problem.new_option=g"]).problem
    finally:
        monkeypatch.undo()
        register_generated_configs()
        GlobalHydra.instance().clear()
    assert cfg.new_option == "g" and cfg.samples == "all" and cfg.model == "tri9"
