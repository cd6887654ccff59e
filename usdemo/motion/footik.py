"""Hold planted feet in place with two-bone leg IK, after the root correction of :mod:`.footlock`.

The root correction moves the whole body, so it can hold one planted foot exactly but not two
whose distance changed (double support in a walk, where the re-posed legs make a longer or
shorter stance than T's). This pass fixes each leg on its own.

Per leg (:func:`legs`: hip, knee, ankle and toe down the leg's chain):

Targets. A contact segment is a run of frames where the ankle or the toe is in contact
(the rule of :mod:`usdemo.motion.contacts`). Inside a segment the foot is moved
horizontally by delta_f so that its pivot does not slide: the toe while it is in contact at both
frames of a step (a flat foot, or heel off: the foot rolls over the toe), else the ankle (heel
down, toe up):

    delta_f = - sum over the segment's steps g < f of v_pivot,g     (horizontal, m; 0 at landing)

After the segment delta decays linearly to 0 over ``release`` frames, so the foot does not pop
when it lifts off. The ankle's target is P_f = A_f + delta_f; heights are O's own, and as the
foot keeps its world rotation the toe moves by the same delta.

Two-bone IK (world, vectorised over frames), lengths l1 = |K - H|, l2 = |A - K| kept:
  1. the knee's interior angle becomes acos((l1^2 + l2^2 - d^2) / (2 l1 l2)), d = |P - H| clamped
     to the reachable range, by turning the shin about n = (H - K) x (A - K) (the leg's plane);
  2. the hip turns by the shortest arc taking the new A - H onto P - H;
  3. the ankle keeps its world rotation (the foot's orientation is O's).
Only rotations change, so bone lengths stay exact. A leg whose delta is 0 at every frame is
left untouched.
"""
from __future__ import annotations

import numpy as np

from .. import rotations as rot
from ..clip import Clip
from ..kinematics import forward_kinematics
from . import directions, landmarks
from .contacts import contacts_of_heights

RELEASE = 4


