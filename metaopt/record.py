"""The record of one job: the :class:`Result`, the resolved config and the problem's solution report.

A :class:`RunRecord` is built once, in the job that ran (:mod:`metaopt.job`), handed to the
problem's artifact hook (:meth:`metaopt.problem.Problem.save_artifacts`) and written as
``result.json``; the report loader and the problems' table builders read it back through
:meth:`RunRecord.from_json`. The file names of a run directory are defined here only, and a
``result.json`` is validated here only (:func:`check_record_types`, called by
:meth:`RunRecord.from_dict` and by ``python -m metaopt.report`` before it loads anything).
A successful run whose artifact hook raised keeps its result and says why in ``artifact_errors``.

Solution reports are typed: a problem returns a dataclass deriving from
:class:`SolutionReport` (or a plain dict); the file holds its plain form, and
:meth:`RunRecord.solution_as` gives it back typed.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from metaopt.errors import MetaoptError
from metaopt.plain import to_plain
from metaopt.result import Result, read_history_csv, write_atomic

if TYPE_CHECKING:
    from metaopt.optimizer import Optimizer
    from metaopt.problem import Problem

RESULT_FILE = "result.json"
HISTORY_FILE = "history.csv"
STATUSES = ("ok", "failed")

_R = TypeVar("_R", bound="SolutionReport")


class SolutionReport:
    """Base of typed solution reports: a dataclass whose fields are plain values or arrays.

    ``to_dict`` leaves out fields that are None (facts that do not apply); ``from_dict``
    ignores keys it does not know and fills absent optional fields with their defaults.
    """

    def headline(self) -> str | None:
        """One line a user must read first (a calibration's verdict); None when there is nothing to say."""
        return None

    def more_headlines(self) -> tuple[str, ...]:
        """Further verdict lines printed under the headline (another sensor's: the gyroscope run's accelerometer)."""
        return ()

    def acceptable(self) -> bool | None:
        """Whether the solution is good enough by the problem's own standard; None when it has none."""
        return None

    def warnings(self) -> tuple[str, ...]:
        """Lines a user must read beside the headline (printed under it); none by default."""
        return ()

    def printable(self) -> dict[str, Any]:
        """What a printed summary shows (default: everything in :meth:`to_dict`)."""
        return self.to_dict()

    def to_dict(self) -> dict[str, Any]:
        if not dataclasses.is_dataclass(self):  # pragma: no cover - subclasses are dataclasses
            raise TypeError(f"{type(self).__name__} must be a dataclass")
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return {k: to_plain(v) for k, v in values.items() if v is not None}

    @classmethod
    def from_dict(cls: type[_R], d: Mapping[str, Any]) -> _R:
        names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        try:
            return cls(**{k: v for k, v in d.items() if k in names})
        except TypeError as exc:
            raise MetaoptError(f"not a {cls.__name__}: {exc}") from None


@dataclass(frozen=True, eq=False)
class RunRecord:
    """What one job did: ``status`` ok with a ``result``, or failed with a ``message``.

    Attributes
    ----------
    status : str
        ``"ok"`` or ``"failed"``.
    config : dict
        The resolved job config: ``problem: {name, ...}``, ``optimizer: {name, ...}``,
        ``seed``, ``budget`` and the run options.
    result : Result or None
        The run's result (None for a failed job).
    problem_info, optimizer_params : dict or None
        :meth:`Problem.info` and :meth:`Optimizer.get_params` of the objects that ran.
    solution : SolutionReport, dict or None
        The problem's report on the best point.
    artifacts : tuple of str
        File names the problem wrote beside ``result.json``.
    artifact_errors : tuple of str
        Why the problem's artifact hook failed (``"<problem>.save_artifacts: <error>"``); the
        result stands, but the job is not complete (:attr:`complete`): a sweep counts it failed
        and a re-run runs it again. Written to ``result.json`` only when there is one.
    before_polish : dict or None
        When the job polished the optimiser's result (``polish``): the optimiser's own result
        (``optimizer``, ``f``, ``x``, ``params``, ``n_evals``, ``n_iterations``, ``wall_time``,
        ``stop_reason``), the ``polish`` method, and, for a problem that judges its solutions
        (``verdict(x)``: the IMU problems), its ``verdict`` and ``headline`` at that point;
        ``result`` and ``solution`` are then the polished ones.
    message, traceback : str or None
        Why a job failed.
    """

    status: str
    config: dict[str, Any]
    result: Result | None = None
    problem_info: dict[str, Any] | None = None
    optimizer_params: dict[str, Any] | None = None
    solution: SolutionReport | dict[str, Any] | None = None
    artifacts: tuple[str, ...] = ()
    artifact_errors: tuple[str, ...] = ()
    before_polish: dict[str, Any] | None = None
    message: str | None = None
    traceback: str | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise MetaoptError(f"run record status must be one of {STATUSES}, got {self.status!r}")
        if self.status == "ok" and self.result is None:
            raise MetaoptError("a successful run record needs its result")

    # -- what every reader asks ---------------------------------------------------------------
    @property
    def ok(self) -> bool:
        """The run finished with a result (its artifacts may still have failed: :attr:`complete`)."""
        return self.status == "ok"

    @property
    def complete(self) -> bool:
        """The run finished with a result and every artifact its problem writes: a job that is done."""
        return self.ok and not self.artifact_errors

    def _name(self, group: str) -> str | None:
        node = self.config.get(group)
        name = node.get("name") if isinstance(node, Mapping) else None
        if name is None and self.result is not None:
            name = self.result.problem if group == "problem" else self.result.optimizer
        return None if name is None else str(name)

    @property
    def problem(self) -> str | None:
        """The problem's registry name."""
        return self._name("problem")

    @property
    def optimizer(self) -> str | None:
        """The optimizer's registry name."""
        return self._name("optimizer")

    @property
    def seed(self) -> int | None:
        seed = self.result.seed if self.result is not None else self.config.get("seed")
        return None if seed is None else int(seed)

    @property
    def budget(self) -> int | None:
        budget = self.result.budget if self.result is not None else self.config.get("budget")
        return None if budget is None else int(budget)

    def solution_as(self, cls: type[_R]) -> _R | None:
        """The solution report as ``cls`` (from the typed object or the file's plain dict); None without one."""
        if self.solution is None:
            return None
        if isinstance(self.solution, cls):
            return self.solution
        plain = self.solution.to_dict() if isinstance(self.solution, SolutionReport) else self.solution
        return cls.from_dict(plain)

    @classmethod
    def from_run(
        cls,
        problem: Problem,
        result: Result,
        *,
        optimizer: Optimizer | None = None,
        config: Mapping[str, Any] | None = None,
    ) -> RunRecord:
        """The record of a finished run: what the command line writes, for runs made from Python.

        ``config`` is the resolved job config; without it one is made from the result's names,
        seed and budget and the optimizer's parameters.
        """
        params = to_plain(optimizer.get_params()) if optimizer is not None else None
        if config is None:
            config = {
                "problem": {"name": result.problem or problem.name},
                "optimizer": {"name": result.optimizer, **(params or {})},
                "seed": result.seed,
                "budget": result.budget,
            }
        return cls(
            status="ok",
            config=dict(config),
            result=result,
            problem_info=to_plain(problem.info()),
            optimizer_params=params,
            solution=problem.solution_report(result.x),
        )

    def replace(self, **changes: Any) -> RunRecord:
        return dataclasses.replace(self, **changes)

    # -- the file ------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The plain layout of ``result.json`` (the result's fields at the top level)."""
        if self.result is None:
            d: dict[str, Any] = {
                "status": self.status,
                "message": self.message,
                "traceback": self.traceback,
                "problem": self.problem,
                "optimizer": self.optimizer,
                "seed": self.seed,
                "budget": self.budget,
                "config": self.config,
            }
        else:
            d = {
                **self.result.to_dict(history=False),  # the history is stored once, in history.csv
                "status": self.status,
                "message": self.message,
                "problem_info": self.problem_info,
                "optimizer_params": self.optimizer_params,
                "solution": self.solution,
                "config": self.config,
                "artifacts": list(self.artifacts),
            }
            if self.artifact_errors:
                d["artifact_errors"] = list(self.artifact_errors)
            if self.before_polish is not None:
                d["before_polish"] = self.before_polish
        return to_plain(d)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False, default=str)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, history_file: Path | None = None) -> RunRecord:
        """A record from the plain layout; a malformed one raises :class:`MetaoptError` saying what is wrong
        (field types: :func:`check_record_types`).

        A file without ``status`` (written by hand or by an old version) counts as ok when it
        holds a result. Without ``history`` in ``d``, ``history_file`` (a ``history.csv``) is read.
        """
        if not isinstance(d, Mapping):
            raise MetaoptError("a run record is a JSON object")
        check_record_types(d)
        config = d.get("config") or {}
        status = d.get("status") or ("ok" if d.get("x") is not None else "failed")
        if status == "failed":
            config = dict(config)
            for group in ("problem", "optimizer"):  # a failure written before its config was resolved
                if not isinstance(config.get(group), Mapping) and d.get(group) is not None:
                    config[group] = {"name": d[group]}
            for key in ("seed", "budget"):
                config.setdefault(key, d.get(key))
            return cls(
                status="failed",
                config=config,
                message=_opt_str(d.get("message")),
                traceback=_opt_str(d.get("traceback")),
            )
        raw = dict(d)
        if raw.get("history") is None:
            if history_file is None or not history_file.is_file():
                raise MetaoptError(f"the run's history is missing (no {HISTORY_FILE} beside it)")
            try:
                raw["history"] = read_history_csv(history_file, _opt_int(raw.get("n_evals")))
            except (OSError, ValueError, IndexError) as exc:
                raise MetaoptError(f"{history_file}: unreadable history ({exc})") from None
        try:
            result = Result.from_dict(raw)
        except (KeyError, TypeError, ValueError) as exc:
            raise MetaoptError(f"the result fields are malformed ({type(exc).__name__}: {exc})") from None
        artifacts = d.get("artifacts") or []
        artifact_errors = d.get("artifact_errors") or []
        return cls(
            status=str(status),
            config=dict(config),
            result=result,
            problem_info=d.get("problem_info"),
            optimizer_params=d.get("optimizer_params"),
            solution=d.get("solution"),
            artifacts=tuple(artifacts),
            artifact_errors=tuple(artifact_errors),
            before_polish=d.get("before_polish"),
            message=_opt_str(d.get("message")),
        )

    @classmethod
    def from_json(cls, text: str, *, history_file: Path | None = None) -> RunRecord:
        try:
            d = json.loads(text)
        except ValueError as exc:
            raise MetaoptError(f"not valid JSON ({exc})") from None
        return cls.from_dict(d, history_file=history_file)

    def save(self, outdir: str | os.PathLike[str]) -> Path:
        """Write ``outdir/history.csv`` (a successful run's improvements) and then ``outdir/result.json``,
        each atomically; return the path of ``result.json``, which marks the job done."""
        path = Path(outdir) / RESULT_FILE
        if self.result is not None:
            self.result.save_history_csv(path.with_name(HISTORY_FILE))
        write_atomic(path, self.to_json())
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RunRecord:
        """Read a ``result.json`` (or the run directory holding one); errors name the file."""
        p = Path(path)
        p = p / RESULT_FILE if p.is_dir() else p
        try:
            text = p.read_text(encoding="utf-8-sig")
        except (OSError, UnicodeDecodeError) as exc:
            raise MetaoptError(f"{p}: cannot read the run record ({exc})") from None
        try:
            return cls.from_json(text, history_file=p.with_name(HISTORY_FILE))
        except MetaoptError as exc:
            raise MetaoptError(f"{p}: {exc}") from None


