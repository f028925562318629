"""Radiance estimates from a photon map (Jensen 2001, 7.1; the report's 11.6.14):

    L_r(x, wo) ~= sum over the k nearest photons p of f(x, wo, wi_p) Phi_p / (pi r^2)

where r is the distance to the k-th photon found within the maximum search distance (the
disc they cover). Photons are used only on the side of the surface they arrived from
(their stored normal agrees with the query's) and where the smooth lobes reflect them.
"""

from __future__ import annotations

from rtref.backend import Array3f, Bool, Color3f, UInt32, dr
from rtref.photon.kdtree import KDTree, knn
from rtref.photon.trace import NORMAL_COS, Photons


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
                 k: int, radius: float, active: Bool) -> Color3f:
        """Reflected radiance toward ``wo`` at ``p`` (shading normal ``ns``, geometric
        ``n``) from the ``k`` nearest photons within ``radius``."""
        if self.tree is None:
            return Color3f(0.0)
        found = knn(self.tree, p, k, radius, active)
        total = Color3f(0.0)
        for j in range(k):
            idx, ok = found.index[j], found.valid(j) & active
            power = dr.gather(Color3f, self.photons.power, idx, ok)
            wi = dr.gather(Array3f, self.photons.wi, idx, ok)
            pn = dr.gather(Array3f, self.photons.normal, idx, ok)
            ok &= dr.abs(dr.dot(pn, n)) > NORMAL_COS
            cos_i = dr.abs(dr.dot(ns, wi))
            f = bsdf.eval(m, ns, wo, wi, ok) / dr.maximum(cos_i, 1e-8)
            total += dr.select(ok, f * power, 0.0)
        r2 = dr.maximum(found.r2, 1e-12)
        return dr.select(active, total / (dr.pi * r2), 0.0)
