"""Light path expressions inside the Dr.Jit loops: the DFA state of every path, and the
static pruning an expression allows.

Each eye path carries a ``UInt32`` state of the *reversed* expression's DFA (it reads
``E`` first, then the vertex types from the camera outward, then ``L``); each photon the
state of the *forward* DFA (``L`` first). A transition on a symbol known while tracing
(``L`` at an emitter, ``S`` after a delta lobe) is a chain of selects over the states
that move differently (tables are tiny: a handful of states); a symbol that varies per
lane (the sampled lobe's type) selects between such chains. A photon's state meets an eye
path's in :func:`rtref.lpe.join_table`, a small device array read by gather.

Vertex types at a surface (see :mod:`rtref.lpe`): the delta lobes (mirror, dielectric)
are ``S``; the Lambert lobe is ``D``; normalised Phong, Schlick's BRDF and Mitsuba's rough
conductor and rough dielectric (its transmission too) are ``G``. Where
a light is connected to a vertex (next-event estimation, photon estimates) the smooth
lobes' values are split exactly by type (:meth:`SurfaceBSDF.eval_pdf`'s ``lobes``), the
densities (hence MIS weights) stay those of the whole mixture. Where a smooth direction
is sampled and the expression tells ``D`` from ``G`` on a surface with both, the type is
drawn with probability proportional to each part's value (mean over RGB) from a hash of
the path's random state (the main random stream is not consumed, so renders without such
a choice are unchanged), and the weight becomes ``f_T / (P_T pdf)``: unbiased per class.

Pruning (``prune=True``, the default; it never changes an image, see the tests): a path
whose state is the DFA's dead state stops; terms no state can accept are not traced
(emission, next-event estimation, the delta lobes' continuation); ``max_depth`` is capped
by the longest accepted path when the language is finite.

An integrator's loop consults the filter at defined points (the "hooks" of
:class:`PathFilter`: which lobes to trace, before emission, before next-event estimation,
after a lobe was sampled, around a camera sample), so that its body still reads as the
physics it computes; without an expression every hook leaves the loop as it was.
"""

from __future__ import annotations

from rtref.core.backend import Bool, Color3f, Float, UInt32, UInt64, dr
from rtref.lpe import DFA, LPE, SYMBOL, join_table

D, G, S, L, E = (SYMBOL[c] for c in "DGSLE")
# Salt of the hash that draws an eye path's smooth lobe type (:meth:`PathFilter.sampled`);
# a choice elsewhere on the same path (a final gather's) uses another, independent salt.
LOBE_SALT = 0x1F3D5B79


def _step_const(dfa: DFA, q: UInt32, sym: int) -> UInt32:
    """``dfa.trans[q][sym]`` as selects (the states that share a target share a test)."""
    targets: dict[int, list[int]] = {}
    for s in sorted(dfa.reachable):
        targets.setdefault(dfa.trans[s][sym], []).append(s)
    if len(targets) == 1:
        return UInt32(next(iter(targets)))
    # The most common target is the default; the others are tested.
    default = max(targets, key=lambda t: len(targets[t]))
    out = UInt32(default)
    for t, states in targets.items():
        if t == default:
            continue
        hit = Bool(False)
        for s in states:
            hit |= q == s
        out = dr.select(hit, t, out)
    return out


def _in_set(q: UInt32, states: set[int], universe: set[int]) -> Bool | bool:
    """``q in states`` for ``q`` known to lie in ``universe``: a Python bool when fixed."""
    states = states & universe
    if not states:
        return False
    if states == universe:
        return True
    small = states if len(states) <= len(universe - states) else universe - states
    hit = Bool(False)
    for s in small:
        hit |= q == s
    return hit if small is states else ~hit


def lowbias_hash(x: UInt32) -> UInt32:
    """An integer hash with good avalanche (C. Wellons' "lowbias32")."""
    x ^= x >> 16
    x *= 0x7FEB352D
    x ^= x >> 15
    x *= 0x846CA68B
    x ^= x >> 16
    return x


def hash_uniform(state, salt: int) -> Float:
    """A uniform in [0, 1) from a random generator's 64-bit state, without advancing it."""
    lo = UInt32(state)
    hi = UInt32(state >> 32)
    h = lowbias_hash(lo ^ lowbias_hash(hi ^ UInt32(salt & 0xFFFFFFFF)))
    return Float(h >> 8) * (1.0 / (1 << 24))


