"""g-sensitivity of the gyroscope: the test's false alarms and power, the floor's verdict, the model that fits it.

1. Synthetic recordings without g-sensitivity (:func:`problems.imu.data.synthetic.make_synthetic`,
   the paper-magnitude truth, both noise levels scaled by 1 and by 3): how often each test
   reports g-sensitivity at the stated level ``p < G_SENSITIVITY_P`` (false alarms; target at
   most 5 %), and how often the truth-exact gyro calibration (``method=gravity``, the truth in
   the accelerometer frame) is judged "at the noise floor" (target at least 95 %).
   Side by side: the former judge (whole static intervals as detected, chi-square of the
   regression drop against the still-period white noise, threshold the 99.9 % point of the
   fitted residual) and the current one (inner edges trimmed where the gyro still turns,
   ``StaticIntervals.trimmed_for_gyro``; an F test against the residual scatter of the means;
   threshold the 99.9 % point of a perfect calibration's residual). The middle column, the F
   test on the whole intervals, tells the two changes of the test apart.
2. Power: recordings with a known g-sensitivity matrix ``G`` (``gyro_g_sensitivity``), the
   share detected by each test; and ``method=gravity_gsens`` fitted by LM: its ``G`` against
   the truth (z-scores over the judge's standard deviations).
3. The shared Xsens recording (``$METAOPT_XSENS_DIR``): ``method=gravity`` against
   ``method=gravity_gsens``, by LM, by pso and by LM from pso's best (a polish), residual and verdict.

The noise scale and ``G`` reach the problem through a private wrapper of the generator (the
dataset's ``make_synthetic``), nothing else of the problem changes.

Usage::

    python benchmarks/bench_imu_gsensitivity.py [--seeds 24] [--power-seeds 12] [--budget 6000] [--out FILE]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
from collections.abc import Iterator
from typing import Any

import numpy as np
from _imu_common import GRAVITY, header, table, timed, verdict, write_output, xsens_files

import metaopt
import problems.imu.data.dataset as dataset_module
from problems.imu.constants import EARTH_RATE
from problems.imu.data import synthetic
from problems.imu.data.synthetic import LATITUDE_DEG, truth_in_accelerometer_frame
from problems.imu.judge import gyro as judge
from problems.imu.judge.verdict import floor_threshold
from problems.imu.model.kinematics import direction_residual_degrees
from problems.imu.model.triad import apply_calibration

G_MAGNITUDES = (1e-5, 3e-5, 2e-4)  # rad/s per m/s^2: about 0.006, 0.017 and 0.11 deg/s per g
SHORT_POSES = (1.5, 3.0)  # s, static durations of the "short poses" recordings (default 3-8 s)
# (label, noise factor on both sensors, options of make_synthetic): the recordings without g-sensitivity
NO_G_CASES: tuple[tuple[str, float, dict[str, Any]], ...] = (
    ("1x", 1.0, {}),
    ("3x", 3.0, {}),
    ("3x, poses 1.5-3 s", 3.0, {"static_duration": SHORT_POSES}),
    # three times the shared recording's noise in counts (acc 9.9, gyro 81) on this truth's scales: an accelerometer
    # 7 times noisier in SI than the default, whose static detector lets more of each motion in
    (
        "acc 9.9, gyro 81 counts, poses 1.5-3 s",
        1.0,
        {"static_duration": SHORT_POSES, "acc_noise": 9.9, "gyro_noise": 81.0},
    ),
)
TARGET_FALSE_ALARMS = 0.05
TARGET_AT_FLOOR = 0.95


@contextlib.contextmanager
def synthetic_options(noise: float = 1.0, G: np.ndarray | None = None, **options: Any) -> Iterator[None]:
    """Problems built inside get recordings with both noise levels times ``noise``, the matrix ``G``, ``options``."""
    original = dataset_module.make_synthetic
    base = synthetic.default_truth()

    def make(**kw: Any) -> Any:
        levels = {"acc_noise": base.acc_noise * noise, "gyro_noise": base.gyro_noise * noise}
        return original(gyro_g_sensitivity=G, **(levels | options), **kw)

    dataset_module.make_synthetic = make  # type: ignore[assignment]
    try:
        yield
    finally:
        dataset_module.make_synthetic = original


def problem(seed: int, method: str = "gravity", noise: float = 1.0, G: np.ndarray | None = None, **kw: Any) -> Any:
    with synthetic_options(noise, G, **kw):
        return metaopt.get_problem("imu_gyro", method=method, data_seed=seed)


def truth_x(p: Any) -> np.ndarray:
    """The truth of the gravity method (9 parameters) in the problem's accelerometer frame."""
    return np.asarray(truth_in_accelerometer_frame(p.dataset.truth, p._K_acc)[3:])


