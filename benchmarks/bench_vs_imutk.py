"""metaopt against IMU-TK (Tedaldi, Pretto, Menegatti, ICRA 2014): from file to calibration.

Side by side, interleaved, ``--repeats`` times (medians), on the shared Xsens recording:

1. IMU-TK's ``test_imu_calib`` as a whole process (loading, accelerometer fits for
   k = 2..10, gyroscope fit, printing, writing its ``.calib`` files);
2. the metaopt command line as a whole process: the complete calibration
   ``python -m metaopt problem=imu_gyro_gravity problem.data=<acc> problem.gyro_data=<gyro>
   problem.gravity=9.81744 optimizer=lm`` (the gyro problem calibrates the accelerometer
   first, so this one command writes both sections of ``calibration.yaml``), the
   accelerometer-only command ``problem=imu_accel_tri9 optimizer=lm`` of the README, and
   a 1-evaluation ``problem=sphere optimizer=random_search`` job (the start-up: interpreter,
   plugin imports, Hydra, writing a result; its share of the complete command is printed);
3. metaopt in-process from the files: ``get_problem("imu_gyro", method="gravity", ...)``
   (loading, static detection, accelerometer fit, gyro set-up) and ``minimize(..., "lm")``
   from the box centre, as the command line runs it;
4. IMU-TK's own timer around ``calibrateAccGyro`` (``CALIB_SECONDS`` on stderr: from loaded
   data, both calibrations);
5. recording length: synthetic recordings (:func:`problems.imu.data.synthetic.make_synthetic`,
   more poses) written as files, the in-process calibration of 3 from files at each length.

The residuals reached are printed for both tools in metaopt's costs (IMU-TK's parameters
read from its ``full_precision.calib``): RMS of ``||a|| - g`` over the static samples and
RMS gravity-direction angle over the transitions.

6. start-up (issue 10's targets): ``python -m metaopt problem=sphere optimizer=pso
   budget=1000`` against the same run as a plain pyswarms script (printed in the output),
   ``python -m metaopt --help`` and ``python -m metaopt list``.

The commands are the README's as printed, with only ``hydra.run.dir`` added (lm does not
restart on the single-basin IMU problems by default).

Skips with a message (exit 0) when the shared recording or the IMU-TK peer is absent, or
when the peer cannot be built. Usage::

    python benchmarks/bench_vs_imutk.py [--imutk-bin BIN] [--repeats 5]
        [--lengths 125000,250000,500000,1000000] [--out benchmarks/results/vs_imutk.md]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _imu_common import GRAVITY, REPO, header, table, write_output
from bench_sweep_overhead import SWEEPERS
from bench_sweep_overhead import command as sweep_command
from bench_sweep_overhead import run as run_sweep

PEER_ENV = "METAOPT_IMUTK_DIR"
IMPORT_FLOOR = "import numpy, scipy.optimize, omegaconf, hydra._internal.hydra"  # the lm fit and Hydra's run
COLUMNS = ["what", "median wall s", "min-max wall s", "median CPU s", "ratio (wall)", "ratio (CPU)", "note"]


def skip(message: str) -> None:
    print(f"bench_vs_imutk: skipped: {message}")
    sys.exit(0)


def shared_files() -> tuple[Path, Path]:
    env = os.environ.get("METAOPT_XSENS_DIR")
    d = Path(env) if env else REPO.parent / "shared" / "data" / "xsens"
    acc, gyro = d / "xsens_acc.mat", d / "xsens_gyro.mat"
    if not (acc.is_file() and gyro.is_file()):
        skip(f"the shared Xsens recording (xsens_acc.mat, xsens_gyro.mat) is not in {d} (set METAOPT_XSENS_DIR)")
    return acc, gyro


def imutk_binary(given: str | None) -> Path:
    """The ``test_imu_calib`` binary: ``given``, or built from the peer's sources with its build.sh."""
    if given:
        b = Path(given)
        b = b / "test_imu_calib" if b.is_dir() else b
        if not b.is_file():
            skip(f"--imutk-bin {given}: no test_imu_calib there")
        return b
    env = os.environ.get(PEER_ENV)
    peer = Path(env) if env else REPO.parent / "shared" / "peers" / "imu_tk"
    script = peer / "build.sh"
    if not script.is_file():
        skip(f"the IMU-TK peer (build.sh) is not in {peer} (set {PEER_ENV} or pass --imutk-bin)")
    out = tempfile.mkdtemp(prefix="imutk_build_")
    print(f"building IMU-TK in {out} (about a minute) ...", file=sys.stderr)
    proc = subprocess.run(["bash", str(script), out], capture_output=True, text=True)
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0 or not lines or not Path(lines[-1]).is_file():
        skip(f"IMU-TK did not build (exit {proc.returncode}): {proc.stderr.strip()[-500:]}")
    return Path(lines[-1])


