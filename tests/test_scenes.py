"""The shipped scenes load, render without NaN or Inf, and show what they are for."""

from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import render_np

SCENES = sorted((Path(__file__).parent.parent / "scenes").glob("*.xml"))


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_scene_renders_finite(path):
    img = render_np(rtref.load(path), width=64, height=48, spp=2)
    assert img.shape == (48, 64, 3)
    assert np.isfinite(img).all() and img.max() > 0


def test_highlight_scene_is_brighter_than_diffuse_at_the_highlight():
    hl = render_np(rtref.load(SCENES[0].parent / "3-highlight.xml"), width=64, height=48,
                   aa="none")
    df = render_np(rtref.load(SCENES[0].parent / "4-diffuse.xml"), width=64, height=48,
                   aa="none")
    i = np.unravel_index(np.argmax(hl.sum(axis=2)), hl.shape[:2])
    assert hl[i].sum() > 1.5 * df[i].sum()
    # The light is above and to the left: the highlight is in the upper-left quadrant.
    assert i[0] < 24 and i[1] < 32


def test_default_scene_uses_every_whitted_effect():
    from rtref.device.effects import analyse

    fx = analyse(rtref.load(SCENES[0].parent / "default.xml"))
    assert fx.diffuse and fx.phong and fx.mirror and fx.dielectric and fx.background
    assert fx.point_lights == 2
