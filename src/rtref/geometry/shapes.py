"""The primitive solids, one structure-of-arrays group per kind: the shared base.

A group holds every primitive of its kind: to-world rotation ``R`` and ``position`` (the
scene format's ``p_parent = R p_local + position``), the kind's own sizes and each
primitive's material index. Values are Dr.Jit arrays, never literals in the kernel, so a
change of radius or colour reuses the compiled kernel and gradients reach them.

Each kind answers two questions for primitive ``i`` (a literal or a per-lane index):
``interval`` (where the ray's line is inside the solid) and ``surface`` (normal and UV at
a point on face ``face``). Rays are moved into the primitive's frame, where the maths is
that of an axis-aligned solid at the origin. This module holds what every kind shares;
the kinds are in :mod:`rtref.geometry.quadrics` and :mod:`rtref.geometry.triangles`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rtref.core.backend import Array2f, Array3f, Bool, Matrix3f, UInt32, dr
from rtref.geometry.ray import Interval, Ray


def _gather(tp, source, index, active=True):
    """``source[index]``; a group of one primitive gives its value to every lane as a
    broadcast scalar, where a gather (the same address on every lane) would cost a
    lane as much as any other."""
    if dr.width(source) == 1:
        return tp(source)
    return dr.gather(tp, source, index, active)


@dataclass
class SurfaceGeometry:
    """What a hit's primitive says about the surface there (world space)."""

    n: Array3f  # outward unit normal
    uv: Array2f | None = None
    dp_du: Array3f | None = None
    dp_dv: Array3f | None = None
    p: Array3f | None = None  # a better hit point than the caller's, where the kind has one
    ns: Array3f | None = None  # shading normal (interpolated), where it differs from n


def transpose(m: Matrix3f) -> Matrix3f:
    """Transpose of a 3x3 matrix (the inverse of a rotation)."""
    return Matrix3f([[m[c][r] for c in range(3)] for r in range(3)])


@dataclass
class ShapeGroup:
    """Base of the per-kind groups: transforms, materials, ids.

    A primitive index ``i`` is either a Python ``int`` (the primitive loop is unrolled:
    its values come from :meth:`prepare`'s per-primitive scalars, broadcast to every lane)
    or a ``UInt32`` per lane (values gathered from the arrays).
    """

    rotation: Matrix3f  # to world
    position: Array3f
    material: UInt32
    count: int

    kind = "shape"
    # Arrays that :meth:`interval` reads, by attribute name.
    interval_fields: ClassVar[tuple[str, ...]] = ("rotation", "position")

    def __post_init__(self):
        self._rows: dict[int, dict] = {}

    def prepare(self, indices) -> None:
        """Evaluate one scalar per field for each primitive in ``indices``, which
        unrolled loops then address with a Python ``int``.

        Gathered (so gradients still reach the arrays) and evaluated once per render; a
        broadcast scalar costs a lane nothing, a gather in the kernel costs a lot.
        """
        for i in indices:
            self._rows[i] = {name: dr.gather(type(arr), arr, UInt32(i))
                             for name in self.interval_fields
                             for arr in (getattr(self, name),)}
        dr.eval(self._rows)

    def value(self, name: str, i, active=True):
        """Field ``name`` of primitive ``i`` (see the class docstring)."""
        if isinstance(i, int):
            return self._rows[i][name]
        arr = getattr(self, name)
        return _gather(type(arr), arr, i, active)

    def to_local(self, i, ray: Ray) -> tuple[Array3f, Array3f]:
        """The ray in primitive ``i``'s frame: ``o_l = R^T (o - pos)``, ``d_l = R^T d``."""
        Rt = transpose(self.value("rotation", i))
        return Rt @ (ray.o - self.value("position", i)), Rt @ ray.d

    def interval(self, i, ray: Ray) -> Interval:
        o, d = self.to_local(i, ray)
        return self.local_interval(i, o, d)

    def surface(self, i, p: Array3f, face: UInt32, active: Bool, need_uv: bool,
                need_dp: bool = False, ray: Ray | None = None) -> SurfaceGeometry:
        """Outward unit normal (world) at world point ``p`` on ``face``, and, where asked
        for, its UV and the world derivatives ``dp/du``, ``dp/dv`` of the scene format's
        parameterisation. ``i`` is a per-lane index (the primitive each lane hit).
        ``ray`` (the ray that found ``p``, its ``tmax`` the hit's ``t``) lets a kind
        recompute the point more accurately than ``ray(t)``; it then returns it in ``p``."""
        R, p_local = self._local(i, p, active)
        n_local, uv = self.local_surface(i, p_local, face, active)
        return self._extras(dr.normalize(R @ n_local), i, R, p_local, face, active,
                            need_uv, need_dp, uv)

    def _local(self, i, p, active) -> tuple[Matrix3f, Array3f]:
        R = _gather(Matrix3f, self.rotation, i, active)
        pos = _gather(Array3f, self.position, i, active)
        return R, transpose(R) @ (p - pos)

    def _extras(self, n, i, R, p_local, face, active, need_uv, need_dp, uv=None):
        if need_uv and uv is None:
            uv = self.local_surface(i, p_local, face, active)[1]
        dp_du = dp_dv = None
        if need_dp:
            du, dv = self.local_dp(i, p_local, face, active)
            dp_du, dp_dv = R @ du, R @ dv
        return SurfaceGeometry(n, uv if need_uv else None, dp_du, dp_dv)

    def ray_data(self, ray: Ray):
        """What :meth:`interval` needs of a ray that does not depend on the primitive,
        computed once per ray (a BVH tests many primitives per ray); None for most kinds."""
        return None

    bounds = None  # (n) -> host (lo, hi), (n, 3) float64, of the first n; None: unbounded

    def _host(self, name: str, n: int) -> np.ndarray:
        a = getattr(self, name)
        if dr.depth_v(a) > 1:
            return np.stack([_host_column(a[c], n) for c in range(len(a))], axis=-1)
        return _host_column(a, n)

    def local_dp(self, i, p, face, active):  # pragma: no cover
        raise NotImplementedError

    def local_interval(self, i, o: Array3f, d: Array3f) -> Interval:  # pragma: no cover
        raise NotImplementedError

    def local_surface(self, i, p, face, active):  # pragma: no cover
        raise NotImplementedError


def _host_column(a, n: int) -> np.ndarray:
    x = np.asarray(a, dtype=np.float64).ravel()
    return np.broadcast_to(x, (n,)) if len(x) == 1 else x[:n]


# Bounds are widened by this fraction of their size and of their position's magnitude:
# the intersection's rounding finds grazing hits a hair outside the exact solid.
BOUNDS_PAD = 2.0**-16


def _padded(c: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pad = BOUNDS_PAD * (half + np.abs(c))
    return c - half - pad, c + half + pad
