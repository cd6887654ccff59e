"""usdemo preview: filmstrip PNG and GIF of stick figures."""
from __future__ import annotations

import sys

import numpy as np
import pytest

from usdemo import api, preview, samples
from usdemo.cli import main


@pytest.fixture
def layers(tmp_path):
    walk, run = tmp_path / "walk.usda", tmp_path / "run.usda"
    api.write_clip(samples.neutral_walk(), walk)
    api.write_clip(samples.neutral_run(), run)
    return walk, run


def _image(path):
    from PIL import Image
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB")), im.size


def test_preview_writes_a_readable_filmstrip(tmp_path, layers, capsys):
    out = tmp_path / "preview.png"
    assert main(["preview", *map(str, layers), "-o", str(out), "--frames", "5"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    pixels, (w, h) = _image(out)
    assert w >= 400 and h >= 300 and w > h  # 5 panels per row, 2 rows
    ink = np.any(pixels < 200, axis=-1).mean()  # share of non-white pixels
    assert 0.005 < ink < 0.3
    # left limbs blue and right limbs red are both drawn
    blue = np.all(np.abs(pixels.astype(int) - [0x1F, 0x5F, 0xBF]) < 40, axis=-1).sum()
    red = np.all(np.abs(pixels.astype(int) - [0xC8, 0x32, 0x2D]) < 40, axis=-1).sum()
    assert blue > 100 and red > 100


def test_preview_gif_is_animated(tmp_path):
    from PIL import Image
    short = tmp_path / "short.usda"  # half a cycle: a quick GIF
    api.write_clip(samples.neutral_walk(n_cycles=0.5), short)
    out = tmp_path / "p.png"
    assert main(["preview", str(short), "-o", str(out), "--gif", "--frames", "3"]) == 0
    assert out.is_file()
    with Image.open(tmp_path / "p.gif") as im:
        assert im.n_frames == samples.neutral_walk(n_cycles=0.5).n_frames
    only = tmp_path / "only.gif"
    assert main(["preview", str(short), "-o", str(only)]) == 0
    assert only.is_file() and not (tmp_path / "only.png").exists()


def test_preview_refuses_overwrite_and_bad_suffix(tmp_path, layers, capsys):
    out = tmp_path / "p.png"
    out.write_bytes(b"keep")
    assert main(["preview", str(layers[0]), "-o", str(out)]) == 1
    assert "exists; pass --force" in capsys.readouterr().err
    assert out.read_bytes() == b"keep"
    assert main(["preview", str(layers[0]), "-o", str(tmp_path / "p.jpg")]) == 1
    assert "must end in .png or .gif" in capsys.readouterr().err


def test_preview_without_matplotlib_says_how_to_install(tmp_path, layers, capsys, monkeypatch):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    assert main(["preview", str(layers[0]), "-o", str(tmp_path / "p.png")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("usdemo: error:") and "pip install 'usdemo[preview]'" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "p.png").exists()


def test_profile_view_puts_the_facing_to_the_right():
    walk = samples.neutral_walk()  # walks along +Z
    proj = preview.project(walk)
    assert proj.root_x[-1] - proj.root_x[0] > 1.0  # metres forward
    hips = list(proj.joints).index(walk.skeleton.index("Hips"))
    assert np.allclose(proj.xy[:, hips, 0], 0.0)  # pelvis-centred panels
    assert proj.xy[..., 1].min() > -0.05  # feet stay at the ground line (y = 0)


def test_frame_indices_are_even_and_include_both_ends():
    assert list(preview.frame_indices(11, 3)) == [0, 5, 10]
    assert list(preview.frame_indices(2, 6)) == [0, 1]


def test_preview_of_real_bvh(data_file, tmp_path):
    out = tmp_path / "bandai.png"
    walk = data_file("bandai/dataset-2/dataset-2_walk_exhausted_001.bvh")
    run = data_file("bandai/dataset-2/dataset-2_run_exhausted_001.bvh")
    assert main(["preview", str(walk), str(run), "-o", str(out), "--frames", "6"]) == 0
    pixels, (w, h) = _image(out)
    assert w > h and np.any(pixels < 200, axis=-1).mean() > 0.005


def test_preview_draws_a_skeleton_that_is_not_a_biped(tmp_path):
    from usdemo.testing import swinging_chain
    layer = tmp_path / "chain.usda"
    api.write_clip(swinging_chain(n_joints=3, n_frames=20), layer)
    out = tmp_path / "chain.png"
    assert main(["preview", str(layer), "-o", str(out), "--frames", "4"]) == 0
    pixels, _ = _image(out)
    assert np.any(pixels < 200, axis=-1).mean() > 0.001
