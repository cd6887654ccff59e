"""Broken BVH files: each a one-line InputError naming the file, line (column) and what was expected,
through usdemo.api.read_clip and through ``usdemo convert`` (exit code 1, no output, no traceback)."""
from __future__ import annotations

import numpy as np
import pytest

from usdemo.api import read_clip
from usdemo.cli import COMMANDS, main
from usdemo.errors import InputError

HIERARCHY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
"""
HEADER = "MOTION\nFrames: 3\nFrame Time: 0.04\n"  # lines 16-18; rows start on line 19
ROWS = ["0 0 0 0 0 0 0 0 0", "1 1 1 1 1 1 1 1 1", "2 2 2 2 2 2 2 2 2"]


def _motion(row2: str) -> str:
    return HIERARCHY + HEADER + "\n".join([ROWS[0], row2, ROWS[2]]) + "\n"


GOOD = HIERARCHY + HEADER + "\n".join(ROWS) + "\n"

# name -> (file text or bytes, line, column or None, regex the message must match)
CASES = {
    "truncated_rows": (HIERARCHY + HEADER + "\n".join(ROWS[:2]) + "\n", 21, None,
                       r"truncated file: 'Frames: 3' \(line 17\) but only 2 motion rows follow; expected 3"),
    "truncated_mid_row": (HIERARCHY + HEADER + ROWS[0] + "\n" + ROWS[1] + "\n2 2 2 2", 21, None,
                          r"expected 9 numbers on this motion row .* found 4"),
    "truncated_hierarchy": (HIERARCHY[:150], 10, None,
                            r"JOINT Chest \(line 6\) is never closed; expected '\}', found the end of the file"),
    "missing_motion": (HIERARCHY, 16, None, r"missing MOTION section: expected MOTION"),
    "too_few_numbers": (_motion("1 1 1 1 1 1 1 1"), 20, None, r"expected 9 numbers on this motion row .* found 8"),
    "too_many_numbers": (_motion("1 1 1 1 1 1 1 1 1 1"), 20, 19,
                         r"expected 9 numbers on this motion row .* found 10"),
    "first_row_too_many": (HIERARCHY + HEADER + "0 0 0 0 0 0 0 0 0 0\n" * 3, 19, 19,
                           r"expected 9 numbers .* found 10"),
    "non_numeric_token": (_motion("1 1 1 abc 1 1 1 1 1"), 20, 7, r"expected a number, found 'abc'"),
    "glued_numbers": (_motion("1 1 1 0.0-7.5 1 1 1 1"), 20, 7,
                      r"numbers run together in '0.0-7.5'; expected whitespace between numbers"),
    "glued_offset": (GOOD.replace("OFFSET 0 10 0", "OFFSET 0 10-5 0"), 8, 14,
                     r"expected OFFSET Y of Chest \(a number\), found '10-5'"),
    "duplicate_joint": (GOOD.replace("JOINT Chest", "JOINT Hips"), 6, 3,
                        r"duplicate joint name 'Hips' \(first declared on line 2\); expected unique"),
    "huge_frames_header": (GOOD.replace("Frames: 3", "Frames: 999999999"), 22, None,
                           r"'Frames: 999999999' \(line 17\) but only 3 motion rows follow"),
    "empty_file": ("", 1, None, r"empty file, expected a BVH file starting with HIERARCHY"),
    "blank_file": ("\n  \n\t\n", 1, None, r"empty file"),
    "binary_file": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)), 3, None,
                    r"binary data \(a NUL byte\); expected a BVH text file"),
    "not_utf8": (b"HIERARCHY\nROOT \xff\xfe\n{\n", 2, None, r"not UTF-8 text .*expected a BVH text file"),
    "nan_value": (_motion("1 1 1 1 nan 1 1 1 1"), 20, 9, r"non-finite value 'nan'; expected a finite number"),
    "inf_value": (_motion("1 1 1 1 1 1 1 -inf 1"), 20, 15, r"non-finite value '-inf'"),
    "overflowing_value": (_motion("1 1 1 1 1 1 1 1e999 1"), 20, 15, r"'1e999' overflows a 64-bit float"),
    "unknown_channel": (GOOD.replace("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"), 9, 16,
                        r"unknown channel name 'Wrotation' in Chest \(channel 1 of 3\); expected one of "
                        r"Xposition"),
    "channel_count_too_high": (GOOD.replace("CHANNELS 3", "CHANNELS 4"), 10, 5,
                               r"'CHANNELS 4' in Chest lists only 3 channel names; expected 4, found 'End'"),
    "duplicate_channel": (GOOD.replace("Zrotation Xrotation Yrotation\n  JOINT",
                                       "Zrotation Xrotation Xrotation\n  JOINT"), 5, 64,
                          r"channel 'Xrotation' appears twice in Hips"),
    "extra_closing_brace": (HIERARCHY + "}\n" + HEADER + "\n".join(ROWS) + "\n", 16, 1,
                            r"unbalanced braces: '\}' without a matching '\{'"),
    "missing_closing_brace": (HIERARCHY[:-2] + HEADER + "\n".join(ROWS) + "\n", 15, 1,
                              r"unbalanced braces: ROOT Hips \(line 2\) is never closed"),
    "missing_frames_line": (HIERARCHY + "MOTION\nFrame Time: 0.04\n" + "\n".join(ROWS) + "\n", 17, 1,
                            r"expected 'Frames: <value>', found 'Frame Time: 0.04'"),
    "zero_frame_time": (GOOD.replace("Frame Time: 0.04", "Frame Time: 0"), 18, 13,
                        r"expected a positive frame time"),
    "negative_frames": (GOOD.replace("Frames: 3", "Frames: -3"), 17, 9, r"expected a whole number of frames"),
    "no_rows": (HIERARCHY + HEADER, 19, None, r"only 0 motion rows follow"),
    "trailing_text": (GOOD + "the end\n", 22, 1, r"expected a number, found 'the'"),
    "not_bvh": ("hello world\n", 1, 1, r"expected HIERARCHY"),
    "missing_offset": (GOOD.replace("    OFFSET 0 10 0\n", ""), 6, 3, r"JOINT Chest has no OFFSET"),
    "no_channels_at_all": ("HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n}\n" + HEADER + "\n\n", 2, None,
                           r"declares no CHANNELS"),
}


def _write(tmp_path, name, content):
    p = tmp_path / f"{name}.bvh"
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content, newline="")
    return p


def test_the_good_file_reads(tmp_path):
    clip = read_clip(_write(tmp_path, "good", GOOD))
    assert clip.n_frames == 3 and clip.joints == ("Hips", "Chest", "Chest_End")


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_file_raises_one_line_input_error(tmp_path, name):
    content, line, column, pattern = CASES[name]
    p = _write(tmp_path, name, content)
    before = p.read_bytes()
    with pytest.raises(InputError, match=pattern) as info:
        read_clip(p)
    exc = info.value
    assert exc.path == str(p)
    assert (exc.line, exc.column) == (line, column)
    text = str(exc)
    assert "\n" not in text
    assert text.startswith(f"{p}:{line}:" if column is None else f"{p}:{line}:{column}:")
    assert p.read_bytes() == before


def test_crlf_file_errors_count_lines_like_lf(tmp_path):
    content, line, column, pattern = CASES["glued_numbers"]
    p = _write(tmp_path, "crlf", content.replace("\n", "\r\n"))
    with pytest.raises(InputError, match=pattern) as info:
        read_clip(p)
    assert (info.value.line, info.value.column) == (line, column)


def test_huge_frames_header_allocates_nothing_from_the_header(tmp_path):
    import tracemalloc
    p = _write(tmp_path, "huge", CASES["huge_frames_header"][0])
    tracemalloc.start()
    try:
        with pytest.raises(InputError):
            read_clip(p)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 10_000_000  # 999999999 frames of 9 channels would be 72 GB


def test_more_rows_than_frames_header_warns_through_option(tmp_path):
    p = _write(tmp_path, "more", GOOD.replace("Frames: 3", "Frames: 2"))
    seen: list[str] = []
    clip = read_clip(p, warn=seen.append)
    assert clip.n_frames == 3
    assert seen == [f"{p}:17: 'Frames: 2' but 3 complete motion rows follow; reading all 3"]


@pytest.mark.skipif("convert" not in COMMANDS, reason="the convert command is not registered")
@pytest.mark.parametrize("name", ["truncated_rows", "glued_numbers", "binary_file", "duplicate_joint",
                                  "empty_file", "nan_value", "missing_motion", "unknown_channel",
                                  "extra_closing_brace", "huge_frames_header", "too_many_numbers",
                                  "non_numeric_token"])
def test_cli_convert_refuses_bad_file(tmp_path, capsys, name):
    content, line, column, pattern = CASES[name]
    p = _write(tmp_path, name, content)
    out = tmp_path / f"{name}.usda"
    rc = main(["convert", str(p), "-o", str(out)])
    captured = capsys.readouterr()
    assert rc == 1
    assert not out.exists()
    assert sorted(x.name for x in tmp_path.iterdir()) == [p.name]  # no temporary left behind
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"usdemo: error: {p}:{line}:")
    assert "Traceback" not in captured.err and "Traceback" not in captured.out


@pytest.mark.skipif("convert" not in COMMANDS, reason="the convert command is not registered")
def test_cli_convert_reads_good_file(tmp_path, capsys):
    p = _write(tmp_path, "good", GOOD)
    out = tmp_path / "good.usda"
    assert main(["convert", str(p), "-o", str(out)]) == 0
    assert out.exists()
    np.testing.assert_array_equal(read_clip(p).translations[:, 0, 0], [0, 1, 2])
