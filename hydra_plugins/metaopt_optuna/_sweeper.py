"""``hydra/sweeper=metaopt_optuna``: a Hydra sweeper on optuna's ask-and-tell API, its study kept in sqlite.

Each batch: ``n_jobs`` trials are asked of the study (:meth:`optuna.study.Study.ask`, the search
space given as its ``fixed_distributions``), launched as one batch of jobs by the configured
``hydra/launcher`` (a trial is one job: :mod:`metaopt.tuning`), and their scores told. The study
lives in ``<hydra.sweep.dir>/study.db`` (``optuna-dashboard sqlite:///<that path>`` opens it), so
a run that is killed resumes with the same command:

- a finished trial (complete, or failed by its own runs) is kept and counts toward ``n_trials``;
- a trial that was running when the run was cut (Ctrl-C, SIGTERM, ``kill -9``: left running in
  the study) is marked failed, without the ``failure`` attribute a real failure has, and its
  parameters are enqueued as a new trial (``redo_of``), which reuses the runs the cut trial
  finished (same directory, :func:`metaopt.job.already_done`).

``n_trials`` is the study's total, over every run of the command; ``timeout`` (seconds) stops this
run from asking for more trials once a batch ends past it (as optuna's ``optimize(timeout=)``, read
after each batch: a run runs one batch at least). A TPE sampler's seed is offset by
the number of trials the study already holds, so a resumed study does not propose its first
random trials again. The sweep directory is locked for the whole run (:func:`metaopt.run_dir.lock`):
two runs never share a study.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override, Transformer
from hydra.core.plugins import Plugins
from hydra.core.utils import JobStatus
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

from metaopt.errors import MetaoptError, cut_by_ctrl_c, fail
from metaopt.result import write_atomic
from metaopt.tuning import require_optuna

STUDY_FILE = "study.db"
RESULTS_FILE = "optimization_results.yaml"
FAILURE = "failure"  # user attribute of a trial that failed by itself (a cut trial has none: it is redone)
REDO_OF = "redo_of"  # user attribute of a trial enqueued to redo a cut one: that trial's number
DIR = "dir"  # user attribute: the trial's job directory, relative to the sweep directory
DIRECTIONS = ("minimize", "maximize")


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C during a study: the command line prints its message (how many trials are saved, how to go on)."""


def distribution(o: Override) -> Any:
    """The optuna distribution of a sweep override in the grammar of Hydra's optuna sweeper:
    ``interval(a, b)`` (float; ``int(interval(...))`` integer; ``tag(log, ...)`` log-uniform),
    ``range(a, b[, step])`` (its values' bounds and step), ``choice(...)`` (categorical)."""
    dists = require_optuna().distributions  # optuna >= 4's (an older optuna is refused, in one line)
    CategoricalDistribution, FloatDistribution, IntDistribution = (
        dists.CategoricalDistribution,
        dists.FloatDistribution,
        dists.IntDistribution,
    )
    value: Any = o.value()
    try:
        if o.is_choice_sweep() or (o.is_range_sweep() and value.shuffle):
            choices = list(o.sweep_iterator(transformer=Transformer.encode))
            scalars = [c for c in choices if c is None or isinstance(c, str | int | float)]
            if len(scalars) != len(choices):
                raise ValueError("a choice for optuna holds numbers, strings, booleans or null, not lists or mappings")
            return CategoricalDistribution(scalars)
        if o.is_range_sweep():
            values: list[Any] = list(o.sweep_iterator())
            if not values:
                raise ValueError("the range holds no value")
            low, high, step = min(values), max(values), abs(value.step)
            if all(isinstance(v, int) for v in (*values, value.step)):
                return IntDistribution(int(low), int(high), step=int(step))
            return FloatDistribution(float(low), float(high), step=float(step))
        if o.is_interval_sweep():
            log = "log" in value.tags
            if isinstance(value.start, int) and isinstance(value.end, int):
                return IntDistribution(value.start, value.end, log=log)
            return FloatDistribution(float(value.start), float(value.end), log=log)
    except ValueError as exc:
        raise MetaoptError(f"{o.input_line}: {exc}") from None
    raise MetaoptError(f"{o.input_line}: the tuning sweeper takes interval(...), range(...) or choice(...)")


