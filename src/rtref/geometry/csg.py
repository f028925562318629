"""Constructive solid geometry over the primitives' entry/exit intervals.

The report (chapter 8, 11.6.8) merges two sorted lists of entry/exit pairs case by case.
The same sets are found here without lists: along a ray, the membership of a CSG solid
can change only where one of its leaves is entered or left, so each leaf endpoint ``e``
is an *event*. Just before and just after ``e`` every leaf's membership is known from
its interval ``[a, b]``::

    inside before e  <=>  a <  e <= b        inside after e  <=>  a <= e <  b

and the solid's membership is the CSG expression of those (``|`` for union, ``&`` for
intersection, ``a & ~b`` for difference). ``e`` is a boundary of the solid exactly where
the two differ; the solid is entered there if it is inside just after. Coincident
endpoints (``A`` op ``A``, touching faces) are evaluated together by the same rule, so
``A | A`` is ``A``, ``A & A`` is ``A`` and ``A - A`` is empty, without tolerances.

A tree with ``N`` leaves has ``2N`` events; each is tested against all ``N`` leaves,
unrolled (the tree's shape is structure, traced once). Per lane that is ``2N`` floats
of interval storage, fixed when the scene loads, and no sorting. The normal at a
boundary is the leaf's normal turned to face out of the solid: against the ray where it
is entered, along it where it is left (so a difference's cut faces into the cutter).
"""

from __future__ import annotations

from dataclasses import dataclass

from rtref.core.backend import Bool, Float, UInt32
from rtref.geometry.ray import Interval, Ray
from rtref.scene.flatten import Expr

# Orientation of a hit's normal, decided by the solid it belongs to.
AS_IS, FACE_RAY, FACE_AWAY = 0, 1, 2


def evaluate(expr: Expr, inside: list[Bool]) -> Bool:
    """Membership of the solid ``expr`` given each leaf's membership."""
    op = expr[0]
    if op == "leaf":
        return inside[expr[1]]
    a, b = evaluate(expr[1], inside), evaluate(expr[2], inside)
    if op == "union":
        return a | b
    if op == "intersection":
        return a & b
    return a & ~b  # difference


@dataclass
class Event:
    """One leaf endpoint along the ray and what the solid does there."""

    t: Float
    leaf: int  # index into CSGSolid.leaves
    face: UInt32
    boundary: Bool  # membership changes here
    entering: Bool  # ... from outside to inside


class CSGSolid:
    """One CSG tree. ``leaves`` are (group position, primitive index) pairs."""

    def __init__(self, expr: Expr, leaves: list[tuple[int, int]], depth: int):
        self.expr = expr
        self.leaves = leaves
        self.depth = depth

    @property
    def storage_floats(self) -> int:
        """Interval floats each lane holds for this tree (two per leaf)."""
        return 2 * len(self.leaves)

    def intervals(self, groups, ray: Ray) -> list[Interval]:
        return [groups[k].interval(i, ray) for k, i in self.leaves]

    def events(self, groups, ray: Ray) -> list[Event]:
        """Every leaf endpoint, with whether the solid's boundary lies there.

        Infinite endpoints (a plane's half-line) are reported too; they are never
        boundaries inside ``(0, tmax)``, which is all a caller asks about.
        """
        ivs = self.intervals(groups, ray)
        out = []
        for j, iv in enumerate(ivs):
            nonempty = iv.t_in < iv.t_out
            for end, (e, face) in enumerate(((iv.t_in, iv.face_in), (iv.t_out, iv.face_out))):
                before, after = [], []
                for i, v in enumerate(ivs):
                    if i == j:  # the leaf's own endpoint: it is entered or left here
                        before.append(nonempty if end else Bool(False))
                        after.append(Bool(False) if end else nonempty)
                    else:
                        before.append((v.t_in < e) & (e <= v.t_out))
                        after.append((v.t_in <= e) & (e < v.t_out))
                a = evaluate(self.expr, after)
                out.append(Event(e, j, face, evaluate(self.expr, before) != a, a))
        return out
