"""Verdicts for the consistent but biased estimators: photon mapping and SPPM.

A biased estimator cannot be tested for equality with a reference at one budget; what
it claims is a bias that falls with the budget in a known way. Both estimators follow a
power law in the budget ``n`` (photons for ``photon``, passes for ``sppm``)::

    E[I(n)] = L + c n^-beta

- photon mapping, k nearest photons: the bias is O(r^2) (the curvature of the
  radiance over the disc, Jensen 2001, 7.2) with ``r^2 ~ k / (N density)`` on a
  surface, so ``beta = 1``;
- SPPM: the radius shrinks as ``r_(i+1)^2 = r_i^2 (i + a) / (i + 1)`` (Knaus and
  Zwicker 2011; rtref's ``GAMMA = a = 2/3``), so ``r_i^2 ~ i^-(1-a)`` and the bias,
  an average of O(r_i^2) terms, falls as ``P^-(1-a)``: ``beta = 1/3``.

Renders at budgets ``n_0, 4 n_0, ...`` (each the mean of independent seeds) determine
``L`` and ``c`` per tile by least squares in the model (two budgets: Richardson's
``L = (I_1 - q I_0) / (1 - q)``, ``q = 4^-beta``). The verdict is built from two tests
on tile means of the channel sum (tiles of 8, 16, ... px and the whole image,
:func:`rtref.validation.stats.tile_sizes`), each a Welch t test, Sidak within a tile
size and Bonferroni across sizes, false-positive rate ``alpha``:

(a) consistency: the extrapolated limit ``L`` equals the reference. An error that does
    not fall with the budget (missing or wrong transport, a constant gain) shifts
    ``L`` and fails, whatever the budget.
(b) bound: the bias at the report's budget, ``|I_0 - ref|``, is at most the bias the
    model predicts there from the difference between budgets, ``|c n_0^-beta|`` (one
    sided). The stated bound is that prediction's upper confidence limit. Both tests
    use the same residual (``I_0 - ref - c n_0^-beta = L - ref``); (b) asks only
    whether the render is *further* from the reference than its own budgets explain.

The model is a claim about the estimator, and the test is of the claim: where the
bias does not fall as the model says (a k-nearest estimate capped at its maximum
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

Power: the smallest relative error, constant over a tile (or the image), that a test
detects with probability 0.8: ``ncp sigma / ref``, with ``ncp`` the noncentrality
of the noncentral t (the tile's dof) that exceeds that tile size's critical value
with probability 0.8. It is checked by injection into draws of the t statistics
(:func:`power_check`) and, in the tests, into synthetic renders.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

from rtref.validation.context import Context, Verdict, esc, fmt
from rtref.validation.stats import (
    ASSUMED_SAMPLES,
    Estimate,
    rounding_bound,
    shrink,
    sidak,
    tile_sizes,
)

__all__ = ["RATES", "BiasTest", "bias_test", "biased_renders", "biased_verdict", "judge",
           "model_weights", "power_check", "verdict_and_estimate"]

SPPM_GAMMA = 2.0 / 3.0  # rtref.integrators.sppm.GAMMA: the radius-reduction parameter
RATES = {"photon": 1.0, "sppm": 1.0 - SPPM_GAMMA}  # beta in bias ~ n^-beta
FACTOR = 4  # budget ratio between renders
BLOCK = 8  # the smallest tile side [px]
POWER = 0.8


def model_weights(budgets, beta: float) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares weights of the model ``I_j = L + b (n_j / n_0)^-beta``.

    Returns ``(w_L, w_b)`` with ``L = sum w_L[j] I_j`` and ``b = sum w_b[j] I_j`` (the
    bias at the first budget ``n_0``). Two budgets give Richardson extrapolation.
    """
    n = np.asarray(budgets, dtype=np.float64)
    X = np.stack([np.ones_like(n), (n / n[0]) ** -beta], axis=1)
    P = np.linalg.pinv(X)
    return P[0], P[1]


