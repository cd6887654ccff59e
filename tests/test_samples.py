"""Procedural samples: a plausible humanoid, alternating feet, counter-swinging arms, a tired walk
that leans and shrinks its movements, deterministic output."""
from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from usdemo import samples
from usdemo.errors import UsdemoError


def _world(clip):
    pos, _ = clip.world()
    return pos, {n: i for i, n in enumerate(clip.joints)}


def test_skeleton():
    sk = samples.humanoid_skeleton()
    assert 18 <= sk.n_joints <= 24
    assert sk.joints[0] == "Hips" and sk.parents[0] == -1
    assert np.all(sk.parents[1:] < np.arange(1, sk.n_joints)) and np.all(sk.parents[1:] >= 0)
    for name in ("Spine", "Neck", "Head", "LeftArm", "RightForeArm", "LeftUpLeg", "RightFoot"):
        sk.index(name)
    rest, _ = sk.rest_world()
    height = rest[:, 1].max() - (rest[:, 1].min() - 2.0)  # toes sit 2 cm above the ground
    assert 150 < height < 200  # cm, Y up
    assert rest[sk.index("LeftHand"), 0] > 0 > rest[sk.index("RightHand"), 0]  # left is +X


@pytest.mark.parametrize("make", [samples.neutral_walk, samples.tired_walk, samples.neutral_run])
def test_gait_is_plausible(make):
    clip = make()
    assert clip.meters_per_unit == 0.01 and clip.up_axis == "Y"
    pos, j = _world(clip)
    hips = pos[:, j["Hips"]]
    rel = pos - hips[:, None]
    lf, rf = rel[:, j["LeftFoot"], 2], rel[:, j["RightFoot"], 2]
    lh, rh = rel[:, j["LeftHand"], 2], rel[:, j["RightHand"], 2]
    assert np.corrcoef(lf, rf)[0, 1] < -0.8      # feet alternate
    assert np.corrcoef(lh, lf)[0, 1] < -0.8      # each arm swings against its leg
    assert np.corrcoef(rh, rf)[0, 1] < -0.8
    assert np.corrcoef(lh, rh)[0, 1] < -0.8
    # the root travels forward, cycle after cycle
    gait = clip.metadata["gait"]
    per_cycle = int(round(clip.fps / gait["cadence"]))
    assert np.all(np.diff(hips[::per_cycle, 2]) > 50.0)
    # the lowest sole touches the ground (y = 0) and nothing goes below it
    soles = np.stack([pos[:, j["LeftFoot"], 1] - 8, pos[:, j["RightFoot"], 1] - 8,
                      pos[:, j["LeftToeBase"], 1] - 2, pos[:, j["RightToeBase"], 1] - 2]).min(axis=0)
    assert soles.min() > -1e-6
    if gait["flight"] == 0:
        np.testing.assert_allclose(soles, 0.0, atol=1e-6)
    # the root never steps backwards, and the stance foot (the one moving back relative to the
    # hips while the other swings forward) stays planted
    assert np.all(np.diff(hips[:, 2]) > 0)
    back = rel[1:, [j["LeftFoot"], j["RightFoot"]], 2] - rel[:-1, [j["LeftFoot"], j["RightFoot"]], 2]
    stance = np.where(back[:, 0] <= back[:, 1], j["LeftFoot"], j["RightFoot"])
    frames = np.arange(clip.n_frames - 1)
    slip = pos[frames + 1, stance, 2] - pos[frames, stance, 2]
    assert np.abs(slip).max() < 1e-6
    # rotations are continuous over frames
    assert np.all(np.sum(clip.rotations[1:] * clip.rotations[:-1], axis=-1) >= 0)


def test_tired_walk_differs_as_tired():
    neutral, tired = samples.neutral_walk(), samples.tired_walk()
    frames_per_cycle = [c.n_frames / c.metadata["gait"]["n_cycles"] for c in (neutral, tired)]
    assert frames_per_cycle[1] > 1.15 * frames_per_cycle[0]  # slower cadence

    def stats(clip):
        pos, j = _world(clip)
        rel = pos - pos[:, [j["Hips"]]]
        lean = rel[:, j["Head"], 2].mean()                     # head ahead of the hips, cm
        arm = np.ptp(rel[:, j["LeftHand"], 2])                 # hand swing, cm
        stride = np.ptp(rel[:, j["LeftFoot"], 2])              # foot excursion, cm
        speed = (pos[-1, 0, 2] - pos[0, 0, 2]) / clip.duration
        return lean, arm, stride, speed

    n, t = stats(neutral), stats(tired)
    assert t[0] > n[0] + 5.0          # leans forward
    assert t[1] < 0.7 * n[1]          # smaller arm swing
    assert t[2] < 0.9 * n[2]          # smaller stride
    assert t[3] < 0.8 * n[3]          # slower


def test_run_is_faster_than_walk():
    walk, run = samples.neutral_walk(), samples.neutral_run()
    speed = [(c.world()[0][-1, 0, 2] - c.world()[0][0, 0, 2]) / c.duration for c in (walk, run)]
    assert speed[1] > 1.5 * speed[0]
    assert run.n_frames / run.metadata["gait"]["n_cycles"] < walk.n_frames / walk.metadata["gait"]["n_cycles"]


def test_deterministic_and_parameterised():
    a, b = samples.neutral_walk(), samples.neutral_walk()
    np.testing.assert_array_equal(a.rotations, b.rotations)
    np.testing.assert_array_equal(a.translations, b.translations)
    long = samples.neutral_walk(n_cycles=4, fps=60)
    assert long.fps == 60 and long.n_frames == int(round(4 * 60 / samples.NEUTRAL_WALK.cadence)) + 1
    steady = samples.neutral_walk(speed=100.0)
    z = steady.translations[:, 0, 2]
    np.testing.assert_allclose(np.diff(z) * steady.fps, 100.0)
    small = samples.neutral_walk(amplitude=0.5)
    assert np.ptp(small.world()[0][:, small.skeleton.index("LeftHand"), 2] - small.translations[:, 0, 2]) < \
        np.ptp(a.world()[0][:, a.skeleton.index("LeftHand"), 2] - a.translations[:, 0, 2])
    leaning = samples.neutral_walk(lean=20.0)
    assert leaning.metadata["gait"] == dataclasses.asdict(dataclasses.replace(samples.NEUTRAL_WALK, lean=20.0))


@pytest.mark.parametrize("bad", [{"cadence": 0}, {"fps": -30}, {"n_cycles": float("nan")},
                                 {"speed": float("inf")}])
def test_bad_gait_parameters(bad):
    with pytest.raises(UsdemoError, match="gait"):
        samples.neutral_walk(**bad)


def test_samples_and_rotations_import_without_scipy():
    # scipy.spatial is ~0.2 s; `usdemo --help` imports both modules (cli/demo imports samples)
    code = "import sys, usdemo.samples, usdemo.rotations; print('scipy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
