"""The hard-case suite: ``scenes/hard/*.xml``, each rendered in float32 and float64.

Every case is checked for

* **finiteness**: no NaN or Inf in either image;
* **float32 against float64**: the same computation in both precisions
  (:mod:`rtref.core.precision`). Whitted with ``--aa none`` is deterministic, so the images
  must agree pixel by pixel within ``(TOL_ULPS + KAPPA_ULPS * kappa) * ULP32`` of the
  image's peak. ``TOL_ULPS = 512`` bounds the rounding of a path's arithmetic (up to 8
  segments, each a few dozen operations of one rounding apiece); ``kappa`` is the case's
  condition number, the scene's coordinate magnitude over its feature size (10^4 for a
  unit sphere 10^4 units away), and ``KAPPA_ULPS = 8`` the half-ULP roundings of a
  position of that magnitude that reach a hit point (origin, distance, product, sum):
  no formulation can do better than the float32 *representation* of the hit. A pixel
  whose centre lies within rounding of a discontinuity (a silhouette, a shadow edge, a
  TIR boundary) may take the other side;
  such *flips* are allowed only on the float64 image's edges and in at most
  ``FLIP_SHARE`` of the pixels. Monte Carlo cases (``statistical``) are compared by a
  z-test on 4 x 4 pixel blocks, ``|a - b| / sqrt(var_a + var_b) <= Z_MAX``, conservative
  for these
  renders because both precisions draw the same samples (:mod:`rtref.core.backend`);
* a **reference** where one exists: another scene's float32 image (``same_as``: scale
  invariance, glass that must vanish, a texture that must equal its colour) or an
  independent NumPy float64 value (``analytic``, :mod:`rtref.robustness.analytic`),
  both with the same rule.

``run(quick=True)`` returns one dict per case: ``name``, ``verdict`` (``pass`` or
``fail``), ``f32_vs_f64_error`` (largest difference over the peak, or for Monte Carlo the
largest z), ``power_80`` (per comparison, the image-wide relative error it finds with
probability at least 80 %: for sure past a deterministic tolerance) and ``notes``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rtref.core import precision
from rtref.robustness import analytic

HARD_DIR = Path(__file__).resolve().parents[3] / "scenes" / "hard"
ULP32 = 2.0**-24
TOL_ULPS = 512
KAPPA_ULPS = 8
FLIP_SHARE = 0.005
BLOCK = 4  # Monte Carlo cases are compared on 4 x 4 pixel means (z_compare)
Z_MAX = 4.5  # per block and channel: P(|z| > 4.5) = 6.8e-6, 1e-3 for 144 values
_Z_POWER = 0.8416  # the normal's 80 % quantile: a shift of Z_MAX + it is found 80 %


@dataclass(frozen=True)
class Case:
    name: str
    what: str
    kappa: float = 1.0  # condition number (see the module docstring)
    same_as: str | None = None  # scene (stem in scenes/hard) whose image this must equal
    analytic: str | None = None  # reference function in REFERENCES
    abs_tol: float = 0.0  # extra absolute tolerance of the reference, with its reason
    statistical: bool = False


def _inside_glass(scene, W, H):
    f0 = ((1.5 - 1) / (1.5 + 1)) ** 2
    return np.full((H, W, 3), 2.25 * (1 - f0) * (1 + f0 + f0 * f0))


def _tir(scene, W, H):
    _, d = analytic.camera_rays(scene, W, H)
    cos_i = d[..., 2]  # inside the glass, looking up at the plane z = 0
    F = analytic.fresnel(cos_i, 1 / 1.5)
    return np.repeat((F + 2.25 * (1 - F))[..., None], 3, -1)


def _integrating_sphere(scene, W, H):
    rho = scene.objects[0].surface.color[0]
    R, light = scene.objects[0].radius, scene.lights[0]
    Phi, A = 4 * np.pi * light.intensity, 4 * np.pi * R * R
    return analytic.lambert(scene, W, H) + rho * rho * Phi / (np.pi * A * (1 - rho))


def _black(scene, W, H):
    return np.zeros((H, W, 3))


REFERENCES = {"lambert": analytic.lambert, "inside_glass": _inside_glass, "tir": _tir,
              "black": _black, "integrating_sphere": _integrating_sphere}

CASES = [
    Case("far-sphere", "unit sphere 1e4 away, 0.01-degree fov", 1e4, analytic="lambert"),
    Case("far-sphere-small", "far-sphere scaled by 1e-3", 1e4, "far-sphere", "lambert"),
    Case("far-sphere-large", "far-sphere scaled by 1e3", 1e4, "far-sphere", "lambert"),
    Case("wide-fov-179", "179-degree fov inside a lit sphere", 1.0, analytic="lambert"),
    Case("grazing-floor", "floor lit and seen at grazing angles", 1e3, analytic="lambert"),
    Case("floor-leak", "solid on the floor, light 2 cm above", 1.0, analytic="lambert"),
    Case("tangent", "rays tangent to a sphere and a cylinder", 1.0, analytic="lambert"),
    Case("inside-glass", "camera inside a glass sphere", 1.0, analytic="inside_glass"),
    # Whitted drops a branch below importance 1e-3: near the critical angle the
    # transmitted one (2.25 (1 - F) < 1e-3), so the reference holds to 1e-3 there.
    Case("tir", "TIR just above and below the critical angle", 1.0, analytic="tir",
         abs_tol=1e-3),
    Case("glass-ior1", "glass of index 1.0 must vanish (path)", 1.0, "glass-ior1-without",
         statistical=True),
    Case("integrating-sphere", "path tracer, closed diffuse sphere, 179-degree fov", 1.0,
         analytic="integrating_sphere", statistical=True),
    Case("csg-coincident", "coincident and touching CSG faces", 1.0, "csg-coincident-ref"),
    Case("csg-sliver", "CSG slivers 1e-3 thick", 1e3),
    Case("light-on-surface", "point light on the floor", 1.0, analytic="lambert"),
    Case("light-in-solid", "point light inside an opaque sphere", 1.0, analytic="black"),
    Case("texture-1x1", "1x1 texture equals its colour", 1.0, "texture-1x1-ref"),
    Case("bump-huge", "bump height 1e6", 1.0),
    Case("bump-tiny", "bump height 1e-6 equals no bump map", 1.0, "bump-ref"),
]


def _options(scene, quick: bool) -> dict:
    if quick or scene.render.integrator != "path":
        return {}
    return {"spp": 4 * (scene.render.spp or 16)}


def render_cases(stems: list[str], quick: bool = True) -> dict[str, tuple]:
    """Render ``scenes/hard/<stem>.xml`` for each stem in this process's precision:
    ``{stem: (image, variance, spp)}``, the arrays as float64 NumPy arrays. Called through
    :func:`rtref.core.precision.call_in`."""
    from rtref import load
    from rtref.rendering.render import render_result

    out = {}
    for stem in stems:
        scene = load(HARD_DIR / f"{stem}.xml")
        film = render_result(scene, **_options(scene, quick)).film
        out[stem] = (np.asarray(film.image, np.float64), np.asarray(film.variance, np.float64),
                     film.spp)
    return out


def _edges(img: np.ndarray, peak: float) -> np.ndarray:
    """Pixels next to a discontinuity of ``img``: a 4-neighbour differs by more than 5%
    of the peak (dilated by one pixel)."""
    y = np.abs(img).max(-1)
    e = np.zeros(y.shape, bool)
    jump = 0.05 * peak
    dx, dy = np.abs(np.diff(y, axis=1)) > jump, np.abs(np.diff(y, axis=0)) > jump
    e[:, 1:] |= dx
    e[:, :-1] |= dx
    e[1:, :] |= dy
    e[:-1, :] |= dy
    return e


def compare(test: np.ndarray, ref: np.ndarray, tol: float, abs_tol: float = 0.0) -> dict:
    """The deterministic rule of the module docstring: ``{"error", "flips", "ok"}``;
    ``flips`` are the reference's edge pixels past the tolerance, ``error`` the largest
    difference over the peak of all other pixels (edge pixels within it included),
    ``power`` the smallest image-wide relative error that fails for sure (None for a
    black reference: no relative error to speak of)."""
    peak = max(float(np.abs(ref).max()), 1e-30)
    diff = np.abs(test - ref).max(-1)
    bad = diff > tol * peak + abs_tol
    edges = _edges(ref, peak)
    flips = bad & edges
    most = max(1, FLIP_SHARE * diff.size)  # edge pixels allowed past the tolerance
    allowed = int(flips.sum()) <= most
    rest = np.where(flips, 0.0, diff)
    # An image-wide error fails once it moves the brightest non-edge pixel, or more
    # edge pixels than allowed, past the tolerance.
    value = np.abs(ref).max(-1)
    on_edges = np.sort(value[edges])[::-1]
    first = max(float(value[~edges].max(initial=0.0)),
                float(on_edges[int(most)]) if on_edges.size > most else 0.0)
    power = (tol * peak + abs_tol) / first if first > 0 else None
    return {"error": float(rest.max() / peak), "flips": int(flips.sum()),
            "ok": bool(allowed and not (bad & ~flips).any()), "power": power}


def _blocks(x: np.ndarray, k: int) -> np.ndarray:
    H, W = (x.shape[0] // k) * k, (x.shape[1] // k) * k
    return x[:H, :W].reshape(H // k, k, W // k, k, -1).mean(axis=(1, 3))


def z_compare(a, va, b, vb, n: int = 1) -> dict:
    """The Monte Carlo rule on ``BLOCK x BLOCK`` pixel means: ``{"error": max z, "ok"}``.

    Per pixel, the path tracer's estimates are heavy-tailed where light arrives only by
    rare BSDF-sampled paths (through the index-1 glass, whose shadow rays are blocked):
    at 128 spp a pixel that drew none of them has a mean and a sample variance both too
    small, and a per-pixel z-test fails on a correct render (z = -10.5 on one floor
    pixel of glass-ior1). A block's mean averages 16 pixels' samples, so its variance
    estimate holds.

    A noiseless block (the background) has no variance, only float32 rounding: the
    film sums a pixel's ``n`` samples, whose rounding errors add up like a random walk
    to about ``sqrt(n)`` ULPs of the value (glass-ior1 at 512 spp: 8 ULPs of its
    background, against a floor of one ULP before, z = 6.8). The rounding floor of a
    block mean's standard deviation is ``sqrt(n)`` float32 ULPs of the peak.

    ``power``: the image-wide relative error found with probability at least 80 %, by
    the block whose mean is largest against its standard deviation (None for a black
    reference).
    """
    peak = max(float(np.abs(b).max()), 1e-30)
    k2 = BLOCK * BLOCK
    diff = _blocks(a, BLOCK) - _blocks(b, BLOCK)
    var = (_blocks(va, BLOCK) + _blocks(vb, BLOCK)) / k2  # variance of a block's mean
    sd = np.sqrt(var + n * (ULP32 * peak) ** 2)
    z = np.abs(diff) / sd
    snr = float((np.abs(_blocks(b, BLOCK)) / sd).max())
    power = (Z_MAX + _Z_POWER) / snr if snr > 0 else None
    return {"error": float(z.max()), "ok": bool(z.max() <= Z_MAX), "power": power}


def _check(case: Case, r32, r64, partner32, scene) -> dict:
    (a, va, n), (b, vb, _) = r32, r64
    notes = []
    finite = bool(np.isfinite(a).all() and np.isfinite(b).all())
    notes.append("finite" if finite else "NaN/Inf found")
    ok = finite
    tol = (TOL_ULPS + KAPPA_ULPS * case.kappa) * ULP32
    if case.statistical:
        c = z_compare(a, va, b, vb, n)
        notes.append(f"f32/f64 max z {c['error']:.2f} (<= {Z_MAX})")
    else:
        c = compare(a, b, tol)
        notes.append(f"f32/f64 {c['error']:.2e} (tol {tol:.1e}, {c['flips']} flips)")
    error, ok = c["error"], ok and c["ok"]
    power = {"float64": c["power"]}
    if case.same_as is not None:
        p, vp, _ = partner32
        s = z_compare(a, va, p, vp, n) if case.statistical else compare(a, p, tol)
        notes.append(f"vs {case.same_as}: {s['error']:.2e}" + ("" if case.statistical else
                                                                f" ({s['flips']} flips)"))
        ok = ok and s["ok"]
        power[case.same_as] = s["power"]
    if case.analytic is not None:
        H, W = a.shape[:2]
        ref = REFERENCES[case.analytic](scene, W, H)
        if case.statistical:
            s = z_compare(a, va, ref, np.zeros_like(ref), n)
            notes.append(f"vs analytic {case.analytic}: max z {s['error']:.2f}")
        else:
            s = compare(a, ref, tol, case.abs_tol)
            notes.append(f"vs analytic {case.analytic}: {s['error']:.2e} "
                         f"({s['flips']} flips)")
        ok = ok and s["ok"]
        power["analytic"] = s["power"]
    return {"name": case.name, "verdict": "pass" if ok else "fail",
            "f32_vs_f64_error": error, "power_80": power, "notes": "; ".join(notes)}


def run(quick: bool = True, cases: list[Case] | None = None) -> list[dict]:
    """Render every case in float32 and float64 and check it (module docstring)."""
    from rtref import load

    cases = CASES if cases is None else cases
    stems = [c.name for c in cases]
    partners = sorted({c.same_as for c in cases if c.same_as} - set(stems))
    r32 = precision.call_in("single", "rtref.robustness.hard_cases:render_cases",
                            stems + partners, quick)
    r64 = precision.call_in("double", "rtref.robustness.hard_cases:render_cases", stems,
                            quick)
    out = []
    for case in cases:
        scene = load(HARD_DIR / f"{case.name}.xml")
        partner = r32[case.same_as] if case.same_as else None
        out.append(_check(case, r32[case.name], r64[case.name], partner, scene))
    return out


def table(results: list[dict]) -> str:
    """The results as a Markdown table (for the validation report)."""
    rows = ["| case | verdict | f32 vs f64 | notes |", "|---|---|---|---|"]
    rows += [f"| {r['name']} | {r['verdict']} | {r['f32_vs_f64_error']:.2e} | {r['notes']} |"
             for r in results]
    return "\n".join(rows)


if __name__ == "__main__":  # pragma: no cover
    import sys

    res = run(quick="--full" not in sys.argv)
    print(table(res))
    sys.exit(0 if all(r["verdict"] == "pass" for r in res) else 1)
