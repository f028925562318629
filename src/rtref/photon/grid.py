"""A uniform hash grid over photons, for range queries of varying radius (SPPM).

Cells have side ``cell`` (at least the largest query radius), so the photons within
radius r of x lie in the 3 x 3 x 3 cells around x's cell. Cells are hashed into a table
(Teschner et al. 2003, as pbrt-v4's SPPM grid); photons are sorted by hash on the host
(NumPy, one argsort), and each table slot records the range of sorted photons it holds.
Collisions only add candidates, which the distance test rejects.
"""

from __future__ import annotations

import numpy as np

from rtref.core.backend import Array3f, Bool, Color3f, Float, Int32, UInt32, dr, from_numpy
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


# Dr.Jit compiles arrays of width 0 and 1 apart from wider ones (a scalar), so a pass
# that keeps almost no photons would run kernels of its own: the grid holds at least
# two, padded with photons that no query reaches.
MIN_PHOTONS = 2


def _host_columns(photons: Photons, sel: np.ndarray, cell: float) -> dict[str, np.ndarray]:
    """The photons ``sel`` as NumPy columns, and dummies up to ``MIN_PHOTONS``: far from
    every query (a million cells away, beyond any ``r <= cell``), of no power and more
    segments than any path."""
    pad = max(MIN_PHOTONS - len(sel), 0)
    far = 1e6 * cell
    dummies = {"position": (far, far, far), "power": (0.0, 0.0, 0.0), "wi": (0.0, 0.0, 1.0),
               "normal": (0.0, 0.0, 1.0), "kind": 0, "state": 0, "segments": 0xFFFF}
    out = {}
    for name, fill in dummies.items():
        v = getattr(photons, name)
        if isinstance(fill, tuple):
            kept = np.stack([np.asarray(v[c]) for c in range(3)], 1)[sel] if len(sel) else \
                np.zeros((0, 3))
            out[name] = np.concatenate([kept, np.tile(fill, (pad, 1))])
        else:
            kept = np.asarray(v)[sel] if len(sel) else np.zeros(0, np.uint32)
            out[name] = np.concatenate([kept, np.full(pad, fill)]).astype(np.uint32)
    return out


class HashGrid:
    """Photons sorted into hashed cells of side ``cell``; ``keep``: the photons to hold
    (a mask; default all). Built on the host (the photons go there for the sort anyway),
    so no kernel depends on how many are kept."""

    def __init__(self, photons: Photons, cell: float, keep: Bool | None = None):
        self.cell = float(cell)
        n_all = len(photons)
        sel = np.arange(n_all) if keep is None or not n_all else np.flatnonzero(
            np.asarray(keep))
        col = _host_columns(photons, sel, cell)
        n = len(col["kind"])
        self.size = 2 * n
        cells = np.floor(col["position"] / self.cell).astype(np.int64)
        h = _hash_np_u32(cells, self.size)
        order = np.argsort(h, kind="stable")
        hs = h[order]
        slots = np.arange(self.size, dtype=np.uint32)
        self.start = from_numpy(UInt32, np.searchsorted(hs, slots, side="left"))
        self.end = from_numpy(UInt32, np.searchsorted(hs, slots, side="right"))

        def device(name, kind):
            a = col[name][order]
            if a.ndim == 2:
                return kind(*(from_numpy(Float, np.ascontiguousarray(a[:, c]))
                              for c in range(3)))
            return from_numpy(UInt32, np.ascontiguousarray(a))

        self.photons = Photons(device("position", Array3f), device("power", Color3f),
                               device("wi", Array3f), device("normal", Array3f),
                               device("kind", UInt32), device("state", UInt32),
                               device("segments", UInt32))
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
