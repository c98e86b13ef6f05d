"""Hydra's shell completion (``-sc install=bash``, ``-sc query=bash``, ``-sc uninstall=bash``), for
``python -m metaopt`` too, answered from a cache (:mod:`.completion_cache`) so that a TAB does not start Hydra."""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from metaopt.cli import completion_cache
from metaopt.configs import SIGNATURE_GROUP, config_dir
from metaopt.progress import Progress

_MODULE_LINE = re.compile(r"^\s*(\S*/)?python[\w.]*\s+-m\s+metaopt(?=\s|$)")
_BASH_PYTHON_BRANCH = '    if [ "${words[0]}" == "python" ]; then\n'
_BASH_MODULE_BRANCH = (
    '    if [[ "${words[0]}" == *python* && "${words[1]}" == "-m" && "${words[2]}" == "metaopt" ]]; then\n'
    '        helper="${words[0]} -m metaopt"\n'
    '    elif [ "${words[0]}" == "python" ]; then\n'
)
_BASH_QUERY = "choices=$( COMP_POINT=$COMP_POINT COMP_LINE=$COMP_LINE $helper -sc query=bash)"
# Hydra's own groups a command line may choose (they change the candidates of the words after them)
_HYDRA_GROUPS = ("callbacks", "env", "help", "hydra_help", "hydra_logging", "job_logging", "launcher", "output")
WARM_STEMS = ("", "problem=", "optimizer=", "experiment=", "hydra/launcher=", "hydra/sweeper=")
"""The stems ``-sc install=bash`` asks Hydra for at once, so that the first TABs are answered from the cache."""


def config_groups() -> list[str]:
    """The config groups a command line can choose: metaopt's (its config directories) and Hydra's."""
    root = config_dir()
    mine = {str(p.relative_to(root)) for p in root.rglob("*") if p.is_dir()}
    mine = {g for g in mine if not g.startswith(SIGNATURE_GROUP) and g != "experiment/paper_cell"}
    return sorted(mine | {f"hydra/{g}" for g in (*_HYDRA_GROUPS, "sweeper")})


def _offered(text: str) -> str:
    """A query's answer without the generated ``signature/`` configs."""
    return " ".join(w for w in text.split() if not w.lstrip("+~").startswith(f"{SIGNATURE_GROUP}/")) + "\n"


def _fast_query() -> str:
    """The installed function's query: the cache script, by path, asking Hydra only on a miss."""
    script = shlex.quote(str(Path(completion_cache.__file__).resolve()))
    args = " ".join(shlex.quote(a) for a in (str(config_dir()), *config_groups()))
    python = shlex.quote(sys.executable)
    return f"choices=$( COMP_POINT=$COMP_POINT COMP_LINE=$COMP_LINE {python} {script} {args} -- $helper)"


def _uninstall_lines(program: str) -> str:
    """What undoes the install: the completion rule for ``program`` too (Hydra's uninstall leaves it)."""
    return f"complete -r {shlex.quote(program)} 2> /dev/null\nunset -f hydra_bash_completion 2> /dev/null\n"


def _query(run: Callable[[], Any], line: str) -> str:
    """Hydra's answer to a query for ``line`` (``metaopt ...``), in this process."""
    from hydra.core.global_hydra import GlobalHydra

    os.environ["COMP_LINE"], os.environ["COMP_POINT"] = line, str(len(line))
    argv, sys.argv = sys.argv, [sys.argv[0], "-sc", "query=bash"]
    out = io.StringIO()
    try:
        GlobalHydra.instance().clear()
        with contextlib.redirect_stdout(out):
            run()
    finally:
        sys.argv = argv
        GlobalHydra.instance().clear()
    return _offered(out.getvalue())


def shell_completion(run: Callable[[], Any], overrides: list[str]) -> None:
    """Hydra's shell completion (``-sc install=bash``, ``-sc query=bash``), for ``python -m metaopt``
    too: the installed function also completes ``python -m metaopt ...``, whose command line a query
    reads as ``metaopt ...``, and asks the cache first; the generated ``signature/`` configs are not
    offered; uninstall removes the completion rule too."""
    query = any(o.startswith("query=") for o in overrides)
    install = any(o == "install=bash" for o in overrides)
    uninstall = any(o == "uninstall=bash" for o in overrides)
    if query and "COMP_LINE" in os.environ:
        os.environ["COMP_LINE"] = _MODULE_LINE.sub("metaopt", os.environ["COMP_LINE"], count=1)
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            run()
    finally:
        text = out.getvalue()
        if query:
            text = _offered(text)
        else:
            text = text.replace(_BASH_PYTHON_BRANCH, _BASH_MODULE_BRANCH, 1)
            if install:
                text = text.replace(_BASH_QUERY, _fast_query(), 1)
            if uninstall:
                program = "python" if sys.argv[0].endswith(".py") else os.path.basename(sys.argv[0])
                text = _uninstall_lines(program) + text
        sys.stdout.write(text)
    if install:  # the first TABs from the cache too: every group's options, every plugin's parameters
        from metaopt.cli.generated import GROUPS

        groups = config_groups()
        lines = [f"metaopt {stem}" for stem in WARM_STEMS]
        for group, registry in GROUPS.items():
            names = set(registry.names()) | {p.stem for p in (config_dir() / group).glob("*.yaml")}
            lines += [f"metaopt {group}={name} {group}." for name in sorted(names)]
        progress = Progress("tab completion: asking Hydra once", len(lines))  # on stderr: eval shows it
        for line in lines:
            completion_cache.remember(str(config_dir()), groups, line, _query(run, line))
            progress.step()
        progress.close()
