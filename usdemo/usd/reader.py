"""The UsdSkel reader: a Skeleton and the SkelAnimation it plays -> a :class:`~usdemo.clip.Clip`.

Reads .usda, .usdc, .usd and .usdz. The steps, each in its own module:

1. open the stage (:mod:`.opening`: broken layers, unresolved references -> InputError);
2. find the skeletons and the animation each plays through its bindings (:mod:`.bindings`;
   ``skel:animationSource`` on the Skeleton or inherited inside its SkelRoot, resolved by
   ``UsdSkel.Cache``); pick the one named by the ``skeleton`` read option when there are several;
3. decide the frame grid from the authored sample times (:mod:`.timing`);
4. read translations/rotations/scales on that grid (:mod:`.samples`) and map them from the
   animation's joint order to the Skeleton's with ``UsdSkel.AnimMapper``; joints the animation
   does not cover keep the Skeleton's rest transform at every frame.

The clip is in the Skeleton's joint order (UsdSkel requires it ancestral). Joint names are the
short names of the joint paths (:func:`usdemo.usd.names.short_names`), or the original names a
usdemo writer stored in the Skeleton's customData; ``Skeleton.joint_paths`` keeps the paths
exactly as authored. Units are the stage's: ``meters_per_unit`` and ``up_axis`` come from the
stage metadata (USD's fallbacks 0.01 and Y when unauthored).

clip.metadata gets (all JSON-able):
  ``usd_layer``: the root layer's real path; ``usd_skeleton``, ``usd_animation``,
  ``usd_skel_root``: prim paths; ``usd_skeletons``: every Skeleton on the stage;
  ``usd_timing``: the facts of :func:`usdemo.usd.timing.decide_grid` plus how each attribute
  was read; ``usd_rest_filled_joints``: joints the animation does not cover;
  ``usd_placement``: how the Skeleton prim's world transform was kept (below).

Placement and time codes: the Skeleton prim's local-to-world transform (its xformOps and its
ancestors') becomes ``Clip.placement`` when it is the same at every frame; when it is animated,
it is baked into the root joints frame by frame (:func:`usdemo.placement.bake_placement`), so
the clip's joints are where the stage shows them either way. The clip keeps the source's
timeline: ``start_time_code`` is the first frame's time code, put on the stage's frame grid
(multiples of ``timeCodesPerSecond / framesPerSecond``) when it drifts off it by less than
:data:`START_SNAP_FRAMES` of a frame, and ``time_codes_per_second`` is the stage's.
"""
from __future__ import annotations

import os
import threading
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Tf, Usd, UsdGeom, UsdSkel, Vt

from .. import rotations as rot
from ..atomic import sha256_file
from ..clip import Clip, ClipSource, Skeleton
from ..errors import InputError, UsdemoError, UsdemoWarning
from ..placement import bake_placement
from . import names
from .bindings import (SkelBinding, choose_skeleton, find_skeletons, rest_pose, stage_path_of,
                       token_array_problem)
from .opening import captured_stderr, open_stage_for_reading, warn_diagnostics
from .samples import sample_array
from .stage_util import tf_error_text
from .timing import FrameGrid, decide_grid

FORMAT = "usdskel"
#: A first time code within this many stage frames of the frame grid is put on it (the Unity
#: Elephant's 1.00000005 becomes 1).
START_SNAP_FRAMES = 1e-4


def warner(options: Mapping[str, Any]) -> Callable[[str], None]:
    """The ``warn`` option when callable, else one that issues a UsdemoWarning."""
    warn = options.get("warn")
    if callable(warn):
        return warn
    return lambda msg: warnings.warn(msg, UsdemoWarning, stacklevel=4)


def stage_units(stage: Usd.Stage) -> tuple[float, str]:
    """(metersPerUnit, upAxis) of the stage, USD's fallbacks where unauthored; InputError
    when either is authored with the wrong type (``upAxis = </Y>``)."""
    info = stage.GetRootLayer().pseudoRoot
    for key, types, expected in (("metersPerUnit", (float, int), "a number"),
                                 ("upAxis", (str,), 'a token ("Y" or "Z")')):
        if info.HasInfo(key):
            value = info.GetInfo(key)
            if isinstance(value, bool) or not isinstance(value, types):
                raise InputError(f"the stage's {key} is {value!r}; expected {expected}")
    try:
        return float(UsdGeom.GetStageMetersPerUnit(stage)), str(UsdGeom.GetStageUpAxis(stage))
    except Tf.ErrorException as exc:
        raise InputError(f"the stage's metersPerUnit or upAxis cannot be read: {tf_error_text(exc)[0]}") from None


