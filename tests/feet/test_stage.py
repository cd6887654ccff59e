"""The feet stage (usdemo.feet) and the post-process hook the host runs it through.

Every estimator, a plugin's too, goes through it: on real captures its feet skate no more than
the target's; where the estimator changed nothing it changes nothing; a plugin post-process
runs; a wrong signature is refused; --feet off gives the estimator's own output; the output's
provenance records the mode.
"""
from __future__ import annotations

import os

import numpy as np
import pytest
from pxr import Sdf

import usdemo
from usdemo import api
from usdemo.cli import main
from usdemo.clip import Clip
from usdemo.errors import PluginError, UsdemoError
from usdemo import rotations as rot
from usdemo.feet import plant, unchanged
from usdemo.feet.ik import hold_targets, legs
from usdemo.feet.lock import root_joint
from usdemo.metrics import plausibility
from usdemo.params import Param
from usdemo.plugins import get_host
from usdemo.records import PostProcessSpec
from usdemo.testing import humanoid_clips, registered_plugin, swinging_chain

ESTIMATORS = ("variance-bbox", "posture-amplitude", "relation-aware", "fourier")


@pytest.fixture(scope="module")
def clips() -> tuple[Clip, Clip, Clip]:
    return humanoid_clips()


def _usdemo_data(path) -> dict:
    from usdemo.usd.stage_util import from_usd_dict
    return from_usd_dict(dict(Sdf.Layer.OpenAsAnonymous(os.fspath(path)).customLayerData)["usdemo"])


def test_every_estimator_is_installed():
    assert set(ESTIMATORS) <= set(get_host().names("estimator"))
    assert get_host().names("postprocess")[0] == "feet"


# -- where the estimator changed nothing, the stage changes nothing ----------------------------
@pytest.mark.parametrize("estimator", ESTIMATORS)
def test_e_equals_b_gives_t(clips, estimator):
    """The stage leaves alone an output that is T: bit for bit for the built-ins, and for the
    Fourier plugin (whose series give T back to rounding) its own output unchanged."""
    b, _, t = clips
    o = api.transfer(b, b, t, estimator=estimator)[0]
    raw = api.transfer(b, b, t, estimator=estimator, feet="off")[0]
    np.testing.assert_array_equal(o.rotations, raw.rotations)
    np.testing.assert_array_equal(o.translations, raw.translations)
    assert [(s["name"], s["changed"]) for s in o.metadata["postprocess"]] == [("feet", False)]
    if estimator != "fourier":
        np.testing.assert_array_equal(o.rotations, t.rotations)
        np.testing.assert_array_equal(o.translations, t.translations)
    assert np.max(np.abs(np.einsum("fjc,fjc->fj", o.rotations, t.rotations))) <= 1 + 1e-12
    assert np.min(np.abs(np.einsum("fjc,fjc->fj", o.rotations, t.rotations))) > np.cos(0.5e-6)


def test_unchanged_is_to_rounding_not_more(clips):
    _, _, t = clips
    flipped = t.replace(rotations=-t.rotations)                    # q and -q: the same pose
    assert unchanged(t, flipped)
    turned = np.array(t.rotations)
    turned[:, 3] = rot.compose_unit(rot.from_axis_angle(np.array([1.0, 0.0, 0.0]), 1e-4), turned[:, 3])
    assert not unchanged(t, t.replace(rotations=turned))
    moved = np.array(t.translations)
    moved[:, 0, 0] += 1e-3
    assert not unchanged(t, t.replace(translations=moved))
    assert not unchanged(t, t.resample(t.n_frames - 1))


@pytest.mark.parametrize("estimator", ESTIMATORS)
def test_intensity_zero_gives_t_itself(clips, estimator):
    b, e, t = clips
    c = api.extract(b, e, estimator=estimator)
    assert api.apply(c, t, intensity=0.0) is t


def test_nothing_to_do_returns_the_output_itself(clips):
    b, e, t = clips
    assert plant(t, t) is t                                   # unchanged
    raw = api.transfer(b, e, t, estimator="posture-amplitude", feet="off")[0]
    assert plant(t, raw, "off") is raw
    chain = swinging_chain(n_joints=4)                        # no pelvis, no legs: no feet
    turned = chain.replace(rotations=chain.rotations[:, ::-1].copy())
    assert plant(chain, turned) is turned
    with pytest.raises(UsdemoError, match="feet mode 'glued'"):
        plant(t, raw, "glued")
    with pytest.raises(UsdemoError, match="one skeleton"):
        plant(t, chain)


