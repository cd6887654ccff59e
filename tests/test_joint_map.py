"""Joint matching: exact, loose and mapped names; sub-clips that keep the world pose."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from usdemo import rotations as rot
from usdemo.clip import Clip, Skeleton
from usdemo.errors import InputError, UsdemoWarning
from usdemo.clip_ops import subset as subset_clip
from usdemo.clip_ops import to_up_axis
from usdemo.joint_map import JointMap, load_joint_map, loose_key, match_joints, match_pair, match_target
from usdemo.samples import neutral_walk, tired_walk


@pytest.mark.parametrize("a, b", [("LeftUpLeg", "left_up_leg"), ("LeftUpLeg", "mixamorig:LeftUpLeg"),
                                  ("Left-Up Leg", "LEFTUPLEG"), ("Hips/Spine/Neck", "neck"),
                                  ("rig|Head", "head")])
def test_loose_key_equates(a, b):
    assert loose_key(a) == loose_key(b)


@pytest.mark.parametrize("a, b", [("LeftUpLeg", "RightUpLeg"), ("Spine1", "Spine2"), ("Arm", "ForeArm")])
def test_loose_key_distinguishes(a, b):
    assert loose_key(a) != loose_key(b)


def test_passes_in_order():
    m = match_joints(["Hips", "Spine", "LeftArm", "Head"],
                     ["mixamorig:Hips", "Spine", "left_arm", "Neck", "Tail"],
                     {"Head": "Neck"})
    assert m.pairs == [("Hips", "mixamorig:Hips"), ("Spine", "Spine"), ("LeftArm", "left_arm"), ("Head", "Neck")]
    assert m.how == ("loose", "exact", "loose", "map")
    assert m.unmatched_dst == ["Tail"]
    assert m.unmatched_src == []


def test_ambiguous_loose_names_never_match():
    # two destination joints share the loose key "leftarm": guessing could swap limbs
    m = match_joints(["LeftArm", "Hips"], ["left_arm", "Left_Arm", "hips"])
    assert m.pairs == [("Hips", "hips")]
    assert m.unmatched_src == ["LeftArm"]


def test_exact_beats_loose():
    m = match_joints(["left_arm"], ["LeftArm", "left_arm"])
    assert m.pairs == [("left_arm", "left_arm")] and m.how == ("exact",)


def test_map_errors():
    with pytest.raises(InputError, match="no joint 'Nope'"):
        match_joints(["Hips"], ["Hips"], {"Hips": "Nope"})
    with pytest.raises(InputError, match="sends both"):
        match_joints(["A", "B"], ["X"], {"A": "X", "B": "X"})
    # keys that are not joints of the source are ignored: one map serves several skeletons
    with pytest.warns(UsdemoWarning, match="entry for 'Tail' is ignored: the source has no such joint$"):
        assert match_joints(["Hips"], ["Hips"], {"Tail": "Hips"}).pairs == [("Hips", "Hips")]


def test_map_entries_for_joints_the_neutral_lacks_are_named_in_one_warning(tmp_path):
    """They were skipped silently: a misspelt key looked like a map that did nothing."""
    path = tmp_path / "map.json"
    path.write_text(json.dumps({"emotional": {"Hipz": "Hips", "Tail": "Tail"}}))
    n = neutral_walk()
    with pytest.warns(UsdemoWarning) as record:
        match_pair(n, n, load_joint_map(path))
    assert [str(w.message) for w in record] == [
        f"{path}: the joint map's entries for 'Hipz', 'Tail' are ignored: the neutral clip has no "
        "such joints"]


def test_load_joint_map_forms(tmp_path):
    flat = tmp_path / "flat.json"
    flat.write_text(json.dumps({"Hips": "mixamorig:Hips"}))
    jm = load_joint_map(flat)
    assert jm.for_role("target") == {"Hips": "mixamorig:Hips"} and jm.for_role("emotional") == {}
    roles = tmp_path / "roles.json"
    roles.write_text(json.dumps({"emotional": {"Hips": "hip"}, "target": {"Hips": "pelvis"}}))
    jm = load_joint_map(roles)
    assert jm.for_role("emotional") == {"Hips": "hip"} and jm.for_role("target") == {"Hips": "pelvis"}


def test_load_joint_map_errors(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{\n  "Hips": "a",\n  "Spine" "b"\n}\n')
    with pytest.raises(InputError) as exc:
        load_joint_map(bad)
    assert exc.value.line == 3 and exc.value.column is not None
    assert str(exc.value).startswith(f"{bad}:3:")
    role = tmp_path / "role.json"
    role.write_text(json.dumps({"neutral": {"Hips": "x"}}))
    with pytest.raises(InputError, match="unknown joint-map role 'neutral'"):
        load_joint_map(role)
    nums = tmp_path / "nums.json"
    nums.write_text(json.dumps({"Hips": 3}))
    with pytest.raises(InputError, match="names must be strings"):
        load_joint_map(nums)
    with pytest.raises(InputError, match="no such joint-map file"):
        load_joint_map(tmp_path / "missing.json")


def _renamed(clip: Clip, rename, order=None) -> Clip:
    """``clip`` with joints renamed by ``rename`` (a function) and, optionally, listed in ``order``
    (a permutation of joint indices that keeps parents first)."""
    sk = clip.skeleton
    order = list(range(clip.n_joints)) if order is None else list(order)
    pos = {old: new for new, old in enumerate(order)}
    parents = [pos[int(sk.parents[o])] if sk.parents[o] >= 0 else -1 for o in order]
    skel = Skeleton(tuple(rename(sk.joints[o]) for o in order), np.array(parents),
                    sk.rest_translations[order], sk.rest_rotations[order])
    return clip.replace(skeleton=skel, translations=clip.translations[:, order],
                        rotations=clip.rotations[:, order])


def test_subset_clip_folds_dropped_parents_keeping_world_pose():
    walk = neutral_walk(n_cycles=0.5)
    keep_names = ["Hips", "Spine", "Neck", "Head", "LeftArm", "LeftHand", "LeftUpLeg", "LeftFoot"]
    keep = [walk.skeleton.index(n) for n in keep_names]
    sub = subset_clip(walk, keep)
    assert sub.joints == tuple(keep_names)
    assert [sub.joints[p] if p >= 0 else None for p in sub.skeleton.parents] == \
        [None, "Hips", "Spine", "Neck", "Spine", "LeftArm", "Hips", "LeftUpLeg"]
    wp, wq = walk.world()
    sp, sq = sub.world()
    np.testing.assert_allclose(sp, wp[:, keep], atol=1e-9)
    assert np.all(rot.angle_between(sq, wq[:, keep]) < 1e-7)
    rp, _ = walk.skeleton.rest_world()
    np.testing.assert_allclose(sub.skeleton.rest_world()[0], rp[keep], atol=1e-9)


def test_match_pair_reorders_and_renames_the_emotional_clip():
    neutral = neutral_walk(n_cycles=0.5)
    tired = tired_walk(n_cycles=0.5)
    # the emotional file names joints differently and lists the legs before the spine
    j = neutral.joints
    legs_first = [0] + [i for i, n in enumerate(j) if "Leg" in n or "Foot" in n or "Toe" in n] + \
        [i for i, n in enumerate(j) if i and not ("Leg" in n or "Foot" in n or "Toe" in n)]
    other = _renamed(tired, lambda n: "mixamorig:" + n, legs_first)
    n_sub, e_sub, m = match_pair(neutral, other)
    assert n_sub is neutral
    assert e_sub.joints == neutral.joints
    np.testing.assert_array_equal(e_sub.skeleton.parents, neutral.skeleton.parents)
    np.testing.assert_allclose(e_sub.rotations, tired.rotations)
    np.testing.assert_allclose(e_sub.world()[0], tired.world()[0], atol=1e-9)
    assert set(m.how) == {"loose"}


def test_match_pair_without_common_joints():
    neutral = neutral_walk(n_cycles=0.5)
    other = _renamed(tired_walk(n_cycles=0.5), lambda n: f"bone_{len(n):02d}_{n[::-1]}")
    with pytest.raises(InputError, match="no joint in common.*--joint-map"):
        match_pair(neutral, other)


def test_match_pair_via_joint_map():
    neutral = neutral_walk(n_cycles=0.5)
    names = {n: f"j{i}" for i, n in enumerate(neutral.joints)}
    other = _renamed(tired_walk(n_cycles=0.5), names.__getitem__)
    _, e_sub, m = match_pair(neutral, other, JointMap.from_mapping({"emotional": names}))
    assert e_sub.joints == neutral.joints and set(m.how) == {"map"}


def test_match_pair_refuses_different_hierarchies():
    neutral = neutral_walk(n_cycles=0.5)
    sk = neutral.skeleton
    parents = sk.parents.copy()
    parents[sk.index("Head")] = sk.index("Spine2")  # Head straight under the chest, Neck a leaf
    skel = Skeleton(sk.joints, parents, sk.rest_translations, sk.rest_rotations)
    other = neutral.replace(skeleton=skel)
    with pytest.raises(InputError, match="'Head' hangs under 'Neck' in the neutral clip but under 'Spine2'"):
        match_pair(neutral, other)


def test_match_target():
    walk = neutral_walk(n_cycles=0.5)
    m = match_target(["hips", "LEFT_ARM", "Tail"], walk)
    assert m.pairs == [("hips", "Hips"), ("LEFT_ARM", "LeftArm")]
    assert len(m.unmatched_dst) == walk.n_joints - 2
    with pytest.raises(InputError, match="component and the target clip have no joint in common"):
        match_target(["Tail"], walk)


def test_prefix_shared_by_every_joint_is_ignored():
    from usdemo.joint_map import common_prefix
    dst = ["mixamorig_Hips", "mixamorig_Spine", "mixamorig_LeftUpLeg", "mixamorig_LeftLeg"]
    assert common_prefix(dst) == "mixamorig_"
    m = match_joints(["Hips", "Spine", "LeftUpLeg", "LeftLeg", "Head"], dst)
    assert m.pairs == list(zip(["Hips", "Spine", "LeftUpLeg", "LeftLeg"], dst))
    assert set(m.how) == {"prefix"}
    assert common_prefix(["Bip01 Pelvis", "Bip01 Spine", "Bip01 Head"]) == "Bip01 "
    # no shared prefix, too few names, or a name that is only the prefix: nothing is stripped
    assert common_prefix(["LeftArm", "LeftLeg", "LeftHand"]) == ""
    assert common_prefix(["a_x", "a_y"]) == ""
    assert common_prefix(["a_", "a_x", "a_y"]) == ""
    # a prefix match never overrides an exact or loose one, nor makes an ambiguous one
    m = match_joints(["Hips", "Spine", "Neck"], ["rig_Hips", "rig_hips", "rig_Spine", "rig_Neck"])
    assert m.pairs == [("Spine", "rig_Spine"), ("Neck", "rig_Neck")]
    m = match_joints(["Spine", "rig_Neck", "Head"], ["rig_Spine", "rig_Neck", "rig_Head"])
    assert m.how == ("prefix", "exact", "prefix")


def test_subset_clip_with_scales_and_a_dropped_root():
    walk = neutral_walk(n_cycles=0.5)
    rng = np.random.default_rng(3)
    scales = rng.uniform(0.8, 1.25, size=walk.translations.shape)
    walk = walk.replace(scales=scales)
    keep = [i for i, n in enumerate(walk.joints) if n not in ("Hips", "Spine1", "LeftForeArm")]
    sub = subset_clip(walk, keep)
    assert [p for p in sub.skeleton.parents].count(-1) == 3  # Spine and both UpLegs become roots
    wp, wq = walk.world()
    sp, sq = sub.world()
    np.testing.assert_allclose(sp, wp[:, keep], atol=1e-9)
    assert np.all(rot.angle_between(sq, wq[:, keep]) < 1e-7)
    np.testing.assert_array_equal(sub.scales, scales[:, keep])


def test_to_up_axis_turns_the_world_and_nothing_below_the_roots():
    walk = neutral_walk()
    z = to_up_axis(walk, "Z")
    assert z.up_axis == "Z" and to_up_axis(walk, "Y") is walk
    turn = np.array([np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)])           # +Y -> +Z, +Z -> -Y
    np.testing.assert_allclose(z.world()[0], rot.rotate(turn, walk.world()[0]), atol=1e-9)
    np.testing.assert_allclose(z.skeleton.rest_world()[0], rot.rotate(turn, walk.skeleton.rest_world()[0]),
                               atol=1e-9)
    assert np.array_equal(z.rotations[:, 1:], walk.rotations[:, 1:])
    assert np.array_equal(z.translations[:, 1:], walk.translations[:, 1:])
    back = to_up_axis(z, "Y")
    np.testing.assert_allclose(back.rotations, walk.rotations, atol=1e-12)
    np.testing.assert_allclose(back.translations, walk.translations, atol=1e-9)

    def bind_of(skel):  # world matrices of the rest pose, USD row-vector convention
        pos, q = skel.rest_world()
        m = np.tile(np.eye(4), (len(pos), 1, 1))
        m[:, :3, :3] = rot.to_matrix(q).transpose(0, 2, 1)
        m[:, 3, :3] = pos
        return m

    bound = walk.replace(skeleton=dataclasses.replace(walk.skeleton, bind_transforms=bind_of(walk.skeleton)))
    zb = to_up_axis(bound, "Z").skeleton
    np.testing.assert_allclose(zb.bind_transforms, bind_of(zb), atol=1e-9)
