"""Report section: calibration of the verdict, its false-positive rate and what it
detects, measured on rtref's renders (:mod:`rtref.validation.rejection`).

At rtref's default budget (:func:`calibration`): the verdict's false-positive rate on
pairs of rtref renders that differ only in the seed, and its power: a 2 % change of one
object's colour and a 1 % change of a light's intensity (256 x 192, 16 spp).

At scale (:func:`false_positives`, :func:`power_curves`): its false-positive rate over
hundreds of seed pairs, and its power beside Mitsuba 3's own render-test rule on the same
renders.

A false-positive rate is known only as well as its binomial interval: 0 rejections in
80 pairs says only "below 4.5 %" (95 %), which cannot tell a test at its nominal 1 %
from one far below it (a conservative test is a weak one). So the verdict's rate is
measured here on cheap renders (64 x 48, 16 spp, rtref's path tracer with its default
stratified antialiasing) over :data:`PAIRS` seed pairs per scene, at alpha 0.01 and
0.1, with Clopper-Pearson intervals, on scenes of three kinds of noise: a diffuse box
under an area light, a glass sphere under one (caustic paths found by chance), and a
box with mirror spheres and a point light.

Power, as a curve: the same scenes with every light (point lights' intensity, emitting
surfaces' radiance) 1, 2 and 5 % brighter, rendered at 128 x 96 and 16 spp against
references at 16 x the spp, each trial with its own seeds; a change of 0 is the false-positive rate
against a reference. Each trial is judged by rtref's test
(:func:`rtref.validation.stats.compare`) and by Mitsuba's rule
(:func:`mitsuba_rule`). That rule treats the reference as exact and takes its
per-sample variance as the test's, so both renders here trace independent rays through
the pixel centre (``aa="none"``): its variance is then the plain sample variance the
rule assumes, as Mitsuba's independent sampler gives. Mitsuba applies the rule to
renders of about 2 x 10^6 samples against references of 32000 spp; at 16 spp the
test's heavy-tailed pixels (paths that found a bright light by chance) exceed its
per-pixel z bound in more than 0.25 % of the pixel channels of some scenes even
against references of 4096 spp, so there it rejects renders of the same scene.
"""

from __future__ import annotations

import copy

import numpy as np
from scipy import stats as sps

from rtref.validation.context import (
    Context,
    SectionResult,
    Verdict,
    esc,
    fmt,
    histogram_svg,
    status_cell,
)
from rtref.validation.rejection import RejectionRate
from rtref.validation.scenes import load_scene
from rtref.validation.stated_power import state_power
from rtref.validation.stats import Estimate, compare, rate_power

__all__ = ["LIGHT_CHANGES", "SCENES", "calibration", "false_positives", "mitsuba_rule",
           "power_curves", "scaled_lights"]


