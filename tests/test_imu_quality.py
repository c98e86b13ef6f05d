"""Uncertainty per parameter and the noise-floor verdict (problems/imu/judge/).

Calibration of the uncertainties: over 10 synthetic recordings (data_seed 0..9) the RMS of
``(estimate - truth) / sd`` must lie in [0.7, 1.4]. Verdicts: LM's solutions are at the noise
floor on synthetic data and on the shared Xsens recording; the default paper problem solved
by HOD is not.
"""

import dataclasses
import json
from typing import Any, NamedTuple

import numpy as np
import pytest

from metaopt import minimize
from metaopt.errors import MetaoptError
from metaopt.optimizers.lm import LevenbergMarquardt
from problems.imu.data.synthetic import truth_in_accelerometer_frame
from problems.imu.fit.accel import ImuAccel
from problems.imu.fit.gyro import ImuGyro
from problems.imu.judge.verdict import (
    AT_FLOOR,
    CLOSE,
    DEGENERATE,
    NOT_CONVERGED,
    WORSE,
    NoVerdict,
    Uncertainty,
    Verdict,
    floor_threshold,
)
from problems.imu.model.triad import TRI9_NAMES, gram, gram_to_tri9, params_to_Kb

SEEDS = range(10)


class Run(NamedTuple):
    """One synthetic recording's LM solution with its truth, uncertainties (robust, white) and verdict."""

    problem: Any
    x: np.ndarray
    truth: np.ndarray
    unc: Uncertainty
    verdict: Verdict
    white: Uncertainty


def _lm(problem, budget=400):
    return minimize(problem, LevenbergMarquardt(restarts=False), budget=budget, seed=0, x0=problem.initial_guess()).x


@pytest.fixture(scope="module")
def accel_runs():
    """tri9 / moments LM solutions on the 10 synthetic recordings, with their truth, uncertainty and verdict."""
    runs = []
    for seed in SEEDS:
        p = ImuAccel(model="tri9", cost="moments", data_seed=seed)
        x = _lm(p, 300)
        tr = p.dataset.truth
        truth = gram_to_tri9(gram(tr.acc_K()[None]), tr.acc_bias[None])[0]
        runs.append(Run(p, x, truth, p.uncertainty(x), p.verdict(x), p.uncertainty(x, errors="white")))
    return runs


@pytest.fixture(scope="module")
def gyro_runs():
    """gravity-method LM solutions on the 10 synthetic recordings, truth in the calibrated accelerometer frame."""
    runs = []
    for seed in SEEDS:
        p = ImuGyro(method="gravity", data_seed=seed)
        x = _lm(p)
        Ka = params_to_Kb(p.acc_params[None], "tri9")[0][0]
        truth = truth_in_accelerometer_frame(p.dataset.truth, Ka)[3:]
        runs.append(Run(p, x, truth, p.uncertainty(x), p.verdict(x), p.uncertainty(x, errors="white")))
    return runs


def _rms_z(runs, white=False):
    z = np.array([(run.white if white else run.unc).z_scores(run.truth) for run in runs])
    return float(np.sqrt(np.mean(z**2))), np.sqrt(np.mean(z**2, axis=0))


# -- uncertainty -------------------------------------------------------------------------------
@pytest.mark.parametrize("white", [False, True], ids=["robust", "white"])
def test_accelerometer_tri9_uncertainty_is_calibrated_over_10_seeds(accel_runs, white):
    rms, per = _rms_z(accel_runs, white)
    kind = "white" if white else "robust"
    msg = f"accelerometer tri9 ({kind}): RMS z = {rms:.3f} over 10 seeds; per parameter {per.round(2)}"
    assert 0.7 <= rms <= 1.4, msg
    assert (accel_runs[0].white if white else accel_runs[0].unc).method.startswith(kind)


@pytest.mark.parametrize("white", [False, True], ids=["robust", "white"])
def test_gyro_gravity_uncertainty_is_calibrated_over_10_seeds(gyro_runs, white):
    rms, per = _rms_z(gyro_runs, white)
    kind = "white" if white else "robust"
    assert 0.7 <= rms <= 1.4, f"gyro gravity ({kind}): RMS z = {rms:.3f} over 10 seeds; per parameter {per.round(2)}"
    assert "gyro_residual_covariance" in gyro_runs[0].unc.method


