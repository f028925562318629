"""Irradiance precomputed at the photons, for final gathering ("radiance photons":
Christensen 1999, "Faster Photon Map Global Illumination", JGT 4(3); pbrt-v2's
``PhotonIntegrator``; Jensen 2001, 9.3).

A final-gather ray that lands on a surface needs the reflected radiance there; a full
estimate (:class:`rtref.photon.estimate.PhotonMap`) is a k-nearest query and a loop over
``k`` photons for every gather ray. Here the irradiance is estimated once at each of a
quarter of the map's photons, and a gather ray reads the value of the one nearest to
where it lands (one nearest-point query, :func:`rtref.photon.knn.nearest`).

Build
    The map's photons are split by a hash of their index, independent of where they
    lie: a quarter (``LOOKUP_SHARE``) are *look-up* photons, the rest *estimate* photons.
    At each look-up photon ``i`` (position ``x_i``, geometric normal ``n_i``), from the
    estimate photons alone, their powers divided by ``1 - LOOKUP_SHARE`` (the share they
    hold of the map's), with the estimate's disc and normal test
    (:mod:`rtref.photon.estimate`: the ``k`` nearest within ``R``; the ``k``-th one sets
    ``r`` and is not summed, or the disc of ``R`` where fewer were found; box or cone
    filter)::

        E_i[side][s] = sum over the estimate photons p in the disc, |n_p . n_i| >
                       NORMAL_COS, wi_p on ``side`` of n_i, segments_p <= s, of
                       w_p Phi_p / ((1 - LOOKUP_SHARE) pi r^2)

    per side of the surface and per bound ``s`` on the light path's segments (the
    estimate's ``room``; slots ``0 .. S - 1``, ``S`` one more than the map's longest
    photon). Why two sets: a point ``y`` reads the photon whose Voronoi cell holds it,
    and a photon's cell is large where its neighbours are sparse, which is where an
    estimate from those same neighbours is low; with one set the reading is biased low
    by a constant at every photon count (-2.0 % at k = 50 measured on a uniform Poisson
    process at 2 x 10^4 and 8 x 10^4 photons). Split independently of the positions
    (a thinning), the two sets are independent processes, so a photon's cell says
    nothing about its estimate, which is the estimate's at a fixed point: exact for
    uniform density (+0.03 %, +0.08 % in the same simulation, the noise; the table on
    a lit floor, tests/test_photon_irradiance.py: -0.3 % +- 0.4 %).

Read
    At a point ``y`` (normal ``n``) seen from ``wo``, for a surface whose smooth part is
    Lambert's alone (``k_d C / pi``; the caller keeps the full estimate for glossy
    lobes), the look-up photon ``i`` nearest to ``y`` within ``R`` whose normal agrees
    with ``n`` (``|n_i . n| > NORMAL_COS``, as the estimate's photons)::

        L(y, wo) = k_d C(y) / pi * E_i[side of wo on n_i][min(room, S - 1)]

    and 0 where none agrees within ``R``. The albedo is the one at ``y`` (a texture is
    not blurred).

Bias beyond the estimate's: the irradiance is the one at the nearest look-up photon, not
at ``y``, a blur of the order of their spacing (the nearest lies about a fifth of the
disc's radius away at k = 50), and a photon of another surface with an agreeing normal
may be the nearest within that spacing (a step, a thin slab); the estimate's disc, from
three quarters of the photons, is ``sqrt(4/3)`` times as wide (more blur, the same noise
at the same ``k``). All of it shrinks as photons grow, so the estimator stays
consistent. Sides follow the photon's geometric normal, which is the query's where the
surface is flat; the caller does not use the table where shading normals differ from
geometric ones (bump maps).

Cost: the build is one k-nearest query per look-up photon, first within 1.5 times their
median k-th distance, then within ``R`` where fewer than ``k`` were found (exact: the
``k`` found within a smaller radius are the ``k`` nearest); the read, one nearest query
per gather ray.
"""

from __future__ import annotations

import numpy as np

from rtref.core.backend import Array3f, Bool, Color3f, Float, UInt32, dr, from_numpy
from rtref.photon.estimate import CONE_K, PhotonMap
from rtref.photon.kdtree import KDTree
from rtref.photon.knn import INVALID, knn_found, nearest
from rtref.photon.trace import NORMAL_COS

LOOKUP_SHARE = 0.25  # expected share of look-up photons (the hash's top two bits are 0)
SAMPLE = 4096  # look-up photons whose k-th distance sets the first search radius
FIRST_PER_RK = 1.5  # first search radius over their median k-th distance


def lambert_only(bsdf, m) -> Bool:
    """Where the smooth part of ``m`` is Lambert's lobe alone (no Phong, no Schlick)."""
    ok = Bool(bool(bsdf.diffuse))
    if bsdf.phong:
        ok &= m.ks <= 0
    if bsdf.schlick:
        ok &= ~(m.schlick > 0)
    if bsdf.plastic:
        ok &= m.kp <= 0
    if bsdf.rough:
        ok &= m.kg <= 0
    if bsdf.rough_dielectric:
        ok &= m.kq <= 0
    if bsdf.rough_plastic:
        ok &= m.kc <= 0
    return ok


