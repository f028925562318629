"""Photon tracing (the report's 6.6 and 11.6.11-15, Jensen 2001): photons shot from the
lights, scattered by the surface mixture, stored where a surface has a smooth lobe.

Emission (:mod:`rtref.photon.emission`): the photon count of each light proportional to its
power.

Each photon carries ``power / photons of its light``. At every hit on a surface with a
smooth (diffuse or Phong) lobe the photon is stored with its incident power and the
direction it came from, labelled by its path so far: ``DIRECT`` (no bounce before),
``CAUSTIC`` (``L S+ D``: at least one bounce, each a specular one, or one off a surface
whose smooth lobes are glossy alone where the eye paths sample on through such surfaces,
:func:`glossy_through`: Jensen's caustics through glossy surfaces), ``INDIRECT`` (the
others). Then it scatters by sampling the mixture (so colour
filters its power, the report's bug), and Russian roulette on the ratio of its power
after and before decides whether it goes on (reweighted) or is absorbed.

Power bookkeeping, per RGB channel, from independent quantities: ``escaped`` is the
power of photons leaving the scene, ``truncated`` that of photons alive after
``max_depth`` segments, and ``absorbed`` is summed at every surface hit as the incident
power times ``1 - albedo``, the surface's directional albedo (:func:`albedo`: exact for
the Lambert, mirror and dielectric lobes, an independent one-sample estimate where a
Phong or Schlick lobe is present), never from what the photon carries on. Russian
roulette's kills are thus counted in expectation: a survivor's reweighted power is an
unbiased estimate of ``power * albedo``. So ``emitted = absorbed + escaped + truncated``
holds in expectation only, and ``residual_var`` estimates the variance of the difference:
per photon and hit, ``r = power * albedo - power carried on`` has mean zero given the
path so far (the terms are martingale differences, so uncorrelated), and ``residual_var =
sum r^2``. A wrong power update, roulette weight or albedo shows up as a ``z = (emitted
- absorbed - escaped - truncated) / sqrt(residual_var)`` far from 0 (checked by
``tests/test_photon_bookkeeping.py`` and the validation suite's ``photon_bookkeeping``).
``emitted`` is the power the shot photons carry (summed in double precision): the
lights' power, except that a CSG emitter's rejected candidates emit nothing.

Each stored photon also records ``segments``, the light path's segments up to it (1 for
a photon stored where it first lands): an estimate at an eye vertex reached by ``e``
segments accepts it only where ``e + segments <= max_depth`` (Mitsuba's count of a whole
path's segments), so the eye side's delta bounces shorten the photon side.

The pass is a wavefront: one kernel per bounce over the photons still alive, compacted.

With a light path expression (``paths``, :class:`rtref.lpe.filter.PathFilter`) each
photon carries the forward DFA's state from ``L`` and is stored with the state of its
path *before* the stored vertex (the eye side appends that vertex's type). Photons are
never dropped for their class: the maps keep every photon, so that the k nearest (and
the radius) are those of the full render and per-class estimates sum to the full one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rtref.core.backend import (
    Array2f,
    Array3f,
    Bool,
    Color3f,
    Float,
    Float64,
    UInt32,
    dr,
)
from rtref.core.rng import lane_streams
from rtref.geometry.ray import INF, Ray, spawn_ray
from rtref.materials.bsdf import SurfaceBSDF
from rtref.photon.emission import check_emitters, emit, light_powers

DIRECT, CAUSTIC, INDIRECT = 0, 1, 2
# A photon belongs to a query's surface if their normals are this close (cos).
NORMAL_COS = 0.9


def glossy_through(effects) -> bool:
    """Whether the photon mappers' eye paths and gather rays sample on through a surface
    whose smooth lobes are all glossy (:func:`glossy_only`) instead of reading photons
    there: everywhere but in scenes with delta lights and delta lobes. There, light from
    a point light through a mirror or glass onto such a surface (``L S+ G ... E``) is
    found only by the photons stored on it, which a path that samples on never reads.
    Photon labels follow the same rule (a bounce off a glossy-only surface keeps a photon
    caustic only where the eye samples through such surfaces), so that every path is
    counted once."""
    return not (effects.point_lights and effects.specular)


def glossy_only(bsdf, m) -> Bool:
    """Where ``m`` has smooth lobes and all of them are glossy (no diffuse lobe)."""
    return (bsdf.smooth_weight(m) > 0) & (bsdf.diffuse_weight(m) <= 0)


@dataclass
class Photons:
    """Stored photons (device arrays of equal length)."""

    position: Array3f = field(default_factory=Array3f)
    power: Color3f = field(default_factory=Color3f)  # incident power [W]
    wi: Array3f = field(default_factory=Array3f)  # unit direction toward where it came from
    normal: Array3f = field(default_factory=Array3f)  # geometric normal of the surface
    kind: UInt32 = field(default_factory=UInt32)  # DIRECT, CAUSTIC or INDIRECT
    state: UInt32 = field(default_factory=UInt32)  # forward DFA state (rtref.lpe.filter)
    segments: UInt32 = field(default_factory=UInt32)  # light path segments up to here

    def __len__(self) -> int:
        return dr.width(self.kind) if self.kind is not None else 0

    def select(self, mask: Bool) -> Photons:
        idx = dr.compress(mask)
        return Photons(*(dr.gather(type(v), v, idx) for v in
                         (self.position, self.power, self.wi, self.normal, self.kind,
                          self.state, self.segments)))


@dataclass
class PhotonStats:
    """Power bookkeeping per RGB channel [W], and counts (see the module docstring)."""

    emitted: np.ndarray
    absorbed: np.ndarray  # sum of incident power * (1 - albedo) over all hits
    escaped: np.ndarray
    truncated: np.ndarray  # power alive after max_depth segments
    shot: int = 0  # photons traced (rejected CSG candidates are not)
    stored: int = 0
    residual_var: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [W^2]

    def se(self) -> np.ndarray:
        """Per channel, the standard error of ``emitted - absorbed - escaped -
        truncated``: ``residual_var`` plus float32 rounding (1e-6 of the emitted power)."""
        return np.sqrt(self.residual_var + (1e-6 * self.emitted) ** 2)

    def z(self) -> np.ndarray:
        """Per channel ``(emitted - absorbed - escaped - truncated) / se``."""
        diff = self.emitted - self.absorbed - self.escaped - self.truncated
        return diff / np.maximum(self.se(), 1e-300)


def _sum(c: Color3f, mask=None) -> np.ndarray:
    """Per-channel sum in double precision (over millions of photons float32 sums would
    add rounding comparable to the bookkeeping's noise)."""
    out = []
    for i in range(3):
        v = Float64(c[i])
        if mask is not None:
            v = dr.select(mask, v, 0.0)
        out.append(dr.sum(v, mode="evaluated"))
    dr.eval(out)
    return np.array([float(v[0]) for v in out])


def albedo(bsdf: SurfaceBSDF, m, ns: Array3f, wi: Array3f, state, active: Bool) -> Color3f:
    """Directional albedo of the surface mixture for light arriving from ``wi``: the
    fraction of incident flux it scatters, ``k_d C + k_r + k_t`` (the Lambert lobe's
    albedo is ``C``, the mirror's 1, the dielectric's ``R + T = 1`` in flux). A Phong
    lobe (cut by the horizon), Schlick's BRDF or Mitsuba's lobes (Fresnel-weighted:
    rtref.materials.mitsuba_lobes) have no closed form here: then the whole
    mixture's albedo is estimated by one BSDF sample drawn from numbers hashed off the
    generator's ``state`` (independent of the photon's own scattering, stream unchanged),
    in flux (``eta^2`` undoes the radiance scaling of refraction)."""
    if (bsdf.phong or bsdf.schlick or bsdf.conductor or bsdf.plastic or bsdf.thin
            or bsdf.rough or bsdf.rough_dielectric or bsdf.rough_plastic):
        from rtref.lpe.filter import hash_uniform

        u = [hash_uniform(state, 0x85EBCA6B + i) for i in range(3)]
        bs = bsdf.sample(m, ns, wi, u[0], Array2f(u[1], u[2]), active)
        w = bs.weight * (bs.eta * bs.eta) if bsdf.dielectric or bsdf.rough_dielectric \
            else bs.weight
        return dr.select(active & bs.valid, w, 0.0)
    a = Color3f(0.0)
    if bsdf.diffuse:
        a += m.color * m.kd
    if bsdf.mirror:
        a += m.kr
    if bsdf.dielectric:
        a += m.kt
    return dr.select(active, a, 0.0)


def trace_photons(dev, n_photons: int, seed: int = 0, max_depth: int = 8, paths=None):
    """Shoot ``n_photons`` photons; returns the stored :class:`Photons` and the stats."""
    from rtref.lpe.filter import PathFilter, hash_uniform

    pf = paths or PathFilter(None)
    check_emitters(dev)
    lights = light_powers(dev)
    if not lights:
        return _none()
    weights = np.array([p.mean() for _, _, p in lights])
    counts = np.maximum(1, np.floor(n_photons * weights / weights.sum())).astype(int)
    n = int(counts.sum())
    rng = lane_streams(n, seed * 0x9E3779B97F4A7C15 + 0x51)
    o, d, power, shot = emit(dev, lights, counts, rng, n)
    if dev.emitters.csg_area:
        # Rejected CSG candidates are not traced (a zero-power photon in a map would
        # still count among the k nearest); the rest go on with a fresh stream.
        dr.eval(o, d, power, shot)
        idx = dr.compress(shot)
        o, d = dr.gather(Array3f, o, idx), dr.gather(Array3f, d, idx)
        power, n = dr.gather(Color3f, power, idx), dr.width(idx)
        if n == 0:
            return _none()
        rng = lane_streams(n, seed * 0x9E3779B97F4A7C15 + 0xC56)
    stats = PhotonStats(_sum(power), np.zeros(3), np.zeros(3), np.zeros(3), shot=n)
    fx, sh = dev.effects, dev.shading
    bsdf = SurfaceBSDF(fx)
    through = glossy_through(fx)
    specular_only = Bool(True)
    state = dr.full(UInt32, pf.light_start()[0], n)
    stored = []
    for bounce in range(max_depth):
        hit = dev.geometry.intersect(Ray(o, d, Float(INF)), Bool(True), sh.need_uv,
                                     sh.need_dp)
        m = dev.materials.at(hit.material, hit.valid, fx)
        wi = -d
        m, ns = sh.apply(hit, m, wi, hit.valid)
        # ---- Store where the surface has a smooth lobe ----
        # (a zero-power photon would still count among the k nearest)
        store = hit.valid & (bsdf.smooth_weight(m) > 0) & (dr.max(power) > 0)
        kind = dr.full(UInt32, DIRECT, dr.width(store)) if bounce == 0 else dr.select(
            specular_only, UInt32(CAUSTIC), UInt32(INDIRECT))
        # ---- Scatter, then Russian roulette on the power ratio ----
        bs = bsdf.sample(m, ns, wi, rng.next_float32(),
                         Array2f(rng.next_float32(), rng.next_float32()), hit.valid)
        # Photons carry flux, not radiance: refraction compresses radiance by
        # (eta_i / eta_t)^2 (what bs.weight holds, for camera paths) but not flux, so the
        # adjoint BSDF undoes that factor (Veach 1997, 5.2; Mitsuba's dielectric in
        # TransportMode::Importance). bs.eta is eta_t / eta_i where refracted, else 1.
        weight = bs.weight * (bs.eta * bs.eta) if fx.dielectric or bsdf.rough_dielectric \
            else bs.weight
        if pf.on:
            glossy, weight = pf.choose_smooth(bsdf, m, ns, wi, bs.wo, bs.weight, bs.pdf,
                                              hash_uniform(rng.state, dr.opaque(
                                                  UInt32, 0x6A09E667 + bounce)),
                                              hit.valid & bs.valid & ~bs.delta)
        # Absorbed: incident power times 1 - albedo, apart from what carries on.
        lost = power * (1.0 - albedo(bsdf, m, ns, wi, rng.state, hit.valid))
        kept = power - lost  # the expectation of what carries on
        new = power * weight
        q = dr.minimum(dr.max(new) / dr.maximum(dr.max(power), 1e-30), 1.0)
        alive = hit.valid & bs.valid & (rng.next_float32() < q) & (q > 0)
        new = dr.select(alive, new / q, 0.0)
        specular_only &= (bs.delta | glossy_only(bsdf, m)) if through else bs.delta
        nxt = spawn_ray(hit.p, hit.n, bs.wo)
        # One kernel for the whole bounce: everything below reads these arrays.
        # segments up to this hit, as data (one kernel for every bounce's value)
        segments = dr.zeros(UInt32, dr.width(store)) + dr.opaque(UInt32, bounce + 1)
        here = Photons(hit.p, power, wi, hit.n, kind, state, segments)
        if pf.on:
            state = pf.light_step_lobe(state, bs.delta, glossy)
        residual = dr.select(hit.valid, kept - new, 0.0)
        dr.eval(here, store, hit.valid, new, alive, specular_only, state, nxt.o, nxt.d, rng,
                lost, residual)
        stats.escaped += _sum(power, ~hit.valid)
        stats.absorbed += _sum(lost, hit.valid)
        stats.residual_var += _sum(residual * residual)
        stored.append((here, store))
        idx = dr.compress(alive)
        if dr.width(idx) == 0:
            break
        if dr.width(idx) == 1 and dr.width(alive) > 1:
            # Dr.Jit compiles a width-1 array as a scalar, a new kernel for the same
            # scene: one dead lane (power 0, never stored) keeps the wavefront wider,
            # found on the host (a kernel for it would run only in such renders).
            idx = UInt32(idx[0], int(np.flatnonzero(~alive.numpy())[0]))
        o, d = dr.gather(Array3f, nxt.o, idx), dr.gather(Array3f, nxt.d, idx)
        power = dr.gather(Color3f, new, idx)
        specular_only = dr.gather(Bool, specular_only, idx)
        state = dr.gather(UInt32, state, idx)
        rng = lane_streams(dr.width(idx), seed * 0x2545F4914F6CDD1D + bounce + 1)
    else:
        # What the last bounce carried on, summed where it was computed: the same kernel
        # as the absorbed sum's, whether or not a render's photons outlive max_depth
        # (a sum of the gathered power would compile a kernel only when they do).
        stats.truncated += _sum(new, alive)
    photons = _concat(stored)
    stats.stored = len(photons)
    return photons, stats


def _none():
    """No photons, nothing emitted."""
    z = np.zeros(3)
    return empty_photons(), PhotonStats(z, z, z, z)


def empty_photons() -> Photons:
    """A map's worth of nothing."""
    return Photons(Array3f(), Color3f(), Array3f(), Array3f(), UInt32(), UInt32(), UInt32())


def _concat(parts: list[tuple[Photons, Bool]]) -> Photons:
    """The stored photons of the per-bounce wavefronts ``(photons, store)``: the
    wavefronts scattered into place on the device, then the stored ones selected at once.
    (Selected per bounce, a bounce that stored one photon would scatter it in a kernel
    of width one, compiled as a scalar: a kernel only some renders run. A wavefront is
    never that narrow, see the dead lane above.)"""
    parts = [(p, m) for p, m in parts if len(p) > 0]
    total = sum(len(p) for p, _ in parts)
    out = Photons(dr.zeros(Array3f, total), dr.zeros(Color3f, total),
                  dr.zeros(Array3f, total), dr.zeros(Array3f, total),
                  dr.zeros(UInt32, total), dr.zeros(UInt32, total), dr.zeros(UInt32, total))
    keep = dr.zeros(Bool, total)
    start = 0
    for p, m in parts:
        idx = dr.arange(UInt32, len(p)) + dr.opaque(UInt32, start)  # opaque: no kernel per offset
        for name in ("position", "power", "wi", "normal", "kind", "state", "segments"):
            dr.scatter(getattr(out, name), getattr(p, name), idx)
        dr.scatter(keep, m, idx)
        start += len(p)
    dr.eval(out, keep)
    out = out.select(keep) if total else out
    dr.eval(out)
    return out
