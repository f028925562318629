"""Report sections: rtref against Mitsuba 3 on the project's scenes, and calibration.

Cross-renderer matrix
    Every scene in ``scenes/`` that :func:`rtref.convert.convert` translates exactly
    (``plugins=True``: rtref's Python BSDFs give Mitsuba exact Phong lobes and
    mixtures); the others are listed with the converter's reasons. The reference is a
    Mitsuba render with every light path class of the scene
    (:mod:`rtref.validation.caustic_refs` chooses it): ``path`` where it has them all,
    else the light tracer or the point lights as small emitting spheres (limit
    ``a -> 0``), which have the point-light caustics (``L S+ D ...``) that no path
    tracer finds. Each is ``ref_replicas`` (spheres: ``caustic_replicas`` per radius)
    independent renders of ``ref_spp`` samples, whose mean and sample variance over
    the replicas form the reference :class:`Estimate` (n = replicas). Against it:
    rtref's ``photon`` and ``sppm`` (independent renders, biased: their bias is measured
    and stated, over the image and over the caustic region;
    :func:`rtref.validation.biased.biased_verdict`). On scenes with point-light
    caustics the two-budget test also judges the caustic's pixels as one group,
    weighted by the caustic's share of their light (chosen from renders of their own,
    :func:`_caustic_pixels`), and each verdict is judged again with 5 %
    (``CAUSTIC_GAIN``) more light in the caustic region, and with 5 % more caustic light
    there (5 % of the reference's excess over Mitsuba's ``path``, a smaller error where
    the caustic is a small share of the region's light): the report says whether each
    would have failed.
    rtref's ``path`` (film variance, n = spp) is compared with Mitsuba's ``path``: both
    miss the same point-light paths. Whitted's integrator is compared with rtref's
    path tracer restricted to Whitted's light paths (``subset="whitted"``): Mitsuba
    has no such restriction, and Whitted's integrator leaves out the diffuse
    interreflection Mitsuba's ``path`` computes. Every rendered comparison gets a
    verdict (pass, biased or fail).

Calibration
    The verdict's false-positive rate, measured: pairs of rtref renders that differ
    only in the seed; and its power: a 2 % change of one object's colour and a 1 %
    change of a light's intensity, at rtref's default budget (256 x 192, 16 spp) in the
    full suite.
"""

from __future__ import annotations

import copy
import warnings
from pathlib import Path

import numpy as np

from rtref.validation.biased import TABLE_HEAD as BIASED_HEAD
from rtref.validation.biased import injected_gain, verdict_and_estimate
from rtref.validation.context import (
    BIASED,
    Context,
    SectionResult,
    Verdict,
    esc,
    fmt,
    histogram_svg,
    relative_bias,
    status_cell,
    status_for,
)
from rtref.validation.stats import compare
from rtref.validation.suites import TABLE_HEAD, render_options, verdict_row

__all__ = ["calibration", "cross_renderer", "matrix_scenes"]

SCENES = Path(__file__).resolve().parents[3] / "scenes"
QUICK_SCENES = ("4-diffuse", "cornell-diffuse", "2-mirror")
CAUSTIC_GAIN = 0.05  # the caustic error each photon/SPPM verdict is shown to catch


