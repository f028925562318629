"""The render options' one table (rtref.rendering.options) and what is generated from it:
the command line's flags and warnings, the scene's ``<render>`` element, rtref.render's
docstring and the resolution of options.

The contract is written here independently of the table (from shared/spec/interfaces.md
and scene-format.md), so that a change to the table that breaks it fails.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import io
import subprocess
import sys
from contextlib import redirect_stderr
from pathlib import Path

import pytest

import rtref
from rtref import cli
from rtref.cli.parser import build_parser
from rtref.device.camera import AA_MODES
from rtref.integrators.registry import NAMES
from rtref.rendering.options import (
    BY_NAME,
    KINDS,
    OPTIONS,
    Options,
    format_option_docs,
    resolve_options,
)
from rtref.scene import RenderSettings, SceneError, schema

SCENES = Path(__file__).parent.parent / "scenes"

# shared/spec/interfaces.md, "Command line": flags of rtref render and the defaults it
# states; the other flags are rtref's extensions, listed as they are today.
SPEC_DEFAULTS = {"integrator": "auto", "width": 256, "height": 192, "aa": "stochastic",
                 "max_depth": 8, "seed": 0}
RENDER_FLAGS = ["--integrator", "--spp", "--width", "--height", "--aa", "--plots", "--rays",
                "--aa-threshold", "--aa-depth", "--max-depth", "--photons", "--k", "--radius",
                "--caustic-photons", "--photon-filter", "--final-gather", "--paths",
                "--subset", "--seed"]
CONVERT_FLAGS = {"--integrator", "--spp", "--width", "--height", "--max-depth", "--seed",
                 "--aa"}
METAVARS = {"caustic_photons": "N", "final_gather": "RAYS", "paths": "EXPR"}
# shared/spec/scene-format.md, "<render> (extension)".
SPEC_RENDER_ATTRS = {"width", "height", "spp", "integrator", "max_depth", "aa", "plots",
                     "rays", "photons", "k", "radius", "seed"}
# Which choice of which flag reads an option (the others ignore it).
READ_BY = {"photons": ("integrator", {"photon", "sppm"}),
           "radius": ("integrator", {"photon", "sppm"}),
           "k": ("integrator", {"photon"}), "caustic_photons": ("integrator", {"photon"}),
           "photon_filter": ("integrator", {"photon"}),
           "final_gather": ("integrator", {"photon"}), "subset": ("integrator", {"path"}),
           "aa_threshold": ("aa", {"adaptive"}), "aa_depth": ("aa", {"adaptive"})}


def _subparser(name: str) -> argparse.ArgumentParser:
    (sub,) = [a for a in build_parser()._actions
              if isinstance(a, argparse._SubParsersAction)]
    return sub.choices[name]


def _actions(name: str) -> dict[str, argparse.Action]:
    return {a.option_strings[-1]: a for a in _subparser(name)._actions if a.option_strings}


@pytest.fixture
def scene_dir(tmp_path):
    (tmp_path / "s.xml").write_text((SCENES / "3-highlight.xml").read_text())
    return tmp_path


# ---- The table itself ----------------------------------------------------------------------


def test_every_declaration_is_complete():
    assert [o.name for o in OPTIONS] == [f.name for f in dataclasses.fields(Options)]
    for o in OPTIONS:
        assert o.kind in KINDS and o.help and not o.help.endswith("."), o
        assert (o.default is None) == (o.default_text is not None) or o.kind == "bool", o
        if o.kind == "int":
            assert isinstance(o.ge, int) and (o.default is None or o.default >= o.ge), o
        if o.kind == "choice":
            assert o.default is None or o.default in o.choices, o
        if o.read_by is not None:
            chooser, readers = o.read_by
            assert BY_NAME[chooser].kind == "choice"
            assert set(readers) <= set(BY_NAME[chooser].choices), o
    assert BY_NAME["integrator"].choices == ("auto", *NAMES)
    assert BY_NAME["aa"].choices == AA_MODES


def test_the_spec_defaults_hold():
    opts = resolve_options(rtref.loads('<scene><camera/><light int="1"/></scene>'))
    for name, value in SPEC_DEFAULTS.items():
        assert getattr(opts, name) == value == BY_NAME[name].default, name


# ---- Command line ----------------------------------------------------------------------


def test_every_option_is_a_flag_with_its_help_and_default():
    render = _actions("render")
    assert [f for f in render if f in {o.flag for o in OPTIONS}] == RENDER_FLAGS
    text = _subparser("render").format_help()
    for o in OPTIONS:
        if not o.cli:
            assert o.flag not in render
            continue
        a = render[o.flag]
        default = o.default_text if o.default is None else o.default
        assert a.help == o.help_text and a.help.endswith(f"(default {default})"), o.name
        assert a.default is None, o.name  # "not given": the scene's <render> still applies
        assert a.metavar == METAVARS.get(o.name), o.name
        assert a.choices == (o.choices if o.kind == "choice" else None), o.name
        assert o.flag in text
    for name, value in SPEC_DEFAULTS.items():
        assert render[BY_NAME[name].flag].help.endswith(f"(default {value})")
    convert = _actions("convert")
    assert {f for f in convert if f in {o.flag for o in OPTIONS}} == CONVERT_FLAGS
    for flag in CONVERT_FLAGS:
        assert convert[flag].help == render[flag].help
        assert convert[flag].choices == render[flag].choices


def test_the_command_line_passes_on_every_option(scene_dir, monkeypatch):
    """The flags reach resolve_options under the options' names, once each."""
    seen = {}

    def stop(scene, **given):
        seen.update(given)
        raise SceneError("stop")

    monkeypatch.setattr(cli, "resolve_options", stop)
    assert cli.main(["render", str(scene_dir / "s.xml"), "--spp", "3", "--k", "7"]) == 2
    assert seen == {**{o.name: None for o in OPTIONS if o.cli}, "spp": 3, "k": 7}


