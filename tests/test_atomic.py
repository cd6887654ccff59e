"""Atomic output: nothing half-written, inputs never overwritten, --force semantics."""
from __future__ import annotations

import pytest

from usdemo.atomic import atomic_output, sha256_file
from usdemo.errors import OutputError


def test_success_renames_and_leaves_no_temp(tmp_path):
    out = tmp_path / "a.usda"
    with atomic_output(out) as tmp:
        assert tmp.suffix == ".usda" and tmp.parent == tmp_path
        tmp.write_text("x")
    assert out.read_text() == "x"
    assert [p.name for p in tmp_path.iterdir()] == ["a.usda"]
    plain = tmp_path / "plain"
    plain.write_text("y")
    assert out.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777  # not mkstemp's 0600


def test_failure_leaves_previous_content(tmp_path):
    out = tmp_path / "a.usda"
    out.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_output(out, force=True) as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert out.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.usda"]


def test_existing_needs_force_and_input_is_refused(tmp_path):
    inp = tmp_path / "in.usda"
    inp.write_text("input")
    with pytest.raises(OutputError, match="--force"):
        with atomic_output(inp):
            pass
    with pytest.raises(OutputError, match="input"):
        with atomic_output(tmp_path / "." / "in.usda", inputs=[inp], force=True):
            pass
    assert inp.read_text() == "input"


def test_sha256(tmp_path):
    p = tmp_path / "f"
    p.write_bytes(b"abc")
    assert sha256_file(p) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"


def test_a_writer_error_names_the_output_not_the_temporary_file(tmp_path):
    from usdemo.errors import UsdemoError
    out = tmp_path / "shot.usda"
    with pytest.raises(UsdemoError) as info:
        with atomic_output(out) as tmp:
            (tmp.parent / (tmp.stem + ".Xq3z")).write_text("a writer's own temporary file")
            raise UsdemoError(f"cannot write the layer {tmp}: disk full", path=tmp)
    assert info.value.path == str(out)
    assert str(tmp) not in str(info.value) and str(out) in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_an_output_below_a_file_is_refused(tmp_path):
    (tmp_path / "notes.toml").write_text("x")
    with pytest.raises(OutputError, match="notes.toml is a file, not a directory"):
        with atomic_output(tmp_path / "notes.toml" / "sub" / "p.png"):
            pass