class PathFilter:
    """What one expression asks of an integrator, for the eye side (reversed DFA) and the
    light side (forward DFA). ``lpe=None`` is the whole of light transport (off)."""

    def __init__(self, lpe: LPE | None, effects=None, prune: bool = True):
        self.lpe = lpe
        self.on = lpe is not None
        self.prune = prune
        fx = effects
        self.glossy_lobes = bool(fx and (fx.phong or fx.schlick or any(getattr(fx, k, False)
                                         for k in ("rough", "rough_dielectric",
                                                   "rough_plastic"))))
        if not self.on:
            return
        self.rev, self.fwd = lpe.reverse, lpe.forward
        # Types the expression tells apart at smooth vertices.
        self.split_dg = self.glossy_lobes and not (self.rev.same_moves("D", "G")
                                                   and self.fwd.same_moves("D", "G"))
        self._join = None

    # ---- Eye side (reversed DFA) ----
    def eye_start(self) -> UInt32:
        return UInt32(self.rev.trans[self.rev.start][E]) if self.on else UInt32(0)

    def _states_accepting(self, word: str) -> set[int]:
        return {q for q in self.rev.reachable if self.rev.run(word, q) in self.rev.accept}

    def eye_accepts(self, q: UInt32, word: str):
        """Whether appending ``word`` (e.g. ``"L"``, ``"DL"``) to the eye path is accepted:
        True / False when the same for every state, else a per-lane Bool."""
        if not self.on:
            return True
        return _in_set(q, self._states_accepting(word), set(self.rev.reachable))

    def needs(self, *words: str) -> bool:
        """Whether some state accepts one of ``words`` appended (else prune the term)."""
        if not self.on or not self.prune:
            return True
        return any(self._states_accepting(w) for w in words)

    def eye_step(self, q: UInt32, sym: int) -> UInt32:
        return _step_const(self.rev, q, sym) if self.on else q

    def eye_step_lobe(self, q: UInt32, delta: Bool, glossy: Bool | None) -> UInt32:
        """The state after a sampled vertex: ``S`` for a delta lobe, else ``G`` or ``D``."""
        if not self.on:
            return q
        smooth = self.eye_step(q, D)
        if glossy is not None:
            smooth = dr.select(glossy, self.eye_step(q, G), smooth)
        return dr.select(delta, self.eye_step(q, S), smooth)

    def alive(self, q: UInt32):
        """False for the dead state (nothing accepted can follow): ends the path."""
        if not self.on or not self.prune or self.rev.dead < 0:
            return True
        return q != self.rev.dead

    def uses(self, symbol: str) -> bool:
        """Whether the eye side can continue through a vertex of this type."""
        if not self.on or not self.prune:
            return True
        return self.rev.uses(symbol)

    def max_depth(self, max_depth: int) -> int:
        """``max_depth`` capped by the longest accepted path (segments = vertices - 1)."""
        if not self.on or not self.prune:
            return max_depth
        n = self.rev.longest()
        return max_depth if n is None else max(1, min(max_depth, n - 1))

    # ---- Hooks of an eye path's loop ----
    # The points at which an integrator's loop consults the expression, in loop order:
    # which lobes to trace, before emission, before next-event estimation, after a lobe
    # was sampled, and around the camera sample. Off, each one is the identity.
    def prune_lobes(self, bsdf) -> None:
        """Trace the sampling code of only the lobes some accepted path goes through
        (their ranges on ``u1`` stay, so the other lobes are picked as before)."""
        bsdf.sample_delta = self.uses("S")
        bsdf.sample_smooth = self.uses("D") or self.uses("G")

    def sees_light(self, q: UInt32):
        """Before emission: whether light seen along the ray counts (``L`` appended is
        accepted). True / False when the same for every state, else a per-lane Bool."""
        return self.eye_accepts(q, "L")

    def nee_lobes(self, q: UInt32):
        """Before next-event estimation: the (D, G) masks that split the smooth lobes'
        value by the type this vertex takes when a light is connected to it (None:
        whole). The MIS weights stay those of the whole mixture."""
        return self.smooth_lobes(q, "L")

    def sampled(self, q: UInt32, bsdf, m, ns, wi, bs, cont: Bool, rng,
                salt: int = LOBE_SALT) -> tuple[UInt32, Bool, Color3f]:
        """After a lobe was sampled (``bs``, taken where ``cont``): the state with the
        lobe's type appended, where the path goes on (a dead state ends it), and the
        sample's weight (a smooth direction's type drawn by value where ``D`` and ``G``
        move apart, from a hash of ``rng``'s state and ``salt``, which leaves the random
        stream as it was). Returns (q, cont, weight)."""
        if not self.on:
            return q, cont, bs.weight
        glossy, weight = self.choose_smooth(bsdf, m, ns, wi, bs.wo, bs.weight, bs.pdf,
                                            hash_uniform(rng.state, salt), cont)
        q = dr.select(cont, self.eye_step_lobe(q, bs.delta, glossy), q)
        return q, cont & self.alive(q), weight

    def unrolled(self) -> bool:
        """Whether the accepted language is finite: its paths have at most
        :meth:`max_depth` segments, so the loop can be unrolled and its last segment
        traces emission only (no next-event estimation, no sampling)."""
        return self.on and self.prune and self.rev.longest() is not None

    def begin_sample(self, rng):
        """At the start of a camera sample: the generator's state (see :meth:`end_sample`)."""
        return UInt64(rng.state)

    def end_sample(self, rng, start_state) -> None:
        """At the end of a camera sample: with an expression, ``rng`` is put a fixed
        stride past ``start_state`` (:func:`end_sample`), so that pruned and unpruned
        renders draw the same numbers; without, the stream is left as it is, so a plain
        render's image is the one it was before expressions existed."""
        if self.on:
            end_sample(rng, start_state)

    # ---- Light side (forward DFA) and the join ----
    def light_start(self) -> UInt32:
        return UInt32(self.fwd.trans[self.fwd.start][L]) if self.on else UInt32(0)

    def light_step_lobe(self, p: UInt32, delta: Bool, glossy: Bool | None) -> UInt32:
        if not self.on:
            return p
        smooth = _step_const(self.fwd, p, D)
        if glossy is not None:
            smooth = dr.select(glossy, _step_const(self.fwd, p, G), smooth)
        return dr.select(delta, _step_const(self.fwd, p, S), smooth)

    def light_alive(self, p: UInt32):
        if not self.on or not self.prune or self.fwd.dead < 0:
            return True
        return p != self.fwd.dead

    def photon_states(self, kind: str) -> set[int]:
        """Forward states a stored photon of ``kind`` can carry: ``"direct"`` (no bounce
        before: ``L``), ``"caustic"`` (``L (S|G)+``: a glossy bounce keeps a photon
        caustic where its surface has no diffuse lobe, rtref.photon.trace), ``"indirect"``
        (``L`` then at least one smooth vertex), ``"all"`` (a superset for each kind)."""
        f = self.fwd
        p0 = f.trans[f.start][L]
        # Breadth first over (state, bounced, smooth seen, diffuse seen).
        seen, todo = {(p0, False, False, False)}, [(p0, False, False, False)]
        while todo:
            p, _, smooth, diffuse = todo.pop()
            for sym in (D, G, S):
                t = (f.trans[p][sym], True, smooth or sym != S, diffuse or sym == D)
                if t not in seen:
                    seen.add(t)
                    todo.append(t)
        pick = {"direct": lambda b, sm, d: not b, "caustic": lambda b, sm, d: b and not d,
                "indirect": lambda b, sm, d: sm, "all": lambda b, sm, d: True}[kind]
        return {p for p, b, sm, d in seen if pick(b, sm, d)}

    def joins(self, kind: str = "all", extra: int = 0) -> bool:
        """Whether some photon of ``kind`` can join some eye path at a smooth vertex
        (``extra`` smooth vertices more on the eye side: final gathering, whose rays pass
        mirrors, glass and glossy-only surfaces before the vertex they read), else that
        map need not be read (nor the photons traced)."""
        if not self.on or not self.prune:
            return True
        table = join_table(self.fwd, self.rev)
        trans = self.rev.trans
        qs = {q for q in self.rev.reachable if q != self.rev.dead}
        for i in range(1 + extra):  # the gather vertex (and the final-gather vertex)
            while i and (more := {trans[q][t] for q in qs for t in (S, G)} - qs):
                qs |= more  # the gather ray's chain of delta and glossy bounces
            qs = {trans[q][t] for q in qs for t in (D, G)}
        return any(table[p][q] for p in self.photon_states(kind) for q in qs)

    def join(self, p: UInt32, q: UInt32, active: Bool) -> Bool:
        """Whether a photon in forward state ``p`` and an eye path in reversed state
        ``q`` (after the gather vertex's type) form an accepted path."""
        if not self.on:
            return Bool(True)
        if self._join is None:
            table = join_table(self.fwd, self.rev)
            flat = [int(v) for row in table for v in row]
            self._join = dr.opaque(UInt32, 0, len(flat)) + UInt32(flat)
        idx = p * self.rev.size + q
        return dr.gather(UInt32, self._join, idx, active) != 0

    # ---- The smooth lobes' types ----
    def smooth_lobes(self, q_eye: UInt32, word_after: str):
        """Masks (D, G) for splitting the smooth lobes' value at a vertex whose eye state
        is ``q_eye`` and whose light side is ``word_after`` (``"L"`` for a light)."""
        if not self.on:
            return None
        a_d = self.eye_accepts(q_eye, "D" + word_after)
        a_g = self.eye_accepts(q_eye, "G" + word_after) if self.glossy_lobes else a_d
        return (a_d, a_g)

    def choose_smooth(self, bsdf, m, ns, wi, wo, weight: Color3f, pdf: Float,
                      u: Float, active: Bool):
        """The type of a sampled smooth direction and its weight (see the module
        docstring). Returns (glossy: Bool or None, weight)."""
        if not self.on or not self.glossy_lobes:
            return None, weight
        if not self.split_dg:
            # D and G move alike: any choice gives the same state.
            return Bool(False), weight
        f_d = bsdf.eval(m, ns, wi, wo, active, lobes=(True, False))
        f_g = bsdf.eval(m, ns, wi, wo, active, lobes=(False, True))
        md, mg = dr.mean(f_d), dr.mean(f_g)
        p_g = dr.select(md + mg > 0, mg / dr.maximum(md + mg, 1e-30), 0.0)
        glossy = u < p_g
        inv_pdf = dr.rcp(dr.maximum(pdf, 1e-30))
        mixed = (p_g > 0) & (p_g < 1)
        w = dr.select(glossy, f_g * inv_pdf / dr.maximum(p_g, 1e-30),
                      f_d * inv_pdf / dr.maximum(1.0 - p_g, 1e-30))
        return glossy, dr.select(mixed, w, weight)


