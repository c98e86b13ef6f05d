"""metaopt's config tree as files: where it is, which YAML variant configures which plugin, and
the job directory names it uses.

A *config variant* is a YAML file of a group that configures a registered plugin under another
name (``conf/problem/imu_accel_tri9.yaml`` sets ``imu_accel`` with ``model: tri9``). The
registries, the type checks and tuning read variants here; nothing in this module needs Hydra.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from metaopt.errors import MetaoptError

SIGNATURE_GROUP = "signature"  # ConfigStore group signature/<group>/<plugin>: {name, every constructor default}
MAX_DIRNAME = 200  # bytes of a job directory's name; a longer one is cut and ends in a hash


def config_dir() -> Path:
    """``metaopt/conf`` in an installed wheel, else ``conf/`` of the source tree."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "conf", here.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return candidate
    raise MetaoptError(f"cannot find metaopt's Hydra configs (looked in {here / 'conf'} and {here.parent / 'conf'})")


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


def safe_dirname(name: Any) -> str:
    """A job's sub-directory name that stays inside the sweep directory (the resolver
    ``metaopt_dirname`` of ``hydra.sweep.subdir``): path separators and ``..`` of path-valued
    overrides (``problem.data=../../acc.txt``) are replaced, and a changed or over-long name ends
    in a short hash of the original, so two jobs never share a directory."""
    text = str(name)
    safe = text.replace("/", "_").replace("\\", "_").replace("..", "__")
    if safe.startswith("."):
        safe = "_" + safe[1:]
    if safe != text or len(safe.encode()) > MAX_DIRNAME:
        digest = hashlib.sha256(text.encode()).hexdigest()[:8]
        safe = safe.encode()[: MAX_DIRNAME - 9].decode(errors="ignore") + "-" + digest
    return safe
