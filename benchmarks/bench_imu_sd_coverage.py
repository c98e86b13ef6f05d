"""Do the reported standard deviations hold? Error over reported sd on held-out synthetic recordings.

For each pose count (12, 20, 30 poses after the still period) and noise level (1x and 3x the
default sensor's, :func:`problems.imu.data.synthetic.make_synthetic` ``n_poses`` and
``noise_scale``) and each seed: an LM fit of the accelerometer (tri9, moments cost) and of the
gyroscope (gravity method), then ``z = (estimate - truth) / sd`` per parameter for every
estimator of ``problem.uncertainty(x, errors=...)``, side by side. The truth is put in the
estimate's gauge (tri9: the same ``K^T K``; gyro: the truth in the fitted accelerometer's frame,
:func:`problems.imu.data.synthetic.truth_in_accelerometer_frame`), and the gyroscope bias (the
still-period mean of ``method=gravity``) is judged with its own sd.

Target (issue 17, docs/IMU.md section 11): per parameter group, RMS z within 0.8-1.25 and at
most 2 % of abs(z) above 3.

Usage::

    python benchmarks/bench_imu_sd_coverage.py [--seeds 24] [--out FILE]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from _imu_common import header, table, verdict, write_output

import metaopt
from problems.imu.data.synthetic import make_synthetic, truth_in_accelerometer_frame
from problems.imu.model.triad import gram, gram_to_tri9

POSES = (12, 20, 30)
NOISE = (1.0, 3.0)
ACC_ESTIMATORS = ("cr1", "cr2", "cr3", "white", "robust")
GYRO_ESTIMATORS = ("robust", "white")
ACC_GROUPS = {"biases": slice(0, 3), "scales": slice(3, 6), "misalignments": slice(6, 9)}
GYRO_GROUPS = {"scales": slice(0, 3), "misalignments": slice(3, 9)}
SEED_BASE = {1.0: 0, 3.0: 1000}  # other seeds at 3x: the same seed would scale the same noise draws
RMS_RANGE = (0.8, 1.25)
TAIL_MAX = 0.02


def _lm() -> metaopt.Optimizer:
    return metaopt.get_optimizer("lm", restarts=False)


def case(seed: int, poses: int, noise: float, folder: Path) -> dict[str, Any]:
    """z-scores of one recording: {"acc": {estimator: (9,)}, "gyro": {estimator: (9,)}, "gyro_bias": (3,)}."""
    rec, truth = make_synthetic(seed, n_poses=poses, noise_scale=noise, t_init=50.0)
    path = folder / f"s{seed}_p{poses}_n{noise:g}.txt"
    data = np.hstack([rec.t[:, None], rec.acc, rec.gyro])
    np.savetxt(path, data, fmt=["%.6f"] + ["%d"] * 6, header="t ax ay az gx gy gz", comments="")
    pa = metaopt.get_problem("imu_accel", data=str(path), gravity=truth.gravity, model="tri9", cost="moments")
    xa = metaopt.minimize(pa, _lm(), budget=5000, seed=0).x
    acc_truth = gram_to_tri9(gram(truth.acc_K()[None]), truth.acc_bias[None])[0]
    ua = {e: pa.uncertainty(xa, errors=e) for e in ACC_ESTIMATORS}
    acc = {e: u.z_scores(acc_truth) for e, u in ua.items()}
    cr2_over_white = float(np.mean((ua["cr2"].sd / ua["white"].sd) ** 2))
    pg = metaopt.get_problem("imu_gyro", data=str(path), gravity=truth.gravity, method="gravity")
    xg = metaopt.minimize(pg, _lm(), budget=5000, seed=0, x0=pg.initial_guess()).x
    K_acc = pg.acc_model.Kb(pg.acc_params[None, :])[0][0]
    g12 = truth_in_accelerometer_frame(truth, K_acc)
    us = {e: pg.uncertainty(xg, errors=e) for e in GYRO_ESTIMATORS}
    gyro = {e: u.z_scores(g12[3:]) for e, u in us.items()}
    ub = us["robust"]
    bias_z = (ub.fixed_values - truth.gyro_bias) / ub.fixed_sd
    path.unlink()
    return {"acc": acc, "gyro": gyro, "gyro_bias": bias_z, "cr2_over_white": cr2_over_white}


LABEL = {"cr1": "cr1 (before)", "robust": "robust (reported)"}


def _cell(z: np.ndarray) -> tuple[str, bool]:
    """``"RMS z / count above 3 / count"`` and whether the target holds."""
    rms, tail = float(np.sqrt(np.mean(z**2))), int(np.sum(np.abs(z) > 3))
    ok = RMS_RANGE[0] <= rms <= RMS_RANGE[1] and tail <= TAIL_MAX * z.size
    return f"{rms:.2f} / {tail}/{z.size}", ok


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=24)
    parser.add_argument("--out", help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    parts = [header("Reported standard deviations against the errors, synthetic recordings")]
    print(parts[0], flush=True)
    results: dict[tuple[int, float], list[dict[str, Any]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for poses in POSES:
            for noise in NOISE:
                seeds = range(SEED_BASE[noise], SEED_BASE[noise] + args.seeds)
                results[poses, noise] = [case(s, poses, noise, Path(tmp)) for s in seeds]
                print(f"done: {poses} poses, {noise:g}x noise", flush=True)
    parts.append(
        f"Recordings: `make_synthetic(seed, n_poses=P, noise_scale=F, t_init=50)`, seeds 0-{args.seeds - 1} at "
        f"1x and 1000-{999 + args.seeds} at 3x (one seed draws the same standard normals at any noise scale), "
        "paper-magnitude truth (`default_truth('paper')`: 1.35 and 28 counts of noise per axis at 1x), static "
        "intervals detected at k = 6 (P + 1 of them, the still period included). Fits: LM from the problem's "
        "start (accelerometer tri9 on the moments cost; gyroscope `method=gravity`). Each cell: RMS z / count of "
        f"abs(z) > 3 over seeds x parameters of the group. Target: RMS z {RMS_RANGE[0]}-{RMS_RANGE[1]}, at most "
        f"{TAIL_MAX:.0%} above 3 (**bold**: missed).\n"
    )
    missed: list[str] = []
    for sensor, ests, groups, chosen in (
        ("acc", ACC_ESTIMATORS, ACC_GROUPS, "robust"),
        ("gyro", GYRO_ESTIMATORS, GYRO_GROUPS, "robust"),
    ):
        rows = []
        for (poses, noise), cases in results.items():
            for e in ests:
                cells = []
                for group, sl in groups.items():
                    text, ok = _cell(np.concatenate([c[sensor][e][sl] for c in cases]))
                    cells.append(text if ok else f"**{text}**")
                    if not ok and e == chosen:
                        missed.append(f"{sensor} {group} at {poses} poses, {noise:g}x ({text})")
                if sensor == "gyro" and e == "robust":
                    text, ok = _cell(np.concatenate([c["gyro_bias"] for c in cases]))
                    cells.append(text if ok else f"**{text}**")
                    if not ok:
                        missed.append(f"gyro bias at {poses} poses, {noise:g}x ({text})")
                elif sensor == "gyro":
                    cells.append("")
                rows.append([str(poses), f"{noise:g}x", LABEL.get(e, e), *cells])
        cols = ["poses", "noise", "estimator", *groups] + (["bias (still-period mean)"] if sensor == "gyro" else [])
        name = "Accelerometer (tri9)" if sensor == "acc" else "Gyroscope (gravity)"
        parts.append(f"## {name}\n\n" + table(cols, rows, "lll" + "r" * (len(cols) - 3)))
    parts.append(
        f"Target met by the reported estimators in every cell: {verdict(not missed)}"
        + (f"; missed: {'; '.join(missed)}.\n" if missed else ".\n")
    )
    rows = [
        [
            str(poses),
            f"{noise:g}x",
            f"{np.mean([c['cr2_over_white'] for c in cases]):.2f}",
            f"{np.mean(np.concatenate([c['acc']['white'] ** 2 for c in cases])):.2f}",
        ]
        for (poses, noise), cases in results.items()
    ]
    parts.append(
        "Accelerometer, what the sandwich sees: the mean over recordings and parameters of the CR2 variance over "
        "the white one (1 if CR2 is unbiased, as it is for a linear model under white noise), beside the mean "
        "z^2 under the white sd (the true variance over the white one).\n\n"
        + table(["poses", "noise", "CR2 / white variance", "mean z^2 (white)"], rows, "llrr")
    )
    print("\n".join(parts[1:]), flush=True)
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
