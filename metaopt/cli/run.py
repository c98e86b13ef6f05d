"""``python -m metaopt``: the entry point that reads the command line, checks it, and hands a run
or a sweep to Hydra (Hydra's other commands and flags go through ``hydra.main`` as they are)."""

from __future__ import annotations

import sys
from typing import Any

from metaopt import __version__
from metaopt.cli import hydra_door
from metaopt.cli.app import hydra_app, run_hydra
from metaopt.cli.check import check_command, with_metaopt_sweeper
from metaopt.cli.completion import shell_completion
from metaopt.cli.help import help_text, list_plugins
from metaopt.cli.task import task
from metaopt.configs import config_dir
from metaopt.errors import MetaoptError, fail


def main(argv: list[str] | None = None) -> None:
    """Console entry point (``metaopt`` and ``python -m metaopt``)."""
    args = sys.argv[1:] if argv is None else argv
    try:
        if args[:1] in (["list"], ["--list"]):
            print(list_plugins())
            return
        if "--version" in args:
            print(f"metaopt {__version__}")
            return
        if not hydra_door.available("arguments"):
            return _hydra_main(args, shell_completion_of=None)
        parsed = hydra_door.parse_arguments(args)
        if parsed.help:
            print(help_text(parsed), end="")
            return
        if run_or_sweep(parsed) and hydra_door.available("app"):
            # one Hydra for the check and the run: the run reuses the check's composition
            with hydra_app(parsed, note_run_dir_of_run=True) as app:
                checked = with_metaopt_sweeper(check_command(args, app))  # registers the generated configs too
                sys.argv = [sys.argv[0], *checked.argv]
                run_hydra(app, hydra_door.parse_arguments(checked.argv), checked.config_mode, checked.multirun)
            return
        checked = with_metaopt_sweeper(check_command(args))
    except MetaoptError as exc:
        fail(str(exc))
    _hydra_main(checked.argv, shell_completion_of=parsed.overrides if parsed.shell_completion else None)


def _hydra_main(argv: list[str], shell_completion_of: list[str] | None) -> None:
    """``hydra.main`` on metaopt's configs and task, as Hydra runs any app."""
    import hydra

    from metaopt.cli.generated import register_generated_configs

    register_generated_configs()
    sys.argv = [sys.argv[0], *argv]
    run = hydra.main(config_path=str(config_dir()), config_name="config", version_base="1.3")(task)
    if shell_completion_of is not None:
        shell_completion(run, shell_completion_of)
    else:
        run()


def run_or_sweep(args: Any) -> bool:
    """A run or a sweep, none of Hydra's other commands or flags (those go through ``hydra.main``)."""
    return not (
        args.cfg
        or args.info
        or args.shell_completion
        or args.hydra_help
        or args.resolve
        or args.config_path is not None
        or args.experimental_rerun is not None
    )
