"""Fidelity of BVH -> UsdSkel: the joint positions pxr computes from the written layer equal the
BVH reader's forward kinematics and an independent reference evaluator (tests/bvh_reference.py).

For every BVH in bvh-quirks and 24 Bandai files (a fixed spread over both datasets), the layer
is written as .usdc, opened with pxr, and ``UsdSkel.SkeletonQuery.ComputeJointSkelTransforms``
is evaluated at each compared frame (every frame; 5000 evenly spaced ones for longer files: FK
itself runs over all frames). Positions must agree within 1e-4 of the skeleton's rest height.
Skel space is world space here: the SkelRoot carries no transform.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdSkel

from bvh_reference import reference_world_positions
from usdemo.api import read_clip, write_clip

MAX_FRAMES = 5000
TOLERANCE = 1e-4  # of the skeleton height


def _data() -> Path | None:
    raw = os.environ.get("USDEMO_DATA")
    return Path(raw) if raw else None


def _quirk_files() -> list[str]:
    root = _data()
    if root is None or not (root / "bvh-quirks").is_dir():
        # the data_dir fixture skips or fails these with the reason
        return ["bvh-quirks/(all files)"]
    return sorted(f"bvh-quirks/{p.name}" for p in (root / "bvh-quirks").glob("*.bvh"))


def _bandai_files() -> list[str]:
    root = _data()
    if root is None or not (root / "bandai").is_dir():
        return ["bandai/(24 files)"]
    out = []
    for ds, count in (("dataset-1", 16), ("dataset-2", 8)):
        files = sorted((root / "bandai" / ds).glob("*.bvh"))
        step = max(1, len(files) // count)
        out += [f"bandai/{ds}/{p.name}" for p in files[::step][:count]]
    return out


def frames_to_compare(n: int) -> np.ndarray:
    return np.arange(n) if n <= MAX_FRAMES else np.unique(np.linspace(0, n - 1, MAX_FRAMES).round().astype(int))


def pxr_positions(path: Path, frames: np.ndarray) -> np.ndarray:
    """(len(frames), J, 3) joint positions in skel space, from pxr."""
    stage = Usd.Stage.Open(str(path))
    root = stage.GetDefaultPrim()
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(root), Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(UsdSkel.Skeleton(root.GetChild("Skeleton")))
    assert query and query.GetAnimQuery()
    return np.stack([np.array(query.ComputeJointSkelTransforms(Usd.TimeCode(int(f))))[:, 3, :3] for f in frames])


def check_file(path: Path, tmp_path: Path) -> None:
    warnings: list[str] = []
    clip = read_clip(path, warn=warnings.append)
    out = write_clip(clip, tmp_path / "out.usdc")
    frames = frames_to_compare(clip.n_frames)
    ours, _ = clip.world()
    got = pxr_positions(out, frames)
    names, ref = reference_world_positions(path, frames=frames)
    assert list(names) == list(clip.joints)
    tol = TOLERANCE * clip.skeleton.height()
    err_fk = np.abs(got - ours[frames]).max()
    err_ref = np.abs(got - ref).max()
    assert err_fk <= tol, f"pxr vs clip.world(): max error {err_fk:.3g} > {tol:.3g}"
    assert err_ref <= tol, f"pxr vs reference: max error {err_ref:.3g} > {tol:.3g}"


@pytest.mark.parametrize("rel", _quirk_files())
def test_quirk_file(rel, data_file, tmp_path):
    check_file(data_file(rel), tmp_path)


@pytest.mark.parametrize("rel", _bandai_files())
def test_bandai_file(rel, data_file, tmp_path):
    check_file(data_file(rel), tmp_path)


def test_enough_files_are_covered(data_dir):
    assert len(_quirk_files()) >= 21
    assert len(_bandai_files()) >= 20