# ---- Tile statistics ----
def _tiles(x: np.ndarray, k: int) -> np.ndarray:
    """Means over ``k x k`` tiles of ``(..., H, W)``; edge tiles may be partial."""
    H, W = x.shape[-2:]
    Hp, Wp = -(-H // k) * k, -(-W // k) * k
    pad = np.zeros(x.shape[:-2] + (Hp, Wp))
    pad[..., :H, :W] = x
    cnt = np.zeros((Hp, Wp))
    cnt[:H, :W] = 1
    s = pad.reshape(x.shape[:-2] + (Hp // k, k, Wp // k, k)).sum(axis=(-3, -1))
    c = cnt.reshape(Hp // k, k, Wp // k, k).sum(axis=(1, 3))
    return (s / c).reshape(x.shape[:-2] + (-1,)), c.ravel()


@dataclass
class Family:
    """One tile size: per tile the residual, its standard deviation and dof."""

    size: int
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


def _family(stacks, w_L, w_b, ref: Estimate, k: int, kappa_min: float = 1.0,
            pooled: tuple[float, float] | None = None) -> Family:
    ref_sum = ref.mean.sum(axis=-1)
    ref_t, cnt = _tiles(ref_sum, k)
    # Channels of a reference pixel come from the same paths: bound as fully correlated.
    ref_v, _ = _tiles(np.sqrt(ref.var).sum(axis=-1) ** 2, k)
    ref_v = ref_v / cnt
    ref_dof = ref.n - 1

    R = len(stacks[0])
    if any(len(st) != R for st in stacks):
        raise ValueError("bias_test: every budget needs the same seeds (paired renders)")

    def combine(w):
        # Per seed first: a seed's renders at the budgets may share photons (a photon's
        # random stream depends on the seed and its index), so only seeds are independent.
        per = sum(wj * st.sum(axis=-1) for wj, st in zip(w, stacks, strict=True))
        tl, _ = _tiles(per, k)  # (R, T)
        vs = tl.var(axis=0, ddof=1) / R
        s2 = per.var(axis=0, ddof=1) / R
        vi, _ = _tiles(s2, k)
        q2, _ = _tiles(s2 * s2, k)
        return (tl.mean(axis=0), vs, vi / cnt, vs * vs / (R - 1),
                q2 / cnt**3 / (R - 1))

    limit, vs, vi, fs, fi = combine(w_L)
    bias0, vs_b, vi_b, _, _ = combine(w_b)
    base, *_ = combine(np.eye(len(stacks))[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        own = float(vs.sum() / vi.sum()) if vi.sum() > 0 else 1.0
        if pooled is None:
            kappa = max(kappa_min, own)
            dof_k = float(vs.sum() ** 2 / fs.sum()) if fs.sum() > 0 else np.inf
        else:  # one tile (the image): the inflation of the largest tiles (docstring)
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
    bound_ref, _ = _tiles(ref.bound.sum(axis=-1), k)
    rounding = rounding_bound(np.abs(np.concatenate(stacks)).mean(axis=0), ASSUMED_SAMPLES)
    bound_test, _ = _tiles(rounding.sum(axis=-1), k)
    return Family(k, ref_t, limit, bias0, base, np.sqrt(V), np.sqrt(v_b),
                  np.where(np.isfinite(dof), dof, 1e9), kappa, dof_k, own, bound_ref,
                  bound_test)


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


def _ncp(crit: np.ndarray, dof: np.ndarray) -> np.ndarray:
    """The shift (in standard deviations) a t test with ``dof`` detects with
    probability :data:`POWER` at the critical value ``crit``: the noncentrality of the
    noncentral t whose upper tail beyond ``crit`` is POWER (the estimated variance's
    own noise counts, which ``crit + t_0.8`` would ignore)."""
    from scipy.optimize import brentq

    out = np.empty(np.shape(crit))
    for i, (c, d) in enumerate(zip(np.ravel(crit), np.ravel(dof), strict=True)):
        if not (np.isfinite(c) and d >= 1):  # no variance estimate to speak of
            out.flat[i] = np.inf
            continue
        if d >= 1e4:  # the noncentral t is the normal
            out.flat[i] = c + sps.norm.ppf(POWER)
            continue
        try:
            out.flat[i] = brentq(lambda m, c=c, d=d: sps.nct.sf(c, d, m) - POWER, 0.0,
                                 min(50.0 * c + 50.0, 1e6))
        except ValueError:  # the series fails far out: beyond any useful power
            out.flat[i] = np.inf
    return out


def _crit(alpha_t: float, dof, two_sided: bool = True):
    return sps.t.isf(alpha_t / (2 if two_sided else 1), dof)


def bias_test(stacks: list[np.ndarray], budgets, beta: float, ref: Estimate,
              alpha: float = 0.01, block: int = BLOCK) -> BiasTest:
    """Tests (a) and (b) of the module docstring.

    Parameters
    ----------
    stacks : list of numpy.ndarray
        Per budget, the renders ``(R, H, W, 3)`` of seeds that are the same at every
        budget (paired; R >= 2). Renders of different seeds must be independent.
    budgets : sequence of float
        The budgets ``n_j`` (photons, passes), increasing.
    beta : float
        The bias exponent (:data:`RATES`).
    ref : Estimate
        The reference (Mitsuba's mean and variance of the mean, or a closed form).
    """
    w_L, w_b = model_weights(budgets, beta)
    sizes = tile_sizes(ref.shape, block)
    fams: list[Family] = []
    for k in sizes:
        prev = fams[-1] if fams else None
        one = -(-ref.shape[0] // k) * -(-ref.shape[1] // k) == 1
        fams.append(_family(stacks, w_L, w_b, ref, k, pooled=(
            (prev.kappa, prev.dof_kappa) if one and prev is not None else None)))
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
            power_t[f.size] = _ncp(_crit(a_t, f.dof), f.dof) * f.sd / scale
            bound_t[f.size] = (np.abs(f.bias0) + _crit(a_t, f.dof, False) * f.sd_b) / scale
    small, whole = fams[0], fams[-1]
    # Tiles with at least a tenth of the mean tile's light: a dim tile's relative
    # figures say little (its bias bound can be several times its value).
    lit = small.ref > 0.1 * np.mean(np.abs(small.ref))
    rel0 = (small.base - small.ref) / np.where(lit, small.ref, 1.0)
    # The tile of median power among the lit ones (the "tile" power and its check).
    pt = np.where(lit, power_t[small.size], np.inf)
    median_tile = int(np.argsort(pt)[max(int(lit.sum()) - 1, 0) // 2])
    return BiasTest(
        alpha, min(1.0, F * min(p_a)), min(1.0, F * min(p_b)), fams,
        {"tile": float(power_t[small.size][median_tile]), "tile_index": median_tile,
         "tile_best": float(np.min(power_t[small.size][lit])),
         "image": float(power_t[whole.size][0]), "tile_px": small.size},
        {"tile_max": float(np.max(bound_t[small.size][lit])),
         "image": float(bound_t[whole.size][0])},
        {"image": float((whole.base[0] - whole.ref[0]) / whole.ref[0]),
         "tile_max_abs": float(np.max(np.abs(rel0[lit])))})


def power_check(test: BiasTest, delta: float, where: str = "image", draws: int = 400,
                seed: int = 0) -> float:
    """Detection rate of test (a) when a relative error ``delta`` that does not fall
    with the budget is added to the limit (on the whole image, or on the tile of
    median power among the smallest, ``power["tile_index"]``), in ``draws`` draws of
    the t statistics: normal residuals with the test's standard deviations and
    chi-square variance estimates with its dof, the families drawn independently.
    An image-wide error shifts every family (each tile by ``delta``), a tile's only
    its own."""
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
            elif f is small:
                shift[target] = delta * f.ref[target]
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
def budget_key(integrator: str) -> str:
    return {"photon": "photons", "sppm": "spp"}[integrator]


def biased_renders(ctx: Context, scene, name: str, options: dict, seeds: int,
                   seed0: int) -> np.ndarray:
    """``seeds`` renders with seeds ``seed0 + 1000 s`` (as :meth:`Context.rtref_estimate`
    does), stacked ``(seeds, H, W, 3)``; cached in ``ctx.cache``."""
    key = ("biased-renders", name, tuple(sorted(options.items())), seeds, seed0)
    if key not in ctx.cache:
        out = []
        for s in range(seeds):
            est, _ = ctx.rtref(scene, **{**options, "seed": seed0 + 1000 * s})
            out.append(est.mean)
        ctx.cache[key] = np.stack(out)
    return ctx.cache[key]


def biased_verdict(ctx: Context, scene, name: str, integrator: str, ref: Estimate,
                   base_options: dict, levels: int = 2) -> tuple[Verdict, str]:
    """The verdict of ``integrator`` (photon or sppm) on ``scene`` against ``ref``.

    ``base_options`` are the report's render options (its budget); the renders at
    ``FACTOR``, ``FACTOR^2``, ... times it (``levels`` budgets in all) are made here,
    ``ctx.budget.biased_replicas`` seeds each, and cached. Status: ``fail`` if (a) or
    (b) rejects; else ``pass`` if the report's render agrees with the reference
    (:func:`rtref.validation.stats.compare`), else ``biased``.
    """
    key = budget_key(integrator)
    n0 = int(base_options[key])
    budgets = [n0 * FACTOR**j for j in range(levels)]
    R = ctx.budget.biased_replicas
    seed = int(base_options.get("seed", 1))
    stacks = []
    for n in budgets:
        ctx.log(f"biased {name} / {integrator} {key}={n} ({R} seeds)")
        # The same seeds at every budget, as rtref_estimate's (the renders pair up).
        stacks.append(biased_renders(ctx, scene, name, {**base_options, key: n}, R, seed))
    return judge(name, integrator, budgets, stacks, ref, ctx.budget.alpha)


def verdict_and_estimate(ctx: Context, scene, name: str, integ: str, ref: Estimate,
                         opts: dict):
    """``(estimate, timing, (verdict, html))`` for photon mapping or SPPM: the
    two-budget verdict (:func:`biased_verdict`) and, from its renders at the report's
    budget (cached, not rendered twice), the estimate a section compares and shows."""
    t0 = time.perf_counter()
    judged = biased_verdict(ctx, scene, name, integ, ref, opts)
    stack = biased_renders(ctx, scene, name, opts, ctx.budget.biased_replicas,
                           int(opts.get("seed", 1)))
    wall = time.perf_counter() - t0
    return Estimate.from_renders(list(stack)), {"wall": wall, "execute": wall,
                                                "compile": 0.0}, judged


def injected_gain(ctx: Context, name: str, integ: str, ref: Estimate, opts: dict,
                  gain: np.ndarray) -> dict:
    """The verdict again with ``gain`` (an ``(H, W, 3)`` image, e.g. 5 % of the caustic)
    added to every render at every budget: an error that does not fall with the budget,
    which the verdict must turn into ``fail``. Reads the renders
    :func:`biased_verdict` cached (nothing is rendered)."""
    key = budget_key(integ)
    n0, R, seed = int(opts[key]), ctx.budget.biased_replicas, int(opts.get("seed", 1))
    budgets = [n0 * FACTOR**j for j in range(2)]
    stacks = [ctx.cache[("biased-renders", name, tuple(sorted({**opts, key: n}.items())),
                         R, seed)] + gain for n in budgets]
    v, _ = judge(name, integ, budgets, stacks, ref, ctx.budget.alpha)
    return {"status": v.status, "p": v.p_value, "why": v.note}


def judge(name: str, integrator: str, budgets, stacks: list[np.ndarray], ref: Estimate,
          alpha: float) -> tuple[Verdict, str]:
    """The verdict from paired renders ``stacks`` at ``budgets`` (see
    :func:`biased_verdict`)."""
    from rtref.validation.stats import compare

    key = budget_key(integrator)
    R = len(stacks[0])
    bt = bias_test(stacks, budgets, RATES[integrator], ref, alpha)
    cmp = compare(Estimate.from_renders(stacks[0]), ref, alpha=alpha, metrics=False)
    if not bt.consistent:
        status, why = "fail", "the extrapolated limit differs from the reference"
    elif not bt.within_bound:
        status, why = "fail", "the bias exceeds what the budgets' difference predicts"
    else:
        status = "pass" if cmp.verdict == "same" else "biased"
        why = ""
    inj = {w: power_check(bt, bt.power["tile" if w == "tile" else "image"], w)
           for w in ("tile", "image")}
    measured = {
        "budgets": budgets, "budget_key": key, "seeds": R, "beta": RATES[integrator],
        "p_consistency": bt.p_consistency, "p_bound": bt.p_bound,
        "p_same_as_reference": cmp.p_value,
        "bias_at_budget": bt.measured_bias,
        "bias_bound": {**bt.bound, "source": (
            f"model bias ~ n^-{RATES[integrator]:.3g}: (I(n0) - I({FACTOR} n0)) / "
            f"(1 - {FACTOR}^-beta) per tile, plus its one-sided critical value")},
        "power_80": bt.power, "power_80_check_by_injection": inj,
        "kappa": {f.size: f.kappa for f in bt.families},
        "kappa_own": {f.size: f.kappa_own for f in bt.families},
    }
    v = Verdict("biased", name, integrator, status,
                f"{integrator}'s error falls as n^-{RATES[integrator]:.3g} to the reference",
                min(bt.p_consistency, bt.p_bound), alpha, measured, why)
    return v, _html(v, bt)


def _html(v: Verdict, bt: BiasTest) -> str:
    m = v.measured
    b, pw = m["bias_at_budget"], m["power_80"]
    return (f"<tr><td>{esc(v.case)}</td><td>{esc(v.integrator)}</td>"
            f"<td class='{esc(v.status)}'>{esc(v.status)}</td>"
            f"<td>{esc(m['budgets'])}</td><td>{fmt(bt.p_consistency)}</td>"
            f"<td>{fmt(bt.p_bound)}</td><td>{b['image']:+.2%} / {b['tile_max_abs']:.2%}</td>"
            f"<td>{m['bias_bound']['image']:.2%} / {m['bias_bound']['tile_max']:.2%}</td>"
            f"<td>{pw['image']:.2%} / {pw['tile']:.2%}</td><td>{esc(v.note)}</td></tr>")


TABLE_HEAD = ("<table><tr><th>case</th><th>integrator</th><th>verdict</th><th>budgets</th>"
              "<th>p (a) limit = reference</th><th>p (b) within bound</th>"
              "<th>bias at budget: image / worst tile</th><th>bound: image / worst tile"
              "</th><th>detects at 80 %: image / median tile</th><th>note</th></tr>")


# ---- Command line: the verdicts of a few cases ----
def case_inputs(ctx: Context, name: str, integrator: str):
    """``(scene, reference, options)`` for a closed-form case (the exact image, n = inf)
    or a matrix scene (Mitsuba's reference, as the matrix renders it)."""
    from rtref.validation import references as refs
    from rtref.validation.suites import render_options

    b = ctx.budget
    if name in refs.CASES:
        import rtref

        case = refs.CASES[name]
        exact, unc = case.exact(integrator, b.width, b.height)
        opts = render_options(ctx, integrator, dict(case.options), b.width, b.height)
        return rtref.loads(case.xml), Estimate(exact, unc**2, math.inf), opts
    from rtref.validation.convergence import _reference

    scene, ref, depth = _reference(ctx, name)
    return scene, ref, render_options(ctx, integrator, {"max_depth": depth}, b.width,
                                      b.height)


def main(argv=None) -> int:
    """``python -m rtref.validation.biased [--full] [CASE ...]``: print the verdicts."""
    import argparse
    import json
    import pickle
    import tempfile
    from pathlib import Path

    from rtref.validation.context import FULL, QUICK

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--full", action="store_true", help="the full suite's budget")
    ap.add_argument("cases", nargs="*", default=["mirror-image", "cornell-diffuse"])
    ap.add_argument("--integrators", default="photon,sppm")
    ap.add_argument("--cache", help="a pickle file keeping the renders between runs")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as out:
        ctx = Context(FULL if a.full else QUICK, out)
        if a.cache and Path(a.cache).exists():
            ctx.cache.update(pickle.loads(Path(a.cache).read_bytes()))
        for name in a.cases:
            for integ in a.integrators.split(","):
                try:
                    scene, ref, opts = case_inputs(ctx, name, integ)
                    v, _ = biased_verdict(ctx, scene, name, integ, ref, opts)
                    print(json.dumps(v.to_dict(), default=str), flush=True)
                finally:
                    if a.cache:  # renders and Mitsuba references, not scenes
                        keep = {k: x for k, x in ctx.cache.items()
                                if isinstance(x, (Estimate, np.ndarray))}
                        Path(a.cache).write_bytes(pickle.dumps(keep))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