# -- what the stage does --------------------------------------------------------------------------
def test_stage_changes_only_the_root_travel_and_the_legs(clips):
    b, e, t = clips
    raw = api.transfer(b, e, t, estimator="variance-bbox", feet="off")[0]
    o = plant(t, raw, ik_until=0.0)  # every IK pass (by default the root alone suffices here)
    assert plausibility.foot_skating(o) < 0.5 * plausibility.foot_skating(raw)
    assert plausibility.foot_skating(plant(t, raw)) <= plausibility.foot_skating(t)
    assert plausibility.bone_length_deviation(o, t)[0] < 1e-9
    r = root_joint(t)
    others = np.delete(np.arange(t.n_joints), r)
    np.testing.assert_array_equal(o.translations[:, others], raw.translations[:, others])
    np.testing.assert_array_equal(o.translations[:, r, 1], raw.translations[:, r, 1])  # heights are O's
    leg_joints = {j for leg in legs(t) for j in leg[:3]}
    assert [t.joints[j] for j in legs(t)[0]] == ["LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"]
    unchanged = [j for j in range(t.n_joints) if j not in leg_joints]
    np.testing.assert_array_equal(o.rotations[:, unchanged], raw.rotations[:, unchanged])
    assert not np.array_equal(o.rotations, raw.rotations)


def test_smoothing_trades_a_little_sliding_for_a_smoother_root(clips):
    b, e, t = clips
    raw = api.transfer(b, e, t, estimator="posture-amplitude", feet="off")[0]
    smooth, exact = plant(t, raw, ik=False), plant(t, raw, ik=False, smoothing=0.0)
    # (<= up to rounding: on this clip smoothing moves no planted frame, so the two can tie)
    assert plausibility.foot_skating(exact) <= plausibility.foot_skating(smooth) + 1e-12
    assert plausibility.jerk(smooth) < plausibility.jerk(exact)


def test_target_mode_keeps_the_targets_own_sliding(clips):
    """'target': feet move as T's do while T plants them, so O skates about as T does."""
    b, e, t = clips
    raw = api.transfer(b, e, t, estimator="posture-amplitude", feet="off")[0]
    planted, follow = plant(t, raw, "planted"), plant(t, raw, "target", ik=False)
    s_t = plausibility.foot_skating(t)
    assert plausibility.foot_skating(planted) < 0.25 * s_t          # the synthetic run skates (0.41 m/s)
    assert abs(plausibility.foot_skating(follow) - s_t) < 0.5 * s_t
    assert plausibility.foot_skating(planted) < plausibility.foot_skating(follow)


def test_hold_targets_pivot_and_release():
    """A foot sliding +x at 1 cm/frame: held from landing (ankle pivot, then toe), released over 4 frames."""
    f = 12
    ankle = np.zeros((f, 3))
    ankle[:, 0] = 0.01 * np.arange(f)
    toe = ankle + [0.1, 0.0, 0.0]
    c_ankle = np.zeros(f, bool)
    c_ankle[2:6] = True
    c_toe = np.zeros(f, bool)
    c_toe[4:8] = True
    up = np.array([0.0, 1.0, 0.0])
    for toe_first in (True, False):
        delta = hold_targets(ankle, toe, c_ankle, c_toe, up, release=4, toe_first=toe_first)
        held = ankle + delta
        np.testing.assert_allclose(held[2:8, 0], held[2, 0])      # frames 2-7: no horizontal motion
        np.testing.assert_allclose(delta[:2], 0.0)
        np.testing.assert_allclose(delta[8:12, 0], delta[7, 0] * np.array([4, 3, 2, 1]) / 5)
        np.testing.assert_allclose(delta[:, 1:], 0.0)


# -- real captures: every estimator's feet no worse than the target's ------------------------------
D2 = "bandai/dataset-2/dataset-2_{}.bvh"
REAL = {"same": ("walk_normal_001", "walk_active_001", "walk_normal_002"),
        "related": ("walk_normal_001", "walk_active_001", "walk-turn-left_normal_001"),
        "other": ("walk_normal_001", "walk_active_001", "run_normal_001")}


