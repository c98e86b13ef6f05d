"""The verdict on recordings of sensors with random truth: LM reaches the floor it predicts."""

import dataclasses

import numpy as np
import pytest

from metaopt import get_problem, minimize
from problems.imu.data.synthetic import default_truth, make_synthetic


def random_truth(seed: int):
    """The default truth with random biases (+-600 counts), scales (+-5 %) and misalignments (+-0.01)."""
    rng = np.random.default_rng(seed)
    t = default_truth()
    return dataclasses.replace(
        t,
        acc_bias=t.acc_bias + rng.uniform(-600, 600, 3),
        acc_scale=t.acc_scale * rng.uniform(0.95, 1.05, 3),
        acc_misalignment=rng.uniform(-0.01, 0.01, 6),
        gyro_bias=t.gyro_bias + rng.uniform(-600, 600, 3),
        gyro_scale=t.gyro_scale * rng.uniform(0.95, 1.05, 3),
        gyro_misalignment=rng.uniform(-0.01, 0.01, 6),
    )


@pytest.fixture(scope="module", params=[11, 12, 13])
def recording(request, tmp_path_factory):
    seed = request.param
    rec, truth = make_synthetic(seed=seed, t_init=50.0, truth=random_truth(seed))
    path = tmp_path_factory.mktemp(f"truth{seed}") / "imu.txt"
    np.savetxt(
        path, np.hstack([rec.t[:, None], rec.acc, rec.gyro]), fmt="%.6f", header="t ax ay az gx gy gz", comments=""
    )
    return str(path), truth


def test_lm_on_the_accelerometer_is_at_the_floor_it_predicts(recording):
    path, truth = recording
    p = get_problem("imu_accel_tri9", data=path, gravity=truth.gravity)
    v = p.verdict(minimize(p, "lm", budget=500, seed=0).x)
    assert v.verdict == "at the noise floor", v.headline()
    assert abs(v.residual / v.predicted_floor - 1) < 0.15, v.headline()


def test_lm_on_the_gyroscope_is_at_the_floor(recording):
    path, truth = recording
    p = get_problem("imu_gyro_gravity", data=path, gravity=truth.gravity)
    v = p.verdict(minimize(p, "lm", budget=500, seed=0).x)
    assert v.verdict == "at the noise floor", v.headline()
