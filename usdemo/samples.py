"""Procedural sample motions: a humanoid skeleton and parametric walk/run cycles, no data files.

Deterministic (no randomness): the same parameters always give the same arrays.

Conventions: Y up, centimetres (``meters_per_unit = 0.01``), the character faces +Z and
walks along +Z, its left side is +X. The rest pose is a T-pose with identity rest rotations;
arms lie along +-X, legs along -Y. ``Hips`` is the root and carries the translation.

The gait model, per frame ``f`` at time ``t = f / fps``, phase ``phi = 2 pi cadence t`` (one
cycle = two steps; the left thigh is forward at ``phi = pi/2``):

- thighs swing ``+-hip_swing * amplitude`` degrees in antiphase; a knee bends to its peak in
  mid swing and stays near ``knee_stance`` in stance; ankles keep the foot roughly level;
- arms hang ~80 degrees below the T-pose and swing ``arm_swing * amplitude`` degrees against
  the legs (left arm with right leg), elbows bent ``elbow`` degrees;
- the pelvis yaws and rolls a little, the chest counter-rotates, the spine leans forward
  ``lean`` degrees (split over three joints), the head pitches ``head_drop`` degrees down;
- the root moves forward at ``speed`` cm/s, or by default by what the stance foot (the one moving
  back relative to the hips while the other swings forward) moves back, so that foot stays planted
  and the root never steps backwards; it sways over the stance foot, and its height puts the
  lowest sole on the ground (y = 0) every frame, plus ``flight`` cm of lift between steps when
  running. Known limit: near landing the reaching swing foot can be the lowest one for a few
  frames, so it grazes the ground while it still moves (a contact metric reads that as sliding).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import rotations as rot
from .clip import Clip, ClipSource, Skeleton
from .errors import UsdemoError
from .kinematics import forward_kinematics

#: (name, parent, rest offset in cm) in ancestral order.
_JOINTS: tuple[tuple[str, str | None, tuple[float, float, float]], ...] = (
    ("Hips", None, (0.0, 95.0, 0.0)),
    ("Spine", "Hips", (0.0, 10.0, 0.0)),
    ("Spine1", "Spine", (0.0, 12.0, 0.0)),
    ("Spine2", "Spine1", (0.0, 12.0, 0.0)),
    ("Neck", "Spine2", (0.0, 14.0, 0.0)),
    ("Head", "Neck", (0.0, 10.0, 0.0)),
    ("LeftShoulder", "Spine2", (4.0, 10.0, 0.0)),
    ("LeftArm", "LeftShoulder", (13.0, 0.0, 0.0)),
    ("LeftForeArm", "LeftArm", (28.0, 0.0, 0.0)),
    ("LeftHand", "LeftForeArm", (25.0, 0.0, 0.0)),
    ("RightShoulder", "Spine2", (-4.0, 10.0, 0.0)),
    ("RightArm", "RightShoulder", (-13.0, 0.0, 0.0)),
    ("RightForeArm", "RightArm", (-28.0, 0.0, 0.0)),
    ("RightHand", "RightForeArm", (-25.0, 0.0, 0.0)),
    ("LeftUpLeg", "Hips", (9.0, -5.0, 0.0)),
    ("LeftLeg", "LeftUpLeg", (0.0, -42.0, 0.0)),
    ("LeftFoot", "LeftLeg", (0.0, -40.0, 0.0)),
    ("LeftToeBase", "LeftFoot", (0.0, -6.0, 13.0)),
    ("RightUpLeg", "Hips", (-9.0, -5.0, 0.0)),
    ("RightLeg", "RightUpLeg", (0.0, -42.0, 0.0)),
    ("RightFoot", "RightLeg", (0.0, -40.0, 0.0)),
    ("RightToeBase", "RightFoot", (0.0, -6.0, 13.0)),
)
#: Heights (cm) of the soles below the ankle and toe joints in the rest pose.
_ANKLE_HEIGHT = 8.0
_TOE_HEIGHT = 2.0
_ARM_DROP = 80.0  # degrees from the T-pose down to hanging arms


def humanoid_skeleton() -> Skeleton:
    """The 22-joint sample skeleton (see the module docstring for axes and units)."""
    names = tuple(j[0] for j in _JOINTS)
    parents = np.array([-1 if p is None else names.index(p) for _, p, _ in _JOINTS])
    offsets = np.array([o for _, _, o in _JOINTS], dtype=np.float64)
    rest_q = np.tile(rot.IDENTITY, (len(names), 1))
    return Skeleton(joints=names, parents=parents, rest_translations=offsets, rest_rotations=rest_q)


@dataclass(frozen=True)
class Gait:
    """Parameters of a walk or run cycle. Angles in degrees, lengths in cm, times in seconds.

    cadence: gait cycles (two steps) per second. speed: constant forward cm/s, None to advance
    with the planted stance foot. amplitude: scales every swing (thighs, knees, arms). lean: forward
    spine pitch. n_cycles: cycles in the clip (the clip has ``round(n_cycles fps / cadence) + 1``
    frames). fps: frames per second.
    """

    cadence: float = 0.9
    speed: float | None = None
    amplitude: float = 1.0
    hip_swing: float = 25.0
    knee_swing: float = 60.0
    knee_stance: float = 8.0
    arm_swing: float = 18.0
    elbow: float = 15.0
    lean: float = 3.0
    head_drop: float = 0.0
    pelvis_yaw: float = 5.0
    pelvis_roll: float = 3.0
    sway: float = 2.5
    flight: float = 0.0
    n_cycles: float = 2.0
    fps: float = 30.0

    def __post_init__(self) -> None:
        for name in ("cadence", "amplitude", "n_cycles", "fps"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise UsdemoError(f"gait {name} must be a positive number, got {v!r}")
        if self.speed is not None and not np.isfinite(self.speed):
            raise UsdemoError(f"gait speed must be finite, got {self.speed!r}")

    @property
    def n_frames(self) -> int:
        return int(round(self.n_cycles * self.fps / self.cadence)) + 1


NEUTRAL_WALK = Gait()
#: Tired: forward lean and a dropped head, smaller stride and arm swing, slower cadence.
TIRED_WALK = Gait(cadence=0.7, amplitude=0.75, arm_swing=11.0, elbow=8.0, lean=16.0, head_drop=14.0,
                  pelvis_yaw=3.0, sway=3.0)
NEUTRAL_RUN = Gait(cadence=1.4, hip_swing=35.0, knee_swing=100.0, knee_stance=25.0, arm_swing=30.0,
                   elbow=85.0, lean=8.0, pelvis_yaw=7.0, pelvis_roll=2.0, sway=1.5, flight=5.0)


def _axis_quats(axis: str, deg: np.ndarray) -> np.ndarray:
    """(F, 4) rotations by ``deg`` (F,) degrees about the axis ``"x"``, ``"y"`` or ``"z"``."""
    from scipy.spatial.transform import Rotation  # not at import: ``usdemo --help`` imports this module

    return Rotation.from_euler(axis, np.atleast_1d(np.asarray(deg, dtype=np.float64))[:, None], degrees=True).as_quat()


def _rot(*factors: tuple[str, np.ndarray]) -> np.ndarray:
    """(F, 4) product of axis rotations, leftmost applied last: ``_rot(("x", a), ("z", b)) = Rx(a) Rz(b)``."""
    q = _axis_quats(*factors[0])
    for axis, deg in factors[1:]:
        q = rot.compose(q, _axis_quats(axis, deg))
    return q


def gait_clip(gait: Gait, name: str = "walk") -> Clip:
    """A clip of ``gait`` on :func:`humanoid_skeleton` (see the module docstring for the model)."""
    skel = humanoid_skeleton()
    idx = {n: i for i, n in enumerate(skel.joints)}
    n = gait.n_frames
    t = np.arange(n) / gait.fps
    phi = 2.0 * np.pi * gait.cadence * t
    a = gait.amplitude

    q = np.tile(rot.IDENTITY, (n, skel.n_joints, 1))
    for side, offset in (("Left", 0.0), ("Right", np.pi)):
        p = phi + offset
        hip = gait.hip_swing * a * np.sin(p)                    # + = thigh forward
        swing = ((1.0 + np.cos(p)) / 2.0) ** 3                  # 1 in mid swing, 0 in stance
        knee = gait.knee_stance + (gait.knee_swing * a - gait.knee_stance) * swing
        knee = np.maximum(knee, 0.0)
        ankle = 0.7 * (hip - knee) + 8.0 * swing                 # keep the foot near level, toes up in swing
        # a leg hangs along -Y: Rx(+angle) moves the foot backwards
        sign = 1.0 if side == "Left" else -1.0
        # a little abduction in swing and internal rotation, so the thigh's axis is not a pure hinge
        abduct = sign * (1.5 + 3.0 * a * swing)
        twist = sign * 4.0 * a * np.sin(p)
        q[:, idx[f"{side}UpLeg"]] = _rot(("z", abduct), ("y", twist), ("x", -hip))
        q[:, idx[f"{side}Leg"]] = _axis_quats("x", knee)
        q[:, idx[f"{side}Foot"]] = _axis_quats("x", ankle)
        q[:, idx[f"{side}ToeBase"]] = _axis_quats("x", -15.0 * np.clip(np.sin(p - 0.6), 0, None) ** 2)
        # the arm swings with the opposite leg
        arm = gait.arm_swing * a * np.sin(p + np.pi)             # + = arm forward
        q[:, idx[f"{side}Shoulder"]] = _axis_quats("z", sign * -3.0 * np.ones(n))
        # the arm swings slightly across the body as it comes forward
        across = 4.0 * a * np.sin(p + np.pi)
        q[:, idx[f"{side}Arm"]] = _rot(("x", -arm), ("y", sign * across), ("z", -sign * _ARM_DROP))
        elbow = np.maximum(gait.elbow + 0.5 * arm, 0.0)
        q[:, idx[f"{side}ForeArm"]] = _axis_quats("y", -sign * elbow)

    yaw = -gait.pelvis_yaw * a * np.sin(phi)                     # left hip forward when the left thigh is
    roll = gait.pelvis_roll * a * np.sin(2.0 * phi)
    q[:, idx["Hips"]] = _rot(("y", yaw), ("z", roll), ("x", 0.15 * gait.lean * np.ones(n)))
    spine_lean = 0.85 * gait.lean / 3.0
    q[:, idx["Spine"]] = _rot(("y", -0.6 * yaw), ("x", spine_lean * np.ones(n)))
    q[:, idx["Spine1"]] = _rot(("y", -0.6 * yaw), ("x", spine_lean * np.ones(n)))
    q[:, idx["Spine2"]] = _rot(("y", -0.4 * yaw), ("x", spine_lean * np.ones(n)))
    bob = 1.5 * np.sin(2.0 * phi)
    q[:, idx["Neck"]] = _axis_quats("x", -0.35 * gait.lean + 0.5 * gait.head_drop + 0.3 * bob)
    q[:, idx["Head"]] = _axis_quats("x", -0.35 * gait.lean + 0.5 * gait.head_drop - 0.3 * bob)
    q = rot.make_continuous(q, axis=0)

    trans = np.broadcast_to(skel.rest_translations, (n, skel.n_joints, 3)).copy()
    trans[:, 0, 0] = -gait.sway * np.cos(phi)                    # over the stance foot
    trans[:, 0, 1] = 0.0
    trans[:, 0, 2] = 0.0
    pos, _ = forward_kinematics(skel.parents, trans, q)          # relative to the root's ground point
    # the stance foot is the one moving back relative to the body (the other swings forward); the
    # switch then falls where the landing foot has finished reaching forward, so the root never
    # steps backwards
    back = {side: pos[1:, idx[f"{side}Foot"], 2] - pos[:-1, idx[f"{side}Foot"], 2] for side in ("Left", "Right")}
    stance = np.where(back["Left"] <= back["Right"], idx["LeftFoot"], idx["RightFoot"])
    stance = np.append(stance, stance[-1])
    frames = np.arange(n)
    if gait.speed is None:
        # advance the root by what the stance foot moves back, so it stays planted
        step = pos[frames[:-1], stance[:-1], 2] - pos[frames[1:], stance[:-1], 2]
        trans[1:, 0, 2] = np.cumsum(step)
    else:
        trans[:, 0, 2] = gait.speed * t
    soles = np.stack([pos[:, idx["LeftFoot"], 1] - _ANKLE_HEIGHT, pos[:, idx["RightFoot"], 1] - _ANKLE_HEIGHT,
                      pos[:, idx["LeftToeBase"], 1] - _TOE_HEIGHT, pos[:, idx["RightToeBase"], 1] - _TOE_HEIGHT])
    trans[:, 0, 1] = -soles.min(axis=0) + gait.flight * np.clip(np.sin(2.0 * phi - 0.5 * np.pi), 0, None)

    meta: dict[str, Any] = {"sample": name, "gait": dataclasses.asdict(gait)}
    return Clip(skeleton=skel, translations=trans, rotations=q, fps=gait.fps, meters_per_unit=0.01,
                up_axis="Y", source=ClipSource(format="usdemo-sample", producer=f"usdemo.samples:{name}"),
                metadata=meta)


def neutral_walk(**overrides: Any) -> Clip:
    """A neutral walk; ``overrides`` are :class:`Gait` fields (e.g. ``n_cycles=4, fps=60``)."""
    return gait_clip(dataclasses.replace(NEUTRAL_WALK, **overrides), "neutral_walk")


def tired_walk(**overrides: Any) -> Clip:
    """A tired walk: forward lean, smaller stride and arm swing, slower cadence."""
    return gait_clip(dataclasses.replace(TIRED_WALK, **overrides), "tired_walk")


def neutral_run(**overrides: Any) -> Clip:
    """A neutral run: faster cadence, bigger swings, bent elbows, a short flight phase."""
    return gait_clip(dataclasses.replace(NEUTRAL_RUN, **overrides), "neutral_run")


#: The samples by name, as ``usdemo demo`` writes them.
SAMPLES = {"neutral_walk": neutral_walk, "tired_walk": tired_walk, "neutral_run": neutral_run}
