"""Issue 22's faster calibrate(): each new path gives the numbers of the path it replaces.

The fast text reader (pandas' C reader) against ``np.loadtxt`` on real files (the shared Xsens
recording, the Ferraris example session, the built-in synthetic recording); the chunked transition
covariance against the formula over every sample at once; the judges' cached fit and shared motions
against a fresh evidence; ``calibrate()`` on one BLAS thread against the libraries' own setting.
"""

from __future__ import annotations

import gzip
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from metaopt.errors import MetaoptError
from problems.imu.calibrate import calibrate
from problems.imu.data import formats
from problems.imu.data.synthetic import make_synthetic
from problems.imu.judge import accel as accel_judge
from problems.imu.judge import crb
from problems.imu.judge import gyro as gyro_judge

FERRARIS = Path(__file__).resolve().parents[1] / "problems" / "imu" / "ferraris" / "data"
LOADTXT = {"comments": None, "ndmin": 2, "encoding": "utf-8-sig", "dtype": float}


def _synthetic_text(folder: Path) -> list[Path]:
    rec, _ = make_synthetic(0)
    paths = []
    for name, arr in (("acc", rec.acc), ("gyro", rec.gyro)):
        p = folder / f"synthetic_{name}.txt"
        np.savetxt(p, np.column_stack([rec.t, arr]), fmt=["%.5f", "%d", "%d", "%d"])
        paths.append(p)
    return paths


def _ferraris_text(folder: Path) -> Path:
    """The Ferraris example session's numbers (7 columns, 17 significant digits) as a headerless text file."""
    with gzip.open(FERRARIS / "example_ferraris_session.csv.gz", "rt") as f:
        f.readline()  # the header
        p = folder / "ferraris.txt"
        p.write_text(f.read().replace(",", " "))
    return p


def _same_as_loadtxt(path: Path) -> None:
    fast = formats._read_numbers_fast(path, r"\s+")
    assert fast is not None, f"{path} was not read by the fast reader"
    slow = np.loadtxt(path, **LOADTXT)
    assert fast.shape == slow.shape and fast.flags.c_contiguous
    assert np.array_equal(fast, slow)  # both round every number correctly: the same floats, bit for bit


def test_fast_reader_equals_loadtxt_on_real_files(tmp_path: Path, xsens: Path) -> None:
    for p in (xsens / "xsens_acc.mat", xsens / "xsens_gyro.mat", _ferraris_text(tmp_path), *_synthetic_text(tmp_path)):
        _same_as_loadtxt(p)


def test_read_txt_gives_the_same_columns_on_either_reader(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    acc, _ = _synthetic_text(tmp_path)
    slow = formats.read_txt(acc)
    monkeypatch.setattr(formats, "FAST_READER_BYTES", 0)  # every file through pandas' reader
    fast = formats.read_txt(acc)
    for name in ("t", "acc"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name))
    assert fast.gyro is None and slow.gyro is None


@pytest.mark.parametrize(
    "text",
    [
        "0.0 1 2 3\n0.01 1 2\n",  # a short row: pandas pads it with NaN, loadtxt refuses it
        "0.0 1 2 3\n0.01 nan 2 3\n",  # a NaN field: loadtxt's own rules decide
        '0.0 1 2 3\n0.01 "1" 2 3\n',  # a quote: loadtxt reads no quotes
        "0.0 1 2 3\n0.01 x 2 3\n",  # not a number
    ],
)
def test_fast_reader_leaves_odd_files_to_loadtxt(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, text: str) -> None:
    p = tmp_path / "odd.txt"
    p.write_text(text)
    assert formats._read_numbers_fast(p, r"\s+") is None
    monkeypatch.setattr(formats, "FAST_READER_BYTES", 0)
    got = formats._read_numbers(p, r"\s+")
    try:
        want = np.loadtxt(p, **LOADTXT)
    except ValueError:
        assert got is None  # read_txt then reads it as a table and says what is wrong
    else:
        assert got is not None and np.array_equal(got.data, want, equal_nan=True)