def test_uncertainty_is_a_typed_result_with_plain_values(accel_runs, gyro_runs):
    for x, unc in ((r.x, r.unc) for r in (accel_runs[0], gyro_runs[0])):
        assert isinstance(unc, Uncertainty) and dataclasses.is_dataclass(unc)
        with pytest.raises(dataclasses.FrozenInstanceError):
            unc.method = "x"
        d = len(unc.names)
        assert unc.values.shape == unc.sd.shape == (d,) and unc.correlation.shape == (d, d)
        np.testing.assert_allclose(unc.values, x)
        assert np.all(unc.sd > 0) and np.allclose(np.diag(unc.correlation), 1.0)
        np.testing.assert_allclose(unc.correlation, unc.correlation.T, atol=1e-12)
        assert np.all(np.abs(unc.correlation) <= 1 + 1e-9)
        np.testing.assert_allclose(np.diag(unc.cov), unc.sd**2)
        plain = json.loads(json.dumps(unc.to_dict()))
        assert list(plain["parameters"]) == list(unc.names) and plain["parameters"][unc.names[0]]["sd"] > 0
        assert len(plain["correlation"]) == d


def test_paper12_uncertainty_is_that_of_its_tri9_invariants(accel_runs):
    x9, unc9 = accel_runs[0].x, accel_runs[0].unc
    p12 = ImuAccel(model="paper12", cost="moments", data_seed=0)
    x12 = _lm(p12, 1000)
    unc = p12.uncertainty(x12)
    assert unc.names == unc9.names == TRI9_NAMES
    assert "tri9 equivalent" in unc.method
    np.testing.assert_allclose(unc.values[:6], x9[:6], rtol=1e-5)
    np.testing.assert_allclose(unc.sd, unc9.sd, rtol=1e-2)


def test_gyro_paper_method_has_no_uncertainty():
    p = ImuGyro(method="paper")
    with pytest.raises(MetaoptError, match="degenerate"):
        p.uncertainty(p.initial_guess())
    with pytest.raises(MetaoptError, match="errors"):
        ImuAccel().uncertainty(ImuAccel().initial_guess(), errors="gaussian")


# -- verdict -------------------------------------------------------------------------------------
def test_floor_threshold_grows_for_few_residuals():
    assert floor_threshold(20000) == 1.05  # accelerometer: the fixed margin
    assert 1.3 < floor_threshold(48) < 1.34  # gyro with 30 transitions: the chi-square spread
    assert floor_threshold(10) > floor_threshold(48) and floor_threshold(0) == 1.05


def test_lm_is_at_the_noise_floor_on_synthetic_recordings(accel_runs, gyro_runs):
    acc = np.array([r.verdict.ratio for r in accel_runs])
    gyr = np.array([r.verdict.ratio for r in gyro_runs])
    msg = f"accelerometer ratios {acc.round(3)}, gyro ratios {gyr.round(3)}"
    assert all(r.verdict.verdict == AT_FLOOR for r in accel_runs + gyro_runs), msg
    assert np.all(np.abs(acc - 1) <= 0.15), msg  # the predicted floor is within 15 % of LM's residual
    for r in accel_runs:  # both of its estimates: from the still period's noise and from the poses' own scatter
        v = r.verdict
        assert abs(v.residual / v.floor_still_period - 1) <= 0.03 and abs(v.residual / v.floor_poses - 1) <= 0.01, msg
    # the gyro has only 30 transitions (about 48 degrees of freedom): one recording's ratio spreads by about
    # 0.1, so the 15 % holds for the mean over recordings and each lies within the statistical threshold
    assert abs(np.exp(np.mean(np.log(gyr))) - 1) <= 0.15, msg
    assert all(r.verdict.ratio <= r.verdict.threshold for r in gyro_runs), msg
    assert all(r.verdict.floor_g_sensitivity is None for r in gyro_runs), "the synthetic gyro has no g-sensitivity"
    for v in (accel_runs[0].verdict, gyro_runs[0].verdict):
        assert v.residual < v.baseline / 5 and v.next_step.startswith("nothing to do")


def test_verdict_is_a_typed_result_with_plain_values(accel_runs):
    v = accel_runs[0].verdict
    assert isinstance(v, Verdict)
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.verdict = CLOSE
    d = json.loads(json.dumps(v.to_dict()))
    assert d["verdict"] == AT_FLOOR and d["unit"] == "m/s^2" and "floor_g_sensitivity" not in d
    assert "AT THE NOISE FLOOR" in v.headline()  # the one format: the console's first line


