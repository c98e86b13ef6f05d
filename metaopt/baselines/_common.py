"""Shared pieces of the library adapters: a private stream for the global ``np.random``.

pyswarms 1.3 draws every random number from the legacy global ``np.random`` functions;
importing nevergrad draws from it, and some nevergrad optimisers (and pycma by default)
do too. The project's rules say a run's only randomness is the ``Generator`` passed to
``setup`` and that the global state is left untouched. :class:`GlobalRandomSandbox`
gives such a library a private stream, seeded from that generator, for the duration of
each call, and puts the caller's global state back afterwards, bit for bit.

Why not ``np.random.get_state``/``set_state``: they cost about 50 us each (numpy copies
the 624-word Mersenne Twister key element by element), i.e. several microseconds per
evaluation for a swarm of 50, as much as pyswarms' whole overhead. Instead the raw
MT19937 state struct (624 key words and the position, 2500 bytes) is copied through
numpy's documented ``MT19937.ctypes.state_address`` (about 1 us). The only other state
of the legacy global ``RandomState`` is its cached second Gaussian
(``has_gauss``/``gauss``), which has no cheap accessor; it is handled by drawing one
``standard_normal``: if the key did not move, that returned the cached value (now
consumed); if it did, there was none, and a second draw consumes the one just made.
Either way the cache ends empty and the key is put back. The caller's cached value, if
there was one, is restored with ``set_state`` (the slow path, only in that case); a
value the library leaves in the cache is discarded, deterministically.
"""

from __future__ import annotations

import ctypes
from types import TracebackType

import numpy as np

from metaopt.space import FloatArray

_MT_STATE_BYTES = 624 * 4 + 4  # struct mt19937_state { uint32_t key[624]; int pos; }
_MT_POS_OFFSET = 624 * 4


def library_seed(rng: np.random.Generator) -> int:
    """A 32-bit seed for a library that takes an integer, drawn from the run's generator."""
    return int(rng.integers(0, 2**32 - 1, dtype=np.uint64))


def legacy_random_state(rng: np.random.Generator) -> np.random.RandomState:
    """A ``RandomState`` for libraries that want one (nevergrad), seeded from ``rng``."""
    return np.random.RandomState(library_seed(rng))


class GlobalRandomSandbox:
    """Context manager: inside it the global ``np.random`` is a private stream seeded from ``rng``.

    The private stream persists between uses, so a library driven step by step sees one
    continuous stream (its cached Gaussian aside). ``gaussian=False`` is for libraries
    that draw only uniforms (pyswarms): the Gaussian cache is then neither read nor
    touched, which halves the cost. Not thread-safe: other threads must not use the
    global ``np.random`` meanwhile (they must not anyway, by the project's rules).
    """

    def __init__(self, rng: np.random.Generator, *, gaussian: bool = True) -> None:
        self.gaussian = gaussian
        self._private_bitgen = np.random.MT19937(library_seed(rng))  # storage for the private state
        self._private_addr = int(self._private_bitgen.ctypes.state_address)
        self._saved = (ctypes.c_char * _MT_STATE_BYTES)()
        self._caller_gauss: float | None = None

    def __enter__(self) -> GlobalRandomSandbox:
        g = _global_state_address()
        ctypes.memmove(self._saved, g, _MT_STATE_BYTES)
        if self.gaussian:
            self._caller_gauss = _empty_gauss_cache(g, ctypes.addressof(self._saved))
        ctypes.memmove(g, self._private_addr, _MT_STATE_BYTES)
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        g = _global_state_address()
        ctypes.memmove(self._private_addr, g, _MT_STATE_BYTES)
        if self.gaussian:
            _empty_gauss_cache(g, self._private_addr)
        ctypes.memmove(g, self._saved, _MT_STATE_BYTES)
        if self._caller_gauss is not None:
            raw = bytes(self._saved)
            key = np.frombuffer(raw, dtype=np.uint32, count=624).copy()
            pos = int(np.frombuffer(raw, dtype=np.int32, count=1, offset=_MT_POS_OFFSET)[0])
            np.random.set_state(("MT19937", key, pos, 1, self._caller_gauss))  # noqa: NPY002 (restoring it)
            self._caller_gauss = None


def _global_state_address() -> int:
    # Looked up each time, in case the global RandomState's bit generator is ever replaced.
    bitgen = np.random.mtrand._rand._bit_generator
    if not isinstance(bitgen, np.random.MT19937):  # pragma: no cover - numpy's legacy global is MT19937
        raise RuntimeError("the global numpy RandomState is not backed by MT19937")
    return int(bitgen.ctypes.state_address)


def _empty_gauss_cache(g: int, copy: int) -> float | None:
    """Empty the global Gaussian cache, leaving the key as at address ``copy`` (a copy made just before).

    Returns the cached value if there was one, else None. A fresh Gaussian draws at least
    four 32-bit words, so an unchanged position almost surely means the cached value was
    returned; the full key comparison makes it certain.
    """
    pos_before = ctypes.c_int.from_address(copy + _MT_POS_OFFSET).value
    z = float(np.random.standard_normal())  # noqa: NPY002 (reading the global cache)
    if ctypes.c_int.from_address(g + _MT_POS_OFFSET).value == pos_before and ctypes.string_at(
        g, _MT_STATE_BYTES
    ) == ctypes.string_at(copy, _MT_STATE_BYTES):
        return z  # the key did not move: z was the cached value
    np.random.standard_normal()  # noqa: NPY002 (consume the value the first draw cached)
    ctypes.memmove(g, copy, _MT_STATE_BYTES)
    return None


def clip_to_box(X: FloatArray, lower: FloatArray, upper: FloatArray) -> FloatArray:
    """``X`` ``(k, d)`` clipped into ``[lower, upper]`` (libraries may step a few ulps outside)."""
    return np.minimum(np.maximum(np.asarray(X, dtype=float), lower), upper)  # np.clip costs 1.5 us more