def former_verdict(p: Any, x: np.ndarray) -> tuple[bool, float, bool]:
    """The former judge on ``x``: (at the floor, ratio, g-sensitivity reported), as the code before it was replaced.

    Whole intervals, chi-square g-sensitivity test, floor ``tr(M C M^T) / P`` plus the
    g-sensitivity part when reported, threshold the 99.9 % point of the fitted residual.
    """
    ev = dataclasses.replace(p.evidence(), static=p.dataset.static)
    fit = judge._fit(ev, x)
    P = fit.e.size // 3
    ang = direction_residual_degrees(fit.e.reshape(1, P, 3))[0]
    residual = float(np.sqrt(np.mean(ang**2)))
    MCM = fit.M @ fit.C @ fit.M.T
    white = float(np.trace(MCM)) / P
    test = judge.g_sensitivity_test(ev, "chi2")
    gs = 0.0
    if test.significant:
        rec = ev.recording
        gyro = np.asarray(rec.gyro, dtype=float)
        bias_t = test.coef[0] + apply_calibration(ev.acc_K, ev.acc_b, np.asarray(rec.acc, dtype=float)) @ test.coef[1:]
        d = fit.e - fit.kernel(fit.P12[None], gyro - (bias_t - fit.P12[:3]))[0]
        gs = float(np.sum((fit.M @ d) ** 2)) / P
    floor = float(np.degrees(np.sqrt(white + gs)))
    lam = np.linalg.eigvalsh(MCM)
    threshold = floor_threshold(float(lam.sum() ** 2 / np.sum(lam**2)))
    return residual / floor <= threshold, residual / floor, test.significant


def tests_of(p: Any) -> tuple[float, float, float]:
    """p-values: the former chi-square test, the F test on whole intervals, the F test on trimmed intervals."""
    ev = p.evidence()
    whole = dataclasses.replace(ev, static=p.dataset.static)
    return (
        judge.g_sensitivity_test(whole, "chi2").pvalue,
        judge.g_sensitivity_test(whole, "F").pvalue,
        judge.g_sensitivity_test(ev, "F").pvalue,
    )


def no_g_section(seeds: int) -> tuple[str, bool]:
    rows, ok = [], True
    for label, noise, options in NO_G_CASES:
        alarms = np.zeros(3)
        floor_old = floor_new = 0
        ratios_old, ratios_new, failed = [], [], []
        for seed in range(seeds):
            p = problem(seed, noise=noise, **options)
            pv = np.array(tests_of(p))
            alarms += pv < judge.G_SENSITIVITY_P
            x = truth_x(p)
            at_old, r_old, _ = former_verdict(p, x)
            v = p.verdict(x)
            floor_old += at_old
            floor_new += v.verdict == "at the noise floor"
            ratios_old.append(r_old)
            ratios_new.append(float(v.ratio))
            if pv[0] < judge.G_SENSITIVITY_P or not at_old:
                failed.append(seed)
        fa = alarms / seeds
        good = fa[2] <= TARGET_FALSE_ALARMS and floor_new / seeds >= TARGET_AT_FLOOR
        ok &= good
        rows.append(
            [
                label,
                seeds,
                f"{fa[0]:.0%}",
                f"{fa[1]:.0%}",
                f"**{fa[2]:.0%}**",
                f"{floor_old / seeds:.0%}",
                f"**{floor_new / seeds:.0%}**",
                f"{min(ratios_old):.2f}-{max(ratios_old):.2f}",
                f"{min(ratios_new):.2f}-{max(ratios_new):.2f}",
                ", ".join(map(str, failed)) or "-",
                verdict(bool(good)),
            ]
        )
    cols = [
        "recording (noise on both sensors)",
        "seeds",
        "false alarms: former (chi2, whole)",
        "F, whole intervals",
        "current (F, trimmed)",
        "truth at floor: former",
        "current",
        "truth ratio: former",
        "current",
        "seeds the former judge failed",
        f"<= {TARGET_FALSE_ALARMS:.0%} alarms, >= {TARGET_AT_FLOOR:.0%} at floor",
    ]
    return table(cols, rows), ok


def random_G(magnitude: float) -> np.ndarray:
    """A fixed matrix of RMS entry ``magnitude`` (rad/s per m/s^2)."""
    M = np.random.default_rng(17).normal(size=(3, 3))
    return magnitude * M / np.sqrt(np.mean(M**2))


def expected_G(p: Any, G_phys: np.ndarray) -> np.ndarray:
    """The model's ``G`` (raw units per m/s^2, accelerometer frame) of a synthetic recording with ``G_phys``.

    The gyro measures ``omega + G_phys f`` and the Earth rate, whose vertical part
    ``Omega sin(lat) f / g`` is a g-sensitivity too: raw ``K_g^-1 (G_phys + Omega sin(lat) / g I) f``
    with ``f = R0^T a`` (``R0`` the rotation into the fitted accelerometer frame).
    """
    truth = p.dataset.truth
    Ka = np.asarray(truth.acc_K())
    U, _, Vt = np.linalg.svd(p._K_acc @ np.linalg.inv(Ka))
    R0 = U @ Vt
    earth = EARTH_RATE * np.sin(np.radians(LATITUDE_DEG)) / truth.gravity
    return np.asarray(np.linalg.inv(truth.gyro_K()) @ (G_phys + earth * np.eye(3)) @ R0.T)


