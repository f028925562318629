"""Light path classes of a scene and of each integrator: what an expression asks for,
whether an integrator can compute it, and which integrator ``auto`` picks.

A scene's paths are ``L [types]* E`` over the vertex types its surfaces have (``D``
Lambert, ``G`` Phong, Schlick or a rough conductor or dielectric, ``S`` mirror or
dielectric). What each integrator
estimates (``max_depth`` aside):

- ``path``: from emitting surfaces and the environment every path; from point lights
  (deltas, reached only by next-event estimation) the paths whose first vertex after
  ``L`` is smooth (``L [DG] ... E``): a path tracer cannot hit a point light with a
  sampled ray, so ``L S+ ...`` from a point light is out of its reach;
- ``whitted``: ``L [DG] S* E`` from point lights, ``L S* E`` from emitters and the
  background;
- ``photon``, ``sppm``: every path (photons carry the light side through delta chains)
  but a point light seen directly or through mirrors and glass only (``L S* E``), which
  is a delta in the image that no renderer here shows.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from rtref.integrators import registry
from rtref.lpe import DFA, LPE, compile_lpe, intersect_empty
from rtref.scene import SceneError, SceneWarning


@dataclass(frozen=True)
class VertexTypes:
    """The vertex types a scene's surfaces have (``all``, over ``D G S``), its smooth ones
    (``D G``), whether it has soft light (emitting surfaces or a background) and point
    lights: what an integrator's :meth:`~rtref.integrators.base.Integrator.estimates`
    writes its light paths from."""

    all: str
    smooth: str
    soft: bool
    point_lights: bool

    @classmethod
    def of(cls, effects) -> VertexTypes:
        t = ""
        if effects.diffuse or getattr(effects, "plastic", False) or getattr(
                effects, "rough_plastic", False):
            t += "D"
        if effects.phong or effects.schlick or any(getattr(effects, k, False) for k in (
                "rough", "rough_dielectric", "rough_plastic")):
            t += "G"
        if effects.specular:
            t += "S"
        return cls(t, "".join(c for c in t if c in "DG"),
                   bool(effects.emitters or effects.background), bool(effects.point_lights))

    def any(self) -> str:
        """Any number of vertices of the scene's types, as an expression."""
        return f"[{self.all}]*" if self.all else ""


def scene_paths(effects) -> DFA:
    """Every path the scene can have (as a forward DFA)."""
    t = VertexTypes.of(effects)
    if not (t.soft or t.point_lights):
        return NEVER
    if not t.soft:  # a point light is never seen directly: one vertex at least
        return compile_lpe(f"L[{t.all}]+E").forward if t.all else NEVER
    return compile_lpe(f"L{t.any()}E").forward


# The empty language: one dead state.
NEVER = DFA(((0,) * 5,), 0, frozenset(), 0)


def integrator_paths(name: str, effects) -> DFA:
    """The paths ``name`` estimates in this scene (forward DFA)."""
    parts = registry.get(name).estimates(VertexTypes.of(effects))
    if not parts:
        return NEVER
    return compile_lpe("|".join(f"({p})" for p in parts)).forward


def _complement(d: DFA) -> DFA:
    return DFA(d.trans, d.start, frozenset(set(range(d.size)) - set(d.accept)), -1)


def _product_accepts(a: DFA, b: DFA, c: DFA | None = None) -> bool:
    """Whether some word is in all of a, b (and c)."""
    if c is None:
        return not intersect_empty(a, b)
    seen, todo = {(a.start, b.start, c.start)}, [(a.start, b.start, c.start)]
    while todo:
        p, q, r = todo.pop()
        if p in a.accept and q in b.accept and r in c.accept:
            return True
        for s in range(len(a.trans[0])):
            t = (a.trans[p][s], b.trans[q][s], c.trans[r][s])
            if t not in seen:
                seen.add(t)
                todo.append(t)
    return False


def coverage(lpe: LPE, name: str, effects) -> tuple[bool, bool]:
    """(computes some of the expression's paths, misses some of them) for ``name``."""
    scene, mine = scene_paths(effects), integrator_paths(name, effects)
    some = _product_accepts(lpe.forward, scene, mine)
    missing = _product_accepts(lpe.forward, scene, _complement(mine))
    return some, missing


def check_integrator(lpe: LPE, name: str, effects) -> None:
    """Raise SceneError where ``name`` computes none of the expression's paths that the
    scene has, warn (SceneWarning) where it computes only some of them."""
    if not _product_accepts(lpe.forward, scene_paths(effects)):
        warnings.warn(f"--paths {lpe.text!r}: this scene has no such light paths (its "
                      f"vertex types: L {VertexTypes.of(effects).all} E); the image is black",
                      SceneWarning, stacklevel=3)
        return
    some, missing = coverage(lpe, name, effects)
    alt = next((n for n in _candidates() if n != name
                and not coverage(lpe, n, effects)[1]), _candidates()[-1])
    if not some:
        raise SceneError(f"--paths {lpe.text!r} with integrator {name}: "
                         f"{registry.get(name).misses}; every such path of this scene "
                         f"is of that kind. Use --integrator {alt}.")
    if missing:
        warnings.warn(f"--paths {lpe.text!r} with integrator {name}: some of these paths "
                      f"are missing ({registry.get(name).misses}); --integrator {alt} "
                      "computes them all", SceneWarning, stacklevel=3)


def choose(effects, lpe: LPE | None) -> tuple[str, str]:
    """The integrator ``auto`` stands for, and why (a sentence for the command line)."""
    t = VertexTypes.of(effects)
    caustics = t.point_lights and not t.soft and "S" in t.all and t.smooth
    if lpe is None:
        if caustics:
            return "photon", ("point lights reach smooth surfaces through specular ones "
                              "(caustics, L S+ D ... E), which only photons find")
        if t.soft:
            return "path", "emitting surfaces or a background: the path tracer (unbiased)"
        return "whitted", ("point lights only, no caustic path: Whitted's ray tracer "
                           "(L D? S* E), deterministic")
    if not _product_accepts(lpe.forward, scene_paths(effects)):
        return "path", f"the scene has no {lpe.text!r} paths (black image)"
    for name in _candidates():
        if not coverage(lpe, name, effects)[1]:
            return name, f"--paths {lpe.text!r}: {registry.get(name).auto_reason}"
    return _candidates()[-1], (f"--paths {lpe.text!r}: photon mapping computes the most "
                               "of them")


def _candidates() -> list[str]:
    """The integrators ``auto`` may pick for an expression, in the registry's order."""
    return [n for n in registry.NAMES if registry.get(n).auto_reason is not None]
