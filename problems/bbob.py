"""COCO's ``bbob`` suite [1]_ as a problem: any of its 24 functions, by function, instance and dimension.

``bbob(function=k, instance=i, dim=d)`` is cocoex's ``bbob_f{k}_i{i}_d{d}`` on its box [-5, 5]^d, with
``f_opt`` and ``x_opt`` from cocoex (``BareProblem.best_value`` / ``best_parameter``), so the runner's
errors ``f - f_opt`` are COCO's ``best noise-free fitness - Fopt``. Values are cocoex's own, computed by
its C code on the whole batch.

The budget is the runner's, as for every problem. COCO's observer must see every evaluation that
budget counts, in order; the runner evaluates in batches and trims the last one, so the problem keeps
the points it evaluated and, when the job is done (:meth:`BBOB.save_artifacts`), replays the first
``n_evals`` of them through an observed cocoex problem into ``<job dir>/coco``: COCO's ``.info``,
``.dat`` and ``.tdat`` files, as if the optimiser had called cocoex itself. Replaying in the job's own
process works the same in-process, in an isolated (forked) job and under any launcher, and a job that
is run again (resume) rewrites its folder instead of COCO's ``coco-0001`` beside it.
``python -m metaopt.coco <sweep dir>`` post-processes a sweep with cocopp, one algorithm per optimiser.

cocoex is an optional dependency (``pip install "metaopt[coco]"``), imported on first use.

.. [1] N. Hansen, S. Finck, R. Ros, A. Auger, "Real-parameter black-box optimization benchmarking
   2009: noiseless functions definitions", INRIA research report RR-6829 (2009).
"""

from __future__ import annotations

import re
import shutil
import tempfile
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.problem import Problem
from metaopt.registry import register_problem
from metaopt.space import FloatArray

if TYPE_CHECKING:
    from metaopt.record import RunRecord

BBOB_FUNCTIONS: tuple[int, ...] = tuple(range(1, 25))
BBOB_DIMS: tuple[int, ...] = (2, 3, 5, 10, 20, 40)
"""The dimensions of cocoex's ``bbob`` suite (its observer logs only these)."""

COCO_FOLDER = "coco"
"""The job directory's sub-folder with COCO's data (the observer's ``result_folder``)."""

INSTALL_HINT = 'pip install "metaopt[coco]"'


def cocoex() -> ModuleType:
    """The ``cocoex`` module, or a one-line :class:`MetaoptError` saying how to install it."""
    try:
        import cocoex
    except ImportError:
        raise MetaoptError(
            f"problem bbob needs COCO's experiment package cocoex, which is not installed: {INSTALL_HINT}"
        ) from None
    return cocoex


MAX_INSTANCE = 2**31 - 1  # cocoex takes the instance as a C long (a larger one overflows inside cocoex)


def _check_int(what: str, value: object, choices: tuple[int, ...] | None = None) -> int:
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool) and 1 <= int(value) <= MAX_INSTANCE
    if ok and (choices is None or int(value) in choices):  # type: ignore[call-overload]
        return int(value)  # type: ignore[call-overload]
    wanted = f"one of {', '.join(map(str, choices))}" if choices else f"an integer from 1 to {MAX_INSTANCE}"
    raise MetaoptError(f"bbob: {what} must be {wanted} (problem.{what}), got {value!r}")


