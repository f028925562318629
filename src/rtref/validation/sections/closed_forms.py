"""Report section: rtref against closed-form references.

Like every section, it renders with rtref, tests against a reference with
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
    BIASED,
    Context,
    SectionResult,
    Verdict,
    esc,
    histogram_svg,
    relative_bias,
    status_for,
)
from rtref.validation.options import render_options
from rtref.validation.scenes import loads_scene
from rtref.validation.stated_power import state_power
from rtref.validation.stats import Estimate
from rtref.validation.verdict_table import TABLE_HEAD, verdict_row

__all__ = ["closed_forms", "float_exactness"]

QUICK_CASES = ("point-over-plane", "sphere-point-centre", "sphere-point-offcentre",
               "emitting-shell", "furnace-diffuse", "furnace-glass", "mirror-image")


def closed_forms(ctx: Context) -> SectionResult:
    """Every closed-form case (:mod:`rtref.validation.references`) with every
    integrator that computes it, tested against the exact image."""
    b = ctx.budget
    names = ctx.selection.get("closed_forms") or (
        QUICK_CASES if b.name == "quick" else tuple(refs.CASES))
    rows, verdicts = [], []
    for name in names:
        case = refs.CASES[name]
        scene = loads_scene(case.xml)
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
                # The multi-budget verdict (rtref.validation.biased); its renders at the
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
                v.claim = f"{claim} (the limit of {integ}'s bias model over its budgets)"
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
    est, timing = ctx.rtref(loads_scene(case.xml), integrator="whitted", aa="none",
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
