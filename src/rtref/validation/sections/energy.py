"""Report section: energy conservation in a closed diffuse sphere around a point light,
per integrator, and the photon tracer's power bookkeeping in the same sphere.

The absorbed power is measured from six renders of the cube's faces taken from the
sphere's centre, where a pixel sees wall area ``R^2 d(omega)`` head-on; each check is a z
test per channel (Bonferroni over the three) against the emitted power ``4 pi I`` or
the roulette's exact moments, and states the relative error it finds at 80 %.
"""

from __future__ import annotations

import math

import numpy as np

from rtref.validation import references as refs
from rtref.validation.context import (
    BIAS_LIMIT,
    BIASED,
    Context,
    SectionResult,
    Verdict,
    esc,
    fmt,
    status_cell,
)
from rtref.validation.options import render_options
from rtref.validation.scenes import loads_scene
from rtref.validation.stated_power import state_power
from rtref.validation.stats import z_power

__all__ = ["energy", "face_rotations", "face_solid_angles", "photon_bookkeeping",
           "roulette_sphere_moments"]

def face_rotations() -> list[tuple[str, tuple[float, float, float]]]:
    """The six cube faces as camera rotations (fractions of a turn): +x, -x, +y, -y,
    +z, -z."""
    return [("+x", (0, 0, 0)), ("-x", (0, 0, 0.5)), ("+y", (0, 0, 0.25)),
            ("-y", (0, 0, -0.25)), ("+z", (0, -0.25, 0)), ("-z", (0, 0.25, 0))]


def face_solid_angles(n: int) -> np.ndarray:
    """Solid angle of each pixel of an n x n face of fov 90 degrees (image plane at
    distance 1, half-width 1): the integral of ``(1 + x^2 + y^2)^(-3/2)`` over the
    pixel, in closed form ``atan(x y / sqrt(1 + x^2 + y^2))`` at its corners."""
    e = np.linspace(-1, 1, n + 1)
    X, Y = np.meshgrid(e, e)
    F = np.arctan(X * Y / np.sqrt(1 + X * X + Y * Y))
    return F[1:, 1:] - F[1:, :-1] - F[:-1, 1:] + F[:-1, :-1]


def _sphere_scene(rho, I, lp, rot) -> str:
    return (f'<?xml version="1.0"?><scene><camera fov="90"><rotate x="{rot[0]}" '
            f'y="{rot[1]}" z="{rot[2]}"/></camera><light int="{I}"><position x="{lp[0]}" '
            f'y="{lp[1]}" z="{lp[2]}"/></light><sphere radius="1"><surface>'
            f'<color r="{rho[0]}" g="{rho[1]}" b="{rho[2]}"/></surface></sphere></scene>')


ENERGY_RHO = (0.7, 0.5, 0.3)
ENERGY_I = 2.0
ENERGY_LIGHT = (0.4, 0.2, -0.3)