@register_problem("bbob")
class BBOB(Problem):
    """COCO ``bbob`` function f1-f24, one instance, in one of the suite's dimensions (module docstring).

    Parameters
    ----------
    function
        Function number 1..24 (f1 sphere ... f24 Lunacek bi-Rastrigin).
    instance
        Instance number (COCO's standard instances are 1-15).
    dim
        Dimension: 2, 3, 5, 10, 20 or 40.
    observe
        Write COCO's data for the run into ``<job dir>/coco`` when the job ends (the default).
    """

    description = "COCO bbob suite f1-f24 (Hansen et al. 2009), via cocoex; COCO data in <job dir>/coco"

    def __init__(self, function: int = 1, instance: int = 1, dim: int = 2, observe: bool = True) -> None:
        self.function = _check_int("function", function, BBOB_FUNCTIONS)
        self.instance = _check_int("instance", instance)
        d = _check_int("dim", dim, BBOB_DIMS)
        self.observe = bool(observe)
        coco = cocoex()
        self._bare = coco.BareProblem("bbob", self.function, d, self.instance)
        # best_parameter taints a cocoex problem for observing: ask a copy of its own
        x_opt = np.asarray(coco.BareProblem("bbob", self.function, d, self.instance).best_parameter(), dtype=float)
        super().__init__(np.full(d, -5.0), np.full(d, 5.0), x_opt=x_opt, f_opt=float(self._bare.best_value()))
        self.id = f"bbob_f{self.function:03d}_i{self.instance:02d}_d{d:02d}"
        self._points: list[FloatArray] = []  # every evaluated batch, in order, for the observer

    @property
    def n_evaluated(self) -> int:
        """Points evaluated so far (what the observer will replay)."""
        return sum(len(X) for X in self._points)

    def _evaluate(self, X: FloatArray) -> FloatArray:
        self._points.append(X.copy())
        return np.asarray(self._bare(X), dtype=float).reshape(len(X))

    def save_artifacts(self, record: RunRecord, outdir: Path) -> list[Path]:
        """COCO's data of the run in ``outdir/coco``: the first ``n_evals`` evaluated points, replayed in order."""
        if not self.observe or record.result is None:
            return []
        n = int(record.result.n_evals)
        if self.n_evaluated < n:
            raise RuntimeError(f"the problem saw {self.n_evaluated} evaluations, the run counted {n}")
        X = np.concatenate(self._points)[:n] if self._points else np.empty((0, self.dim))
        label = record.optimizer or "metaopt"
        return [write_coco_data(self.function, self.instance, self.dim, X, outdir / COCO_FOLDER, label)]

    def info(self) -> dict[str, Any]:
        return {**super().info(), "description": self.id, "function": self.function, "instance": self.instance}

    def __repr__(self) -> str:
        return f"BBOB(function={self.function}, instance={self.instance}, dim={self.dim})"


def write_coco_data(function: int, instance: int, dim: int, X: FloatArray, folder: Path, algorithm: str) -> Path:
    """Evaluate the rows of ``X`` in order on an observed cocoex ``bbob`` problem writing into ``folder``.

    ``folder`` is replaced if it exists (a job run again); ``algorithm`` is COCO's ``algId``, the same
    for every run of an optimiser so that cocopp merges its runs into one data set per function and
    dimension.
    """
    coco = cocoex()
    folder = folder.resolve()
    folder.parent.mkdir(parents=True, exist_ok=True)
    # COCO's option parser ends a value at a comma or a space, which job directories hold
    # (optimizer=pso,problem.dim=5): observe into a temporary folder of a plain name, then move it
    # (and drops a trailing "u" of outer_folder: the random name is not its last part)
    with tempfile.TemporaryDirectory(prefix="metaopt-coco-") as tmp_dir:
        tmp = str(Path(tmp_dir) / "exdata")
        suite = coco.Suite("bbob", f"instances: {instance}", f"dimensions: {dim} function_indices: {function}")
        options = {
            "outer_folder": tmp,
            "result_folder": COCO_FOLDER,
            "algorithm_name": re.sub(r"[\s,]", "_", algorithm),
            "algorithm_info": "metaopt_" + re.sub(r"[\s,]", "_", algorithm),
        }
        observer = coco.Observer("bbob", options)
        problem = suite.get_problem_by_function_dimension_instance(function, dim, instance)
        problem.observe_with(observer)
        try:
            for x in X:  # one by one: COCO logs each evaluation
                problem(x)
        finally:
            problem.free()  # writes the .info entry of the run
        written = Path(tmp) / COCO_FOLDER
        if Path(observer.result_folder).resolve() != written.resolve():
            raise RuntimeError(f"cocoex wrote into {observer.result_folder}, not {written}")
        if folder.exists():  # a job run again: its data replaced, not kept beside
            shutil.rmtree(folder)
        shutil.move(written, folder)
    return folder


__all__ = ["BBOB", "BBOB_DIMS", "BBOB_FUNCTIONS", "COCO_FOLDER", "cocoex", "write_coco_data"]
