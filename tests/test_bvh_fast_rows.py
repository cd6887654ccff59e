"""The optional polars row parser (usdemo.bvh.fast_rows) against the numpy one.

It must give the same float64 bits wherever it answers, and hand every other layout and every
malformed file back to numpy (which then writes the same error as without polars).
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from usdemo.api import read_clip
from usdemo.bvh import fast_rows
from usdemo.bvh.reader import BvhWarning
from usdemo.errors import InputError

from test_bvh_bad_input import CASES, HEADER, HIERARCHY

pytest.importorskip("polars", reason="the `fast` extra (polars) is not installed", exc_type=ImportError)


@pytest.fixture(autouse=True)
def _polars_for_small_files(monkeypatch):
    """The test files are tiny: let polars take them (it is skipped under MIN_BYTES)."""
    monkeypatch.setattr(fast_rows, "MIN_BYTES", 0)

N_CHANNELS = 9
FIRST_ROW_LINE = 19  # HIERARCHY is 15 lines, HEADER 3


def _numpy_rows(path):
    with open(path) as f:
        lines = f.read().splitlines()[FIRST_ROW_LINE - 1:]
    return np.array([[float(v) for v in line.split()] for line in lines if line.strip()])


def _write(tmp_path, rows_text: str | bytes, name="m.bvh"):
    path = tmp_path / name
    head = (HIERARCHY + HEADER).encode()
    path.write_bytes(head + (rows_text if isinstance(rows_text, bytes) else rows_text.encode()))
    return path


ANSWERED = {
    "plain": "0 1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16 17\n",
    "trailing_space": "0 1 2 3 4 5 6 7 8 \n9 10 11 12 13 14 15 16 17 \n",
    "trailing_space_on_some_rows": "0 1 2 3 4 5 6 7 8 \n9 10 11 12 13 14 15 16 17\n",
    "crlf": "0 1 2 3 4 5 6 7 8\r\n9 10 11 12 13 14 15 16 17\r\n",
    "no_final_newline": "0 1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16 17",
    "blank_lines_after": "0 1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16 17\n\n\n",
    "blank_line_before": "\n0 1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16 17\n",
    "number_forms": ".5 -.5 +1e3 4. 5E-2 -0 1.25e+2 0.1 0.3000000000000000444\n" * 2,
}

DECLINED = {  # numpy reads these (or refuses them); polars must not answer
    "double_space": "0  1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16 17\n",
    "tab": "0\t1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16 17\n",
    "leading_space": " 0 1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16 17\n",
    "blank_line_between": "0 1 2 3 4 5 6 7 8\n\n9 10 11 12 13 14 15 16 17\n",
    "cr_only": "0 1 2 3 4 5 6 7 8\r9 10 11 12 13 14 15 16 17\r",
    "short_row": "0 1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16\n",
    "long_row": "0 1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16 17 18\n",
    "long_row_after_trailing_space": "0 1 2 3 4 5 6 7 8 \n9 10 11 12 13 14 15 16 17 18\n",
    "glued": "0 1 2 3 4 5 6 7 8\n9 10 11 12 13 14 15 16-17 1\n",
    "word": "0 1 2 3 4 5 6 7 8\nMOTION\n",
}


@pytest.mark.parametrize("name", sorted(ANSWERED))
def test_answers_with_numpys_bits(tmp_path, name):
    path = _write(tmp_path, ANSWERED[name])
    rows = fast_rows.polars_rows(path, FIRST_ROW_LINE, N_CHANNELS)
    assert rows is not None, f"{name}: polars should read this layout"
    expected = _numpy_rows(path)
    assert rows.dtype == np.float64 and rows.shape == expected.shape
    np.testing.assert_array_equal(rows, expected)
    assert np.ascontiguousarray(rows).tobytes() == expected.tobytes()


@pytest.mark.parametrize("name", sorted(DECLINED))
def test_declines_what_it_cannot_read_exactly(tmp_path, name):
    path = _write(tmp_path, DECLINED[name])
    assert fast_rows.polars_rows(path, FIRST_ROW_LINE, N_CHANNELS) is None


def test_lone_cr_in_header_declines(tmp_path):
    """A CR-only line break in the header: polars would count one line fewer than the parser."""
    text = (HIERARCHY + HEADER).replace("\nMOTION\n", "\rMOTION\n") + "0 1 2 3 4 5 6 7 8\n" * 3
    path = tmp_path / "cr.bvh"
    path.write_bytes(text.encode())
    assert fast_rows.polars_rows(path, FIRST_ROW_LINE - 1, N_CHANNELS) is None
    assert read_clip(path).n_frames == 3  # numpy reads it


def test_small_files_are_left_to_numpy(tmp_path, monkeypatch):
    path = _write(tmp_path, ANSWERED["plain"])
    monkeypatch.setattr(fast_rows, "MIN_BYTES", path.stat().st_size + 1)
    assert fast_rows.polars_rows(path, FIRST_ROW_LINE, N_CHANNELS) is None
    assert fast_rows.polars_rows(path, FIRST_ROW_LINE, N_CHANNELS, min_bytes=0) is not None


def test_switched_off_by_variable(tmp_path, monkeypatch):
    path = _write(tmp_path, ANSWERED["plain"])
    monkeypatch.setenv(fast_rows.PARSER_VARIABLE, "numpy")
    assert not fast_rows.available()
    assert fast_rows.polars_rows(path, FIRST_ROW_LINE, N_CHANNELS) is None


def _read_both(path, monkeypatch):
    """The clip (or the InputError message) from each parser."""
    out = []
    for parser in ("polars", "numpy"):
        monkeypatch.setenv(fast_rows.PARSER_VARIABLE, parser)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", BvhWarning)  # Boxing_Toes' Frames: header
                out.append(read_clip(path))
        except InputError as exc:
            out.append(str(exc))
    return out


def _clips_identical(a, b):
    assert a.joints == b.joints
    assert a.translations.tobytes() == b.translations.tobytes()
    assert a.rotations.tobytes() == b.rotations.tobytes()
    assert a.fps == b.fps


@pytest.mark.parametrize("name", sorted(CASES))
def test_errors_are_the_same_with_or_without_polars(tmp_path, monkeypatch, name):
    content, *_ = CASES[name]
    path = tmp_path / f"{name}.bvh"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    messages = []
    for parser in ("polars", "numpy"):
        monkeypatch.setenv(fast_rows.PARSER_VARIABLE, parser)
        with pytest.raises(InputError) as info:
            read_clip(path)
        messages.append(str(info.value))
    assert messages[0] == messages[1]


def test_real_files_read_identically(data_dir, monkeypatch):
    """Every quirk file and a spread of Bandai files: the same clip from either parser, and
    polars answers for the Bandai layout (or the benchmark would measure numpy)."""
    quirks = sorted((data_dir / "bvh-quirks").glob("*.bvh"))
    bandai = sorted((data_dir / "bandai").rglob("*.bvh"))[::23]
    assert len(quirks) >= 20 and len(bandai) >= 10
    for path in quirks + bandai:
        a, b = _read_both(path, monkeypatch)
        if isinstance(a, str) or isinstance(b, str):
            assert a == b, path
        else:
            _clips_identical(a, b)
    monkeypatch.delenv(fast_rows.PARSER_VARIABLE)
    from usdemo.bvh.hierarchy import parse_hierarchy
    from usdemo.bvh.motion import parse_motion_header
    from usdemo.bvh.tokens import TokenStream
    for path in bandai:
        with open(path, encoding="utf-8-sig", newline=None) as f:
            ts = TokenStream(f, str(path))
            h = parse_hierarchy(ts)
            header = parse_motion_header(ts)
        assert fast_rows.polars_rows(path, header.first_row_line, h.n_channels) is not None, path


def test_a_polars_panic_falls_back_to_numpy(tmp_path, monkeypatch):
    """polars reports its own bugs as PanicException, which is not an Exception."""
    import polars as pl
    panic = getattr(pl.exceptions, "PanicException", None)
    if panic is None:
        pytest.skip("this polars has no PanicException")
    assert not issubclass(panic, Exception)
    path = _write(tmp_path, "0 1 2 3 4 5 6 7 8\n" * 3)

    def boom(*args, **kwargs):
        raise panic("simulated panic")

    monkeypatch.setattr(fast_rows, "_clean_table", boom)
    assert fast_rows.polars_rows(path, FIRST_ROW_LINE, N_CHANNELS) is None
    assert read_clip(path).n_frames == 3  # numpy read it
