"""``python -m metaopt``: the entry point that reads the command line, checks it, and hands a run
or a sweep to Hydra (Hydra's other commands and flags go through ``hydra.main`` as they are)."""

from __future__ import annotations

import contextlib
import io
import os
import sys
from pathlib import Path
from typing import Any

from metaopt import __version__
from metaopt.cli import hydra_door
from metaopt.cli.app import hydra_app, run_hydra
from metaopt.cli.check import check_command, with_metaopt_sweeper
from metaopt.cli.completion import shell_completion
from metaopt.cli.help import fix_hydra_help, help_text, list_plugins
from metaopt.cli.overrides import quote_units
from metaopt.cli.task import MAIN_PID, task, undo_started_runs
from metaopt.configs import config_dir
from metaopt.errors import INTERRUPTED_EXIT_CODE, UNWRITABLE_EXIT_CODE, MetaoptError, fail
from metaopt.outcome import OUTCOME_CALLBACK
from metaopt.run_dir import DISK_ERRNOS, unwritable


def main(argv: list[str] | None = None) -> None:
    """Console entry point (``metaopt`` and ``python -m metaopt``): Ctrl-C and a directory that cannot be
    written end in one line (exit 130, exit 5), wherever they happen."""
    os.environ[MAIN_PID] = str(os.getpid())  # a sweep's worker knows it is one (it ends with this process)
    try:
        _main(argv)
    except KeyboardInterrupt as exc:  # a tuning study's says how many trials it saved (hydra_plugins/metaopt_optuna)
        undo_started_runs()
        print(
            str(exc) or "interrupted (Ctrl-C): finished jobs are kept; the same command runs the rest",
            file=sys.stderr,
            flush=True,
        )
        raise SystemExit(INTERRUPTED_EXIT_CODE) from None
    except OSError as exc:
        if exc.errno not in DISK_ERRNOS:
            raise
        undo_started_runs()
        where = Path(exc.filename).parent if exc.filename else Path(".")
        fail(str(unwritable(where, exc)), UNWRITABLE_EXIT_CODE)


def _main(argv: list[str] | None = None) -> None:
    args = quote_units(sys.argv[1:] if argv is None else argv)
    try:
        if args[:1] in (["list"], ["--list"]):
            print(list_plugins())
            return
        if args[:1] in (["check"], ["new-optimizer"]):
            return _plugin_command(args)
        if "--version" in args:
            print(f"metaopt {__version__}")
            return
        if not hydra_door.available("arguments"):
            return _hydra_main(args, shell_completion_of=None, multirun=bool({"-m", "--multirun"} & set(args)))
        parsed = hydra_door.parse_arguments(args)
        if parsed.multirun and (parsed.cfg or parsed.info):
            flag = "--cfg" if parsed.cfg else "--info"
            raise MetaoptError(
                f"{flag} shows one job, not a sweep: leave out -m and give each swept key one value "
                f"(e.g. problem=sphere optimizer=pso {flag} {parsed.cfg or parsed.info})"
            )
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
    completion = parsed.overrides if parsed.shell_completion else None
    sweep = checked.multirun and run_or_sweep(parsed, config_path=False)
    _hydra_main(checked.argv, shell_completion_of=completion, multirun=sweep)


def _plugin_command(args: list[str]) -> None:
    """``check TARGET`` (exit 1 when a check fails) and ``new-optimizer NAME [DIR]``."""
    from metaopt.cli import plugin

    if args[0] == "check":
        if len(args) != 2:
            raise MetaoptError("usage: check module:Class (or a registered name), e.g. check my_opt:MyOpt")
        code = plugin.check(args[1])
        if code:
            raise SystemExit(code)
        return
    if len(args) not in (2, 3):
        raise MetaoptError("usage: new-optimizer NAME [DIR], e.g. new-optimizer my_search")
    out = plugin.new_optimizer(args[1], args[2] if len(args) == 3 else ".")
    name, cls = args[1], plugin.class_name(args[1])
    print(
        f"wrote {out / (name + '.py')} and {out / 'pyproject.toml'}\n"
        f"next:  cd {out} && python -m metaopt check {name}:{cls}\n"
        f"then:  pip install -e {out} && python -m metaopt problem=sphere optimizer={name}"
    )


def _hydra_main(argv: list[str], shell_completion_of: list[str] | None, multirun: bool) -> None:
    """``hydra.main`` on metaopt's configs and task, as Hydra runs any app; a sweep gets the
    callback that decides its outcome (:class:`metaopt.analysis.callback.OutcomeCallback`)."""
    import hydra

    from metaopt.analysis.callback import OUTCOMES
    from metaopt.cli.generated import register_generated_configs

    register_generated_configs()
    sys.argv = [sys.argv[0], *argv, *([OUTCOME_CALLBACK] if multirun else [])]
    run = hydra.main(config_path=str(config_dir()), config_name="config", version_base="1.3")(task)
    if shell_completion_of is not None:
        shell_completion(run, shell_completion_of)
        return
    if "--hydra-help" in argv:
        out = io.StringIO()
        try:
            with contextlib.redirect_stdout(out):
                run()  # Hydra prints its help and exits
        finally:
            print(fix_hydra_help(out.getvalue()), end="")
        return
    run()
    failed = [o for o in OUTCOMES if o.failed]
    if failed:
        print(failed[-1].message(), file=sys.stderr)
        raise SystemExit(failed[-1].exit_code)


def run_or_sweep(args: Any, config_path: bool = True) -> bool:
    """A run or a sweep, none of Hydra's other commands or flags (those go through ``hydra.main``, as
    does ``--config-path`` unless ``config_path`` is false)."""
    return not (
        args.cfg
        or args.info
        or args.shell_completion
        or args.hydra_help
        or args.resolve
        or (config_path and args.config_path is not None)
        or args.experimental_rerun is not None
    )
