"""Hostile BVH files (issue 16, items 5-7): deep chains, huge counts, values past float32,
thousands of End Sites. Each test is named after the defect it guards against."""
from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from usdemo.api import read_clip, write_clip
from usdemo.errors import InputError, OutputError

BASE = ("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\n"
        "MOTION\nFrames: 1\nFrame Time: 0.0333333\n1 2 3\n")


def chain(n: int) -> str:
    lines = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0",
             "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for i in range(1, n):
        lines += [f"JOINT j{i}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * n
    lines += ["MOTION", "Frames: 2", "Frame Time: 0.0333333"] + [" ".join(["0.5"] * (3 + 3 * n))] * 2
    return "\n".join(lines) + "\n"


def _write(tmp_path, text, name="x.bvh"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_defect_bvh_990_nested_joints_raise_recursionerror(tmp_path):
    for n in (990, 5000):
        clip = read_clip(_write(tmp_path, chain(n)))
        assert clip.n_joints == n + 1 and clip.skeleton.parents[-1] == n - 1
    out = write_clip(read_clip(_write(tmp_path, chain(990))), tmp_path / "deep.usda")
    assert read_clip(out).n_joints == 991


def test_deep_chain_errors_still_name_the_joint(tmp_path):
    text = chain(1200).replace("JOINT j700\n{\nOFFSET 0 1 0\n", "JOINT j700\n{\n", 1)
    with pytest.raises(InputError, match="JOINT j700 has no OFFSET"):
        read_clip(_write(tmp_path, text))
    with pytest.raises(InputError, match=r"ROOT j0 \(line 2\) is never closed"):
        read_clip(_write(tmp_path, chain(1200).replace("}\n}\nMOTION", "}\nMOTION")))


@pytest.mark.parametrize("old, new, message, line", [
    ("Frames: 1", "Frames: " + "1" * 5000, r"'Frames: 1111.*' is too large; expected at most 2147483647", 8),
    ("CHANNELS 3", "CHANNELS " + "3" * 5000, r"the channel count of Hips 3333.* is too large", 5),
    ("Frame Time: 0.0333333", "Frame Time: 0.5e" + "0" * 4999 + "1", "expected a positive frame time", 9),
    ("Frame Time: 0.0333333", "Frame Time: 1e-" + "1" * 5000, "expected a positive frame time", 9),
])
def test_defect_bvh_integers_over_4300_digits_raise_valueerror(tmp_path, old, new, message, line):
    with pytest.raises(InputError, match=message) as info:
        read_clip(_write(tmp_path, BASE.replace(old, new)))
    assert info.value.line == line and len(str(info.value)) < 400


def test_defect_bvh_20000_end_sites_under_one_joint_take_39_s(tmp_path):
    # quadratic `_End_k` naming took 39 s (100 s on a loaded machine); linear it takes well under
    # one. Run in a subprocess with a timeout: a hang guard, not a speed assertion.
    n = 20000
    text = BASE.replace("}\nMOTION", "End Site\n{\nOFFSET 0 1 0\n}\n" * n + "}\nMOTION")
    p = _write(tmp_path, text)
    code = ("import sys; from usdemo.api import read_clip; c = read_clip(sys.argv[1]); "
            "print(c.n_joints, c.joints[1], c.joints[2], c.joints[-1])")
    r = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True, timeout=60)
    assert r.stdout.split() == [str(n + 1), "Hips_End", "Hips_End_2", f"Hips_End_{n}"], r.stderr


def test_end_site_names_skip_names_already_taken(tmp_path):
    text = ("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
            "JOINT Hips_End_2\n{\nOFFSET 0 1 0\n}\n" + "End Site\n{\nOFFSET 0 1 0\n}\n" * 3 +
            "}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n1 2 3\n")
    clip = read_clip(_write(tmp_path, text))
    assert list(clip.joints) == ["Hips", "Hips_End_2", "Hips_End", "Hips_End_3", "Hips_End_4"]


@pytest.mark.parametrize("value", ["1e39", "-4e38", "1e308"])
def test_defect_bvh_position_past_float32_written_as_inf(tmp_path, value):
    clip = read_clip(_write(tmp_path, BASE.replace("\n1 2 3\n", f"\n1 {value} 3\n")))
    out = tmp_path / "o.usda"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "overflow encountered" must not escape either
        with pytest.raises(OutputError, match=r"x.bvh: the translation of joint 'Hips' at frame 0 \(.*\) is beyond "
                                              r"the float32 range USD stores it in"):
            write_clip(clip, out)
    assert not out.exists()


def test_float32_edge_still_writes(tmp_path):
    clip = read_clip(_write(tmp_path, BASE.replace("\n1 2 3\n", "\n1 3e38 3\n")))
    out = write_clip(clip, tmp_path / "o.usda")
    back = read_clip(out)
    assert np.isfinite(back.translations).all() and back.translations[0, 0, 1] == np.float32(3e38)


def test_defect_bvh_huge_values_warn_overflow_from_numpy(tmp_path):
    r = subprocess.run([sys.executable, "-W", "error", "-m", "usdemo", "inspect",
                        str(_write(tmp_path, BASE.replace("\n1 2 3\n", "\n1e308 1e308 1e308\n")))],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "overflow" not in r.stderr, r.stderr


def _peak_bytes(fn) -> int:
    import tracemalloc
    tracemalloc.start()
    try:
        fn()
    except InputError:
        pass
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


def test_defect_polars_row_of_3e6_numbers_takes_4_8_gb(tmp_path):
    # a row far longer than the hierarchy's channels went through fast_rows' row regex (386 MB
    # for 3e6 numbers) and, matching, through polars (4.8 GB); now it is counted, vectorised
    n = 1_000_000
    p = _write(tmp_path, BASE.replace("\n1 2 3\n", "\n" + " ".join(["0.5"] * n) + "\n"))
    with pytest.raises(InputError, match=f"expected 3 numbers on this motion row \\(one per channel\\), found {n}"):
        read_clip(p)
    budget = 6 * 8 * n  # 6x the float64 size of the numbers in the file
    assert _peak_bytes(lambda: read_clip(p)) < budget


def test_polars_is_not_used_for_thousands_of_columns(tmp_path):
    from usdemo.bvh import fast_rows
    p = _write(tmp_path, BASE)
    assert fast_rows.polars_rows(p, 10, fast_rows.MAX_COLUMNS + 1, min_bytes=0) is None


def test_defect_bvh_with_500000_joints_takes_4_6_gb(tmp_path):
    from usdemo.bvh.hierarchy import MAX_JOINTS
    joint = "JOINT j{}\n{{\nOFFSET 0 1 0\n}}\n"
    text = BASE.replace("}\nMOTION", "".join(joint.format(i) for i in range(MAX_JOINTS)) + "}\nMOTION")
    with pytest.raises(InputError, match=f"the hierarchy declares more than {MAX_JOINTS} joints") as info:
        read_clip(_write(tmp_path, text))
    assert info.value.line == 6 + 4 * (MAX_JOINTS - 1)


def test_a_bad_token_in_the_last_of_many_rows_is_found_and_named(tmp_path):
    rows = ["1 2 3"] * 20000
    rows[-1] = "1 2 x3"
    p = _write(tmp_path, BASE.replace("Frames: 1", "Frames: 20000").replace("\n1 2 3\n", "\n" + "\n".join(rows) + "\n"))
    with pytest.raises(InputError, match="expected a number, found 'x3'") as info:
        read_clip(p)
    assert (info.value.line, info.value.column) == (10 + 19999, 5)
    rows[-1] = "1 2 3 4"
    p.write_text(BASE.replace("Frames: 1", "Frames: 20000").replace("\n1 2 3\n", "\n" + "\n".join(rows) + "\n"))
    with pytest.raises(InputError, match="expected 3 numbers on this motion row .*found 4") as info:
        read_clip(p)
    assert (info.value.line, info.value.column) == (10 + 19999, 7)
