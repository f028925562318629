"""Report sections: closed-form references and energy conservation.

Each section renders with rtref, tests against a reference with
:func:`rtref.validation.stats.compare` (per-pixel and tile Welch tests with variance
floors, Sidak within and Bonferroni across families, false-positive rate ``alpha``),
and returns a :class:`~rtref.validation.context.SectionResult`.

A closed form enters the test as an :class:`Estimate` with ``n = inf``, no noise, and a
bound: its own numerical uncertainty (quadrature over the pixel and float32 rounding)
plus the case's allowance for a documented approximation
(:func:`rtref.validation.references.reference_estimate`). The test asks whether the
render differs from the exact value by more than that bound and its noise: in every
pixel and every tile the difference first uses up the bound (which a tile's mean keeps
whole: a bias does not average away), then the render's noise must explain the rest.
"""

from __future__ import annotations

import math

import numpy as np

from rtref.validation import references as refs
from rtref.validation.context import (
    BIAS_LIMIT,
    BIASED,
    Context,
    SectionResult,
    Verdict,
    esc,
    fmt,
    histogram_svg,
    img_tag,
    relative_bias,
    status_cell,
    status_for,
)
from rtref.validation.stats import Estimate, z_power

__all__ = ["closed_forms", "energy", "render_options"]

QUICK_CASES = ("point-over-plane", "sphere-point-centre", "sphere-point-offcentre",
               "emitting-shell", "furnace-diffuse", "furnace-glass", "mirror-image")


def render_options(ctx: Context, integrator: str, extra: dict, width: int,
                   height: int, seed: int = 1) -> dict:
    """rtref options for one render at the suite's budget."""
    b = ctx.budget
    opts = dict(width=width, height=height, spp=b.spp, seed=seed, aa="stochastic",
                photons=b.photons)
    opts.update(extra)
    opts.update(refs.INTEGRATOR_OPTIONS[integrator])
    if integrator == "sppm":
        opts["spp"] = b.sppm_passes  # passes of `photons` photons each
    return opts


POWER_LIMIT = 0.01  # a verdict that cannot find a 1 % image-wide error says so


def state_power(v: Verdict, power: dict) -> None:
    """Put a verdict's power into ``v``: per quantity it tests, the error it finds with
    probability at least 80 % (``"image"``: an image-wide relative error, as
    :func:`rtref.validation.stats.compare` states it; a deterministic check finds every
    error past its tolerance). The note says so where the image-wide error is larger
    than :data:`POWER_LIMIT`."""
    v.measured["power_80"] = dict(power)
    image = power.get("image")
    if image is not None and image > POWER_LIMIT:
        v.note = (v.note + "; " if v.note else "") + (
            f"sure to find (80 %) only an image-wide error of {image:.1%}, "
            "not 1 %: the reference's or the render's noise is too large")


def power_cell(m: dict) -> str:
    """A verdict's stated power for a table cell: the image-wide error, or else each
    quantity's."""
    pw = m.get("power_80") or {}
    if "image" in pw or not pw:
        return fmt(pw.get("image"))
    return esc(", ".join(f"{k} {fmt(x)}" for k, x in pw.items()))


def verdict_row(v: Verdict, images: list[str], hist: str) -> str:
    m = v.measured
    cells = "".join(img_tag(src, t, 96) for src, t in images)
    return (f"<tr><td>{esc(v.case)}</td><td>{esc(v.integrator)}</td>{status_cell(v)}"
            f"<td>{fmt(v.p_value)}</td><td>{power_cell(m)}</td>"
            f"<td>{fmt(m.get('relative_bias'))}</td>"
            f"<td>{fmt(m.get('relmse'))}</td><td>{fmt(m.get('max_abs_z'))}</td>"
            f"<td>{fmt(m.get('seconds'))}</td><td class='imgs'>{cells}</td>"
            f"<td>{hist}</td><td>{esc(v.note)}</td></tr>")