def power_section(seeds: int) -> tuple[str, bool]:
    rows, ok = [], True
    for mag in G_MAGNITUDES:
        G = random_G(mag)
        for noise in (1.0, 3.0):
            hits = np.zeros(3)
            z = []
            for seed in range(seeds):
                p = problem(seed, noise=noise, G=G)
                hits += np.array(tests_of(p)) < judge.G_SENSITIVITY_P
                if noise == 1.0:
                    q = problem(seed, method="gravity_gsens", noise=noise, G=G)
                    x = metaopt.minimize(q, "lm", budget=3000, seed=0).x
                    sd = q.uncertainty(x).sd[9:]
                    z.append((x[9:] - expected_G(q, G).ravel()) / sd)
            zz = np.concatenate(z) if z else np.array([])
            zrms = f"{np.sqrt(np.mean(zz**2)):.2f} (max {np.max(np.abs(zz)):.1f})" if zz.size else "-"
            rows.append(
                [f"{mag:.0e} ({np.degrees(mag) * 9.80665:.3f} deg/s/g)", f"{noise:g}x", seeds]
                + [f"{h / seeds:.0%}" for h in hits]
                + [zrms]
            )
            if mag == G_MAGNITUDES[-1] and noise == 1.0:
                ok &= hits[2] == seeds
    cols = [
        "RMS G entry, rad/s per m/s^2",
        "noise",
        "seeds",
        "detected: former (chi2, whole)",
        "F, whole",
        "current (F, trimmed)",
        "gravity_gsens by LM: RMS z of G (9 per seed)",
    ]
    return table(cols, rows), ok


def xsens_section(budget: int) -> str:
    files = xsens_files()
    rows = []
    for method in ("gravity", "gravity_gsens"):
        p = metaopt.get_problem("imu_gyro", method=method, gravity=GRAVITY, **files)
        found = None
        for opt, b in (("lm", 3000), ("pso", budget), ("lm from pso's best", 500)):
            x0 = found if opt.startswith("lm from") else None
            name = "lm" if x0 is not None else opt
            res, wall, _ = timed(lambda p=p, n=name, b=b, x0=x0: metaopt.minimize(p, n, budget=b, seed=0, x0=x0))
            found = res.x
            v = p.verdict(res.x)
            g = "-" if v.floor_g_sensitivity is None else f"{v.floor_g_sensitivity:.3f}"
            rows.append(
                [
                    method,
                    f"pso, budget {b}" if opt == "pso" else opt,
                    f"{v.residual:.4f}",
                    f"{v.predicted_floor:.4f}",
                    f"{v.floor_still_period:.4f}",
                    g,
                    f"{v.ratio:.2f}",
                    v.verdict,
                    f"{wall:.1f}",
                ]
            )
    cols = [
        "method",
        "optimiser",
        "residual RMS, deg",
        "floor, deg",
        "white-noise part",
        "g-sensitivity part",
        "ratio",
        "verdict",
        "wall s",
    ]
    return table(cols, rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=24)
    ap.add_argument("--power-seeds", type=int, default=12)
    ap.add_argument("--budget", type=int, default=6000, help="pso's budget on the shared recording")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    parts = [header("g-sensitivity of the gyroscope: test, verdict and model")]
    t1, ok1 = no_g_section(args.seeds)
    parts += [
        "## 1. Recordings without g-sensitivity: false alarms and the truth-exact fit's verdict\n",
        f"Level: p < {judge.G_SENSITIVITY_P:g}. 'truth at floor': the true gyro calibration (method=gravity, "
        "in the fitted accelerometer frame) judged 'at the noise floor'; its ratio residual / floor.\n",
        t1,
    ]
    t2, ok2 = power_section(args.power_seeds)
    parts += [
        "## 2. Recordings with a known g-sensitivity matrix: power, and G recovered by method=gravity_gsens\n",
        "z: (fitted G - expected G) / the judge's sd, per entry; the expected G includes the Earth rate's "
        "vertical part, a g-sensitivity of the synthetic recordings themselves (about 0.025 counts per m/s^2).\n",
        t2,
    ]
    parts += ["## 3. The shared Xsens recording\n", xsens_section(args.budget)]
    parts.append(f"\nTargets: {verdict(ok1)} (section 1), power at the larger G and 1x noise {verdict(ok2)}.\n")
    text = "\n".join(parts)
    print(text)
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
