"""The photon tracer's power bookkeeping (rtref.photon.trace) from independent sums.

``absorbed`` is summed at every hit as incident power times ``1 - albedo``; it once was
emitted minus what continues, so ``emitted = absorbed + escaped + truncated`` held by
construction and could not fail. Now it holds in expectation, within the roulette's
noise (``PhotonStats.z``), and in a closed sphere the absorbed share after ``D`` hits is
``1 - rho^D`` exactly in expectation. Each check is also run on a tracer broken on
purpose (albedo or power update off by 2%), where it must fail.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import rtref
import rtref.photon.trace as trace
from rtref.device.scene import build
from rtref.materials.bsdf import SurfaceBSDF
from rtref.photon.trace import trace_photons
from rtref.validation.scenes import loads_scene
from rtref.validation.sections import energy

# Two-sided z bound: 4.0 is p = 6.3e-5 per channel; over the 12 channel-scene pairs
# below, a false-positive rate < 1e-3.
Z = 4.0
RHO, I = np.array([0.7, 0.5, 0.3]), 2.0
SCENES = Path(__file__).parent.parent / "scenes"


def sphere():
    """The validation suite's closed sphere (R = 1) with a point light off centre."""
    return build(loads_scene(energy._sphere_scene(RHO, I, energy.ENERGY_LIGHT, (0, 0, 0))),
                 8, 8)


@pytest.mark.parametrize("name", ["11-cornell-area", "11-cornell-point",
                                  "glass-under-area-light", "default"])
def test_emitted_equals_absorbed_escaped_truncated_within_noise(name):
    photons, st = trace_photons(build(rtref.load(SCENES / f"{name}.xml"), 8, 8), 20_000,
                                seed=3)
    assert np.all(np.abs(st.z()) < Z), st.z()
    assert st.stored == len(photons) > 0


@pytest.mark.parametrize("D", [1, 3, 6])
def test_closed_sphere_absorbs_one_minus_rho_to_the_D(D):
    """After D hits a point light's photons inside a closed sphere of albedo rho have
    left ``1 - rho^D`` of their power in the walls and carry ``rho^D`` on; the spreads
    are the roulette's, exact (energy.roulette_sphere_moments)."""
    N = 100_000
    _, st = trace_photons(sphere(), N, seed=7, max_depth=D)
    phi = 4 * math.pi * I
    mean_a, sd_a, mean_t, sd_t = energy.roulette_sphere_moments(RHO, D, N, np.full(3, phi))
    assert mean_a == pytest.approx(phi * (1 - RHO**D), rel=1e-12)
    assert np.all(st.escaped == 0)
    assert np.all(np.abs(st.absorbed - mean_a) < Z * np.maximum(sd_a, 1e-6 * phi))
    assert np.all(np.abs(st.truncated - mean_t) < Z * sd_t)
    assert np.all(np.abs(st.z()) < Z)


def _ctx():
    return SimpleNamespace(budget=SimpleNamespace(name="quick", alpha=1e-3),
                           log=lambda *a: None)


def test_suite_check_passes():
    verdicts, _ = energy.photon_bookkeeping(_ctx(), RHO, I)
    assert [v.status for v in verdicts] == ["pass"] * 5


class _LoudBSDF(SurfaceBSDF):
    """Scatters 2% more than it should: a wrong power update."""

    def sample(self, *a, **kw):
        bs = super().sample(*a, **kw)
        bs.weight = bs.weight * 1.02
        return bs


def test_checks_fail_on_a_broken_power_update(monkeypatch):
    monkeypatch.setattr(trace, "SurfaceBSDF", _LoudBSDF)
    _, st = trace_photons(sphere(), 100_000, seed=7, max_depth=6)
    assert np.all(np.abs(st.z()) > Z)
    verdicts, _ = energy.photon_bookkeeping(_ctx(), RHO, I)
    status = {v.claim.split(" (")[0]: v.status for v in verdicts}
    assert status["emitted = absorbed + escaped + truncated"] == "fail"


def test_checks_fail_on_a_broken_absorbed_sum(monkeypatch):
    real = trace.albedo
    monkeypatch.setattr(trace, "albedo", lambda *a, **kw: real(*a, **kw) * 0.98)
    _, st = trace_photons(sphere(), 100_000, seed=7, max_depth=6)
    assert np.all(np.abs(st.z()) > Z)
    verdicts, _ = energy.photon_bookkeeping(_ctx(), RHO, I)
    failed = [v.claim for v in verdicts if v.status == "fail"]
    assert any(c.startswith("emitted = absorbed") for c in failed)
    assert any(c.startswith("absorbed power after") for c in failed)
