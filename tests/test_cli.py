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
    mi = pytest.importorskip("mitsuba")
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
