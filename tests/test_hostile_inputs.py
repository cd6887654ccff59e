"""Hostile input files and paths (issue 16, items 5, 7 and 8): every bad input ends in one
``usdemo: error:`` line naming the file (and line), never a traceback or a hang. Each test is
named after the defect it guards against."""
from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import threading

import pytest

from batch_support import synthetic_tree, write_job
from usdemo.batch.jobfile import load_job
from usdemo.batch.runner import BatchOptions, run_batch
from usdemo.errors import MAX_MESSAGE, InputError, UsdemoError, one_line
from usdemo.evaluate.cases import load_cases
from usdemo.joint_map import load_joint_map
from usdemo.paths import NAME_MAX, check_input_file, check_path_text
from usdemo.textdata import MAX_DEPTH, load_json, load_toml


def _usdemo(*args, cwd=None, timeout=60):
    return subprocess.run([sys.executable, "-m", "usdemo", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def _one_error_line(r):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1, r.stderr
    assert len(lines) == 1 and lines[0].startswith("usdemo: error: "), r.stderr
    return lines[0]


# -- paths ----------------------------------------------------------------------------------
def test_defect_any_command_given_a_name_over_255_bytes_raises_oserror(tmp_path):
    long = "a" * 300 + ".bvh"
    for args in (["convert", long, "-o", "out.usda"], ["inspect", long], ["check", long[:-4] + ".usda"]):
        line = _one_error_line(_usdemo(*args, cwd=tmp_path))
        assert f"{NAME_MAX} are allowed" in line and len(line) < 400


def test_defect_nul_in_a_path_raises_valueerror():
    with pytest.raises(InputError, match=r"input a\\0b.bvh: the path holds a NUL byte"):
        check_path_text("a\0b.bvh")
    with pytest.raises(InputError, match="NUL byte"):
        check_input_file("a\0b.bvh")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_defect_fifo_input_is_hashed_forever(tmp_path):
    fifo = tmp_path / "walk.bvh"
    os.mkfifo(fifo)
    # nobody writes to the FIFO: an open() of it would block for ever, so a hang fails the timeout
    line = _one_error_line(_usdemo("convert", str(fifo), "-o", str(tmp_path / "o.usda"), timeout=60))
    assert line == f"usdemo: error: {fifo}: is a FIFO (named pipe), expected a file to read"


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_defect_dev_zero_as_input_or_joint_map_is_read_forever(tmp_path):
    with pytest.raises(InputError, match="is a character device, expected a file to read"):
        from usdemo.api import read_clip
        read_clip("/dev/zero", "bvh")
    with pytest.raises(InputError, match="is a character device, expected a JSON joint-map file"):
        load_joint_map("/dev/zero")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_defect_fifo_as_a_batch_input_or_joint_map_hangs_the_plan(tmp_path):
    synthetic_tree(tmp_path)
    os.mkfifo(tmp_path / "map.json")
    job = write_job(tmp_path, """\
        [defaults]
        joint_map = "map.json"
        [components.tired]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"
        """)
    done = threading.Event()
    errors = []

    def run():
        try:
            run_batch(job, BatchOptions(workers=1, stream=io.StringIO(), dry_run=True))
        except UsdemoError as exc:
            errors.append(exc)
        done.set()

    threading.Thread(target=run, daemon=True).start()
    assert done.wait(60), "the plan blocked on the FIFO"
    assert errors and "is a FIFO (named pipe)" in str(errors[0]) and errors[0].line == 2


# -- JSON / TOML limits ---------------------------------------------------------------------
def test_defect_joint_map_nested_1e5_deep_raises_recursionerror(tmp_path):
    p = tmp_path / "map.json"
    p.write_text('{"target": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(InputError, match=f"nested more than {MAX_DEPTH} deep") as info:
        load_joint_map(p)
    assert (info.value.line, info.value.column) == (1, 11 + MAX_DEPTH)  # the '{' is level 1


def test_defect_joint_map_5000_digit_integer_raises_valueerror(tmp_path):
    p = tmp_path / "map.json"
    p.write_text('{\n  "Hips": ' + "7" * 5000 + "\n}")
    with pytest.raises(InputError, match="a number with 5000 digits in the joint map") as info:
        load_joint_map(p)
    assert (info.value.line, info.value.column) == (2, 11)


def test_defect_job_file_nested_1e5_deep_raises_recursionerror(tmp_path):
    p = tmp_path / "job.toml"
    p.write_text("[output]\ndir = 'out'\nx = " + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(InputError, match="nested more than") as info:
        load_job(p)
    assert info.value.line == 3


def test_defect_job_file_inline_tables_nested_deep(tmp_path):
    p = tmp_path / "job.toml"
    p.write_text("x = " + "{a=" * 3000 + "1" + "}" * 3000 + "\n")
    with pytest.raises(InputError, match="nested more than"):
        load_job(p)


def test_defect_job_file_5000_digit_integer_raises_valueerror(tmp_path):
    p = tmp_path / "job.toml"
    p.write_text("version = " + "1" * 5000 + "\n")
    with pytest.raises(InputError, match="a number with 5000 digits in the job file") as info:
        load_job(p)
    assert (info.value.line, info.value.column) == (1, 11)


def test_defect_job_intensity_1e400_as_an_integer_raises_overflowerror(tmp_path):
    synthetic_tree(tmp_path)
    job = write_job(tmp_path, """\
        [components.tired]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"
        [[apply]]
        components = "*"
        targets = "data/run_a.usda"
        intensities = [1%s]
        """ % ("0" * 400))
    with pytest.raises(InputError, match="intensities must be finite numbers, got 1000") as info:
        load_job(job)
    assert info.value.line == 7


def test_defect_job_file_nul_and_long_names_in_paths(tmp_path):
    synthetic_tree(tmp_path)
    base = """\
        [components.tired]
        neutral = "NEUTRAL"
        emotional = "data/walk_tired.usda"
        """
    for bad, problem in [("data/walk\\u0000.usda", "NUL byte"), ("data/" + "w" * 300 + ".usda", "305 bytes long")]:
        job = write_job(tmp_path, base.replace("NEUTRAL", bad))
        with pytest.raises(InputError, match=problem) as info:
            run_batch(job, BatchOptions(workers=1, stream=io.StringIO(), dry_run=True))
        assert info.value.line == 2 and len(str(info.value)) < 500


def test_defect_case_file_limits(tmp_path):
    p = tmp_path / "cases.toml"
    p.write_text("data_root = '.'\n[[case]]\nname = 'a'\nB = 'b'\nE = 'e'\nT = 't'\nG = 'g'\nrelation = 'same'\nsplit = 'tune'\nintensity = 1%s\n" % ("0" * 400))
    with pytest.raises(InputError, match="intensity must be a finite number"):
        load_cases(p, check_files=False)
    p.write_text("data_root = '.'\n[[case]]\nname = 'a'\nB = \"b\\u0000\"\nE = 'e'\nT = 't'\nG = 'g'\nrelation = 'same'\nsplit = 'tune'\n")
    with pytest.raises(InputError, match="B path .*NUL byte"):
        load_cases(p)
    p.write_text("data_root = '.'\n[[case]]\nname = 'a'\nB = '%s'\nE = 'e'\nT = 't'\nG = 'g'\nrelation = 'same'\nsplit = 'tune'\n" % ("b" * 300))
    with pytest.raises(InputError, match="300 bytes long"):
        load_cases(p)
    p.write_text("[[case]]\nname = " + "[" * 50_000 + "]" * 50_000 + "\n")
    with pytest.raises(InputError, match="nested more than"):
        load_cases(p)
    p.write_text("[[case]]\nname = " + "9" * 5000 + "\n")
    with pytest.raises(InputError, match="5000 digits"):
        load_cases(p)


def test_nesting_the_parsers_accept_is_accepted():
    assert load_json("[" * 300 + "]" * 300, "x.json") == json.loads("[" * 300 + "]" * 300)
    assert load_toml("a = " + "[" * 20 + "]" * 20, "x.toml")["a"]


def test_brackets_inside_strings_do_not_count_as_nesting():
    text = '{"a": "' + "[" * 5000 + '", "b": ' + "[" * 100_000 + "]" * 100_000 + "}"
    with pytest.raises(InputError) as info:
        load_json(text, "x.json")
    assert info.value.column == text.index('"b": ') + 5 + MAX_DEPTH  # the '{' is level 1


# -- messages -------------------------------------------------------------------------------
def test_defect_error_messages_spill_onto_several_lines():
    e = InputError("first cause\nsecond line\nthird", path="x.usda", line=3)
    assert str(e) == "x.usda:3: first cause (...)"
    e = InputError("y" * 100_000, path="x.usda")
    assert len(str(e)) <= len("x.usda: ") + MAX_MESSAGE
    assert one_line("a\r\rb") == "a (...)"
    assert one_line("nul\0tab\tend") == "nul\\x00tab\\tend"
