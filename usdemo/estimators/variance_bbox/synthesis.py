"""Adding the component to a target, paper eq. (6)-(8), and rebuilding the poses (section 2.5).

For each modified joint of the target T, with T's own features and axis frames
(:mod:`usdemo.motion.swing`, :mod:`.axes`) and intensity s:

    (6) theta_O = a theta_T                  a = alpha^s
    (7) phi_O   = b (phi_T - cx) + cx         b = beta^s,  cx: latitude of the centre of T's box
    (8) psi_O   = c (psi_T - cy) + cy         c = gamma^s, cy: its longitude
        r_O     = the unit axis at (phi_O, psi_O); phi_O is clipped to [-pi/2, pi/2].

theta is signed here (the fold sign of r, see features), so folding changes nothing in (6).
Where T's axis is undefined (theta ~ 0) there is no rotation to scale: the step is identity.

Rebuilding. The target's own step from frame f to f+1 factors exactly, in the joint's terms, as

    T_f+1 = S_f T_f W_f

S_f: the swing, theta_T about r_T in the parent's frame (the shortest rotation taking v_f to
v_f+1); W_f = T_f^-1 S_f^-1 T_f+1: a rotation about the joint's own bone direction d (it keeps d
fixed), the twist, invisible to eq. (1)-(2). O is integrated the paper's way, with the swing
replaced by O's and the twist kept from the target:

    O_0 = P^s T_0,     O_f+1 = S^O_f O_f W_f

P: the posture offset (E0 B0^-1 or mean(E) mean(B)^-1, parent frame), raised to s by slerp.
The recursion unrolls to O_n = (S^O_n-1 ... S^O_0) O_0 (W_0 ... W_n-1): the left factor is a
prefix product (a blocked scan of a few dozen vectorised steps for 20,000 frames,
:func:`usdemo.rotations._kernels.left_cumprod`), the right one a cumulative sum of twist angles about
the fixed d (the half angles from a swing-twist decomposition, :func:`twist_half_angles`).
No loop over frames x joints: joints go 16 at a time (in threads only when ``USDEMO_THREADS``
is set, :mod:`usdemo.parallel`), elementwise work runs over blocks of 2048 frames (arrays in
cache), and the arrays are component-major, (4, F, K) (:mod:`usdemo.rotations._kernels`).

With ``every_pose`` (``offset_on="every-pose"``) O_0 = T_0 here, and the offset turns every
pose of the result: O_f = P^s R_f (a joint with nothing to rebuild is P^s T_f exactly).

Drift (``drift_window`` seconds, 0 = off = the paper's plain integration): the deviation
D_f = O_f T_f^-1 is supposed to oscillate about the posture offset D_0 (the identity with
``every_pose``); its moving average over the window (a chordal mean, :func:`contain_drift`) is
pulled back there.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ...rotations import _kernels as qk
from ... import parallel
from ... import rotations as rot
from ...clip import Clip, constant_joints
from ...component.model import EmotionComponent
from ... import clip_ops
from .component import CHUNK, measure
from ...motion.directions import bone_directions
from ...rotations._kernels import blocks
from .axes import from_lat_lon

def modified_rotations(target: Clip, idx: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray,
                       offset: np.ndarray, *, axis_min_ratio: float, box_trim: float,
                       drift_window: float, n_out: int | None = None, every_pose: bool = False) -> np.ndarray:
    """O's local rotations (n_out, J, 4) for the target: joints ``idx`` (K,) rebuilt, others copied.

    a, b, c: (K,) alpha^s, beta^s, gamma^s of those joints; offset: (K, 4) P^s. A joint with
    a = b = c = 1 and no offset (below 1e-12 rad) is copied too: the rebuild would give it
    back up to round-off. ``every_pose``: the offset turns every rebuilt pose (O_f = P R_f, R
    rebuilt from T_0; a joint with a = b = c = 1 is then P T_f exactly, not rebuilt), else only
    the initial one (O_0 = P T_0, the paper's literal reading). ``n_out`` (default: the
    target's frame count): O is resampled to it (eq. 9) group by group, right after each group
    is rebuilt, as :func:`usdemo.clip_ops.resample_rotations` would resample the whole.
    """
    idx = np.asarray(idx, dtype=np.int64)
    a, b, c = (np.asarray(x, dtype=np.float64) for x in (a, b, c))
    offset = np.asarray(offset, dtype=np.float64)
    unit = (a == 1.0) & (b == 1.0) & (c == 1.0)
    active = ~(unit & (np.linalg.norm(offset[:, :3], axis=-1) < 5e-13))
    idx, a, b, c, offset, unit = idx[active], a[active], b[active], c[active], offset[active], unit[active]
    # a joint whose rotation never changes has no features to scale: O_f = P T_0 in both readings
    turned_only = constant_joints(target.rotations)[idx] | (unit if every_pose else False)
    n_frames = target.n_frames
    pts = None if n_out is None or n_out == n_frames else clip_ops.sample_points(n_frames, n_out)
    others = np.setdiff1d(np.arange(target.n_joints), idx)
    if pts is None:
        out = np.array(target.rotations, order="C")  # C order: written through flat rows
    else:
        out = np.empty((pts.n_frames, target.n_joints, 4))
        q = target.rotations
        still = constant_joints(q)
        still[idx] = False  # End Sites: filled, not gathered
        clip_ops.hold_first(out, q, still)  # the joints not held are all written below
        moving = np.setdiff1d(others, np.flatnonzero(still))
        if len(moving):
            out[:, moving] = clip_ops.resample_rotations(q[:, moving], pts)
    if not len(idx):
        return out
    window = max(1, int(round(drift_window * target.fps))) if drift_window > 0 else 0
    # groups of joints, vectorised over frames: the arrays of one group stay small
    # enough for the allocator to reuse instead of mapping fresh pages each time
    dirs, _ = bone_directions(target)

    def rebuild(part: np.ndarray) -> None:  # groups write disjoint joints of ``out``: thread-safe
        cols = idx[part]
        q_t = qk.gather(target.rotations, cols)
        if turned_only[part].all():  # nothing to rebuild: O_f = P T_f
            o = qk.normalize(qk.compose(offset[part].T[:, None], q_t))
        else:
            start = np.tile(rot.IDENTITY, (len(cols), 1)) if every_pose else offset[part]
            s_o, right = _steps(target, cols, q_t, a[part], b[part], c[part], start, dirs,
                                axis_min_ratio=axis_min_ratio, box_trim=box_trim)
            o = right  # O_0 R_n is read frame by frame as O_n is written over it
            qk.normalize(right[:, :1], out=o[:, :1])
            qk.left_cumprod(s_o, right[:, 1:], out=o[:, 1:])  # normalised
            if window:
                o = contain_drift(o, q_t, start, window, then=offset[part] if every_pose else None)
            elif every_pose:
                o = qk.normalize(qk.compose(offset[part].T[:, None], o))
        qk.make_continuous(o)
        if pts is not None:
            o = clip_ops.slerp_into(np.empty((4, pts.n_frames, len(cols))), o, pts)
        qk.scatter(out, cols, o)

    # joints to rebuild and joints only turned by the offset go in separate groups
    kinds = [np.flatnonzero(~turned_only), np.flatnonzero(turned_only)]
    parts = [k[start:start + CHUNK] for k in kinds for start in range(0, len(k), CHUNK)]
    parallel.map_in_threads(rebuild, parts, n_frames=n_frames, small_ops=True)
    return out


def _steps(target: Clip, idx: np.ndarray, q_t: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray,
           offset: np.ndarray, dirs: np.ndarray, *, axis_min_ratio: float,
           box_trim: float) -> tuple[np.ndarray, np.ndarray]:
    """For the target's joints ``idx`` (K,): O's swing steps S^O (4, F-1, K) and O_0 R_n (4, F, K).

    q_t: those joints' rotations (4, F, K), component-major; dirs: the target's (J, 3)
    joint-vector directions. Results are component-major.
    """
    m = measure(target, axis_min_ratio=axis_min_ratio, box_trim=box_trim, joints=idx, dirs=dirs,
                rotations=q_t)
    f = m.feats
    theta, axis, defined, d = f.theta, f.axis, f.defined, f.dirs
    centre = m.centre

    # (6)-(8); a joint without a measurable box keeps its axes (scaling about a meaningless centre)
    has_box = m.count > 0
    b = np.where(has_box, b, 1.0)
    c = np.where(has_box, c, 1.0)
    unchanged = (b == 1.0) & (c == 1.0)  # exact when there is nothing to scale
    scaled_axes = not np.all(unchanged)
    some_unchanged = bool(np.any(unchanged))
    n = len(theta)
    s_o = np.empty((4, n, len(idx)))
    half_twist = np.empty((n, len(idx)))  # half the angle of W_f about d
    d_cm = d.T[:, None, :]  # (3, 1, K)
    for s, e in blocks(n):  # elementwise work a block of frames at a time (cache-sized arrays)
        th = theta[s:e] * defined[s:e]  # an undefined axis: no step (the identity); theta is finite
        sign = m.sign[s:e]
        if scaled_axes:
            lat_o = np.clip(b * (m.lat[s:e] - centre[:, 0]) + centre[:, 0], -np.pi / 2, np.pi / 2)
            lon_o = c * (m.lon[s:e] - centre[:, 1]) + centre[:, 1]
            r_o = from_lat_lon(lat_o, lon_o, m.frames)
            if some_unchanged:
                r_o = np.where(unchanged, axis[:, s:e] * sign, r_o)
        else:
            r_o = axis[:, s:e] * sign
        qk.from_axis_angle(r_o, a * sign * th, out=s_o[:, s:e])
        half_twist[s:e] = twist_half_angles(q_t[:, s:e], q_t[:, s + 1:e + 1], d_cm)
    half = np.empty((n + 1, len(idx)))  # half the twist accumulated up to each frame
    half[0] = 0.0
    np.cumsum(half_twist, axis=0, out=half[1:])

    # R_n = (d sin h, cos h), so O_0 R_n = cos h O_0 + sin h O_0 (d, 0)
    o0 = qk.compose(offset.T, q_t[:, 0])  # (4, K)
    o0d = qk.compose(o0, np.concatenate([d.T, np.zeros((1, len(idx)))]))
    right = np.empty((4, n + 1, len(idx)))
    for s, e in blocks(n + 1):
        sin_h, cos_h = rot.sin_cos(half[s:e])
        np.multiply(o0[:, None], cos_h, out=right[:, s:e])
        right[:, s:e] += o0d[:, None] * sin_h
    return s_o, right


def twist_half_angles(t0: np.ndarray, t1: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Half the angle of each twist step W_f = T_f^-1 S_f^-1 T_f+1 about the bone direction d.

    t0, t1: (4, n, K) the target's rotations at frames f and f+1, component-major; d: (3, 1, K)
    or (3, K) unit directions. Returns (n, K) radians. With R_f = T_f^-1 T_f+1 = S'_f W_f
    (S'_f = T_f^-1 S_f T_f is the shortest rotation taking d to R_f d, so its vector part is
    perpendicular to d and its w is >= 0), the swing-twist decomposition gives W_f's half angle
    as atan2(vec(R_f) . d, w(R_f)), and vec(R_f) . d = w0 (v1 . d) - w1 (v0 . d) - v0 . (v1 x d):
    no product of quaternions. Where the swing is half a turn (w(S') = 0) the angle is 0.
    """
    v0, w0 = t0[:3], t0[3]
    v1, w1 = t1[:3], t1[3]
    along = w0 * qk.dot(v1, d) - w1 * qk.dot(v0, d) - qk.dot(v0, qk.cross(v1, d))
    return np.arctan2(along, qk.dot(t0, t1))


#: the drift correction is computed this many times per window and normalised-lerped between
#: (the moving average varies over the window, not from frame to frame)
DRIFT_SAMPLES = 8


def contain_drift(o: np.ndarray, q_t: np.ndarray, offset: np.ndarray, window: int,
                  then: np.ndarray | None = None) -> np.ndarray:
    """Pull the moving average of D_f = O_f T_f^-1 (over ``window`` frames) back to the offset.

    o, q_t: (4, F, K) component-major; offset (K, 4). ``then`` (K, 4): a rotation applied on
    the parent side afterwards (the every-pose offset), in the same pass. Returns (4, F, K),
    normalised; ``o`` is overwritten. The average M is the chordal mean of every frame's D_f in
    a window centred on the frame (truncated at the ends; the normalised sum of the
    quaternions, signs aligned with w >= 0: the L2 mean for deviations well below pi); the
    correction C = then P M^-1 is computed every ``window / DRIFT_SAMPLES`` frames and
    normalised-lerped between, and O_f becomes C_f O_f.
    """
    n, k = o.shape[1], o.shape[2]
    total = np.zeros((4, n + 1, k))  # total[:, f] = sum of D over frames < f
    conj = np.array([-1.0, -1.0, -1.0, 1.0])[:, None, None]
    for s, e in blocks(n):
        dev = qk.compose(o[:, s:e], q_t[:, s:e] * conj)
        dev *= np.where(dev[3] < 0, -1.0, 1.0)
        np.cumsum(dev, axis=1, out=total[:, s + 1:e + 1])
        total[:, s + 1:e + 1] += total[:, s:s + 1]
    step = max(1, window // DRIFT_SAMPLES)
    at = np.unique(np.append(np.arange(0, n, step), n - 1))  # sample frames, the last one included
    lo, hi = np.maximum(at - window // 2, 0), np.minimum(at + (window - window // 2), n)
    mean = qk.normalize(total[:, hi] - total[:, lo])  # (4, samples, K)
    inv = mean * conj
    head = offset.T[:, None]  # (4, 1, K)
    if then is not None:
        head = qk.compose(then.T[:, None], head)
    corr = qk.make_continuous(qk.compose(head, inv))  # (4, samples, K), continuous: lerped below
    for s, e in blocks(n):
        f = np.arange(s, e)
        i1 = np.minimum(np.searchsorted(at, f, side="right"), len(at) - 1)
        i0 = np.maximum(i1 - 1, 0)
        span = at[i1] - at[i0]
        w = np.where(span > 0, (f - at[i0]) / np.maximum(span, 1), 0.0)[:, None]
        c = corr[:, i0] * (1.0 - w) + corr[:, i1] * w
        o[:, s:e] = qk.normalize(qk.compose(c, o[:, s:e]))
    return o


def timing_ratio(component: EmotionComponent, timing: str) -> tuple[float, str]:
    """The ratio of eq. 9 that ``timing`` asks for, and what it was measured from.

    ``"period"``: the gait periods' ratio (``component.frame_ratio``) when the component found
    both periods, else the clip durations'; ``"eq9"``: the clip durations' (the paper's
    n_E / n_B, ``extra["eq9_ratio"]``); ``"none"``: 1.
    """
    if timing == "none":
        return 1.0, "none"
    if timing == "period" and component.extra["timing_from"] == "periods":
        return float(component.frame_ratio), "periods"
    return float(component.extra["eq9_ratio"]), "durations"


def apply_component(component: EmotionComponent, target: Clip, s: float, p: Mapping[str, Any]) -> Clip:
    """``target`` with the variance-bbox ``component`` added at intensity ``s`` (not 0), params ``p``.

    Joints of the target the component does not name pass through unchanged; component joints
    the target lacks are ignored (both lists go to the output's ``metadata["variance_bbox"]``).
    """
    pos = {n: i for i, n in enumerate(component.joints)}
    idx = np.array([j for j, n in enumerate(target.joints) if n in pos], dtype=np.int64)
    cidx = np.array([pos[target.joints[j]] for j in idx], dtype=np.int64)
    offset_name = "offset_initial" if p["pose_offset"] == "initial" else "offset_mean"
    ratio, ratio_from = timing_ratio(component, p["timing"])
    n_o = target.n_frames
    if p["timing"] != "none":
        n_o = clip_ops.output_frames(target.n_frames, ratio, s)
    if len(idx):
        # speed removed from alpha: E's theta per frame brought to B's speed by the ratio of eq. 9
        speed = ratio if p["speed_in_alpha"] == "removed" else 1.0
        a = (component.value("alpha")[cidx] * speed) ** s
        b = component.value("beta")[cidx] ** s
        c = component.value("gamma")[cidx] ** s
        if p["pose_offset"] == "none":
            offset = np.tile(rot.IDENTITY, (len(idx), 1))
        else:
            offset = rot.power(component.value(offset_name)[cidx], s)
        q = modified_rotations(target, idx, a, b, c, offset,
                               axis_min_ratio=p["axis_min_ratio"], box_trim=p["box_trim"],
                               drift_window=p["drift_window"], n_out=n_o,
                               every_pose=p["offset_on"] == "every-pose")
    elif n_o != target.n_frames:
        q = clip_ops.resample_rotations(target.rotations, clip_ops.sample_points(target.n_frames, n_o))
    else:
        q = target.rotations
    t, sc = target.translations, target.scales
    if n_o != target.n_frames:
        pts = clip_ops.sample_points(target.n_frames, n_o)
        t = clip_ops.resample_linear(t, pts)
        sc = None if sc is None else clip_ops.resample_linear(sc, pts)
    for array in (t, q, sc):  # new arrays, frozen: the Clip takes them without a copy
        if array is not None and array.flags.owndata:
            array.setflags(write=False)
    in_target = set(target.joints)
    meta = dict(target.metadata)
    meta["variance_bbox"] = {
        "intensity": s, "frames": {"target": target.n_frames, "output": n_o},
        "timing_ratio": ratio, "timing_from": ratio_from,
        "passthrough_joints": [n for n in target.joints if n not in pos],
        "ignored_component_joints": [n for n in component.joints if n not in in_target],
        "params": dict(p)}
    return target.replace(translations=t, rotations=q, scales=sc, metadata=meta)
