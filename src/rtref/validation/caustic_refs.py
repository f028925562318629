"""References with every light path of a scene, for the cross-renderer matrix.

Mitsuba's ``path`` misses the paths that leave a point light through a specular surface
(``L S+ ...``, caustics: :mod:`rtref.lpe.classes`'s rule for a path tracer), which rtref's
photon mappers compute. Per scene, :func:`choose_reference` picks the cheapest Mitsuba
render that has every path class of the scene:

``path``
    Mitsuba's ``path`` on the converted scene, where it misses no class (no point
    light, or no specular surface).
``ptracer``
    Mitsuba's light tracer: it connects every non-delta vertex of a light path to the
    camera, and the emitters (area lights, the environment) to the camera directly
    (``sample_visible_emitters``, unless ``hide_emitters``), so it has ``L ... [DG] E``
    and ``L E`` -- point-light caustics seen directly -- but nothing seen through a
    specular surface (``... S E``: a delta vertex cannot be connected to a pinhole).
    Chosen where the camera sees no specular surface (:func:`camera_sees_specular`) and
    there is no background: the light tracer emits the environment's light from the
    scene's bounding sphere, ~1e5 wide once planes are converted, so almost none of it
    reaches the frame.
``spheres``
    Every point light replaced by a black sphere of radius ``a`` emitting ``Le = I /
    (pi a^2)`` (:mod:`rtref.validation.sphere_path`), rendered by Mitsuba's path tracer
    at two radii ``a1 = 0.05 d``, ``a2 = 0.1 d`` (``d``: the light's distance to the
    nearest surface). The point-light image is the limit ``a -> 0``; the differences
    (penumbrae, blurred caustics, the sphere's own occlusion) are even in ``a`` to first
    order, so ``R(a) = R0 + c a^2``. Where the two radii agree within the noise
    (:func:`rtref.validation.stats.compare` at the budget's alpha) the smaller one is
    the reference; otherwise the ``a^2`` extrapolation ``R0 = (a2^2 R1 - a1^2 R2) /
    (a2^2 - a1^2)``, replica by replica (so its variance is estimated with it).

The *caustic region* (:func:`caustic_region`) is where a render with every light path
exceeds Mitsuba's ``path`` by more than 3 standard errors and 1 % of its value: the pixels
whose light the point-light reference lacks. The suite selects it from rtref photon
renders at seeds of their own (:mod:`rtref.validation.sections.matrix`), not from the reference
it is then compared with.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from rtref.validation.stats import Estimate, compare

__all__ = ["box3", "camera_sees_specular", "caustic_region", "choose_reference",
           "full_reference", "region_noise"]

RADIUS_FRACTIONS = (0.05, 0.1)  # sphere radii, fractions of the light's clearance


# ---- Which paths each Mitsuba reference has (as DFAs over L D G S E) ----
def _types(eff) -> str:
    return ("D" if eff.diffuse else "") + ("G" if eff.phong or eff.schlick else "") + (
        "S" if eff.specular else "")


def _ptracer_paths(eff):
    from rtref.lpe import compile_lpe
    from rtref.lpe.classes import NEVER

    types = _types(eff)
    smooth = "".join(c for c in types if c in "DG")
    parts = [f"L[{types}]*[{smooth}]E"] if smooth else []
    if eff.emitters or eff.background:
        parts.append("LE")
    return compile_lpe("|".join(f"({p})" for p in parts)).forward if parts else NEVER


def _shortest_missing(scene_dfa, have) -> str | None:
    """The shortest path of ``scene_dfa`` that ``have`` lacks (breadth first over the
    product automaton), or None."""
    from rtref.lpe.grammar import ALPHABET

    start = (scene_dfa.start, have.start)
    seen, frontier = {start: ""}, [start]
    while frontier:
        nxt = []
        for p, q in frontier:
            if p in scene_dfa.accept and q not in have.accept:
                return seen[(p, q)]
            for s, c in enumerate(ALPHABET):
                t = (scene_dfa.trans[p][s], have.trans[q][s])
                if t not in seen:
                    seen[t] = seen[(p, q)] + c
                    nxt.append(t)
        frontier = nxt
    return None


def _seen(dfa, sees_specular: bool):
    """``dfa`` without the paths ending ``S E`` where the camera sees no specular
    surface (a pinhole's first vertex is what its rays hit first)."""
    if sees_specular:
        return dfa
    return _intersection(dfa, _complement(_compile("L.*SE")))


def _compile(text: str):
    from rtref.lpe import compile_lpe

    return compile_lpe(text).forward


def _complement(d):
    from rtref.lpe import DFA

    return DFA(d.trans, d.start, frozenset(set(range(d.size)) - set(d.accept)), -1)


def _intersection(a, b):
    """The product automaton accepting what both accept."""
    from rtref.lpe import DFA

    index, trans, todo = {(a.start, b.start): 0}, [], [(a.start, b.start)]
    while todo:
        p, q = todo.pop(0)
        row = []
        for s in range(len(a.trans[0])):
            t = (a.trans[p][s], b.trans[q][s])
            if t not in index:
                index[t] = len(index)
                todo.append(t)
            row.append(index[t])
        trans.append(tuple(row))
    accept = frozenset(i for (p, q), i in index.items() if p in a.accept and q in b.accept)
    return DFA(tuple(trans), 0, accept, -1)


def _union(a, b):
    return _complement(_intersection(_complement(a), _complement(b)))


def light_classes(eff, sees_specular: bool) -> dict:
    """Per kind of light (``point``; ``soft``: emitting surfaces and the environment),
    ``(scene, path, ptracer)``: the scene's path classes from that light
    (:func:`rtref.lpe.classes.scene_paths` on the scene with only those lights, as the
    camera sees them) and those Mitsuba's ``path`` and ``ptracer`` compute.

    The type alphabet does not tell a point light's ``L`` from an emitter's, hence one
    language per kind. From point lights the scene's classes keep one smooth vertex at
    least: a point light seen directly or through specular surfaces only (``L S* E``)
    is a point on a pinhole's image, which no renderer here records (rtref's
    integrators included) and the sphere reference leaves out
    (:mod:`rtref.validation.sphere_path`).
    """
    from dataclasses import replace

    from rtref.lpe.classes import integrator_paths, scene_paths

    point = replace(eff, emitters=False, background=False)
    soft = replace(eff, point_lights=0)
    smooth_vertex = _compile("L.*[DG].*E")
    pt = _ptracer_paths(eff)
    return {"point": (_seen(_intersection(scene_paths(point), smooth_vertex),
                            sees_specular), integrator_paths("path", point), pt),
            "soft": (_seen(scene_paths(soft), sees_specular),
                     integrator_paths("path", soft), pt)}


def _lacks(classes: dict, which: int) -> str | None:
    """The shortest class (over the kinds of light) that reference ``which`` (1: path,
    2: ptracer) lacks, as ``"L S D E from a point light"``, or None."""
    found = []
    for kind, dfas in classes.items():
        w = _shortest_missing(dfas[0], dfas[which])
        if w is not None:
            found.append((len(w), w, kind))
    if not found:
        return None
    _, w, kind = min(found)
    return f"{' '.join(w)} from {'a point light' if kind == 'point' else 'an emitter'}"


def choose_reference(scene, sees_specular: bool) -> tuple[str, str]:
    """``(kind, why)``: ``path``, ``ptracer`` or ``spheres`` (module docstring), the
    first whose paths include every class the scene has (:func:`light_classes`);
    ``sees_specular``: whether a camera ray's first hit has a delta lobe
    (:func:`camera_sees_specular`)."""
    from rtref.device.effects import analyse

    eff = analyse(scene)
    classes = light_classes(eff, sees_specular)
    lack = _lacks(classes, 1)
    if lack is None:
        return "path", "Mitsuba path has every light path class of the scene"
    why = f"Mitsuba path lacks {lack}"
    lack_pt = _lacks(classes, 2)
    if lack_pt is None and not eff.background:
        return "ptracer", (f"{why}; the camera sees no specular surface, so the light "
                           "tracer (L ... [DG] E, L E) has every class")
    reason = (f"the light tracer lacks {lack_pt}" if lack_pt
              else "the light tracer cannot carry a background's light")
    return "spheres", (f"{why}; {reason}; point lights as emitting spheres, limit "
                       "a -> 0")


# ---- Geometry queries on the converted scene ----
def camera_sees_specular(ms, width: int, height: int, S: int = 4) -> np.ndarray:
    """``(H, W)`` bool: some of an ``S x S`` grid of camera rays in the pixel first hits
    a surface whose BSDF has a delta lobe (mirror, dielectric, or a mixture with one)."""
    import drjit as dr
    import mitsuba as mi

    sub = (np.arange(S) + 0.5) / S
    u = (np.arange(width)[:, None] + sub[None, :]).ravel() / width
    v = (np.arange(height)[:, None] + sub[None, :]).ravel() / height
    U, V = np.meshgrid(u, v)
    sensor = ms.sensors()[0]
    ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(U.ravel(), V.ravel()),
                               mi.Point2f(0.5, 0.5))
    si = ms.ray_intersect(ray)
    delta = si.is_valid() & mi.has_flag(si.bsdf(ray).flags(), mi.BSDFFlags.Delta)
    hit = np.asarray(dr.select(delta, 1, 0), dtype=bool).reshape(height * S, width * S)
    return hit.reshape(height, S, width, S).any(axis=(1, 3))


