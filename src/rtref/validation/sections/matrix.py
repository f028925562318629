"""Report section: rtref against Mitsuba 3 on the project's scenes.

Cross-renderer matrix
    Every scene in ``scenes/`` and ``scenes/meshes/`` that :func:`rtref.convert.convert`
    translates exactly (``plugins=True``: rtref's Python BSDFs give Mitsuba exact Phong
    lobes and mixtures); the others are listed with the converter's reasons. The reference is a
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
    caustics the multi-budget test also judges the caustic's pixels as two groups, one
    weighting them alike and one by the caustic's share of their light (chosen from
    renders of their own, :func:`_caustic_pixels`), and each verdict is judged again with 5 %
    (``CAUSTIC_GAIN``) more light in the caustic region, and with 5 % more caustic light
    there (5 % of the reference's excess over Mitsuba's ``path``, a smaller error where
    the caustic is a small share of the region's light): the report says whether each
    would have failed.
    rtref's ``path`` (film variance, n = spp) is compared with Mitsuba's ``path``: both
    miss the same point-light paths. Whitted's integrator is compared with rtref's
    path tracer restricted to Whitted's light paths (``subset="whitted"``): Mitsuba
    has no such restriction, and Whitted's integrator leaves out the diffuse
    interreflection Mitsuba's ``path`` computes; that reference has
    ``WHITTED_REF_FACTOR`` times the budget's spp. Every rendered comparison gets a
    verdict (pass, biased or fail).
"""

from __future__ import annotations

import warnings

import numpy as np

from rtref.validation import caustic_refs as cr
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
    status_for,
)
from rtref.validation.options import render_options
from rtref.validation.scenes import SCENES, load_scene
from rtref.validation.stated_power import state_power
from rtref.validation.verdict_table import TABLE_HEAD, verdict_row

__all__ = ["cross_renderer", "matrix_reference", "matrix_scenes", "reference_region",
           "scene_verdicts"]

QUICK_SCENES = ("4-diffuse", "cornell-diffuse", "2-mirror", "meshes/cornell-mesh")
CAUSTIC_GAIN = 0.05  # the caustic error each photon/SPPM verdict is shown to catch
# The spp of Whitted's reference (rtref's path tracer on Whitted's paths) over the
# budget's: at the budget's own spp its noise was 3 % of the mean on
# glass-under-area-light, so a 5 % Whitted error would pass.
WHITTED_REF_FACTOR = 16