def matrix_scenes(quick: bool, only=None) -> tuple[list[tuple[str, object]],
                                                   list[tuple[str, str]]]:
    """``(exact, skipped)``: scenes that convert exactly as (name, scene), and the
    others as (name, reason); ``only``: the scene names to consider (default: the
    suite's)."""
    import rtref
    from rtref.convert import convert

    exact, skipped = [], []
    for path in sorted(SCENES.glob("*.xml")):
        name = path.stem
        if (only is not None and name not in only) or (
                only is None and quick and name not in QUICK_SCENES):
            continue
        scene = rtref.load(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c = convert(scene, integrator="path", aa="stochastic", plugins=True)
        if c.exact:
            exact.append((name, scene))
        else:
            skipped.append((name, "; ".join(c.warnings)))
    return exact, skipped


def matrix_reference(ctx: Context, name: str, scene, max_depth: int):
    """The reference with every light path class of the scene
    (:mod:`rtref.validation.caustic_refs`), Mitsuba's ``path`` image, the caustic region
    (None where the reference is ``path``) and what the reference is (a dict: ``kind``,
    ``why``, ``description``, noise and cost). Cached: ``ctx.cache[("matrix-ref",
    name)] = (scene, reference, max_depth)`` (the convergence section reads it) and
    ``ctx.cache[("matrix-ref-kind", name)] = description``."""
    from rtref.validation.caustic_refs import (
        camera_sees_specular,
        choose_reference,
        full_reference,
        region_noise,
    )

    b = ctx.budget
    key = ("matrix-ref-info", name)
    if key not in ctx.cache:
        kind, _ = choose_reference(scene, _sees_specular(scene, b, max_depth,
                                                         camera_sees_specular))
        # Where another render is the reference, Mitsuba's path is the reference of
        # rtref's path tracer alone (and marks the caustic region): half the replicas.
        reps = b.ref_replicas if kind == "path" else max(b.ref_replicas // 2, 2)
        path = ctx.mitsuba(scene, name, b.width, b.height, b.ref_spp, reps, max_depth)
        ref, info = full_reference(scene, b.width, b.height, b.ref_spp,
                                   b.caustic_replicas if kind != "path" else reps,
                                   max_depth, b.alpha, path_ref=path)
        region = weights = None
        if info["kind"] != "path":
            region, weights = _caustic_pixels(ctx, scene, path, max_depth)
        if region is not None:
            info.update(region_pixels=int(region.sum()),
                        region_noise=region_noise(ref, region),
                        path_region_noise=region_noise(path, region),
                        path_region_deficit=-_bias_in(path.mean, ref.mean, region))
        info["image_noise"] = float(np.sqrt(np.sum(ref.var)) / np.sum(ref.mean))
        info = {k: (None if isinstance(v, float) and not np.isfinite(v) else v)
                for k, v in info.items()}
        ctx.timings[f"reference {name}"] = info["seconds"]
        ctx.cache[key] = (ref, path, region, weights, info)
        ctx.cache[("matrix-ref", name)] = (scene, ref, max_depth)
        ctx.cache[("matrix-ref-kind", name)] = info["description"]
    return ctx.cache[key]


SELECTION_SEED = 500_001  # the caustic pixels' renders: seeds no verdict uses


def _caustic_pixels(ctx: Context, scene, path, max_depth: int):
    """The caustic region and its weights, from rtref photon renders at seeds of their
    own against Mitsuba's ``path`` (:func:`rtref.validation.caustic_refs.caustic_region`):
    chosen from the reference or the renders judged, the pixels would select their
    noise (a region picked where the reference happens to be bright makes the renders
    look dark). A pixel's weight is the caustic's share of its light (over 3 x 3
    pixels): the matched filter for a caustic error where a pixel's variance grows as
    its light, as photon counts' does (weights by the caustic's light would rest the
    group on its few brightest pixels)."""
    from rtref.validation.caustic_refs import box3, caustic_region

    b = ctx.budget
    sel, _ = ctx.rtref_estimate(scene, **render_options(
        ctx, "photon", {"max_depth": max_depth}, b.width, b.height, SELECTION_SEED))
    region = caustic_region(sel, path)
    caustic = box3(np.sum(sel.mean - path.mean, axis=-1))
    total = box3(np.sum(sel.mean, axis=-1))
    share = np.clip(caustic / np.where(total > 0, total, 1.0), 0.0, 1.0)
    return region, np.where(region, share, 0.0)


def _sees_specular(scene, b, max_depth, sees) -> bool:
    import mitsuba as mi

    from rtref.validation.caustic_refs import _converted

    if mi.variant() is None:
        mi.set_variant("llvm_ad_rgb")
    ms = mi.load_dict(_converted(scene, b.width, b.height, 1, max_depth))
    return bool(sees(ms, b.width, b.height).any())


def _bias_in(test, ref, region) -> float:
    from rtref.validation.caustic_refs import region_bias

    return region_bias(test, ref, region)


def cross_renderer(ctx: Context) -> SectionResult:
    from rtref.rendering import resolve_options
    from rtref.validation.metrics import z_map_image

    b = ctx.budget
    exact, skipped = matrix_scenes(b.name == "quick", ctx.selection.get("matrix"))
    integrators = ctx.selection.get("matrix_integrators", ("path", "photon", "sppm",
                                                           "whitted"))
    rows, verdicts, refs, biased_rows = [], [], {}, []
    for name, scene in exact:
        max_depth = resolve_options(scene).max_depth
        ctx.log(f"matrix {name}: Mitsuba reference")
        ref, path_ref, region, weights, info = matrix_reference(ctx, name, scene,
                                                                max_depth)
        groups = {"caustic": weights} if weights is not None and weights.any() else None
        refs[name] = {k: v for k, v in info.items() if k != "renders"}
        ref_png = ctx.png(f"mx-{name}-mitsuba", ref.mean)
        ref_name = "Mitsuba path" if info["kind"] == "path" else f"Mitsuba {info['kind']}"
        for integ in integrators:
            ctx.log(f"matrix {name} / {integ}")
            opts = render_options(ctx, integ, {"max_depth": max_depth}, b.width, b.height)
            if integ in BIASED:
                est, timing, judged = verdict_and_estimate(ctx, scene, name, integ, ref, opts,
                                                           groups)
            else:
                est, timing = ctx.rtref_estimate(scene, **opts)
            against, against_name, ref_src, kind = ref, ref_name, ref_png, info["kind"]
            if integ == "whitted":
                against, _ = ctx.rtref(scene, **render_options(
                    ctx, "path-whitted", {"max_depth": max_depth}, b.width, b.height, 2))
                against_name, kind = "rtref path, subset whitted", "rtref path-whitted"
                ref_src = ctx.png(f"mx-{name}-path-whitted", against.mean)
            elif integ == "path" and info["kind"] != "path":
                # rtref's path tracer misses point-light caustics as Mitsuba's does.
                against, against_name, kind = path_ref, "Mitsuba path", "path"
                ref_src = ctx.png(f"mx-{name}-mitsuba-path", path_ref.mean)
            cmp = ctx.compare(est, against)
            bias = relative_bias(est.mean, against.mean)
            rb = None if region is None else _bias_in(est.mean, against.mean, region)
            v = Verdict("matrix", name, integ, status_for(integ, cmp, bias),
                        f"rtref {integ} = {against_name}", cmp.p_value, cmp.alpha, {
                            "relative_bias": bias,
                            "caustic_region_bias": rb,
                            "reference": kind,
                            "relmse": cmp.metrics.get("relmse"),
                            "smape": cmp.metrics.get("smape"),
                            "flip": cmp.metrics.get("flip"),
                            "max_abs_z": float(np.max(np.abs(cmp.z))),
                            "seconds": timing["wall"]})
            if integ in BIASED:
                bv, frag = judged
                v.status, v.p_value, v.note = bv.status, bv.p_value, bv.note
                v.claim = (f"rtref {integ} converges to {against_name} (its error falls as "
                           "the estimator's bias model says)")
                v.measured.update(p_same_as_reference=cmp.p_value, **{
                    k: bv.measured[k] for k in ("budgets", "seeds", "p_consistency",
                                                "p_bound", "bias_at_budget", "bias_bound",
                                                "power_80")})
                if rb is not None and np.isfinite(rb):
                    v.note = (v.note + "; " if v.note else "") + (
                        f"{rb:+.2%} in the caustic region")
                    # What the verdict guards against: the caustic region's light 5 %
                    # too bright, and (stricter) 5 % more caustic light than the
                    # reference's (its excess over Mitsuba path there).
                    for what, gain in (
                            ("region", ref.mean * region[..., None]),
                            ("caustic", (ref.mean - path_ref.mean) * region[..., None])):
                        inj = injected_gain(ctx, name, integ, ref, opts,
                                            CAUSTIC_GAIN * gain, groups)
                        v.measured[f"injected_{what}_gain"] = {"gain": CAUSTIC_GAIN, **inj}
                        v.note += (f"; {CAUSTIC_GAIN:.0%} more light in the caustic region: "
                                   if what == "region" else
                                   f", {CAUSTIC_GAIN:.0%} more caustic light: ") + inj["status"]
                biased_rows.append(frag)
            if against is ref and info["kind"] != "path":
                v.note = (v.note + "; " if v.note else "") + (
                    f"reference: {info['description']} ({info['why']})")
            tag = f"mx-{name}-{integ}"
            images = [(ctx.png(tag, est.mean), "rtref"), (ref_src, against_name),
                      (ctx.png_raw(tag + "-z", z_map_image(cmp.z)), "z")]
            rows.append(verdict_row(v, images, histogram_svg(cmp.pixel_p)))
            verdicts.append(v)
    skip_rows = "".join(f"<tr><td>{esc(n)}</td><td>{esc(why)}</td></tr>" for n, why in skipped)
    ref_rows = "".join(
        f"<tr><td>{esc(n)}</td><td>{esc(i['kind'])}</td><td>{esc(i['description'])}</td>"
        f"<td>{esc(i['why'])}</td><td>{fmt(i.get('region_pixels'))}</td>"
        f"<td>{fmt(i.get('region_noise'))}</td><td>{fmt(i.get('path_region_deficit'))}"
        f"</td><td>{fmt(i['seconds'])}</td></tr>" for n, i in refs.items()
        if i["kind"] != "path")
    body = (
        f"<p>Reference: Mitsuba {_mitsuba_version()} on the converted scene ({b.width} x "
        f"{b.height}, box filter, the scene's max_depth): <code>path</code>, "
        f"{b.ref_replicas} independent renders of {b.ref_spp} spp, where it has every "
        "light path class of the scene; elsewhere (point-light caustics, L S+ D ...) the "
        "light tracer or the point lights as small emitting spheres (limit a -> 0), "
        f"{b.caustic_replicas} renders per radius, listed below; rtref's path tracer is "
        f"compared with Mitsuba's path there (both miss these paths). rtref: {b.spp} spp "
        f"(photon: {b.photons} photons, {b.biased_replicas} seeds; SPPM: {b.sppm_passes} "
        f"passes, {b.biased_replicas} seeds). Whitted's integrator is checked against "
        "rtref's path tracer on Whitted's light paths.</p>" + TABLE_HEAD + "".join(rows)
        + "</table><h3>Photon mapping and SPPM: convergence to the reference</h3><p>"
        + esc(BIASED_TEST) + "</p>" + BIASED_HEAD + "".join(biased_rows)
        + "</table><h3>References with every light path</h3><table><tr><th>scene</th>"
        "<th>kind</th><th>reference</th><th>why</th><th>caustic pixels</th><th>its "
        "relative noise there</th><th>Mitsuba path's deficit there</th><th>seconds</th>"
        "</tr>" + ref_rows + "</table>"
        + "<h3>Scenes not in the matrix (the conversion is approximate)</h3>"
        + "<table><tr><th>scene</th><th>why</th></tr>" + skip_rows + "</table>")
    return SectionResult("matrix", "Cross-renderer matrix (rtref vs Mitsuba 3)", body,
                         {"scenes": [n for n, _ in exact],
                          "skipped": {n: why for n, why in skipped},
                          "references": refs,
                          "verdicts": [v.to_dict() for v in verdicts]}, verdicts)


BIASED_TEST = (
    "Each biased estimator is rendered at the report's budget and at 4 times it (photons, "
    "or SPPM passes), the same seeds at both. Its bias model (photon mapping: ~ 1/N; "
    "SPPM: ~ P^-1/3) extrapolates the two to the infinite budget per tile (8, 16, ... px "
    "and the whole image); fail if that limit differs from the reference (a, Welch t, "
    "Sidak within a tile size, Bonferroni across sizes, alpha per verdict) or if the "
    "bias at the report's budget exceeds what the budgets' difference predicts (b). "
    "'detects' is the smallest relative error, constant over the image or a median "
    "tile, found with probability 0.8 (noncentral t).")


def _mitsuba_version() -> str:
    import mitsuba as mi

    return mi.__version__


# ---- Calibration ----
def _scene(name: str):
    import rtref

    return rtref.load(SCENES / f"{name}.xml")


def calibration(ctx: Context) -> SectionResult:
    """False-positive rate over seed pairs, and detection of small changes."""
    quick = ctx.budget.name == "quick"
    alpha = ctx.budget.alpha
    pairs = 20 if quick else 40
    # rtref's default budget (Options): 256 x 192, 16 spp, in both suites.
    W, H, spp = 256, 192, 16
    fp_rows, verdicts, summary = [], [], {"false_positive": {}, "detection": {}}
    for name in ("cornell-diffuse", "glass-under-area-light"):
        scene = _scene(name)
        ps = []
        for i in range(pairs):
            ctx.log(f"calibration {name}: seed pair {i + 1}/{pairs}")
            a, _ = ctx.rtref(scene, integrator="path", spp=spp, width=W, height=H,
                             seed=100 + 2 * i, aa="stochastic")
            b, _ = ctx.rtref(scene, integrator="path", spp=spp, width=W, height=H,
                             seed=101 + 2 * i, aa="stochastic")
            ps.append(compare(a, b, alpha=alpha, metrics=False).p_value)
        ps = np.asarray(ps)
        rate = float(np.mean(ps <= alpha))
        # Under the null, the count of rejections is Binomial(pairs, <= alpha): the
        # check fails when P(count >= observed) < alpha.
        k = int(np.sum(ps <= alpha))
        from scipy.stats import binom

        p_excess = float(binom.sf(k - 1, pairs, alpha)) if k > 0 else 1.0
        v = Verdict("calibration", name, "path",
                    "pass" if p_excess > alpha else "fail",
                    f"seed pairs rejected at most at the nominal rate {alpha}", p_excess,
                    alpha, {"pairs": pairs, "rejected": k, "rate": rate,
                            "rate_at_0.05": float(np.mean(ps <= 0.05)),
                            "rate_at_0.1": float(np.mean(ps <= 0.1))})
        verdicts.append(v)
        summary["false_positive"][name] = v.measured
        fp_rows.append(f"<tr><td>{esc(name)}</td>{status_cell(v)}<td>{k} / {pairs}</td>"
                       f"<td>{fmt(v.measured['rate_at_0.05'])}</td>"
                       f"<td>{fmt(v.measured['rate_at_0.1'])}</td>"
                       f"<td>{histogram_svg(ps, bins=10)}</td></tr>")
    det_rows = []
    trials = 3 if quick else 10
    base = _scene(DETECT_SCENE)
    for label, change in (("2 % colour of the red sphere", _colour_change),
                          ("1 % intensity of the key light", _light_change)):
        mod = change(copy.deepcopy(base))
        hits, ps, shifts, same = 0, [], [], []
        for i in range(trials):
            ctx.log(f"calibration detection: {label} {i + 1}/{trials}")
            a = _reference(ctx, DETECT_SCENE, base, i, REF_FACTOR * spp, W, H)
            b, _ = ctx.rtref(mod, integrator="path", spp=spp, width=W, height=H,
                             seed=301 + 2 * i, aa="stochastic")
            c = compare(b, a, alpha=alpha, metrics=False)
            hits += c.verdict == "different"
            ps.append(c.p_value)
            shifts.append(float(b.mean.sum() / a.mean.sum() - 1))
            key = ("calibration-same", i)
            if key not in ctx.cache:
                ctx.cache[key] = ctx.rtref(base, integrator="path", spp=spp, width=W,
                                           height=H, seed=302 + 2 * i, aa="stochastic")[0]
            same.append(compare(b, ctx.cache[key], alpha=alpha, metrics=False).p_value)
        v = Verdict("calibration", DETECT_SCENE, "path",
                    "pass" if hits == trials else "fail", f"detects a {label}",
                    float(np.max(ps)), alpha, {"trials": trials, "detected": hits,
                                               "p_values": [float(p) for p in ps],
                                               "image_mean_shift": shifts,
                                               "p_values_same_budget": same})
        verdicts.append(v)
        summary["detection"][label] = v.measured
        det_rows.append(f"<tr><td>{esc(label)}</td>{status_cell(v)}<td>{hits} / {trials}"
                        f"</td><td>{esc(', '.join(f'{p:.1e}' for p in ps))}</td>"
                        f"<td>{esc(', '.join(f'{x:+.2%}' for x in shifts))}</td>"
                        f"<td>{esc(', '.join(f'{p:.1e}' for p in same))}</td></tr>")
    # The smallest light change the verdict detects in every trial, in a noisy scene
    # (mirror spheres, a recessed ceiling: heavy-tailed path contributions).
    sweep_rows, sweep = [], {}
    noisy = _scene(NOISY_SCENE)
    for scale in (0.01, 0.02, 0.05, 0.1):
        mod = _light_change(copy.deepcopy(noisy), scale)
        found = 0
        for i in range(trials):
            ctx.log(f"calibration detection sweep: light +{scale:.0%} {i + 1}/{trials}")
            b, _ = ctx.rtref(mod, integrator="path", spp=spp, width=W, height=H,
                             seed=501 + 2 * i, aa="stochastic")
            ref = _reference(ctx, NOISY_SCENE, noisy, i, REF_FACTOR * spp, W, H)
            found += compare(b, ref, alpha=alpha, metrics=False).verdict == "different"
        sweep[str(scale)] = found / trials
        sweep_rows.append(f"<tr><td>+{scale:.0%}</td><td>{found} / {trials}</td></tr>")
    detected = [float(k) for k, r in sweep.items() if r == 1.0]
    summary["detection_sweep"] = {"scene": NOISY_SCENE,"light_scale_detection_rate": sweep,
                                  "smallest_always_detected": min(detected) if detected
                                  else None}
    body = (
        f"<p>Budget: {W} x {H}, {spp} spp, path tracer (rtref's default). alpha = "
        f"{alpha}.</p><h3>False positives</h3>"
        f"<p>{pairs} pairs of renders differing only in the seed. The check fails when so "
        "many rejections would occur with probability below alpha at the nominal rate "
        "(binomial tail).</p><table><tr><th>scene</th><th>verdict</th><th>rejected at "
        "alpha</th><th>rate at 0.05</th><th>rate at 0.1</th><th>p histogram</th></tr>"
        + "".join(fp_rows) + f"</table><h3>Detection</h3><p>{DETECT_SCENE}: the changed "
        f"scene at the default budget against the original at {REF_FACTOR} x the spp "
        f"(a reference), different seeds, {trials} trials each; the last column compares "
        "with the original at the default budget too (both renders noisy).</p><table>"
        "<tr><th>change</th><th>verdict</th><th>detected</th><th>p-values</th><th>image "
        "mean shift (incl. noise)</th><th>p, both at the default budget</th></tr>"
        + "".join(det_rows) + "</table><h3>Smallest detected change in a noisy scene"
        f"</h3><p>{NOISY_SCENE} (mirror spheres, a point light, a recessed ceiling): the "
        f"light's intensity scaled up, {trials} trials against {REF_FACTOR} x references."
        "</p><table><tr><th>change</th><th>detected</th></tr>" + "".join(sweep_rows)
        + "</table>")
    return SectionResult("calibration", "Calibration of the verdict", body, summary,
                         verdicts)


REF_FACTOR = 16  # the detection reference's spp over the default budget's
DETECT_SCENE = "bench-diffuse"  # diffuse spheres, two point lights
NOISY_SCENE = "11-cornell-point"


def _reference(ctx: Context, name: str, scene, i: int, spp: int, W: int, H: int):
    key = ("calibration-ref", name, i)
    if key not in ctx.cache:
        ctx.cache[key] = ctx.rtref(scene, integrator="path", spp=spp, width=W, height=H,
                                   seed=300 + 2 * i, aa="stochastic")[0]
    return ctx.cache[key]


def _colour_change(scene):
    obj = next(o for o in scene.objects if getattr(o, "name", None) == "red")
    obj.surface.color = tuple(1.02 * c for c in obj.surface.color)
    return scene


def _light_change(scene, scale: float = 0.01):
    scene.lights[0].intensity *= 1 + scale
    return scene
