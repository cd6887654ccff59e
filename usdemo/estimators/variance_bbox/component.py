"""The emotion component, paper eq. (3)-(5), and the pose offsets of section 2.5.

Per joint i (arrays are (J,) unless stated):

    (3) alpha = sqrt(sigma_E^2 / sigma_B^2)
    (4) sigma^2 = 1/(n-1) sum_j theta_j^2     (a mean square about 0, not a variance: the paper's)
    (5) beta = dx_E / dx_B,  gamma = dy_E / dy_B

theta is taken per second (theta * fps), so two clips at different frame rates compare
(identical to the paper when the rates are equal). dx, dy are the latitude and longitude
widths of the box around the folded axes (:mod:`.axes`) of the frames whose
theta is at least ``axis_min_ratio`` times the joint's RMS theta: near theta = 0 the axis is
mocap noise. ``box_trim`` > 0 replaces min/max by the trim and 1-trim quantiles (0 = the
paper's bounding box).

Guards (each use is reported as a fallback {"joint", "quantity", "reason"}):
  - a joint whose RMS angular speed is below ``static_speed`` rad/s in both clips: ratio 1;
    in only one of them: the floor ``static_speed`` stands in for that clip's sigma;
  - fewer than ``MIN_AXES`` measurable axes in either clip: beta = gamma = 1;
  - a box width below ``min_width`` radians (a hinge such as the knee has latitude and
    longitude widths ~ 0): both below -> 1; one below -> the floor stands in for it;
  - any ratio outside [1/max_ratio, max_ratio] is clamped.

Eq. (9)'s n counts frames of one gait cycle (:func:`gait_period_or_nan`), where both clips have
one, rather than of the whole clip: a take's length counts how many cycles it happens to hold
as much as how fast they are.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import parallel
from ... import rotations as rot
from ...clip import Clip, constant_joints
from ...errors import UsdemoError
from ...motion.directions import bone_directions, world_oriented
from ...motion.gait import gait_period
from ...motion.swing import Features, features
from ...rotations._kernels import blocks
from .axes import axis_frames, folded_coordinates, lat_lon, longitude_slope

#: a box needs at least this many measurable axes
MIN_AXES = 3
#: the gait period is measured over at most this many seconds from the start of a clip (dozens
#: of cycles: as good as the whole clip, at a bounded cost for long clips)
PERIOD_SPAN = 20.0


def gait_period_or_nan(clip: Clip) -> float:
    """The gait period of ``clip`` in seconds (:func:`usdemo.motion.gait.gait_period`) over at
    most its first ``PERIOD_SPAN`` seconds; NaN when there is none (aperiodic motion), when it
    cannot be measured (no legs to find it from), or when the clip is a single cycle (a loop:
    its period is its length, which says nothing the clip durations do not)."""
    n = min(clip.n_frames, max(MIN_AXES, int(PERIOD_SPAN * clip.fps)))
    if n < clip.n_frames:
        clip = clip.replace(translations=clip.translations[:n], rotations=clip.rotations[:n],
                            scales=None if clip.scales is None else clip.scales[:n])
    try:
        period = gait_period(clip)
    except UsdemoError:
        return float("nan")
    return float("nan") if period >= clip.n_frames / clip.fps * (1 - 1e-9) else period


@dataclass(frozen=True)
class Measure:
    """Features of one clip with their axis coordinates and box.

    feats: the :class:`Features`; rms: (J,) RMS theta in rad/s (eq. 4 per second);
    use: (F-1, J) axes inside the box; frames: (J, 3, 3) lat/lon frames (rows e1, e2, pole);
    sign, lat, lon: (F-1, J) fold sign and axis coordinates, radians (None when measured for
    the box only);
    box: (J, 4) lat_lo, lat_hi, lon_lo, lon_hi; count: (J,) axes in the box.
    """

    feats: Features
    rms: np.ndarray
    use: np.ndarray
    frames: np.ndarray
    sign: np.ndarray | None
    lat: np.ndarray | None
    lon: np.ndarray | None
    box: np.ndarray
    count: np.ndarray

    @property
    def widths(self) -> np.ndarray:
        """(J, 2) latitude width dx and longitude width dy, radians."""
        return np.stack([self.box[:, 1] - self.box[:, 0], self.box[:, 3] - self.box[:, 2]], axis=-1)

    @property
    def centre(self) -> np.ndarray:
        """(J, 2) latitude cx and longitude cy of the box centre, radians."""
        return np.stack([self.box[:, 1] + self.box[:, 0], self.box[:, 3] + self.box[:, 2]], axis=-1) / 2


def _box(x: np.ndarray, use: np.ndarray, count: np.ndarray, trim: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-column (lo, hi) of x (N, J) over rows where use; 0 where a column has no rows."""
    ok = count > 0
    if trim > 0:
        masked = np.where(use, x, np.nan)
        masked[:, ~ok] = 0.0  # nanquantile warns on all-NaN columns
        lo, hi = np.nanquantile(masked, [trim, 1.0 - trim], axis=0)
    else:
        lo, hi = _extent(x, use)
    return np.where(ok, lo, 0.0), np.where(ok, hi, 0.0)


