"""Where photons start: every light's power, and photons' origins, directions and powers.

Emission, per RGB channel, with the photon count of each light proportional to its power:

- point light: uniform directions, power ``4 pi I`` in all;
- spot light: directions uniform in the cone within its cutoff, each photon's power
  weighted by the falloff (:func:`rtref.device.lights.spot_falloff`), power ``I`` times
  the falloff's solid angle (:func:`rtref.device.lights.spot_solid_angle`); a textured
  spot's photons also carry the image's colour where they leave (Mitsuba's spot
  ``sample_ray``: ``I s(theta) T(uv) / pdf``, the cone in the spot's own frame), and
  its power for sharing out photons is that times the image's mean texel (the share
  sets how many photons it gets, not what they carry);
- directional light (irradiance E): its direction, and an origin on the disc of radius R
  across the scene's bounding sphere facing it, power ``pi R^2 E`` (Mitsuba's and pbrt's
  ``directional``). Beyond that sphere (an infinite floor far away) none arrives;
- emitting sphere or cylinder: a point by area and a cosine-weighted direction about the
  outward normal, power ``pi Le A``;
- emitting CSG sphere or cylinder (a leaf of a CSG solid): a candidate point by area on
  the whole leaf, kept only where it lies on the solid's boundary, probed by a short ray
  toward it from just off the leaf (the scene's first hit must be that leaf, at the
  expected distance); the direction is cosine-weighted about the *solid's* outward
  normal there (the hit's, so that the photon leaves the side the eye pass sees as
  emitting). Every candidate gets ``pi Le A_leaf / N`` and rejected ones are dropped
  (they carry nothing): the expected power is ``pi Le A_boundary`` without knowing the
  boundary's area (the fraction kept is its estimate);
- emitting planes (free or CSG) have infinite area and power: photon tracing refuses
  them (:func:`check_emitters`);
- environment (uniform radiance Le): a direction, and an origin on the disc of radius R
  across the scene's bounding sphere facing it, power ``pi R^2 4 pi Le``. Beyond that
  sphere (an infinite floor far away) no environment photon arrives;
- environment map: the same disc, the direction ``-w`` with ``w`` drawn from the map's
  sampler (:mod:`rtref.device.environment`), each photon ``pi R^2 Le(w) / (pdf(w) N)``
  (Mitsuba's envmap ``sample_ray``), power ``pi R^2 int Le dw`` in expectation; the
  power that shares out the photons among the lights is that integral over the map's
  cells (their corners' mean radiance times their solid angle), which sets how many
  photons the map gets, not what they carry.
"""

from __future__ import annotations

import math

import numpy as np

from rtref.core.backend import PCG32, ULP, Array2f, Array3f, Bool, Color3f, Float, UInt32, dr
from rtref.device.lights import (
    cone_solid_angle,
    spot_falloff,
    spot_solid_angle,
    spot_uv,
    uniform_cone,
)
from rtref.geometry.ray import Ray, spawn_ray
from rtref.geometry.sampling import coordinate_system, from_frame, sample_area, uniform_sphere
from rtref.geometry.sampling import square_to_cosine_hemisphere as cosine_dir
from rtref.scene.errors import SceneError

__all__ = ["PROBE_EPSILON", "EmittingPlaneError", "check_emitters", "emit", "light_powers"]

# How far off a CSG leaf its candidate emission points are probed from, relative to
# 1 + max|p|: 4 x the spawn offset of rtref.geometry.ray, so that a solid thinner than
# that is the only one misjudged. Measured (unit spheres and rotated cylinders at the
# origin, at 100 and at 1e4): every candidate on the boundary is kept already at
# 2^4 ULP with the 50% distance tolerance below, but for 0.03% at 1e4 (float32 points).
PROBE_EPSILON = 2.0**8 * ULP


class EmittingPlaneError(SceneError):
    """A valid scene that photon tracing refuses by design (:func:`check_emitters`)."""