@pytest.mark.parametrize("relation", sorted(REAL))
def test_real_skating_no_worse_than_the_target(data_file, relation):
    b, e, t = (api.read_clip(data_file(D2.format(n))) for n in REAL[relation])
    s_t = plausibility.foot_skating(t)
    for name in ESTIMATORS:
        raw = api.transfer(b, e, t, estimator=name, feet="off")[0]
        o = plant(t, raw)
        s_o = plausibility.foot_skating(o)
        assert s_o <= s_t, f"{name}, {relation}: skating {s_o:.3f} m/s against the target's {s_t:.3f}"
        assert plausibility.bone_length_deviation(o, t)[0] < 1e-9
        # the host runs the same stage
        hosted = api.transfer(b, e, t, estimator=name)[0]
        np.testing.assert_array_equal(hosted.rotations, o.rotations)
        np.testing.assert_array_equal(hosted.translations, o.translations)


# -- the hook ------------------------------------------------------------------------------------
class Lift:
    """A plugin post-process: raises the root by ``height`` units."""

    @staticmethod
    def run(target, output, params):
        tr = np.array(output.translations)
        tr[:, 0, 1] += params["height"]
        return output.replace(translations=tr)

    @usdemo.hookimpl
    def usdemo_postprocesses(self):
        return [PostProcessSpec("lift", "raises the root", run=self.run, version="2",
                                params={"height": Param(1.0, "units")})]


def test_plugin_postprocess_runs_after_the_feet(clips, tmp_path):
    b, e, t = clips
    with registered_plugin(Lift(), name="lift-plugin"):
        planted = api.transfer(b, e, t, estimator="posture-amplitude")[0]
        o = api.transfer(b, e, t, estimator="posture-amplitude", post=["lift"], post_params={"lift": {"height": 3}})[0]
        np.testing.assert_allclose(o.translations[:, 0, 1], planted.translations[:, 0, 1] + 3.0)
        assert [s["name"] for s in o.metadata["postprocess"]] == ["feet", "lift"]
        assert o.metadata["postprocess"][1] == {"name": "lift", "version": "2", "params": {"height": 3.0},
                                                "changed": True}
        with pytest.raises(PluginError, match="unknown postprocess 'lower'"):
            api.transfer(b, e, t, post=["lower"])
        with pytest.raises(UsdemoError, match="no parameter 'depth'"):
            api.transfer(b, e, t, post=["lift"], post_params={"lift": {"depth": 1}})
        # through the command, recorded in the provenance
        paths = {k: api.write_clip(c, tmp_path / f"{k}.usda") for k, c in zip("BET", clips)}
        out = tmp_path / "O.usda"
        assert main(["transfer", "--neutral", str(paths["B"]), "--emotional", str(paths["E"]), str(paths["T"]),
                     "--estimator", "posture-amplitude", "--post", "lift", "-o", str(out)]) == 0
        prov = _usdemo_data(out)
        assert [s["name"] for s in prov["postprocess"]] == ["feet", "lift"]


def test_wrong_signature_is_refused():
    with pytest.raises(PluginError, match=r"post-process 'bad': run\(target, output\) cannot be called as "
                                          r"run\(target, output, params\)"):
        PostProcessSpec("bad", "two arguments", run=lambda target, output: output)
    with pytest.raises(PluginError, match="must be callable"):
        PostProcessSpec("bad", "no function", run=None)
    with pytest.raises(PluginError, match="must be a usdemo.params.Param"):
        PostProcessSpec("bad", "a bare default", run=lambda t, o, p: o, params={"k": 1.0})

    class Bad:
        @usdemo.hookimpl
        def usdemo_postprocesses(self):
            return [PostProcessSpec("bad", "", run=lambda target: target)]

    with pytest.raises(PluginError, match="'bad'"):
        with registered_plugin(Bad(), name="bad-plugin"):
            pass


# -- the commands --------------------------------------------------------------------------------
def test_feet_off_gives_the_raw_output_and_provenance_records_the_mode(clips, tmp_path, capsys):
    b, e, t = clips
    paths = {k: api.write_clip(c, tmp_path / f"{k}.usda") for k, c in zip("BET", clips)}
    comp = tmp_path / "c.emotion.usda"
    assert main(["extract", "--estimator", "variance-bbox", "--neutral", str(paths["B"]),
                 "--emotional", str(paths["E"]), "-o", str(comp)]) == 0
    outs = {}
    for mode in ("planted", "target", "off"):
        outs[mode] = tmp_path / f"O-{mode}.usda"
        assert main(["apply", str(comp), str(paths["T"]), "--feet", mode, "-o", str(outs[mode])]) == 0
        prov = _usdemo_data(outs[mode])
        assert prov["feet"] == mode
        ran = prov.get("postprocess", [])
        assert [s["name"] for s in ran] == ([] if mode == "off" else ["feet"])
        if mode != "off":
            assert ran[0]["params"]["mode"] == mode and ran[0]["changed"] is True
    # --feet off is the estimator's own output: its apply on the target, nothing after it
    component = api.load_component(comp)
    t_read = api.read_clip(paths["T"])
    spec = get_host().by_name("estimator", "variance-bbox")
    own = spec.apply(component, t_read, 1.0, component.params)
    np.testing.assert_allclose(api.read_clip(outs["off"]).rotations, own.rotations, atol=1e-6)
    planted = api.read_clip(outs["planted"])
    assert plausibility.foot_skating(planted) < plausibility.foot_skating(api.read_clip(outs["off"]))
    # the default is planted; a bad mode is a usage error
    default = tmp_path / "O.usda"
    assert main(["apply", str(comp), str(paths["T"]), "-o", str(default)]) == 0
    assert _usdemo_data(default)["feet"] == "planted"
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["apply", str(comp), str(paths["T"]), "--feet", "glued", "-o", str(tmp_path / "x.usda")])
    assert exc.value.code == 2
    assert "--feet: invalid choice: 'glued'" in capsys.readouterr().err


