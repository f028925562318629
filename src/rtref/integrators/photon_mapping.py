"""Photon mapping (Jensen 2001; the report's 6.6): the eye pass over two photon maps.

Per pixel the camera path follows delta lobes (mirror, dielectric) and, at the first
vertex with a smooth lobe, adds:

- direct light by next-event estimation (every point light, and one emitter strategy:
  an emitting sphere or cylinder, or the environment), never from a map;
- caustics from the caustic map (photons that came through ``L S+``; glossy-only
  surfaces count as ``S`` there, see below);
- indirect diffuse light from the global map's indirect photons (at least one smooth
  bounce before), or, with ``final_gather`` rays, by sampling the smooth lobes and reading
  the global map (all photons) where each gather ray lands on a smooth surface.

The smooth part of the vertex ends there; its delta part continues (weighted by the delta
lobes' share). Emitted light counts where the camera or a delta bounce sees it. This
splits ``L (S|D)* E`` without double counting: direct (``L D S* E``), caustic
(``L S+ D S* E``) and indirect (``L ... D D S* E``). A gather ray follows delta lobes
too (mirror, dielectric, the delta part of a mixed surface, as the eye path does) and
reads the global map at every smooth vertex it meets, so light that reaches the gather
point through a mirror or glass (``L ... D S+ D S* E``) is not lost.

A vertex whose smooth lobes are all glossy (Phong, Schlick's, the rough conductor and
dielectric; no diffuse lobe) reads no map: its direct light is estimated as above and the
path goes on along one sample of the whole material (as Jensen's eye pass traces glossy
reflections, and pbrt's SPPM), or ends there where the next vertex could see no light
(``max_depth``: only a direct photon would fit). Emission the path meets after a glossy
sample was counted by that direct light estimate. A map read through a narrow lobe would
reject almost every photon (a near-smooth rough glass stays dark). Gather rays go on
through such vertices alike, and photons keep their caustic label through bounces off
them (rtref.photon.trace): light that reaches a diffuse vertex through glass
(``L G+ D``) is read from the caustic map there, since no gather ray reads it at the
glass any more. All this holds except in scenes with delta lights and delta lobes
(:func:`rtref.photon.trace.glossy_through`), whose ``L S+ G E`` only photons on the
glossy surface find: there a glossy vertex is read from the maps like any smooth one.

Path length: ``max_depth`` counts every segment of the whole path, as Mitsuba's does (1:
emitters seen directly, 2: direct light, ...). Each photon records its segments from the
light, and an estimate at an eye vertex reached by ``e`` segments (camera, delta bounces,
a gather ray) accepts it only where ``e + segments <= max_depth``.

Russian roulette (the path tracer's, :func:`rtref.integrators.common.roulette`: from
``RR_DEPTH`` bounces on, survivors reweighted) ends weak eye paths and gather chains
without bias; there is no throughput cutoff.

The estimates are biased (blurred) by the search radius and k where the photon density
is not uniform across the disc (edges, corners; rtref.photon.estimate: for uniform
density they are exact); that bias falls as the photon count grows (at fixed k the disc
shrinks), the noise does not. ``sppm`` is the consistent variant.

Where a gather ray lands on a surface whose smooth part is Lambert's alone (and not
bumped), the map is read through irradiance precomputed at a quarter of its photons
(:mod:`rtref.photon.irradiance`, Christensen's "radiance photons"): one nearest-photon
look-up instead of a k-nearest estimate per gather ray (64 rays: ~12 M look-ups on the
Cornell box at 256x192, 4 spp). Its estimates come from the other three quarters, so
their disc is ``sqrt(4/3)`` times as wide at the same ``k``, and a gather ray reads the
value of the nearest look-up photon, not of where it landed: more blur, falling as
photons grow like the estimate's own (consistent; exact for uniform density). Glossy
surfaces, bump maps and light path expressions keep the full estimate.

``paths`` (:class:`rtref.lpe.filter.PathFilter`): the eye path carries the reversed DFA's
state through its delta chain; emission counts where ``L`` is accepted, direct light per
lobe where ``D L`` / ``G L`` is, and each photon where its forward state joins the eye
state after the gather vertex's type (:func:`rtref.lpe.join_table`). Terms that no state
can accept are not traced.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rtref.core.backend import PCG32, Array2f, Array3f, Bool, Color3f, Float, UInt32, UInt64, dr
from rtref.geometry.ray import Ray, spawn_ray
from rtref.integrators.base import Integrator
from rtref.integrators.common import emitted, roulette, trace
from rtref.integrators.nee import direct_light
from rtref.lpe import D_, G_, S_
from rtref.lpe.filter import PathFilter, end_sample, hash_uniform
from rtref.materials.bsdf import SurfaceBSDF
from rtref.photon.estimate import PhotonMap
from rtref.photon.irradiance import PhotonIrradiance, lambert_only
from rtref.photon.trace import (
    CAUSTIC,
    DIRECT,
    INDIRECT,
    PhotonStats,
    empty_photons,
    glossy_only,
    glossy_through,
    trace_photons,
)
from rtref.rendering.options import Options


class PhotonMaps:
    """The caustic and global maps of one photon pass."""

    def __init__(self, dev, opts: Options, seed: int, paths=None):
        # Photon paths get at most max_depth - 1 segments (an eye path has at least one);
        # each estimate keeps those that fit its eye side's count (module docstring).
        depth = max(opts.max_depth - 1, 1)
        need = paths is None or (paths.joins("caustic") or paths.joins(
            "all" if opts.final_gather else "indirect", int(bool(opts.final_gather))))
        if not need:
            # No photon can join an eye path of the expression: the maps are never read.
            z = np.zeros(3)
            self.stats = PhotonStats(z, z, z, z)
            empty = empty_photons()
            self.caustic = self.global_ = PhotonMap(empty, ())
            self.irradiance = None
            return
        photons, self.stats = trace_photons(dev, opts.photons, seed, depth, paths)
        caustic = photons
        if opts.caustic_photons:
            # Caustics want many photons and sharp estimates (Jensen shoots them apart):
            # their own pass, whose powers are divided by its own count.
            caustic, _ = trace_photons(dev, opts.caustic_photons, seed + 0x5EED, depth,
                                       paths)
        self.caustic = PhotonMap(caustic, (CAUSTIC,))
        # Read directly, the global map must leave out what other terms compute; through
        # final gathering it is read one bounce later and holds every photon.
        kinds = (DIRECT, CAUSTIC, INDIRECT) if opts.final_gather else (INDIRECT,)
        self.global_ = PhotonMap(photons, kinds)
        # Gather rays read precomputed irradiance where that equals the estimate in the
        # limit (rtref.photon.irradiance), not with a light path expression (its classes
        # split the photons per eye state).
        self.irradiance = None
        if opts.final_gather and paths is None and self.global_.size >= 2:
            self.irradiance = PhotonIrradiance(self.global_, opts.k, opts.radius,
                                               opts.photon_filter == "cone", opts.max_depth)


@dataclass
class EyeState:
    o: Array3f = field(default_factory=Array3f)
    d: Array3f = field(default_factory=Array3f)
    beta: Color3f = field(default_factory=Color3f)
    L: Color3f = field(default_factory=Color3f)
    eta: Float = field(default_factory=Float)  # product of relative IORs crossed
    depth: UInt32 = field(default_factory=UInt32)  # delta and glossy bounces so far
    q: UInt32 = field(default_factory=UInt32)  # reversed DFA state (rtref.lpe.filter)
    glossy: Bool = field(default_factory=Bool)  # the last bounce sampled a glossy lobe
    active: Bool = field(default_factory=Bool)


def _classes(pf: PathFilter, q):
    """The eye states after a smooth vertex, for the photon estimates (or None)."""
    return (pf, pf.eye_step(q, D_), pf.eye_step(q, G_)) if pf.on else None


def radiance(scene, maps: PhotonMaps, opts: Options, ray: Ray, rng: PCG32,
             active: Bool, paths: PathFilter | None = None) -> Color3f:
    fx, sh = scene.effects, scene.shading
    bsdf = SurfaceBSDF(fx)
    k, radius, max_depth = opts.k, opts.radius, opts.max_depth
    pf = paths or PathFilter(None)
    emission = pf.needs("L")
    direct = pf.needs("DL", "GL")
    caustics = pf.joins("caustic")
    indirect = pf.joins("all", 1) if opts.final_gather else pf.joins("indirect")

    through = glossy_through(fx)

    def body(s: EyeState, rng: PCG32):
        hit, wo, m = trace(scene, s.o, s.d, s.active)
        if emission:
            # after a glossy bounce, the direct light of the vertex before counted it
            s.L = emitted(scene, hit, m, wo, s.beta,
                          s.active & ~s.glossy & pf.eye_accepts(s.q, "L"), s.L)
        m, ns = sh.apply(hit, m, wo, hit.valid)
        here = hit.valid & (s.depth + 1 < max_depth)
        glossy = None
        # ---- The smooth part ends the path: direct light and the two maps ----
        if bsdf.smooth:
            Ls = direct_light(scene, bsdf, hit, m, ns, wo, rng, here,
                              pf.smooth_lobes(s.q, "L"), pruned=not direct)
            maps_here = here
            if through:
                # Glossy lobes alone (no diffuse one) are sampled on, not read from the
                # maps, where the next vertex could still see light (module docstring).
                g_only = here & glossy_only(bsdf, m)
                maps_here = here & ~g_only
                glossy = g_only & (s.depth + 2 < max_depth)
            classes = _classes(pf, s.q)
            # photon segments that fit: the eye side has s.depth + 1 of them
            room = max_depth - (s.depth + 1)
            if caustics:
                Ls += maps.caustic.radiance(bsdf, m, ns, hit.n, hit.p, wo, k, radius,
                                            maps_here, opts.photon_filter == "cone",
                                            classes, room)
            if opts.final_gather:
                Ls += _gather(scene, maps, opts, bsdf, hit, m, ns, wo, rng, maps_here, pf,
                              s.q, indirect, s.depth + 1)
            elif indirect:
                Ls += maps.global_.radiance(bsdf, m, ns, hit.n, hit.p, wo, k, radius,
                                            maps_here, opts.photon_filter == "cone",
                                            classes, room)
            s.L += dr.select(here, s.beta * Ls, 0.0)
        # ---- The delta part goes on (and a glossy vertex's smooth part) ----
        _delta_step(s, bsdf, pf, hit, m, ns, wo, here, rng, sh, glossy)
        return s, rng

    s = EyeState(ray.o, ray.d, Color3f(1.0), Color3f(0.0), Float(1.0), UInt32(0),
                 pf.eye_start(), Bool(False), Bool(active))
    start = UInt64(rng.state)
    s, rng = dr.while_loop((s, rng), lambda s, rng: s.active, body, labels=("state", "rng"),
                           label="rtref.photon_eye")
    if pf.on:  # the same numbers for the next sample, pruned or not
        end_sample(rng, start)
    return s.L


def _delta_step(s, bsdf, pf: PathFilter, hit, m, ns: Array3f, wo: Array3f, go: Bool,
                rng: PCG32, sh, glossy: Bool | None = None) -> None:
    """Move ``s`` (an :class:`EyeState` or :class:`GatherState`) past ``hit`` along a
    sample of the delta lobes (mirror, dielectric: their share ``1 - c_s`` of the
    material) where ``go``, then Russian roulette: the eye pass and the gather chain end
    their smooth part at a vertex and go on through its delta part alike. Where
    ``glossy`` (an eye vertex whose smooth lobes are glossy alone), the sample is of the
    whole material instead, its smooth part too, and ``s.glossy`` tells which it was."""
    c_s = bsdf.smooth_weight(m)
    whole = Bool(False) if glossy is None else glossy
    go = go & ((c_s < 1.0) | whole)
    share = 1.0 - c_s
    u = rng.next_float32()
    u1 = dr.select(whole, u, dr.fma(u, share, c_s))  # the whole range or the delta lobes'
    bs = bsdf.sample(m, ns, wo, u1, Array2f(rng.next_float32(), rng.next_float32()), go)
    go &= bs.valid & (bs.delta | whole)
    if sh.need_dp:  # across a bump or normal map's planes: Mitsuba drops the sample
        go &= sh.visible(hit, ns, bs.wo)
    if glossy is not None:
        s.glossy = whole & ~bs.delta
    if pf.on:
        s.q = pf.eye_step(s.q, S_) if glossy is None else dr.select(
            s.glossy, pf.eye_step(s.q, G_), pf.eye_step(s.q, S_))
        go &= pf.alive(s.q)
    # the whole material's f cos / pdf, or the delta part's times its share
    s.beta = dr.select(go, s.beta * bs.weight * dr.select(whole, 1.0, share), s.beta)
    s.eta = dr.select(go, s.eta * bs.eta, s.eta)
    nxt = spawn_ray(hit.p, hit.n, bs.wo)
    s.o, s.d = nxt.o, nxt.d
    s.depth += 1
    s.beta, survive = roulette(s.beta, s.eta, s.depth, rng.next_float32())
    s.active = go & survive & (dr.max(s.beta) > 0)


@dataclass
class GatherState:
    """One gather ray's chain of delta bounces, up to and through smooth vertices."""

    o: Array3f = field(default_factory=Array3f)
    d: Array3f = field(default_factory=Array3f)
    beta: Color3f = field(default_factory=Color3f)  # f cos / pdf along the chain
    eta: Float = field(default_factory=Float)  # product of relative IORs crossed
    depth: UInt32 = field(default_factory=UInt32)  # segments of the eye side so far
    q: UInt32 = field(default_factory=UInt32)  # reversed DFA state (rtref.lpe.filter)
    L: Color3f = field(default_factory=Color3f)  # the global map's light gathered
    glossy: Bool = field(default_factory=Bool)  # the last bounce sampled a glossy lobe
    active: Bool = field(default_factory=Bool)


