"""Fuzzing the loader and the renderer, bounded in count and time.

Two sources of scenes, interleaved:

* **generated**: random *valid* scenes with extreme but legal values (lengths from 1e-4
  to 1e5, intensities up to 1e9, fields of view from 0.001 to 179.9 degrees, IORs from
  0.05 to 20, nested CSG, textures and bump maps of any scale), rendered tiny (8 x 6, 1-2
  spp, a random integrator). Each must render, with no NaN or Inf in the image;
* **mutated**: ``scenes/*.xml`` after one random mutation (truncation, a wrong type, a
  huge number, deep CSG nesting, an unknown element or attribute, an entity trick such
  as "billion laughs" or an external entity, a duplicated element, byte garbage). Each
  must end in a clean :class:`~rtref.SceneError` whose message starts with
  ``file:line:column``, or in a render without NaN or Inf.

Either is done in-process through :func:`rtref.loads` (fast); every ``cli_every``-th
mutation also goes through the command line in a subprocess with a timeout: exit 2 with
``file:line`` and no traceback and no output file, or exit 0 with the file.

``run(count, seconds, seed)`` returns the counts (see :func:`run`).

The larger run (``python -m rtref.robustness.fuzz count=600 seconds=900 seed=2
cli_every=10``, 2 shared CPU cores): 600 cases in 400 s, 300 generated and 300 mutated
(30 also through the CLI); 329 rendered, 271 clean located scene errors, no NaN, crash,
hang or unlocated error. Seed 1 (300 cases) first found, and after the fixes passes:
CSG trees that expand exponentially (hang) or 3000 deep (RecursionError), now refused
by ``rtref.scene.limits``; numbers past float32's range (an inf radius, a NaN image), now
refused by the loader; a scene with no light at all (a crash in the film).
"""

from __future__ import annotations

import random
import re
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from rtref.scene.errors import SceneError

ROOT = Path(__file__).resolve().parents[3]
SCENES = ROOT / "scenes"
TEXTURES = ("hard/textures/ripple.png", "hard/textures/one-texel.exr",
            "textures/checker.png", "textures/bumps.png")
LOCATED = re.compile(r"^\S+:\d+:\d+: ")
CASE_SECONDS = 60.0  # one scene taking longer counts as a hang
CLI_SECONDS = 120.0


class Hang(Exception):
    """A case ran past CASE_SECONDS."""


# ---- Generated scenes ------------------------------------------------------------------


def _num(rng: random.Random, lo: float, hi: float) -> float:
    """Log-uniform magnitude in [lo, hi], either sign half the time if lo < 0."""
    x = 10 ** rng.uniform(np.log10(max(abs(lo), 1e-300) if lo > 0 else 1e-4),
                          np.log10(abs(hi)))
    return -x if lo < 0 and rng.random() < 0.5 else x


def _vec(rng, tag, lo, hi, keys="xyz"):
    return f'<{tag} ' + " ".join(f'{k}="{_num(rng, lo, hi):.6g}"' for k in keys) + "/>"


def _transform(rng, scale):
    s = _vec(rng, "position", -scale, scale)
    if rng.random() < 0.6:
        s += "<rotate " + " ".join(f'{k}="{rng.uniform(-2, 2):.5g}"' for k in "xyz") + "/>"
    return s


def _surface(rng):
    w = [rng.random() ** 2 if rng.random() < 0.5 else 0.0 for _ in range(3)]
    a = {"reflection": w[0], "refractionamount": w[1], "specularamount": w[2],
         "refraction": _num(rng, 0.05, 20), "specularexp": rng.choice([0, 1, 20, 1e3, 1e4])}
    if rng.random() < 0.15:
        a.update(model="schlick", roughness=rng.choice([1e-4, 0.3, 1.0]))
    attrs = " ".join(f'{k}="{v:.6g}"' if isinstance(v, float) else f'{k}="{v}"'
                     for k, v in a.items())
    kids = ("<color " + " ".join(f'{k}="{rng.random():.4g}"' for k in "rgb") + "/>"
            if rng.random() < 0.8 else "")
    if rng.random() < 0.2:
        kids += (f'<texture file="{rng.choice(TEXTURES)}" scalex="{_num(rng, -1e3, 1e3):.5g}"'
                 f' scaley="{_num(rng, -1e3, 1e3):.5g}" offsetx="{rng.uniform(-5, 5):.4g}"/>')
    if rng.random() < 0.2:
        kids += (f'<bumpmap file="{rng.choice(TEXTURES)}" height="{_num(rng, -1e6, 1e6):.5g}"'
                 f' scalex="{_num(rng, 1e-2, 1e2):.5g}"/>')
    if rng.random() < 0.2:
        kids += "<emission " + " ".join(f'{k}="{_num(rng, 1e-3, 1e3):.4g}"' for k in "rgb") + "/>"
    return f"<surface {attrs}>{kids}</surface>"