@pytest.mark.parametrize("name", sorted(READ_BY))
def test_an_ignored_option_warns_with_the_same_wording(name, scene_dir):
    chooser, readers = READ_BY[name]
    o = BY_NAME[name]
    assert o.read_by == (chooser, tuple(o.read_by[1])) and set(o.read_by[1]) == readers
    choice = next(c for c in BY_NAME[chooser].choices if c not in readers and c != "auto")
    value = o.choices[0] if o.kind == "choice" else "1"
    flag, chooser_flag = "--" + name.replace("_", "-"), "--" + chooser
    args = build_parser().parse_args(
        ["render", str(scene_dir / "s.xml"), chooser_flag, choice, flag, value])
    err = io.StringIO()
    with redirect_stderr(err):
        cli._warn_ignored(args, scene_dir / "s.png")
    only = " or ".join(r for r in BY_NAME[chooser].choices if r in readers)
    assert err.getvalue() == (f"rtref: warning: {flag} has no effect with {chooser_flag} "
                              f"{choice}: only {chooser_flag} {only} uses it\n")
    for fine in (*readers, *(["auto"] if chooser == "integrator" else [])):
        args = build_parser().parse_args(
            ["render", str(scene_dir / "s.xml"), chooser_flag, fine, flag, value])
        err = io.StringIO()
        with redirect_stderr(err):
            cli._warn_ignored(args, scene_dir / "s.png")
        assert err.getvalue() == ""


# ---- The scene's <render> ----------------------------------------------------------------


def test_the_scene_accepts_exactly_the_specs_attributes():
    assert set(schema.RENDER.attrs) == SPEC_RENDER_ATTRS
    assert {f.name for f in dataclasses.fields(RenderSettings)} - {"location"} == \
        SPEC_RENDER_ATTRS
    for o in OPTIONS:
        if o.name in SPEC_RENDER_ATTRS:
            continue
        with pytest.raises(SceneError, match=f"<render> attribute '{o.name}': .*unknown"):
            rtref.loads(f'<scene><camera/><light int="1"/><render {o.name}="1"/></scene>')


def test_the_scene_gives_what_the_caller_does_not():
    s = rtref.loads('<scene><camera/><light int="1"/>'
                    '<render width="10" spp="9" aa="super" radius="0.5"/></scene>')
    opts = resolve_options(s, spp=5, width=None)
    assert (opts.width, opts.spp, opts.aa, opts.radius, opts.height) == (10, 5, "super", 0.5,
                                                                         192)


# ---- One message for a bad value, from every door ------------------------------------------