TABLE_HEAD = ("<table><tr><th>case</th><th>integrator</th><th>verdict</th><th>p</th>"
              "<th>detects at 80 % (image)</th><th>bias (rel.)</th><th>relMSE</th>"
              "<th>max |z|</th><th>s</th>"
              "<th>test / reference / z map</th><th>p histogram</th><th>note</th></tr>")


def closed_forms(ctx: Context) -> SectionResult:
    """Every closed-form case (:mod:`rtref.validation.references`) with every
    integrator that computes it, tested against the exact image."""
    b = ctx.budget
    names = ctx.selection.get("closed_forms") or (
        QUICK_CASES if b.name == "quick" else tuple(refs.CASES))
    rows, verdicts = [], []
    for name in names:
        case = refs.CASES[name]
        scene = _loads(case.xml)
        for integ, extra in case.integrators.items():
            if integ not in ctx.selection.get("integrators", (integ,)):
                continue
            opts = render_options(ctx, integ, {**case.options, **extra}, b.width, b.height)
            ctx.log(f"closed form {name} / {integ}")
            exact, unc = case.exact(integ, b.width, b.height)
            allowance = case.allowance.get(integ, 0.0)
            ref = refs.reference_estimate(exact, unc, allowance)
            judged = None
            if integ in BIASED:
                # The two-budget verdict (rtref.validation.biased); its renders at the
                # report's budget are this row's estimate. Its tile model reads the
                # reference's uncertainty from the variance, as it always has.
                from rtref.validation.biased import verdict_and_estimate

                as_noise = Estimate(exact, unc**2 + (allowance * exact) ** 2, math.inf)
                est, timing, judged = verdict_and_estimate(ctx, scene, name, integ,
                                                           as_noise, opts)
            else:
                est, timing = ctx.rtref_estimate(scene, **opts)
            cmp = ctx.compare(est, ref)
            claim = case.formula if integ not in ("whitted", "path-whitted") else (
                f"{case.formula} (the part Whitted's light paths carry)")
            bias = relative_bias(est.mean, exact)
            v = Verdict("closed-form", name, integ, status_for(integ, cmp, bias), claim,
                        cmp.p_value, cmp.alpha, {
                            "relative_bias": bias,
                            "relmse": cmp.metrics.get("relmse"),
                            "max_abs_z": float(np.max(np.abs(cmp.z))),
                            "seconds": timing["wall"], "spp": opts["spp"]})
            if judged is None:
                state_power(v, cmp.power)
            else:
                bv, _ = judged
                v.status, v.p_value, v.note = bv.status, bv.p_value, bv.note
                v.claim = f"{claim} (the limit of {integ}'s bias model over two budgets)"
                v.measured.update(p_same_as_reference=cmp.p_value, **{
                    k: bv.measured[k] for k in ("budgets", "seeds", "p_consistency",
                                                "p_bound", "bias_at_budget", "bias_bound",
                                                "power_80")})
            if allowance:
                sep = "; " if v.note else ""
                v.note += (f"{sep}reference allowance {allowance:g} of the value: "
                           f"{case.allowance_why}")
            from rtref.validation.metrics import z_map_image

            tag = f"cf-{name}-{integ}"
            images = [(ctx.png(tag + "-test", est.mean), "rtref"),
                      (ctx.png(tag + "-ref", exact), "exact"),
                      (ctx.png_raw(tag + "-z", z_map_image(cmp.z)), "z")]
            rows.append(verdict_row(v, images, histogram_svg(cmp.pixel_p)))
            verdicts.append(v)
    if "sphere-point-centre" in names and "whitted" in ctx.selection.get(
            "integrators", ("whitted",)):
        v, row = float_exactness(ctx)
        verdicts.append(v)
        rows.append(row)
    body = (f"<p>Each render ({b.width} x {b.height}, {b.spp} spp; SPPM "
            f"{b.sppm_passes} passes of {b.photons} photons; photon mapping "
            f"{b.photons} photons) is tested against the exact image. The test: "
            f"{esc(_test_name(ctx))}; alpha = {b.alpha}. Reference uncertainty, a bound on "
            f"its error (not noise): pixel quadrature (16 x 16 vs 8 x 8 midpoint grids) "
            f"and float32 rounding.</p>"
            + _case_list(names) + TABLE_HEAD + "".join(rows) + "</table>")
    return SectionResult("closed_forms", "Closed-form references", body,
                         {"cases": list(names), "verdicts": [v.to_dict() for v in verdicts]},
                         verdicts)