# ---- A fixed stride of random numbers per camera sample ----
PCG_MULT = 0x5851F42D4C957F2D  # PCG32's LCG multiplier
STRIDE = 1 << 20  # random numbers reserved per camera path (paths use far fewer)


def _advance_constants(n: int) -> tuple[int, int]:
    """(a, c) with state_n = a state + c inc (mod 2^64): PCG's jump-ahead (O'Neill 2014,
    ``pcg_advance_lcg_64``), for a constant ``n``."""
    mask = (1 << 64) - 1
    acc_mult, acc_plus, cur_mult, cur_plus = 1, 0, PCG_MULT, 1
    while n:
        if n & 1:
            acc_mult = (acc_mult * cur_mult) & mask
            acc_plus = (acc_plus * cur_mult + cur_plus) & mask
        cur_plus = ((cur_mult + 1) * cur_plus) & mask
        cur_mult = (cur_mult * cur_mult) & mask
        n >>= 1
    return acc_mult, acc_plus


_STRIDE_A, _STRIDE_C = _advance_constants(STRIDE)


def end_sample(rng, start_state) -> None:
    """Put ``rng`` ``STRIDE`` numbers past ``start_state`` (its state when the camera path
    began), however many the path drew: the next sample of the lane then draws the same
    numbers whether or not this path was cut short (pruned, ended by a dead DFA state),
    so pruning never changes an image."""
    rng.state = start_state * UInt64(_STRIDE_A) + rng.inc * UInt64(_STRIDE_C)
