"""A uniform hash grid over photons, for range queries of varying radius (SPPM).

Cells have side ``cell`` (at least the largest query radius), so the photons within
radius r of x lie in the 3 x 3 x 3 cells around x's cell. Cells are hashed into a table
(Teschner et al. 2003, as pbrt-v4's SPPM grid); photons are sorted by hash on the host
(NumPy, one argsort), and each table slot records the range of sorted photons it holds.
Collisions only add candidates, which the distance test rejects.
"""

from __future__ import annotations

import numpy as np

from rtref.core.backend import Array3f, Bool, Float, Int32, UInt32, dr, from_numpy
from rtref.photon.trace import Photons

_P1, _P2, _P3 = 73856093, 19349663, 83492791


def _hash(cx, cy, cz, size: int) -> UInt32:
    # The same hash in 32-bit arithmetic on the device: products wrap modulo 2^32, which
    # the host reproduces by masking (see _hash_np_u32).
    h = (UInt32(cx) * _P1) ^ (UInt32(cy) * _P2) ^ (UInt32(cz) * _P3)
    return h % dr.opaque(UInt32, size)  # opaque: the size follows the photon count


def _hash_np_u32(c: np.ndarray, size: int) -> np.ndarray:
    c = c.astype(np.int64) & 0xFFFFFFFF
    m = 0xFFFFFFFF
    h = ((c[:, 0] * _P1) & m) ^ ((c[:, 1] * _P2) & m) ^ ((c[:, 2] * _P3) & m)
    return (h % size).astype(np.uint32)


class HashGrid:
    """Photons sorted into hashed cells of side ``cell``."""

    def __init__(self, photons: Photons, cell: float):
        self.cell = float(cell)
        n = len(photons)
        self.size = max(1, 2 * n)
        pos = np.stack([np.asarray(photons.position[i]) for i in range(3)], 1)
        cells = np.floor(pos / self.cell).astype(np.int64)
        h = _hash_np_u32(cells, self.size)
        order = np.argsort(h, kind="stable")
        hs = h[order]
        slots = np.arange(self.size, dtype=np.uint32)
        self.start = from_numpy(UInt32, np.searchsorted(hs, slots, side="left"))
        self.end = from_numpy(UInt32, np.searchsorted(hs, slots, side="right"))
        idx = from_numpy(UInt32, order)
        self.photons = Photons(*(dr.gather(type(v), v, idx) for v in (
            photons.position, photons.power, photons.wi, photons.normal, photons.kind,
            photons.state, photons.segments)))
        dr.eval(self.photons, self.start, self.end)

    def gather(self, x: Array3f, r: Float, visit, state, active: Bool):
        """Call ``state = visit(state, photon_index, mask)`` for every photon within ``r``
        of ``x`` (r <= cell); returns the final state."""
        c = dr.floor(x / dr.opaque(Float, self.cell))  # opaque: it shrinks each pass
        seen = []  # slots visited: two neighbour cells may hash to one slot
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    h = _hash(Int32(c.x + dx), Int32(c.y + dy), Int32(c.z + dz), self.size)
                    fresh = Bool(active)
                    for h0 in seen:  # visit a slot once, else its photons count twice
                        fresh &= h != h0
                    seen.append(h)
                    j = dr.gather(UInt32, self.start, h, fresh)
                    end = dr.gather(UInt32, self.end, h, fresh)
                    end = dr.select(fresh, end, j)

                    def body(j, state):
                        p = dr.gather(Array3f, self.photons.position, j)
                        near = dr.squared_norm(p - x) <= r * r
                        return j + 1, visit(state, j, near)

                    j, state = dr.while_loop(
                        (j, state), lambda j, state, end=end: active & (j < end), body,
                        labels=("j", "state"), label="rtref.grid_cell")
        return state

