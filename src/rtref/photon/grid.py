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


def _hash(cx, cy, cz, size: UInt32) -> UInt32:
    # The same hash in 32-bit arithmetic on the device: products wrap modulo 2^32, which
    # the host reproduces by masking (see _hash_np_u32). ``size`` is opaque: it follows
    # the photon count.
    h = (UInt32(cx) * _P1) ^ (UInt32(cy) * _P2) ^ (UInt32(cz) * _P3)
    return h % size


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
        of ``x`` (r <= cell); returns the final state.

        The 27 cells are a symbolic loop (cell ``k`` is offset ``(k // 9, k // 3 % 3,
        k % 3) - 1``), so ``visit`` is compiled once, not once per cell: unrolled, the
        gather was most of SPPM's compile time. A slot is visited once: a cell whose
        slot an earlier cell hashed to is skipped (else its photons would count twice)."""
        c = dr.floor(x / dr.opaque(Float, self.cell))  # opaque: it shrinks each pass
        cx, cy, cz = Int32(c.x), Int32(c.y), Int32(c.z)
        size = dr.opaque(UInt32, self.size)

        def slot(k: UInt32) -> UInt32:
            return _hash(cx + Int32(k // 9) - 1, cy + Int32(k // 3 % 3) - 1,
                         cz + Int32(k % 3) - 1, size)

        def cell(k, state):
            h = slot(k)

            def earlier(i, dup):
                return i + 1, dup | (slot(i) == h)

            _, dup = dr.while_loop((dr.zeros(UInt32, dr.width(k)), Bool(False)),
                                   lambda i, dup: (i < k) & ~dup, earlier,
                                   labels=("i", "dup"), label="rtref.grid_seen")
            fresh = active & ~dup
            j = dr.gather(UInt32, self.start, h, fresh)
            end = dr.select(fresh, dr.gather(UInt32, self.end, h, fresh), j)

            def body(j, state):
                p = dr.gather(Array3f, self.photons.position, j)
                near = dr.squared_norm(p - x) <= r * r
                return j + 1, visit(state, j, near)

            j, state = dr.while_loop((j, state), lambda j, state: fresh & (j < end), body,
                                     labels=("j", "state"), label="rtref.grid_cell")
            return k + 1, state

        width = max(dr.width(x), dr.width(active))
        _, state = dr.while_loop((dr.zeros(UInt32, width), state),
                                 lambda k, state: active & (k < 27), cell,
                                 labels=("k", "state"), label="rtref.grid_cells")
        return state
