"""``hydra/sweeper=metaopt``: Hydra's basic sweeper, whose jobs' configs are composed once per set of group choices.

Hydra composes each job's config twice: :meth:`~hydra.plugins.sweeper.Sweeper.validate_batch_is_legal`
before the launch (to refuse a bad job before any runs), then the launcher again for the job itself
(in its worker process, with joblib). A composition is mostly the defaults list and the merge of the
config files it selects (about 85 ms for metaopt's tree); the job's own values (``seed=3``) are only
applied to the merged result at its end. :class:`ReusingConfigLoader` does the first part once per
distinct set of config-group choices (and ``hydra.*`` overrides) and, for each job, applies its values
to a copy, as Hydra's own composition does (same order, same ``hydra.overrides`` and
``hydra.job.override_dirname``); a value a config refuses raises the same
:class:`~hydra.errors.ConfigCompositionException`. Every job is still validated before any runs,
and the launcher's composition of it is then a copy. A joblib worker keeps its own cache, so
composes once per set of choices too; a SLURM job (a fresh process) composes in full, as before.

``hydra.sweeper.reuse_compositions=false`` composes every job in full, twice, as Hydra's basic sweeper does.

The sweep itself is Hydra's: :class:`MetaoptSweeper` holds a ``BasicSweeper`` and hands it the
reusing loader, so nothing of Hydra's sweeper is copied here; what it needs of Hydra's internals
comes through :mod:`metaopt.cli.hydra_door`, and where that door says they are missing, the
command line keeps Hydra's basic sweeper instead.
"""

from __future__ import annotations

import copy
import logging
import pickle
import sys
import uuid
from collections import OrderedDict
from pathlib import Path
from typing import Any

from hydra.core.config_loader import ConfigLoader
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from hydra.errors import ConfigCompositionException
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, RunMode, TaskFunction
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from metaopt.cli import hydra_door

log = logging.getLogger(__name__)

MAX_CACHED = 256  # composed configs kept per process (a sweep over more sets of group choices composes again)
# (sweep token, hydra overrides, the job's group and hydra overrides) -> the config composed from them;
# per process: a joblib worker fills its own
# (pickled where it pickles: a pickle round trip copies an OmegaConf tree about 5 times faster than copy.deepcopy)
_CACHE: OrderedDict[tuple[str, tuple[str, ...], tuple[str, ...]], bytes | DictConfig] = OrderedDict()
# override line -> Hydra's parse of it: a line parses alone (OverridesParser.parse_overrides parses each in
# turn), and a sweep's jobs repeat the same lines (``problem.dim=2`` in hundreds of them)
_PARSED: dict[str, Override] = {}
MAX_PARSED = 65536
# (sweep token, config name, hydra.searchpath overrides) -> the config repository a job composes from, to tell
# group choices from values: per process too (a joblib worker gets a fresh loader with each job)
_REPOS: dict[tuple[str, str | None, tuple[str, ...]], Any] = {}
COUNTS = {"composed": 0, "reused": 0}  # load_sweep_config calls of this process, for tests and benchmarks