# ---- The report's calibration section ----
def calibration(ctx: Context) -> SectionResult:
    """False-positive rate over seed pairs, and detection of small changes."""
    quick = ctx.budget.name == "quick"
    alpha = ctx.budget.alpha
    pairs = 20 if quick else 40
    # rtref's default budget (Options): 256 x 192, 16 spp, in both suites.
    W, H, spp = 256, 192, 16
    fp_rows, verdicts, summary = [], [], {"false_positive": {}, "detection": {}}
    for name in ("cornell-diffuse", "glass-under-area-light"):
        scene = load_scene(name)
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
        state_power(v, {"false-positive rate": rate_power(pairs, alpha, alpha)})
        verdicts.append(v)
        summary["false_positive"][name] = v.measured
        fp_rows.append(f"<tr><td>{esc(name)}</td>{status_cell(v)}<td>{k} / {pairs}</td>"
                       f"<td>{fmt(v.measured['rate_at_0.05'])}</td>"
                       f"<td>{fmt(v.measured['rate_at_0.1'])}</td>"
                       f"<td>{histogram_svg(ps, bins=10)}</td></tr>")
    det_rows = []
    trials = 3 if quick else 10
    base = load_scene(DETECT_SCENE)
    for label, change in (("2 % colour of the red sphere", _colour_change),
                          ("1 % intensity of the key light", _light_change)):
        mod = change(copy.deepcopy(base))
        hits, ps, shifts, same, power = 0, [], [], [], []
        for i in range(trials):
            ctx.log(f"calibration detection: {label} {i + 1}/{trials}")
            a = _reference(ctx, DETECT_SCENE, base, i, REF_FACTOR * spp, W, H)
            b, _ = ctx.rtref(mod, integrator="path", spp=spp, width=W, height=H,
                             seed=301 + 2 * i, aa="stochastic")
            c = compare(b, a, alpha=alpha, metrics=False)
            hits += c.verdict == "different"
            ps.append(c.p_value)
            power.append(c.power["image"])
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
        # Each trial's comparison states what it finds; the check needs all of them.
        state_power(v, {"image": float(np.median(power))})
        verdicts.append(v)
        summary["detection"][label] = v.measured
        det_rows.append(f"<tr><td>{esc(label)}</td>{status_cell(v)}<td>{hits} / {trials}"
                        f"</td><td>{esc(', '.join(f'{p:.1e}' for p in ps))}</td>"
                        f"<td>{esc(', '.join(f'{x:+.2%}' for x in shifts))}</td>"
                        f"<td>{esc(', '.join(f'{p:.1e}' for p in same))}</td></tr>")
    # The smallest light change the verdict detects in every trial, in a noisy scene
    # (mirror spheres, a recessed ceiling: heavy-tailed path contributions).
    sweep_rows, sweep = [], {}
    noisy = load_scene(NOISY_SCENE)
    stated = []  # each comparison's own power (rtref.validation.stats.compare)
    for scale in (0.01, 0.02, 0.05, 0.1):
        mod = _light_change(copy.deepcopy(noisy), scale)
        found = 0
        for i in range(trials):
            ctx.log(f"calibration detection sweep: light +{scale:.0%} {i + 1}/{trials}")
            b, _ = ctx.rtref(mod, integrator="path", spp=spp, width=W, height=H,
                             seed=501 + 2 * i, aa="stochastic")
            ref = _reference(ctx, NOISY_SCENE, noisy, i, REF_FACTOR * spp, W, H)
            c = compare(b, ref, alpha=alpha, metrics=False)
            found += c.verdict == "different"
            if c.power["image"] is not None:
                stated.append(c.power["image"])
        sweep[str(scale)] = found / trials
        sweep_rows.append(f"<tr><td>+{scale:.0%}</td><td>{found} / {trials}</td></tr>")
    detected = [float(k) for k, r in sweep.items() if r == 1.0]
    summary["detection_sweep"] = {"scene": NOISY_SCENE,"light_scale_detection_rate": sweep,
                                  "smallest_always_detected": min(detected) if detected
                                  else None,
                                  "stated_power_80": {"median": float(np.median(stated)),
                                                      "max": float(np.max(stated))}}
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
        f" The comparisons' stated power (an image-wide error each finds with probability"
        f" at least 80 %): median {np.median(stated):.2%}, at most {np.max(stated):.2%}."
        "</p><table><tr><th>change</th><th>detected</th></tr>" + "".join(sweep_rows)
        + "</table>")
    fp_verdicts, summary["at_scale"], fp_body = false_positives(ctx)
    summary["power_curves"], power_body = power_curves(ctx)
    return SectionResult("calibration", "Calibration of the verdict",
                         body + fp_body + power_body, summary, verdicts + fp_verdicts)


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


# ---- At scale: false positives over many seed pairs, power curves ----
SCENES = ("cornell-diffuse", "glass-under-area-light", "11-cornell-point")
W, H, SPP = 64, 48, 16  # the false-positive pairs
POWER_SIZE = (128, 96)  # the power curves' renders (more pixels: more power)
PAIRS = {"quick": 50, "full": 600}  # seed pairs per scene
TRIALS = {"quick": 10, "full": 40}  # trials per scene and light change
LIGHT_CHANGES = (0.0, 0.01, 0.02, 0.05)
ALPHAS = (0.01, 0.1)
# Mitsuba's rule: the share of pixel channels that must pass, and its variance floor.
MITSUBA_PASS_SHARE = 0.9975
MITSUBA_VARIANCE_FLOOR = 1e-4