EXACT_ULPS = 32  # float32 steps a deterministic pixel may be off the closed form


def float_exactness(ctx: Context) -> tuple[Verdict, str]:
    """Whitted's integrator through the pixel centres (``aa="none"``: deterministic) of
    the point light at the centre of a sphere, against the closed form at the same
    points. Every distance in this scene is about 1, so float32 arithmetic is good to a
    few ulps; the tolerance is :data:`EXACT_ULPS` float32 steps of the value."""
    case = refs.CASES["sphere-point-centre"]
    b = ctx.budget
    ctx.log("closed form sphere-point-centre / whitted, pixel centres")
    est, timing = ctx.rtref(_loads(case.xml), integrator="whitted", aa="none",
                            width=b.width, height=b.height, **case.options)
    exact, _ = case.exact("whitted", b.width, b.height, 1)
    rel = (est.mean - exact) / exact
    tol = EXACT_ULPS * float(np.finfo(np.float32).eps)
    worst = float(np.max(np.abs(rel)))
    v = Verdict("closed-form", "sphere-point-centre (pixel centres)", "whitted",
                "pass" if worst <= tol else "fail",
                f"{case.formula} to {EXACT_ULPS} float32 ulps (deterministic)", None, None,
                {"relative_bias": float(np.median(rel)), "max_abs_relative_error": worst,
                 "min_relative_error": float(rel.min()), "tolerance": tol,
                 "seconds": timing["wall"], "spp": 1})
    if v.status == "fail":
        v.note = (f"every pixel off by {rel.min():+.1e} .. {rel.max():+.1e} (tolerance "
                  f"{tol:.1e}); a systematic error: e.g. the inverse-square falloff taken "
                  "from the shadow ray's offset origin instead of the surface point")
    tag = "cf-exact-sphere-point-centre"
    images = [(ctx.png(tag + "-test", est.mean), "rtref"),
              (ctx.png(tag + "-ref", exact), "exact")]
    return v, verdict_row(v, images, "")


def _case_list(names) -> str:
    items = "".join(f"<li><b>{esc(n)}</b>: {esc(refs.CASES[n].title)}; "
                    f"<code>{esc(refs.CASES[n].formula)}</code></li>" for n in names)
    return f"<ul>{items}</ul>"


def _test_name(ctx: Context) -> str:
    z = np.zeros((8, 8, 3))
    return ctx.compare(Estimate(z, z + 1, 16), Estimate(z, z + 1, 16)).test


def _loads(xml: str):
    import rtref

    return rtref.loads(xml)


# ---- Energy ----
def face_rotations() -> list[tuple[str, tuple[float, float, float]]]:
    """The six cube faces as camera rotations (fractions of a turn): +x, -x, +y, -y,
    +z, -z."""
    return [("+x", (0, 0, 0)), ("-x", (0, 0, 0.5)), ("+y", (0, 0, 0.25)),
            ("-y", (0, 0, -0.25)), ("+z", (0, -0.25, 0)), ("-z", (0, 0.25, 0))]


def face_solid_angles(n: int) -> np.ndarray:
    """Solid angle of each pixel of an n x n face of fov 90 degrees (image plane at
    distance 1, half-width 1): the integral of ``(1 + x^2 + y^2)^(-3/2)`` over the
    pixel, in closed form ``atan(x y / sqrt(1 + x^2 + y^2))`` at its corners."""
    e = np.linspace(-1, 1, n + 1)
    X, Y = np.meshgrid(e, e)
    F = np.arctan(X * Y / np.sqrt(1 + X * X + Y * Y))
    return F[1:, 1:] - F[1:, :-1] - F[:-1, 1:] + F[:-1, :-1]