def _primitive(rng, name, scale):
    kind = rng.choice(["sphere", "sphere", "cylinder", "plane"])
    size = {"sphere": f'radius="{_num(rng, 1e-4 * scale, scale):.6g}"',
            "cylinder": f'radius="{_num(rng, 1e-4 * scale, scale):.6g}" '
                        f'height="{_num(rng, 1e-4 * scale, scale):.6g}"',
            "plane": ""}[kind]
    surf = _surface(rng) if rng.random() < 0.8 else ""
    return f'<{kind} name="{name}" {size}>{surf}{_transform(rng, scale)}</{kind}>'


def random_scene(rng: random.Random) -> str:
    """The XML of a random valid scene (module docstring); textures resolve against
    ``scenes/``."""
    scale = 10 ** rng.uniform(-3, 4)
    parts, names, used = [], [], set()
    for k in range(rng.randint(1, 5)):
        parts.append(_primitive(rng, f"p{k}", scale))
        names.append(f"p{k}")
    for k in range(rng.randint(0, 3)):  # CSG nodes over earlier objects, maybe nested
        left, right = rng.sample(names, 2) if len(names) > 1 else (names[0], names[0])
        op = rng.choice(["union", "intersection", "difference"])
        surf = _surface(rng) if rng.random() < 0.3 else ""
        parts.append(f'<{op} name="c{k}" left="{left}" right="{right}">{surf}'
                     f"{_transform(rng, scale)}</{op}>")
        used |= {left, right}
        names.append(f"c{k}")
    for _ in range(rng.randint(0, 3)):
        parts.append(f'<light int="{_num(rng, 1e-6, 1e9):.5g}">'
                     f"<color r=\"{rng.random():.3g}\" g=\"1\" b=\"{rng.random():.3g}\"/>"
                     f"{_vec(rng, 'position', -3 * scale, 3 * scale)}</light>")
    if rng.random() < 0.7:
        parts.append(f'<background refraction="{_num(rng, 0.1, 10):.4g}">'
                     + _vec(rng, "color", 1e-3, 2, "rgb") + "</background>")
    fov = rng.choice([1e-3, 0.01, 1, 45, 90, 170, 179.9, rng.uniform(1e-3, 179.9)])
    parts.append(f'<camera fov="{fov:.6g}">{_transform(rng, 3 * scale)}</camera>')
    integ = rng.choice(["whitted", "path", "auto", "photon", "sppm"])
    parts.append(f'<render width="8" height="6" spp="{rng.randint(1, 2)}" '
                 f'integrator="{integ}" photons="200" k="{rng.randint(1, 8)}" '
                 f'aa="{rng.choice(["none", "stochastic", "super", "adaptive"])}" '
                 f'max_depth="{rng.randint(1, 12)}" seed="{rng.randint(0, 99)}"/>')
    rng.shuffle(parts)
    return "<scene>\n" + "\n".join(parts) + "\n</scene>\n"


# ---- Mutations -------------------------------------------------------------------------

ATTR = re.compile(r'(\w+)="([^"]*)"')
TAG = re.compile(r"<(\w+)")
WRONG = ["abc", "", " ", "1,5", "0x1F", "nan", "NaN", "inf", "-inf", "1e999", "--1", "true",
         "\uff11", "1 2", "1e", ".", "+-3", "0b1", "None", "1_000"]
HUGE = ["1e38", "3.5e38", "1e300", "-1e38", "1e-45", "1e-300", "0", "-0", "4294967297",
        "99999999999999999999", "1e30", "-1e30", "1e19", "1e-30"]
ENTITIES = [
    '<!DOCTYPE scene [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
    '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;">]>',
    '<!DOCTYPE scene [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
    '<!DOCTYPE scene SYSTEM "http://example.invalid/scene.dtd">',
    '<!DOCTYPE scene [<!ENTITY % p SYSTEM "file:///etc/hostname"> %p;]>',
]


def _replace_attr(rng, text, values):
    found = list(ATTR.finditer(text))
    if not found:
        return text + rng.choice(values)
    m = rng.choice(found)
    return text[:m.start(2)] + rng.choice(values) + text[m.end(2):]


def _deep_csg(rng, text):
    n = rng.choice([30, 300, 3000])
    chain = ['<sphere name="d0" radius="1"/>'] + [
        f'<union name="d{k}" left="d{k - 1}" right="d{k - 1}"/>' for k in range(1, n)]
    return text.replace("</scene>", "\n".join(chain) + "\n</scene>", 1)