def mitsuba_rule(test: Estimate, ref: Estimate, alpha: float = 0.01) -> tuple[bool, float]:
    """Mitsuba 3's render-test rule (``src/render/tests/test_renders.py``): does it
    call ``test`` different from ``ref``?

    Both images and the reference's variance are taken to CIE XYZ first, as Mitsuba
    reads them (its bitmap conversion applies the sRGB matrix to the variance image
    too). Then per pixel and channel a z test of ``test``'s mean against ``ref``'s,
    taken as exact, with the variance of ``test``'s mean from ``ref``'s per-sample
    variance (``n var``, at least 1e-4) over ``test``'s sample count; each at Sidak's
    level for the pixel count; the images agree when at least 99.75 % of the pixel
    channels pass. Returns ``(different, share of pixel channels that passed)``.
    """
    import colour

    to_xyz = colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ.T
    t, r, v = (x @ to_xyz for x in (test.mean, ref.mean, ref.var * ref.n))
    per_sample = np.maximum(v, MITSUBA_VARIANCE_FLOOR)
    z = np.abs(t - r) * np.sqrt(test.n / per_sample)
    p = 2.0 * sps.norm.sf(z)
    pixels = test.mean.shape[0] * test.mean.shape[1]
    level = -np.expm1(np.log1p(-alpha) / pixels)
    share = float(np.count_nonzero(p > level)) / (3 * pixels)
    return share < MITSUBA_PASS_SHARE, share


def scaled_lights(scene, factor: float):
    """A copy of ``scene`` with every point light and emitting surface ``factor`` times
    as bright."""
    scene = copy.deepcopy(scene)
    for light in scene.lights:
        light.intensity *= factor
    for obj in scene.objects:
        surface = getattr(obj, "surface", None)
        if surface is not None and surface.emission is not None:
            surface.emission = tuple(factor * c for c in surface.emission)
    return scene


def _render(ctx: Context, scene, seed: int, spp: int = SPP, aa: str = "stochastic",
            size: tuple[int, int] = (W, H)):
    # Hundreds of cheap seed renders: rendering them again costs less than storing them.
    return ctx.rtref(scene, keep=False, integrator="path", spp=spp, width=size[0],
                     height=size[1], seed=seed, aa=aa)[0]