class ReusingConfigLoader(ConfigLoader):
    """Hydra's config loader, whose :meth:`load_sweep_config` composes the config groups of a set of
    choices once and applies each job's values to a copy; everything else is the wrapped loader's."""

    def __init__(self, inner: ConfigLoader) -> None:
        self.inner = inner
        self.token = uuid.uuid4().hex  # this sweep's entries in a process's caches

    # -- the wrapped loader's ------------------------------------------------------------------
    def load_configuration(
        self,
        config_name: str | None,
        overrides: list[str],
        run_mode: RunMode,
        from_shell: bool = True,
        validate_sweep_overrides: bool = True,
    ) -> DictConfig:
        return self.inner.load_configuration(
            config_name, overrides, run_mode, from_shell=from_shell, validate_sweep_overrides=validate_sweep_overrides
        )

    def get_search_path(self) -> Any:
        return self.inner.get_search_path()

    def get_sources(self) -> Any:
        return self.inner.get_sources()

    def list_groups(self, parent_name: str) -> Any:
        return self.inner.list_groups(parent_name)

    def get_group_options(self, *args: Any, **kwargs: Any) -> Any:
        return self.inner.get_group_options(*args, **kwargs)

    def compute_defaults_list(self, *args: Any, **kwargs: Any) -> Any:
        return self.inner.compute_defaults_list(*args, **kwargs)

    # -- a job's config ---------------------------------------------------------------------------
    def _is_group(self, config_name: str | None, parsed: list[Override], o: Override) -> bool:
        """Whether Hydra's defaults list takes ``o`` as a config-group override (else it is applied to the
        composed config), with the search path the job composes with (``hydra.searchpath`` included)."""
        search = tuple(p.input_line or "" for p in parsed if p.get_key_element() == "hydra.searchpath")
        repo = _REPOS.get((self.token, config_name, search))
        if repo is None:
            repo = hydra_door.config_repository(self.inner, config_name, list(search))
            if len(_REPOS) >= MAX_CACHED:
                _REPOS.clear()
            _REPOS[(self.token, config_name, search)] = repo
        return not isinstance(o.value(), dict) and bool(repo.group_exists(o.key_or_group))

    def load_sweep_config(self, master_config: DictConfig, sweep_overrides: list[str]) -> DictConfig:
        config_name = master_config.hydra.job.config_name
        hydra_lines = tuple(str(line) for line in master_config.hydra.overrides.hydra)
        parsed = _parse([*hydra_lines, *sweep_overrides])
        jobs = parsed[len(hydra_lines) :]
        structural = [o for o in jobs if o.is_hydra_override() or self._is_group(config_name, parsed, o)]
        taken = {id(o) for o in structural}
        values = [o for o in jobs if id(o) not in taken]
        key = (self.token, hydra_lines, tuple(str(o.input_line) for o in structural))
        base = _CACHE.get(key)
        if base is None:
            COUNTS["composed"] += 1
            base = _frozen(hydra_door.compose_sweep_config(self.inner, master_config, list(key[2])))
            _CACHE[key] = base
            while len(_CACHE) > MAX_CACHED:
                _CACHE.popitem(last=False)
        else:
            COUNTS["reused"] += 1
            _CACHE.move_to_end(key)
        cfg = _thawed(base)  # a fresh copy: the job's values are applied to it
        try:
            hydra_door.apply_job_values(values, [o for o in parsed if not o.is_hydra_override()], cfg)
        except OmegaConfBaseException as e:
            raise ConfigCompositionException().with_traceback(sys.exc_info()[2]) from e
        OmegaConf.copy_cache(from_config=master_config, to_config=cfg)
        return cfg


def _frozen(cfg: DictConfig) -> bytes | DictConfig:
    """``cfg`` pickled, or ``cfg`` itself when it does not pickle (a structured config's class that Hydra's plugin
    scan imported anew since: pickle refuses a class that is no longer the one its module holds)."""
    try:
        return pickle.dumps(cfg, pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError):
        return cfg


def _thawed(base: bytes | DictConfig) -> DictConfig:
    """A fresh copy of a config :func:`_frozen` kept."""
    if isinstance(base, bytes):
        cfg = pickle.loads(base)
        assert isinstance(cfg, DictConfig)
        return cfg
    return copy.deepcopy(base)


def _parse(lines: list[str]) -> list[Override]:
    """Hydra's ``OverridesParser.parse_overrides(lines)``, each distinct line parsed once per process (the same
    objects, the same first error: the lines parsed before are those that parsed)."""
    if len(_PARSED) > MAX_PARSED:
        _PARSED.clear()
    missing = [line for line in dict.fromkeys(lines) if line not in _PARSED]
    if missing:
        _PARSED.update(zip(missing, OverridesParser.create().parse_overrides(missing), strict=True))
    return [_PARSED[line] for line in lines]


