"""What the CPU-independent ``imu_accel`` cost costs, and the main command's HOD under emulated CPUs.

Issue 21 section 1: the README's main command (``python -m metaopt problem=imu_accel optimizer=hod``)
prints HOD's own verdict, which depended on the CPU because the accelerometer cost summed its
per-sample terms with a BLAS product (OpenBLAS picks a kernel per CPU). The cost now runs the product
through numpy's own ``einsum`` loops in cache-sized blocks (:mod:`problems.imu.fit.fixed_order`).

1. The cost per evaluation of a population (n candidates, the built-in synthetic recording's static
   samples) in three kernels: the BLAS product it had, the blocked ``einsum`` it has, and explicit
   elementwise multiply-adds in the same blocks (the other CPU-independent kernel, measured, not taken).
   CPU seconds of this process, the kernels interleaved within each repeat; figure: median of the
   per-repeat ratios to BLAS, with min-max over the repeats.
2. The main command's HOD stage (``minimize(imu_accel, hod, budget=10000)``, the same seeds) with the
   cost before and now, interleaved, CPU seconds.
3. The main command itself (a whole process, seed 0) under emulated CPUs: OpenBLAS's Prescott and
   Sandybridge kernels, numpy's SSE3 loops with libm without FMA, and this CPU. HOD alone's ratio must
   be the same under all of them.
4. The README sweep's optimisers that give the same bits on every CPU (``pso``, ``hod``,
   ``pyswarms_gbest``; docs/RESULTS.md section 3): the median final error over seeds 0-9 of each job of
   ``python -m metaopt -m optimizer=... problem=rastrigin,sphere seed='range(10)'`` (budget 10000), run
   through ``metaopt.minimize`` with the same problem, optimiser and seed (the same bits as the job).

    python benchmarks/bench_cpu_independence.py [--repeats 7] [--out benchmarks/results/cpu_independence.md]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # one BLAS thread, as a job runs
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import copy  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import types  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from _imu_common import REPO, header, table, write_output  # noqa: E402

from metaopt import get_problem, minimize  # noqa: E402
from problems.imu.fit import fixed_order  # noqa: E402
from problems.imu.fit.accel import ImuAccel  # noqa: E402
from problems.imu.fit.moments import coefficients  # noqa: E402

_AVX = "AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR AVX2 FMA3 F16C AVX"
SETTINGS = {
    "this CPU": {},
    "OPENBLAS_CORETYPE=Prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "OPENBLAS_CORETYPE=Sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "NPY_DISABLE_CPU_FEATURES=AVX... GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX": {
        "NPY_DISABLE_CPU_FEATURES": _AVX,
        "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX",
    },
}


def blas_evaluate(self: ImuAccel, X: np.ndarray) -> np.ndarray:
    """The cost as it was: one BLAS product per chunk of samples (other last bits on other CPUs)."""
    K, b = self.triad_model.Kb(X)
    theta = coefficients(K, b, self._center, self.gravity)
    total = np.zeros(X.shape[0])
    step = max(1, 4_000_000 // X.shape[0])
    for s0 in range(0, self._F.shape[0], step):
        total += self._cost.per_sample(theta @ self._F[s0 : s0 + step].T).sum(axis=1)
    return total / self._F.shape[0]


def elementwise_evaluate(self: ImuAccel, X: np.ndarray) -> np.ndarray:
    """The same cost by explicit multiply-adds (one numpy ufunc per product and per sum), in the same blocks.

    ``theta[:, k]`` is repeated along the samples once: numpy's loop for a per-row scalar is slow.
    """
    K, b = self.triad_model.Kb(X)
    theta = coefficients(K, b, self._center, self.gravity)
    F = self._F
    n, N, m = theta.shape[0], F.shape[0], theta.shape[1]
    step = max(1, min(N, fixed_order.BLOCK_FLOATS // n))
    coef = np.repeat(theta.T[:, :, None], step, axis=2)
    total = np.zeros(n)
    out, tmp = np.empty((n, step)), np.empty((n, step))
    for s0 in range(0, N, step):
        w = min(step, N - s0)
        o, t, Fb = out[:, :w], tmp[:, :w], F[s0 : s0 + w]
        np.multiply(coef[0, :, :w], Fb[:, 0], out=o)
        for k in range(1, m):
            np.multiply(coef[k, :, :w], Fb[:, k], out=t)
            np.add(o, t, out=o)
        total += self._cost.per_sample(o, o).sum(axis=1)
    return total / N


def variant(problem: ImuAccel, evaluate: Callable[[ImuAccel, np.ndarray], np.ndarray]) -> ImuAccel:
    """A shallow copy of ``problem`` (the same data) whose cost is ``evaluate``."""
    other = copy.copy(problem)
    other._evaluate = types.MethodType(evaluate, other)  # type: ignore[method-assign]
    return other


def spread(values: list[float], fmt: str = "{:.2f}") -> str:
    return f"{fmt.format(statistics.median(values))} ({fmt.format(min(values))}-{fmt.format(max(values))})"


def cost_rows(problem: ImuAccel, repeats: int) -> list[list[object]]:
    kernels = {"BLAS (before)": variant(problem, blas_evaluate), "einsum blocks (now)": problem,
               "elementwise blocks": variant(problem, elementwise_evaluate)}  # fmt: skip
    rows = []
    rng = np.random.default_rng(0)
    for n in (49, 12, 1):  # hod's population (the main command), cma's on 12-D, one point
        X = rng.uniform(problem.lower, problem.upper, (n, problem.dim))
        reps = max(3, 300 // n)
        names = list(kernels)
        ms: dict[str, list[float]] = {k: [] for k in names}
        for r in range(repeats):
            for name in names[r % len(names) :] + names[: r % len(names)]:  # rotated order
                p = kernels[name]
                t = time.process_time()
                for _ in range(reps):
                    p.evaluate(X)
                ms[name].append((time.process_time() - t) / reps * 1e3)
        ref = problem.evaluate(X)
        for name in names:
            ratios = [a / b for a, b in zip(ms[name], ms["BLAS (before)"], strict=True)]
            err = float(np.max(np.abs(kernels[name].evaluate(X) - ref) / np.abs(ref)))
            rows.append([n, name, spread(ms[name], "{:.3f}"), spread(ratios), f"{err:.1e}"])
        print(f"cost n={n} done", file=sys.stderr)
    return rows


def hod_rows(problem: ImuAccel, repeats: int) -> list[list[object]]:
    before = variant(problem, blas_evaluate)
    cpu: dict[str, list[float]] = {"before": [], "now": []}
    for r in range(repeats):
        order = [("before", before), ("now", problem)] if r % 2 == 0 else [("now", problem), ("before", before)]
        for name, p in order:
            t = time.process_time()
            minimize(p, "hod", budget=10_000, seed=r)
            cpu[name].append(time.process_time() - t)
        print(f"hod repeat {r} done", file=sys.stderr)
    ratios = [a / b for a, b in zip(cpu["now"], cpu["before"], strict=True)]
    return [[spread(cpu["before"]), spread(cpu["now"]), spread(ratios)]]


def main_command_rows(seed: int) -> list[list[object]]:
    """The main command as whole processes under each emulated CPU, run side by side."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        procs = {}
        for label, extra in SETTINGS.items():
            run = Path(tmp) / f"run{len(procs)}"
            env = {**os.environ, **extra, "MPLBACKEND": "Agg"}
            cmd = [sys.executable, "-m", "metaopt", "problem=imu_accel", "optimizer=hod", f"seed={seed}",
                   f"hydra.run.dir={run}", "progress=false"]  # fmt: skip
            err_pipe = subprocess.PIPE
            proc = subprocess.Popen(cmd, env=env, cwd=REPO, stdout=subprocess.DEVNULL, stderr=err_pipe, text=True)
            procs[label] = (run, proc)
        for label, (run, proc) in procs.items():
            _, err = proc.communicate(timeout=1800)
            if proc.returncode != 0:
                raise SystemExit(f"{label}: {err[-2000:]}")
            rec = json.loads((run / "result.json").read_text())
            alone, final = rec["before_polish"], rec["solution"]["verdict"]
            rows.append([f"`{label}`", repr(alone["f"]), f"{alone['verdict']['ratio']:.2f}",
                         f"{final['ratio']:.3f}"])  # fmt: skip
    return rows