# -- the measurements ------------------------------------------------------------------------
def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def timed(cmd: list[str], cwd: Path, what: str, env: dict[str, str] | None = None) -> tuple[str, float, float]:
    """Run ``cmd``; (stdout + stderr, wall s, CPU s of the process and its children). CPU time is
    what a loaded machine inflates least; wall time is what a user waits."""
    c0, t0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if proc.returncode != 0:
        raise RuntimeError(f"{what} failed (exit {proc.returncode}): {proc.stderr[-800:]}")
    return proc.stdout + proc.stderr, wall, cpu


def run_imutk(binary: Path, acc: Path, gyro: Path, cwd: Path) -> tuple[float, float, float]:
    """(whole-process wall s, CPU s, CALIB_SECONDS) of one IMU-TK run."""
    err, wall, cpu = timed([str(binary), str(acc), str(gyro)], cwd, "IMU-TK")
    m = re.search(r"CALIB_SECONDS\s+([0-9.eE+-]+)", err)
    return wall, cpu, float(m.group(1)) if m else float("nan")


def cli_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("MPLBACKEND", "Agg")
    return env


def run_cli(args: list[str], cwd: Path) -> tuple[float, float]:
    what = f"metaopt {' '.join(args)}"
    out, wall, cpu = timed([sys.executable, "-m", "metaopt", *args], cwd, what, cli_env())
    if "skipped:" in out:  # a run directory that already holds the result is not a run
        raise RuntimeError(f"{what} found a finished run in its directory instead of running")
    return wall, cpu


PLAIN_PYSWARMS = """\
import numpy as np
import pyswarms as ps

shift = np.random.default_rng(0).uniform(-4.0, 4.0, 10)  # a shifted 10-D sphere, as metaopt's


def sphere(X):
    return ((X - shift) ** 2).sum(axis=1)


box = (np.full(10, -5.0), np.full(10, 5.0))
opt = ps.single.GlobalBestPSO(n_particles=20, dimensions=10, options={"c1": 2.0, "c2": 2.0, "w": 0.7}, bounds=box)
cost, pos = opt.optimize(sphere, iters=50, verbose=False)  # 20 x 50 = 1000 evaluations
print(cost)
"""


def cli_commands(acc: Path, gyro: Path, rundir: Path) -> dict[str, list[str]]:
    """The README's commands as printed (its complete calibration, its accelerometer command), and
    the start-up commands of issue 10; only ``hydra.run.dir`` is added, to keep the runs apart."""
    data = [f"problem.data={acc}", f"problem.gyro_data={gyro}", f"problem.gravity={GRAVITY}"]
    return {
        "complete": ["problem=imu_gyro_gravity", *data, "optimizer=lm", f"hydra.run.dir={rundir / 'complete'}"],
        "accel": ["problem=imu_accel_tri9", data[0], data[2], "optimizer=lm", f"hydra.run.dir={rundir / 'accel'}"],
        "startup": ["problem=sphere", "optimizer=random_search", "budget=1", f"hydra.run.dir={rundir / 'startup'}"],
        "sphere": ["problem=sphere", "optimizer=pso", "budget=1000", f"hydra.run.dir={rundir / 'sphere'}"],
        "help": ["--help"],
        "list": ["list"],
    }


def run_plain_pyswarms(script: Path, cwd: Path) -> tuple[float, float]:
    _, wall, cpu = timed([sys.executable, str(script)], cwd, "the plain pyswarms script")
    return wall, cpu


def inprocess(acc: Path, gyro: Path) -> dict[str, Any]:
    """The complete calibration from the files in this process: set-up and lm fit timed."""
    import metaopt

    c0, t0 = time.process_time(), time.perf_counter()
    g = metaopt.get_problem("imu_gyro", method="gravity", gravity=GRAVITY, data=str(acc), gyro_data=str(gyro))
    t1 = time.perf_counter()
    r = metaopt.minimize(g, metaopt.get_optimizer("lm"), budget=10_000, seed=0)
    t2, c2 = time.perf_counter(), time.process_time()
    ang = g.direction_residuals_deg(r.x)
    return {
        "problem": g,
        "setup": t1 - t0,
        "fit": t2 - t1,
        "total": t2 - t0,
        "cpu": c2 - c0,
        "evals": r.n_evals,
        "eval_time": r.eval_time,
        "gyro_rms_deg": float(np.sqrt(np.mean(ang**2))),
        "acc_rms": acc_rms(g, g._K_acc, acc_bias(g)),
        "x": r.x,
    }


