"""Shared pieces of the library adapters: a private stream for the global ``np.random``.

pyswarms 1.3 draws every random number from the legacy global ``np.random`` functions;
importing nevergrad draws from it, and some nevergrad optimisers (and pycma by default)
do too. The project's rules say a run's only randomness is the ``Generator`` passed to
``setup`` and that the global state is left untouched. :class:`GlobalRandomSandbox`
gives such a library a private stream, seeded from that generator, for the duration of
each call, and puts the caller's global state back afterwards, bit for bit.

Why not ``np.random.get_state``/``set_state``: each copies the 624-word Mersenne Twister
key element by element. Measured on the project's shared 2-core machine (timeit, best of
9, two load levels), one sandbox enter+exit costs 150-510 us through ``get_state``/
``set_state``, 37-93 us through the public ``np.random.set_bit_generator`` swap (which
empties the global Gaussian cache, so the caller's must still be read with
``get_state``), and 3-9 us through the raw copy below; the ``pyswarms_gbest`` adapter's
whole overhead (popsize 50, 10-D Rastrigin) is 1.4 / 3.0 / 4.6 us per evaluation with
the raw copy / the swap / ``get_state``, and 4.7 / 8.3 / 13.2 under load, same results.
So the raw MT19937 state struct (624 key words and the position, 2500
bytes) of the global generator (``np.random.get_bit_generator()``) is copied through
numpy's documented ``MT19937.ctypes.state_address``. That struct's layout is checked
once against the public ``MT19937.state`` before the first copy, so a numpy that
changed it fails loudly instead of corrupting the global state. The only other state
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
import functools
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
        _check_state_layout()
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
    # Looked up each time: np.random.set_bit_generator may have replaced the global bit generator.
    bitgen = np.random.get_bit_generator()  # type: ignore[attr-defined]  # public, missing from the stub's __all__
    if type(bitgen) is not np.random.MT19937:
        raise RuntimeError(
            f"the global numpy RandomState is backed by {type(bitgen).__name__}, not MT19937: "
            "GlobalRandomSandbox cannot give a library a private stream"
        )
    return int(bitgen.ctypes.state_address)


@functools.cache
def _check_state_layout() -> None:
    """Verify once that ``MT19937``'s state struct is ``uint32 key[624]; int pos``, as the raw copy assumes."""
    bitgen = np.random.MT19937(20240607)
    bitgen.random_raw(3)
    raw = ctypes.string_at(bitgen.ctypes.state_address, _MT_STATE_BYTES)
    public = bitgen.state["state"]
    key = np.frombuffer(raw, dtype=np.uint32, count=624)
    pos = int(np.frombuffer(raw, dtype=np.int32, count=1, offset=_MT_POS_OFFSET)[0])
    if not (np.array_equal(key, public["key"]) and pos == public["pos"]):  # pragma: no cover - numpy changed it
        raise RuntimeError(
            f"numpy {np.__version__} lays out the MT19937 state differently from "
            "struct { uint32_t key[624]; int pos; }: GlobalRandomSandbox must be updated"
        )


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
