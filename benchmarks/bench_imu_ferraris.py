"""imucal's FerrarisCalibration beside imu_ferraris (LM, hod_adaptive) on imucal's own example session.

Side by side, interleaved, ``--repeats`` times (times are medians with their range), from the
session in memory (imucal: its DataFrame and section list; metaopt: the same samples read by
:func:`problems.imu.ferraris.session.load_session`):

1. imucal 2.6: ``ferraris_regions_from_section_list`` + ``FerrarisCalibration().compute``, its
   closed form (Ferraris et al. 1995), with the example's settings (102.4 Hz, g = 9.81,
   expected angle -360);
2. ``imu_ferraris`` by ``minimize(problem, "lm")`` from the box centre (problem built from the
   session, included in the time);
3. ``imu_ferraris`` by ``hod_adaptive`` alone (``--hod-budget`` evaluations, ``--seeds``) and
   then polished by LM (``metaopt.polish.polish``, as ``polish=auto`` does on the command line);
4. ``imu_ferraris`` with ``face_weights=equal`` by LM: the faces' components all weighted alike,
   no placement model (what the placement model changes).

Every parameter of imucal's model (``problems.imu.ferraris.model``; imucal's deg/s converted to
rad/s) with the difference to imucal in units of the project's sd, then the calibrated residuals
in the project's metrics: RMS of ``||a|| - g`` over the faces' samples, RMS of the face-mean
residuals, RMS error angle of the three turns (the calibrated rate integrated as a rotation),
the verdicts, evaluations and time. For the biases the first-order difference expected between
the two estimators is printed beside the measured one (docs/IMU.md section 15).

Usage::

    python benchmarks/bench_imu_ferraris.py [--repeats 7] [--hod-budget 50000] [--seeds 0,1,2]
        [--out benchmarks/results/imu_ferraris.md]
"""

from __future__ import annotations

import argparse
import statistics
from typing import Any

import numpy as np
import pandas as pd
from _imu_common import header, table, timed, write_output

from metaopt import minimize
from metaopt.polish import polish
from problems.imu.ferraris import ImuFerraris, load_session
from problems.imu.ferraris.model import calibration_matrix, parameters_of
from problems.imu.ferraris.session import EXAMPLE_RATE, EXAMPLE_SECTIONS, EXAMPLE_SESSION

DEG = np.pi / 180.0


def run_imucal(frame: pd.DataFrame, sections: pd.DataFrame) -> Any:
    from imucal import FerrarisCalibration, ferraris_regions_from_section_list

    regions = ferraris_regions_from_section_list(frame, sections)
    return FerrarisCalibration().compute(
        regions, sampling_rate_hz=EXAMPLE_RATE, from_acc_unit="m/s^2", from_gyr_unit="deg/s"
    )


def imucal_params(info: Any) -> np.ndarray:
    """imucal's calibration as the 33 named parameters (gyro bias and K_ga to rad/s)."""
    return np.concatenate(
        [
            parameters_of(info.K_a @ info.R_a, info.b_a),
            parameters_of(info.K_g @ info.R_g, DEG * info.b_g, DEG * info.K_ga),
        ]
    )


def run_lm(session: Any, face_weights: str = "placement") -> tuple[ImuFerraris, Any]:
    p = ImuFerraris.from_session(session, face_weights=face_weights)
    return p, minimize(p, "lm", budget=5000, seed=0)


def expected_bias_difference(p: ImuFerraris, x: np.ndarray) -> np.ndarray:
    """First order, ours minus imucal's: along the calibrated axis, ``K_ii (m_i - b_i) + sum_j K_ij (m_j - b_j) = 0``
    for the pair's raw midpoint ``m``; imucal takes ``b_i = m_i``."""
    K, b = calibration_matrix(x[None, :12])
    K, b = K[0], b[0]
    mid = 0.5 * (p.evidence_.face_acc[0::2] + p.evidence_.face_acc[1::2])  # (pair i, axis)
    out = np.empty(3)
    for i in range(3):
        cross = sum(K[i, j] * (mid[i, j] - b[j]) for j in range(3) if j != i)
        out[i] = cross / K[i, i]
    return out


