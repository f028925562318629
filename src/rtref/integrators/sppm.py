"""Stochastic progressive photon mapping (Hachisuka & Jensen 2009; pbrt-v4's SPPM).

Consistent: every pass traces one camera path per pixel to its first vertex with a
diffuse lobe (the visible point; delta bounces are followed, at a surface with smooth and
delta lobes one of the two is chosen by weight, and direct light is estimated there by
shadow rays), then shoots ``photons`` photons, and every visible point gathers the
photons within its radius, skipping each photon path's first hit (direct light, already
counted). A vertex whose smooth lobes are all glossy (Phong, Schlick's, the rough
conductor and dielectric) is no visible point: as in pbrt's SPPM, the path estimates its
direct light there and samples on through the lobes (emission it then meets was counted
by that estimate), or ends there where the next vertex could see no light (only a direct
photon would fit), since photons gathered through a narrow lobe would almost all be
rejected (a near-smooth rough glass would stay dark). Except in scenes with delta lights
and delta lobes (:func:`rtref.photon.trace.glossy_through`): there such a vertex is a
visible point like any smooth one, as ``L S+ G E`` is found only by its photons.
Per pixel, with ``M`` photons found and ``gamma = 2/3``::

    N' = N + gamma M,   r' = r sqrt(N' / (N + M)),   tau' = (tau + Phi) r'^2 / r^2

and after ``n`` passes ``L = Ld / n + tau / (n pi r^2)`` (photon powers are already
divided by the photons per pass). The radius shrinks, so bias and variance both go to
zero: the validation suite can compare it with unbiased references. ``max_depth`` counts
the whole path's segments (Mitsuba's count): a visible point reached by ``e`` camera
segments gathers the photons of at most ``max_depth - e`` segments (each photon records
its own), so delta bounces on the camera side shorten the photon side.

The gather is a fixed-radius range query, not a k-nearest one: the photons within ``r``
over ``pi r^2`` is unbiased for uniform density at any count (the k-nearest estimate's
``k / (k - 1)`` does not arise; rtref.photon.estimate).

``paths`` (:class:`rtref.lpe.filter.PathFilter`): the camera path carries the reversed
DFA's state; the visible point keeps its states after ``D`` and ``G``, and a photon
counts (per lobe) where its forward state joins them. ``M`` counts every photon found,
whatever its class, so the radii shrink as in the full render and the per-class images
sum to the full one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtref.core.backend import (
    PCG32,
    Array2f,
    Array3f,
    Bool,
    Color3f,
    Float,
    TensorXf,
    UInt32,
    dr,
)
from rtref.geometry.ray import Ray, spawn_ray
from rtref.integrators.base import Integrator
from rtref.integrators.common import emitted, trace
from rtref.integrators.nee import direct_light
from rtref.lpe import D_, G_, S_
from rtref.lpe.filter import PathFilter
from rtref.materials.bsdf import SurfaceBSDF
from rtref.materials.surface import Material
from rtref.photon.grid import HashGrid
from rtref.photon.trace import DIRECT, NORMAL_COS, glossy_only, glossy_through, trace_photons
from rtref.rendering.driver import CameraSamples, Timing, pass_seed, rehearse, timed
from rtref.rendering.film import FilmResult

GAMMA = 2.0 / 3.0


@dataclass
class VisiblePoint:
    p: Array3f = field(default_factory=Array3f)
    n: Array3f = field(default_factory=Array3f)
    ns: Array3f = field(default_factory=Array3f)
    wo: Array3f = field(default_factory=Array3f)
    beta: Color3f = field(default_factory=Color3f)
    valid: Bool = field(default_factory=Bool)
    q_d: UInt32 = field(default_factory=UInt32)  # eye DFA state after D (rtref.lpe)
    q_g: UInt32 = field(default_factory=UInt32)  # ... after G
    depth: UInt32 = field(default_factory=UInt32)  # camera path segments up to it


@dataclass
class CameraState:
    """The camera path of :func:`camera_pass`, one loop iteration per vertex."""

    o: Array3f = field(default_factory=Array3f)
    d: Array3f = field(default_factory=Array3f)
    beta: Color3f = field(default_factory=Color3f)
    L: Color3f = field(default_factory=Color3f)  # emission and direct light gathered
    vp: VisiblePoint = field(default_factory=VisiblePoint)
    m_vp: Material = field(default_factory=Material)  # the visible point's material
    q: UInt32 = field(default_factory=UInt32)  # reversed DFA state (rtref.lpe.filter)
    depth: UInt32 = field(default_factory=UInt32)  # segments so far
    glossy: Bool = field(default_factory=Bool)  # the last bounce sampled a glossy lobe
    active: Bool = field(default_factory=Bool)


def camera_pass(dev, ray: Ray, rng: PCG32, max_depth: int, pf: PathFilter | None = None):
    """Follow delta and glossy bounces to the visible point (the module docstring; at a
    surface with smooth and delta lobes, one of them by weight); returns the light gathered
    on the way (emission, direct light at the smooth vertices), the visible point and its
    material (None for a scene without smooth lobes). A symbolic loop over the vertices:
    the kernel's code is the same for every ``max_depth`` (unrolled, it was ``max_depth``
    copies of the intersection and direct light, and most of SPPM's compile time)."""
    fx, sh = dev.effects, dev.shading
    bsdf = SurfaceBSDF(fx)
    pf = pf or PathFilter(None)
    emission, direct = pf.needs("L"), pf.needs("DL", "GL")
    width = dr.width(ray.o)
    zero3 = Array3f(dr.zeros(Float, width))
    vp = VisiblePoint(zero3, zero3, zero3, zero3, Color3f(zero3), dr.zeros(Bool, width),
                      dr.zeros(UInt32, width), dr.zeros(UInt32, width),
                      dr.zeros(UInt32, width))
    m_vp = dev.materials.at(dr.zeros(UInt32, width), dr.zeros(Bool, width), fx)
    depth_cap = dr.opaque(UInt32, max_depth)  # opaque: one kernel for every max_depth
    through = glossy_through(fx)

    def body(s: CameraState, rng: PCG32):
        hit, wo, m = trace(dev, s.o, s.d, s.active)
        if emission:
            # after a glossy bounce, the direct light of the vertex before counted it
            s.L = emitted(dev, hit, m, wo, s.beta,
                          s.active & ~s.glossy & pf.eye_accepts(s.q, "L"), s.L)
        m, ns = sh.apply(hit, m, wo, hit.valid)
        here = s.active & hit.valid & (s.depth + 1 < depth_cap)
        c_s = bsdf.smooth_weight(m)
        share = 1.0 - c_s  # the delta lobes' weight
        # ---- The visible point, a glossy bounce or a delta bounce ----
        # A surface with smooth and delta lobes (a mirror over a diffuse base) is one or
        # the other for this path, chosen by weight: its smooth part with probability
        # c_s (weight 1 / c_s), else the delta bounce (weight 1 / share). Taking both
        # would leave what the delta lobe sees without a visible point (a pixel holds
        # one), dropping the diffuse light seen in a mixed mirror.
        mixed = here & (c_s > 0) & (share > 0)
        u_lobe = rng.next_float32()
        vp = s.vp
        smooth = here & (c_s > 0) & ~vp.valid & (~mixed | (u_lobe < c_s))
        w_smooth = dr.select(mixed, dr.rcp(dr.maximum(c_s, 1e-12)), 1.0)
        glossy = Bool(False)
        if bsdf.smooth:
            Ld = direct_light(dev, bsdf, hit, m, ns, wo, rng, smooth,
                              pf.smooth_lobes(s.q, "L"), pruned=not direct)
            s.L += dr.select(smooth, s.beta * w_smooth * Ld, 0.0)
            at = smooth
            if through:
                # Glossy lobes alone (no diffuse one) are sampled on, as pbrt's SPPM
                # does: photons gathered through a narrow lobe would be almost all
                # rejected. At the depth limit none but a direct photon would fit.
                g_only = smooth & glossy_only(bsdf, m)
                glossy = g_only & (s.depth + 2 < depth_cap)
                at = smooth & ~g_only
            s.vp = VisiblePoint(dr.select(at, hit.p, vp.p), dr.select(at, hit.n, vp.n),
                                dr.select(at, ns, vp.ns), dr.select(at, wo, vp.wo),
                                dr.select(at, s.beta * w_smooth, vp.beta),
                                vp.valid | at,
                                dr.select(at, pf.eye_step(s.q, D_), vp.q_d),
                                dr.select(at, pf.eye_step(s.q, G_), vp.q_g),
                                dr.select(at, s.depth + 1, vp.depth))
            s.m_vp = dr.select(at, m, s.m_vp)
        go = here & (share > 0) & ~smooth
        # one number for either range: the smooth lobes' [0, c_s), the delta lobes' rest
        u = rng.next_float32()
        u1 = dr.select(glossy, u * c_s, dr.fma(u, share, c_s))
        bs = bsdf.sample(m, ns, wo, u1, Array2f(rng.next_float32(), rng.next_float32()),
                         go | glossy)
        go &= bs.valid & bs.delta
        glossy &= bs.valid & ~bs.delta
        if sh.need_dp:  # across a bump or normal map's planes: Mitsuba drops the sample
            seen = sh.visible(hit, ns, bs.wo)
            go &= seen
            glossy &= seen
        s.q = dr.select(glossy, pf.eye_step(s.q, G_), pf.eye_step(s.q, S_))
        # A dead state ends the path only once it has its visible point: the radii
        # shrink with the photons found there, whatever the class (see the docstring).
        alive = pf.alive(s.q) | ~s.vp.valid
        go &= alive
        glossy &= alive
        # The delta lobes: weight share from the remapped u1, divided by the choice's
        # probability share; the smooth lobes: f cos / pdf of theirs, c_s bs.weight.
        w = dr.select(glossy, bs.weight * (c_s * w_smooth),
                      bs.weight * dr.select(mixed, 1.0, share))
        s.beta = dr.select(go | glossy, s.beta * w, s.beta)
        nxt = spawn_ray(hit.p, hit.n, bs.wo)
        s.o, s.d = nxt.o, nxt.d
        s.depth += 1
        s.glossy = glossy
        s.active = go | glossy
        return s, rng

    s = CameraState(Array3f(ray.o), Array3f(ray.d), Color3f(dr.full(Float, 1.0, width)),
                    Color3f(dr.zeros(Float, width)), vp, m_vp,
                    dr.zeros(UInt32, width) + pf.eye_start(), dr.zeros(UInt32, width),
                    dr.zeros(Bool, width), dr.full(Bool, True, width))
    s, rng_out = dr.while_loop((s, rng), lambda s, rng: s.active, body,
                               labels=("camera", "rng"), label="rtref.sppm_camera",
                               max_iterations=max(max_depth, 1))
    rng.state, rng.inc = rng_out.state, rng_out.inc
    return s.L, s.vp, (s.m_vp if bsdf.smooth else None)


