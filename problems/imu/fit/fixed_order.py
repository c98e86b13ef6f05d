"""The accelerometer norm cost's product without BLAS: the same bits on every x86-64 CPU.

A BLAS product ``theta @ F.T`` is not: OpenBLAS picks a kernel per CPU (its own blocking,
fused multiply-adds or not), so the last bits of each ``theta . f(z_i)`` differ between
machines, and a chaotic optimiser (``hod``) amplifies them into another run
(docs/ALGORITHMS.md section 3, "Reproducible across CPUs"). ``numpy.einsum`` (without
``optimize``) runs numpy's own loops instead, compiled for the baseline of the numpy build
(SSE3 on x86-64: no FMA) and not dispatched at run time on the CPU's features, so one numpy
build gives the same bits on every x86-64 CPU. The sum over samples is numpy's pairwise sum
over blocks whose size depends on the shapes only; blocks of about :data:`BLOCK_FLOATS`
numbers keep the intermediates in the CPU's cache, which makes the whole cost about as fast
as the BLAS product followed by the per-sample terms on full-size arrays
(``benchmarks/bench_cpu_independence.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from metaopt.space import FloatArray

BLOCK_FLOATS = 65_536
"""Candidates x samples per block (512 kB): big enough that numpy's per-call overhead is small."""


def sample_sums(
    theta: FloatArray, F: FloatArray, per_sample: Callable[[FloatArray, FloatArray], FloatArray]
) -> FloatArray:
    """``sum_s per_sample(theta . F[s])`` (n,) for ``theta`` (n, m) and the samples' features ``F`` (N, m).

    ``per_sample(excess, out)`` maps a block of ``theta . f`` (n, w) to its per-sample terms, in place
    into ``out`` (the same buffer is passed). The blocks depend on ``n`` and ``N`` only.
    """
    n, N = theta.shape[0], F.shape[0]
    step = max(1, min(N, BLOCK_FLOATS // max(n, 1)))
    total = np.zeros(n)
    buf = np.empty((n, step))
    for s0 in range(0, N, step):
        w = min(step, N - s0)
        excess = np.einsum("nk,sk->ns", theta, F[s0 : s0 + w], out=buf[:, :w])
        total += per_sample(excess, excess).sum(axis=1)
    return total


__all__ = ["BLOCK_FLOATS", "sample_sums"]