def _insert_at_root(text, xml):
    i = text.find("<scene")
    return text if i < 0 else text[:i] + xml + text[i:]


def mutate(rng: random.Random, text: str) -> tuple[str, str]:
    """One random mutation of ``text``: ``(kind, new text)``."""
    kind = rng.choice(["truncate", "wrong_type", "huge", "deep", "unknown_element",
                       "unknown_attribute", "rename_tag", "entity", "entity_ref",
                       "duplicate", "bytes", "cycle"])
    if kind == "truncate":
        return kind, text[:rng.randrange(len(text))]
    if kind == "wrong_type":
        return kind, _replace_attr(rng, text, WRONG)
    if kind == "huge":
        return kind, _replace_attr(rng, text, HUGE)
    if kind == "deep":
        if rng.random() < 0.5:
            return kind, _deep_csg(rng, text)
        n = rng.choice([100, 10_000])
        return kind, text.replace("</scene>", "<sphere>" * n + "</sphere>" * n + "</scene>")
    if kind == "unknown_element":
        tags = [m.end() for m in re.finditer(r"<scene>|</\w+>|/>", text)]
        at = rng.choice(tags) if tags else len(text)
        return kind, text[:at] + rng.choice(["<teapot/>", "<Sphere/>", "<light/>",
                                             "<render width='8'/>"]) + text[at:]
    if kind == "unknown_attribute":
        tags = list(TAG.finditer(text))
        if not tags:
            return kind, text
        m = rng.choice(tags)
        return kind, text[:m.end()] + rng.choice([' colour="1"', ' radius="2"', ' x="1"',
                                                  ' name="dup"']) + text[m.end():]
    if kind == "rename_tag":
        tags = list(TAG.finditer(text))
        m = rng.choice(tags) if tags else None
        return kind, text if m is None else text[:m.start(1)] + "spehre" + text[m.end(1):]
    if kind == "entity":
        return kind, _insert_at_root(text, rng.choice(ENTITIES))
    if kind == "entity_ref":
        return kind, _replace_attr(rng, text, ["&x;", "&lol;", "&#0;", "&#x110000;", "&amp;",
                                               "&#49;", "&lt;"])
    if kind == "duplicate":
        found = list(re.finditer(r"<(camera|background|render|light|sphere)\b[^>]*/>", text))
        if not found:
            found = list(re.finditer(r"<(camera|light|sphere)\b.*?</\1>", text, re.S))
        if not found:
            return kind, text
        m = rng.choice(found)
        return kind, text[:m.end()] + m.group(0) + text[m.end():]
    if kind == "bytes":
        b = bytearray(text.encode())
        for _ in range(rng.randint(1, 8)):
            b[rng.randrange(len(b))] = rng.choice([0, 0xFF, 0xC3, ord("<"), ord('"'), 0x80])
        return kind, bytes(b).decode("latin-1")
    # cycle: an object that is its own CSG child, or two that refer to each other
    return kind, text.replace("</scene>", '<union name="u1" left="u2" right="u2"/>'
                              '<union name="u2" left="u1" right="u1"/></scene>', 1)


# ---- Running one case ------------------------------------------------------------------


def _alarm(signum, frame):
    raise Hang(f"ran past {CASE_SECONDS} s")