# -- batch jobs ----------------------------------------------------------------------------------
def test_batch_job_key_feet(tmp_path):
    import io
    import sys
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # tests/
    from batch_support import JOB, synthetic_tree, write_job

    from usdemo.batch.runner import BatchOptions, run_batch
    from usdemo.errors import InputError

    synthetic_tree(tmp_path)
    text = JOB.replace("INTENSITIES", "[1.0]").replace('targets = ["data/run_*.usda", "data/run_*.bvh"]',
                                                        'targets = ["data/run_a.usda"]')
    planted = write_job(tmp_path, text.replace("[output]\ndir = \"out\"", "[output]\ndir = \"planted\""), name="a.toml")
    off = write_job(tmp_path, text.replace("[output]\ndir = \"out\"", "[output]\ndir = \"off\"")
                    + 'feet = "off"\n', name="b.toml")
    for job in (planted, off):
        run_batch(job, BatchOptions(workers=1, stream=io.StringIO()))
    a = tmp_path / "planted" / "tired" / "run_a_x1.0.usda"
    b = tmp_path / "off" / "tired" / "run_a_x1.0.usda"
    assert _usdemo_data(a)["feet"] == "planted" and _usdemo_data(b)["feet"] == "off"
    assert [s["name"] for s in _usdemo_data(a)["postprocess"]] == ["feet"]
    o_a, o_b = api.read_clip(a), api.read_clip(b)
    assert plausibility.foot_skating(o_a) < plausibility.foot_skating(o_b)
    bad = write_job(tmp_path, text + 'feet = "glued"\n', name="c.toml")
    with pytest.raises(InputError, match="feet must be one of planted, target, off, got 'glued'") as info:
        run_batch(bad, BatchOptions(workers=1, stream=io.StringIO()))
    assert info.value.line == text.count("\n") + 1
    comp = write_job(tmp_path, text.replace('emotional = "data/walk_tired.usda"',
                                            'emotional = "data/walk_tired.usda"\nfeet = "off"'), name="d.toml")
    with pytest.raises(InputError, match="unknown key 'feet' in \\[components.tired\\]"):
        run_batch(comp, BatchOptions(workers=1, stream=io.StringIO()))


def test_ik_stops_at_the_targets_skating(data_file):
    """Default: IK passes until O skates no more than T (the evaluation's measure); ik_until=0: all
    of them, planting harder at the price of re-posing the legs more."""
    b, e, t = (api.read_clip(data_file(D2.format(n))) for n in REAL["related"])
    # the paper read literally: legs re-posed enough that the root lock alone cannot hold them
    # (variance-bbox's defaults re-pose them less: the lock alone gets under T's skating there)
    from usdemo.estimators.variance_bbox.plugin import LITERAL_PARAMS
    raw = api.transfer(b, e, t, estimator="variance-bbox", params=LITERAL_PARAMS, feet="off")[0]
    s_t = plausibility.foot_skating(t)
    lock_only = plant(t, raw, ik=False)
    assert plausibility.foot_skating(lock_only) > s_t          # the root alone cannot hold two feet here
    o = plant(t, raw)
    hard = plant(t, raw, ik_until=0.0)
    assert plausibility.foot_skating(hard) <= plausibility.foot_skating(o) <= s_t
    # fewer passes changed the legs less
    legs_moved = lambda c: float(np.max(rot.angle_between(c.rotations, raw.rotations)))  # noqa: E731
    assert legs_moved(o) <= legs_moved(hard) + 1e-12
