"""Fuzzing (rtref.robustness.fuzz): a short bounded run finds no failure, and the
mutations that once broke the loader now end in clean, located scene errors."""

from __future__ import annotations

import random

import pytest

from rtref.robustness import fuzz

DEFAULT = (fuzz.SCENES / "default.xml").read_text()


def test_quick_fuzz_run_has_no_failure():
    res = fuzz.run(count=16, seconds=30, seed=3)
    assert res["cases"] >= 4 and res["generated"] >= 2 and res["mutated"] >= 2
    assert res["rendered"] + res["overflow"] + res["scene_error"] == res["cases"]
    assert not res["failures"], res["failures"]


def test_generator_and_mutator_are_deterministic():
    a, b = random.Random(7), random.Random(7)
    assert fuzz.random_scene(a) == fuzz.random_scene(b)
    assert fuzz.mutate(a, DEFAULT) == fuzz.mutate(b, DEFAULT)


@pytest.mark.parametrize("prefix", fuzz.ENTITIES)
def test_entity_tricks_are_refused(prefix):
    outcome, msg = fuzz.check_text(prefix + DEFAULT, must_render=False)
    assert outcome == "scene_error" and "DOCTYPE" in msg, msg


@pytest.mark.parametrize("n", [30, 3000])
def test_deep_and_exploding_csg_is_refused(n):
    """union(d_k, d_k) doubles the leaves at each level (30 levels: 2^29 leaves, a hang
    before), and a chain 3000 deep overflowed Python's recursion (a crash before)."""
    chain = ['<sphere name="d0" radius="1"/>'] + [
        f'<union name="d{k}" left="d{k - 1}" right="d{k - 1}"/>' for k in range(1, n)]
    text = DEFAULT.replace("</scene>", "\n".join(chain) + "</scene>")
    outcome, msg = fuzz.check_text(text, must_render=False)
    assert outcome == "scene_error" and "at most 64" in msg, msg


def test_numbers_beyond_float32_are_refused():
    outcome, msg = fuzz.check_text(DEFAULT.replace('radius="1"', 'radius="1e300"', 1), False)
    assert outcome == "scene_error" and "largest float32" in msg, msg


def test_cli_mutation_is_a_clean_error(tmp_path):
    """Through the command line: exit 2, file:line:column, no traceback, no image."""
    outcome, msg = fuzz.check_cli(DEFAULT[: len(DEFAULT) // 2], tmp_path)
    assert outcome == "scene_error", msg
    assert not (tmp_path / "out.exr").exists()