def search_space(lines: Sequence[str]) -> tuple[dict[str, Any], list[str]]:
    """(parameter -> distribution, the fixed overrides) of ``lines``, the sweeper's ``params`` then the
    command line's overrides; a later override of a key replaces an earlier one."""
    by_key: dict[str, Override] = {}
    for o in OverridesParser.create().parse_overrides(list(lines)):
        by_key.pop(o.get_key_element(), None)
        by_key[o.get_key_element()] = o
    space = {k: distribution(o) for k, o in by_key.items() if o.is_sweep_override()}
    fixed = [str(o.input_line) for o in by_key.values() if not o.is_sweep_override()]
    return space, fixed


def counted(trial: Any) -> bool:
    """Whether a trial is one of the study's ``n_trials``: complete, or failed by itself (not cut)."""
    from optuna.trial import TrialState

    return trial.state == TrialState.COMPLETE or (trial.state == TrialState.FAIL and FAILURE in trial.user_attrs)


def redo_cut_trials(study: Any) -> int:
    """Mark the trials left running (by a kill) failed, and enqueue the parameters of every cut trial
    not yet redone (a trial cut before it had its parameters is only marked); returns how many were enqueued."""
    from optuna.trial import TrialState

    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study.tell(t.number, state=TrialState.FAIL)
    trials = study.get_trials(deepcopy=False)
    redone = {t.user_attrs[REDO_OF] for t in trials if REDO_OF in t.user_attrs}
    cut = [t for t in trials if t.state == TrialState.FAIL and FAILURE not in t.user_attrs]
    todo = [t for t in cut if t.number not in redone and t.params]  # one cut while it was asked ran nothing
    for t in todo:
        study.enqueue_trial(dict(t.params), user_attrs={REDO_OF: t.number})
    return len(todo)


def check_settings(n_trials: Any, n_jobs: Any, timeout: Any, direction: Any, study_name: Any) -> None:
    """Refuse a bad study setting in one line (the command line's check calls it before Hydra starts)."""

    def positive_int(key: str, v: Any) -> None:
        if not isinstance(v, int) or isinstance(v, bool) or v < 1:
            raise MetaoptError(f"hydra.sweeper.{key} must be a positive integer, got {v!r}")

    positive_int("n_trials", n_trials)
    positive_int("n_jobs", n_jobs)
    t = timeout
    if t is not None and (isinstance(t, bool) or not isinstance(t, int | float) or not t > 0 or math.isinf(t)):
        raise MetaoptError(f"hydra.sweeper.timeout must be a positive number of seconds or null, got {t!r}")
    if direction not in DIRECTIONS:
        raise MetaoptError(f"hydra.sweeper.direction must be minimize or maximize, got {direction!r}")
    if not isinstance(study_name, str) or not study_name:
        raise MetaoptError(f"hydra.sweeper.study_name must be a name, got {study_name!r}")


def override_line(name: str, value: Any) -> str:
    return f"{name}={value!r}" if isinstance(value, float) else f"{name}={value}"