def acc_bias(g: Any) -> np.ndarray:
    from problems.imu.model.triad import params_to_Kb

    p = np.asarray(g.acc_params, dtype=float)
    return np.asarray(params_to_Kb(p[None], "tri9" if p.size == 9 else "paper12")[1][0])


def acc_rms(g: Any, K: np.ndarray, b: np.ndarray) -> float:
    """RMS of ``||K (a - b)|| - g`` (m/s^2) over the gyro problem's static samples."""
    rec = g.dataset.recording
    Y = np.asarray(rec.acc, dtype=float)[g.dataset.static.mask(rec.acc.shape[0])]
    return float(np.sqrt(np.mean((np.linalg.norm((Y - b) @ K.T, axis=1) - g.gravity) ** 2)))


def imutk_residuals(calib: Path, g: Any) -> tuple[float, float]:
    """IMU-TK's parameters (``full_precision.calib``: acc T, K, b; gyro T, K, b) in metaopt's two costs."""
    from problems.imu.model.kinematics import direction_residual_degrees, gravity_residuals

    v = np.array([float(s) for s in calib.read_text().split()])
    Ta, Ka, ba = v[0:9].reshape(3, 3), v[9:18].reshape(3, 3), v[18:21]
    Tg, Kg, bg = v[21:30].reshape(3, 3), v[30:39].reshape(3, 3), v[39:42]
    e = gravity_residuals(g._motions.rotations((Tg @ Kg)[None], bg[None], g._gyro), g._u)
    ang = direction_residual_degrees(e)[0]
    return acc_rms(g, Ta @ Ka, ba), float(np.sqrt(np.mean(ang**2)))


def cli_residuals(rundir: Path) -> tuple[float | None, float | None]:
    """Accelerometer and gyro residuals from the complete command's calibration.yaml (None if not found)."""
    import yaml

    try:
        cal = yaml.safe_load((rundir / "complete" / "calibration.yaml").read_text())
        return float(cal["accelerometer"]["residuals"]["after"]), float(cal["gyroscope"]["residuals"]["after_rms_deg"])
    except (OSError, KeyError, TypeError, ValueError):
        try:
            sol = json.loads((rundir / "complete" / "result.json").read_text())["solution"]
            return None, float(sol["direction_residual_rms_deg"])
        except (OSError, KeyError, ValueError):
            return None, None


# -- recording length ------------------------------------------------------------------------
def synthetic_files(n_samples: int, folder: Path) -> tuple[Path, Path, int]:
    """A synthetic recording of about ``n_samples`` samples written as two Xsens-style text files."""
    from problems.imu.data.synthetic import make_synthetic

    n_poses = max(12, round((n_samples / 100.0 - 50.0) / 8.5))  # 50 s still, then ~5.5 s static + ~3 s motion
    rec, _ = make_synthetic(0, n_poses=n_poses, t_init=50.0)  # the problems' default t_init
    paths = []
    for name, arr in (("acc", rec.acc), ("gyro", rec.gyro)):
        p = folder / f"synthetic_{n_samples}_{name}.txt"
        np.savetxt(p, np.column_stack([rec.t, arr]), fmt=["%.5f", "%d", "%d", "%d"])
        paths.append(p)
    return paths[0], paths[1], int(rec.t.size)


def scaling(lengths: list[int], repeats: int, folder: Path) -> str:
    rows = []
    files = [synthetic_files(n, folder) for n in lengths]
    runs: dict[int, list[dict[str, Any]]] = {n: [] for n in lengths}
    for _ in range(repeats):  # interleaved over the lengths
        for n, (acc, gyro, _) in zip(lengths, files, strict=True):
            runs[n].append(inprocess(acc, gyro))
    for n, (_, _, samples) in zip(lengths, files, strict=True):
        rs = runs[n]
        g = rs[0]["problem"]
        steps = int(g._motions.start.size)
        med = {k: statistics.median(r[k] for r in rs) for k in ("total", "cpu", "setup", "fit", "eval_time")}
        evals = rs[0]["evals"]
        rows.append(
            [
                f"{samples:,}",
                g._motions.n,
                f"{steps:,}",
                f"{med['total']:.2f}",
                f"{med['cpu']:.2f}",
                f"{med['setup']:.2f}",
                f"{med['fit']:.2f}",
                evals,
                f"{med['eval_time'] / (evals * steps) * 1e9:.0f}",
                f"{rs[0]['gyro_rms_deg']:.4f}",
                f"{rs[0]['acc_rms']:.6f}",
            ]
        )
    cols = [
        "samples",
        "transitions",
        "motion steps",
        "complete s",
        "CPU s",
        "set-up s",
        "lm fit s",
        "lm evals",
        "ns / step / candidate (lm)",
        "gyro RMS deg",
        "acc RMS m/s^2",
    ]
    return table(cols, rows)