def _sphere_scene(rho, I, lp, rot) -> str:
    return (f'<?xml version="1.0"?><scene><camera fov="90"><rotate x="{rot[0]}" '
            f'y="{rot[1]}" z="{rot[2]}"/></camera><light int="{I}"><position x="{lp[0]}" '
            f'y="{lp[1]}" z="{lp[2]}"/></light><sphere radius="1"><surface>'
            f'<color r="{rho[0]}" g="{rho[1]}" b="{rho[2]}"/></surface></sphere></scene>')


ENERGY_RHO = (0.7, 0.5, 0.3)
ENERGY_I = 2.0
ENERGY_LIGHT = (0.4, 0.2, -0.3)


def energy(ctx: Context) -> SectionResult:
    """Emitted power = absorbed power in a closed diffuse sphere (point light off
    centre), per integrator, and the photon tracer's bookkeeping."""
    rho, I = np.asarray(ENERGY_RHO), ENERGY_I
    phi = 4 * math.pi * I
    n = 16 if ctx.budget.name == "quick" else 32
    omega = face_solid_angles(n)[..., None]
    # Absorbed flux density (1 - rho) E, with E = pi L / rho at a Lambertian wall, times
    # the wall area R^2 d(omega) seen by a pixel of a camera at the centre (R = 1).
    weight = (1 - rho) / rho * math.pi * omega
    # SPPM needs its passes x faces x seeds: the full suite only.
    integrators = ["path", "photon"] + ([] if ctx.budget.name == "quick" else ["sppm"])
    integrators = [i for i in integrators if i in ctx.selection.get("integrators", (i,))]
    verdicts, rows = [], []
    # The estimator's discretisation error, from the closed form's own pixel means.
    disc = np.zeros(3)
    for _, rot in face_rotations():
        L, _ = refs.pixel_average(lambda o, d: _offcentre_L(o, d, rho, I), 90, (0, 0, 0),
                                  rot, n, n)
        disc += np.sum(weight * L, axis=(0, 1))
    disc_err = np.abs(disc - phi)
    for integ in integrators:
        total, var = np.zeros(3), np.zeros(3)
        seconds = 0.0
        for i, (face, rot) in enumerate(face_rotations()):
            scene = _loads(_sphere_scene(rho, I, ENERGY_LIGHT, rot))
            opts = render_options(ctx, integ, {"max_depth": 64}, n, n, seed=11 + i)
            ctx.log(f"energy {integ} face {face}")
            est, timing = ctx.rtref_estimate(scene, **opts)
            seconds += timing["wall"]
            total += np.sum(weight * est.mean, axis=(0, 1))
            var += np.sum(weight**2 * est.var, axis=(0, 1))
        se = np.sqrt(var + disc_err**2)
        z = (total - phi) / se
        p = float(min(1.0, 3 * 2 * (1 - _norm_cdf(np.max(np.abs(z))))))  # Bonferroni x3
        ok = p > ctx.budget.alpha
        bias = float(np.mean(total / phi - 1))
        status = "pass" if ok else ("biased" if integ in BIASED and abs(bias) <= BIAS_LIMIT
                                    else "fail")
        v = Verdict("energy", "closed sphere, point light off centre", integ, status,
                    "absorbed power = emitted power 4 pi I (per channel)", p,
                    ctx.budget.alpha,
                    {"relative_bias": bias,
                     "absorbed_over_emitted": (total / phi).tolist(),
                     "max_abs_z": float(np.max(np.abs(z))), "seconds": seconds})
        # An image-wide relative error moves the absorbed power by as much.
        state_power(v, {"image": z_power(se / phi, ctx.budget.alpha / 3)})
        verdicts.append(v)
        rows.append(f"<tr><td>{esc(integ)}</td>{status_cell(v)}<td>{fmt(p)}</td>"
                    f"<td>{esc(', '.join(f'{x:.5f}' for x in total / phi))}</td>"
                    f"<td>{fmt(float(np.max(np.abs(z))))}</td><td>{fmt(seconds)}</td></tr>")
    bk = photon_bookkeeping(ctx, rho, I)
    verdicts += bk[0]
    body = (
        "<p>A closed diffuse sphere (R = 1, albedo " + esc(ENERGY_RHO) + f") around a point "
        f"light of intensity {I} off centre: all emitted power 4 pi I is absorbed by the "
        f"walls. The absorbed power is measured from six {n} x {n} renders (fov 90, the "
        "cube's faces) taken from the centre, where a pixel sees wall area R^2 d(omega) "
        "head-on: P = sum (1 - rho)/rho pi L d(omega). Its standard error comes from the "
        "pixel variances plus the discretisation error of the sum (the same sum over the "
        f"closed form's pixel means: {esc(', '.join(f'{x:.2e}' for x in disc_err / phi))} "
        "relative). A z test per channel, Bonferroni over the three. Whitted's integrator "
        "is not in the table: it computes direct light only, so it conserves nothing by "
        "design (its direct term is checked in the closed forms).</p>"
        "<table><tr><th>integrator</th><th>verdict</th><th>p</th><th>absorbed / emitted "
        "(R, G, B)</th><th>max |z|</th><th>s</th></tr>" + "".join(rows) + "</table>"
        + bk[1])
    return SectionResult("energy", "Energy conservation", body,
                         {"verdicts": [v.to_dict() for v in verdicts]}, verdicts)