def claim_job_dirs(loader: ConfigLoader, master_config: DictConfig, batch: Any) -> list[Path]:
    """Refuse (one line, exit 2) a batch in which a job's directory holds what that job did not write
    (:func:`metaopt.run_dir.check_job_dir`), before any of its jobs runs; return the jobs' directories
    (those known before the launch). Composing a large batch takes a while: ``composing jobs: k/N`` lines."""
    from metaopt.errors import MetaoptError, fail
    from metaopt.progress import Progress
    from metaopt.run_dir import check_job_dir

    dirs: list[Path] = []
    progress = Progress("composing jobs", len(batch))
    for overrides in batch:
        cfg = loader.load_sweep_config(master_config, list(overrides))
        progress.step()
        try:
            job_dir = Path(str(cfg.hydra.sweep.dir)) / str(cfg.hydra.sweep.subdir)
        except Exception:  # a directory only the launcher resolves
            continue
        dirs.append(job_dir)
        job = {k: v for k, v in cfg.items() if k != "hydra"}
        raw: Any = None
        config: Any = None
        try:
            node = OmegaConf.create(job)  # once: to_container reads it, raw then resolved
            raw = OmegaConf.to_container(node, resolve=False)
            config = OmegaConf.to_container(node, resolve=True)
        except Exception:
            pass
        try:
            check_job_dir(
                job_dir,
                config if isinstance(config, dict) else None,
                raw if isinstance(raw, dict) else None,
                f"the job {' '.join(overrides) or '(no overrides)'}",
            )
        except MetaoptError as exc:
            fail(str(exc))
    progress.close()
    return dirs


class MetaoptSweeper(Sweeper):
    """Hydra's basic sweeper (same jobs, same order, same batch validation: it is the one that
    sweeps) with a :class:`ReusingConfigLoader` for its validation and its launcher."""

    def __init__(
        self, max_batch_size: int | None = None, params: dict[str, str] | None = None, reuse_compositions: bool = True
    ) -> None:
        self.basic = hydra_door.basic_sweeper(max_batch_size=max_batch_size, params=params)
        self.reuse_compositions = reuse_compositions

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        loader = hydra_context.config_loader
        reuse = self.reuse_compositions and hydra_door.is_hydras_loader(loader) and hydra_door.available("sweep_reuse")
        if reuse:
            hydra_context = HydraContext(config_loader=ReusingConfigLoader(loader), callbacks=hydra_context.callbacks)
        self.basic.setup(hydra_context=hydra_context, task_function=task_function, config=config)
        context = hydra_context
        batch_dirs: list[Path] = []

        def validate_and_claim(batch: Any) -> None:
            # Hydra's validation (each job's config composed, as Sweeper.validate_batch_is_legal does), and
            # with the config it composed, each job's directory checked before any job of the batch runs
            batch_dirs[:] = claim_job_dirs(context.config_loader, config, batch)

        self.basic.validate_batch_is_legal = validate_and_claim
        launcher = self.basic.launcher
        if not getattr(launcher, "prints_progress", False):  # metaopt's SLURM launcher prints its own k/N
            launch = launcher.launch

            def launch_and_watch(job_overrides: Any, initial_job_idx: int) -> Any:
                from metaopt.progress import watch_files
                from metaopt.record import RESULT_FILE

                files: Any = [d / RESULT_FILE for d in batch_dirs]
                if len(batch_dirs) < len(job_overrides):  # a subdir only the launcher resolves (${hydra:...})
                    files = (Path(str(config.hydra.sweep.dir)), RESULT_FILE, len(job_overrides))
                with watch_files("jobs done", files):
                    return launch(job_overrides, initial_job_idx)

            launcher.launch = launch_and_watch

    def sweep(self, arguments: list[str]) -> Any:
        try:
            return self.basic.sweep(arguments)
        finally:
            log.debug(f"metaopt sweeper: job configs composed {COUNTS['composed']}, reused {COUNTS['reused']}")