def energy(ctx: Context) -> SectionResult:
    """Emitted power = absorbed power in a closed diffuse sphere (point light off
    centre), per integrator, and the photon tracer's bookkeeping."""
    rho, I = np.asarray(ENERGY_RHO), ENERGY_I
    phi = 4 * math.pi * I
    n = 16 if ctx.budget.name == "quick" else 32
    omega = face_solid_angles(n)[..., None]
    # Absorbed flux density (1 - rho) E, with E = pi L / rho at a Lambertian wall, times
    # the wall area R^2 d(omega) seen by a pixel of a camera at the centre (R = 1).
    weight = (1 - rho) / rho * math.pi * omega
    # SPPM needs its passes x faces x seeds: the full suite only.
    integrators = ["path", "photon"] + ([] if ctx.budget.name == "quick" else ["sppm"])
    integrators = [i for i in integrators if i in ctx.selection.get("integrators", (i,))]
    verdicts, rows = [], []
    # The estimator's discretisation error, from the closed form's own pixel means.
    disc = np.zeros(3)
    for _, rot in face_rotations():
        L, _ = refs.pixel_average(lambda o, d: _offcentre_L(o, d, rho, I), 90, (0, 0, 0),
                                  rot, n, n)
        disc += np.sum(weight * L, axis=(0, 1))
    disc_err = np.abs(disc - phi)
    for integ in integrators:
        total, var = np.zeros(3), np.zeros(3)
        seconds = 0.0
        for i, (face, rot) in enumerate(face_rotations()):
            scene = loads_scene(_sphere_scene(rho, I, ENERGY_LIGHT, rot))
            opts = render_options(ctx, integ, {"max_depth": 64}, n, n, seed=11 + i)
            ctx.log(f"energy {integ} face {face}")
            est, timing = ctx.rtref_estimate(scene, **opts)
            seconds += timing["wall"]
            total += np.sum(weight * est.mean, axis=(0, 1))
            var += np.sum(weight**2 * est.var, axis=(0, 1))
        se = np.sqrt(var + disc_err**2)
        z = (total - phi) / se
        p = float(min(1.0, 3 * 2 * (1 - _norm_cdf(np.max(np.abs(z))))))  # Bonferroni x3
        ok = p > ctx.budget.alpha
        bias = float(np.mean(total / phi - 1))
        status = "pass" if ok else ("biased" if integ in BIASED and abs(bias) <= BIAS_LIMIT
                                    else "fail")
        v = Verdict("energy", "closed sphere, point light off centre", integ, status,
                    "absorbed power = emitted power 4 pi I (per channel)", p,
                    ctx.budget.alpha,
                    {"relative_bias": bias,
                     "absorbed_over_emitted": (total / phi).tolist(),
                     "max_abs_z": float(np.max(np.abs(z))), "seconds": seconds})
        # An image-wide relative error moves the absorbed power by as much.
        state_power(v, {"image": z_power(se / phi, ctx.budget.alpha / 3)})
        verdicts.append(v)
        rows.append(f"<tr><td>{esc(integ)}</td>{status_cell(v)}<td>{fmt(p)}</td>"
                    f"<td>{esc(', '.join(f'{x:.5f}' for x in total / phi))}</td>"
                    f"<td>{fmt(float(np.max(np.abs(z))))}</td><td>{fmt(seconds)}</td></tr>")
    bk = photon_bookkeeping(ctx, rho, I)
    verdicts += bk[0]
    body = (
        "<p>A closed diffuse sphere (R = 1, albedo " + esc(ENERGY_RHO) + f") around a point "
        f"light of intensity {I} off centre: all emitted power 4 pi I is absorbed by the "
        f"walls. The absorbed power is measured from six {n} x {n} renders (fov 90, the "
        "cube's faces) taken from the centre, where a pixel sees wall area R^2 d(omega) "
        "head-on: P = sum (1 - rho)/rho pi L d(omega). Its standard error comes from the "
        "pixel variances plus the discretisation error of the sum (the same sum over the "
        f"closed form's pixel means: {esc(', '.join(f'{x:.2e}' for x in disc_err / phi))} "
        "relative). A z test per channel, Bonferroni over the three. Whitted's integrator "
        "is not in the table: it computes direct light only, so it conserves nothing by "
        "design (its direct term is checked in the closed forms).</p>"
        "<table><tr><th>integrator</th><th>verdict</th><th>p</th><th>absorbed / emitted "
        "(R, G, B)</th><th>max |z|</th><th>s</th></tr>" + "".join(rows) + "</table>"
        + bk[1])
    return SectionResult("energy", "Energy conservation", body,
                         {"verdicts": [v.to_dict() for v in verdicts]}, verdicts)


def _norm_cdf(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2))


def _offcentre_L(o, d, rho, I):
    lp = np.asarray(ENERGY_LIGHT)
    p = o + refs.hit_sphere(o, d, (0, 0, 0), 1.0, inside=True)[..., None] * d
    r = lp - p
    dist = np.linalg.norm(r, axis=-1)
    cos = np.sum(r * (-p), axis=-1) / dist
    return rho / math.pi * ((I * cos / dist**2)[..., None] + rho * I / (1 - rho))


def roulette_sphere_moments(rho, D: int, N: int, phi) -> tuple[np.ndarray, ...]:
    """Mean and standard deviation of the absorbed and the truncated power of ``N``
    photons of total power ``phi`` from a point light inside a closed Lambertian sphere
    of albedo ``rho`` (per channel), traced for ``D`` hits with rtref's roulette.

    Every hit absorbs ``1 - rho`` of the incident power; roulette keeps a photon with
    ``q = max(rho)`` (its power ratio, the same at every hit) and divides by ``q``, so a
    photon that reached hit ``b`` (probability ``q^b``) carries ``(phi / N) (rho / q)^b``.
    A photon reaching ``m`` hits (``P(m) = q^(m-1) (1 - q)`` for ``m < D``, ``q^(D-1)``
    for ``D``) absorbs ``S_m = sum_{b<m} (phi / N) (1 - rho) (rho / q)^b``; it is cut off
    with ``(phi / N) (rho / q)^D`` with probability ``q^D``. Means: ``phi (1 - rho^D)``
    and ``phi rho^D``; variances ``N Var`` of one photon's. Returns (absorbed mean, sd,
    truncated mean, sd)."""
    rho, phi = np.asarray(rho, float), np.asarray(phi, float)
    q = float(np.max(rho))
    each = phi / N
    m = np.arange(1, D + 1)
    p_m = np.where(m < D, q ** (m - 1) * (1 - q), q ** (D - 1))
    S = np.cumsum([each * (1 - rho) * (rho / q) ** b for b in range(D)], axis=0)
    mean_a = (p_m[:, None] * S).sum(0)
    sd_a = np.sqrt(N * ((p_m[:, None] * S * S).sum(0) - mean_a**2))
    pD = q**D
    cut = each * (rho / q) ** D
    return N * mean_a, sd_a, N * pD * cut, cut * math.sqrt(N * pD * (1 - pD))