def _norm_cdf(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2))


def _offcentre_L(o, d, rho, I):
    lp = np.asarray(ENERGY_LIGHT)
    p = o + refs.hit_sphere(o, d, (0, 0, 0), 1.0, inside=True)[..., None] * d
    r = lp - p
    dist = np.linalg.norm(r, axis=-1)
    cos = np.sum(r * (-p), axis=-1) / dist
    return rho / math.pi * ((I * cos / dist**2)[..., None] + rho * I / (1 - rho))


def roulette_sphere_moments(rho, D: int, N: int, phi) -> tuple[np.ndarray, ...]:
    """Mean and standard deviation of the absorbed and the truncated power of ``N``
    photons of total power ``phi`` from a point light inside a closed Lambertian sphere
    of albedo ``rho`` (per channel), traced for ``D`` hits with rtref's roulette.

    Every hit absorbs ``1 - rho`` of the incident power; roulette keeps a photon with
    ``q = max(rho)`` (its power ratio, the same at every hit) and divides by ``q``, so a
    photon that reached hit ``b`` (probability ``q^b``) carries ``(phi / N) (rho / q)^b``.
    A photon reaching ``m`` hits (``P(m) = q^(m-1) (1 - q)`` for ``m < D``, ``q^(D-1)``
    for ``D``) absorbs ``S_m = sum_{b<m} (phi / N) (1 - rho) (rho / q)^b``; it is cut off
    with ``(phi / N) (rho / q)^D`` with probability ``q^D``. Means: ``phi (1 - rho^D)``
    and ``phi rho^D``; variances ``N Var`` of one photon's. Returns (absorbed mean, sd,
    truncated mean, sd)."""
    rho, phi = np.asarray(rho, float), np.asarray(phi, float)
    q = float(np.max(rho))
    each = phi / N
    m = np.arange(1, D + 1)
    p_m = np.where(m < D, q ** (m - 1) * (1 - q), q ** (D - 1))
    S = np.cumsum([each * (1 - rho) * (rho / q) ** b for b in range(D)], axis=0)
    mean_a = (p_m[:, None] * S).sum(0)
    sd_a = np.sqrt(N * ((p_m[:, None] * S * S).sum(0) - mean_a**2))
    pD = q**D
    cut = each * (rho / q) ** D
    return N * mean_a, sd_a, N * pD * cut, cut * math.sqrt(N * pD * (1 - pD))


