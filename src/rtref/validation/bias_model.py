"""The multi-budget test of a consistent but biased estimator (photon mapping, SPPM):
is its error falling with the budget as its bias model says?

A biased estimator cannot be tested for equality with a reference at one budget; what
it claims is a bias that falls with the budget in a known way. Both estimators' bias is
a series in the radius ``r`` of their density estimate's disc, which falls as a power
of the budget ``n`` (photons for ``photon``, passes for ``sppm``)::

    E[I(n)] = L + c_1 n^-beta_1 + c_2 n^-beta_2      (MODELS: (beta_1, beta_2))

- ``O(r^2)`` inside a surface, where the radiance is smooth across the disc (its
  curvature, Jensen 2001, 7.2);
- ``O(r)`` over a tile that an edge crosses: where the disc reaches past the edge of
  its surface onto a perpendicular one (the corners of a room, a box on the floor) or
  is cut off by it, its area ``pi r^2`` is not the surface's area inside it (at the
  edge itself half of it, -50 %), and the pixels within ``r`` of the edge, a share
  ``O(r)`` of the tile, carry that; so do the pixels within ``r`` of a caustic's or
  shadow's edge, where a k-nearest disc is not symmetric about the query. The
  one-term model ``c r^2`` missed this: on the Cornell box of meshes (32 x 24 px,
  6 seeds) photon mapping's image bias was -1.28 %, -0.63 %, -0.24 % at 5 x 10^4,
  2 x 10^5 and 8 x 10^5 photons (ratios 0.49, 0.38 per factor 4, where ``r^2``
  gives 0.25 and ``r`` 0.5), -3.7 %, -2.0 %, -0.3 % in the tile of the floor's
  corners, and the extrapolated limit missed the reference (p = 0.005).

The rates of ``r``:

- photon mapping, k nearest photons: ``r^2 ~ k / (N density)`` on a surface, and the
  verdict's renders shrink the maximum search distance as the k-nearest disc shrinks
  (:func:`rtref.validation.biased.budget_options`; with a fixed one the estimator is not
  consistent where fewer than k photons lie within it), so ``r ~ N^-1/2``:
  ``beta = (1/2, 1)``;
- SPPM: the radius shrinks as ``r_(i+1)^2 = r_i^2 (i + a) / (i + 1)`` (Knaus and
  Zwicker 2011; rtref's ``GAMMA = a = 2/3``), so ``r_i^2 ~ i^-(1-a)`` and the bias,
  an average over the passes of ``O(r_i)`` and ``O(r_i^2)`` terms, falls as
  ``P^-(1-a)/2`` and ``P^-(1-a)``: ``beta = (1/6, 1/3)``.

Renders at budgets ``n_0, 4 n_0, 16 n_0`` (each the mean of independent seeds; one
more budget than the model has terms) determine ``L`` and the ``c_i`` per tile by
least squares in the model, here exactly (the polynomial through the three points in
``x = (n / n_0)^-beta_1``, extrapolated to ``x = 0``: for photon mapping
``L = I_0 / 3 - 2 I_1 + 8 I_2 / 3``; the one-term model's two budgets give
Richardson's ``L = (I_1 - q I_0) / (1 - q)``, ``q = 4^-beta``). The second term costs
power: for renders equally noisy at every budget, the limit's standard deviation is
3.3 renders' (the one-term model's 1.4) for photon mapping and 24 renders' (3.2) for
SPPM, whose rates are slow; the renders at the larger budgets are less noisy over a
tile (the disc, the correlation length, shrinks), which the stated power includes.

The verdict is built from two tests on tile means of the channel sum (tiles of 8,
16, ... px and the whole image, :func:`rtref.validation.stats.tile_sizes`), each a
Welch t test, Sidak within a tile size and Bonferroni across sizes, false-positive rate ``alpha``:

(a) consistency: the extrapolated limit ``L`` equals the reference. An error that does
    not fall with the budget (missing or wrong transport, a constant gain) shifts
    ``L`` and fails, whatever the budget.
(b) bound: the bias at the report's budget, ``|I_0 - ref|``, is at most the bias the
    model predicts there from the difference between budgets, ``|c n_0^-beta|`` (one
    sided). The stated bound is that prediction's upper confidence limit. Both tests
    use the same residual (``I_0 - ref - c n_0^-beta = L - ref``); (b) asks only
    whether the render is *further* from the reference than its own budgets explain.

The model is a claim about the estimator, and the test is of the claim: where the
bias does not fall as the model says (a k-nearest estimate capped at a fixed maximum
radius, whose blur does not shrink until the photons are dense enough; a constant
factor such as k / (k - 1)), the extrapolated limit misses the reference and (a)
fails given enough power. That is a finding about the estimator, not noise.

Noise. Only seeds are independent (a seed's renders at the budgets share photons and
passes), so every statistic is formed per seed first and its variance taken over
seeds. Photon maps correlate neighbouring pixels, so a tile's variance is not the
sum of its pixels'. Per tile it is ``kappa * v_ind``: ``v_ind`` from the pixels' own
variances over seeds, ``kappa >= 1`` the variance inflation from the correlation,
pooled over the tiles of one size (the ratio of the tiles' seed variances to their
``v_ind``, summed over tiles); the dof of ``v_ind`` is Satterthwaite's over the
pixels divided by ``kappa`` (correlated pixels' variances are correlated too). The
whole image takes the inflation of the largest tiles: its own ratio would rest on
seeds - 1 dof (with 3 seeds its critical value is ~4x the normal one), and the
inflation saturates once tiles are larger than the photon footprint (measured on
the mirror image, 32 x 24 px: 6.4, 5.0, 6.1 at 8, 16, 32 px); its own ratio is
stated beside it (``kappa_own``). The reference's variance is added (its channels
bounded as fully correlated).

Weighted groups. Beside the tiles, a test may judge groups of pixels weighted by an
image of their own (a caustic's light): each is a family of one statistic, the weighted
mean ``sum w I / sum w``, whose variance is ``sum w^2 v / (sum w)^2`` from the pixels'
and takes the inflation of the largest tiles, as the image does. A local error that a
tile dilutes (a caustic covering a few percent of each tile it touches) is found there:
weighting by the error's own shape is the matched filter for it. The weights must come
from renders the test does not judge.

Power: the smallest relative error, constant over a tile (or the image), that a test
detects with probability 0.8: ``ncp sigma / ref``, with ``ncp`` the noncentrality
of the noncentral t (the tile's dof) that exceeds that tile size's critical value
with probability 0.8. It is checked by injection into draws of the t statistics
(:func:`power_check`) and, in the tests, into synthetic renders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

from rtref.validation.stats import (
    ASSUMED_SAMPLES,
    POWER,
    Estimate,
    detectable_shift,
    rounding_bound,
    shrink,
    sidak,
    tile_sizes,
)

__all__ = ["BLOCK", "FACTOR", "MODELS", "POWER", "RATES", "BiasTest", "bias_test",
           "model_weights", "power_check"]

SPPM_GAMMA = 2.0 / 3.0  # rtref.integrators.sppm.GAMMA: the radius-reduction parameter
# beta of the O(r^2) term alone, bias ~ n^-beta (inside a surface)
RATES = {"photon": 1.0, "sppm": 1.0 - SPPM_GAMMA}
# The bias model's exponents: the O(r) term of edges, then the O(r^2) term
MODELS = {k: (b / 2, b) for k, b in RATES.items()}
FACTOR = 4  # budget ratio between renders
BLOCK = 8  # the smallest tile side [px]


def model_weights(budgets, beta) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares weights of the model ``I_j = L + sum_i b_i (n_j / n_0)^-beta_i``
    (``beta`` one exponent or a sequence of them: :data:`MODELS`).

    Returns ``(w_L, w_b)`` with ``L = sum w_L[j] I_j`` and ``b = sum w_b[j] I_j`` (the
    bias at the first budget ``n_0``, all terms). Two budgets and one exponent give
    Richardson extrapolation.
    """
    n = np.asarray(budgets, dtype=np.float64)
    betas = np.atleast_1d(np.asarray(beta, dtype=np.float64))
    if n.ndim != 1 or len(n) <= len(betas) or np.any(n <= 0) or np.any(np.diff(n) <= 0):
        raise ValueError(f"model_weights: a model of {len(betas)} term(s) needs at least "
                         f"{len(betas) + 1} increasing positive budgets, not {list(n)}")
    X = np.stack([np.ones_like(n)] + [(n / n[0]) ** -b for b in betas], axis=1)
    P = np.linalg.pinv(X)
    return P[0], P[1:].sum(axis=0)


