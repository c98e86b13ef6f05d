"""The lean per-generation code of ``pso`` and ``hod`` gives the bits of the plain formulations.

``PSO._tell`` works in the run's own arrays and ``hod``'s kernels reuse buffers (issue 22);
each is checked here against the formulation it replaced, written out plainly, on inputs
with ties, ``+inf`` values, walls hit and coincident opinions.
"""

from __future__ import annotations

import numpy as np
import pytest

from metaopt.minimize import make_rng
from metaopt.optimizers.hod import (
    COINCIDENT,
    influence_weights,
    opinion_distances,
    opinion_drift_fixed_order,
    portable_exp,
    social_rank,
)
from metaopt.optimizers.pso import PSO, apply_bounds, inertia_weight, swarm_velocity, update_personal_best


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a).tobytes()


@pytest.mark.parametrize(("vmax", "bound", "c2"), [(0.2, "clip", 2.0), (None, "clip", 1.5), (0.3, "reflect", 2.0)])
def test_pso_tell_in_place_equals_the_kernels(vmax: float | None, bound: str, c2: float) -> None:
    """Twenty generations of the class against Eq. 16-20 composed from the pure kernels, bit for bit."""
    lo, hi = np.array([-1.0, 0.0, 2.0, -5.0]), np.array([1.0, 4.0, 3.0, 5.0])
    opt = PSO(popsize=7, vmax=vmax, bound=bound, c2=c2).setup(lo, hi, make_rng(5), budget=7 * 20)  # type: ignore[arg-type]
    replay = make_rng(5)
    x = replay.uniform(lo, hi, size=(7, 4))
    v, lbest, lbest_f = np.zeros((7, 4)), x.copy(), np.full(7, np.inf)
    vmax_abs = None if vmax is None else vmax * (hi - lo)
    values = np.random.default_rng(0)
    for t in range(20):
        X = opt.ask()
        assert _bits(X) == _bits(x)
        f = np.round(values.normal(size=7), 1)  # ties
        f[values.random(7) < 0.2] = np.inf
        opt.tell(X, f)
        lbest, lbest_f = update_personal_best(lbest, lbest_f, x, f)
        g = int(lbest_f.argmin())
        w = inertia_weight(t, 18, 0.9, 0.4)
        v = swarm_velocity(v, x, lbest, lbest[g], w, 2.0, c2, replay.random((2, 7, 4)))
        if vmax_abs is not None:
            v = np.minimum(np.maximum(v, -vmax_abs), vmax_abs)
        x, v = apply_bounds(x + v, v, lo, hi, bound)  # type: ignore[arg-type]
        assert _bits(opt.v) == _bits(v) and _bits(opt.lbest) == _bits(lbest) and _bits(opt.lbest_f) == _bits(lbest_f)
        assert _bits(opt.gbest) == _bits(lbest[g]) and opt.gbest_f == lbest_f[g]
    assert _bits(opt.ask()) == _bits(x)


def test_social_rank_is_the_dense_rank_of_np_unique() -> None:
    rng = np.random.default_rng(3)
    for trial in range(300):
        f = rng.integers(0, 1 + trial % 40, 50).astype(float) if trial % 2 else rng.normal(size=50)
        f[rng.random(50) < 0.1] = np.inf
        inverse = np.unique(f, return_inverse=True)[1]
        expected = (inverse.max() + 1 - inverse).astype(float)
        assert _bits(social_rank(f)) == _bits(expected)


def test_portable_exp_into_out_gives_the_same_bits_and_leaves_x() -> None:
    x = -np.random.default_rng(4).exponential(5.0, 1225)
    kept = x.copy()
    out = np.empty_like(x)
    assert portable_exp(x, out=out) is out
    assert _bits(out) == _bits(portable_exp(x)) and _bits(x) == _bits(kept)


def test_fixed_order_drift_with_a_work_buffer_and_a_row_without_weights() -> None:
    rng = np.random.default_rng(6)
    O, W = rng.uniform(size=(20, 3)), rng.uniform(size=(20, 20))
    for dead in (None, 7):  # all rows live (the fast branch), then a row with no weight
        if dead is not None:
            W[dead] = 0.0
        total = W.sum(axis=1)
        P = W / np.where(total > 0, total, 1.0)[:, None]
        expected = np.add.reduce(O[:, :, None] * P.T[:, None, :], axis=0).T - np.where(total[:, None] > 0, O, 0.0)
        work = np.full((20, 3, 20), np.nan)
        assert _bits(opinion_drift_fixed_order(O, W, work)) == _bits(expected)
        assert _bits(opinion_drift_fixed_order(O, W)) == _bits(expected)


def test_full_neighbourhood_weights_without_the_mask() -> None:
    rng = np.random.default_rng(8)
    O = rng.uniform(size=(12, 3))
    O[5] = O[2]  # coincident opinions: weight 0 both ways
    d, rank = opinion_distances(O), social_rank(rng.normal(size=12))
    everyone_else = ~np.eye(12, dtype=bool)
    W = influence_weights(rank, d, None)
    assert _bits(W) == _bits(influence_weights(rank, d, everyone_else))
    assert W[5, 2] == W[2, 5] == 0.0 and not W.diagonal().any() and (d[W == 0] < COINCIDENT).all()
