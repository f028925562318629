"""Radiance estimates from a photon map (Jensen 2001, 7.1; the report's 11.6.14):

    L_r(x, wo) ~= sum over the photons p inside the disc of f(x, wo, wi_p) Phi_p / (pi r^2)

Which photons, which disc
    The ``k`` nearest photons within the maximum search distance ``R`` are found. Where
    all ``k`` were found, the ``k``-th one only sets the radius ``r = r_k`` and the
    ``k - 1`` inside it are summed; where fewer than ``k`` lie within ``R``, the disc is
    the fixed one of radius ``R`` and every photon found counts.

    Why not Jensen's ``k`` photons over ``pi r_k^2``: for photons of uniform density
    ``lambda`` (a Poisson process; N photons in a map are one up to O(1/N)), the disc's
    area ``A = pi r_k^2`` is Gamma(k, lambda) distributed, so ``E[1 / A] = lambda /
    (k - 1)`` and Jensen's estimate has expectation ``k / (k - 1)`` times the truth *at
    any photon count* (1.25 at k = 5, 1.02 at k = 50): it does not fall as photons grow.
    Given ``r_k``, the ``k - 1`` nearer photons are uniform in the disc and their
    powers independent of it, so summing them gives ``E[(k - 1) / A] = lambda`` times
    the mean power. With the cap ``R`` (``mu = lambda pi R^2``, ``N ~ Poisson(mu)``
    photons within it) the two cases together are still exact::

        E[(k-1)/A ; A <= pi R^2] = lambda P(Gamma(k-1, lambda) <= pi R^2)
                                 = lambda P(N >= k - 1)
        E[N / (pi R^2) ; N < k]  = lambda P(N <= k - 2)

    which sum to ``lambda``. What remains is the bias of any density estimate where the
    density is not uniform across the disc (blur: edges of caustics and shadows, corners),
    and photons of another surface inside the disc (culled by their normal, below). Both
    fall as photons grow (the disc shrinks); ``k`` sets the noise, ~1/sqrt(k - 1).

Cone filter (Jensen 2001, 7.2.2)
    Each photon is weighted by ``w = 1 - d / (c r)`` and the sum divided by ``(1 - 2 /
    (3 c)) pi r^2`` (c = ``CONE_K``): the weight's mean over a uniform disc is ``1 - 2 /
    (3 c)``, so with the same photons as above (the k - 1 inside the k-th one's disc, or
    all within ``R``) it is exact for uniform density too. Nearer photons count more,
    which sharpens caustics at the same k; where the density varies across the disc its
    bias is that of a narrower kernel (smaller blur) and its noise larger than the box's.

Photons are used only on the side of the surface they arrived from (their stored normal
agrees with the query's), where the smooth lobes reflect them and, given ``room``, where
its light path is short enough (its ``segments``); a photon culled so still counts for the
radius (it is one of the k found). The estimate stays exact for uniform density: the
photons kept are a thinning of the process, independent of the positions.

With a light path expression, ``classes = (paths, q_D, q_G)``: each photon's value is
split by the lobe that reflects it, the Lambert part kept where the photon's forward state
joins the eye state ``q_D`` (after ``D``), the glossy part where it joins ``q_G``
(:func:`rtref.lpe.join_table`). The k nearest are found among all photons, so the
per-class estimates sum to the full one.
"""

from __future__ import annotations

from rtref.core.backend import Array3f, Bool, Color3f, Float, UInt32, dr
from rtref.photon.kdtree import KDTree
from rtref.photon.knn import knn_found
from rtref.photon.trace import NORMAL_COS, Photons

CONE_K = 1.1  # Jensen's filter constant, >= 1


class PhotonMap:
    """The photons of some kinds (DIRECT, CAUSTIC, INDIRECT), in a kd-tree."""

    def __init__(self, photons: Photons, kinds: tuple[int, ...]):
        mask = Bool(False) if len(photons) else Bool()
        if len(photons):
            for kind in kinds:
                mask |= photons.kind == UInt32(kind)
        self.photons = photons.select(mask) if len(photons) else photons
        self.size = len(self.photons)
        self.tree = KDTree.build(self.photons.position) if self.size else None

    def radiance(self, bsdf, m, ns: Array3f, n: Array3f, p: Array3f, wo: Array3f,
                 k: int, radius: float, active: Bool, cone: bool = False,
                 classes=None, room: UInt32 | None = None) -> Color3f:
        """Reflected radiance toward ``wo`` at ``p`` (shading normal ``ns``, geometric
        ``n``) [W m^-2 sr^-1] from the ``k`` nearest photons within ``radius`` [scene
        units] (box or cone filter): the ``k - 1`` inside the ``k``-th one's disc, or all
        of them in the disc of ``radius`` where fewer were found (module docstring).
        ``room``: the most light path segments a photon may have here (``max_depth``
        minus the eye side's segments); longer photons still count for the radius."""
        if self.tree is None:
            return Color3f(0.0)
        found = knn_found(self.tree, p, k, radius, active)
        r2 = dr.maximum(found.r2, 1e-12)
        inv_cr = dr.rsqrt(r2) / CONE_K if cone else None
        # The k-th photon sets the disc and is not summed (see the module docstring);
        # with fewer than k found, all of them count. A symbolic loop over the slots:
        # the kernel is the same for every k.
        width = dr.width(r2)

        def body(j: UInt32, total: Color3f):
            live = active & (j < found.count)
            idx, d2, key = found.slot(j, live)
            ok = live & (key != found.kth)
            power = dr.gather(Color3f, self.photons.power, idx, ok)
            wi = dr.gather(Array3f, self.photons.wi, idx, ok)
            pn = dr.gather(Array3f, self.photons.normal, idx, ok)
            ok &= dr.abs(dr.dot(pn, n)) > NORMAL_COS
            if room is not None:
                ok &= dr.gather(UInt32, self.photons.segments, idx, ok) <= room
            cos_i = dr.abs(dr.dot(ns, wi))
            lobes = None
            if classes is not None:
                pf, q_d, q_g = classes
                state = dr.gather(UInt32, self.photons.state, idx, ok)
                j_d = pf.join(state, q_d, ok)
                lobes = (j_d, pf.join(state, q_g, ok) if pf.glossy_lobes else j_d)
            f = bsdf.eval(m, ns, wo, wi, ok, lobes) / dr.maximum(cos_i, 1e-8)
            if cone:
                f *= dr.maximum(1.0 - dr.sqrt(d2) * inv_cr, 0.0)
            return j + 1, total + dr.select(ok, f * power, 0.0)

        _, total = dr.while_loop(
            (dr.zeros(UInt32, width), Color3f(dr.zeros(Float, width))),
            lambda j, total: active & (j < found.count), body, labels=("slot", "total"),
            label="rtref.photon_estimate")
        norm = dr.pi * r2 * ((1.0 - 2.0 / (3.0 * CONE_K)) if cone else 1.0)
        return dr.select(active, total / norm, 0.0)