def false_positives(ctx: Context) -> tuple[list[Verdict], dict, str]:
    """The verdict's rejection rate over seed pairs of the same scene, per scene and
    pooled, at :data:`ALPHAS`. A verdict per alpha fails when so many rejections
    would occur with probability below the suite's alpha at the nominal rate."""
    pairs = PAIRS["quick" if ctx.budget.name == "quick" else "full"]
    ps: dict[str, np.ndarray] = {}
    for s, name in enumerate(SCENES):
        scene, out = load_scene(name), []
        for i in range(pairs):
            if i % 50 == 0:
                ctx.log(f"calibration at scale {name}: seed pairs {i + 1}-{min(i + 50, pairs)}"
                        f" of {pairs}")
            seed = 10_000 * (s + 1) + 2 * i
            out.append(compare(_render(ctx, scene, seed), _render(ctx, scene, seed + 1),
                               alpha=ctx.budget.alpha, metrics=False).p_value)
        ps[name] = np.asarray(out)
    ps["pooled"] = np.concatenate([ps[n] for n in SCENES])
    verdicts, summary, rows = [], {}, []
    for name, p in ps.items():
        rates = {a: RejectionRate(int(np.sum(p <= a)), len(p), a) for a in ALPHAS}
        summary[name] = {str(a): r.to_dict() for a, r in rates.items()}
        cells = []
        for a, r in rates.items():
            p_excess = float(sps.binom.sf(r.rejections - 1, r.trials, a)) if r.rejections else 1.0
            if name == "pooled":
                verdicts.append(Verdict(
                    "calibration", f"pooled ({', '.join(SCENES)})", "path",
                    "pass" if p_excess > ctx.budget.alpha else "fail",
                    f"seed pairs rejected at most at the nominal rate {a}", p_excess,
                    ctx.budget.alpha, summary[name][str(a)]))
                state_power(verdicts[-1], {"false-positive rate": rate_power(
                    r.trials, a, ctx.budget.alpha)})
            cells.append(f"<td>{r.rejections} / {r.trials}</td><td>{r.rate:.2%} "
                         f"[{r.ci[0]:.2%}, {r.ci[1]:.2%}]</td>")
        rows.append(f"<tr><td>{esc(name)}</td>{''.join(cells)}</tr>")
    body = (f"<h3>False positives at scale</h3><p>{pairs} seed pairs per scene, {W} x {H}, "
            f"{SPP} spp, rtref's path tracer (stratified antialiasing); the rate with its "
            "95 % Clopper-Pearson interval. A rate well below alpha is a test weaker than "
            "it needs to be.</p><table><tr><th>scene</th>"
            + "".join(f"<th>rejected at {a}</th><th>rate [95 %]</th>" for a in ALPHAS)
            + "</tr>" + "".join(rows) + "</table><table><tr><th>verdict</th><th>claim</th>"
            "</tr>" + "".join(f"<tr>{status_cell(v)}<td>{esc(v.claim)}</td></tr>"
                              for v in verdicts) + "</table>")
    return verdicts, summary, body


def power_curves(ctx: Context) -> tuple[dict, str]:
    """Detection rates of rtref's test and of Mitsuba's rule against the light change,
    per scene (module docstring)."""
    trials = TRIALS["quick" if ctx.budget.name == "quick" else "full"]
    alpha = ctx.budget.alpha
    summary, rows = {}, []
    for s, name in enumerate(SCENES):
        base = load_scene(name)
        ctx.log(f"calibration power {name}: {trials} references at {REF_FACTOR * SPP} spp")
        refs = [_render(ctx, base, 50_000 * (s + 1) + i, REF_FACTOR * SPP, "none",
                        POWER_SIZE) for i in range(trials)]
        summary[name] = {}
        for c, change in enumerate(LIGHT_CHANGES):
            ctx.log(f"calibration power {name}: light +{change:.0%}, {trials} trials")
            scene = scaled_lights(base, 1.0 + change)
            ours = theirs = 0
            for i, ref in enumerate(refs):
                test = _render(ctx, scene, 50_000 * (s + 1) + 1000 * (c + 1) + i, SPP, "none",
                               POWER_SIZE)
                ours += compare(test, ref, alpha=alpha, metrics=False).verdict == "different"
                theirs += mitsuba_rule(test, ref, alpha)[0]
            summary[name][str(change)] = {"trials": trials, "rtref": ours / trials,
                                          "mitsuba_rule": theirs / trials}
            rows.append(f"<tr><td>{esc(name)}</td><td>+{change:.0%}</td>"
                        f"<td>{fmt(ours / trials)}</td><td>{fmt(theirs / trials)}</td></tr>")
    body = (f"<h3>Power against Mitsuba's rule</h3><p>Every light brighter by the change, "
            f"{POWER_SIZE[0]} x {POWER_SIZE[1]} at {SPP} spp against references at "
            f"{REF_FACTOR * SPP} spp, rays "
            f"through the pixel centre, {trials} trials per row; +0 % is the "
            "false-positive rate against a reference. rtref: the suite's test at alpha "
            f"{alpha}; Mitsuba: its render-test rule (per-pixel z against the reference "
            "taken as exact, Sidak, pass when 99.75 % of the pixel channels pass).</p>"
            "<table><tr><th>scene</th><th>light change</th><th>rtref detects</th>"
            "<th>Mitsuba's rule detects</th></tr>" + "".join(rows) + "</table>")
    return summary, body
