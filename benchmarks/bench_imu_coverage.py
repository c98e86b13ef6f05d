"""What the poses of a recording can tell, and the main command's two stages.

Usage::

    python benchmarks/bench_imu_coverage.py [--out benchmarks/results/imu_coverage.md] [--seeds 0 1 2 ...]

1. **Half the poses.** The accelerometer (tri9, LM on the moments cost) calibrated from half the
   static intervals of a recording (odd ones, even ones, first half, second half; the still
   period always kept, ``problems.imu.data.subset.keep_poses``), judged on itself and on the full
   recording (the verdict's ratio to the floor of the full recording), beside what the coverage
   report of the half recording said (``problems.imu.judge.coverage``: poorly covered or not, the
   direction to add, the predicted sd cut) and its sd of the scales against the full recording's.
   On the shared Xsens recording when found (``$METAOPT_XSENS_DIR``), and on the built-in synthetic one.
2. **How many poses.** The same with ``n`` intervals spread over the recording, ``n`` = 9 ... all:
   the ratio on the full recording (median and worst over 5 synthetic seeds, and on the shared
   recording), which decides the recommended minimum (``MIN_POSES``, docs/IMU.md section 11).
3. **The main command's two stages.** ``python -m metaopt problem=imu_accel optimizer=hod`` as a
   user runs it, seeds 0-9: HOD's own residual and ratio, and after the default LM polish.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from _imu_common import GRAVITY, REPO, header, table, write_output

from metaopt.errors import MetaoptError
from problems.imu.data.dataset import DataOptions, Dataset, load_dataset
from problems.imu.data.subset import kept_poses
from problems.imu.fit.accel import ImuAccel
from problems.imu.fit.moments import calibrate_accelerometer
from problems.imu.judge.coverage import MIN_POSES, coverage, direction_name, interval_means


def _xsens() -> DataOptions | None:
    d = Path(os.environ.get("METAOPT_XSENS_DIR", REPO.parent / "shared" / "data" / "xsens"))
    acc = d / "xsens_acc.mat"
    return DataOptions(data=str(acc), gravity=GRAVITY) if acc.is_file() else None


def _subset_dataset(full: Dataset, keep: list[int]) -> Dataset:
    assert full.static is not None
    o = full.options
    rec, st = kept_poses(full.recording, full.static, keep, o.t_init)  # the intervals as the full recording found them
    return Dataset(rec, None, full.gravity, st, None, o)


def _fit(ds: Dataset) -> tuple[np.ndarray, ImuAccel]:
    assert ds.static is not None
    x9, _ = calibrate_accelerometer(ds.static.samples(ds.recording.acc), ds.gravity)
    return x9, ImuAccel.from_dataset(ds, model="tri9", cost="moments")


def _scale_sd(prob: ImuAccel, x9: np.ndarray) -> float:
    unc = prob.uncertainty(x9)
    return float(np.mean([unc.sd_by_name()[n] / abs(v) for n, v in zip(unc.names, unc.values, strict=True)
                          if n.startswith("s_")]))  # fmt: skip


def halves(name: str, full: Dataset) -> tuple[str, list[list[object]]]:
    assert full.static is not None
    G = len(full.static)
    x_full, p_full = _fit(full)
    sd_full = _scale_sd(p_full, x_full)
    rows = []
    for label, keep in [
        ("odd intervals", list(range(1, G, 2))),
        ("even intervals", list(range(2, G, 2))),
        ("first half", list(range(1, G // 2 + 1))),
        ("second half", list(range(G // 2, G))),
    ]:
        sub = _subset_dataset(full, keep)
        x9, p_sub = _fit(sub)
        own = p_sub.verdict(x9)
        on_full = p_full.verdict(x9)
        assert sub.static is not None
        cov = coverage(interval_means(sub.static.samples(sub.recording.acc), sub.static.lengths), x9, full.gravity)
        best = min(cov.next_pose_sd_ratio.items(), key=lambda kv: kv[1])
        rows.append([
            name, label, len(sub.static), cov.n_poses, f"{own.ratio:.3f} ({own.verdict})", f"{on_full.ratio:.3f}",
            "yes" if cov.poorly_covered else "no", direction_name(cov.weakest_direction, signed=False),
            f"{direction_name(cov.next_pose)}: {best[0]} -{100 * (1 - best[1]):.0f} %",
            f"{_scale_sd(p_sub, x9) / sd_full:.2f}",
        ])  # fmt: skip
        print(f"{name} {label}: own {own.ratio:.3f}, on full {on_full.ratio:.3f}", file=sys.stderr)
    return f"full recording: {G} static intervals, ratio of its own LM fit {p_full.verdict(x_full).ratio:.3f}", rows


def pose_counts(name: str, fulls: list[Dataset]) -> list[list[object]]:
    assert fulls[0].static is not None
    G = min(len(f.static) for f in fulls if f.static is not None)
    rows = []
    for n in sorted({9, 10, 12, 15, 18, 21, 25, G - 1}):
        if n > G - 1:
            continue
        ratios, poor, refused = [], 0, 0
        for full in fulls:
            assert full.static is not None
            g = len(full.static)
            keep = sorted({round(v) for v in np.linspace(1, g - 1, n)})
            sub = _subset_dataset(full, keep)
            try:
                x9, _ = _fit(sub)
            except MetaoptError:  # fewer distinct poses than parameters: refused, as the command line does
                refused += 1
                continue
            _, p_full = _fit(full)
            ratios.append(p_full.verdict(x9).ratio)
            assert sub.static is not None
            Y = sub.static.samples(sub.recording.acc)
            poor += coverage(interval_means(Y, sub.static.lengths), x9, full.gravity).poorly_covered
        med = f"{statistics.median(ratios):.3f}" if ratios else "-"
        rows.append([name, n, med, f"{max(ratios):.3f}" if ratios else "-", f"{poor} of {len(ratios)}", refused])
        print(f"{name} n={n}: {med}", file=sys.stderr)
    return rows


def main_command(seeds: list[int]) -> list[list[object]]:
    rows = []
    env = {**os.environ, "MPLBACKEND": "Agg"}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            run = Path(tmp) / f"s{seed}"
            cmd = [sys.executable, "-m", "metaopt", "problem=imu_accel", "optimizer=hod", f"seed={seed}",
                   f"hydra.run.dir={run}"]  # fmt: skip
            p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp, timeout=900)
            if p.returncode != 0:
                raise SystemExit(p.stderr)
            rec = json.loads((run / "result.json").read_text())
            alone, final = rec["before_polish"]["verdict"], rec["solution"]["verdict"]
            evals = rec["before_polish"]["n_evals"]
            rows.append([seed, f"{alone['residual']:.4g}", f"{alone['ratio']:.1f}", alone["verdict"],
                         f"{final['residual']:.5g}", f"{final['ratio']:.3f}", final["verdict"],
                         evals, rec["n_evals"] - evals])  # fmt: skip
            print(f"main command seed {seed}: {alone['ratio']:.1f} -> {final['ratio']:.3f}", file=sys.stderr)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None)
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    args = ap.parse_args()
    xs = _xsens()
    recordings: list[tuple[str, Dataset]] = []
    if xs is not None:
        recordings.append(("Xsens", load_dataset(xs, require_static=True)))
    else:
        print("shared Xsens recording not found: its rows are left out", file=sys.stderr)
    recordings.append(("synthetic seed 0", load_dataset(DataOptions(), require_static=True)))
    notes, half_rows = [], []
    for name, ds in recordings:
        note, rows = halves(name, ds)
        notes.append(f"- {name}: {note}")
        half_rows += rows
    synth = [load_dataset(DataOptions(data_seed=s), require_static=True) for s in range(5)]
    count_rows = pose_counts("synthetic seeds 0-4", synth)
    if xs is not None:
        count_rows += pose_counts("Xsens", [recordings[0][1]])
    main_rows = main_command(args.seeds)
    alone = [float(r[2]) for r in main_rows]
    final = [float(r[5]) for r in main_rows]
    parts = [
        header("Pose coverage, and the main command's two stages"),
        "## 1. Calibrated from half the poses, judged on the full recording\n",
        "tri9 by LM on the moments cost of the kept intervals (the still period always kept). *own*: the verdict's "
        "ratio on the half recording itself; *on full*: the same calibration's ratio to the floor of the full "
        "recording; *poor*: the coverage report of the half recording says a direction is poorly covered; "
        "*next pose*: the pose it says to add and the largest predicted sd cut; *scale sd*: the mean relative sd "
        "of the scales of the half recording over the full recording's.\n",
        "\n".join(notes) + "\n",
        table(
            [
                "recording",
                "kept",
                "intervals",
                "poses",
                "own ratio",
                "on full",
                "poor",
                "least covered",
                "next pose",
                "scale sd x",
            ],
            half_rows,
            "llrrrrllll",
        ),
        "## 2. How many poses: n intervals spread over the recording, judged on the full recording\n",
        f"Ratio to the full recording's floor of the calibration from n intervals (median and worst over the "
        f"recordings), and how often the coverage report called it poorly covered. Recommended minimum in the "
        f"code: MIN_POSES = {MIN_POSES}.\n",
        table(["recording", "n", "median ratio on full", "worst", "poorly covered", "refused (< 9 poses)"], count_rows),
        "## 3. The main command, as a user runs it\n",
        "`python -m metaopt problem=imu_accel optimizer=hod seed=S` (built-in synthetic recording, budget 10000, "
        "default polish=auto): the verdict of HOD alone (`before_polish` in result.json) and after the LM polish.\n",
        table(
            [
                "seed",
                "HOD residual m/s^2",
                "HOD ratio",
                "HOD verdict",
                "final residual",
                "final ratio",
                "final verdict",
                "HOD evals",
                "polish evals",
            ],
            main_rows,
            "rrrlrrlrr",
        ),
        f"\nMedian over seeds {', '.join(map(str, args.seeds))}: HOD alone ratio {statistics.median(alone):.1f} "
        f"({min(alone):.1f}-{max(alone):.1f}); after the polish {statistics.median(final):.3f} "
        f"({min(final):.3f}-{max(final):.3f}).\n",
    ]
    print("\n".join(parts))
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
