"""Issue 22's table, every row measured side by side in one run: what / today / target / measured / met.

Rows measured here (ratios of the framework to what a user would write or run without it):

* ``pso`` per evaluation, 10-D sphere, population 50, 50k evaluations, against the bare 20-line numpy
  PSO of ``benchmarks/_bare_pso.py`` (CPU of the whole run, objective included);
* the run loop alone (``random_search`` through :func:`metaopt.minimize`) against the same bare PSO;
* the ``pyswarms_gbest`` adapter against pyswarms' own ``GlobalBestPSO.optimize``, and ``cma`` against
  pycma's own ask/tell loop: overhead per evaluation (wall - time in the objective), the runs of
  ``benchmarks/bench_adapter_overhead.py`` (same streams, same trajectory);
* a 2-job sweep, report on and off, against one single run: ``python -m metaopt`` as whole processes,
  the project's defaults (joblib launcher, each job in a child process);
* building the report of a 32-job sweep (``python -m metaopt.report``, a whole process) against
  the allowance ``3 s + 0.05 s per job``.

Whole processes are timed in CPU seconds (user + sys of the process and of those it waited for: joblib's
workers, each job's child): on a shared 2-core machine wall time mostly measures the other jobs.

Rows of other modules, when their files exist (merged later): ``benchmarks/_lean_hod.py`` (``hod`` and
``hod_adaptive`` against the bare PSO) and ``benchmarks/_lean_imu.py`` (the IMU rows). Each exposes
``rows()``, a list of dicts ``{"what", "today", "target"}`` plus one of ``"sample"`` (a function of the
repeat's seed returning that repeat's ratio; run here, interleaved with the other rows),
``"ratios"`` (ratios the module measured itself) or ``"measured"`` (text) with ``"met"`` (bool).
A ``"target"`` is the largest ratio allowed (a number) unless the row says otherwise.

Every repeat runs every row once, in a rotated order; a row's figure is the median over the repeats of
the per-repeat ratio, with the lowest and highest beside it.

    python benchmarks/bench_lean.py [--repeats 5] [--out benchmarks/results/lean.md]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # as bench_adapter_overhead
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import importlib  # noqa: E402
import re  # noqa: E402
import resource  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import bench_adapter_overhead as adapters  # noqa: E402
from _bare_pso import bare_seconds, metaopt_seconds  # noqa: E402
from _imu_common import header, table, write_output  # noqa: E402

import metaopt  # noqa: E402
from metaopt.optimizers.pso import PSO  # noqa: E402
from metaopt.optimizers.random_search import RandomSearch  # noqa: E402

SWEEP_JOBS = ["problem=rastrigin", "optimizer=pso", "budget=10000", "progress=false"]
REPORT_JOBS = 32  # the report row's sweep: 2 problems x 2 optimizers x 8 seeds
REPORT_FIXED, REPORT_PER_JOB = 3.0, 0.05


def _overhead(t: adapters.Timing) -> float:
    wall, obj, n = t
    return (wall - obj) / n


def _run_loop_ratio(make: Callable[[], metaopt.Optimizer], inner: int = 3) -> Callable[[int], float]:
    """One repeat of a run-loop row: ``inner`` pairs (metaopt run, bare PSO run), CPU summed, then the ratio."""

    def sample(seed: int) -> float:
        ours = bare = 0.0
        for i in range(inner):
            s = seed * inner + i
            if i % 2:  # alternate which goes first
                bare += bare_seconds(s)
                ours += metaopt_seconds(make(), s)
            else:
                ours += metaopt_seconds(make(), s)
                bare += bare_seconds(s)
        return ours / bare

    return sample


def _adapter_ratio(name: str, budget: int, inner: int) -> Callable[[int], float]:
    """One repeat of an adapter row: overhead per evaluation, adapter over the library driven directly."""
    label_runner = adapters.native_runner(name)
    assert label_runner is not None, name
    native = label_runner[1]

    def sample(seed: int) -> float:
        ours = theirs = 0.0
        for i in range(inner):
            s = seed * inner + i
            ours += _overhead(adapters.run_adapter(name, budget, s))
            theirs += _overhead(native(metaopt.get_optimizer(name), budget, s))
        return ours / theirs

    return sample


class Processes:
    """The whole-process rows: one single run, a 2-job sweep with and without its report, the report alone.

    Per repeat the three commands run back to back (:meth:`sample` of the first sweep row runs them all and
    the sweep rows read the same repeat's times), so their ratios compare the same moment's load.
    """

    def __init__(self, work: Path) -> None:
        self.work = work
        self.times: dict[int, dict[str, float]] = {}
        self.report_sweep = work / "report-sweep"
        self._python(
            [
                "-m",
                "metaopt",
                "-m",
                "problem=rastrigin,sphere",
                "optimizer=pso,random_search",
                f"seed=range({REPORT_JOBS // 4})",
                "budget=2000",
                "progress=false",
                "hydra/launcher=basic",
                "job_timeout=null",
                "~hydra/callbacks",
                f"hydra.sweep.dir={self.report_sweep}",
            ]
        )
        found = len(list(self.report_sweep.glob("*/result.json")))
        assert found == REPORT_JOBS, found

    def _python(self, args: list[str]) -> float:
        """CPU seconds (user + sys) of ``python ARGS`` and of the processes it waited for (workers, job children)."""
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        done = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=self.work)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if done.returncode != 0:
            sys.exit(f"python {' '.join(args)} failed ({done.returncode}):\n{done.stderr[-3000:]}")
        return r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime

    def _measure(self, seed: int) -> dict[str, float]:
        if seed not in self.times:
            d = self.work / f"r{seed}"
            shutil.rmtree(d, ignore_errors=True)
            sweep = ["-m", "metaopt", "-m", *SWEEP_JOBS, f"seed={seed},{seed + 1}"]
            t = {
                "single": self._python(["-m", "metaopt", *SWEEP_JOBS, f"seed={seed}", f"hydra.run.dir={d / 's'}"]),
                "sweep_off": self._python([*sweep, "~hydra/callbacks", f"hydra.sweep.dir={d / 'off'}"]),
                "sweep_on": self._python([*sweep, f"hydra.sweep.dir={d / 'on'}"]),
            }
            assert (d / "on" / "report").is_dir(), "the sweep with its report wrote no report"
            self.times[seed] = t
        return self.times[seed]

    def sweep(self, key: str) -> Callable[[int], float]:
        return lambda seed: self._measure(seed)[key] / self._measure(seed)["single"]

    def report(self, seed: int) -> float:
        out = self.work / f"report-{seed}"
        wall = self._python(["-m", "metaopt.report", str(self.report_sweep), "--out", str(out)])
        return wall / (REPORT_FIXED + REPORT_PER_JOB * REPORT_JOBS)


def loop_rows() -> list[dict[str, Any]]:
    """The run-loop rows: ``pso``, the run loop alone, the ``pyswarms_gbest`` adapter (``--only loop``)."""
    return [
        {
            "what": "`pso` per evaluation, 10-D sphere, pop 50, 50k evaluations, against a bare 20-line numpy PSO",
            "today": "1.94x (CPU)",
            "target": 1.3,
            "sample": _run_loop_ratio(lambda: PSO(popsize=50)),
        },
        {
            "what": "the run loop alone (`random_search`) against the bare PSO",
            "today": "1.27x",
            "target": 1.05,
            "sample": _run_loop_ratio(lambda: RandomSearch(popsize=50)),
        },
        {
            "what": "`pyswarms_gbest` adapter against pyswarms' own `optimize` (overhead per evaluation)",
            "today": "1.26x",
            "target": 1.1,
            "sample": _adapter_ratio("pyswarms_gbest", 20_000, inner=3),
        },
    ]


def own_rows(work: Path) -> list[dict[str, Any]]:
    procs = Processes(work)
    return [
        *loop_rows(),
        {
            "what": "a 2-job sweep, report on, against one single run, whole processes (CPU)",
            "today": "10.3x",
            "target": 3.0,
            "sample": procs.sweep("sweep_on"),
        },
        {
            "what": "a 2-job sweep, report off, against one single run, whole processes (CPU)",
            "today": "4.3x",
            "target": 2.0,
            "sample": procs.sweep("sweep_off"),
        },
        {
            "what": f"building the report of {REPORT_JOBS} jobs (`python -m metaopt.report`, CPU), "
            f"against {REPORT_FIXED:g} s + {REPORT_PER_JOB:g} s per job = "
            f"{REPORT_FIXED + REPORT_PER_JOB * REPORT_JOBS:g} s",
            "today": "8 s for 32 jobs (1.74x)",
            "target": 1.0,
            "sample": procs.report,
        },
    ]


def pycma_rows() -> tuple[list[dict[str, Any]], str | None]:
    try:
        import cma  # noqa: F401

        adapters.native_runner("cma")
    except (ImportError, KeyError) as exc:
        return [], f"pycma row left out: {exc}"
    return [
        {
            "what": "`cma` adapter against pycma's own ask/tell loop (overhead per evaluation; "
            "benchmarks/results/pycma_overhead.md)",
            "today": "1.08x",
            "target": 1.1,
            "sample": _adapter_ratio("cma", 6000, inner=1),
        }
    ], None


def module_rows(module: str) -> tuple[list[dict[str, Any]], str | None]:
    """``rows()`` of ``benchmarks/<module>.py``, or a note why they are left out."""
    if not (Path(__file__).parent / f"{module}.py").is_file():
        return [], f"rows of benchmarks/{module}.py left out: the file is not here yet"
    return [_from_module(row) for row in importlib.import_module(module).rows()], None


# the issue's figures before this work, for the rows measured by the other modules (keyed by how their "what" starts)
ISSUE_TODAY = {
    "`hod` per": "4.44x",
    "`hod_adaptive` per": "5.07x",
    "complete calibration": "4.0x",
    "the README's `calibrate()`": "0.82x CPU",
    "`calibrate()` on a 1M": "about 36 s CPU",
    "peak memory": "4.1 GB (60 s)",
}


def _from_module(row: dict[str, Any]) -> dict[str, Any]:
    """A ``{what, today, target, ratio}`` row of ``_lean_hod`` / ``_lean_imu`` (their ``today`` is what they
    measured now) as a row of this table: the issue's figure as *today*, their measurement as *measured*."""
    if "ratio" not in row:
        return row
    ratio, target = row["ratio"], str(row["target"])
    limit = re.fullmatch(r"<= ([\d.]+)x", target.strip())
    if isinstance(ratio, (int, float)) and limit:
        met: bool | None = float(ratio) <= float(limit.group(1))
    else:
        times = re.match(r"([\d.]+)x the target", str(ratio))
        spread = re.match(r"([\d.]+)x", str(ratio))
        if times:
            met = float(times.group(1)) <= 1.0
        elif spread and limit:
            met = float(spread.group(1)) <= float(limit.group(1))
        else:
            met = None
    today = next((v for k, v in ISSUE_TODAY.items() if row["what"].startswith(k)), "-")
    shown = f"{ratio:.2f}x" if isinstance(ratio, (int, float)) else str(ratio)
    return {"what": row["what"], "today": today, "target": target, "measured": f"{row['today']}; {shown}", "met": met}


def profiles() -> list[str]:
    """``--only loop``: where one generation goes, per part (benchmarks/_loop_profile.py)."""
    import _loop_profile as lp

    cols = ["step", "CPU us", "of a bare PSO generation"]
    return [
        "Where one generation goes (population 50, 10-D sphere, a mid-run state; CPU microseconds per call, "
        "fastest of 40 interleaved rounds of 10 calls: the least disturbed by other jobs).\n",
        "The run loop's own steps and `pso`'s tell:\n",
        table(cols, lp.loop_profile()),
        "`hod`'s tell, step by step:\n",
        table(cols, lp.hod_profile()),
        "`hod_adaptive`'s tell, step by step:\n",
        table(cols, lp.hod_adaptive_profile()),
        "The `pyswarms_gbest` adapter's tell:\n",
        table(cols, lp.pyswarms_profile()),
        LOOP_READING,
    ]


LOOP_READING = """Reading. `pso`'s tell does Eq. 16-20 in the run's own arrays, about 20 numpy calls with no
allocation; the rest of a generation is the run loop's (ask, box check, unit-cube map, evaluate's
checks, history). `hod`'s 2.0x is below what HOD's own arithmetic costs: the bare numpy HOD row
(np.exp, one BLAS product, cdist, no framework) already takes about 3x the bare PSO, because a
generation computes n^2 = 2,500 distances of d = 10 coordinates and Eq. 22's n^2 d = 25,000
products with their sums, and 1,225 exponentials, where PSO touches n d = 500 numbers. On top of
that, the CPU independence costs `portable_exp` against np.exp and the ordered (n, d, n) sum against
BLAS (the rows in brackets), and the run loop its books. `hod_adaptive` does the same O(n^2 d)
work (with BLAS) plus a covariance and its Cholesky factor per generation. The `pyswarms_gbest` adapter adds a
private global stream and a clip into the box to pyswarms' own four backend calls; the rest of its
overhead is the run loop's.
"""


def summarise(row: dict[str, Any], ratios: list[float]) -> tuple[str, bool | None]:
    if ratios:
        med = statistics.median(ratios)
        text = f"{med:.2f}x ({min(ratios):.2f}-{max(ratios):.2f}, n={len(ratios)})"
        return text, med <= float(row["target"])
    return str(row.get("measured", "-")), row.get("met")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", help="write the Markdown here too")
    ap.add_argument(
        "--only", choices=("all", "loop"), default="all", help="loop: the run-loop rows and those of _lean_hod only"
    )
    args = ap.parse_args(argv)
    notes: list[str] = []
    with tempfile.TemporaryDirectory(prefix="bench_lean_") as tmp:
        rows = own_rows(Path(tmp)) if args.only == "all" else loop_rows()
        extras = [lambda: module_rows("_lean_hod"), pycma_rows, lambda: module_rows("_lean_imu")]
        for extra in (make() for make in (extras if args.only == "all" else extras[:1])):
            rows += extra[0]
            if extra[1]:
                notes.append(extra[1])
        for row in rows:  # warm-up: imports and first calls out of the timings
            if "sample" in row and "whole processes" not in row["what"] and "report" not in row["what"]:
                row["sample"](10_000)
        ratios: list[list[float]] = [[] for _ in rows]
        sampled = [i for i, row in enumerate(rows) if "sample" in row]
        for rep in range(args.repeats):
            k = rep % len(sampled)
            for i in sampled[k:] + sampled[:k]:  # rotated: no row always first or last
                print(f"repeat {rep + 1}/{args.repeats}: {rows[i]['what'][:60]}", file=sys.stderr, flush=True)
                ratios[i].append(float(rows[i]["sample"](rep)))
        for i, row in enumerate(rows):
            if "ratios" in row:
                ratios[i] = [float(r) for r in row["ratios"]]
    body = []
    for row, rs in zip(rows, ratios, strict=True):
        measured, met = summarise(row, rs)
        target = row["target"] if isinstance(row["target"], str) else f"<= {float(row['target']):g}x"
        body.append([row["what"], row["today"], target, measured, {True: "yes", False: "**no**", None: "-"}[met]])
    text = "\n".join(
        [
            header("Issue 22: the framework's costs against the bare loop, the libraries and single runs"),
            f"Medians over {args.repeats} interleaved repeats of the per-repeat ratio (lowest-highest, n); "
            "every repeat runs every row once, rotated. *today*: the issue's figure before this work.\n",
            table(["what", "today", "target", "measured", "met?"], body, align="llrrl"),
            *(f"- {n}" for n in notes),
            "",
            *(profiles() if args.only == "loop" else []),
        ]
    )
    print(text)
    write_output([text], args.out)


if __name__ == "__main__":
    main()