def _extent(x: np.ndarray, use: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-column (min, max) of x (N, J) over rows where use; +inf, -inf where there are none."""
    return (np.where(use, x, np.inf).min(axis=0, initial=np.inf),
            np.where(use, x, -np.inf).max(axis=0, initial=-np.inf))


def measure(clip: Clip, *, axis_min_ratio: float, box_trim: float,
            joints: np.ndarray | None = None, dirs: np.ndarray | None = None,
            rotations: np.ndarray | None = None, coordinates: bool = True) -> Measure:
    """Eq. (1)-(2) and (4) for ``clip`` (all joints, or the indices ``joints``), with eq. (5)'s box.

    ``dirs``: the clip's (J, 3) joint-vector directions if already known; ``rotations``:
    those joints' rotations, component-major (4, F, K), if already gathered. ``coordinates=False``: only the box is
    wanted, and sign, lat and lon are None. With the paper's min/max box (``box_trim`` 0) the
    box is then taken over sin(latitude) and tan(longitude), which increase with them, and
    only its ends go through arcsin and arctan (the same box up to rounding, ~1e-16 rad,
    without two inverse trigonometric functions per frame and joint).
    """
    f = features(clip, joints, dirs, rotations=rotations)
    rms_frame = np.sqrt(np.mean(f.theta ** 2, axis=0))
    use = f.defined & (f.theta >= axis_min_ratio * rms_frame) & (f.theta > 0)
    frames = axis_frames(f.v, f.axis, use)
    count = use.sum(axis=0)
    if coordinates or box_trim > 0:
        sign, lat, lon = lat_lon(f.axis, frames)
        lat_lo, lat_hi = _box(lat, use, count, box_trim)
        lon_lo, lon_hi = _box(lon, use, count, box_trim)
    else:
        sign = lat = lon = None
        k = len(count)
        z_lo, t_lo, z_hi, t_hi = np.full(k, np.inf), np.full(k, np.inf), np.full(k, -np.inf), np.full(k, -np.inf)
        for s, e in blocks(len(use)):
            _, c = folded_coordinates(f.axis[:, s:e], frames)
            for x, lo, hi in ((c[2], z_lo, z_hi), (longitude_slope(c), t_lo, t_hi)):
                block_lo, block_hi = _extent(x, use[s:e])
                np.minimum(lo, block_lo, out=lo)
                np.maximum(hi, block_hi, out=hi)
        ok = count > 0
        lat_lo, lat_hi = (np.where(ok, np.arcsin(np.clip(z, -1.0, 1.0)), 0.0) for z in (z_lo, z_hi))
        lon_lo, lon_hi = (np.where(ok, np.arctan(t), 0.0) for t in (t_lo, t_hi))
    return Measure(feats=f, rms=rms_frame * clip.fps, use=use, frames=frames, sign=sign, lat=lat, lon=lon,
                   box=np.stack([lat_lo, lat_hi, lon_lo, lon_hi], axis=-1), count=count)


#: joints measured at a time: arrays of (frames x CHUNK) stay in cache (benchmarks/README.md, bench_method)
CHUNK = 16


@dataclass(frozen=True)
class Summary:
    """What eq. (3)-(5) need of one clip, per joint (J,): rms (rad/s), widths (J, 2) rad, count."""

    rms: np.ndarray
    widths: np.ndarray
    count: np.ndarray


def summarize(clip: Clip, *, axis_min_ratio: float, box_trim: float) -> Summary:
    """:func:`measure` of every joint, CHUNK joints at a time (the groups in threads only when
    ``USDEMO_THREADS`` is set, see :mod:`usdemo.parallel`), keeping only the per-joint numbers.

    A joint whose rotation never changes (an End Site, a static root) is not measured: its
    rms, widths and count are 0.
    """
    j = clip.n_joints
    rms, widths, count = np.zeros(j), np.zeros((j, 2)), np.zeros(j, dtype=np.int64)
    q = clip.rotations
    moving = np.flatnonzero(~constant_joints(q))
    dirs, _ = bone_directions(clip)

    def measure_part(part: np.ndarray) -> None:  # groups write disjoint joints: thread-safe
        m = measure(clip, axis_min_ratio=axis_min_ratio, box_trim=box_trim, joints=part, dirs=dirs,
                    coordinates=False)
        rms[part], widths[part], count[part] = m.rms, m.widths, m.count

    parts = [moving[start:start + CHUNK] for start in range(0, len(moving), CHUNK)]
    parallel.map_in_threads(measure_part, parts, n_frames=clip.n_frames, small_ops=True)
    return Summary(rms=rms, widths=widths, count=count)


def guarded_ratio(num: np.ndarray, den: np.ndarray, floor: float, max_ratio: float,
                  joints: tuple[str, ...], quantity: str, what: str,
                  fallbacks: list[dict[str, str]]) -> np.ndarray:
    """num / den per joint with the floor and clamp guards; appends a fallback per guarded joint."""
    out = np.empty(len(joints))
    for j, name in enumerate(joints):
        n, d = float(num[j]), float(den[j])
        if n < floor and d < floor:
            out[j] = 1.0
            fallbacks.append({"joint": name, "quantity": quantity,
                              "reason": f"{what} below {floor:g} in both clips (neutral {d:.3g}, "
                                        f"emotional {n:.3g}); ratio set to 1"})
            continue
        r = max(n, floor) / max(d, floor)
        if n < floor or d < floor:
            which = "neutral" if d < floor else "emotional"
            fallbacks.append({"joint": name, "quantity": quantity,
                              "reason": f"{what} of the {which} clip below {floor:g} (neutral {d:.3g}, "
                                        f"emotional {n:.3g}); the floor stands in for it"})
        if not (1.0 / max_ratio <= r <= max_ratio):
            clamped = min(max(r, 1.0 / max_ratio), max_ratio)
            fallbacks.append({"joint": name, "quantity": quantity,
                              "reason": f"ratio {r:.3g} clamped to {clamped:.3g} (max_ratio {max_ratio:g})"})
            r = clamped
        out[j] = r
    return out


def remove_heading(q: np.ndarray, up: np.ndarray) -> np.ndarray:
    """The swing part (..., 4) of rotations q (..., 4) once their twist about ``up`` (..., 3) is removed."""
    proj = np.sum(q[..., :3] * up, axis=-1, keepdims=True) * up
    twist = np.concatenate([proj, q[..., 3:]], axis=-1)
    n = np.linalg.norm(twist, axis=-1, keepdims=True)
    twist = np.where(n > 1e-12, twist / np.maximum(n, 1e-300), rot.IDENTITY)
    return rot.normalize(rot.compose_unit(q, rot.inverse(twist)))


def pose_offsets(neutral: Clip, emotional: Clip) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint posture offsets, parent frame: E0 B0^-1 (initial poses) and mean(E) mean(B)^-1.

    Both (J, 4). For world-oriented joints (a root, or Bandai's Hips below a static root) the
    heading (twist about the up axis) is removed: it says where the performer faced, not how.
    """
    initial = rot.compose_unit(emotional.rotations[0], rot.inverse(neutral.rotations[0]))
    mean = rot.compose_unit(rot.mean_rotation(emotional.rotations), rot.inverse(rot.mean_rotation(neutral.rotations)))
    mask, up = world_oriented(neutral)
    initial[mask] = remove_heading(initial[mask], up[mask])
    mean[mask] = remove_heading(mean[mask], up[mask])
    return rot.normalize(initial), rot.normalize(mean)


def estimate(neutral: Clip, emotional: Clip, *, axis_min_ratio: float, box_trim: float,
             static_speed: float, min_width: float, max_ratio: float
             ) -> tuple[dict[str, np.ndarray], list[dict[str, str]]]:
    """alpha, beta, gamma, the pose offsets and the measurements behind them, and the fallbacks.

    neutral and emotional have the same joint names in the same order. Returned values (first
    axis J): alpha, beta, gamma; offset_initial, offset_mean (J, 4); rms_neutral, rms_emotional
    (rad/s); widths_neutral, widths_emotional (J, 2) radians (dx, dy).
    """
    joints = neutral.joints
    mb = summarize(neutral, axis_min_ratio=axis_min_ratio, box_trim=box_trim)
    me = summarize(emotional, axis_min_ratio=axis_min_ratio, box_trim=box_trim)
    fallbacks: list[dict[str, str]] = []
    alpha = guarded_ratio(me.rms, mb.rms, static_speed, max_ratio, joints, "alpha",
                          "RMS angular speed (rad/s)", fallbacks)
    wb, we = mb.widths, me.widths
    few = (mb.count < MIN_AXES) | (me.count < MIN_AXES)
    for j in np.flatnonzero(few):
        for q in ("beta", "gamma"):
            fallbacks.append({"joint": joints[j], "quantity": q,
                              "reason": f"too few measurable rotation axes (neutral {int(mb.count[j])}, "
                                        f"emotional {int(me.count[j])}, need {MIN_AXES}); ratio set to 1"})
    keep = ~few
    sub = tuple(n for n, k in zip(joints, keep) if k)
    beta = np.ones(len(joints))
    gamma = np.ones(len(joints))
    beta[keep] = guarded_ratio(we[keep, 0], wb[keep, 0], min_width, max_ratio, sub, "beta",
                               "latitude width (rad)", fallbacks)
    gamma[keep] = guarded_ratio(we[keep, 1], wb[keep, 1], min_width, max_ratio, sub, "gamma",
                                "longitude width (rad)", fallbacks)
    off_initial, off_mean = pose_offsets(neutral, emotional)
    values = {"alpha": alpha, "beta": beta, "gamma": gamma,
              "offset_initial": off_initial, "offset_mean": off_mean,
              "rms_neutral": mb.rms, "rms_emotional": me.rms,
              "widths_neutral": wb, "widths_emotional": we}
    return values, fallbacks
