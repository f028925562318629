"""Report section: Mitsuba 3 scene files, rendered by Mitsuba as written and by rtref.

Imported Mitsuba scenes
    Every ``scenes/mitsuba/*.xml`` that rtref reads (:mod:`rtref.scene.mitsuba_reader`;
    the others, such as a file of materials that another includes, are listed with the
    reader's error). Mitsuba renders the original file (no converter of ours in between:
    :func:`rtref.study.execute.execute`'s Mitsuba file jobs; its film's filter a box,
    :func:`rtref.scene.mitsuba_reader.mitsuba_scene`), with ``path`` at the file's
    own ``max_depth``, ``ref_replicas`` independent renders of ``ref_spp`` samples; rtref
    renders what its reader made of the same file, at the budget's spp. The film is the
    file's, scaled to fit the budget's size with the file's aspect ratio kept
    (:func:`render_size`: a file's field of view may be vertical or along its smaller
    side, which another aspect ratio would change in Mitsuba and not in rtref).

    The verdicts are the cross-renderer matrix's (:func:`rtref.validation.sections.
    matrix.scene_verdicts`): rtref's ``path`` against the file's ``path`` (both miss
    point-light caustics); ``photon`` and ``sppm`` by the multi-budget test against the
    reference with every light path class of the scene, chosen as the matrix chooses it
    (:func:`rtref.validation.caustic_refs.choose_reference`, with whether the camera
    sees a specular surface asked of the file's own scene): the file's ``path`` where
    it has every class; else (point-light caustics) the light tracer or the point lights
    as small emitting spheres, which are rendered from rtref's description converted to
    Mitsuba and so only where that conversion is exact (elsewhere those two verdicts
    are ``skip``, with the converter's reasons); Whitted against rtref's path tracer on
    Whitted's light paths (``subset="whitted"``).
"""

from __future__ import annotations

import math
import time
import warnings

from rtref.validation import caustic_refs as cr
from rtref.validation.biased import TABLE_HEAD as BIASED_HEAD
from rtref.validation.context import Context, SectionResult, Verdict, esc, fmt
from rtref.validation.scenes import SCENES
from rtref.validation.sections.matrix import (
    BIASED_TEST,
    reference_region,
    scene_verdicts,
)
from rtref.validation.sources import remember
from rtref.validation.stats import Estimate
from rtref.validation.verdict_table import TABLE_HEAD

__all__ = ["QUICK", "imported", "imported_reference", "imported_scenes", "render_size"]

MITSUBA_SCENES = SCENES / "mitsuba"
PREFIX = "mitsuba/"  # case names: "mitsuba/cornell" for scenes/mitsuba/cornell.xml
# The quick suite's files: area light and closed boxes, and point-light caustics (the
# sphere reference) under an environment.
QUICK = ("cornell", "spheres")
INTEGRATORS = ("path", "photon", "sppm", "whitted")


def imported_scenes(quick: bool, only=None) -> tuple[list[tuple[str, object]],
                                                     list[tuple[str, str]]]:
    """``(loaded, skipped)``: every ``scenes/mitsuba/*.xml`` as ``(name, scene)`` (name
    ``mitsuba/<stem>``; the scene remembers its file, so that its renders are jobs) or,
    where rtref refuses the file, ``(name, the reader's error)``; ``only``: the file
    stems to consider (default: all, or :data:`QUICK` when ``quick``)."""
    import rtref
    from rtref.scene.errors import SceneError

    loaded, skipped = [], []
    for path in sorted(MITSUBA_SCENES.glob("*.xml")):
        if (only is not None and path.stem not in only) or (
                only is None and quick and path.stem not in QUICK):
            continue
        name = PREFIX + path.stem
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                scene = rtref.load(path)
        except SceneError as e:
            skipped.append((name, str(e)))
            continue
        loaded.append((name, remember(scene, str(path), None)))
    return loaded, skipped