def joint_names(binding: SkelBinding, paths: tuple[str, ...]) -> tuple[str, ...]:
    """Clip joint names: the originals a usdemo writer kept in customData, else short names."""
    data = binding.skeleton.GetPrim().GetCustomDataByKey(
        f"{names.CUSTOM_DATA_KEY}:{names.ORIGINAL_NAMES_KEY}")
    if data is not None:
        original = [str(x) for x in data]
        if len(original) == len(paths) and len(set(original)) == len(original):
            return tuple(original)
    return tuple(names.short_names(paths))


def animation_index_map(anim: UsdSkel.Animation, skel_joints: Vt.TokenArray) -> np.ndarray:
    """(J,) index into the animation's joint arrays for each Skeleton joint, -1 where the
    animation does not cover it (UsdSkel.AnimMapper's mapping, computed once)."""
    bad = token_array_problem(anim.GetJointsAttr(), "SkelAnimation joints")
    if bad:
        raise InputError(bad.replace("its ", "the ", 1))
    anim_joints = anim.GetJointsAttr().Get()
    mapper = UsdSkel.AnimMapper(anim_joints, skel_joints)
    n_anim = len(anim_joints)
    if mapper.IsIdentity():
        return np.arange(n_anim, dtype=np.int64)
    target = Vt.IntArray(len(skel_joints), -1)
    mapped = mapper.Remap(Vt.IntArray(list(range(n_anim))), target, 1, -1)
    return np.asarray(mapped if mapped is not None else target, dtype=np.int64)


def authored_times(anim: UsdSkel.Animation) -> list[np.ndarray]:
    """Authored sample times (time codes) of translations, rotations and scales (each (n_i,))."""
    return [np.asarray(a.GetTimeSamples(), dtype=np.float64)
            for a in (anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr())]