# result.json fields of a successful run besides the Result's own (read from its dataclass annotations)
_RECORD_FIELDS: dict[str, Any] = {
    "status": str | None,
    "message": str | None,
    "problem_info": dict | None,
    "optimizer_params": dict | None,
    "solution": dict | None,
    "config": dict | None,
    "artifacts": list[str] | None,
    "artifact_errors": list[str] | None,
    "before_polish": dict | None,
}


@functools.cache
def _result_field_types() -> dict[str, Any]:
    from metaopt.config_types import parameter_types

    fields = {k: v for k, v in parameter_types(Result).items() if k not in ("x", "history", "notes")}
    fields["f"] = float | None  # a non-finite f is stored as null
    fields["notes"] = list[str] | None
    fields["x"] = list[float] | None
    return fields


def check_record_types(d: Mapping[str, Any]) -> None:
    """Refuse the plain layout of a ``result.json`` whose fields have the wrong types (``"n_evals": "abc"``),
    naming the field: the one validation of a record's field types, before :meth:`RunRecord.from_dict`
    reads it (and :func:`check_record_file` for a file). A failed run's record is checked for its own fields."""
    from metaopt.config_types import check_value

    if d.get("status") == "failed":
        fields = {k: v for k, v in _result_field_types().items() if k in ("f", "notes", "x")}
    else:
        fields = _result_field_types()
    for name, tp in {**fields, **_RECORD_FIELDS}.items():
        if name in d:
            check_value(f"field {name!r}", d[name], tp | None if name != "n_evals" else tp)
    info = d.get("problem_info") or {}
    if isinstance(info, Mapping) and "dim" in info:
        check_value("field 'problem_info.dim'", info["dim"], int | None)


def check_record_file(path: str | os.PathLike[str]) -> None:
    """:func:`check_record_types` of a ``result.json``, the error naming the file; a file that is not
    a JSON object is left to :meth:`RunRecord.load` (the report's loader skips it with a note)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8-sig"))
    except (OSError, ValueError):
        return
    if isinstance(data, Mapping):
        try:
            check_record_types(data)
        except MetaoptError as exc:
            raise MetaoptError(f"{p}: {exc}") from None


def _opt_str(v: Any) -> str | None:
    return None if v is None else str(v)


def _opt_int(v: Any) -> int | None:
    try:
        return None if v is None else int(v)
    except (TypeError, ValueError):
        return None


__all__ = ["HISTORY_FILE", "RESULT_FILE", "RunRecord", "SolutionReport", "check_record_file", "check_record_types"]
