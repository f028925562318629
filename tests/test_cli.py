"""The command line: exit codes, outputs, atomicity (shared/spec/interfaces.md)."""

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from rtref.cli import main
from rtref.io.images import read_image

SCENES = Path(__file__).parent.parent / "scenes"


@pytest.fixture
def scene_dir(tmp_path):
    shutil.copy(SCENES / "3-highlight.xml", tmp_path / "s.xml")
    return tmp_path


def test_render_exr_default_output_next_to_scene(scene_dir, capsys):
    rc = main(["render", str(scene_dir / "s.xml"), "--width", "32", "--height", "24",
               "--spp", "2", "--quiet"])
    assert rc == 0
    out = scene_dir / "s.exr"
    img = read_image(out)
    assert img.shape == (24, 32, 3) and np.isfinite(img).all() and img.max() > 0
    err = capsys.readouterr().err
    assert "integrator whitted (auto)" in err and "sphere x1" in err
    assert "wall time" in err and "kernel compilation" in err


def test_render_png_and_variance(scene_dir):
    png, var = scene_dir / "o.png", scene_dir / "v.exr"
    rc = main(["render", str(scene_dir / "s.xml"), "-o", str(png), "--variance", str(var),
               "--width", "16", "--height", "12", "--spp", "4", "--quiet"])
    assert rc == 0 and png.exists() and var.exists()
    assert read_image(var).min() >= 0
    # 4 stratified rays (2 x 2 cells): two pairs, two degrees of freedom, recorded in
    # the file for rtref compare.
    from rtref.io import VARIANCE_DOF, exr_attribute

    assert exr_attribute(var, VARIANCE_DOF) == 2.0


def test_png_exposure_brightens(scene_dir):
    a, b = scene_dir / "a.png", scene_dir / "b.png"
    common = ["--width", "16", "--height", "12", "--aa", "none", "--quiet"]
    assert main(["render", str(scene_dir / "s.xml"), "-o", str(a), *common]) == 0
    assert main(["render", str(scene_dir / "s.xml"), "-o", str(b), "--exposure", "1",
                 *common]) == 0
    assert read_image(b).sum() > read_image(a).sum()