def _gather(scene, maps, opts, bsdf, hit, m, ns, wo, rng, active, pf=None, q=None,
            compiled: bool = True, eye_depth: UInt32 | None = None) -> Color3f:
    """Final gathering: ``final_gather`` rays sampled from the smooth lobes at the vertex
    ``hit`` (reached by ``eye_depth`` segments), each following delta lobes as the eye
    path does and reading the global map (all photons) at every smooth vertex it meets,
    its smooth part there (``L ... D S* [D] E``); ``max_depth`` bounds the whole path
    (module docstring). With an expression the gather ray's vertex type is drawn as in
    the path tracer (rtref.lpe.filter); ``compiled=False``: no photon joins, only the
    random numbers are drawn. The rays are a symbolic loop whose count is opaque, so the
    kernel is the same for every count."""
    pf = pf or PathFilter(None)
    sh = scene.shading
    max_depth = opts.max_depth
    c_s = bsdf.smooth_weight(m)
    eye_depth = UInt32(1) if eye_depth is None else UInt32(eye_depth)
    q0 = q if q is not None else UInt32(0)
    table = None if pf.on else maps.irradiance

    through = glossy_through(scene.effects)

    def chain(g: GatherState, rng: PCG32):
        """One segment of the gather chain: the map at a smooth vertex, then a delta lobe
        (at a vertex whose smooth lobes are glossy alone, a lobe of the whole material
        instead of the map, as in the eye pass)."""
        y, wy, my = trace(scene, g.o, g.d, g.active)
        my, nsy = sh.apply(y, my, wy, y.valid)
        here = g.active & y.valid
        here_map, glossy = here, None
        if through:  # as in the eye pass, and never read: see the module docstring
            g_only = here & glossy_only(bsdf, my)
            here_map = here & ~g_only
            glossy = g_only & (g.depth + 1 < max_depth)
        if compiled:
            room = max_depth - g.depth
            full = here_map
            Ly = Color3f(0.0)
            if table is not None:
                # Lambert's lobe from the table; glossy lobes and bumped surfaces (whose
                # sides follow the shading normal) by the full estimate; a surface with
                # no smooth lobe (a mirror) reflects none of the map.
                smooth = here_map & (bsdf.smooth_weight(my) > 0)
                lambert = smooth & lambert_only(bsdf, my)
                for mat in sh.smooth_bumps:
                    lambert &= y.material != UInt32(mat)
                Ly += table.radiance(my, y.n, y.p, wy, opts.radius, room, lambert)
                full = smooth & ~lambert
            if table is None or bsdf.phong or bsdf.schlick or bsdf.rough or \
                    bsdf.rough_dielectric or bsdf.rough_plastic or sh.smooth_bumps:
                Ly += maps.global_.radiance(bsdf, my, nsy, y.n, y.p, wy, opts.k,
                                            opts.radius, full, opts.photon_filter == "cone",
                                            _classes(pf, g.q), room)
            g.L += dr.select(here_map, g.beta * Ly, 0.0)
        # ---- The delta part goes on, as in the eye pass ----
        _delta_step(g, bsdf, pf, y, my, nsy, wy, here & (g.depth + 1 < max_depth), rng, sh,
                    glossy)
        return g, rng

    def one_ray(i: UInt32, total: Color3f, rng: PCG32):
        u1 = rng.next_float32() * c_s  # inside the smooth lobes' range
        bs = bsdf.sample(m, ns, wo, u1, Array2f(rng.next_float32(), rng.next_float32()),
                         active)
        ok = active & bs.valid & ~bs.delta & (eye_depth + 1 <= max_depth)
        weight = bs.weight
        q1 = q0
        if pf.on:
            glossy, weight = pf.choose_smooth(bsdf, m, ns, wo, bs.wo, bs.weight, bs.pdf,
                                              hash_uniform(rng.state, 0x3C6EF372), ok)
            q1 = pf.eye_step_lobe(q0, Bool(False), glossy)
            ok &= pf.alive(q1)
        if compiled:
            ray = spawn_ray(hit.p, hit.n, bs.wo)
            # weight = f cos / pdf of the mixture; the smooth lobes were chosen with c_s.
            g = GatherState(ray.o, ray.d, weight * c_s, Float(1.0), eye_depth + 1, q1,
                            Color3f(0.0), Bool(False), Bool(ok))
            g, rng = dr.while_loop((g, rng), lambda g, rng: g.active, chain,
                                   labels=("gather", "rng"), label="rtref.photon_gather_chain")
            total += g.L
        return i + 1, total, rng

    count = dr.opaque(UInt32, opts.final_gather)
    width = dr.width(active)
    _, total, rng_out = dr.while_loop(
        (dr.zeros(UInt32, width), Color3f(dr.zeros(Float, width)), rng),
        lambda i, total, rng: i < count, one_ray, labels=("i", "total", "rng"),
        label="rtref.photon_gather")
    rng.state = rng_out.state
    return total / Float(count)


class PhotonMapping(Integrator):
    """Photon mapping (the module docstring): the maps are traced once per render, then
    every camera sample reads them."""

    name = "photon"
    unbiased = False
    auto_reason = ("only photons reach these paths (from point lights through specular "
                   "surfaces)")

    @staticmethod
    def estimates(types) -> list[str]:
        return [f"L{types.any()}E"]

    def prepare(self, scene) -> None:
        self.maps = PhotonMaps(scene, self.options, self.options.seed, self.paths)

    def sample(self, scene, ray, sampler, active):
        return radiance(scene, self.maps, self.options, ray, sampler, active, self.paths)
