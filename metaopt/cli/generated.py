"""The plugins' configs generated from their constructors' signatures into Hydra's ConfigStore."""

from __future__ import annotations

import inspect
from typing import Any

from metaopt.configs import SIGNATURE_GROUP, config_dir
from metaopt.registry import optimizers, problems

GROUPS = {"problem": problems, "optimizer": optimizers}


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

    from metaopt.cli.hydra_door import share_config_store

    share_config_store()
    cs = ConfigStore.instance()
    conf = config_dir()
    for group, registry in GROUPS.items():
        have = {p.stem for p in (conf / group).glob("*.yaml")}
        for name in registry.names():
            node = signature_config(group, name)
            cs.store(group=f"{SIGNATURE_GROUP}/{group}", name=name, node=node)
            if name not in have:
                cs.store(group=group, name=name, node=node)