def light_clearance(ms, position, n: int = 4096) -> float:
    """Distance from ``position`` to the nearest surface, over ``n`` directions of a
    Fibonacci sphere (an upper bound, tight to the angular spacing ~ 3.5 / sqrt(n))."""
    import mitsuba as mi

    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5 ** 0.5) * i
    r = np.sqrt(1 - z * z)
    d = mi.Vector3f(r * np.cos(phi), r * np.sin(phi), z)
    o = mi.Point3f(*[np.full(n, float(c)) for c in position])
    t = np.asarray(ms.ray_intersect(mi.Ray3f(o, d)).t)
    return float(np.min(t))


# ---- The references ----
def _render(ms, spp: int, replicas: int, integrator=None, seed0: int = 0) -> list:
    import mitsuba as mi

    return [np.asarray(mi.render(ms, integrator=integrator, spp=spp, seed=seed0 + s),
                       dtype=np.float64) for s in range(replicas)]


def _converted(scene, width, height, spp, max_depth) -> dict:
    from rtref.convert import convert

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = convert(scene, integrator="path", aa="stochastic", width=width, height=height,
                    spp=spp, max_depth=max_depth, plugins=True)
    return c.to_dict()


def ptracer_reference(scene, width, height, spp, replicas, max_depth,
                      render=None) -> Estimate:
    """Mitsuba's ``ptracer`` on the converted scene (emitters visible, as in ``path``).
    ``render(integrator, options, spp, seeds)``: the renders as jobs
    (:meth:`rtref.validation.context.Context.mitsuba_renders`), None to render here."""
    import mitsuba as mi

    opts = {"width": width, "height": height, "max_depth": max_depth}
    jobs = render("ptracer", opts, spp, range(replicas)) if render else None
    if jobs is not None:
        return Estimate.from_renders(jobs)
    tree = _converted(scene, width, height, spp, max_depth)
    tree["integrator"] = {"type": "ptracer", "max_depth": int(max_depth),
                          "rr_depth": int(tree["integrator"]["rr_depth"]),
                          "hide_emitters": False}
    return Estimate.from_renders(_render(mi.load_dict(tree), spp, replicas))