@pytest.mark.parametrize(("name", "text", "value", "phrase"), [
    ("spp", "0", 0, "an integer >= 1"),
    ("seed", "-1", -1, "an integer >= 0"),
    ("radius", "0", 0.0, "a finite number > 0"),
    ("aa", "fancy", "fancy", "'none', 'super', 'stochastic', 'adaptive'"),
    ("integrator", "magic", "magic", "'auto', 'whitted', 'path', 'photon', 'sppm'"),
])
def test_a_bad_value_gives_the_same_message_everywhere(name, text, value, phrase, scene_dir):
    o = BY_NAME[name]
    assert phrase in o.expected
    # Python API.
    scene = rtref.load(scene_dir / "s.xml")
    with pytest.raises(SceneError) as api:
        rtref.render(scene, **{name: value})
    assert str(api.value) == f"option {name}: found {value!r}, expected {o.expected}"
    # The scene's <render>.
    with pytest.raises(SceneError) as xml:
        rtref.loads(f'<scene><camera/><light int="1"/><render {name}="{text}"/></scene>')
    assert f"<render> attribute '{name}': found '{text}', expected {o.expected}" in \
        str(xml.value)
    # Command line: argparse checks integers and choices in its own words; a float's
    # bounds are checked where every caller's are, with the Python API's message.
    err = io.StringIO()
    with redirect_stderr(err):
        try:
            rc = cli.main(["render", str(scene_dir / "s.xml"), o.flag, text])
        except SystemExit as e:
            rc = e.code
    if o.kind == "float":
        assert err.getvalue() == f"rtref: error: {api.value}\n"
    else:
        assert f"argument {o.flag}: " in err.getvalue() and phrase in err.getvalue()
    assert rc == 2 and not list(scene_dir.glob("*.exr"))


# ---- Resolution ------------------------------------------------------------------------


def test_resolved_options_pass_through():
    scene = rtref.loads('<scene><camera/><light int="1"/></scene>')
    opts = resolve_options(scene, spp=4, paths="LDE")
    assert resolve_options(scene, opts) is opts
    assert resolve_options(scene, options=opts) is opts  # what render_result hands on
    with pytest.raises(TypeError):
        resolve_options(scene, opts, spp=8)


@pytest.mark.parametrize(("given", "message"), [
    ({"bogus": 1}, "unknown render option(s) bogus; expected one of aa, aa_depth"),
    ({"photon_filter": "x"}, "option photon_filter: found 'x', expected one of 'box', 'cone'"),
    ({"subset": "y"}, "option subset: found 'y', expected None or 'whitted'"),
    ({"spp": True}, "option spp: found True, expected an integer >= 1"),
    ({"radius": float("inf")}, "option radius: found inf, expected a finite number > 0"),
    ({"aa_threshold": "q"}, "option aa_threshold: found 'q', expected a finite number"),
    ({"prune": 3}, "option prune: found 3, expected True or False"),
    ({"paths": "L(("}, "light path expression 'L((' at column 4"),
])
def test_bad_options_are_scene_errors(given, message):
    scene = rtref.loads('<scene><camera/><light int="1"/></scene>')
    with pytest.raises(SceneError) as e:
        resolve_options(scene, **given)
    assert str(e.value).startswith(message)


def test_plots_default_from_spp_and_rays():
    scene = rtref.loads('<scene><camera/><light int="1"/></scene>')
    assert resolve_options(scene, spp=16).plots == 4
    assert resolve_options(scene, spp=18, rays=2).plots == 3
    assert resolve_options(scene, spp=16, plots=2).plots == 2


def test_the_render_docstring_lists_the_options():
    doc = inspect.getdoc(rtref.render)
    assert format_option_docs() in doc
    for o in OPTIONS:
        assert (f"``{o.name}``" in doc) == o.cli, o.name


def test_the_table_loads_without_drjit():
    """The scene reader and the parser read the table before a render picks its precision
    (rtref.core.precision), so neither may load the backend."""
    code = ("import sys, rtref, rtref.cli.parser; rtref.cli.parser.build_parser(); "
            "rtref.loads('<scene><camera/><render aa=\"none\"/></scene>'); "
            "import rtref.rendering.options; print('drjit' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
