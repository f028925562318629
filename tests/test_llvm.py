"""Choosing a libLLVM for Dr.Jit (never 14 or 15)."""

import pytest

from rtref.core import llvm as _llvm


@pytest.mark.parametrize("name,version", [
    ("libLLVM-14.so.1", 14), ("libLLVM-15.so", 15), ("libLLVM.so.23.1", 23),
    ("libLLVM-19.so.1", 19), ("libLLVM.so.19.1", 19), ("libLLVM-17.dylib", 17),
    ("libLLVM.so", None), ("libLTO.so.23.1", None)])
def test_version_from_file_name(name, version):
    assert _llvm.llvm_version(name) == version


def test_user_choice_is_honoured_and_checked(tmp_path):
    good = tmp_path / "libLLVM.so.19.1"
    good.write_bytes(b"")
    assert _llvm.find_libllvm({"DRJIT_LIBLLVM_PATH": str(good)}) == good
    old = tmp_path / "libLLVM-15.so.1"
    old.write_bytes(b"")
    with pytest.raises(_llvm.LLVMNotFoundError, match="needs >= 16"):
        _llvm.find_libllvm({"DRJIT_LIBLLVM_PATH": str(old)})
    with pytest.raises(_llvm.LLVMNotFoundError, match="does not name a file"):
        _llvm.find_libllvm({"DRJIT_LIBLLVM_PATH": str(tmp_path / "missing.so")})


def test_pip_library_beats_old_system_ones(tmp_path, monkeypatch):
    pip_lib, system = tmp_path / "venv" / "lib", tmp_path / "sys"
    pip_lib.mkdir(parents=True)
    system.mkdir()
    for name in ("libLLVM-14.so.1", "libLLVM-15.so.1"):
        (system / name).write_bytes(b"")
    (pip_lib / "libLLVM.so.23.1").write_bytes(b"")
    monkeypatch.setattr(_llvm, "_pip_dirs", lambda: [pip_lib])
    monkeypatch.setattr(_llvm, "_system_dirs", lambda: [system])
    assert _llvm.find_libllvm({}) == pip_lib / "libLLVM.so.23.1"


def test_only_old_libraries_is_a_clear_error(tmp_path, monkeypatch):
    (tmp_path / "libLLVM-15.so.1").write_bytes(b"")
    monkeypatch.setattr(_llvm, "_pip_dirs", lambda: [])
    monkeypatch.setattr(_llvm, "_system_dirs", lambda: [tmp_path])
    with pytest.raises(_llvm.LLVMNotFoundError, match="karellen-llvm-core"):
        _llvm.find_libllvm({})


def test_newest_system_library_at_least_16(tmp_path, monkeypatch):
    for name in ("libLLVM-15.so.1", "libLLVM-16.so.1", "libLLVM-19.so.1"):
        (tmp_path / name).write_bytes(b"")
    monkeypatch.setattr(_llvm, "_pip_dirs", lambda: [])
    monkeypatch.setattr(_llvm, "_system_dirs", lambda: [tmp_path])
    assert _llvm.find_libllvm({}).name == "libLLVM-19.so.1"


def test_the_loaded_library_works():
    from rtref.core.backend import dr

    assert dr.detail.llvm_version()[0] >= 16
