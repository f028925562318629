"""Report sections: rtref against Mitsuba 3 on the project's scenes, and calibration.

Cross-renderer matrix
    Every scene in ``scenes/`` that :func:`rtref.convert.convert` translates exactly
    (``plugins=True``: rtref's Python BSDFs give Mitsuba exact Phong lobes and
    mixtures); the others are listed with the converter's reasons. The reference is
    Mitsuba's ``path`` at a high budget: ``ref_replicas`` independent renders (seeds 0,
    1, ...) of ``ref_spp`` samples, whose mean and sample variance over the replicas
    form the reference :class:`Estimate` (n = replicas). Against it: rtref's ``path``
    (film variance, n = spp), ``photon`` and ``sppm`` (independent renders, biased:
    their bias is measured and stated). Whitted's integrator is compared with rtref's
    path tracer restricted to Whitted's light paths (``subset="whitted"``): Mitsuba
    has no such restriction, and Whitted's integrator leaves out the diffuse
    interreflection Mitsuba's ``path`` computes.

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

from rtref.validation.context import (
    BIAS_LIMIT,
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


def matrix_scenes(quick: bool) -> tuple[list[tuple[str, object]], list[tuple[str, str]]]:
    """``(exact, skipped)``: scenes that convert exactly as (name, scene), and the
    others as (name, reason)."""
    import rtref
    from rtref.convert import convert

    exact, skipped = [], []
    for path in sorted(SCENES.glob("*.xml")):
        name = path.stem
        if quick and name not in QUICK_SCENES:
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


def _has_point_caustics(scene) -> bool:
    """A point light and a specular surface: light paths ``L S+ D`` that no path tracer
    (rtref's or Mitsuba's) finds, and the photon mappers do."""
    from rtref.effects import placed

    free, trees = placed(scene)
    surfaces = [p.surface for p in free] + [leaf.surface for t in trees for leaf in t.leaves]
    return bool(scene.lights) and any(s.reflection > 0 or s.refraction_amount > 0
                                      for s in surfaces)


def cross_renderer(ctx: Context) -> SectionResult:
    from rtref.rendering import resolve_options
    from rtref.validation.metrics import z_map_image

    b = ctx.budget
    exact, skipped = matrix_scenes(b.name == "quick")
    rows, verdicts = [], []
    for name, scene in exact:
        max_depth = resolve_options(scene).max_depth
        ctx.log(f"matrix {name}: Mitsuba reference")
        ref = ctx.mitsuba(scene, name, b.width, b.height, b.ref_spp, b.ref_replicas,
                          max_depth)
        ctx.cache[("matrix-ref", name)] = (scene, ref, max_depth)
        ref_png = ctx.png(f"mx-{name}-mitsuba", ref.mean)
        caustics = _has_point_caustics(scene)
        for integ in ("path", "photon", "sppm", "whitted"):
            ctx.log(f"matrix {name} / {integ}")
            opts = render_options(ctx, integ, {"max_depth": max_depth}, b.width, b.height)
            est, timing = ctx.rtref_estimate(scene, **opts)
            against, against_name, ref_src = ref, "Mitsuba path", ref_png
            if integ == "whitted":
                against, _ = ctx.rtref(scene, **render_options(
                    ctx, "path-whitted", {"max_depth": max_depth}, b.width, b.height, 2))
                against_name = "rtref path, subset whitted"
                ref_src = ctx.png(f"mx-{name}-path-whitted", against.mean)
            cmp = ctx.compare(est, against)
            bias = relative_bias(est.mean, against.mean)
            v = Verdict("matrix", name, integ, status_for(integ, cmp, bias),
                        f"rtref {integ} = {against_name}", cmp.p_value, cmp.alpha, {
                            "relative_bias": bias,
                            "relmse": cmp.metrics.get("relmse"),
                            "smape": cmp.metrics.get("smape"),
                            "flip": cmp.metrics.get("flip"),
                            "max_abs_z": float(np.max(np.abs(cmp.z))),
                            "seconds": timing["wall"]})
            if integ in BIASED and v.status != "pass":
                v.note = f"biased estimator: {bias:+.2%} overall"
            if caustics and integ in BIASED:
                # Mitsuba's path misses these paths: its image is a lower bound, and
                # only a photon mapper darker than it by more than the limit is wrong.
                v.status = "fail" if bias < -BIAS_LIMIT else "skip"
                v.note = (f"{bias:+.2%} overall; the scene has point-light caustics "
                          "(L S+ D): the photon mappers find them, no path tracer does, so "
                          "the reference is a lower bound (one-sided check: fail if darker "
                          f"by more than {BIAS_LIMIT:.0%}); see the mirror-image closed form")
            tag = f"mx-{name}-{integ}"
            images = [(ctx.png(tag, est.mean), "rtref"), (ref_src, against_name),
                      (ctx.png_raw(tag + "-z", z_map_image(cmp.z)), "z")]
            rows.append(verdict_row(v, images, histogram_svg(cmp.pixel_p)))
            verdicts.append(v)
    skip_rows = "".join(f"<tr><td>{esc(n)}</td><td>{esc(why)}</td></tr>" for n, why in skipped)
    body = (
        f"<p>Reference: Mitsuba {_mitsuba_version()} <code>path</code>, "
        f"{b.ref_replicas} independent renders of {b.ref_spp} spp ({b.width} x "
        f"{b.height}, box filter, the scene's max_depth); rtref: {b.spp} spp (photon: "
        f"{b.photons} photons, {b.biased_replicas} seeds; SPPM: {b.sppm_passes} passes, "
        f"{b.biased_replicas} seeds). Whitted's integrator is checked against rtref's "
        f"path tracer on Whitted's light paths.</p>" + TABLE_HEAD + "".join(rows)
        + "</table><h3>Scenes not in the matrix (the conversion is approximate)</h3>"
        + "<table><tr><th>scene</th><th>why</th></tr>" + skip_rows + "</table>")
    return SectionResult("matrix", "Cross-renderer matrix (rtref vs Mitsuba 3)", body,
                         {"scenes": [n for n, _ in exact],
                          "skipped": {n: why for n, why in skipped},
                          "verdicts": [v.to_dict() for v in verdicts]}, verdicts)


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