def check_emitters(dev) -> None:
    """Refuse a scene whose emitters photons cannot start from: an emitting plane has
    infinite area, so neither its power nor its share of the photons is defined (and
    without its photons its indirect light would be missing). Raised at the first
    emitting plane's element."""
    if dev.emitters.planes:
        plane = dev.emitters.planes[0]
        name = f" {plane.name!r}" if getattr(plane, "name", "") else ""
        loc = getattr(plane, "location", None)  # none for a scene built in Python
        raise EmittingPlaneError(
            f"plane{name} emits light: photon mapping (photon, sppm) cannot shoot photons "
            "from an infinite plane (its emitted power is infinite), so its indirect light "
            "would be missing; use --integrator path", loc if loc and loc.line else None)


def light_powers(dev) -> list[tuple[str, int, np.ndarray]]:
    """Every light as (kind, index, power RGB [W]); a CSG emitter's is that of its whole
    leaf (an upper bound: only its candidates on the solid's boundary emit)."""
    out = []
    for i, I in enumerate(dev.light_intensities):
        row = dev.lights.row(i)
        if row.kind == "point":
            out.append(("point", i, 4 * math.pi * np.asarray(I, float)))
        elif row.kind == "spot":
            cone = dev.lights.angles[i]
            p = spot_solid_angle(*cone) * np.asarray(I, float)
            if dev.lights.texture_means and dev.lights.texture_means[i] is not None:
                p = p * dev.lights.texture_means[i]
            out.append(("spot", i, p))
        else:
            R = dev.bounds[1]
            out.append(("directional", i, math.pi * R * R * np.asarray(I, float)))
    em = dev.emitters
    out += [("area", e, math.pi * np.asarray(Le, float) * A)
            for e, (A, Le) in enumerate(zip(em.areas, em.radiances, strict=True))]
    out += [("csg", e, math.pi * np.asarray(Le, float) * A)
            for e, (_, _, _, A, Le) in enumerate(em.csg_area)]
    if em.environment and em.envmap is not None:
        R = dev.bounds[1]
        out.append(("env", 0, math.pi * R * R * np.asarray(em.envmap.integral, float)))
    elif em.environment:
        bg = np.asarray([float(dev.background[c][0]) for c in range(3)])
        R = dev.bounds[1]
        out.append(("env", 0, math.pi * R * R * 4 * math.pi * bg))
    return [(k, i, p) for k, i, p in out if p.max() > 0]