def test_bad_scene_exits_2_without_output(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_text('<scene>\n  <sphere radius="-1"/>\n  <camera/>\n</scene>\n')
    rc = main(["render", str(bad), "--quiet"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "bad.xml:2:" in err and "radius" in err
    assert not (tmp_path / "bad.exr").exists()


def test_missing_scene_file_exits_2(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nope.xml")]) == 2
    assert "nope.xml" in capsys.readouterr().err


@pytest.mark.parametrize("args", [["--spp", "0"], ["--aa", "fancy"], ["--width", "x"],
                                  ["--integrator", "magic"]])
def test_bad_options_exit_2(scene_dir, args):
    with pytest.raises(SystemExit) as e:
        main(["render", str(scene_dir / "s.xml"), *args])
    assert e.value.code == 2


def test_bad_output_suffix_or_folder_exit_2(scene_dir, capsys):
    assert main(["render", str(scene_dir / "s.xml"), "-o", str(scene_dir / "x.bmp")]) == 2
    assert main(["render", str(scene_dir / "s.xml"), "-o",
                 str(scene_dir / "no" / "x.exr")]) == 2
    assert not list(scene_dir.glob("*.exr")) and not list(scene_dir.glob(".*"))


def test_unknown_integrator_from_python_is_a_scene_error(scene_dir):
    import rtref

    with pytest.raises(rtref.SceneError, match="integrator"):
        rtref.render(rtref.load(scene_dir / "s.xml"), integrator="magic")


def test_existing_output_survives_a_failed_render(scene_dir):
    out = scene_dir / "keep.exr"
    out.write_bytes(b"precious")
    (scene_dir / "bad.xml").write_text("<scene><camera/><camera/></scene>")
    assert main(["render", str(scene_dir / "bad.xml"), "-o", str(out)]) == 2
    assert out.read_bytes() == b"precious"


def test_huge_resolution_is_refused_before_rendering(scene_dir, capsys):
    rc = main(["render", str(scene_dir / "s.xml"), "--width", "1000000", "--height",
               "1000000", "--quiet"])
    assert rc == 2 and "GiB" in capsys.readouterr().err


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and "rtref" in capsys.readouterr().out


def test_no_command_exits_2():
    assert main([]) == 2


def test_the_console_script_is_installed():
    exe = shutil.which("rtref", path=os.pathsep.join(
        [str(Path(os.sys.executable).parent), os.environ.get("PATH", "")]))
    assert exe is not None


def test_huge_photon_count_is_refused(scene_dir, capsys):
    rc = main(["render", str(scene_dir / "s.xml"), "--integrator", "photon", "--photons",
               str(10**12), "--quiet"])
    assert rc == 2 and "photons" in capsys.readouterr().err


def test_convert_writes_a_mitsuba_scene(scene_dir, capsys):
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    out = scene_dir / "m.xml"
    assert main(["convert", str(scene_dir / "s.xml"), "-o", str(out)]) == 0
    assert "wrote" in capsys.readouterr().err
    scene = mi.load_file(str(out))
    assert len(scene.shapes()) == 1 and len(scene.emitters()) == 1


def test_convert_bad_input_exits_2(scene_dir):
    assert main(["convert", str(scene_dir / "missing.xml"), "-o", str(scene_dir / "m.xml")]) == 2
    assert main(["convert", str(scene_dir / "s.xml"), "-o", str(scene_dir / "m.txt")]) == 2
    assert not (scene_dir / "m.xml").exists()


# ---- A command's files appear together or not at all; conflicting flags exit 2 ----


def _leftovers(folder: Path) -> list[str]:
    """Files a command left in ``folder`` besides the scene: outputs and temporaries."""
    return sorted(p.name for p in folder.iterdir() if p.name != "s.xml")


def test_render_writes_no_image_when_the_variance_target_is_a_folder(scene_dir, capsys):
    (scene_dir / "v.exr").mkdir()
    rc = main(["render", str(scene_dir / "s.xml"), "-o", str(scene_dir / "e.exr"),
               "--variance", str(scene_dir / "v.exr"), "--width", "8", "--height", "6",
               "--spp", "1", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "v.exr" in err and "folder" in err
    assert "wall time" not in err  # refused before rendering
    assert _leftovers(scene_dir) == ["v.exr"]


def test_render_refuses_one_file_for_image_and_variance(scene_dir, capsys):
    same = str(scene_dir / "e.exr")
    rc = main(["render", str(scene_dir / "s.xml"), "-o", same, "--variance", same,
               "--width", "8", "--height", "6", "--spp", "1", "--quiet"])
    assert rc == 2 and "its own file" in capsys.readouterr().err
    assert _leftovers(scene_dir) == []


def test_a_failed_variance_write_leaves_neither_file(scene_dir, monkeypatch):
    """The variance's writer fails after the image's temporary is complete: no target
    appears, no temporary stays, an existing image keeps its old contents."""
    import rtref.io

    write = rtref.io.write_exr

    def failing(path, image, attributes=None):
        if Path(path).name.startswith(("v.", ".v.")):  # the variance or its temporary
            raise OSError(28, "No space left on device")
        write(path, image, attributes)

    monkeypatch.setattr(rtref.io, "write_exr", failing)
    (scene_dir / "e.exr").write_bytes(b"old")
    rc = main(["render", str(scene_dir / "s.xml"), "-o", str(scene_dir / "e.exr"),
               "--variance", str(scene_dir / "v.exr"), "--width", "8", "--height", "6",
               "--spp", "1", "--quiet"])
    assert rc == 2
    assert _leftovers(scene_dir) == ["e.exr"]
    assert (scene_dir / "e.exr").read_bytes() == b"old"


@pytest.fixture
def two_renders(tmp_path):
    """Two small 'renders' (means and variances) that compare runs on."""
    from rtref.io.images import write_image

    rng = np.random.default_rng(3)
    paths = {}
    for name in ("a", "b"):
        mean = (0.5 + 0.01 * rng.standard_normal((16, 16, 3))).astype(np.float32)
        write_image(tmp_path / f"{name}.exr", mean)
        write_image(tmp_path / f"{name}-var.exr", np.full((16, 16, 3), 1e-4, np.float32))
        paths[name] = [str(tmp_path / f"{name}.exr"), str(tmp_path / f"{name}-var.exr")]
    return tmp_path, ["compare", paths["a"][0], paths["b"][0], "--test-var", paths["a"][1],
                      "--ref-var", paths["b"][1], "--no-metrics"]


def test_compare_writes_no_error_map_when_the_json_target_is_a_folder(two_renders, capsys):
    folder, args = two_renders
    (folder / "s.json").mkdir()
    rc = main([*args, "-o", str(folder / "z.exr"), "--json", str(folder / "s.json")])
    assert rc == 2 and "s.json" in capsys.readouterr().err
    assert sorted(p.name for p in folder.iterdir()) == [
        "a-var.exr", "a.exr", "b-var.exr", "b.exr", "s.json"]


def test_compare_refuses_to_overwrite_an_input(two_renders, capsys):
    folder, args = two_renders
    before = (folder / "b.exr").read_bytes()
    assert main([*args, "-o", str(folder / "b.exr")]) == 2
    assert "also the input" in capsys.readouterr().err
    assert (folder / "b.exr").read_bytes() == before


@pytest.mark.parametrize(("command", "flags"), [
    ("validate", ["--quick", "--full"]),
    ("render", ["--quiet", "--progress"]),
])
def test_conflicting_flags_exit_2_naming_both(scene_dir, capsys, monkeypatch, command,
                                             flags):
    """Both flags at once are refused by the parser, before anything runs (the suite is
    replaced by a stub, so that were they accepted the test fails fast, not in minutes)."""
    import rtref.cli

    monkeypatch.setattr(rtref.cli, "_validate", lambda args: 0)
    render = [str(scene_dir / "s.xml"), "--width", "8", "--height", "6", "--spp", "1"]
    args = [command, *(render if command == "render" else []), *flags]
    with pytest.raises(SystemExit) as e:
        main(args)
    err = capsys.readouterr().err
    assert e.value.code == 2 and flags[0] in err and flags[1] in err
    assert _leftovers(scene_dir) == []


def test_convert_writes_no_mesh_when_the_xml_target_is_a_folder(tmp_path, capsys):
    """texture-floor converts to a floor mesh, a cylinder's caps and a texture: none of
    their files may appear when the XML itself cannot be written."""
    (tmp_path / "m.xml").mkdir()
    rc = main(["convert", str(SCENES / "texture-floor.xml"), "-o", str(tmp_path / "m.xml")])
    assert rc == 2 and "m.xml" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["m.xml"]


@pytest.mark.parametrize("flags", [
    ["--integrator", "path", "--photons", "1000"],
    ["--integrator", "whitted", "--radius", "0.2"],
    ["--integrator", "sppm", "--final-gather", "4"],
    ["--integrator", "photon", "--subset", "whitted"],
    ["--aa", "stochastic", "--aa-threshold", "0.1"],
    ["--aa", "super", "--aa-depth", "3"],
])
def test_an_option_the_chosen_mode_ignores_is_a_warning(scene_dir, capsys, flags):
    """An option only other integrators or antialiasing modes read, with an explicit
    choice that ignores it: the render runs, and a warning names both flags."""
    rc = main(["render", str(scene_dir / "s.xml"), "--width", "8", "--height", "6",
               "--spp", "1", "--quiet", *flags])
    warning = [line for line in capsys.readouterr().err.splitlines()
               if "has no effect" in line]
    assert rc == 0 and len(warning) == 1
    assert flags[0] in warning[0] and flags[2] in warning[0]


def test_exposure_with_an_exr_output_is_a_warning(scene_dir, capsys):
    rc = main(["render", str(scene_dir / "s.xml"), "-o", str(scene_dir / "e.exr"),
               "--exposure", "1", "--width", "8", "--height", "6", "--spp", "1", "--quiet"])
    warning = [line for line in capsys.readouterr().err.splitlines()
               if "has no effect" in line]
    assert rc == 0 and len(warning) == 1 and "--exposure" in warning[0]
    assert (scene_dir / "e.exr").exists()