def render_size(width: int, height: int, max_width: int, max_height: int) -> tuple[int, int]:
    """The largest film of the aspect ratio ``width : height`` exactly (a multiple of
    ``(width, height) / gcd``) within ``max_width x max_height``; the file's own size
    where no multiple fits."""
    g = math.gcd(width, height)
    a, b = width // g, height // g
    k = min(max_width // a, max_height // b)
    return (k * a, k * b) if k >= 1 else (width, height)


def _conversion(scene, width: int, height: int, max_depth: int):
    from rtref.convert import convert

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return convert(scene, integrator="path", aa="stochastic", width=width,
                       height=height, max_depth=max_depth, plugins=True)


def imported_reference(ctx: Context, name: str, scene, max_depth: int,
                       size: tuple[int, int]):
    """``(ref, path, region, weights, info)`` as the matrix's reference
    (:func:`rtref.validation.sections.matrix.matrix_reference`) for the file ``scene``
    came from: ``path`` is Mitsuba's ``path`` on the original file; ``ref`` the
    reference with every light path class (``path`` itself where it has them all; None
    where it would need the conversion, which is approximate: ``info["why"]`` says so).
    Cached in ``ctx.cache[("imported-ref", name)]``."""
    key = ("imported-ref", name)
    if key in ctx.cache:
        return ctx.cache[key]
    from rtref.scene.mitsuba_reader import mitsuba_scene

    b = ctx.budget
    width, height = size
    t0 = time.perf_counter()
    ms, _ = mitsuba_scene(scene.source, "path", width, height, max_depth)
    sees = bool(cr.camera_sees_specular(ms, width, height).any())
    kind, why = cr.choose_reference(scene, sees)
    reps = b.ref_replicas if kind == "path" else max(b.ref_replicas // 2, 2)
    opts = {"width": width, "height": height, "max_depth": max_depth}
    renders = ctx.mitsuba_renders(scene, "path", opts, b.ref_spp, range(reps))
    if renders is None:
        raise RuntimeError(f"{scene.source}: Mitsuba's renders of the file are not jobs "
                           "(the scene was changed after loading)")
    path = Estimate.from_renders(renders)
    described = f"Mitsuba path on the file, {reps} x {b.ref_spp} spp"
    info = {"kind": kind, "why": why, "camera_sees_specular": sees,
            "description": described, "path_description": described}
    ref = path
    if kind != "path":
        c = _conversion(scene, width, height, max_depth)
        if c.exact:
            ref, more = cr.full_reference(
                scene, width, height, b.ref_spp, b.caustic_replicas, max_depth, b.alpha,
                path_ref=path, render=lambda *a: ctx.mitsuba_renders(scene, *a))
            info.update(more, path_description=described)
        else:
            ref = None
            info["why"] = (f"{why}; that reference is rendered from rtref's description "
                           "converted to Mitsuba, and the conversion is approximate: "
                           + "; ".join(c.warnings))
    info["seconds"] = time.perf_counter() - t0
    region = weights = None
    if ref is not None:
        region, weights, info = reference_region(ctx, scene, ref, path, info, max_depth,
                                                 width, height)
    ctx.timings[f"reference {name}"] = info["seconds"]
    ctx.cache[key] = (ref, path, region, weights, info)
    return ctx.cache[key]


def imported(ctx: Context, change=None) -> SectionResult:
    """The section (module docstring). ``change(scene) -> scene``: what rtref renders
    instead of the file's scene (a test's injected error; the references stay the
    file's)."""
    from rtref.rendering.options import resolve_options
    from rtref.scene.errors import SceneError

    b = ctx.budget
    loaded, skipped = imported_scenes(b.name == "quick", ctx.selection.get("imported"))
    integrators = ctx.selection.get("imported_integrators", INTEGRATORS)
    rows, verdicts, refs, biased_rows, sizes = [], [], {}, [], {}
    for name, scene in loaded:
        max_depth = resolve_options(scene).max_depth
        r = scene.render
        size = render_size(r.width, r.height, b.width, b.height)
        sizes[name] = size
        ctx.log(f"imported {name}: Mitsuba on the file ({size[0]} x {size[1]})")
        reference = imported_reference(ctx, name, scene, max_depth, size)
        ref, path, _, _, info = reference
        refs[name] = {k: v for k, v in info.items() if k != "renders"}
        test = scene if change is None else change(scene)
        for integ in integrators:
            if integ != "path" and integ != "whitted" and ref is None:
                verdicts.append(Verdict("imported", name, integ, "skip",
                                        f"rtref {integ} = the reference with every light "
                                        "path class", note=f"not rendered: {info['why']}"))
                continue
            # rtref's path tracer is judged against the file's path wherever the
            # reference is another render (both miss point-light caustics).
            against = reference if ref is not None else (path, path, None, None, info)
            try:
                r_, v_, br = scene_verdicts(ctx, "imported", name, test, scene, max_depth,
                                            size, against, [integ], "im-")
            except SceneError as e:  # the integrator refuses the scene, saying why
                verdicts.append(Verdict("imported", name, integ, "skip",
                                        f"rtref {integ} renders the file",
                                        note=f"not rendered: {e}"))
                continue
            rows += r_
            verdicts += v_
            biased_rows += br
    skip_verdicts = [v for v in verdicts if v.status == "skip"]
    skip_rows = "".join(f"<tr><td>{esc(n)}</td><td>{esc(why)}</td></tr>" for n, why in skipped)
    skip_rows += "".join(f"<tr><td>{esc(v.case)} / {esc(v.integrator)}</td>"
                         f"<td>{esc(v.note)}</td></tr>" for v in skip_verdicts)
    ref_rows = "".join(
        f"<tr><td>{esc(n)}</td><td>{sizes[n][0]} x {sizes[n][1]}</td>"
        f"<td>{esc(i['kind'])}</td><td>{esc(i['description'])}</td><td>{esc(i['why'])}"
        f"</td><td>{fmt(i.get('region_pixels'))}</td><td>{fmt(i.get('image_noise'))}</td>"
        f"<td>{fmt(i['seconds'])}</td></tr>" for n, i in refs.items())
    body = (
        f"<p>Every Mitsuba 3 scene file in <code>scenes/mitsuba/</code> that rtref reads. "
        "Reference: Mitsuba's <code>path</code> on the original file (film scaled to the "
        f"budget's size with its aspect ratio kept, the file's max_depth), {b.ref_replicas} "
        f"independent renders of {b.ref_spp} spp; rtref renders what its reader made of "
        f"the same file, {b.spp} spp (photon: {b.photons} photons, {b.biased_replicas} "
        f"seeds; SPPM: {b.sppm_passes} passes, {b.biased_replicas} seeds). Photon mapping "
        "and SPPM are judged against the reference with every light path class of the "
        "scene, chosen as the cross-renderer matrix chooses it (the file's path where it "
        "has them all; with point-light caustics the light tracer or the point lights as "
        "small spheres, rendered from rtref's description converted to Mitsuba, where "
        "that conversion is exact); Whitted's integrator against rtref's path tracer on "
        "Whitted's light paths.</p>" + TABLE_HEAD + "".join(rows)
        + "</table><h3>Photon mapping and SPPM: convergence to the reference</h3><p>"
        + esc(BIASED_TEST) + "</p>" + BIASED_HEAD + "".join(biased_rows)
        + "</table><h3>References</h3><table><tr><th>scene</th><th>size</th><th>kind</th>"
        "<th>reference</th><th>why</th><th>caustic pixels</th><th>relative noise of the "
        "image</th><th>seconds</th></tr>" + ref_rows + "</table>"
        + "<h3>Files and verdicts not rendered</h3><table><tr><th>file</th><th>why</th></tr>"
        + skip_rows + "</table>")
    return SectionResult("imported", "Imported Mitsuba scenes (Mitsuba on the file vs rtref)",
                         body, {"scenes": [n for n, _ in loaded],
                                "sizes": {n: list(s) for n, s in sizes.items()},
                                "skipped": {n: why for n, why in skipped},
                                "references": refs,
                                "verdicts": [v.to_dict() for v in verdicts]}, verdicts)