def emit(dev, lights, counts, rng: PCG32, n: int):
    """Origins, directions and powers of ``n`` photons, light by light, and which were
    emitted (False: a rejected CSG candidate, power zero)."""
    # Counts, powers and bounds are opaque: they change with the photon count and the
    # scene's values, and as literals each change would compile new kernels.
    first = np.concatenate([[0], np.cumsum(counts)])
    lane = dr.arange(UInt32, n)
    o, d, power = Array3f(0.0), Array3f(0, 0, 1), Color3f(0.0)
    u1 = Array2f(rng.next_float32(), rng.next_float32())
    u2 = Array2f(rng.next_float32(), rng.next_float32())
    on_csg = Bool(False)
    leaf_n, mat = Array3f(0, 0, 1), UInt32(0)
    for (kind, i, phi), a, b in zip(lights, first[:-1], first[1:], strict=True):
        if b == a:
            continue
        mine = (lane >= dr.opaque(UInt32, int(a))) & (lane < dr.opaque(UInt32, int(b)))
        p_each = dr.opaque(Color3f, (phi / (b - a)).tolist())
        if kind == "point":
            pos, _ = dev.lights.at(i)
            oo, dd = Array3f(pos), uniform_sphere(u1)
        elif kind == "spot":
            # Uniform in the cone within the cutoff (Mitsuba's spot sample_ray), each
            # photon weighted by the falloff: phi / N s(theta) Omega_cone / Omega_spot,
            # whose mean is phi / N.
            light = dev.lights.row(i)
            local = uniform_cone(u1, light.cone.cos_cutoff)
            oo, dd = Array3f(light.position), from_frame(light.axis, local)
            tex = light.texture
            if tex is None:
                share = cone_solid_angle(dev.lights.angles[i][0]) / spot_solid_angle(
                    *dev.lights.angles[i])
                p_each = p_each * (spot_falloff(local.z, light.cone)
                                   * dr.opaque(Float, share))
            else:
                # The image is fixed to the spot's frame: I s T(uv) Omega_cone / N.
                dd = tex.x * local.x + tex.y * local.y + light.axis * local.z
                s = spot_falloff(local.z, light.cone)
                omega = dr.opaque(Float, cone_solid_angle(dev.lights.angles[i][0]) / (b - a))
                p_each = light.intensity * tex.image.lookup(
                    spot_uv(tex, local.x, local.y, local.z), s > 0) * (s * omega)
        elif kind == "directional":
            # A disc of the scene's bounding sphere's radius R across the light, before
            # the sphere (Mitsuba's directional sample_ray): power E pi R^2.
            light = dev.lights.row(i)
            centre, R = dev.bounds
            dd = light.axis
            s, t = coordinate_system(dd)
            R = dr.opaque(Float, R)
            r, phi_ = dr.sqrt(u2.x) * R, 2 * dr.pi * u2.y
            oo = dr.opaque(Array3f, centre.tolist()) - dd * R + s * (r * dr.cos(phi_)) + t * (
                r * dr.sin(phi_))
        elif kind == "area":
            k, prim, _ = dev.emitters.area[i]
            oo, n_e = sample_area(dev.geometry.groups[k], prim, u1)
            dd = from_frame(n_e, cosine_dir(u2))
            oo = spawn_ray(oo, n_e, dd).o
        elif kind == "csg":
            k, prim, m, _, _ = dev.emitters.csg_area[i]
            oo, n_e = sample_area(dev.geometry.groups[k], prim, u1)
            dd = Array3f(0, 0, 1)  # chosen below, about the solid's normal
            on_csg |= mine
            leaf_n, mat = dr.select(mine, n_e, leaf_n), dr.select(mine, UInt32(m), mat)
        else:
            centre, R = dev.bounds
            if dev.emitters.envmap is not None:
                # Toward the scene from a direction w of the map: pi R^2 Le / (pdf N).
                w, weight, _, _ = dev.emitters.envmap.sample(u1, mine)
                dd = -w
                p_each = weight * dr.opaque(Float, math.pi * R * R / (b - a))
            else:
                dd = uniform_sphere(u1)
            s, t = coordinate_system(dd)
            R = dr.opaque(Float, R)
            r, phi_ = dr.sqrt(u2.x) * R, 2 * dr.pi * u2.y
            oo = dr.opaque(Array3f, centre.tolist()) - dd * R + s * (r * dr.cos(phi_)) + t * (
                r * dr.sin(phi_))
        o, d = dr.select(mine, oo, o), dr.select(mine, dd, d)
        power = dr.select(mine, p_each, power)
    emitted = Bool(True)
    if dev.emitters.csg_area:
        o, d, emitted = _csg_emission(dev, o, d, leaf_n, mat, on_csg, u2)
        power = dr.select(emitted, power, 0.0)
    return o, d, power, emitted


def _csg_emission(dev, p: Array3f, d: Array3f, leaf_n: Array3f, mat: UInt32, on_csg: Bool,
                  u: Array2f):
    """Keep the CSG candidates ``p`` (lanes ``on_csg``) that lie on their solid's
    boundary: a probe ray from ``p + eps n`` toward ``p`` must first hit the candidate's
    own material (each primitive has its own row) at distance ``eps``. The photon leaves
    about the hit's normal, the solid's outward one; other lanes keep ``p`` and ``d``."""
    eps = PROBE_EPSILON * (1.0 + dr.max(dr.abs(p)))
    hit = dev.geometry.intersect(Ray(dr.fma(leaf_n, eps, p), -leaf_n, 2.0 * eps), on_csg)
    ok = on_csg & hit.valid & (hit.material == mat) & (dr.abs(hit.t - eps) < 0.5 * eps)
    dd = from_frame(hit.n, cosine_dir(u))
    oo = spawn_ray(hit.p, hit.n, dd).o
    return dr.select(on_csg, oo, p), dr.select(on_csg, dd, d), ok | ~on_csg
