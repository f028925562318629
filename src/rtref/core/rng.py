"""Independent random streams, one per lane: the pixel samplers of film, diff and adaptive.

A pass of ``n`` lanes (pixels, or points of the adaptive grid) needs ``n`` streams that
are independent of each other and of every other pass. Dr.Jit's ``PCG32(n, state)``
gives lane ``i`` the increment ``2 (seq + i) + 1`` and the state ``state + i``: the
streams are consecutive members of one LCG family and their k-th outputs are related
(measured on 3072 lanes and 64 passes: the spread of the lanes' mean of draw k is
0.4 - 3.5 times what independent draws give, depending on k).

Mitsuba's ``independent`` sampler (``src/render/sampler.cpp``, ``PCG32Sampler::seed``)
scrambles the seed and the lane index with the Tiny Encryption Algorithm and seeds
PCG32 with the two halves of the cipher text, ``(v0, v1) = TEA(seed, index)``,
``initstate = v0``, ``initseq = v1`` [Zafar, Olano and Curtis 2010, "GPU random numbers
via the tiny encryption algorithm", HPG]. :func:`lane_streams` does the same, with the
64-bit pass state of :func:`rtref.rendering.driver.pass_seed`: its low half is TEA's seed
and its high half the upper bits of ``initstate``, so passes differ in all 64 bits. Both
halves reach the kernel as opaque values, so every pass and seed reuses one compiled kernel.
"""

from __future__ import annotations

from rtref.core.backend import PCG32, UInt32, UInt64, dr

__all__ = ["lane_streams", "pass_state", "seeded_streams", "tea32"]

# TEA's key schedule constant (2^32 / golden ratio) and the fixed 128-bit key Mitsuba's
# sample_tea_32 uses (any fixed key works: TEA is a permutation for each key).
_DELTA = 0x9E3779B9
_KEY = (0xA341316C, 0xC8013EA4, 0xAD90777D, 0x7E95761E)


def tea32(v0: UInt32, v1: UInt32, rounds: int = 4) -> tuple[UInt32, UInt32]:
    """The Tiny Encryption Algorithm on the 64-bit block ``(v0, v1)``, ``rounds`` cycles.

    Each cycle: ``sum += delta``; ``v0 += ((v1 << 4) + k0) ^ (v1 + sum) ^ ((v1 >> 5) +
    k1)``; ``v1 += ((v0 << 4) + k2) ^ (v0 + sum) ^ ((v0 >> 5) + k3)`` (Wheeler and
    Needham 1994), all modulo 2^32. Four cycles decorrelate consecutive indices well
    enough to seed independent generators (Zafar et al. 2010, the module docstring).
    The loop is over the cipher's fixed structure, unrolled on purpose.
    """
    k0, k1, k2, k3 = (UInt32(k) for k in _KEY)
    total = UInt32(0)
    for _ in range(rounds):
        # Not ``+=``: on a Dr.Jit array it rebinds the caller's array (a pass's stream
        # state, which a refused recording then hands to the traced pass) to the sum.
        total = total + UInt32(_DELTA)
        v0 = v0 + (((v1 << 4) + k0) ^ (v1 + total) ^ ((v1 >> 5) + k1))
        v1 = v1 + (((v0 << 4) + k2) ^ (v0 + total) ^ ((v0 >> 5) + k3))
    return v0, v1


def lane_streams(n: int, state: int) -> PCG32:
    """``n`` independent PCG32 streams for one pass, from its 64-bit ``state``.

    Parameters
    ----------
    n : int
        Lanes (the width of every draw).
    state : int
        The pass's 64-bit state, e.g. :func:`rtref.rendering.driver.pass_seed` of (seed, pass).

    Returns
    -------
    PCG32
        Lane ``i`` seeded with ``initstate = v0 + 2^32 hi``, ``initseq = v1``, where
        ``(v0, v1) = tea32(lo, i)`` and ``lo``, ``hi`` are the halves of ``state``
        (Mitsuba's ``independent`` sampler with the high half added; module docstring).
    """
    lo, hi = pass_state(state)
    return seeded_streams(n, lo, hi)


def pass_state(state: int) -> tuple[UInt32, UInt32]:
    """The halves ``(lo, hi)`` of a pass's 64-bit ``state`` as opaque values, the inputs
    of :func:`seeded_streams`."""
    state = int(state) % 2**64
    return dr.opaque(UInt32, state & 0xFFFFFFFF), dr.opaque(UInt32, state >> 32)


def seeded_streams(n: int, lo: UInt32, hi: UInt32, ids: UInt32 | None = None) -> PCG32:
    """:func:`lane_streams` from the halves of the state (:func:`pass_state`); stream
    ``ids[i]`` on lane ``i`` where ``ids`` is given, else stream ``i``."""
    v0, v1 = tea32(lo, dr.arange(UInt32, n) if ids is None else ids)  # lo broadcasts
    rng = PCG32(n)
    rng.seed(UInt64(v0) | (UInt64(hi) << 32), UInt64(v1))
    return rng