def sphere_renders(scene, width, height, spp, replicas, max_depth,
                   fractions=RADIUS_FRACTIONS, seed0: int = 0, render=None) -> dict:
    """Replicas of :class:`~rtref.validation.sphere_path.SpherePath` per radius
    fraction: ``{"radii": [[a per light] per fraction], "renders": [[image] per
    fraction], "seconds": [...], "clearance": [d per light]}``; ``render`` as for
    :func:`ptracer_reference` (the job's ``light_spheres`` option is the fraction)."""
    import mitsuba as mi

    from rtref.validation.sphere_path import SpherePath, sphere_emitters, substitute_point_lights

    tree = _converted(scene, width, height, spp, max_depth)
    base = mi.load_dict(tree)
    lights = [v for v in tree.values() if isinstance(v, dict) and v.get("type") == "point"]
    clearance = [light_clearance(base, v["position"]) for v in lights]
    props = mi.Properties()
    props["max_depth"] = int(max_depth)
    props["rr_depth"] = int(tree["integrator"]["rr_depth"])
    out = {"radii": [], "renders": [], "seconds": [], "clearance": clearance}
    for f in fractions:
        radii = [f * d for d in clearance]
        opts = {"width": width, "height": height, "max_depth": max_depth,
                "light_spheres": f}
        t0 = time.perf_counter()
        jobs = render("path", opts, spp, range(seed0, seed0 + replicas)) if render else None
        if jobs is not None:
            out["renders"].append(jobs)
            out["seconds"].append(time.perf_counter() - t0)
            out["radii"].append(radii)
            continue
        sub, keys = substitute_point_lights(tree, radii)
        ms = mi.load_dict(sub)
        integ = SpherePath(props)
        integ.hidden = sphere_emitters(ms, keys)
        t0 = time.perf_counter()
        out["renders"].append(_render(ms, spp, replicas, integ, seed0))
        out["seconds"].append(time.perf_counter() - t0)
        out["radii"].append(radii)
    return out


