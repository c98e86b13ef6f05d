"""Issue 22's IMU rows, measured side by side: the complete calibration against IMU-TK, in-process and at length.

Four rows (``rows()``, each a dict with ``what``, ``today``, ``target``, ``ratio``; imported by
``benchmarks/bench_lean.py``, printed as a Markdown table by ``python benchmarks/_lean_imu.py``):

1. the complete calibration command (``python -m metaopt problem=imu_gyro_gravity ... optimizer=lm``,
   ``allan.png`` checked to be written) as a whole process against IMU-TK's ``test_imu_calib`` as a
   whole process, CPU (user + system of the process and its children), ``--repeats`` interleaved
   pairs, median ratio with its min-max;
2. the README's ``calibrate()`` (fit, verdict, uncertainty, noise model, from the files) in this
   process, against IMU-TK's own CPU timer around ``calibrateAccGyro`` (``CALIB_CPU_SECONDS``,
   from loaded data), in the same rounds;
3. ``calibrate()`` on synthetic recordings (``make_synthetic`` with more poses, written as text
   files once and kept in ``--cache``) of 250,000 and 1,000,000 samples, each in a fresh process:
   CPU of the call, and CPU per million samples (linear in length when it stays flat);
4. the peak memory (``ru_maxrss``) and CPU of the same call on a 5,000,000-line recording.

Skips a row with its reason when the shared recording or the IMU-TK peer is absent.
Usage::

    python benchmarks/_lean_imu.py [--repeats 5] [--imutk-bin BIN] [--long 5000000] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _imu_common import GRAVITY, REPO, header, table, write_output
from bench_vs_imutk import cli_env, run_cli, synthetic_files, timed

PEER_ENV = "METAOPT_IMUTK_DIR"
BIN_ENV = "METAOPT_IMUTK_BIN"
SYNTHETIC_GRAVITY = 9.80665  # make_synthetic's gravity (standard)
LENGTHS = (250_000, 1_000_000)
CALIBRATE_IN_CHILD = """
import json, resource, sys, time
from problems.imu.calibrate import calibrate
c0, t0 = time.process_time(), time.perf_counter()
fit = calibrate(sys.argv[1], gyro_data=sys.argv[2], gravity=float(sys.argv[3]))
cpu, wall = time.process_time() - c0, time.perf_counter() - t0
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps({"cpu": cpu, "wall": wall, "rss_mb": rss, "verdicts": fit.verdicts}))
"""


def _xsens() -> tuple[Path, Path] | str:
    env = os.environ.get("METAOPT_XSENS_DIR")
    d = Path(env) if env else REPO.parent / "shared" / "data" / "xsens"
    acc, gyro = d / "xsens_acc.mat", d / "xsens_gyro.mat"
    if not (acc.is_file() and gyro.is_file()):
        return f"the shared Xsens recording is not in {d} (set METAOPT_XSENS_DIR)"
    return acc, gyro


def _imutk(given: str | None) -> Path | str:
    """IMU-TK's ``test_imu_calib``: ``given`` or ``$METAOPT_IMUTK_BIN``, else built with the peer's build.sh."""
    given = given or os.environ.get(BIN_ENV)
    if given:
        b = Path(given)
        b = b / "test_imu_calib" if b.is_dir() else b
        return b if b.is_file() else f"no test_imu_calib at {given}"
    env = os.environ.get(PEER_ENV)
    peer = Path(env) if env else REPO.parent / "shared" / "peers" / "imu_tk"
    if not (peer / "build.sh").is_file():
        return f"the IMU-TK peer (build.sh) is not in {peer} (set {PEER_ENV} or {BIN_ENV})"
    out = tempfile.mkdtemp(prefix="imutk_build_")
    print(f"building IMU-TK in {out} (about a minute) ...", file=sys.stderr)
    proc = subprocess.run(["nice", "-n", "10", "bash", str(peer / "build.sh"), out], capture_output=True, text=True)
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0 or not lines or not Path(lines[-1]).is_file():
        return f"IMU-TK did not build (exit {proc.returncode}): {proc.stderr.strip()[-300:]}"
    return Path(lines[-1])


def _run_imutk(binary: Path, acc: Path, gyro: Path, cwd: Path) -> tuple[float, float]:
    """(whole-process CPU s, CALIB_CPU_SECONDS) of one IMU-TK run."""
    err, _, cpu = timed([str(binary), str(acc), str(gyro)], cwd, "IMU-TK")
    m = re.search(r"CALIB_CPU_SECONDS\s+([0-9.eE+-]+)", err)
    return cpu, float(m.group(1)) if m else float("nan")


def _complete(acc: Path, gyro: Path, rundir: Path, work: Path) -> float:
    """CPU s of the complete calibration command, whole process; raises when allan.png is not written."""
    args = [
        "problem=imu_gyro_gravity",
        f"problem.data={acc}",
        f"problem.gyro_data={gyro}",
        f"problem.gravity={GRAVITY}",
        "optimizer=lm",
        f"hydra.run.dir={rundir}",
    ]
    _, cpu = run_cli(args, work)
    for name in ("calibration.yaml", "allan.png"):
        if not (rundir / name).is_file() or (rundir / name).stat().st_size == 0:
            raise RuntimeError(f"the complete calibration did not write {name} in {rundir}")
    return cpu


def _calibrate_here(acc: Path, gyro: Path) -> tuple[float, dict[str, str]]:
    from problems.imu.calibrate import calibrate

    c0 = time.process_time()
    fit = calibrate(acc, gyro_data=gyro, gravity=GRAVITY)
    return time.process_time() - c0, fit.verdicts


def _calibrate_child(acc: Path, gyro: Path, gravity: float) -> dict[str, Any]:
    proc = subprocess.run(
        [sys.executable, "-c", CALIBRATE_IN_CHILD, str(acc), str(gyro), str(gravity)],
        capture_output=True,
        text=True,
        env=cli_env(),
        cwd=REPO,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"calibrate() on {acc} failed: {proc.stderr[-600:]}")
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def _spread(v: list[float]) -> str:
    return f"{statistics.median(v):.2f}x (min-max {min(v):.2f}-{max(v):.2f}, {len(v)} pairs)"


def _synthetic(n: int, cache: Path) -> tuple[Path, Path, int]:
    acc, gyro = cache / f"synthetic_{n}_acc.txt", cache / f"synthetic_{n}_gyro.txt"
    meta = cache / f"synthetic_{n}.samples"
    if not (acc.is_file() and gyro.is_file() and meta.is_file()):
        cache.mkdir(parents=True, exist_ok=True)
        print(f"writing a synthetic recording of {n:,} samples to {cache} (once) ...", file=sys.stderr)
        acc, gyro, samples = synthetic_files(n, cache)
        meta.write_text(str(samples))
    return acc, gyro, int(meta.read_text())


def rows(
    repeats: int = 5,
    imutk_bin: str | None = None,
    long_lines: int = 5_000_000,
    cache: Path | None = None,
    notes: list[str] | None = None,
    lengths: tuple[int, ...] = LENGTHS,
) -> list[dict[str, str]]:
    """The four rows (``what``, ``today``, ``target``, ``ratio``), measured now; ``notes`` gets the details."""
    notes = notes if notes is not None else []
    cache = cache or Path(tempfile.gettempdir()) / "metaopt_lean_imu"
    out: list[dict[str, str]] = []
    xs, binary = _xsens(), _imutk(imutk_bin)
    what1 = "complete calibration (`imu_gyro_gravity`, lm, `allan.png` written), whole process / IMU-TK's whole process"
    what2 = "the README's `calibrate()` (fit, verdict, uncertainty, noise model) in-process / IMU-TK's calibrateAccGyro"
    if isinstance(xs, str) or isinstance(binary, str):
        reason = xs if isinstance(xs, str) else str(binary)
        out += [
            {"what": w, "today": f"skipped: {reason}", "target": t, "ratio": ""}
            for w, t in ((what1, "<= 2.0x"), (what2, "<= 0.4x"))
        ]
    else:
        acc, gyro = xs
        work = Path(tempfile.mkdtemp(prefix="lean_imu_"))
        _calibrate_here(acc, gyro)  # this process's imports, once (IMU-TK's timer excludes its start too)
        r1, r2, cpu = [], [], {"imutk": [], "calib": [], "complete": [], "calibrate": []}
        verdicts: dict[str, str] = {}
        for i in range(repeats):  # interleaved: the machine's load falls on all alike
            tk_cpu, tk_calib = _run_imutk(binary, acc, gyro, work)
            complete = _complete(acc, gyro, work / f"round{i}", work)
            here, verdicts = _calibrate_here(acc, gyro)
            for k, v in (("imutk", tk_cpu), ("calib", tk_calib), ("complete", complete), ("calibrate", here)):
                cpu[k].append(v)
            r1.append(complete / tk_cpu)
            r2.append(here / tk_calib)
        med = {k: statistics.median(v) for k, v in cpu.items()}
        out.append(
            {
                "what": what1,
                "today": f"{med['complete']:.2f} s CPU vs {med['imutk']:.2f} s",
                "target": "<= 2.0x",
                "ratio": _spread(r1),
            }
        )
        out.append(
            {
                "what": what2,
                "today": f"{med['calibrate']:.3f} s CPU vs {med['calib']:.3f} s",
                "target": "<= 0.4x",
                "ratio": _spread(r2),
            }
        )
        notes.append(f"Shared Xsens recording, verdicts {verdicts}; IMU-TK {binary}.")
    per_million: dict[int, float] = {}
    for n in (*lengths, long_lines):
        if n <= 0:
            continue
        acc_n, gyro_n, samples = _synthetic(n, cache)
        runs = [_calibrate_child(acc_n, gyro_n, SYNTHETIC_GRAVITY)]  # one: each costs seconds to minutes
        c = statistics.median(r["cpu"] for r in runs)
        rss = max(r["rss_mb"] for r in runs)
        per_million[n] = c / samples * 1e6
        each = ", ".join(f"{r['cpu']:.2f}" for r in runs)
        notes.append(
            f"{samples:,} samples: calibrate() {c:.2f} s CPU (runs: {each}), "
            f"{per_million[n]:.2f} s per million samples, peak memory {rss:,.0f} MB, verdicts {runs[0]['verdicts']}."
        )
        linear = ", ".join(f"{k:,}: {v:.2f}" for k, v in per_million.items())
        if n == 1_000_000:
            out.append(
                {
                    "what": f"`calibrate()` on a 1M-sample recording ({samples:,} samples)",
                    "today": f"{c:.2f} s CPU",
                    "target": "<= 5 s, linear in length",
                    "ratio": f"{c / 5.0:.2f}x the target; s CPU per million samples: {linear}",
                }
            )
        if n == long_lines:
            out.append(
                {
                    "what": f"peak memory, {samples:,}-line recording (`calibrate()`, whole child process)",
                    "today": f"{rss / 1024:.2f} GB, {c:.1f} s CPU",
                    "target": "<= 1.2 GB, time linear in length",
                    "ratio": f"{rss / 1024 / 1.2:.2f}x the target; s CPU per million samples: {linear}",
                }
            )
    return out


def markdown(rows_: list[dict[str, str]]) -> str:
    return table(
        ["what", "today", "target", "ratio"], [[r["what"], r["today"], r["target"], r["ratio"]] for r in rows_], "llll"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--imutk-bin", help="IMU-TK's test_imu_calib (or its build folder); default: built once")
    ap.add_argument("--long", type=int, default=5_000_000, help="lines of the long recording; 0 to skip")
    ap.add_argument("--cache", type=Path, help="folder of the synthetic recordings (default: a temp folder)")
    ap.add_argument("--lengths", default="250000,1000000", help="synthetic lengths of row 3 (1000000 gives the row)")
    ap.add_argument("--out", help="write the Markdown here too")
    args = ap.parse_args()
    notes: list[str] = []
    lengths = tuple(int(v) for v in args.lengths.split(",") if v.strip())
    found = rows(args.repeats, args.imutk_bin, args.long, args.cache, notes, lengths)
    text = "\n".join(
        [
            header("Issue 22, the IMU rows: metaopt against IMU-TK, in-process and at length"),
            f"{args.repeats} interleaved rounds for rows 1-2 (IMU-TK, the command, `calibrate()` here); CPU s "
            "(user + system; the machine is shared, so ratios, not seconds, are the figures to compare).\n",
            markdown(found),
            "\n" + "\n".join(f"- {n}" for n in notes) + "\n",
        ]
    )
    print(text)
    write_output([text], args.out)


if __name__ == "__main__":
    main()