# ---- Tile statistics ----
def _group(x: np.ndarray, group, p: int) -> np.ndarray:
    """``sum w^p x / (sum w)^p`` over each group of pixels of ``(..., H, W)``: ``group``
    an int ``k`` (``k x k`` tiles, ``w = 1`` inside; edge tiles may be partial), or an
    ``(H, W)`` array of weights (one group). ``p = 1`` is the weighted mean, ``p = 2``
    turns pixel variances into the variance of that mean, ``p = 4`` its square's
    (Satterthwaite's dof)."""
    H, W = x.shape[-2:]
    if not isinstance(group, (int, np.integer)):
        w = np.asarray(group, dtype=np.float64)
        return (np.sum(w**p * x, axis=(-2, -1)) / np.sum(w) ** p)[..., None]
    k = int(group)
    Hp, Wp = -(-H // k) * k, -(-W // k) * k
    pad = np.zeros(x.shape[:-2] + (Hp, Wp))
    pad[..., :H, :W] = x
    cnt = np.zeros((Hp, Wp))
    cnt[:H, :W] = 1
    s = pad.reshape(x.shape[:-2] + (Hp // k, k, Wp // k, k)).sum(axis=(-3, -1))
    c = cnt.reshape(Hp // k, k, Wp // k, k).sum(axis=(1, 3))
    return (s / c**p).reshape(x.shape[:-2] + (-1,))


@dataclass
class Family:
    """One tile size: per tile the residual, its standard deviation and dof."""

    size: int | str  # tile side [px], or the name of a weighted group
    ref: np.ndarray  # reference tile means (channel sum)
    limit: np.ndarray  # extrapolated limit L
    bias0: np.ndarray  # model bias at the report's budget, c n_0^-beta
    base: np.ndarray  # the render at the report's budget
    sd: np.ndarray  # sd of L - ref (= sd of I_0 - ref - bias0)
    sd_b: np.ndarray  # sd of bias0
    dof: np.ndarray
    kappa: float  # variance inflation from pixel correlation (the one used)
    dof_kappa: float
    kappa_own: float  # this size's own ratio (for one tile: dof = seeds - 1)
    bound_ref: np.ndarray  # the reference's bound (rounding, quadrature), tile means
    bound_test: np.ndarray  # one render's float32 rounding bound, tile means


def _family(stacks, w_L, w_b, ref: Estimate, group, kappa_min: float = 1.0,
            pooled: tuple[float, float] | None = None, name=None) -> Family:
    ref_sum = ref.mean.sum(axis=-1)
    ref_t = _group(ref_sum, group, 1)
    # Channels of a reference pixel come from the same paths: bound as fully correlated.
    ref_v = _group(np.sqrt(ref.var).sum(axis=-1) ** 2, group, 2)
    ref_dof = ref.dof

    R = len(stacks[0])
    if any(len(st) != R for st in stacks):
        raise ValueError("bias_test: every budget needs the same seeds (paired renders)")

    def combine(w):
        # Per seed first: a seed's renders at the budgets may share photons (a photon's
        # random stream depends on the seed and its index), so only seeds are independent.
        per = sum(wj * st.sum(axis=-1) for wj, st in zip(w, stacks, strict=True))
        tl = _group(per, group, 1)  # (R, T)
        vs = tl.var(axis=0, ddof=1) / R
        s2 = per.var(axis=0, ddof=1) / R
        return (tl.mean(axis=0), vs, _group(s2, group, 2), vs * vs / (R - 1),
                _group(s2 * s2, group, 4) / (R - 1))

    limit, vs, vi, fs, fi = combine(w_L)
    bias0, vs_b, vi_b, _, _ = combine(w_b)
    base, *_ = combine(np.eye(len(stacks))[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        own = float(vs.sum() / vi.sum()) if vi.sum() > 0 else 1.0
        if pooled is None:
            kappa = max(kappa_min, own)
            dof_k = float(vs.sum() ** 2 / fs.sum()) if fs.sum() > 0 else np.inf
        else:  # one tile (the image, a group): the inflation of the largest tiles
            kappa, dof_k = pooled
        # Satterthwaite's dof counts the pixels' variances as independent; they are
        # correlated as the pixels are, so at most 1/kappa of them count.
        dof_i = np.where(fi > 0, vi * vi / fi, np.inf) / kappa
        v, v_b = kappa * vi, kappa * vi_b
        dof_v = 1.0 / (1.0 / dof_i + 1.0 / dof_k)
        V = v + ref_v
        den = v * v / dof_v + ref_v * ref_v / ref_dof
        dof = np.where(den > 0, V * V / np.where(den > 0, den, 1.0), np.inf)
    # Bounds, as in rtref.validation.stats.compare: an error the same in every render
    # (float32 rounding) does not average away over seeds or a tile's pixels.
    bound_ref = _group(ref.bound.sum(axis=-1), group, 1)
    rounding = rounding_bound(np.abs(np.concatenate(stacks)).mean(axis=0), ASSUMED_SAMPLES)
    bound_test = _group(rounding.sum(axis=-1), group, 1)
    return Family(group if name is None else name, ref_t, limit, bias0, base, np.sqrt(V),
                  np.sqrt(v_b), np.where(np.isfinite(dof), dof, 1e9), kappa, dof_k, own,
                  bound_ref, bound_test)


@dataclass
class BiasTest:
    """The outcome of :func:`bias_test` (module docstring)."""

    alpha: float
    p_consistency: float  # Bonferroni over tile sizes of the Sidak p of each
    p_bound: float
    families: list[Family]
    power: dict  # relative error found at 80 %: "tile" (the median tile), "image"
    bound: dict  # stated bias bound at the report's budget, relative
    measured_bias: dict  # (I_0 - ref) / ref: image, and the largest |.| over tiles

    @property
    def consistent(self) -> bool:
        return self.p_consistency > self.alpha

    @property
    def within_bound(self) -> bool:
        return self.p_bound > self.alpha


def _crit(alpha_t: float, dof, two_sided: bool = True):
    return sps.t.isf(alpha_t / (2 if two_sided else 1), dof)


def bias_test(stacks: list[np.ndarray], budgets, beta: float, ref: Estimate,
              alpha: float = 0.01, block: int = BLOCK,
              groups: dict[str, np.ndarray] | None = None) -> BiasTest:
    """Tests (a) and (b) of the module docstring.

    Parameters
    ----------
    stacks : list of numpy.ndarray
        Per budget, the renders ``(R, H, W, 3)`` of seeds that are the same at every
        budget (paired; R >= 2). Renders of different seeds must be independent.
    budgets : sequence of float
        The budgets ``n_j`` (photons, passes), increasing: one more than ``beta`` has
        exponents (or more).
    beta : float or sequence of float
        The bias model's exponents (:data:`MODELS`; one: :data:`RATES`).
    ref : Estimate
        The reference (Mitsuba's mean and variance of the mean, or a closed form).
    groups : dict of str to numpy.ndarray, optional
        Weighted pixel groups tested beside the tiles, each one more family of one
        "tile": ``(H, W)`` non-negative weights (for example a caustic's light, to
        test the pixels it lights). The weights must not depend on ``stacks`` or
        ``ref`` (chosen from them, they would select those renders' noise).
    """
    w_L, w_b = model_weights(budgets, beta)
    sizes = tile_sizes(ref.shape, block)
    fams: list[Family] = []
    for k in sizes:
        prev = fams[-1] if fams else None
        one = -(-ref.shape[0] // k) * -(-ref.shape[1] // k) == 1
        fams.append(_family(stacks, w_L, w_b, ref, k, pooled=(
            (prev.kappa, prev.dof_kappa) if one and prev is not None else None)))
    # A weighted group, like the whole image, takes the inflation of the largest tiles.
    tiled = [f for f in fams if len(f.ref) > 1] or fams
    for name, w in (groups or {}).items():
        if np.shape(w) != ref.shape[:2] or np.any(~np.isfinite(w)) or np.any(
                np.asarray(w) < 0) or not np.any(np.asarray(w) > 0):
            raise ValueError(f"bias_test: group {name!r} needs finite non-negative "
                             f"weights of shape {ref.shape[:2]}, not all zero")
        fams.append(_family(stacks, w_L, w_b, ref, np.asarray(w, np.float64),
                            pooled=(tiled[-1].kappa, tiled[-1].dof_kappa), name=name))
    F = len(fams)
    p_a, p_b, power_t, bound_t = [], [], {}, {}
    for f in fams:
        T = len(f.ref)
        a_t = -math.expm1(math.log1p(-alpha / F) / T)  # Sidak per-tile level
        # Each residual first uses up its float32 rounding bound: the limit's is the
        # renders' weighted by |w_L|, the excess's that of base - ref and of bias0.
        r = shrink(f.limit - f.ref, np.abs(w_L).sum() * f.bound_test + f.bound_ref)
        excess = np.abs(f.base - f.ref) - np.abs(f.bias0) - (
            (1 + np.abs(w_b).sum()) * f.bound_test + f.bound_ref)
        # A tile without noise (the sky in every render and the reference) is exact:
        # it passes where its residual is within the bounds, else it fails.
        sd = np.where(f.sd > 0, f.sd, 1.0)
        pa = np.where(f.sd > 0, 2 * sps.t.sf(np.abs(r) / sd, f.dof), (r == 0).astype(float))
        pb = np.where(f.sd > 0, sps.t.sf(excess / sd, f.dof), (excess <= 0).astype(float))
        p_a.append(float(sidak(pa.min(), T)))
        p_b.append(float(sidak(pb.min(), T)))
        scale = np.where(np.abs(f.ref) > 0, np.abs(f.ref), np.nan)
        with np.errstate(divide="ignore", invalid="ignore"):
            power_t[f.size] = detectable_shift(_crit(a_t, f.dof), f.dof) * f.sd / scale
            bound_t[f.size] = (np.abs(f.bias0) + _crit(a_t, f.dof, False) * f.sd_b) / scale
    small, whole = fams[0], fams[len(sizes) - 1]
    # Tiles with at least a tenth of the mean tile's light: a dim tile's relative
    # figures say little (its bias bound can be several times its value).
    lit = small.ref > 0.1 * np.mean(np.abs(small.ref))
    rel0 = (small.base - small.ref) / np.where(lit, small.ref, 1.0)
    # The tile of median power among the lit ones (the "tile" power and its check).
    pt = np.where(lit, power_t[small.size], np.inf)
    median_tile = int(np.argsort(pt)[max(int(lit.sum()) - 1, 0) // 2])
    named = fams[len(sizes):]
    return BiasTest(
        alpha, min(1.0, F * min(p_a)), min(1.0, F * min(p_b)), fams,
        {"tile": float(power_t[small.size][median_tile]), "tile_index": median_tile,
         "tile_best": float(np.min(power_t[small.size][lit])),
         "image": float(power_t[whole.size][0]), "tile_px": small.size,
         **{f.size: float(power_t[f.size][0]) for f in named}},
        {"tile_max": float(np.max(bound_t[small.size][lit])),
         "image": float(bound_t[whole.size][0]),
         **{f.size: float(bound_t[f.size][0]) for f in named}},
        {"image": float((whole.base[0] - whole.ref[0]) / whole.ref[0]),
         "tile_max_abs": float(np.max(np.abs(rel0[lit]))),
         **{f.size: float((f.base[0] - f.ref[0]) / f.ref[0]) for f in named}})


def power_check(test: BiasTest, delta: float, where: str = "image", draws: int = 400,
                seed: int = 0) -> float:
    """Detection rate of test (a) when a relative error ``delta`` that does not fall
    with the budget is added to the limit (on the whole image, on the tile of median
    power among the smallest, ``power["tile_index"]`` (``where="tile"``), or on a
    weighted group named ``where``), in ``draws`` draws of the t statistics: normal
    residuals with the test's standard deviations and chi-square variance estimates
    with its dof, the families drawn independently. An image-wide error shifts every
    family (each tile by ``delta``); a tile's or a group's only its own family (an
    error there would shift other families too, which can only add detections)."""
    rng = np.random.default_rng(seed)
    F = len(test.families)
    hits = 0
    small = test.families[0]
    target = test.power["tile_index"]
    for _ in range(draws):
        ps = []
        for f in test.families:
            shift = np.zeros_like(f.ref)
            if where == "image":
                shift = delta * f.ref  # every tile of every size
            elif where == "tile" and f is small:
                shift[target] = delta * f.ref[target]
            elif f.size == where:
                shift = delta * f.ref
            # The t statistic with an estimated variance: (shift + sd Z) / (sd s),
            # s^2 ~ chi2_dof / dof.
            dof = np.minimum(f.dof, 1e6)
            noisy = f.sd > 0  # exact tiles pass (bias_test)
            z = np.where(noisy, shift / np.where(noisy, f.sd, 1.0), 0.0) + rng.standard_normal(
                len(f.ref))
            t = np.where(noisy, z / np.sqrt(rng.chisquare(dof) / dof), 0.0)
            ps.append(sidak((2 * sps.t.sf(np.abs(t), f.dof)).min(), len(f.ref)))
        hits += min(1.0, F * min(ps)) <= test.alpha
    return hits / draws


# ---- Renders and the verdict ----
