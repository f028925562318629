"""Radiance estimates from a photon map (Jensen 2001, 7.1; the report's 11.6.14):

    L_r(x, wo) ~= sum over the k nearest photons p of f(x, wo, wi_p) Phi_p / (pi r^2)

where r is the distance to the k-th photon found within the maximum search distance (the
disc they cover). With the cone filter (Jensen 2001, 7.2.2) each photon is weighted by
``w = 1 - d / (c r)`` and the sum divided by ``(1 - 2 / (3 c)) pi r^2`` (c = ``CONE_K``):
nearer photons count more, which sharpens caustics at the same k. Photons are used only
on the side of the surface they arrived from (their stored normal agrees with the
query's) and where the smooth lobes reflect them.

With a light path expression, ``classes = (paths, q_D, q_G)``: each photon's value is
split by the lobe that reflects it, the Lambert part kept where the photon's forward state
joins the eye state ``q_D`` (after ``D``), the glossy part where it joins ``q_G``
(:func:`rtref.lpe.join_table`). The k nearest are found among all photons, so the
per-class estimates sum to the full one.
"""

from __future__ import annotations

from rtref.backend import Array3f, Bool, Color3f, UInt32, dr
from rtref.photon.kdtree import KDTree
from rtref.photon.knn import knn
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
                 classes=None) -> Color3f:
        """Reflected radiance toward ``wo`` at ``p`` (shading normal ``ns``, geometric
        ``n``) from the ``k`` nearest photons within ``radius`` (box or cone filter)."""
        if self.tree is None:
            return Color3f(0.0)
        found = knn(self.tree, p, k, radius, active)
        r2 = dr.maximum(found.r2, 1e-12)
        inv_cr = dr.rsqrt(r2) / CONE_K if cone else None
        total = Color3f(0.0)
        for j in range(k):
            idx, ok = found.index[j], found.valid(j) & active
            power = dr.gather(Color3f, self.photons.power, idx, ok)
            wi = dr.gather(Array3f, self.photons.wi, idx, ok)
            pn = dr.gather(Array3f, self.photons.normal, idx, ok)
            ok &= dr.abs(dr.dot(pn, n)) > NORMAL_COS
            cos_i = dr.abs(dr.dot(ns, wi))
            lobes = None
            if classes is not None:
                pf, q_d, q_g = classes
                state = dr.gather(UInt32, self.photons.state, idx, ok)
                j_d = pf.join(state, q_d, ok)
                lobes = (j_d, pf.join(state, q_g, ok) if pf.glossy_lobes else j_d)
            f = bsdf.eval(m, ns, wo, wi, ok, lobes) / dr.maximum(cos_i, 1e-8)
            if cone:
                f *= dr.maximum(1.0 - dr.sqrt(found.d2[j]) * inv_cr, 0.0)
            total += dr.select(ok, f * power, 0.0)
        norm = dr.pi * r2 * ((1.0 - 2.0 / (3.0 * CONE_K)) if cone else 1.0)
        return dr.select(active, total / norm, 0.0)
