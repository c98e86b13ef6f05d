"""What metaopt says of itself: ``--help`` (how to run it, its problems, optimizers, experiments
and settings, where its configs are) and ``list`` (every registered plugin, described)."""

from __future__ import annotations

import re
import sys
import textwrap
from pathlib import Path
from typing import Any

from metaopt import __version__
from metaopt.cli.app import hydra_loader
from metaopt.cli.generated import GROUPS
from metaopt.cli.hydra_door import config_repository
from metaopt.cli.overrides import group_options
from metaopt.configs import config_dir


def list_plugins() -> str:
    """``list``: every registered problem and optimizer, the config variants of them (``problem=imu_accel_tri9``,
    a plugin with parameters set) and the experiments, each with its first line of description."""
    lines = []
    for group, registry in GROUPS.items():
        lines.append(f"{group}s:")
        names = set(registry.names())
        for name in registry.names():
            cls = registry.get(name)
            doc = (getattr(cls, "description", "") or (cls.__doc__ or "")).strip().split("\n")[0]
            lines.append(f"  {name:<22} {doc}")
        variants = {f.stem: f for f in sorted((config_dir() / group).glob("*.yaml")) if f.stem not in names}
        if variants:
            lines.append(f"{group} configs (a {group} with its parameters set, {group}=NAME):")
            lines += [f"  {name:<22} {_first_comment(f)}" for name, f in variants.items()]
    lines.append("experiments (prepared sweeps, experiment=NAME):")
    lines += [f"  {f.stem:<22} {_first_comment(f)}" for f in sorted((config_dir() / "experiment").glob("*.yaml"))]
    return "\n".join(lines)


def _first_comment(path: Path, width: int = 100) -> str:
    """The first line of a config file's leading comment (not ``# @package``), shortened to ``width``."""
    for text in path.read_text().splitlines():
        if not text.startswith("#"):
            break
        line = text.lstrip("#").strip()
        if line and not line.startswith("@package"):
            return line if len(line) <= width else line[: width - 3].rsplit(" ", 1)[0] + " ..."
    return ""


def fix_hydra_help(text: str) -> str:
    """Hydra's ``--hydra-help`` as it holds for metaopt: ``--version`` shows metaopt's version (Hydra's is the
    help's first line), and completion is installed for the command the user typed, not ``python .../__main__.py``."""
    text = text.replace("--version : Show Hydra's version and exit", "--version : Show metaopt's version and exit")
    return re.sub(r"python \S*metaopt" + "/__main__\\.py", _program(), text)  # split: not a repository path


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

    prog = _program()
    with hydra_loader(args) as loader:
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
  {prog} list                                                 problems, optimizers, their configs, experiments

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