def sample_animation(anim: UsdSkel.Animation, times: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, str]]:
    """The animation's own arrays at ``times``: translations (F, A, 3), rotations (F, A, 4)
    xyzw normalised (float64), scales (F, A, 3), in the animation's joint order; and how each
    was read. Translations and scales keep their stored dtype (float32, float16) and may be
    read-only broadcast views of a default value: copy before writing to them."""
    n = len(anim.GetJointsAttr().Get())
    how: dict[str, str] = {}
    t, how["translations"] = sample_array(anim.GetTranslationsAttr(), times, n)
    q, how["rotations"] = sample_array(anim.GetRotationsAttr(), times, n)
    s, how["scales"] = sample_array(anim.GetScalesAttr(), times, n)
    norms = np.sqrt(np.einsum("...i,...i->...", q, q, dtype=np.float64))
    for name, arr, total in (("translations", t, None), ("rotations", q, norms), ("scales", s, None)):
        # one pass: a float64 sum of float32/16 values is finite unless a value is not
        if total is None:
            total = np.add.reduce(arr, axis=None, dtype=np.float64)
        if not np.all(np.isfinite(total)):
            f, j, _ = (int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            raise InputError(f"attribute <{anim.GetPrim().GetPath()}.{name}> holds a non-finite value "
                             f"for joint {j} at time code {times[f]:g}")
    q = q.astype(np.float64)
    if np.any(norms < 1e-6):
        f, j = (int(i) for i in np.argwhere(norms < 1e-6)[0])
        raise InputError(f"attribute <{anim.GetRotationsAttr().GetPath()}> holds a zero quaternion "
                         f"for joint {j} at time code {times[f]:g}")
    q /= norms[..., None]
    return t, q, s, how


def to_skeleton_order(index: np.ndarray, anim_values: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """(F, J, k): animation values (F, A, k) put in Skeleton order; uncovered joints get rest (J, k)."""
    covered = index >= 0
    if len(index) == anim_values.shape[1] and np.array_equal(index, np.arange(len(index))):
        return anim_values
    out = np.take(anim_values, np.where(covered, index, 0), axis=1).astype(np.float64)
    if not np.all(covered):
        out[:, ~covered] = rest[~covered]
    return out


def _transform_varies(prim: Usd.Prim) -> bool:
    while prim and not prim.IsPseudoRoot():
        xf = UsdGeom.Xformable(prim)
        if xf and xf.TransformMightBeTimeVarying():
            return True
        prim = prim.GetParent()
    return False


def skeleton_to_world(binding: SkelBinding, times: np.ndarray) -> np.ndarray:
    """The Skeleton prim's local-to-world matrices (row-vector): (4, 4) when it is the same at
    every one of ``times`` (F,), else (F, 4, 4), one per time."""
    prim = binding.skeleton.GetPrim()
    xf = UsdGeom.Xformable(prim)
    first = np.array(xf.ComputeLocalToWorldTransform(float(times[0])))
    if len(times) < 2 or not _transform_varies(prim):
        return first
    per_frame = np.array([np.array(xf.ComputeLocalToWorldTransform(float(t))) for t in times])
    if np.all(per_frame == first):
        return first
    return per_frame


def start_time_code(grid: FrameGrid) -> float:
    """The first frame's time code, on the stage's frame grid when within START_SNAP_FRAMES."""
    first = float(grid.times[0])
    frame_codes = grid.facts["time_codes_per_second"] / grid.facts["frames_per_second"]
    snapped = round(first / frame_codes) * frame_codes
    return float(snapped) if abs(first - snapped) <= START_SNAP_FRAMES * frame_codes else first


def _producer(stage: Usd.Stage) -> str | None:
    data = stage.GetRootLayer().customLayerData or {}
    usdemo = data.get("usdemo")
    if isinstance(usdemo, Mapping) and usdemo.get("version"):
        return f"usdemo {usdemo['version']}"
    creator = data.get("creator")
    return str(creator) if creator else None


def clip_from_binding(stage: Usd.Stage, binding: SkelBinding, *, source: ClipSource,
                      warn: Callable[[str], None], grid: FrameGrid | None = None,
                      extra_metadata: Mapping[str, Any] | None = None) -> Clip:
    """The Clip of ``binding``'s animation on ``grid`` (decided from the authored times if None)."""
    anim = binding.animation
    assert anim is not None and binding.query is not None
    paths = binding.joint_paths()
    rest_t, rest_q, rest_s, bind = rest_pose(binding, warn)
    if grid is None:
        ranged = stage.HasAuthoredTimeCodeRange()
        grid = decide_grid(authored_times(anim),
                           time_codes_per_second=stage.GetTimeCodesPerSecond(),
                           frames_per_second=stage.GetFramesPerSecond(),
                           start_time_code=stage.GetStartTimeCode() if ranged else None,
                           end_time_code=stage.GetEndTimeCode() if ranged else None)
    t_anim, q_anim, s_anim, how = sample_animation(anim, grid.times)
    index = animation_index_map(anim, binding.skeleton.GetJointsAttr().Get())
    anim_joints = [str(j) for j in anim.GetJointsAttr().Get()]
    unknown = sorted(set(anim_joints) - set(paths))
    if unknown:
        warn(f"SkelAnimation <{anim.GetPrim().GetPath()}> animates {len(unknown)} joint(s) the "
             f"Skeleton <{binding.path}> does not have, ignored: {', '.join(unknown[:5])}"
             f"{', ...' if len(unknown) > 5 else ''}")
    translations = to_skeleton_order(index, t_anim, rest_t)
    rotations = rot.make_continuous(to_skeleton_order(index, q_anim, rest_q), axis=0)
    scales = to_skeleton_order(index, s_anim, rest_s)
    if np.all(scales == 1.0):
        scales = None
    mpu, up = stage_units(stage)
    joints = joint_names(binding, paths)
    skeleton = Skeleton(joints=joints, parents=binding.parents(), rest_translations=rest_t,
                        rest_rotations=rest_q, bind_transforms=bind, joint_paths=paths)
    facts = dict(grid.facts)
    facts["read"] = how
    root_layer = stage.GetRootLayer()
    facts["time_codes_per_second_authored"] = bool(root_layer.HasTimeCodesPerSecond())
    facts["frames_per_second_authored"] = bool(root_layer.HasFramesPerSecond())
    facts["meters_per_unit_authored"] = stage.HasAuthoredMetadata("metersPerUnit")
    facts["up_axis_authored"] = stage.HasAuthoredMetadata("upAxis")
    metadata: dict[str, Any] = {
        "usd_layer": stage.GetRootLayer().realPath or stage.GetRootLayer().identifier,
        "usd_skeleton": binding.path,
        "usd_animation": stage_path_of(anim.GetPrim(), binding.skeleton.GetPrim()),
        "usd_skel_root": str(binding.root.GetPrim().GetPath()) if binding.root else None,
        "usd_timing": facts,
        "usd_rest_filled_joints": [joints[j] for j in np.flatnonzero(index < 0)],
    }
    metadata.update(extra_metadata or {})
    world = skeleton_to_world(binding, grid.times)
    if not np.all(np.isfinite(world)):
        bad = np.argwhere(~np.isfinite(world))[0]
        when = f" at time code {grid.times[bad[0]]:g}" if world.ndim == 3 else ""
        raise InputError(f"the world transform of the Skeleton <{binding.path}> (its xformOps and its "
                         f"ancestors') is not finite{when}; expected finite transforms")
    constant = world.ndim == 2
    metadata["usd_placement"] = ("identity" if constant and np.array_equal(world, np.eye(4))
                                 else "placement" if constant else "baked into the root joints")
    clip = Clip(skeleton=skeleton, translations=translations, rotations=rotations, scales=scales,
                fps=grid.fps, meters_per_unit=mpu, up_axis=up, source=source, metadata=metadata,
                placement=world if constant else None, start_time_code=start_time_code(grid),
                time_codes_per_second=grid.facts["time_codes_per_second"])
    if not constant:
        clip, error = bake_placement(clip, world)
        warn(f"the Skeleton <{binding.path}>'s world transform is animated; it is baked into the "
             "root joints" + (f" (its shear or non-uniform scale is approximated, joints off by up to "
                              f"{error:.3g} units)" if error > 0 else ""))
    return clip


def _timing_warnings(clip: Clip, warn: Callable[[str], None]) -> None:
    facts = clip.metadata["usd_timing"]
    if facts.get("rates_disagree"):
        fallback = "" if facts.get("frames_per_second_authored") else ", unauthored: USD's fallback"
        codes = clip.time_codes()
        warn(f"the motion is timed at {facts['time_codes_per_second']:g} time codes per second "
             f"(timeCodesPerSecond) but the stage asks viewers for {facts['frames_per_second']:g} "
             f"frames per second (framesPerSecond{fallback}), so a viewer plays it at "
             f"{facts['frames_per_second'] / facts['time_codes_per_second']:.3g}x speed; usdemo keeps "
             f"the motion's own timing: {clip.n_frames} frames at {clip.fps:g} fps ({clip.duration:.3g} s), "
             f"time codes {codes[0]:g} .. {codes[-1]:g} as in the file")
    if facts.get("grid") == "regular" and facts.get("keys_between_frames"):
        warn(f"{facts['keys_between_frames']} key(s) fall between stage frames; the clip samples "
             f"what USD interpolates at each of its {clip.n_frames} frames")


class _HashInBackground:
    """SHA-256 of a file computed in a thread while the stage is read."""

    def __init__(self, path: Path):
        self._value: str | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(path,), daemon=True)
        self._thread.start()

    def _run(self, path: Path) -> None:
        try:
            self._value = sha256_file(path)
        except BaseException as exc:  # re-raised in the reading thread
            self._error = exc

    def result(self) -> str:
        self._thread.join()
        if self._error is not None:
            raise self._error
        assert self._value is not None
        return self._value


def read_usdskel(path: str | os.PathLike, options: Mapping[str, Any] | None = None) -> Clip:
    """Read the joint animation of a USD file as a Clip (see the module docstring).

    options: ``skeleton`` (prim path of the Skeleton, or of a SkelRoot holding one, when the
    stage has several), ``warn`` (callable(str) for recoverable problems; default: a
    :class:`~usdemo.errors.UsdemoWarning`).
    """
    options = dict(options or {})
    warn = warner(options)
    p = Path(path)
    digest = _HashInBackground(p) if p.is_file() else None  # hashlib releases the GIL
    stage = open_stage_for_reading(p, warn)
    try:
        # UsdSkel reports problems (e.g. a bindTransforms of the wrong size) on the C stderr
        with captured_stderr() as noise:
            bindings = find_skeletons(stage)
            binding = choose_skeleton(bindings, options.get("skeleton"))
            sha = digest.result() if digest is not None else sha256_file(p)
            source = ClipSource(path=os.fspath(path), format=FORMAT, sha256=sha, producer=_producer(stage))
            clip = clip_from_binding(stage, binding, source=source, warn=warn,
                                     extra_metadata={"usd_skeletons": [b.path for b in bindings]})
    except UsdemoError as exc:
        if exc.path is None:
            exc.path = os.fspath(p)
        raise
    warn_diagnostics(p, noise, warn)
    _timing_warnings(clip, warn)
    return clip
