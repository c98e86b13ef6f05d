"""Hydra for one command line: the app that composes, runs and sweeps (through
:mod:`metaopt.cli.hydra_door`), with metaopt's configs on its search path."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

from metaopt.cli import hydra_door
from metaopt.cli.task import note_run_dir, note_sweep_dir, task
from metaopt.configs import config_dir
from metaopt.errors import MetaoptError
from metaopt.outcome import SweepWatch, sweep_dir_of

if TYPE_CHECKING:
    from hydra.core.config_loader import ConfigLoader


@contextlib.contextmanager
def hydra_app(args: Any, note_run_dir_of_run: bool = False) -> Iterator[Any]:
    """Hydra with the search path ``hydra.main`` builds: metaopt's configs, and the directory of
    ``--config-dir`` before the generated ones (as Hydra adds it). With ``note_run_dir_of_run``, the
    config it composes for a single run is handed to :func:`metaopt.cli.task.note_run_dir` before
    the run directory is created, a sweep's to :func:`metaopt.cli.task.note_sweep_dir`.
    Without the door's ``app`` feature, Hydra's public
    ``initialize_config_dir`` (for the checks; the run then goes through ``hydra.main``)."""
    from hydra import initialize_config_dir, version
    from hydra.core.global_hydra import GlobalHydra

    extra = None
    if args.config_dir is not None:
        extra = os.path.abspath(args.config_dir)
        if not os.path.isdir(extra):
            raise MetaoptError(f"--config-dir {args.config_dir}: no such directory ({extra})")
    version.setbase("1.3")
    GlobalHydra.instance().clear()
    try:
        if hydra_door.available("app"):
            yield hydra_door.create_app(
                str(config_dir()),
                extra,
                note_run_dir if note_run_dir_of_run else None,
                note_sweep_dir if note_run_dir_of_run else None,
            )
        else:
            with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3", job_name="cli"):
                yield SimpleNamespace(config_loader=GlobalHydra.instance().config_loader(), public=True)
    finally:
        GlobalHydra.instance().clear()


@contextlib.contextmanager
def hydra_loader(args: Any) -> Iterator[ConfigLoader]:
    """The config loader of :func:`hydra_app`."""
    with hydra_app(args) as app:
        yield app.config_loader


def run_overrides(args: Any, config_mode: str | None, multirun: bool) -> list[str]:
    """The overrides Hydra composes a run or a sweep with: the command line's, and ``hydra.mode``
    when the config does not set the mode it runs in (as Hydra's ``_run_app`` adds it)."""
    mode = "MULTIRUN" if multirun else "RUN"
    return [*args.overrides, f"hydra.mode={mode}"] if config_mode != mode else list(args.overrides)


def run_hydra(app: Any, args: Any, config_mode: str | None, multirun: bool) -> Any:
    """What ``hydra.main`` does for a run or a sweep, without its extra composition to learn the
    mode (the argument check knows it); a sweep returns what its sweeper returned."""
    overrides = run_overrides(args, config_mode, multirun)
    config_name = args.config_name or "config"
    if multirun:  # the sweep's outcome is decided from its jobs' records, whether the report runs or not
        watch = SweepWatch(lambda: sweep_dir_of(getattr(app, "multirun_config", None)))
        returns = hydra_door.run_and_report(
            lambda: app.multirun(config_name=config_name, task_function=task, overrides=overrides)
        )
        watch.finish(returns)  # a failed job: "N of M jobs failed ..." on stderr, exit 1
        return returns
    return hydra_door.run_and_report(lambda: app.run(config_name=config_name, task_function=task, overrides=overrides))