def render_sppm(dev, opts, progress=None, paths: PathFilter | None = None) -> FilmResult:
    """``opts.spp`` passes of ``opts.photons`` photons; initial radius ``opts.radius``."""
    W, H = dev.camera.width, dev.camera.height
    n_pix = W * H
    bsdf = SurfaceBSDF(dev.effects)
    pf = paths or PathFilter(None)
    # No photon joins the expression: every tau stays 0, the image is Ld / n whatever
    # the radii, so the photon passes are skipped (the image is the same).
    need_photons = pf.joins("caustic") or pf.joins("indirect")
    samples = CameraSamples.of(dev, opts)
    corner = samples.corners()
    timing = Timing()
    with timed(timing):
        image = _passes(dev, opts, samples, corner, bsdf, pf, need_photons, progress)
    timing.samples = n_pix * opts.spp
    # SPPM's estimate is not an average of samples: no variance.
    return FilmResult(image, dr.zeros(TensorXf, (H, W, 3)), opts.spp, timing)


def _passes(dev, opts, samples: CameraSamples, corner: Array2f, bsdf: SurfaceBSDF,
            pf: PathFilter, need_photons: bool, progress) -> TensorXf:
    """The image after ``opts.spp`` passes (the module docstring's update)."""
    W, H = dev.camera.width, dev.camera.height
    n_pix = W * H
    # Evaluated from the start (opaque): as literals, the radius's value would select the
    # first pass's kernels.
    r = dr.opaque(Float, opts.radius, n_pix)
    N = dr.opaque(Float, 0.0, n_pix)
    tau = dr.opaque(Color3f, 0.0, n_pix)
    Ld = dr.opaque(Color3f, 0.0, n_pix)

    def camera(it: int):
        rng = samples.streams(it)
        ray = samples.ray(corner, dr.opaque(UInt32, it), rng)
        return rng, camera_pass(dev, ray, rng, opts.max_depth, pf)

    rehearse(lambda: camera(0))
    for p in samples.passes([1] * opts.spp):
        it = p.index
        # ---- Camera pass: one sample per pixel ----
        _, (L, vp, m) = camera(it)
        Ld += L
        dr.eval(Ld, vp, m, r)
        # ---- Photon pass: every photon hit but the first (direct light) ----
        # At most max_depth - 1 photon segments; a visible point reached by e segments
        # takes those with at most max_depth - e (see rtref.integrators.photon_mapping).
        Phi = dr.zeros(Color3f, n_pix)
        M = dr.zeros(Float, n_pix)
        if need_photons:
            photons, _ = trace_photons(dev, opts.photons, pass_seed(opts.seed + 7919, it),
                                       max(opts.max_depth - 1, 1), pf)
        if need_photons and m is not None:  # the grid pads a pass of (almost) no photons
            keep = photons.kind != UInt32(DIRECT) if len(photons) else None
            grid = HashGrid(photons, float(dr.max(r)[0]), keep)
            max_depth = dr.opaque(UInt32, opts.max_depth)

            def visit(state, j, near, vp=vp, m=m, grid=grid, max_depth=max_depth):
                phi, count = state
                pn = dr.gather(Array3f, grid.photons.normal, j, near)
                wi = dr.gather(Array3f, grid.photons.wi, j, near)
                ok = near & (dr.abs(dr.dot(pn, vp.n)) > NORMAL_COS)
                found = ok  # counts for the radius whatever its length or class
                ok &= dr.gather(UInt32, grid.photons.segments, j, ok) + vp.depth <= max_depth
                power = dr.gather(Color3f, grid.photons.power, j, ok)
                cos_i = dr.maximum(dr.abs(dr.dot(vp.ns, wi)), 1e-8)
                lobes = None
                if pf.on:
                    st = dr.gather(UInt32, grid.photons.state, j, ok)
                    j_d = pf.join(st, vp.q_d, ok)
                    lobes = (j_d, pf.join(st, vp.q_g, ok) if pf.glossy_lobes else j_d)
                f = bsdf.eval(m, vp.ns, vp.wo, wi, ok, lobes) / cos_i
                return (phi + dr.select(ok, f * power, 0.0),
                        count + dr.select(found, 1.0, 0.0))

            Phi, M = grid.gather(vp.p, r, visit, (Phi, M), vp.valid)
        # ---- Progressive update ----
        Phi = Phi * vp.beta
        N_new = N + GAMMA * M
        shrink = dr.select(M > 0, dr.sqrt(N_new / (N + M)), 1.0)
        r_new = r * shrink
        tau = (tau + Phi) * (shrink * shrink)
        N, r = N_new, r_new
        dr.eval(N, r, tau, Ld)
        if progress is not None:
            progress(1)
    inv_n = dr.opaque(Float, 1 / opts.spp)  # opaque: one kernel for every pass count
    mean = Ld * inv_n + tau * inv_n / (dr.pi * r * r)
    image = TensorXf(dr.ravel(samples.to_pixels(mean)), (H, W, 3))
    dr.eval(image)
    return image


class SPPM(Integrator):
    """Stochastic progressive photon mapping (the module docstring): its own pass loop,
    a camera pass and a photon pass each."""

    name = "sppm"
    unbiased = False

    @staticmethod
    def estimates(types) -> list[str]:
        return [f"L{types.any()}E"]

    def render(self, scene, progress=None) -> FilmResult:
        return render_sppm(scene, self.options, progress, self.paths)


