"""Issue 22's whole-process rows, the ones a sweep's and a command's start and end decide, with the split of each.

Measured side by side, interleaved, in CPU seconds (user + sys of the process and of those it waited for):

* a 2-job sweep (report on / off) against one single run: the commands of ``benchmarks/bench_lean.py``
  (``problem=rastrigin optimizer=pso budget=10000``), run back to back in each repeat;
* the complete calibration (``imu_gyro_gravity``, lm, ``allan.png`` written) against IMU-TK's
  ``test_imu_calib`` (``$METAOPT_IMUTK_BIN``), as in ``benchmarks/_lean_imu.py``;
* composing and checking a sweep's jobs before the first runs (metaopt's sweeper, ``claim_job_dirs``):
  CPU per job of a 480-job bbob sweep (``+experiment=bbob optimizer=random_search,pso
  problem.instance=range(1,3)``);
* the split of the complete command: each import alone in a fresh interpreter (the floor), the Allan plot's
  figure and PNG, ``calibrate()`` in-process (fit, verdict, uncertainty, noise model), and what is left.

    python benchmarks/bench_startup.py [--repeats 3] [--out benchmarks/results/lean_startup.md]
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _imu_common import GRAVITY, REPO, header, table, write_output
from _lean_imu import _complete, _imutk, _run_imutk, _xsens
from bench_lean import SWEEP_JOBS

CLAIM = """
import os, sys, time
sys.argv = ["metaopt", *sys.argv[1:]]
from metaopt.cli import main
import hydra_plugins.metaopt_sweeper._sweeper as S
claim = S.claim_job_dirs
def timed(*a, **k):
    c0 = time.process_time()
    claim(*a, **k)
    print("CLAIM", (time.process_time() - c0) / len(a[2]), len(a[2]), flush=True)
    os._exit(0)
S.claim_job_dirs = timed
main()
"""
IMPORTS = {
    "interpreter": "pass",
    "numpy": "import numpy",
    "scipy.optimize": "import scipy.optimize",
    "hydra + omegaconf": "import hydra, omegaconf, hydra.core.config_store",
    "matplotlib (lean, as allan_plot)": "from problems.imu.output.allan_plot import _matplotlib; _matplotlib()",
    "everything above together": "import numpy, scipy.optimize, hydra, omegaconf, hydra.core.config_store\n"
    "from problems.imu.output.allan_plot import _matplotlib; _matplotlib()",
}


def _env() -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _cpu(args: list[str], cwd: Path) -> tuple[float, str]:
    """CPU s of ``python ARGS`` and the processes it waited for; its stdout."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, env=_env())
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"python {' '.join(args)} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime, done.stdout


def _sweeps(seed: int, work: Path) -> dict[str, float]:
    d = work / f"r{seed}"
    shutil.rmtree(d, ignore_errors=True)
    sweep = ["-m", "metaopt", "-m", *SWEEP_JOBS, f"seed={seed},{seed + 1}"]
    single = ["-m", "metaopt", *SWEEP_JOBS, f"seed={seed}", f"hydra.run.dir={d / 's'}"]
    t = {
        "single": _cpu(single, work)[0],
        "sweep_off": _cpu([*sweep, "~hydra/callbacks", f"hydra.sweep.dir={d / 'off'}"], work)[0],
        "sweep_on": _cpu([*sweep, f"hydra.sweep.dir={d / 'on'}"], work)[0],
    }
    assert (d / "on" / "report").is_dir(), "the sweep with its report wrote no report"
    return t


def _claim_per_job(work: Path) -> tuple[float, int]:
    shutil.rmtree(work / "claim", ignore_errors=True)
    args = ["+experiment=bbob", "optimizer=random_search,pso", "problem.instance=range(1,3)", "budget_per_dim=10",
            "~hydra/callbacks", f"hydra.sweep.dir={work / 'claim'}"]  # fmt: skip
    out = _cpu(["-c", CLAIM, *args], work)[1]
    line = next(x for x in out.splitlines() if x.startswith("CLAIM"))
    return float(line.split()[1]), int(line.split()[2])


def _allan_split() -> dict[str, float]:
    """CPU s of ``calibrate()`` (its imports done) and of the Allan plot's figure and PNG in this process (matplotlib
    imported before: its import is a row of the imports), on the shared recording."""
    from metaopt.registry import get_problem
    from problems.imu.calibrate import calibrate
    from problems.imu.output.allan_plot import _matplotlib, allan_figure
    from problems.imu.output.artifacts import with_noise_model

    acc, gyro = _xsens()  # type: ignore[misc]
    calibrate(acc, gyro_data=gyro, gravity=GRAVITY)  # this process's imports
    c0 = time.process_time()
    fit = calibrate(acc, gyro_data=gyro, gravity=GRAVITY)
    calib = time.process_time() - c0
    problem = get_problem("imu_gyro_gravity", data=str(acc), gyro_data=str(gyro), gravity=GRAVITY)
    _, noise = with_noise_model(problem, fit.calibration)
    assert noise is not None
    _matplotlib()  # its import is a row of the imports
    c0 = time.process_time()
    fig = allan_figure(noise)
    c1 = time.process_time()
    fig.savefig(io.BytesIO(), dpi=120, format="png", pil_kwargs={"compress_level": 1})
    c2 = time.process_time()
    return {"calibrate()": calib, "allan figure": c1 - c0, "allan PNG (draw + encode)": c2 - c1}