def photon_bookkeeping(ctx: Context, rho, I) -> tuple[list[Verdict], str]:
    """The photon tracer in the closed sphere, from independent quantities (the absorbed
    power is summed at the hits as incident power times 1 - albedo, not as emitted minus
    what continues: rtref.photon.trace): nothing escapes; emitted = absorbed + escaped +
    truncated within the roulette's noise; the absorbed share after D hits is ``1 -
    rho^D`` and the truncated ``rho^D``, each by a z test against its exact spread."""
    from rtref.device.scene import build
    from rtref.photon.trace import trace_photons

    N, D = (200_000, 6) if ctx.budget.name == "quick" else (2_000_000, 8)
    scene = loads_scene(_sphere_scene(rho, I, ENERGY_LIGHT, (0, 0, 0)))
    ctx.log("energy: photon bookkeeping")
    _, st = trace_photons(build(scene, 8, 8), N, seed=5, max_depth=D)
    phi = 4 * math.pi * I * np.ones(3)

    def p_of(z) -> float:  # two-sided, Bonferroni over the three channels
        return float(min(1.0, 3 * 2 * (1 - _norm_cdf(float(np.max(np.abs(z)))))))

    z_closure = st.z()
    level = ctx.budget.alpha / 3  # per channel
    mean_a, sd_a, mean_t, sd_t = roulette_sphere_moments(rho, D, N, phi)
    z_abs, z_trunc = (st.absorbed - mean_a) / sd_a, (st.truncated - mean_t) / sd_t
    # Each check's power, as a share of the power it tests: what escapes (any photon
    # fails), the emitted power's tolerance, and the z tests' detectable relative errors.
    checks = [
        ("nothing escapes a closed sphere", bool(np.all(st.escaped == 0)), None,
         {"escaped": st.escaped.tolist()}, {"escaped share": 0.0}),
        ("emitted = 4 pi I", bool(np.allclose(st.emitted, phi, rtol=1e-6)), None,
         {"emitted": st.emitted.tolist()}, {"emitted": 1e-6}),
        ("emitted = absorbed + escaped + truncated (z test on the roulette's residual, "
         "Bonferroni x3)", p_of(z_closure) > ctx.budget.alpha, p_of(z_closure),
         {"z": z_closure.tolist()}, {"emitted": z_power(st.se() / st.emitted, level)}),
        (f"absorbed power after {D} hits = Phi (1 - rho^D) (z test, Bonferroni x3)",
         p_of(z_abs) > ctx.budget.alpha, p_of(z_abs),
         {"absorbed_over_expected": (st.absorbed / mean_a).tolist(),
          "max_abs_z": float(np.max(np.abs(z_abs)))}, {"absorbed": z_power(sd_a / mean_a,
                                                                          level)}),
        (f"truncated power after {D} hits = Phi rho^D (z test, Bonferroni x3)",
         p_of(z_trunc) > ctx.budget.alpha, p_of(z_trunc),
         {"truncated_over_expected": (st.truncated / mean_t).tolist(),
          "max_abs_z": float(np.max(np.abs(z_trunc)))}, {"truncated": z_power(sd_t / mean_t,
                                                                            level)}),
    ]
    verdicts, rows = [], []
    for claim, ok, p, measured, power in checks:
        v = Verdict("energy", "photon bookkeeping", "photon trace", "pass" if ok else "fail",
                    claim, p, ctx.budget.alpha if p is not None else None, measured)
        state_power(v, power)
        verdicts.append(v)
        rows.append(f"<tr><td>{esc(claim)}</td>{status_cell(v)}<td>{fmt(p)}</td>"
                    f"<td>{esc(measured)}</td></tr>")
    html = (f"<h3>Photon power bookkeeping</h3><p>rtref.photon.trace.trace_photons, {N} "
            f"photons, max_depth {D}, in the same sphere.</p><table><tr><th>check</th>"
            "<th>verdict</th><th>p</th><th>measured</th></tr>" + "".join(rows) + "</table>")
    return verdicts, html