def sphere_limit(renders: dict, alpha: float) -> tuple[Estimate, dict]:
    """The point-light limit of two radii's renders (module docstring): the smaller
    radius where the two agree at ``alpha``, else the ``a^2`` extrapolation."""
    (r1, r2), (a1, a2) = renders["renders"][:2], renders["radii"][:2]
    e1, e2 = Estimate.from_renders(r1), Estimate.from_renders(r2)
    c = compare(e1, e2, alpha=alpha, metrics=False)
    k = (a1[0] / a2[0]) ** 2  # the same ratio for every light
    info = {"radii": [a1, a2], "radii_p": c.p_value,
            "radii_relative_difference": float(np.sum(e2.mean - e1.mean) / np.sum(e1.mean))}
    if c.verdict == "same":
        info["limit"] = f"smallest radius (radii agree within noise, p = {c.p_value:.2g})"
        return e1, info
    n = min(len(r1), len(r2))
    info["limit"] = f"a^2 extrapolation (radii differ, p = {c.p_value:.1e})"
    limit = [(x - k * y) / (1 - k) for x, y in zip(r1[:n], r2[:n], strict=True)]
    return Estimate.from_renders(limit), info


def caustic_region(full: Estimate, path: Estimate) -> np.ndarray:
    """``(H, W)`` bool: pixels where ``full`` exceeds ``path`` by more than 3 standard
    errors and by more than 1 %, both over the pixel's 3 x 3 neighbourhood and its
    channels (a single pixel of a caustic render is too noisy to select by, and picking
    pixels by their own noise would bias the region's statistics)."""
    d = box3(np.sum(full.mean - path.mean, axis=-1))
    se = np.sqrt(box3(np.sum(full.var + path.var, axis=-1)))
    return (d > 3 * se) & (d > 0.01 * box3(np.sum(full.mean, axis=-1)))


def box3(x: np.ndarray) -> np.ndarray:
    """Sums over each pixel's 3 x 3 neighbourhood (edges: the pixels inside)."""
    p = np.pad(x, 1)
    return sum(p[i:i + x.shape[0], j:j + x.shape[1]] for i in range(3) for j in range(3))


def region_noise(est: Estimate, mask: np.ndarray) -> float:
    """Relative standard error of the sum of ``est`` over ``mask`` (nan if empty)."""
    s = float(np.sum(est.mean[mask]))
    return float(np.sqrt(np.sum(est.var[mask])) / s) if mask.any() and s > 0 else float("nan")


def region_bias(test: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> float:
    """``sum(test - ref) / sum(ref)`` over ``mask`` (nan if empty)."""
    s = float(np.sum(ref[mask]))
    return float(np.sum(test[mask] - ref[mask]) / s) if mask.any() and s > 0 else float("nan")


def full_reference(scene, width, height, spp, replicas, max_depth, alpha,
                   path_ref: Estimate | None = None, render=None) -> tuple[Estimate, dict]:
    """The chosen reference and what it is: ``{"kind", "why", "description",
    "seconds", ...}``; ``path_ref`` (Mitsuba ``path``) is returned as it is where it has
    every path class; ``render``: the renders as jobs (:func:`ptracer_reference`)."""
    import mitsuba as mi

    tree = _converted(scene, width, height, spp, max_depth)
    sees = bool(camera_sees_specular(mi.load_dict(tree), width, height).any())
    kind, why = choose_reference(scene, sees)
    info = {"kind": kind, "why": why, "camera_sees_specular": sees}
    t0 = time.perf_counter()
    if kind == "path":
        est = path_ref
        info["description"] = f"Mitsuba path, {replicas} x {spp} spp"
    elif kind == "ptracer":
        est = ptracer_reference(scene, width, height, spp, replicas, max_depth, render)
        info["description"] = f"Mitsuba ptracer, {replicas} x {spp} spp"
    else:
        rs = sphere_renders(scene, width, height, spp, replicas, max_depth, render=render)
        est, more = sphere_limit(rs, alpha)
        info.update(more, clearance=rs["clearance"], seconds_per_radius=rs["seconds"])
        info["description"] = (f"Mitsuba path, point lights as spheres of radius "
                               f"{_radii(rs['radii'])}, {replicas} x {spp} spp each; "
                               f"{info['limit']}")
    info["seconds"] = time.perf_counter() - t0
    return est, info


def _radii(radii) -> str:
    return " and ".join("/".join(f"{a:.3g}" for a in r) for r in radii)