def _med(v: list[float]) -> str:
    return f"{statistics.median(v):.2f}x ({min(v):.2f}-{max(v):.2f}, n={len(v)})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", help="write the Markdown here too")
    args = ap.parse_args()
    xs, binary = _xsens(), _imutk(None)
    if isinstance(xs, str) or isinstance(binary, str):
        sys.exit(f"needs the Xsens recording and IMU-TK: {xs if isinstance(xs, str) else binary}")
    acc, gyro = xs
    work = Path(tempfile.mkdtemp(prefix="bench_startup_"))
    _complete(acc, gyro, work / "warm", work)  # warm-up: the file cache, as every row's first run
    _sweeps(99, work)
    cpu: dict[str, list[float]] = {k: [] for k in ("single", "sweep_off", "sweep_on", "complete", "imutk")}
    for rep in range(args.repeats):
        print(f"repeat {rep + 1}/{args.repeats}", file=sys.stderr, flush=True)
        order = [0, 1] if rep % 2 == 0 else [1, 0]  # alternate which pair goes first
        for k in order:
            if k == 0:
                for key, v in _sweeps(rep, work).items():
                    cpu[key].append(v)
            else:
                cpu["imutk"].append(_run_imutk(binary, acc, gyro, work)[0])
                cpu["complete"].append(_complete(acc, gyro, work / f"round{rep}", work))
    claim, n_claim = _claim_per_job(work)
    imports = {}
    for name, stmt in IMPORTS.items():
        imports[name] = statistics.median(_cpu(["-c", stmt], work)[0] for _ in range(3))
    split = _allan_split()
    ratio = {k: [a / b for a, b in zip(cpu[k], cpu[base], strict=True)] for k, base in
             (("sweep_on", "single"), ("sweep_off", "single"), ("complete", "imutk"))}  # fmt: skip
    med = {k: statistics.median(v) for k, v in cpu.items()}
    rows = [
        ["a 2-job sweep, report on, against one single run, whole processes (CPU)", "9.03x", "<= 3x",
         _med(ratio["sweep_on"]), f"{med['sweep_on']:.2f} s vs {med['single']:.2f} s"],
        ["a 2-job sweep, report off, against one single run, whole processes (CPU)", "3.67x", "<= 2x",
         _med(ratio["sweep_off"]), f"{med['sweep_off']:.2f} s vs {med['single']:.2f} s"],
        ["complete calibration (`imu_gyro_gravity`, lm, `allan.png` written) / IMU-TK's whole process (CPU)",
         "3.29x", "<= 2.0x", _med(ratio["complete"]), f"{med['complete']:.2f} s vs {med['imutk']:.2f} s"],
        [f"composing and checking a sweep's jobs before the first runs ({n_claim}-job bbob sweep), CPU per job",
         "0.031 s (this machine, before)", "-", f"{claim:.4f} s", "-"],
    ]  # fmt: skip
    parts = [[name, f"{v:.2f}"] for name, v in imports.items()]
    parts += [[name, f"{v:.2f}"] for name, v in split.items()]
    floor = imports["everything above together"]
    left = med["complete"] - floor - split["calibrate()"] - split["allan figure"] - split["allan PNG (draw + encode)"]
    rest = "the rest: metaopt's and problems.imu's imports, composition and checks, run dir, files"
    parts.append([rest, f"{left:.2f}"])
    text = "\n".join(
        [
            header("Issue 22: a sweep's and the complete calibration's start and end, whole processes"),
            f"Medians over {args.repeats} interleaved repeats of the per-repeat ratio (lowest-highest, n); "
            "CPU s (user + sys, waited-for children included). *today*: benchmarks/results/lean.md before this work.\n",
            table(["what", "today", "target", "measured", "CPU s"], rows, align="llrrr"),
            f"## Where the complete command's {med['complete']:.2f} s CPU go (IMU-TK: {med['imutk']:.2f} s; "
            f"2.0x = {2 * med['imutk']:.2f} s)\n",
            "Each import alone in a fresh interpreter (median of 3); the plot and `calibrate()` in this process "
            "(imports done); the rest is the whole command minus the imports together, `calibrate()` and the plot.\n",
            table(["part", "CPU s"], parts),
        ]
    )
    print(text)
    write_output([text], args.out)
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