def sweep_rows() -> list[list[object]]:
    rows = []
    for name in ("pso", "pyswarms_gbest", "hod"):
        row: list[object] = [name]
        for problem_name in ("rastrigin", "sphere"):
            problem = get_problem(problem_name)
            errors = [minimize(problem, name, budget=10_000, seed=s).f - problem.f_opt for s in range(10)]
            row.append(f"{statistics.median(errors):.3g} ({min(errors):.3g}-{max(errors):.3g})")
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--hod-repeats", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0, help="the main command's seed in section 3")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    problem = get_problem("imu_accel")
    assert isinstance(problem, ImuAccel)
    costs = cost_rows(problem, args.repeats)
    hod = hod_rows(problem, args.hod_repeats)
    emulated = main_command_rows(args.seed)
    same = len({r[1] for r in emulated}) == 1
    sweep = sweep_rows()
    parts = [
        header("The CPU-independent imu_accel cost: what it costs, and the main command under emulated CPUs"),
        "## 1. The cost per evaluation of n candidates\n",
        f"Built-in synthetic recording, {problem._F.shape[0]} static samples, paper12 model, the paper's cost. "
        f"CPU ms per evaluation of the n candidates (median, min-max over {args.repeats} interleaved repeats); "
        "ratio: per-repeat CPU over BLAS's; max rel. diff: against the cost now.\n",
        table(["n", "kernel", "CPU ms per evaluation", "ratio to BLAS", "max rel. diff"], costs, "rlrrr"),
        "## 2. The main command's HOD stage\n",
        f"`minimize(imu_accel, hod, budget=10000, seed=r)`, r = 0..{args.hod_repeats - 1}, the cost before "
        "(BLAS) and now interleaved; CPU seconds of the whole run (HOD's own work included), median (min-max).\n",
        table(["before (BLAS), s", "now, s", "ratio now / before"], hod, "rrr"),
        "## 3. The main command under emulated CPUs\n",
        f"`python -m metaopt problem=imu_accel optimizer=hod seed={args.seed}` as whole processes, side by side, "
        "under each setting (environment variables read when the libraries load). *HOD f*: HOD alone's best "
        "cost, all digits (`before_polish.f` in result.json).\n",
        table(["setting", "HOD f", "HOD alone ratio", "after the polish ratio"], emulated, "lrrr"),
        f"HOD alone the same under every setting: {'yes' if same else '**NO**'}.\n",
        "## 4. The README sweep's CPU-independent optimisers\n",
        "Median final error `f - f_opt` (min-max) over seeds 0-9, budget 10000, 10-D shifted instances.\n",
        table(["optimizer", "rastrigin", "sphere"], sweep),
    ]
    print("\n".join(parts))
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
