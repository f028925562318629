"""Light path expressions: the appendix C grammar, the DFAs (against Python's ``re``), the
join table of photon and eye states, and the path classes of scenes and integrators."""

from __future__ import annotations

import itertools
import random
import re
from dataclasses import replace

import pytest

from rtref.device.effects import Effects
from rtref.lpe import (
    ALPHABET,
    LPEError,
    compile_lpe,
    join_table,
    to_python_regex,
)
from rtref.lpe.classes import check_integrator, choose, coverage
from rtref.scene import SceneError

# Every construct of the grammar, alone and combined.
EXPRESSIONS = [
    "LDE", "LS+DE", "L(S|D)*E", "LD?S*E", "L[DS]*E", "L.*E", "L[^S]E", "L[D-L]E",
    "L\\DE", "(D*)+", "L(D|G)(S|D)*D?E", "LE|LDE|LS+E", "L((S|D)G)+E", "L[^DG]*E",
    "L(S(D|G)?)*E", "L . * E", "[LE]+", "L[DGS]?[DGS]?E", "(LD|LS)(E|SE)", ".",
    "L(S|G)+(D|E)?E*", "LS*D[DS]*DE",
]


@pytest.mark.parametrize("expr", EXPRESSIONS)
def test_dfa_matches_python_re(expr):
    """Acceptance of the forward DFA, and of the reversed one on reversed words, equals
    ``re.fullmatch`` on random words over the alphabet (fixed seed, 3000 words) and on
    every word up to length 5."""
    lpe = compile_lpe(expr)
    pattern = re.compile(to_python_regex(expr))
    rng = random.Random(1234)
    words = ["".join(rng.choice(ALPHABET) for _ in range(rng.randint(0, 12)))
             for _ in range(3000)]
    words += ["".join(w) for n in range(6) for w in itertools.product(ALPHABET, repeat=n)]
    for w in words:
        want = pattern.fullmatch(w) is not None
        assert lpe.forward.matches(w) == want, (expr, w)
        assert lpe.reverse.matches(w[::-1]) == want, (expr, w)


def test_minimal_and_dead_state():
    lpe = compile_lpe("LDE")
    # States: start, after L, after LD, accept, dead.
    assert lpe.forward.size == 5
    assert lpe.forward.dead >= 0
    assert lpe.forward.longest() == 3
    assert compile_lpe("LS+DE").forward.longest() is None
    # Equivalent expressions compile to the same minimal DFA.
    assert compile_lpe("L(S|D)*E").forward == compile_lpe("L[DS]*E").forward
    assert compile_lpe("L(D*)*E").forward == compile_lpe("LD*E").forward
    # An expression without E at the end accepts no path of a renderer but is legal.
    assert compile_lpe("LD").forward.matches("LD")


def test_classes_and_ranges():
    assert compile_lpe("L[^S]E").matches("LGE") and not compile_lpe("L[^S]E").matches("LSE")
    # Ranges go by ASCII over the alphabet: D E G L.
    rng = compile_lpe("L[D-L]E")
    assert [c for c in ALPHABET if rng.matches(f"L{c}E")] == ["L", "D", "G", "E"]
    assert compile_lpe("L.E").matches("LSE")
    # D does not match a glossy vertex.
    assert not compile_lpe("LDE").matches("LGE")


@pytest.mark.parametrize("expr, column", [
    ("", 1), ("LX", 2), ("L(D", 4), ("LD)", 3), ("L**", 3), ("L[]", 3), ("[^LDGSE]", 1),
    ("L|", 3), ("*L", 1), ("L[S-D]E", 3), ("()", 2), ("L(|D)E", 3), ("ld", 1),
    ("L\\", 2), ("L[DS", 5), ("LD?+E", 4),
])
def test_malformed_rejected_with_column(expr, column):
    with pytest.raises(LPEError, match=f"at column {column}:"):
        compile_lpe(expr)
    assert issubclass(LPEError, SceneError)


def test_join_table_against_brute_force():
    """T[p][q] is True iff the light word u (forward DFA in p) and the eye word v (read
    from E, reversed DFA in q) form an accepted path u + reversed(v): checked on 20000
    random pairs per expression (fixed seed), and every short pair."""
    rng = random.Random(99)
    short = ["".join(w) for n in range(4) for w in itertools.product(ALPHABET, repeat=n)]
    for expr in ["LS+DE", "L(S|D)*E", "LDE", "LD(D|S)+E", "L(S|G)+DS*E", "LS*D[DS]*DE"]:
        lpe = compile_lpe(expr)
        fwd, rev = lpe.forward, lpe.reverse
        table = join_table(fwd, rev)
        pairs = [("L" + "".join(rng.choice("DGS") for _ in range(rng.randint(0, 6))),
                  "E" + "".join(rng.choice("DGS") for _ in range(rng.randint(0, 6))))
                 for _ in range(20000)]
        pairs += [(u, v) for u in short for v in short]
        for u, v in pairs:
            assert table[fwd.run(u)][rev.run(v)] == fwd.matches(u + v[::-1]), (expr, u, v)


FX = Effects(shapes=(("plane", 2), ("sphere", 1)), diffuse=True, phong=False, mirror=True,
             dielectric=False, textures=False, bumpmaps=False, csg=False, point_lights=1,
             emitters=False, background=False)


def test_integrator_classes():
    caustic = compile_lpe("LS+DE")
    assert coverage(caustic, "path", FX) == (False, True)
    assert coverage(caustic, "photon", FX) == (True, False)
    with pytest.raises(SceneError, match="cannot sample a point light.*--integrator photon"):
        check_integrator(caustic, "path", FX)
    with pytest.warns(Warning, match="some of these paths are missing"):
        check_integrator(compile_lpe("L(S|D)*E"), "path", FX)
    # With an area light the path tracer computes caustics too.
    area = replace(FX, emitters=True, point_lights=0)
    assert coverage(caustic, "path", area) == (True, False)
    assert coverage(compile_lpe("LDDE"), "whitted", FX) == (False, True)


def test_auto_picks_from_path_classes():
    name, why = choose(FX, None)
    assert name == "photon" and "caustic" in why
    assert choose(replace(FX, mirror=False), None)[0] == "whitted"
    assert choose(FX, compile_lpe("LDS*E"))[0] == "whitted"
    assert choose(FX, compile_lpe("LDDE"))[0] == "path"
    assert choose(FX, compile_lpe("LS+DE"))[0] == "photon"
    assert choose(replace(FX, emitters=True), None)[0] == "path"
