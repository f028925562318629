"""rtref.core.rng: one independent random stream per lane, as Mitsuba's ``independent`` sampler.

The independence test (``test_lanes_are_independent``). A pass of ``N`` lanes draws ``K``
floats per lane; ``m[p, k]`` is the mean over the lanes of pass ``p``'s k-th draw. For
independent U(0, 1) draws, ``z = (m - 1/2) / sqrt(1 / (12 N))`` is standard normal (the
mean of 3072 uniforms is normal to within far less than the test's resolution), so for
each k, ``C_k = sum_p z[p, k]^2`` is chi-square with ``P`` degrees of freedom, and the
``C_k`` of different k are independent. Each ``C_k`` becomes a normal score
``q_k = Phi^-1(F_chi2(P)(C_k))``, large in either tail (too little spread across passes,
or too much), and ``T = sum_k q_k^2`` is chi-square with ``K`` degrees of freedom. The
test rejects when ``T`` exceeds its ``1 - FALSE_POSITIVE_RATE`` quantile, so independent
streams fail it with probability 1e-3; the seed is fixed, so the outcome is
deterministic. Measured (seed 0): consecutive PCG32 streams with one state (Dr.Jit's
``PCG32(n, state)``, rtref's seeding before rtref.core.rng) give T = 1943 (the spread of m is
0.38 - 3.30 times the independent one, by k); :func:`rtref.core.rng.lane_streams` gives
T = 73.8 (spread 0.82 - 1.28) and Mitsuba's independent sampler, seeded with the low 32
bits of the same pass states, 87.5 (0.76 - 1.22); the threshold is 104.7. Printed by
``python tests/test_rng.py``.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from rtref.core.backend import UInt32, dr
from rtref.core.rng import lane_streams, tea32
from rtref.rendering.driver import pass_seed

# isort: split
import mitsuba as mi  # after rtref, which chose a working libLLVM

mi.set_variant("llvm_ad_rgb")

N_LANES, DRAWS, PASSES = 3072, 64, 64  # 64 x 48 pixels; draws per lane; passes of a seed
FALSE_POSITIVE_RATE = 1e-3


def _lane_means(rng, draws: int) -> np.ndarray:
    """Mean over the lanes of each of the next ``draws`` draws (one kernel)."""
    means = [dr.mean(rng.next_float32()) for _ in range(draws)]
    dr.eval(*means)
    return np.array([np.asarray(m).item() for m in means], np.float64)


def _z(make_rng) -> np.ndarray:
    """z[p, k] of the module docstring for the streams ``make_rng(pass_state)`` gives."""
    m = np.stack([_lane_means(make_rng(pass_seed(0, p)), DRAWS) for p in range(PASSES)])
    return (m - 0.5) / np.sqrt(1.0 / (12.0 * N_LANES))


def _independence_statistic(make_rng) -> float:
    """T of the module docstring for the streams ``make_rng(pass_state)`` gives."""
    C = (_z(make_rng) ** 2).sum(axis=0)
    # Two tails of chi2(P), each as a normal score (sf for the upper tail keeps precision).
    q = np.where(C > PASSES, -stats.norm.ppf(stats.chi2.sf(C, PASSES)),
                 stats.norm.ppf(stats.chi2.cdf(C, PASSES)))
    return float((q**2).sum())


def test_lanes_are_independent():
    """The spread of the lanes' mean of each draw, over 64 passes of one seed, is that of
    independent draws (module docstring; false-positive rate 1e-3)."""
    T = _independence_statistic(lambda state: lane_streams(N_LANES, state))
    limit = stats.chi2.isf(FALSE_POSITIVE_RATE, DRAWS)
    assert T <= limit, f"T = {T:.1f} > {limit:.1f}: the lanes' streams are correlated"


def test_the_test_rejects_consecutive_streams_of_one_state():
    """The streams rtref drew before rtref.core.rng, ``PCG32(n, state)`` (consecutive
    increments and states of one pass state), fail the same test: it can fail."""
    from rtref.core.backend import PCG32, UInt64

    T = _independence_statistic(lambda state: PCG32(N_LANES, dr.opaque(UInt64, state)))
    assert T > stats.chi2.isf(FALSE_POSITIVE_RATE, DRAWS)


def test_tea_matches_mitsuba():
    """tea32 is Mitsuba's sample_tea_32 (4 rounds), bit for bit, on random blocks."""
    rng = np.random.default_rng(1)
    a, b = (rng.integers(0, 2**32, 1000, dtype=np.uint64).astype(np.uint32) for _ in "ab")
    ours = tea32(UInt32(a), UInt32(b))
    theirs = mi.sample_tea_32(mi.UInt32(a), mi.UInt32(b))
    for x, y in zip(ours, theirs, strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_streams_are_mitsubas_independent_sampler():
    """With a pass state below 2^32 (no high half), lane_streams draws what Mitsuba's
    independent sampler seeded with that value draws, lane by lane."""
    for state in (0, 7, 2**32 - 5):
        sampler = mi.load_dict({"type": "independent"})
        sampler.seed(state, 257)
        rng = lane_streams(257, state)
        for _ in range(5):
            np.testing.assert_array_equal(np.asarray(rng.next_float32()),
                                          np.asarray(sampler.next_1d()))


def test_high_half_of_the_state_changes_every_lane():
    """States that share their low 32 bits give unrelated streams (the high half enters
    initstate), so passes whose states differ only there do not repeat each other."""
    lo = 12345
    a = np.asarray(lane_streams(1000, lo).next_uint32())
    b = np.asarray(lane_streams(1000, lo | (1 << 40)).next_uint32())
    assert np.count_nonzero(a == b) < 5


def test_new_states_reuse_the_kernel():
    """The state reaches the kernel as data: a second state runs the same kernel."""
    def hashes(state):
        dr.kernel_history_clear()
        dr.set_flag(dr.JitFlag.KernelHistory, True)
        try:
            dr.eval(lane_streams(64, state).next_float32())
            return {e["hash"] for e in dr.kernel_history() if str(e["type"]).endswith("JIT")}
        finally:
            dr.set_flag(dr.JitFlag.KernelHistory, False)

    first = hashes(pass_seed(0, 0))
    assert first and hashes(pass_seed(3, 9)) == first


if __name__ == "__main__":
    # The figures of the module docstring: T and the spread of the lanes' mean of each
    # draw over the passes, relative to independent draws (smallest - largest over k).
    from rtref.core.backend import PCG32, UInt64

    def mitsuba_streams(state):
        sampler = mi.load_dict({"type": "independent"})
        sampler.seed(state % 2**32, N_LANES)

        class Draws:
            def next_float32(self):
                return sampler.next_1d()

        return Draws()

    for name, make in (("PCG32(n, state)", lambda s: PCG32(N_LANES, dr.opaque(UInt64, s))),
                       ("lane_streams", lambda s: lane_streams(N_LANES, s)),
                       ("Mitsuba independent", mitsuba_streams)):
        spread = np.sqrt((_z(make) ** 2).mean(axis=0))
        print(f"{name:20s} T = {_independence_statistic(make):7.1f} (limit "
              f"{stats.chi2.isf(FALSE_POSITIVE_RATE, DRAWS):.1f}); spread "
              f"{spread.min():.2f} - {spread.max():.2f} of independent draws")