def fmt(v: float) -> str:
    return f"{v:.6g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--hod-budget", type=int, default=50000)
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]

    frame = pd.read_csv(EXAMPLE_SESSION, header=0, index_col=0)
    sections = pd.read_json(EXAMPLE_SECTIONS).T
    session = load_session(EXAMPLE_SESSION, EXAMPLE_SECTIONS)

    times: dict[str, list[float]] = {"imucal": [], "lm": []}
    info = lm = problem = None
    for _ in range(args.repeats):  # interleaved
        info, wall, _cpu = timed(lambda: run_imucal(frame, sections))
        times["imucal"].append(wall)
        (problem, lm), wall, _cpu = timed(lambda: run_lm(session))
        times["lm"].append(wall)
    assert info is not None and lm is not None and problem is not None
    p = problem
    ref = imucal_params(info)
    x_lm = np.asarray(lm.x)
    unc = p.uncertainty(x_lm)
    sd = unc.sd

    hod_runs = []
    for seed in seeds:
        alone, wall, _ = timed(lambda seed=seed: minimize(p, "hod_adaptive", budget=args.hod_budget, seed=seed))
        polished, wall_p, _ = timed(lambda alone=alone: polish(p, alone))
        hod_runs.append((seed, alone, wall, polished, wall_p))
    x_hod = np.asarray(hod_runs[0][3].x)  # seed 0, polished
    p_eq, lm_eq = run_lm(session, "equal")
    x_eq = np.asarray(lm_eq.x)

    rows = []
    for k, name in enumerate(p.param_names or ()):
        rows.append(
            [
                f"`{name}`",
                fmt(ref[k]),
                fmt(x_lm[k]),
                f"{(x_lm[k] - ref[k]) / sd[k]:+.2f}",
                f"{(x_hod[k] - ref[k]) / sd[k]:+.2f}",
                f"{(x_eq[k] - ref[k]) / sd[k]:+.2f}",
                f"{sd[k]:.2g}",
            ]
        )
    z = (x_lm - ref) / sd
    worst = int(np.argmax(np.abs(z)))
    expected = expected_bias_difference(p, x_lm)
    bias_rows = [
        [f"`acc_b_{a}`", f"{x_lm[i] - ref[i]:+.3g}", f"{expected[i]:+.3g}", f"{sd[i]:.2g}"] for i, a in enumerate("xyz")
    ]

    def residual_row(label: str, prob: ImuFerraris, x: np.ndarray, evals: str, time_s: str) -> list[str]:
        rep = prob.solution_report(x)
        acc_v, gyr_v = prob.verdicts(x)
        return [
            label,
            f"{rep.static_norm_rms_m_s2:.6f}",
            f"{rep.face_residual_rms_m_s2:.5f}",
            f"{rep.turn_error_rms_deg:.4f}",
            f"{acc_v.verdict} ({acc_v.ratio:.3f})",
            f"{gyr_v.verdict if gyr_v else '-'} ({gyr_v.ratio if gyr_v else 0:.2f})",
            evals,
            time_s,
        ]

    def span(v: list[float]) -> str:
        return f"{statistics.median(v) * 1e3:.1f} ({min(v) * 1e3:.1f}-{max(v) * 1e3:.1f})"

    res_rows = [
        residual_row("imucal FerrarisCalibration (closed form)", p, ref, "-", span(times["imucal"])),
        residual_row("imu_ferraris, optimizer=lm", p, x_lm, str(lm.n_evals), span(times["lm"])),
    ]
    for seed, alone, wall, polished, wall_p in hod_runs:
        res_rows.append(
            residual_row(
                f"hod_adaptive alone, seed {seed}", p, np.asarray(alone.x), str(alone.n_evals), f"{wall * 1e3:.0f}"
            )
        )
        res_rows.append(
            residual_row(
                f"hod_adaptive + LM polish, seed {seed}",
                p,
                np.asarray(polished.x),
                str(polished.n_evals),
                f"{(wall + wall_p) * 1e3:.0f}",
            )
        )
    res_rows.append(residual_row("imu_ferraris, face_weights=equal, lm", p_eq, x_eq, str(lm_eq.n_evals), "-"))

    acc_v, gyr_v = p.verdicts(x_lm)
    within = np.abs(z) <= 1.0
    parts = [
        header("imucal's Ferraris calibration beside imu_ferraris, on imucal's example session"),
        f"Session: imucal's `example_ferraris_session.csv` and section list ({session.n_samples} samples at "
        f"{session.rate} Hz), g = {p.gravity} m/s^2, turns of {p.turn_angle_deg:g} deg. The project's sd: "
        f"{unc.method}.\n",
        "## Every parameter\n",
        "Differences to imucal in units of the project's sd (LM's uncertainty at its solution); hod_adaptive is "
        f"seed {seeds[0]} after its LM polish. Gyroscope biases in rad/s, K_ga (`G_ij`) in rad/s per m/s^2.\n",
        table(
            [
                "parameter",
                "imucal",
                "imu_ferraris lm",
                "lm - imucal (sd)",
                "hod_adaptive+lm (sd)",
                "equal weights (sd)",
                "sd",
            ],
            rows,
        ),
        f"LM within 1 sd of imucal on {int(within.sum())} of {z.size} parameters; the largest difference is "
        f"`{p.param_names[worst] if p.param_names else worst}` at {z[worst]:+.2f} sd.\n",
        "## Why the accelerometer biases differ\n",
        "imucal reads each bias from its own pair of faces in raw units, `b_i = (mean(i_p) + mean(i_a))_i / 2` "
        "(its Eq. 20); the fit asks each face's calibrated mean to read `+-g` along the calibrated axis, where a "
        "tilted face moves only the components across. To first order the two differ by the calibrated "
        "misalignment times the pair's raw midpoint across its axis, `sum_(j != i) K_ij (m_j - b_j) / K_ii`:\n",
        table(["bias", "lm - imucal, measured", "expected, first order", "sd"], bias_rows),
        "## Calibrated residuals, verdicts and time\n",
        "Static norm error: RMS of `||a|| - g` over the six faces' samples, m/s^2; face residual: RMS of the 18 "
        "face-mean residuals, m/s^2; turn error: RMS over the three turns of the error angle of the calibrated "
        "rotation, deg. Verdicts with their ratio to the predicted floor. Time in ms from the session in memory "
        f"(imucal and LM: median (range) of {args.repeats} interleaved repeats; hod_adaptive: one run, "
        f"{args.hod_budget} evaluations).\n",
        table(
            [
                "calibration",
                "static norm error",
                "face residual",
                "turn error",
                "accelerometer verdict",
                "gyroscope verdict",
                "evaluations",
                "time ms",
            ],
            res_rows,
        ),
        "## Verdict on imucal's recording\n",
        f"- accelerometer: {acc_v.headline()}\n- gyroscope: {gyr_v.headline() if gyr_v else '-'}\n",
    ]
    text = "\n".join(parts)
    print(text)
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