def test_verdict_uncertainty_and_report_come_back_typed_from_their_plain_form(accel_runs, gyro_runs):
    """One to_dict / from_dict pair each: result.json and calibration.yaml hold what the judge said."""
    for r in (accel_runs[0], gyro_runs[0]):
        for obj in (r.verdict, r.unc):
            plain = json.loads(json.dumps(obj.to_dict()))
            back = type(obj).from_dict(plain)
            assert type(back) is type(obj) and back.to_dict() == plain
        rep = r.problem.solution_report(r.x)
        plain = json.loads(json.dumps(rep.to_dict()))
        back = type(rep).from_dict(plain)
        assert isinstance(back.verdict, Verdict) and isinstance(back.uncertainty, Uncertainty)
        assert back.to_dict() == plain and back.headline() == rep.headline()
    none = Verdict.from_dict({"verdict": "no verdict", "reason": "no static intervals"})
    assert isinstance(none, NoVerdict) and none.headline() == "NO VERDICT: no static intervals"
    assert none.to_dict() == {"verdict": "no verdict", "reason": "no static intervals"}


def test_each_verdict_word_and_its_next_step(accel_runs):
    p, x = accel_runs[0].problem, accel_runs[0].x
    floor = accel_runs[0].verdict.predicted_floor
    words = {}
    for rel in (1e-3, 3e-3, 1e-1):  # scale errors: residual about 1.5x, 3.6x and 100x the floor
        xs = x.copy()
        xs[3:6] *= 1 + rel
        v = p.verdict(xs)
        words[rel] = v
    assert words[1e-3].verdict == CLOSE, words[1e-3].ratio
    assert words[3e-3].verdict == NOT_CONVERGED and "optimizer=lm" in words[3e-3].next_step
    assert words[1e-1].verdict == WORSE and words[1e-1].residual >= words[1e-1].baseline
    assert words[1e-1].residual > 100 * floor
    paper = ImuAccel(model="tri9", cost="paper", data_seed=0)
    xs = x.copy()
    xs[3:6] *= 1 + 3e-3
    assert "polish=lm" in paper.verdict(xs).next_step  # on the paper cost too (its squared form, or cost=moments)


def test_default_paper_problem_solved_by_hod_is_not_at_the_floor():
    p = ImuAccel()  # paper12, paper cost, synthetic
    res = minimize(p, "hod", budget=10000, seed=0)
    v = p.verdict(res.x)
    assert v.verdict in (NOT_CONVERGED, WORSE), v.headline()
    assert "problem.cost=moments" in v.next_step and "problem.model=tri9" in v.next_step


def test_paper_gyro_method_is_degenerate():
    p = ImuGyro(method="paper")
    v = p.verdict(p.initial_guess())
    assert v.verdict == DEGENERATE and "problem.method=gravity" in v.next_step
    assert v.predicted_floor is None and v.ratio is None and "degenerate" in v.note


def test_gravity_bias_method_verdict_and_uncertainty():
    p = ImuGyro(method="gravity_bias", data_seed=0)
    x = _lm(p, 600)
    v, unc = p.verdict(x), p.uncertainty(x)
    assert v.verdict == AT_FLOOR and v.n_params == 12, v.headline()
    assert unc.names[:3] == ("b_x", "b_y", "b_z")
    truth = truth_in_accelerometer_frame(p.dataset.truth, params_to_Kb(p.acc_params[None], "tri9")[0][0])
    assert np.all(np.abs(unc.z_scores(truth)) < 4)


# -- the shared recording --------------------------------------------------------------------------
def test_shared_recording_lm_is_at_the_noise_floor(xsens):
    kw = dict(data=str(xsens / "xsens_acc.mat"), gyro_data=str(xsens / "xsens_gyro.mat"), gravity=9.81744)
    pa = ImuAccel(model="tri9", cost="moments", **kw)
    va = pa.verdict(_lm(pa, 300))
    assert abs(va.residual - 0.008127) < 2e-5 and va.verdict == AT_FLOOR, va.headline()
    assert abs(va.ratio - 1) <= 0.15 and abs(va.residual / va.floor_still_period - 1) <= 0.15, va.headline()
    pg = ImuGyro(method="gravity", **kw)
    xg = _lm(pg)
    vg = pg.verdict(xg)
    assert abs(vg.residual - 0.525) < 0.005 and vg.verdict == AT_FLOOR, vg.headline()  # 0.519 before the edge trim
    assert abs(vg.ratio - 1) <= 0.15, vg.headline()
    # white noise alone explains a fifth of it: the floor is the gyro's g-sensitivity
    assert vg.floor_still_period < 0.12 and vg.floor_g_sensitivity > 0.4 and "g-sensitivity" in vg.note
    unc = pg.uncertainty(xg)
    assert np.all(unc.sd[:3] / np.abs(xg[:3]) < 1e-2)  # scales known to better than 1 %
    # errors correlated within a pose: the robust sd of the accelerometer exceed the white-noise ones
    xa = _lm(pa, 300)
    ratio = pa.uncertainty(xa).sd / pa.uncertainty(xa, errors="white").sd
    assert np.median(ratio) > 1.5, ratio