def sweep_cpu_per_job(jobs: int, repeats: int, work: Path) -> list[list[str]]:
    """CPU per job of a sweep of ``jobs`` trivial jobs, Hydra's basic sweeper beside metaopt's,
    interleaved: the median over ``repeats`` of (CPU of the sweep - CPU of a 2-job sweep just before)."""
    pairs: dict[str, list[float]] = {name: [] for name in SWEEPERS}
    for _ in range(repeats):
        for name, extra in SWEEPERS.items():
            small = run_sweep(sweep_command(2, "local", extra, work / "sweep"), work / "sweep", 2)[0]
            big = run_sweep(sweep_command(jobs, "local", extra, work / "sweep"), work / "sweep", jobs)[0]
            pairs[name].append((big - small) / (jobs - 2))
    per_job = {name: statistics.median(v) for name, v in pairs.items()}
    before = next(iter(per_job.values()))
    return [[name, f"{1000 * c:.0f}", f"{c / before:.2f}"] for name, c in per_job.items()]


# -- main --------------------------------------------------------------------------------------
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--imutk-bin", help="an IMU-TK build (its test_imu_calib, or the build folder); default: build")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--lengths", default="125000,250000,500000,1000000", help="synthetic lengths; '' to skip")
    ap.add_argument("--sweep-jobs", type=int, default=32, help="jobs of the trivial sweep; 0 to skip it")
    ap.add_argument("--out", help="write the Markdown here too")
    args = ap.parse_args()
    acc, gyro = shared_files()
    binary = imutk_binary(args.imutk_bin)

    work = Path(tempfile.mkdtemp(prefix="bench_vs_imutk_"))
    keys = ("imutk", "calib", "complete", "accel", "startup", "inproc", "plain", "sphere", "help", "list", "floor")
    t: dict[str, list[float]] = {k: [] for k in keys}  # wall s
    cpu: dict[str, list[float]] = {k: [] for k in keys}  # CPU s
    plain = work / "plain_pyswarms.py"
    plain.write_text(PLAIN_PYSWARMS)
    parts: dict[str, list[float]] = {"setup": [], "fit": [], "cpu": []}
    last: dict[str, Any] = {}
    inprocess(acc, gyro)  # warm the imports and caches of this process once
    for i in range(args.repeats):
        print(f"round {i + 1}/{args.repeats}", file=sys.stderr)
        cmds = cli_commands(acc, gyro, work / f"round{i}")  # fresh run directories: each round runs
        w, c, calib = run_imutk(binary, acc, gyro, work)
        t["calib"].append(calib)
        runs: list[tuple[str, tuple[float, float]]] = [("imutk", (w, c))]
        runs += [(k, run_cli(cmds[k], work)) for k in ("complete", "accel", "startup")]
        runs.append(("plain", run_plain_pyswarms(plain, work)))
        runs.append(("floor", timed([sys.executable, "-c", IMPORT_FLOOR], work, "the import floor")[1:]))
        runs += [(k, run_cli(cmds[k], work)) for k in ("sphere", "help", "list")]
        for k, (w, c) in runs:
            t[k].append(w)
            cpu[k].append(c)
        last = inprocess(acc, gyro)
        t["inproc"].append(last["total"])
        parts["setup"].append(last["setup"])
        parts["fit"].append(last["fit"])
        parts["cpu"].append(last["cpu"])
    med = {k: statistics.median(v) for k, v in t.items()}
    ps = {k: statistics.median(v) for k, v in parts.items()}

    cmed = {k: statistics.median(v) for k, v in cpu.items() if v}

    def row(label: str, key: str, ref: str | None, note: str = "") -> list[str]:
        ratio = f"{med[key] / med[ref]:.2f}" if ref else ""
        c = cmed.get(key)
        cpu_ratio = f"{c / cmed[ref]:.2f}" if ref and c is not None and ref in cmed else ""
        spread = f"{min(t[key]):.3f}-{max(t[key]):.3f}"
        return [label, f"{med[key]:.3f}", spread, "" if c is None else f"{c:.3f}", ratio, cpu_ratio, note]

    rows = [
        row("IMU-TK test_imu_calib, whole process", "imutk", None),
        row("IMU-TK calibrateAccGyro (its CALIB_SECONDS)", "calib", None, "from loaded data; acc fits for k = 2..10"),
        row(
            "metaopt complete calibration command, whole process",
            "complete",
            "imutk",
            "imu_gyro_gravity + lm: both sections of calibration.yaml; ratio to IMU-TK's whole process",
        ),
        row("metaopt accelerometer command (imu_accel_tri9 + lm)", "accel", "imutk", "ratio to IMU-TK's whole process"),
        row(
            f"python -c '{IMPORT_FLOOR}'",
            "floor",
            "imutk",
            "the libraries the complete command cannot run without, imported and nothing else; ratio to IMU-TK's "
            "whole process",
        ),
        row(
            "python -m metaopt, a 1-evaluation sphere job (start-up)",
            "startup",
            "complete",
            "ratio: share of the complete command",
        ),
        row(
            "metaopt in-process from the files",
            "inproc",
            "calib",
            f"set-up {ps['setup']:.3f} s + lm fit {ps['fit']:.3f} s ({last['evals']} evaluations), "
            f"CPU {ps['cpu']:.3f} s; ratio to calibrateAccGyro",
        ),
    ]
    startup_rows = [
        row("the same run as a plain pyswarms script (below)", "plain", None, "GlobalBestPSO, 20 x 50 evaluations"),
        row("python -m metaopt problem=sphere optimizer=pso budget=1000", "sphere", "plain", "target <= 1.5"),
        row("python -m metaopt --help", "help", None, "target < 0.5 s"),
        row("python -m metaopt list", "list", None, "target < 0.5 s"),
    ]
    sweep_rows = sweep_cpu_per_job(args.sweep_jobs, min(args.repeats, 3), work) if args.sweep_jobs > 2 else []
    sweep_line = [f"'{a}'" if "(" in a else a for a in sweep_command(args.sweep_jobs, "local", [], Path("DIR"))]
    g = last["problem"]
    cli_acc, cli_gyro = cli_residuals(work / f"round{args.repeats - 1}")
    tk_acc, tk_gyro = imutk_residuals(work / "full_precision.calib", g)
    res_rows = [
        ["metaopt (in-process)", f"{last['acc_rms']:.6f}", f"{last['gyro_rms_deg']:.4f}"],
        [
            "metaopt (command, calibration.yaml)",
            "n/a" if cli_acc is None else f"{cli_acc:.6f}",
            "n/a" if cli_gyro is None else f"{cli_gyro:.4f}",
        ],
        ["IMU-TK (its parameters in metaopt's costs)", f"{tk_acc:.6f}", f"{tk_gyro:.4f}"],
    ]
    out = [
        header("metaopt vs IMU-TK: from file to calibration (shared Xsens recording)"),
        f"{args.repeats} rounds, interleaved (IMU-TK, then the metaopt commands, then metaopt in-process, "
        "then the start-up commands); medians and min-max of wall seconds, median CPU seconds (user + system of "
        "the process and its children). The commands are the README's, "
        "as printed (only `hydra.run.dir` added).\n",
        table(COLUMNS, rows, "lrrrrrl"),
        "\nStart-up (whole processes, same rounds):\n",
        table(COLUMNS, startup_rows, "lrrrrrl"),
        "\nThe plain pyswarms script:\n\n```python\n" + PLAIN_PYSWARMS + "```\n",
        *(
            [
                f"\nA sweep of {args.sweep_jobs} trivial jobs (`python {' '.join(sweep_line)}`,"
                " the default launcher), CPU per job = (CPU of the sweep - CPU of the same 2-job sweep just before it) "
                f"/ {args.sweep_jobs - 2}, median of {min(args.repeats, 3)} interleaved repeats "
                "(`benchmarks/bench_sweep_overhead.py`: both launchers, compositions counted):\n",
                table(["sweeper", "CPU ms per job", "ratio to Hydra's basic sweeper"], sweep_rows),
            ]
            if sweep_rows
            else []
        ),
        "\nResiduals reached (accelerometer: RMS of ||a|| - g over metaopt's static samples, k = 6; "
        "gyro: RMS angle between predicted and measured gravity direction over the 37 transitions):\n",
        table(["tool", "acc RMS m/s^2", "gyro RMS deg"], res_rows),
    ]
    lengths = [int(s) for s in args.lengths.split(",") if s.strip()]
    if lengths:
        out += [
            "\nRecording length: synthetic recordings (make_synthetic, more poses, 100 Hz) written as text files; "
            f"the complete calibration in-process from the files (loading included), median of "
            f"{min(args.repeats, 3)} interleaved runs:\n",
            scaling(lengths, min(args.repeats, 3), work),
        ]
    text = "\n".join(out)
    print(text)
    write_output([text], args.out)


if __name__ == "__main__":
    main()
