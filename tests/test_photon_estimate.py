"""The k-nearest photon estimate is unbiased where the photon density is uniform.

Jensen's estimate (k photons over the disc of the k-th one) has expectation
``k / (k - 1)`` times the truth for any photon count: 1.25 at k = 5. rtref's estimate
sums the k - 1 photons inside the k-th one's disc (rtref.photon.estimate), whose
expectation is the density exactly. Two references:

- a floor under a distant, strong point light: nearly uniform irradiance
  ``E = I / h^2`` near the point below it (cos^3 falloff: 1e-3 at 2.6 units of 100);
- the integrating sphere: a point light at the centre of a closed diffuse sphere of
  albedo rho, ``L = rho I / (pi R^2 (1 - rho))`` everywhere (no final gathering).

Run as a script to print the figures (the ratio to the closed form at k = 5, 10, 50):
``PYTHONPATH=src python tests/test_photon_estimate.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rtref
from helpers import floor_points, floor_radiance, lit_floor
from rtref.photon.trace import DIRECT, trace_photons
from rtref.rendering.render import render_result
from rtref.validation.references import sphere_point

RHO_SPHERE, I_SPHERE = 0.8, 1.0


def uniform_ratios(ks, seeds, n_photons=400_000, cone=False):
    """The direct-photon estimate on the floor over its closed form ``rho/pi E(x)``,
    ``E = I h / (h^2 + x^2)^(3/2)``, summed over 4096 queries in ``|x|, |y| < 4`` (h =
    10: the density falls by 30% there, smoothly, so its curvature moves a k = 50 disc's
    estimate by < 1e-3), per map (seed) and k: an array (len(ks), len(seeds))."""
    from rtref.core.backend import Array3f, Bool
    from rtref.materials.bsdf import SurfaceBSDF
    from rtref.photon.estimate import PhotonMap

    dev, m = lit_floor()
    g = (np.arange(64) - 31.5) * 0.125
    q = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2).astype(np.float32)
    p, n, truth = floor_points(q), Array3f(0.0, 0.0, 1.0), floor_radiance(q)
    out = np.zeros((len(ks), len(seeds)))
    for j, seed in enumerate(seeds):
        photons, _ = trace_photons(dev, n_photons, seed=seed, max_depth=1)
        pm = PhotonMap(photons, (DIRECT,))
        for i, k in enumerate(ks):
            L = pm.radiance(SurfaceBSDF(dev.effects), m, n, n, p, Array3f(0.0, 0.0, 1.0),
                            k, 2.0, Bool(True), cone)
            out[i, j] = np.asarray(L.x).sum() / truth.sum()
    return out


def sphere_ratios(k, seeds, n_photons=400_000, size=(16, 12), spp=2, cone=False):
    """The photon integrator's image mean inside the integrating sphere over its closed
    form, per seed (each its own photon map)."""
    cf = sphere_point("sphere", (RHO_SPHERE,) * 3, I_SPHERE, (0.0, 0.0, 0.0))
    scene = rtref.loads(cf.xml)
    truth = RHO_SPHERE * I_SPHERE / (math.pi * (1 - RHO_SPHERE))
    out = []
    for seed in seeds:
        img = render_result(scene, integrator="photon", width=size[0], height=size[1],
                            spp=spp, photons=n_photons, k=k, radius=0.1, max_depth=64,
                            seed=seed, photon_filter="cone" if cone else "box").film.image
        out.append(float(np.asarray(img).mean()) / truth)
    return np.asarray(out)


@pytest.mark.parametrize("cone", [False, True])
def test_uniform_irradiance_is_unbiased_at_small_k(cone):
    """6 independent maps, k = 5, 10, 50, box and cone filters: the mean ratio is 1
    within 1.2%. The seed-to-seed standard errors are 0.12-0.38% (measured), so the bound
    is >= 3.2 of them (a false-positive rate <= 1.4e-3 per comparison for other seeds);
    the bias it guards against, k / (k - 1), is >= 2.0% (1.248, 1.109, 1.018 measured)."""
    ks = (5, 10, 50)
    r = uniform_ratios(ks, range(6), cone=cone)
    for k, vals in zip(ks, r, strict=True):
        assert np.mean(vals) == pytest.approx(1.0, abs=0.012), (k, vals)


@pytest.mark.parametrize("k, bound", [(5, 0.03), (10, 0.015)])
def test_integrating_sphere_at_small_k(k, bound):
    """The integrating sphere (rho = 0.8: 80% of the light comes from the global map),
    2 maps of 4e5 photons, 3072 queries each. Measured seed-to-seed standard deviations:
    0.9% (k = 5), 0.3% (k = 10) at twice the queries, so the bounds are >= 3.3 standard
    errors of the mean; the bias they guard against was +18.7% and +8.4%."""
    vals = sphere_ratios(k, range(2), size=(32, 24), spp=4)
    assert np.mean(vals) == pytest.approx(1.0, abs=bound), vals


if __name__ == "__main__":
    ks = (5, 10, 50)
    r = uniform_ratios(ks, range(6))
    for k, vals in zip(ks, r, strict=True):
        print(f"uniform irradiance, 4e5 photons, k={k}: ratio {vals.mean():.4f} "
              f"+- {np.std(vals, ddof=1) / math.sqrt(len(vals)):.4f}")
    for k in ks:
        vals = sphere_ratios(k, range(3), size=(32, 24), spp=8)
        print(f"integrating sphere rho=0.8, 4e5 photons, k={k}: relative error "
              f"{100 * (vals.mean() - 1):+.2f}% +- "
              f"{100 * np.std(vals, ddof=1) / math.sqrt(len(vals)):.2f}%")
