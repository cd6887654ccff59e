"""Built-in estimator ``posture-amplitude``: mean posture, deviation amplitude and cycle timing.

Beyond the paper (docs/method.md, "Beyond the paper: posture-amplitude"). It keeps the paper's
idea (per-joint emotion components from one neutral/emotional pair, applied to any action,
periodic or not) and replaces the measurements that the Bandai captures showed to break:

estimate(neutral B, emotional E), per joint (rotations of :mod:`usdemo.styletransfer.frames`:
local, the pelvis heading-free):
  offset  (J, 4)     P = M_E M_B^-1, the change of mean posture (Unuma's constant term)
  amp     (J, 3, 3)  K, the deviation-amplitude map in B's principal axes
                     (:mod:`usdemo.styletransfer.deviation`); gains (J, 3) beside it
  frame_ratio        P_E / P_B of gait periods (motion-energy durations if not periodic)
apply(component, target T, intensity s), per joint and frame, no integration:
  O_f = P^s M_T exp(K^s log(M_T^-1 T_f))      then O is retimed to round(ratio^s n_T) frames
  and, with ``foot_lock``, the root translation is corrected so that feet T plants stay planted.

s = 0 returns T; E = B gives P = identity, K = I, ratio 1 and so O = T exactly. Joints the
component does not name keep their motion; so do the pelvis's ancestors.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..clip import Clip
from ..emotion import EmotionComponent
from ..errors import PluginError, UsdemoError
from ..hookspecs import hookimpl
from ..method import quat
from ..method import timing as retiming
from ..method.synthesis import scale_rotation
from ..records import EstimatorSpec
from ..styletransfer import deviation, footlock, frames, timing

NAME = "posture-amplitude"
VERSION = "1"
MIN_FRAMES = 3

#: parameter -> (default, description)
PARAMS: dict[str, tuple[Any, str]] = {
    "posture": (True, "add the change of mean posture P = M_E M_B^-1 (parent frame)"),
    "amplitude": ("principal", "'principal' = per-axis deviation gains in B's principal axes, "
                               "'isotropic' = one gain per joint, 'none' = keep T's amplitude"),
    "timing": ("period", "'period' = retime by P_E/P_B (gait periods, else motion-energy "
                         "durations), 'eq9' = the paper's n_E/n_B, 'none' = keep T's timing"),
    "foot_lock": (True, "correct the root translation so that feet planted in T stay planted"),
    "min_amplitude": (0.02, "radians: a principal direction B moves less than this (RMS) keeps gain 1"),
    "max_ratio": (3.0, "gains and the timing ratio are clamped to [1/max_ratio, max_ratio]"),
}
DEFAULT_PARAMS = {k: v for k, (v, _) in PARAMS.items()}
_CHOICES = {"amplitude": ("principal", "isotropic", "none"), "timing": ("period", "eq9", "none")}


def resolve_params(*layers: Mapping[str, Any] | None) -> dict[str, Any]:
    """Defaults overridden by each layer in turn, coerced and checked (a UsdemoError names the key)."""
    out = dict(DEFAULT_PARAMS)
    for layer in layers:
        for key, raw in (layer or {}).items():
            if key not in PARAMS:
                raise UsdemoError(f"estimator {NAME!r} has no parameter {key!r} (known: {', '.join(PARAMS)})")
            out[key] = raw
    for key, raw in out.items():
        if key in _CHOICES:
            if str(raw) not in _CHOICES[key]:
                raise UsdemoError(f"{NAME} parameter {key}={raw!r}: expected one of {', '.join(_CHOICES[key])}")
            out[key] = str(raw)
        elif isinstance(DEFAULT_PARAMS[key], bool):
            if isinstance(raw, str) and raw.lower() in ("true", "false", "yes", "no", "on", "off", "1", "0"):
                raw = raw.lower() in ("true", "yes", "on", "1")
            if not isinstance(raw, (bool, np.bool_)):
                raise UsdemoError(f"{NAME} parameter {key}={raw!r}: expected true or false")
            out[key] = bool(raw)
        else:
            try:
                val = float(raw)
            except (TypeError, ValueError):
                raise UsdemoError(f"{NAME} parameter {key}={raw!r}: expected a number") from None
            lo = 1.0 if key == "max_ratio" else 0.0
            if not (math.isfinite(val) and (val >= lo if key == "max_ratio" else val > lo)):
                raise UsdemoError(f"{NAME} parameter {key}={raw!r}: expected a number "
                                  f"{'>= 1' if key == 'max_ratio' else '> 0'}")
            out[key] = val
    return out


def _check_frames(clip: Clip, role: str) -> None:
    if clip.n_frames < MIN_FRAMES:
        where = f" ({clip.source.path})" if clip.source.path else ""
        raise UsdemoError(f"the {role} clip{where} has {clip.n_frames} frame(s); {NAME} needs at least "
                          f"{MIN_FRAMES}", path=clip.source.path)


def estimate(neutral: Clip, emotional: Clip, params: Mapping[str, Any] | None = None) -> EmotionComponent:
    """The component of ``emotional`` relative to ``neutral`` (same joints, same order)."""
    p = resolve_params(params)
    _check_frames(neutral, "neutral")
    _check_frames(emotional, "emotional")
    if neutral.joints != emotional.joints:
        raise UsdemoError(f"{NAME}: the neutral and emotional clips must have the same joints in the same "
                          "order (match them by name first)")
    fb, fe = frames.posture_frames(neutral), frames.posture_frames(emotional)
    m_b, m_e = deviation.mean_posture(fb.q), deviation.mean_posture(fe.q)
    offset = quat.normalize(quat.mul(m_e, quat.conj(m_b)))
    c_b = deviation.second_moment(deviation.deviations(fb.q, m_b))
    c_e = deviation.second_moment(deviation.deviations(fe.q, m_e))
    amp, gains = deviation.amplitude_map(c_b, c_e, min_amplitude=p["min_amplitude"], max_ratio=p["max_ratio"],
                                         isotropic=p["amplitude"] == "isotropic")
    # joints above the pelvis (static roots) and joints that do not move keep their motion
    keep = fb.above | fe.above
    offset[keep] = [0.0, 0.0, 0.0, 1.0]
    amp[keep] = np.eye(3)
    gains[keep] = 1.0
    fallbacks = [{"joint": n, "quantity": "amp", "reason": f"neutral RMS deviation below {p['min_amplitude']} "
                  "rad along a principal axis: gain 1 there"}
                 for n, c in zip(neutral.joints, c_b) if not np.all(np.sqrt(np.maximum(np.linalg.eigvalsh(c), 0))
                                                                  >= p["min_amplitude"])]
    ratio, how = timing.speed_ratio(neutral, emotional, p["max_ratio"])
    return EmotionComponent(
        estimator=NAME, estimator_version=VERSION, joints=neutral.joints,
        values={"offset": offset, "amp": amp, "gains": gains},
        frame_ratio=ratio, params=p, fallbacks=fallbacks,
        extra={"timing_from": how, "pelvis": neutral.joints[fb.pelvis],
               "eq9_ratio": (emotional.n_frames / emotional.fps) / (neutral.n_frames / neutral.fps),
               "frames": {"neutral": neutral.n_frames, "emotional": emotional.n_frames}})


def apply(component: EmotionComponent, target: Clip, intensity: float = 1.0,
          params: Mapping[str, Any] | None = None) -> Clip:
    """``target`` with ``component`` added at ``intensity`` (0: the target itself)."""
    if component.estimator != NAME:
        raise PluginError(f"this component was made by estimator {component.estimator!r}; {NAME} cannot "
                          f"apply it (use --estimator {component.estimator})")
    s = float(intensity)
    if not math.isfinite(s):
        raise UsdemoError(f"intensity must be a finite number, got {intensity!r}")
    if s == 0.0:
        return target
    stored = {k: v for k, v in component.params.items() if k in PARAMS}
    p = resolve_params(stored, params)
    _check_frames(target, "target")
    pf = frames.posture_frames(target)
    pos = {n: i for i, n in enumerate(component.joints)}
    idx = np.array([j for j, n in enumerate(target.joints) if n in pos and not pf.above[j]], dtype=np.int64)
    cidx = np.array([pos[target.joints[j]] for j in idx], dtype=np.int64)
    q = pf.q
    changed = False
    if len(idx):
        offset = component.value("offset")[cidx] if p["posture"] else np.tile([0.0, 0.0, 0.0, 1.0], (len(idx), 1))
        offset = scale_rotation(offset, s)
        k = component.value("amp")[cidx] if p["amplitude"] != "none" else np.tile(np.eye(3), (len(idx), 1, 1))
        if p["amplitude"] == "isotropic":
            g = np.cbrt(np.abs(np.linalg.det(k)))
            k = g[:, None, None] * np.eye(3)[None]
        k = deviation.power_map(k, s)
        active = ~(np.all(np.abs(k - np.eye(3)) < 1e-12, axis=(1, 2))
                   & (np.linalg.norm(offset[:, :3], axis=-1) < 1e-12))
        if np.any(active):
            j, ka, oa = idx[active], k[active], offset[active]
            qt = q[:, j]
            m_t = deviation.mean_posture(qt)
            d = deviation.deviations(qt, m_t)
            d_o = np.einsum("jik,fjk->fji", ka, d)
            o = quat.mul(quat.mul(oa, m_t)[None], quat.exp(d_o))
            q = np.array(q)
            q[:, j] = quat.normalize(o)
            changed = True
    rot_out = frames.to_local(pf, q) if changed else target.rotations
    if changed:
        # joints not rebuilt are copied bit for bit (to_local recomputes the pelvis)
        rebuilt = np.zeros(target.n_joints, dtype=bool)
        rebuilt[idx[active]] = True
        rot_out = np.where(rebuilt[None, :, None], rot_out, target.rotations)
        from .. import rotations as rot
        rot_out = rot.make_continuous(rot_out, axis=0)
    trans = target.translations
    if changed and p["foot_lock"]:
        trans = footlock.lock_root(target, rot_out)
    n_o = target.n_frames
    ratio = 1.0
    if p["timing"] == "period":
        ratio = component.frame_ratio
    elif p["timing"] == "eq9":
        ratio = float(component.extra.get("eq9_ratio", 1.0))
    if ratio != 1.0:
        n_o = max(2, int(round(ratio ** s * target.n_frames)))
    sc = target.scales
    if n_o != target.n_frames:
        trans, rot_out, sc = retiming.retime_arrays(trans, rot_out, sc, n_o)
    meta = dict(target.metadata)
    meta["posture_amplitude"] = {"intensity": s, "frames": {"target": target.n_frames, "output": n_o},
                                 "passthrough_joints": [n for n in target.joints if n not in pos],
                                 "params": dict(p)}
    return target.replace(translations=trans, rotations=rot_out, scales=sc, metadata=meta)


@hookimpl
def usdemo_estimators():
    return [EstimatorSpec(
        name=NAME,
        description="mean-posture offset and per-axis deviation amplitude per joint (no integration), "
                    "retimed by the gait-period ratio, feet kept planted",
        estimate=estimate, apply=apply, version=VERSION, default_params=DEFAULT_PARAMS)]
