"""Synthetic data with known truth: LM estimates of the identifiable IMU models against the Cramer-Rao bound.

For several seeds of :func:`problems.imu.data.synthetic.make_synthetic` (through
``metaopt.get_problem(..., data="synthetic", data_seed=seed)``, the paper-magnitude truth):

* accelerometer, tri9 model, moments cost, LM: estimate, truth, CRB standard deviation
  (:func:`problems.imu.judge.crb.accel_crb`) and z-score per parameter;
* gyroscope, gravity method (9 parameters, still-period bias), LM: the same with
  :func:`problems.imu.judge.crb.gyro_crb` (bias as a nuisance with the still period's information).

Target (docs/IMU.md section 7): every estimate within 3 standard deviations of the truth.
The truth is put in the estimate's gauge: the tri9 body frame is the (orthogonalised)
accelerometer frame, so the accelerometer truth is the unique tri9 vector with the same
``K^T K`` (:func:`problems.imu.model.triad.gram_to_tri9`, checked here on the samples) and the gyro
truth is ``R0 K_g`` (:func:`problems.imu.data.synthetic.truth_in_accelerometer_frame`). If the bound
is attained, the z-scores are standard normal: RMS about 1, 99.7 % within 3.

Usage::

    python benchmarks/bench_imu_synthetic_crb.py [--seeds 10] [--out FILE]
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
from _imu_common import header, table, verdict, write_output

import metaopt
from metaopt.errors import MetaoptError
from problems.imu.data.synthetic import truth_in_accelerometer_frame
from problems.imu.judge.crb import CramerRao, accel_crb, gyro_crb
from problems.imu.model.triad import gram, gram_to_tri9, params_to_Kb, squared_norms

Z_LIMIT = 3.0


def lm_local() -> metaopt.Optimizer:
    return metaopt.get_optimizer("lm", restarts=False)


def accel_case(seed: int) -> dict[str, Any]:
    """tri9 LM estimate, tri9 truth, CRB of one synthetic recording."""
    prob = metaopt.get_problem("imu_accel", data="synthetic", data_seed=seed, model="tri9", cost="moments")
    truth = prob.dataset.truth
    Kt, bt = truth.acc_K()[None], truth.acc_bias[None]
    x_true = gram_to_tri9(gram(Kt), bt)[0]
    acc = prob.dataset.recording.acc
    Y = acc[prob.dataset.static.mask(acc.shape[0])]
    # the gauge change leaves every norm unchanged: ||K_tri9 (y - b)|| = ||S M (y - b)||
    K9, b9 = params_to_Kb(x_true[None], "tri9")
    gauge = float(np.max(np.abs(np.sqrt(squared_norms(K9, b9, Y)) - np.sqrt(squared_norms(Kt, bt, Y)))))
    res = metaopt.minimize(prob, lm_local(), budget=5000, seed=0)
    bound = accel_crb(x_true, Y, prob.gravity, truth.acc_noise)
    try:  # the paper's 12-parameter model: singular information (3 flat directions)
        accel_crb(truth.acc_params12(), Y, prob.gravity, truth.acc_noise, model="paper12")
        singular = "not detected"
    except MetaoptError:
        singular = "singular, as expected"
    return {
        "x": res.x,
        "truth": x_true,
        "bound": bound,
        "gauge": gauge,
        "paper12": singular,
        "rms": prob.static_norm_rms(res.x),
        "n": Y.shape[0],
        "intervals": len(prob.dataset.static),
    }


def gyro_case(seed: int) -> dict[str, Any]:
    """Gravity-method LM estimate, truth in the accelerometer frame, CRB of one synthetic recording."""
    prob = metaopt.get_problem("imu_gyro", data="synthetic", data_seed=seed, method="gravity")
    res = metaopt.minimize(prob, lm_local(), budget=5000, seed=0, x0=prob.initial_guess())
    ds = prob.dataset
    truth, rec, st = ds.truth, ds.recording, ds.static
    x12 = truth_in_accelerometer_frame(truth)
    acc_true = gram_to_tri9(gram(truth.acc_K()[None]), truth.acc_bias[None])[0]
    n_init = int(np.searchsorted(rec.t, rec.t[0] + 50.0, side="left"))  # the problem's t_init = 50 s
    full = gyro_crb(
        rec.t,
        rec.gyro,
        rec.acc,
        st.starts,
        st.stops,
        acc_true,
        x12,
        truth.gyro_noise,
        acc_noise=truth.acc_noise,
        gravity=prob.gravity,
        n_init=n_init,
    )
    bound = CramerRao(full.cov[3:, 3:], full.names[3:])
    ang = prob.direction_residuals_deg(res.x)
    return {
        "x": res.x,
        "truth": x12[3:],
        "bound": bound,
        "rms_deg": float(np.sqrt(np.mean(ang**2))),
        "transitions": ang.size,
    }


def _g(v: float) -> str:
    return f"{v:.10g}"


def detail_table(case: dict[str, Any]) -> str:
    b: CramerRao = case["bound"]
    z = b.z_scores(case["x"], case["truth"])
    rows = [
        [n, _g(e), _g(t), f"{e - t:.4g}", f"{s:.3g}", f"{zi:+.2f}", verdict(abs(zi) < Z_LIMIT)]
        for n, e, t, s, zi in zip(b.names, case["x"], case["truth"], b.sd, z, strict=True)
    ]
    return table(["parameter", "estimate", "truth", "error", "CRB sd", "z", "\\|z\\| < 3"], rows, "lrrrrrl")


def summary(name: str, cases: list[dict[str, Any]]) -> tuple[str, float]:
    names = cases[0]["bound"].names
    Z = np.array([c["bound"].z_scores(c["x"], c["truth"]) for c in cases])
    rows = [
        [f"seed {i}", *[f"{v:+.2f}" for v in Z[i]], f"{np.mean(np.abs(Z[i]) < Z_LIMIT):.2f}"] for i in range(len(Z))
    ]
    rows.append(["RMS z", *[f"{v:.2f}" for v in np.sqrt(np.mean(Z**2, axis=0))], ""])
    rows.append(["max \\|z\\|", *[f"{v:.2f}" for v in np.max(np.abs(Z), axis=0)], ""])
    rows.append(["fraction \\|z\\| < 3", *[f"{v:.2f}" for v in np.mean(np.abs(Z) < Z_LIMIT, axis=0)], ""])
    frac = float(np.mean(np.abs(Z) < Z_LIMIT))
    text = f"### {name}: z-scores over seeds\n\n" + table(["", *names, "within 3 sd"], rows)
    text += (
        f"\nOverall: {frac:.3f} of {Z.size} estimates within 3 sd ({verdict(frac == 1.0)} for 'all'; for a standard "
        f"normal 0.997, i.e. {0.0027 * Z.size:.1f} of {Z.size} expected outside by chance); "
        f"RMS z over everything {float(np.sqrt(np.mean(Z**2))):.2f} (1 if the bound is "
        "attained).\n"
    )
    return text, frac


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--out", help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    parts = [header("Synthetic IMU data: LM estimates against the Cramer-Rao bound")]
    print(parts[0], flush=True)
    acc = [accel_case(s) for s in range(args.seeds)]
    gyr = [gyro_case(s) for s in range(args.seeds)]
    a0, g0 = acc[0], gyr[0]
    parts.append(
        "Recordings: `make_synthetic(seed)` defaults (paper-magnitude truth `default_truth('paper')`: accelerometer "
        "noise 1.35 counts ~ 0.008 m/s², gyro noise 28 counts ~ 0.0056 rad/s per axis, rounding to counts, "
        "Earth rate in the gyro signal, 30 poses), static intervals detected at k = 6 "
        f"(seed 0: {a0['intervals']} intervals, {a0['n']} static samples, {g0['transitions']} transitions).\n\n"
        "Bounds: accelerometer `accel_crb` (radial residual ‖a‖-g per static sample, sd σ‖Kᵀv‖ with σ² = noise² + "
        "1/12, the per-sample direction a nuisance); gyro `gyro_crb` (gyro noise propagated through the "
        "integration of each transition, the noise of the static means behind u_k, the still-period bias as a "
        "nuisance with prior information N_init/σ²), restricted to the 9 parameters of the gravity method.\n\n"
        f"Gauge check (seed 0): max over static samples of \\|‖K_tri9(y-b)‖ - ‖S M (y-b)‖\\| = {a0['gauge']:.1e} "
        f"m/s² (the tri9 truth is the paper truth in the accelerometer frame). The 12-parameter model's "
        f"information matrix: {a0['paper12']}.\n"
    )
    parts.append(f"## Accelerometer (tri9), seed 0: RMS(‖a‖-g) {a0['rms']:.5f} m/s²\n\n" + detail_table(a0))
    parts.append(
        f"## Gyroscope (gravity method), seed 0: direction residual RMS {g0['rms_deg']:.3f}°\n\n" + detail_table(g0)
    )
    t_acc, f_acc = summary("Accelerometer (tri9)", acc)
    t_gyr, f_gyr = summary("Gyroscope (gravity)", gyr)
    parts += ["## Over seeds\n", t_acc, t_gyr]
    parts.append(
        f"Fraction within 3 sd over {args.seeds} seeds: accelerometer {f_acc:.3f}, gyroscope {f_gyr:.3f}. "
        "Units: biases in counts, scales in (m/s²)/count or (rad/s)/count, misalignments dimensionless. If the "
        "estimator attains the bound, mean z² is 1; the z of one recording are correlated across parameters, so "
        "single values near 3 are less rare than for independent normals. Not in the gyro bound: the fit's own "
        "(estimated) accelerometer calibration (measured separately: with the true one the gyro RMS z changes "
        "by less than 0.01), the Earth rate inside the still-period bias (a systematic error), and the equal "
        "weight the fit gives every transition (the bound weighs them by their noise).\n"
    )
    print("\n".join(parts[1:]), flush=True)
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