class OptunaSweeper(Sweeper):
    """See the module's docstring; the settings are :class:`hydra_plugins.metaopt_optuna.config.OptunaSweeperConf`'s."""

    def __init__(
        self,
        study_name: str = "metaopt",
        direction: str = "minimize",
        n_trials: int = 20,
        timeout: float | None = None,
        n_jobs: int = 1,
        sampler: Any = None,
        params: Any = None,
    ) -> None:
        self.study_name = study_name
        self.direction = direction
        self.n_trials = n_trials
        self.timeout = timeout
        self.n_jobs = n_jobs
        self.sampler = sampler
        self.params = params

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.config: Any = config
        self.hydra_context: Any = hydra_context
        self.launcher: Any = Plugins.instance().instantiate_launcher(
            config=config, hydra_context=hydra_context, task_function=task_function
        )
        self.sweep_dir = Path(str(config.hydra.sweep.dir))

    def _check(self) -> None:
        check_settings(self.n_trials, self.n_jobs, self.timeout, self.direction, self.study_name)

    def _sampler(self, n_before: int) -> Any:
        """The configured sampler; a seed offset by the trials the study holds (see the module's docstring)."""
        from hydra.utils import instantiate

        node: Any = self.sampler or {"_target_": "optuna.samplers.TPESampler", "seed": 0}
        conf = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else dict(node)
        assert isinstance(conf, dict)
        if conf.get("seed") is not None and n_before:
            conf["seed"] = int(conf["seed"]) + n_before
        try:
            return instantiate(conf)
        except Exception as exc:
            cause = exc.__cause__ or exc
            raise MetaoptError(f"hydra.sweeper.sampler: cannot make {conf.get('_target_')!r}: {cause}") from None

    def _open_study(self, optuna: Any) -> Any:
        self.sweep_dir.mkdir(parents=True, exist_ok=True)
        # the sweep's config, as Hydra's basic sweeper saves it: what marks the directory as a sweep's
        write_atomic(self.sweep_dir / "multirun.yaml", OmegaConf.to_yaml(self.config))
        self.storage = f"sqlite:///{(self.sweep_dir / STUDY_FILE).resolve()}"
        study = optuna.create_study(
            storage=self.storage, study_name=self.study_name, direction=self.direction, load_if_exists=True
        )
        if study.direction.name.lower() != self.direction:
            raise MetaoptError(
                f"the study {self.study_name} in {self.sweep_dir / STUDY_FILE} was made to "
                f"{study.direction.name.lower()}, not to {self.direction}: choose another hydra.sweep.dir"
            )
        study.sampler = self._sampler(len(study.get_trials(deepcopy=False)))
        return study

    # -- the sweep --------------------------------------------------------------------------------
    def sweep(self, arguments: list[str]) -> Any:
        try:
            optuna = require_optuna()
            self._check()
            params: Any = OmegaConf.to_container(self.params) if OmegaConf.is_config(self.params) else self.params
            space, fixed = search_space([*(f"{k!s}={v!s}" for k, v in (params or {}).items()), *arguments])
            if not space:
                raise MetaoptError(
                    "nothing to tune: give hydra.sweeper.params a search space, e.g. "
                    "'optimizer.strength=tag(log, interval(1e-4, 100))'"
                )
            optuna.logging.set_verbosity(optuna.logging.WARNING)  # one line per trial is ours (_told)
            study = self._open_study(optuna)
        except MetaoptError as exc:
            fail(str(exc))
        redo_cut_trials(study)
        done = sum(counted(t) for t in study.get_trials(deepcopy=False))
        redo = len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,)))
        db = self.sweep_dir / STUDY_FILE
        if done or redo:
            print(
                f"tuning: resuming study {self.study_name} ({db}): {done} of {self.n_trials} trials done"
                + (f"; {redo} cut trial(s) asked again first" if redo else ""),
                flush=True,
            )
        returns: list[Any] = []
        start = time.monotonic()
        self.ran = 0
        job_idx = len(study.get_trials(deepcopy=False))
        try:
            while done < self.n_trials:
                asked = [study.ask(fixed_distributions=space) for _ in range(min(self.n_jobs, self.n_trials - done))]
                batch = [tuple([*(override_line(k, v) for k, v in t.params.items()), *fixed]) for t in asked]
                self._claim(batch)
                rets = self.launcher.launch(batch, initial_job_idx=job_idx)
                job_idx += len(rets)
                for trial, ret in zip(asked, rets, strict=True):
                    self._tell(study, trial, ret)
                self.ran += len(asked)  # the time to go is per batch: its trials ran side by side
                for i, trial in enumerate(asked, start=done + 1):
                    self._told(study, trial, i, done + len(asked), start)
                done += len(asked)
                returns.append(rets)
                self._write_results(study)
                # as optuna's optimize(timeout=): read after each batch, so a run runs one batch at least
                if self.timeout is not None and done < self.n_trials and time.monotonic() - start >= self.timeout:
                    print(
                        f"tuning: hydra.sweeper.timeout={self.timeout:g} s reached with {done} of {self.n_trials} "
                        "trials; the same command goes on",
                        flush=True,
                    )
                    break
        except BaseException as exc:
            if not cut_by_ctrl_c(exc):
                raise
            redo_cut_trials(study)  # the trials running are cut: their parameters are asked first next time
            self._write_results(study)
            kept = sum(counted(t) for t in study.get_trials(deepcopy=False))
            raise StudyInterrupted(
                f"interrupted (Ctrl-C): {kept} of {self.n_trials} trials of study {self.study_name} are saved in "
                f"{db}; the same command resumes it"
            ) from None
        self._write_results(study)
        self._summary(study, done)
        return returns

    def _claim(self, batch: list[tuple[str, ...]]) -> None:
        """Each trial's directory checked before its batch runs, as metaopt's sweeper checks a sweep's jobs."""
        from hydra_plugins.metaopt_sweeper._sweeper import claim_job_dirs

        claim_job_dirs(self.hydra_context.config_loader, self.config, batch)

    def _tell(self, study: Any, trial: Any, ret: Any) -> None:
        from optuna.trial import TrialState

        try:
            trial.set_user_attr(DIR, str(Path(str(ret.hydra_cfg.hydra.runtime.output_dir)).relative_to(self.sweep_dir)))
        except Exception:  # a launcher that does not say (the trial is still told)
            pass
        value = math.nan
        if ret.status == JobStatus.COMPLETED:
            try:
                value = float(ret.return_value)
            except (TypeError, ValueError):
                value = math.nan
        if math.isfinite(value):
            study.tell(trial, value)
            return
        why = "the job failed" if ret.status != JobStatus.COMPLETED else "a run of the trial failed (score nan)"
        trial.set_user_attr(FAILURE, why)
        study.tell(trial, state=TrialState.FAIL)

    def _told(self, study: Any, trial: Any, k: int, done: int, start: float) -> None:
        """The line of the ``k``-th trial of the study; ``done``: how many the study holds after its batch."""
        t = study.get_trials(deepcopy=False)[trial.number]
        shown = "failed" if t.value is None else f"score {t.value:.6g}"
        try:
            best = f"best {study.best_value:.6g} (trial {study.best_trial.number})"
        except ValueError:
            best = "no trial complete yet"
        elapsed = time.monotonic() - start
        left = (self.n_trials - done) * elapsed / self.ran
        print(
            f"tuning: trial {k}/{self.n_trials} (#{trial.number}): {shown}; {best}; "
            f"{elapsed:.0f} s, about {left:.0f} s to go",
            flush=True,
        )

    def _write_results(self, study: Any) -> None:
        """``optimization_results.yaml``: the best trial and every counted one, for the report and scripts."""
        trials = [t for t in study.get_trials(deepcopy=False) if counted(t)]
        out: dict[str, Any] = {
            "name": "optuna",
            "study_name": self.study_name,
            "storage": self.storage,
            "direction": self.direction,
            "n_trials": len(trials),
        }
        try:
            best = study.best_trial
            out |= {"best_trial": best.number, "best_value": best.value, "best_params": dict(best.params)}
            out["best_dir"] = best.user_attrs.get(DIR)
        except ValueError:  # no complete trial
            pass
        out["trials"] = [
            {
                "number": t.number,
                "state": t.state.name.lower(),
                "value": t.value,
                "params": dict(t.params),
                "dir": t.user_attrs.get(DIR),
            }
            for t in trials
        ]
        write_atomic(self.sweep_dir / RESULTS_FILE, OmegaConf.to_yaml(OmegaConf.create(out)))

    def _summary(self, study: Any, done: int) -> None:
        try:
            best = study.best_trial
            said = f"best {best.value:.6g} (trial {best.number}: " + ", ".join(
                override_line(k, v) for k, v in best.params.items()
            )
            said += ")"
        except ValueError:
            said = "no trial completed"
        print(
            f"tuning: study {self.study_name}: {done} of {self.n_trials} trials in {self.sweep_dir / STUDY_FILE}; "
            f"{said}; this run: {self.ran}",
            flush=True,
        )


__all__ = ["OptunaSweeper", "StudyInterrupted", "check_settings", "distribution", "search_space"]