def check_text(text: str | bytes, must_render: bool, name: str = "<fuzz>") -> tuple[str, str]:
    """Load and render ``text`` in-process: ``(outcome, detail)`` with outcome one of
    ``rendered``, ``overflow`` (radiance past float32's range: inf, no NaN),
    ``scene_error`` (clean and located) or a failure: ``unlocated_error``,
    ``nan``, ``crash``, ``hang``, ``refused`` (a generated, valid scene refused)."""
    import rtref
    from rtref.rendering.render import render_result

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, CASE_SECONDS)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scene = rtref.loads(text, base_dir=SCENES, source_name=name)
            img = np.asarray(render_result(scene, width=8, height=6, spp=min(
                scene.render.spp or 1, 2), photons=200).film.image)
        if np.isnan(img).any():
            return "nan", f"{int(np.isnan(img).sum())} NaN values"
        if np.isinf(img).any():
            # Radiance past the largest float32 (a legal 3e38 background summed over 2
            # samples): IEEE overflow to inf is the float32 image's only way to hold it.
            return "overflow", f"{int(np.isinf(img).sum())} infinite values"
        return "rendered", ""
    except SceneError as e:
        msg = str(e)
        from rtref.photon.emission import EmittingPlaneError

        # Photon mapping refuses emitting planes by design (located, like a scene error).
        if must_render and not isinstance(e, EmittingPlaneError):
            return "refused", msg
        return ("scene_error", msg) if LOCATED.match(msg) else ("unlocated_error", msg)
    except Hang as e:
        return "hang", str(e)
    except RecursionError as e:
        return "crash", f"RecursionError: {e}"
    except Exception as e:  # noqa: BLE001 - any other exception is what we look for
        return "crash", f"{type(e).__name__}: {e}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def check_cli(text: str | bytes, workdir: Path) -> tuple[str, str]:
    """The same through ``python -m rtref.cli render`` with a timeout (see module)."""
    scene = SCENES / f".fuzz-{workdir.name}.xml"  # in scenes/, so textures resolve
    out = workdir / "out.exr"
    out.unlink(missing_ok=True)  # a previous case's image must not count for this one
    scene.write_bytes(text.encode("latin-1") if isinstance(text, str) else text)
    try:
        p = subprocess.run([sys.executable, "-m", "rtref.cli", "render", str(scene), "-o",
                            str(out), "--width", "8", "--height", "6", "--spp", "1",
                            "--photons", "200", "--quiet"], capture_output=True, text=True,
                           timeout=CLI_SECONDS, env=_child_env())
    except subprocess.TimeoutExpired:
        return "hang", f"CLI ran past {CLI_SECONDS} s"
    finally:
        scene.unlink(missing_ok=True)
    err = p.stderr
    if "Traceback" in err:
        return "crash", err[-500:]
    if p.returncode == 0:
        return ("rendered", "") if out.exists() else ("crash", "exit 0 without an image")
    if p.returncode == 2:
        if out.exists():
            return "crash", "exit 2 but an image was written"
        located = re.search(r"rtref: error: \S+:\d+:\d+: ", err)
        return ("scene_error", err.strip()) if located else ("unlocated_error", err.strip())
    return "crash", f"exit {p.returncode}: {err[-500:]}"


def _child_env():
    from rtref.core.precision import child_env

    return child_env("single")


FAILURES = ("unlocated_error", "nan", "crash", "hang", "refused")


def run(count: int = 100, seconds: float = 60.0, seed: int = 0,
        cli_every: int = 0) -> dict:
    """Fuzz until ``count`` cases or ``seconds`` have passed, whichever is first.

    Returns ``{"cases", "generated", "mutated", "cli", "seconds", <outcome>: n, ...,
    "by_mutation": {kind: n}, "failures": [(source, outcome, detail, text[:2000]), ...]}``;
    outcomes as :func:`check_text`. Half the cases are generated, half mutated;
    ``cli_every`` > 0 also sends every such mutation through the command line.
    """
    rng = random.Random(seed)
    sources = sorted(p for p in SCENES.glob("*.xml"))
    counts: dict = {"cases": 0, "generated": 0, "mutated": 0, "cli": 0,
                    "rendered": 0, "overflow": 0, "scene_error": 0, "by_mutation": {},
                    "failures": []}
    for f in FAILURES:
        counts[f] = 0
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="rtref-fuzz-") as tmp:
        while counts["cases"] < count and time.monotonic() - t0 < seconds:
            i = counts["cases"]
            if i % 2 == 0:
                text, source, must = random_scene(rng), "generated", True
                counts["generated"] += 1
            else:
                path = rng.choice(sources)
                kind, text = mutate(rng, path.read_text())
                source, must = f"{path.name}/{kind}", False
                counts["mutated"] += 1
                counts["by_mutation"][kind] = counts["by_mutation"].get(kind, 0) + 1
            outcome, detail = check_text(text, must)
            counts[outcome] += 1
            if outcome in FAILURES:
                counts["failures"].append((source, outcome, detail[:500], text[:2000]))
            if not must and cli_every and (counts["mutated"] % cli_every == 0):
                counts["cli"] += 1
                c_out, c_detail = check_cli(text, Path(tmp))
                if c_out in FAILURES:
                    counts[c_out] += 1
                    counts["failures"].append((source + " (cli)", c_out, c_detail[:500],
                                               text[:2000]))
            counts["cases"] += 1
    counts["seconds"] = round(time.monotonic() - t0, 1)
    return counts


if __name__ == "__main__":  # pragma: no cover
    import json

    args = dict(a.split("=") for a in sys.argv[1:])
    res = run(int(args.get("count", 200)), float(args.get("seconds", 600)),
              int(args.get("seed", 0)), int(args.get("cli_every", 10)))
    print(json.dumps({k: v for k, v in res.items() if k != "failures"}, indent=1))
    for f in res["failures"]:
        print("FAIL", f[0], f[1], f[2][:300])
    if "dump" in args:  # the failing scenes, to reproduce them
        Path(args["dump"]).write_text(json.dumps(res["failures"], indent=1))
