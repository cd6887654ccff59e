"""Hold planted feet in place with two-bone leg IK, after the root correction of :mod:`.lock`.

The root correction moves the whole body, so it can hold one planted foot exactly but not two
whose distance changed (double support in a walk, where the re-posed legs make a longer or
shorter stance than T's). This pass fixes each leg on its own.

Per leg (:func:`legs`: hip, knee, ankle and toe down the leg's chain):

Targets. A contact segment is a run of frames where the ankle or the toe is in contact
(the rule of :mod:`usdemo.motion.contacts`). Inside a segment each foot joint is moved
horizontally by its own delta so that it does not slide (:func:`hold_targets`):

    delta_f = - sum over the segment's steps g < f of v_pivot,g     (horizontal, m; 0 at landing)

the pivot of a step being, for the toe's delta, the toe while it is in contact at both frames
of the step, else the ankle; for the ankle's delta the ankle first, else the toe. After the
segment a delta decays linearly to 0 over ``release`` frames, so the foot does not pop when it
lifts off. The ankle's target is P_f = A_f + delta_ankle,f; heights are O's own.

Two-bone IK (vectorised over frames), lengths l1 = |K - H|, l2 = |A - K| kept:
  1. the knee's interior angle becomes acos((l1^2 + l2^2 - d^2) / (2 l1 l2)), d = |P - H| clamped
     to the reachable range, by turning the shin about n = (H - K) x (A - K) (the leg's plane);
  2. the hip turns by the shortest arc taking the new A - H onto P - H;
  3. the foot keeps its world rotation where the two deltas agree, and elsewhere (``roll``: the
     foot flat, or rolling over the toe) turns about the ankle by the shortest arc that points
     it at the toe's own target: both stay where they were put, to within the change of the
     foot's horizontal length. Without ``roll`` the foot moves whole with the toe's delta.
Only rotations change, so bone lengths stay exact. A leg whose deltas are 0 at every frame is
left untouched. Positions, heights and "horizontal" are those of :mod:`.space`.
"""
from __future__ import annotations

import numpy as np

from .. import rotations as rot
from ..clip import Clip
from ..motion import landmarks
from ..motion.contacts import contacts_of_heights
from .space import pose, space_of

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
                 up: np.ndarray, release: int, toe_first: bool = True) -> np.ndarray:
    """(F, 3) horizontal corrections delta_f of one foot joint (module docstring).

    ankle, toe: (F, 3) positions, metres; c_ankle, c_toe: (F,) bool contacts; up: (3,) unit up
    axis. The pivot of a step is, of the two joints in contact at both of its frames, the toe
    (``toe_first``: the toe's correction) or the ankle (the ankle's); else whichever one is.
    """
    f = len(ankle)
    frames = np.arange(f)
    pair_a = c_ankle[1:] & c_ankle[:-1]
    pair_t = c_toe[1:] & c_toe[:-1]
    first_pair, second_pair = (pair_t, pair_a) if toe_first else (pair_a, pair_t)
    first_v, second_v = (toe, ankle) if toe_first else (ankle, toe)
    step = -np.where(first_pair[:, None], np.diff(first_v, axis=0),
                     np.where(second_pair[:, None], np.diff(second_v, axis=0), 0.0))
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


def _capped(delta: np.ndarray, max_shift: float | None) -> np.ndarray:
    if max_shift is None:
        return delta
    norm = np.linalg.norm(delta, axis=-1, keepdims=True)
    return delta * np.minimum(1.0, max_shift / np.maximum(norm, 1e-12))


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
              release: int = RELEASE, max_shift: float | None = None, roll: bool = True) -> np.ndarray:
    """(F, J, 4) rotations with each leg re-aimed so planted ankles stay put (module docstring).

    translations (F, J, 3) clip units and rotations (F, J, 4): O's pose after the root correction,
    on ``clip``'s skeleton; release: frames over which the hold fades after lift-off; max_shift:
    metres, the longest correction of an ankle (None: uncapped).
    """
    par = clip.skeleton.parents
    space = space_of(clip)
    rotations = np.array(rotations)
    # one pass of FK serves every leg: re-aiming a leg moves only its own chain
    pos, wq = pose(clip, translations, rotations)
    for hip, knee, ankle, toe in legs(clip):
        c = contacts_of_heights(space.heights(pos[:, [ankle, toe]]))
        args = (pos[:, ankle], pos[:, toe], c[:, 0], c[:, 1], space.up, release)
        delta_toe = _capped(hold_targets(*args, toe_first=True), max_shift) if toe != ankle else None
        # the ankle's own hold; without the roll the whole foot moves with its pivot (the toe first)
        delta = _capped(hold_targets(*args, toe_first=False), max_shift) if roll or delta_toe is None else delta_toe
        if delta_toe is None:
            delta_toe = delta
        if not (np.any(delta != 0.0) or np.any(delta_toe != 0.0)):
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
        w_ankle = wq[:, ankle]
        turn = np.any(delta_toe != delta, axis=-1)
        if np.any(turn):
            # the foot turns about the ankle so that the toe points at its own held place
            a_final = hh + rot.rotate(r_hip, a_new - hh)
            foot = pos[:, toe] - aa
            r_foot = _shortest_arc(foot[turn], (pos[:, toe] + delta_toe - a_final)[turn])
            w_ankle = np.array(w_ankle)
            w_ankle[turn] = rot.compose_unit(r_foot, w_ankle[turn])
        rotations[:, hip] = rot.normalize(rot.compose_unit(rot.inverse(w_parent), w_hip))
        rotations[:, knee] = rot.normalize(rot.compose_unit(rot.inverse(w_hip), w_knee))
        rotations[:, ankle] = rot.normalize(rot.compose_unit(rot.inverse(w_knee), w_ankle))
        rotations[:, [hip, knee, ankle]] = rot.make_continuous(rotations[:, [hip, knee, ankle]], axis=0)
    return rotations