def matrix_scenes(quick: bool, only=None) -> tuple[list[tuple[str, object]],
                                                   list[tuple[str, str]]]:
    """``(exact, skipped)``: scenes that convert exactly as (name, scene), and the
    others as (name, reason); ``only``: the scene names to consider (default: the
    suite's)."""
    from rtref.convert import convert

    exact, skipped = [], []
    for path in sorted(SCENES.glob("*.xml")) + sorted(SCENES.glob("meshes/*.xml")):
        name = path.relative_to(SCENES).with_suffix("").as_posix()
        if (only is not None and name not in only) or (
                only is None and quick and name not in QUICK_SCENES):
            continue
        scene = load_scene(name)  # remembered: its renders are jobs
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
    b = ctx.budget
    key = ("matrix-ref-info", name)
    if key not in ctx.cache:
        kind, _ = cr.choose_reference(scene, _sees_specular(scene, b, max_depth,
                                                         cr.camera_sees_specular))
        # Where another render is the reference, Mitsuba's path is the reference of
        # rtref's path tracer alone (and marks the caustic region): half the replicas.
        reps = b.ref_replicas if kind == "path" else max(b.ref_replicas // 2, 2)
        path = ctx.mitsuba(scene, name, b.width, b.height, b.ref_spp, reps, max_depth)
        ref, info = cr.full_reference(scene, b.width, b.height, b.ref_spp,
                                   b.caustic_replicas if kind != "path" else reps,
                                   max_depth, b.alpha, path_ref=path,
                                   render=lambda *a: ctx.mitsuba_renders(scene, *a))
        region, weights, info = reference_region(ctx, scene, ref, path, info, max_depth,
                                                 b.width, b.height)
        ctx.timings[f"reference {name}"] = info["seconds"]
        ctx.cache[key] = (ref, path, region, weights, info)
        ctx.cache[("matrix-ref", name)] = (scene, ref, max_depth)
        ctx.cache[("matrix-ref-kind", name)] = info["description"]
    return ctx.cache[key]


def reference_region(ctx: Context, scene, ref, path, info: dict, max_depth: int,
                     width: int, height: int):
    """``(region, weights, info)``: the caustic region and its weights
    (:func:`_caustic_pixels`; None where the reference is Mitsuba's ``path``) and
    ``info`` with the region's and the image's noise added (not finite: None)."""
    region = weights = None
    if info["kind"] != "path":
        region, weights = _caustic_pixels(ctx, scene, path, max_depth, width, height)
    if region is not None:
        info.update(region_pixels=int(region.sum()),
                    region_noise=cr.region_noise(ref, region),
                    path_region_noise=cr.region_noise(path, region),
                    path_region_deficit=-cr.region_bias(path.mean, ref.mean, region))
    info["image_noise"] = float(np.sqrt(np.sum(ref.var)) / np.sum(ref.mean))
    info = {k: (None if isinstance(v, float) and not np.isfinite(v) else v)
            for k, v in info.items()}
    return region, weights, info


SELECTION_SEED = 500_001  # the caustic pixels' renders: seeds no verdict uses


def _caustic_pixels(ctx: Context, scene, path, max_depth: int, width: int, height: int):
    """The caustic region and its weights, from rtref photon renders at seeds of their
    own against Mitsuba's ``path`` (:func:`rtref.validation.caustic_refs.caustic_region`):
    chosen from the reference or the renders judged, the pixels would select their
    noise (a region picked where the reference happens to be bright makes the renders
    look dark). Where a pixel's variance grows as its light, as photon counts' does,
    the matched filter for an error proportional to the region's light (``k`` times
    too bright) weights its pixels alike (the region itself), and that for an error
    proportional to the caustic's light weights each pixel by the caustic's share of
    its light (over 3 x 3 pixels; weights by the caustic's light would rest the group
    on its few brightest pixels). The share is returned as the weights."""
    sel, _ = ctx.rtref_estimate(scene, **render_options(
        ctx, "photon", {"max_depth": max_depth}, width, height, SELECTION_SEED))
    region = cr.caustic_region(sel, path)
    caustic = cr.box3(np.sum(sel.mean - path.mean, axis=-1))
    total = cr.box3(np.sum(sel.mean, axis=-1))
    share = np.clip(caustic / np.where(total > 0, total, 1.0), 0.0, 1.0)
    return region, np.where(region, share, 0.0)


def _sees_specular(scene, b, max_depth, sees) -> bool:
    import mitsuba as mi

    if mi.variant() is None:
        mi.set_variant("llvm_ad_rgb")
    ms = mi.load_dict(cr._converted(scene, b.width, b.height, 1, max_depth))
    return bool(sees(ms, b.width, b.height).any())


def cross_renderer(ctx: Context) -> SectionResult:
    from rtref.rendering.options import resolve_options

    b = ctx.budget
    exact, skipped = matrix_scenes(b.name == "quick", ctx.selection.get("matrix"))
    integrators = ctx.selection.get("matrix_integrators", ("path", "photon", "sppm",
                                                           "whitted"))
    rows, verdicts, refs, biased_rows = [], [], {}, []
    for name, scene in exact:
        max_depth = resolve_options(scene).max_depth
        ctx.log(f"matrix {name}: Mitsuba reference")
        reference = matrix_reference(ctx, name, scene, max_depth)
        info = reference[-1]
        refs[name] = {k: v for k, v in info.items() if k != "renders"}
        r, v, br = scene_verdicts(ctx, "matrix", name, scene, scene, max_depth,
                                  (b.width, b.height), reference, integrators, "mx-")
        rows += r
        verdicts += v
        biased_rows += br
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


def scene_verdicts(ctx: Context, section: str, name: str, scene, ref_scene, max_depth: int,
                   size: tuple[int, int], reference, integrators, tag: str):
    """``(rows, verdicts, biased_rows)``: each of ``integrators`` on ``scene`` against
    ``reference`` (:func:`matrix_reference`'s ``(ref, path, region, weights, info)``),
    as the matrix judges them (module docstring), at ``size`` (width, height);
    ``ref_scene`` is the scene of Whitted's reference (rtref's path tracer on Whitted's
    paths), ``section`` the verdicts' section and ``tag`` their images' prefix."""
    from rtref.validation.metrics import z_map_image

    b = ctx.budget
    width, height = size
    ref, path_ref, region, weights, info = reference
    rows, verdicts, biased_rows = [], [], []
    groups = None if region is None or not region.any() else {
        "region": region.astype(np.float64), **(
            {"caustic": weights} if weights.any() else {})}
    ref_png = ctx.png(f"{tag}{name}-mitsuba", ref.mean)
    ref_name = "Mitsuba path" if info["kind"] == "path" else f"Mitsuba {info['kind']}"
    for integ in integrators:
        ctx.log(f"{section} {name} / {integ}")
        opts = render_options(ctx, integ, {"max_depth": max_depth}, width, height)
        if integ in BIASED:
            est, timing, judged = verdict_and_estimate(ctx, scene, name, integ, ref, opts,
                                                       groups)
        else:
            est, timing = ctx.rtref_estimate(scene, **opts)
        against, against_name, ref_src, kind = ref, ref_name, ref_png, info["kind"]
        if integ == "whitted":
            against, _ = ctx.rtref(ref_scene, **render_options(
                ctx, "path-whitted", {"max_depth": max_depth,
                                      "spp": WHITTED_REF_FACTOR * b.spp},
                width, height, 2))
            against_name, kind = "rtref path, subset whitted", "rtref path-whitted"
            ref_src = ctx.png(f"{tag}{name}-path-whitted", against.mean)
        elif integ == "path" and info["kind"] != "path":
            # rtref's path tracer misses point-light caustics as Mitsuba's does.
            against, against_name, kind = path_ref, "Mitsuba path", "path"
            ref_src = ctx.png(f"{tag}{name}-mitsuba-path", path_ref.mean)
        cmp = ctx.compare(est, against)
        bias = relative_bias(est.mean, against.mean)
        rb = None if region is None else cr.region_bias(est.mean, against.mean, region)
        v = Verdict(section, name, integ, status_for(integ, cmp, bias),
                    f"rtref {integ} = {against_name}", cmp.p_value, cmp.alpha, {
                        "relative_bias": bias,
                        "caustic_region_bias": rb,
                        "reference": kind,
                        "relmse": cmp.metrics.get("relmse"),
                        "smape": cmp.metrics.get("smape"),
                        "flip": cmp.metrics.get("flip"),
                        "max_abs_z": float(np.max(np.abs(cmp.z))),
                        "seconds": timing["wall"]})
        if integ not in BIASED:
            state_power(v, cmp.power)
        else:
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
        img = f"{tag}{name}-{integ}"
        images = [(ctx.png(img, est.mean), "rtref"), (ref_src, against_name),
                  (ctx.png_raw(img + "-z", z_map_image(cmp.z)), "z")]
        rows.append(verdict_row(v, images, histogram_svg(cmp.pixel_p)))
        verdicts.append(v)
    return rows, verdicts, biased_rows


BIASED_TEST = (
    "Each biased estimator is rendered at the report's budget and at 4 and 16 times it "
    "(photons, photon mapping's maximum search distance halved at each step; or SPPM "
    "passes), the same seeds at every budget. Its bias model (photon mapping: c1 N^-1/2 "
    "+ c2 N^-1, the first term from discs at edges; SPPM: c1 P^-1/6 + c2 P^-1/3) "
    "extrapolates them to the infinite budget per tile (8, 16, ... px "
    "and the whole image); fail if that limit differs from the reference (a, Welch t, "
    "Sidak within a tile size, Bonferroni across sizes, alpha per verdict) or if the "
    "bias at the report's budget exceeds what the budgets' difference predicts (b). "
    "'detects' is the smallest relative error, constant over the image or a median "
    "tile, found with probability 0.8 (noncentral t).")


def _mitsuba_version() -> str:
    import mitsuba as mi

    return mi.__version__


# ---- Command line: the section for a few scenes ----
def main(argv=None) -> None:
    """``python -m rtref.validation.sections.matrix [--quick] SCENE ...``: the matrix
    section at the suite's budget, one scene at a time, printing each reference (kind,
    noise, cost) and each row (integrator, reference, relative bias over the image and
    the caustic region, p, status)."""
    import argparse
    import json
    import sys
    import tempfile
    from pathlib import Path

    from rtref.validation.context import FULL, QUICK, Context

    ap = argparse.ArgumentParser(prog="python -m rtref.validation.sections.matrix")
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    out = Path(tempfile.mkdtemp(prefix="caustic-refs-"))
    for name in args.scenes:
        ctx = Context(QUICK if args.quick else FULL, out / name, sys.stderr,
                      {"matrix": [name]})
        res = cross_renderer(ctx)
        print(name, json.dumps(res.summary["references"][name], default=str), flush=True)
        for v in res.verdicts:
            rb = v.measured["caustic_region_bias"]
            print(f"  {v.integrator:8s} {v.measured['reference']:20s} "
                  f"{v.measured['relative_bias']:+.4f} "
                  f"{'n/a' if rb is None else f'{rb:+.4f}'} p={v.p_value:.3g} {v.status}",
                  flush=True)


if __name__ == "__main__":
    main()