def photon_bookkeeping(ctx: Context, rho, I) -> tuple[list[Verdict], str]:
    """The photon tracer in the closed sphere, from independent quantities (the absorbed
    power is summed at the hits as incident power times 1 - albedo, not as emitted minus
    what continues: rtref.photon.trace): nothing escapes; emitted = absorbed + escaped +
    truncated within the roulette's noise; the absorbed share after D hits is ``1 -
    rho^D`` and the truncated ``rho^D``, each by a z test against its exact spread."""
    from rtref.device import build
    from rtref.photon.trace import trace_photons

    N, D = (200_000, 6) if ctx.budget.name == "quick" else (2_000_000, 8)
    scene = _loads(_sphere_scene(rho, I, ENERGY_LIGHT, (0, 0, 0)))
    ctx.log("energy: photon bookkeeping")
    _, st = trace_photons(build(scene, 8, 8), N, seed=5, max_depth=D)
    phi = 4 * math.pi * I * np.ones(3)

    def p_of(z) -> float:  # two-sided, Bonferroni over the three channels
        return float(min(1.0, 3 * 2 * (1 - _norm_cdf(float(np.max(np.abs(z)))))))

    z_closure = st.z()
    level = ctx.budget.alpha / 3  # per channel
    mean_a, sd_a, mean_t, sd_t = roulette_sphere_moments(rho, D, N, phi)
    z_abs, z_trunc = (st.absorbed - mean_a) / sd_a, (st.truncated - mean_t) / sd_t
    # Each check's power, as a share of the power it tests: what escapes (any photon
    # fails), the emitted power's tolerance, and the z tests' detectable relative errors.
    checks = [
        ("nothing escapes a closed sphere", bool(np.all(st.escaped == 0)), None,
         {"escaped": st.escaped.tolist()}, {"escaped share": 0.0}),
        ("emitted = 4 pi I", bool(np.allclose(st.emitted, phi, rtol=1e-6)), None,
         {"emitted": st.emitted.tolist()}, {"emitted": 1e-6}),
        ("emitted = absorbed + escaped + truncated (z test on the roulette's residual, "
         "Bonferroni x3)", p_of(z_closure) > ctx.budget.alpha, p_of(z_closure),
         {"z": z_closure.tolist()}, {"emitted": z_power(st.se() / st.emitted, level)}),
        (f"absorbed power after {D} hits = Phi (1 - rho^D) (z test, Bonferroni x3)",
         p_of(z_abs) > ctx.budget.alpha, p_of(z_abs),
         {"absorbed_over_expected": (st.absorbed / mean_a).tolist(),
          "max_abs_z": float(np.max(np.abs(z_abs)))}, {"absorbed": z_power(sd_a / mean_a,
                                                                          level)}),
        (f"truncated power after {D} hits = Phi rho^D (z test, Bonferroni x3)",
         p_of(z_trunc) > ctx.budget.alpha, p_of(z_trunc),
         {"truncated_over_expected": (st.truncated / mean_t).tolist(),
          "max_abs_z": float(np.max(np.abs(z_trunc)))}, {"truncated": z_power(sd_t / mean_t,
                                                                            level)}),
    ]
    verdicts, rows = [], []
    for claim, ok, p, measured, power in checks:
        v = Verdict("energy", "photon bookkeeping", "photon trace", "pass" if ok else "fail",
                    claim, p, ctx.budget.alpha if p is not None else None, measured)
        state_power(v, power)
        verdicts.append(v)
        rows.append(f"<tr><td>{esc(claim)}</td>{status_cell(v)}<td>{fmt(p)}</td>"
                    f"<td>{esc(measured)}</td></tr>")
    html = (f"<h3>Photon power bookkeeping</h3><p>rtref.photon.trace.trace_photons, {N} "
            f"photons, max_depth {D}, in the same sphere.</p><table><tr><th>check</th>"
            "<th>verdict</th><th>p</th><th>measured</th></tr>" + "".join(rows) + "</table>")
    return verdicts, html