class PhotonIrradiance:
    """The irradiance table of a photon map (module docstring): per look-up photon,
    side and segment bound."""

    def __init__(self, pmap: PhotonMap, k: int, radius: float, cone: bool, max_depth: int):
        ph = pmap.photons
        n = pmap.size
        # ---- The split: a hash of the index (Fibonacci hashing's top two bits) ----
        h = (np.arange(n, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(62)
        look = from_numpy(UInt32, (h == 0).astype(np.uint32)) != 0
        self.lookup = ph.select(look)
        est = ph.select(~look)
        if not len(self.lookup) or not len(est):
            raise ValueError("PhotonIrradiance: the map needs photons of both sets; "
                             f"{n} photons split into {len(self.lookup)} and {len(est)}")
        self.tree = KDTree.build(self.lookup.position)
        tree_e = KDTree.build(est.position)
        longest = int(dr.max(ph.segments)[0])
        self.slots = min(max(max_depth, 1), longest + 1)
        S = dr.opaque(UInt32, self.slots)  # opaque: the count follows the photons
        E = dr.zeros(Color3f, len(self.lookup) * 2 * self.slots)

        def accumulate(me: UInt32, search: float | Float):
            """Add the estimates at look-up photons ``me`` found within ``search`` to
            ``E``; returns the lanes that found fewer than ``k`` there."""
            x = dr.gather(Array3f, self.lookup.position, me)
            nx = dr.gather(Array3f, self.lookup.normal, me)
            found = knn_found(tree_e, x, k, search)
            done = (found.count >= k) | (dr.opaque(Float, radius) <= search)
            r2 = dr.maximum(found.r2, 1e-12)
            inv_cr = dr.rsqrt(r2) / CONE_K if cone else None
            norm = (1.0 - LOOKUP_SHARE) * dr.pi * r2 * (
                (1.0 - 2.0 / (3.0 * CONE_K)) if cone else 1.0)

            def body(j: UInt32):
                live = done & (j < found.count)
                idx, d2, key = found.slot(j, live)
                ok = live & (key != found.kth)  # the k-th photon sets the disc
                pn = dr.gather(Array3f, est.normal, idx, ok)
                ok &= dr.abs(dr.dot(pn, nx)) > NORMAL_COS
                wi = dr.gather(Array3f, est.wi, idx, ok)
                w = dr.gather(Color3f, est.power, idx, ok) / norm
                if cone:
                    w *= dr.maximum(1.0 - dr.sqrt(d2) * inv_cr, 0.0)
                side = dr.select(dr.dot(wi, nx) > 0, 1, 0)
                seg = dr.minimum(dr.gather(UInt32, est.segments, idx, ok), S - 1)
                # A slot belongs to one look-up photon, so to one lane: no conflicts.
                # (The default mode expands small tables per thread, which puts the
                # table's size into the kernel.)
                dr.scatter_reduce(dr.ReduceOp.Add, E, w, (me * 2 + side) * S + seg, ok,
                                  mode=dr.ReduceMode.NoConflicts)
                return (j + 1,)

            dr.while_loop((dr.zeros(UInt32, dr.width(me)),),
                          lambda j: done & (j < found.count), body, labels=("slot",),
                          label="rtref.photon_irradiance")
            dr.eval(E, done)
            return ~done

        # ---- Estimates at the look-up photons, in the tree's node order (coherent),
        # first within a radius near the typical k-th distance, then within the full
        # one where fewer than k were found ----
        # Where the full radius holds many more than k (near a light), the query starts
        # loose and visits them all: those queries took half the build (measured on the
        # Cornell box). Within a smaller radius, the k found are the k nearest within
        # any larger one, so both steps together are the full query.
        me = self.tree.point
        step = max(1, len(self.lookup) // SAMPLE)
        sample = dr.gather(Array3f, self.lookup.position,
                           dr.arange(UInt32, 0, len(self.lookup), step))
        f = knn_found(tree_e, sample, k, radius)
        r2 = f.r2.numpy()[f.count.numpy() >= k]
        first = min(float(radius), FIRST_PER_RK * float(np.sqrt(np.median(r2)))) if len(
            r2) else float(radius)
        left = accumulate(me, dr.opaque(Float, first))
        rest = dr.gather(UInt32, me, dr.compress(left))
        dr.eval(rest)  # an array like ``me``: both steps run one kernel
        if dr.width(rest):
            accumulate(rest, dr.opaque(Float, radius))
        dr.eval(E)
        # ---- Cumulative over the segment bound: slot s holds photons of <= s segments ----
        table = [np.cumsum(np.asarray(c).reshape(-1, self.slots), 1).ravel() for c in E]
        self.E = Color3f(*(from_numpy(Float, c) for c in table))

    def radiance(self, m, n: Array3f, p: Array3f, wo: Array3f, radius: float,
                 room: UInt32, active: Bool) -> Color3f:
        """Lambert's reflected radiance at ``p`` (geometric normal ``n``) toward ``wo``
        [W m^-2 sr^-1] from the nearest agreeing look-up photon's irradiance within
        ``radius`` [scene units], photons of at most ``room`` segments (module
        docstring); ``m`` must be Lambert-only (:func:`lambert_only`) on ``active``."""
        normal = self.lookup.normal

        def agrees(i: UInt32, mask: Bool) -> Bool:
            return dr.abs(dr.dot(dr.gather(Array3f, normal, i, mask), n)) > NORMAL_COS

        i, _ = nearest(self.tree, p, radius, agrees, active)
        ok = active & (i != INVALID)
        side = dr.select(dr.dot(wo, dr.gather(Array3f, normal, i, ok)) > 0, 1, 0)
        S = dr.opaque(UInt32, self.slots)
        slot = (i * 2 + side) * S + dr.minimum(UInt32(room), S - 1)
        E = dr.gather(Color3f, self.E, slot, ok)
        return dr.select(ok, m.color * (m.kd / dr.pi) * E, 0.0)