def _shortest_arc(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N, 4) rotations taking directions u (N, 3) to v (N, 3) by the shortest arc."""
    nu = np.linalg.norm(u, axis=-1)
    nv = np.linalg.norm(v, axis=-1)
    q = np.concatenate([rot.cross(u, v), (nu * nv + np.sum(u * v, axis=-1))[:, None]], axis=-1)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    # opposite directions cannot occur for the small corrections made here; guard anyway
    return np.where(n > 1e-12, q / np.where(n > 1e-12, n, 1.0), [0.0, 0.0, 0.0, 1.0])


def hold_targets(ankle: np.ndarray, toe: np.ndarray, c_ankle: np.ndarray, c_toe: np.ndarray,
                 up: np.ndarray, release: int) -> np.ndarray:
    """(F, 3) horizontal corrections delta_f of one foot (module docstring).

    ankle, toe: (F, 3) positions, metres; c_ankle, c_toe: (F,) bool contacts; up: (3,) unit up
    axis. The pivot of a step is the toe when it is in contact at both frames, else the ankle
    when it is.
    """
    f = len(ankle)
    frames = np.arange(f)
    pair_a = c_ankle[1:] & c_ankle[:-1]
    pair_t = c_toe[1:] & c_toe[:-1]
    step = -np.where(pair_t[:, None], np.diff(toe, axis=0), np.where(pair_a[:, None], np.diff(ankle, axis=0), 0.0))
    step -= (step @ up)[:, None] * up
    contact = c_ankle | c_toe
    cs = np.concatenate([np.zeros((1, 3)), np.cumsum(step, axis=0)], axis=0)
    start = contact & ~np.concatenate([[False], contact[:-1]])
    first = np.maximum.accumulate(np.where(start, frames, 0))       # first frame of the current segment
    delta = np.where(contact[:, None], cs - cs[first], 0.0)
    last = np.maximum.accumulate(np.where(contact, frames, -1))     # last contact frame so far
    after = ~contact & (last >= 0)
    fade = np.clip(1.0 - (frames - last) / float(release + 1), 0.0, 1.0)
    delta[after] = delta[last[after]] * fade[after, None]
    return delta


def legs(clip: Clip) -> list[tuple[int, int, int, int]]:
    """(hip, knee, ankle, toe) of each leg: the chain down from the leg's top joint
    (:attr:`usdemo.motion.landmarks.Body.legs`), each joint's first child; toe = ankle if it has none.
    Legs shorter than three joints are skipped."""
    b = landmarks.body(clip)
    children = clip.skeleton.children()
    out = []
    for leg in b.legs:
        chain = [leg[0]]
        while len(chain) < 4 and children[chain[-1]]:
            chain.append(children[chain[-1]][0])
        if len(chain) >= 3:
            out.append((chain[0], chain[1], chain[2], chain[3] if len(chain) > 3 else chain[2]))
    return out


def hold_feet(clip: Clip, translations: np.ndarray, rotations: np.ndarray,
              release: int = RELEASE, max_shift: float | None = None) -> np.ndarray:
    """(F, J, 4) rotations with each leg re-aimed so planted ankles stay put (module docstring).

    translations (F, J, 3) clip units and rotations (F, J, 4): O's pose after the root correction,
    on ``clip``'s skeleton; release: frames over which the hold fades after lift-off; max_shift:
    metres, the longest correction of an ankle (None: uncapped).
    """
    par = clip.skeleton.parents
    up = directions.up_vector(clip)
    ui = landmarks.up_index(clip)
    mpu = clip.meters_per_unit
    rotations = np.array(rotations)
    # one pass of FK serves every leg: re-aiming a leg moves only its own chain
    pos, wq = forward_kinematics(par, translations, rotations, clip.scales)
    pos = pos * mpu
    for hip, knee, ankle, toe in legs(clip):
        hf = pos[:, [ankle, toe], ui]
        c = contacts_of_heights(hf)
        delta = hold_targets(pos[:, ankle], pos[:, toe], c[:, 0], c[:, 1], up, release)
        if max_shift is not None:
            norm = np.linalg.norm(delta, axis=-1, keepdims=True)
            delta = delta * np.minimum(1.0, max_shift / np.maximum(norm, 1e-12))
        if not np.any(delta != 0.0):
            continue
        hh, kk, aa = pos[:, hip], pos[:, knee], pos[:, ankle]
        target = aa + delta
        l1 = np.linalg.norm(kk - hh, axis=-1)
        l2 = np.linalg.norm(aa - kk, axis=-1)
        d = np.clip(np.linalg.norm(target - hh, axis=-1), np.abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6)
        u, v = hh - kk, aa - kk
        cur = np.arctan2(np.linalg.norm(rot.cross(u, v), axis=-1), np.sum(u * v, axis=-1))
        want = np.arccos(np.clip((l1 ** 2 + l2 ** 2 - d ** 2) / (2 * l1 * l2), -1.0, 1.0))
        n = rot.cross(u, v)
        nn = np.linalg.norm(n, axis=-1, keepdims=True)
        ok = nn[:, 0] > 1e-9
        n = np.where(ok[:, None], n / np.where(ok[:, None], nn, 1.0), [1.0, 0.0, 0.0])
        r_knee = rot.from_axis_angle(n, np.where(ok, want - cur, 0.0))
        a_new = kk + rot.rotate(r_knee, v)
        r_hip = _shortest_arc(a_new - hh, target - hh)
        w_parent = wq[:, int(par[hip])] if par[hip] >= 0 else np.tile([0.0, 0.0, 0.0, 1.0], (len(wq), 1))
        w_hip = rot.compose_unit(r_hip, wq[:, hip])
        w_knee = rot.compose_unit(r_hip, rot.compose_unit(r_knee, wq[:, knee]))
        rotations[:, hip] = rot.normalize(rot.compose_unit(rot.inverse(w_parent), w_hip))
        rotations[:, knee] = rot.normalize(rot.compose_unit(rot.inverse(w_hip), w_knee))
        rotations[:, ankle] = rot.normalize(rot.compose_unit(rot.inverse(w_knee), wq[:, ankle]))
    return rotations