def test_chunked_transition_covariance_equals_the_dense_formula(monkeypatch: pytest.MonkeyPatch) -> None:
    from problems.imu.model.triad import paper_K

    problem = _gyro_problem()
    rec, st, u = problem.dataset.recording, problem.static, problem._u
    Ks, bs = paper_K(problem._params12(problem.initial_guess()[None, :]))
    K, b = Ks[0], bs[0]
    mot, Rs = crb.motion_rotations(rec.t, rec.gyro, st.starts, st.stops, K, b)
    # the formula before: every sample's rotation at once
    P = mot.n
    counts = np.bincount(mot.row, minlength=P)
    R_end = Rs[np.arange(P), counts]
    dt = np.zeros((P, mot.length + 1))
    dt[mot.row, mot.col] = mot.dt
    wts = 0.5 * dt
    wts[:, 1:] += 0.5 * dt[:, :-1]
    CK = np.einsum("pji,pcjk->pcik", R_end, Rs) @ K
    S = 2.0**2 * np.einsum("pc,pcik,pcjk->pij", wts**2, CK, CK)
    w = np.einsum("pji,pj->pi", R_end, u[:-1])
    Wx = crb._skew(w)
    want = Wx @ S @ np.transpose(Wx, (0, 2, 1))
    for chunk in (crb.COVARIANCE_CHUNK, 7 * P):  # one chunk, and many (7 samples each)
        monkeypatch.setattr(crb, "COVARIANCE_CHUNK", chunk)
        got = crb.transition_covariance(rec.t, rec.gyro, st.starts, st.stops, K, b, u, 2.0, quantized=False)
        scale = np.abs(want).max(axis=(1, 2), keepdims=True)
        assert np.max(np.abs(got.diag - want) / scale) < 1e-12


def _gyro_problem() -> Any:
    from metaopt.registry import get_problem

    return get_problem("imu_gyro_gravity", data="synthetic")


def test_judges_cached_fit_and_shared_motions_give_the_same_bits() -> None:
    from dataclasses import replace

    from problems.imu.fit.accel import ImuAccel

    problem = _gyro_problem()
    x = problem.initial_guess()
    ev = problem.evidence()
    assert ev.motions is problem._motions
    fresh = replace(ev, motions=None)  # the judge builds its own Motions, and its own fit
    shared_unc, fresh_unc = gyro_judge.uncertainty(ev, x), gyro_judge.uncertainty(fresh, x)
    assert np.array_equal(shared_unc.sd, fresh_unc.sd) and np.array_equal(shared_unc.correlation, fresh_unc.correlation)
    assert gyro_judge.verdict(ev, x).residual == gyro_judge.verdict(fresh, x).residual

    acc = ImuAccel.from_dataset(problem.dataset)
    xa = problem.acc_params
    assert acc.evidence() is acc.evidence()  # built once: the verdict, uncertainty and coverage share its fit
    cached_v, cached_u = acc.verdict(xa), acc.uncertainty(xa)
    assert len(acc.evidence().fits) == 1
    new = acc._new_evidence()
    assert cached_v.to_dict() == accel_judge.verdict(new, xa).to_dict()
    fresh_u = accel_judge.uncertainty(new, xa)
    assert np.array_equal(cached_u.sd, fresh_u.sd) and np.array_equal(cached_u.correlation, fresh_u.correlation)


def _floats_close(a: Any, b: Any, path: str = "") -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            if k != "date":  # the time of the fit
                _floats_close(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (u, v) in enumerate(zip(a, b, strict=True)):
            _floats_close(u, v, f"{path}[{i}]")
    elif isinstance(a, float):
        assert math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0) or a == b, f"{path}: {a} != {b}"
    else:
        assert a == b, path


def test_calibrate_on_one_blas_thread_matches_the_libraries_setting() -> None:
    one = calibrate("synthetic")
    default = calibrate("synthetic", blas_threads=None)
    assert one.verdicts == default.verdicts
    assert np.array_equal(one.record.result.x, default.record.result.x)  # the fit ran on one thread before too
    # the reports: a sum over threads may round differently (seen: 3e-15 relative in the accelerometer's sd)
    _floats_close(one.calibration.to_dict(), default.calibration.to_dict())


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_calibrate_refuses_a_bad_blas_threads(bad: object) -> None:
    with pytest.raises(MetaoptError, match="blas_threads must be a positive integer or None"):
        calibrate("synthetic", blas_threads=bad)  # type: ignore[arg-type]


def test_norm_jacobian_gives_the_bits_of_the_formula_before() -> None:
    from functools import partial

    from problems.imu.model.triad import TRI9

    problem = _gyro_problem()
    Y = problem.dataset.recording.acc[problem._static_mask]
    x9, g = problem.acc_params, problem.gravity
    span = np.ptp(Y, axis=0)

    def resid(X: np.ndarray, Ys: np.ndarray) -> np.ndarray:  # before: every stencil point's K y, np.linalg.norm
        K, b = TRI9.Kb(X)
        a = np.einsum("nij,sj->nsi", K, Ys) - np.einsum("nij,nj->ni", K, b)[:, None, :]
        return np.asarray(np.linalg.norm(a, axis=2) - g)

    step = np.concatenate([1e-6 * np.maximum(span, 1e-12), 1e-6 * np.abs(x9[3:6]), np.full(3, 1e-6)])
    n = crb.NORM_JACOBIAN_CHUNK
    want = np.vstack([crb.jacobian(partial(resid, Ys=Y[s : s + n]), x9, step) for s in range(0, Y.shape[0], n)])
    assert np.array_equal(crb.norm_jacobian(x9, Y, g, span), want)
