"""Override layers: a small layer that sublayers an asset and authors only new joint animation.

:func:`write_over_layer` writes::

    #usda 1.0 (subLayers = [@<asset, relative to the layer>@], defaultPrim, upAxis and
               metersPerUnit as the asset's, timeCodesPerSecond and framesPerSecond as the
               asset's, startTimeCode/endTimeCode of the new motion, customLayerData usdemo)
    over "<the asset's prims down to its SkelAnimation>"
        over "<SkelAnimation>"   translations / rotations / scales: one sample per frame

Opening the layer shows the asset with the new motion. The layer holds no mesh, material or
skeleton topology; the asset is only read. Authoring a sample at every frame replaces all of
the asset's samples of those attributes (USD takes an attribute's time samples from the
strongest layer that has any).

When the asset's Skeleton plays no SkelAnimation, the layer defines one,
``def SkelAnimation "Animation"`` under the Skeleton (``Animation_2`` ... if taken), and binds
it with an ``over`` on the Skeleton: ``prepend apiSchemas = ["SkelBindingAPI"]`` and
``rel skel:animationSource``.

Joint mapping: each asset joint takes the clip joint with the same USD joint path, else the
same name (the asset's names are what the reader gives: short names or the original names a
usdemo writer kept). Asset joints the clip does not have keep what the asset plays there (its
animation sampled at the new frame times, or the rest pose); clip joints the asset lacks are
reported through ``warn`` and ignored. The animation's ``joints`` are kept; joints the clip
animates that the asset's SkelAnimation does not list are appended to them, and then the
layer also authors each attribute's default at the new length (the first frame's values), so
the asset's defaults for its shorter list do not show through at the default time.

A SkelAnimation several skeletons play (one bound on a common ancestor) changes for all of
them: the override is on the animation prim. Skeletons inside instances cannot be overridden
(USD ignores opinions on instance proxies): that is an OutputError saying so.

Placement: a clip whose reader baked an animated Skeleton transform into its root joints
(``metadata["usd_placement"]``) has it taken back out, frame by frame, with the asset's own
transform at the layer's time codes, since the asset applies it above the animation. A clip
with a constant ``placement`` is authored in skeleton space as it is (the asset keeps its own
transform).

Units and axes: translations are scaled from the clip's metersPerUnit to the asset's; when the
up axes differ, the clip's root joints are rotated by +-90 degrees about X (Y-up <-> Z-up).
Non-root translations are the clip's own (the clip is expected to be of the asset's skeleton).

Timing: frame ``f`` goes to time code ``start + f * tcps / clip.fps`` with the asset's
timeCodesPerSecond (so the asset's other animation keeps its meaning); ``start`` is the first
authored sample time of the asset's animation, else the asset's startTimeCode, else 0.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Sdf, Usd, UsdSkel, Vt

from .. import rotations as rot
from ..atomic import sha256_file
from ..clip import Clip
from ..clip_ops import roots_turned
from ..errors import InputError, OutputError, UsdemoError
from ..placement import bake_placement
from .formats import LAYER_EXTENSIONS as EXTENSIONS
from .formats import READ_EXTENSIONS as ASSET_EXTENSIONS
from .bindings import SkelBinding, choose_skeleton, describe, find_skeletons, rest_pose
from .opening import captured_stderr, open_stage_for_reading, warn_diagnostics
from .ranges import narrowed
from .reader import authored_times, joint_names, sample_animation, skeleton_to_world, stage_units, warner
from .stage_util import export_layer, to_usd_dict
from .timing import check_rates

ANIMATION_NAME = "Animation"


# -- which skeleton, which joints ---------------------------------------------------------

def match_joints(clip: Clip, asset_paths: Sequence[str], asset_names: Sequence[str]) -> np.ndarray:
    """(J_asset,) index of the clip joint driving each asset joint, -1 where none does.

    A clip joint matches by USD joint path first, then by name.
    """
    by_path = {p: i for i, p in enumerate(clip.skeleton.joint_paths or ())}
    by_name = {n: i for i, n in enumerate(clip.joints)}
    out = np.full(len(asset_paths), -1, dtype=np.int64)
    used: set[int] = set()
    for j, (p, n) in enumerate(zip(asset_paths, asset_names)):
        i = by_path.get(p, by_name.get(n, -1))
        if i >= 0 and i not in used:
            out[j] = i
            used.add(i)
    return out


def target_skeleton(bindings: Sequence[SkelBinding], clip: Clip, options: Mapping[str, Any],
                    warn: Callable[[str], None]) -> SkelBinding:
    """The asset Skeleton to drive: option ``skeleton``, else the clip's ``usd_skeleton`` when
    the asset has it, else the only Skeleton, else the one most of the clip's joints match."""
    usable = [b for b in bindings if b.query is not None]
    wanted = options.get("skeleton")
    if not wanted:
        own = clip.metadata.get("usd_skeleton")
        if own and any(b.path == own for b in usable):
            wanted = own
    if wanted or len(usable) <= 1:
        return choose_skeleton(bindings, wanted, require_animation=False)
    scores = []
    for b in usable:
        paths = b.joint_paths()
        scores.append(int(np.count_nonzero(match_joints(clip, paths, joint_names(b, paths)) >= 0)))
    best = max(scores)
    winners = [b for b, s in zip(usable, scores) if s == best]
    if best == 0 or len(winners) > 1:
        raise OutputError(f"the asset has {len(usable)} skeletons and the clip's joints do not single "
                          f"one out; choose one with --skeleton PRIM_PATH: {describe(usable)}")
    warn(f"override layer: driving Skeleton <{winners[0].path}> ({best} of the clip's "
         f"{clip.n_joints} joints match)")
    return winners[0]


# -- values -------------------------------------------------------------------------------

def clip_in_asset_space(clip: Clip, meters_per_unit: float, up_axis: str
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The clip's (translations, rotations, scales), (F, J, 3/4/3), in the asset's unit and
    up axis (roots rotated when the axes differ)."""
    t, q, _ = roots_turned(clip, up_axis, clip.translations * (clip.meters_per_unit / meters_per_unit))
    return t, q, clip.scales_or_ones()


def _start_time(stage: Usd.Stage, binding: SkelBinding) -> float:
    if binding.animation is not None:
        times = [t for t in authored_times(binding.animation) if len(t)]
        if times:
            return float(min(t[0] for t in times))
    if stage.HasAuthoredTimeCodeRange():
        return float(stage.GetStartTimeCode())
    return 0.0


def _current_values(binding: SkelBinding, anim_paths: list[str], times: np.ndarray,
                    rest: tuple[np.ndarray, np.ndarray, np.ndarray], skel_index: dict[str, int]
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What the asset plays now for the animation's joints ``anim_paths`` at ``times``:
    (F, A, 3), (F, A, 4), (F, A, 3). The rest pose where the asset's animation is unreadable."""
    f, a = len(times), len(anim_paths)
    if binding.animated and a:
        t, q, s, _ = sample_animation(binding.animation, times)
        return t.astype(np.float64), q, s.astype(np.float64)  # copies: the caller writes into them
    rest_t, rest_q, rest_s = rest
    idx = np.array([skel_index.get(p, -1) for p in anim_paths], dtype=np.int64)
    # animation joints that are not skeleton joints keep identity values (they do nothing here)
    base_t = np.where(idx[:, None] >= 0, rest_t[np.maximum(idx, 0)], 0.0) if a else np.zeros((0, 3))
    base_q = np.where(idx[:, None] >= 0, rest_q[np.maximum(idx, 0)], rot.IDENTITY) if a else np.zeros((0, 4))
    base_s = np.where(idx[:, None] >= 0, rest_s[np.maximum(idx, 0)], 1.0) if a else np.zeros((0, 3))
    return (np.broadcast_to(base_t, (f, a, 3)).copy(), np.broadcast_to(base_q, (f, a, 4)).copy(),
            np.broadcast_to(base_s, (f, a, 3)).copy())


# -- authoring ----------------------------------------------------------------------------

def _relative_asset_path(asset: Path, layer_path: Path) -> str:
    try:
        rel = os.path.relpath(asset.resolve(), layer_path.resolve().parent)
    except ValueError:  # another drive (Windows): no relative path exists
        rel = os.fspath(asset.resolve())
    return rel.replace(os.sep, "/")


def _asset_sha256(asset: Path, provenance: Mapping[str, Any]) -> str:
    """The asset's SHA-256: the one recorded for it among the provenance ``sources`` (the
    reader hashed it when the asset is also the input), else hashed now."""
    for src in provenance.get("sources") or ():
        if (isinstance(src, Mapping) and src.get("sha256") and src.get("path")
                and os.path.abspath(src["path"]) == os.path.abspath(asset)):
            return str(src["sha256"])
    return sha256_file(asset)


def _free_child_name(stage: Usd.Stage, parent: Sdf.Path, base: str) -> str:
    name, k = base, 2
    while stage.GetPrimAtPath(parent.AppendChild(name)):
        name, k = f"{base}_{k}", k + 1
    return name


def _author(layer: Sdf.Layer, prim: Sdf.PrimSpec, times: np.ndarray, t: np.ndarray,
            q: np.ndarray, s: np.ndarray, joints: list[str] | None) -> None:
    """Author translations (F, J, 3), rotations (F, J, 4, w-first) and scales (F, J, 3) on
    ``prim`` as one time sample per frame at ``times`` (F,), J in the order of ``joints``.

    ``joints`` is None when the animation keeps its joint list; otherwise ``joints`` is
    authored, and so is a default of each attribute at J values (the first frame): the
    asset's defaults were sized for its own joint list and would otherwise stay under the
    new one (an invalid animation at the default time).
    """
    vt = Sdf.ValueTypeNames
    if joints is not None:
        ja = Sdf.AttributeSpec(prim, "joints", vt.TokenArray, Sdf.VariabilityUniform)
        ja.default = Vt.TokenArray(joints)
    specs = [("translations", vt.Float3Array, narrowed(t, np.float32, "the translation", joints), Vt.Vec3fArray),
             ("rotations", vt.QuatfArray, narrowed(q, np.float32, "the rotation", joints), Vt.QuatfArray),
             ("scales", vt.Half3Array, narrowed(s, np.float16, "the scale", joints), Vt.Vec3hArray)]
    for name, type_name, data, make in specs:
        attr = Sdf.AttributeSpec(prim, name, type_name)
        data = np.ascontiguousarray(data)
        if joints is not None:
            attr.default = make.FromNumpy(data[0])
        for f, time in enumerate(times):
            layer.SetTimeSample(attr.path, float(time), make.FromNumpy(data[f]))


def write_over_layer(clip: Clip, path: str | os.PathLike, options: Mapping[str, Any]) -> None:
    """Write an override layer at ``path`` that plays ``clip`` on the asset ``options["over"]``.

    options: ``over`` (the asset path, required), ``skeleton`` (the asset's Skeleton prim path
    when it has several), ``provenance`` (dict for customLayerData ``usdemo``), ``warn``.
    ``path`` is normally the temporary file of :func:`usdemo.atomic.atomic_output`, in the
    directory of the final output (the sublayer path is relative to that directory).
    """
    options = dict(options or {})
    warn = warner(options)
    out = Path(path)
    if out.suffix.lower() not in EXTENSIONS:
        raise OutputError(f"an override layer is a {', '.join(EXTENSIONS)} file, not "
                          f"{out.suffix or 'no extension'!r}", path=out)
    if not options.get("over"):
        raise OutputError("write_over_layer needs the asset path in option 'over'", path=out)
    asset = Path(options["over"])
    if asset.suffix.lower() not in ASSET_EXTENSIONS:
        raise OutputError(f"--over overrides a USD asset ({', '.join(ASSET_EXTENSIONS)}); {asset} is not one",
                          path=out)
    try:
        stage = open_stage_for_reading(asset, warn)
        with captured_stderr() as noise:  # UsdSkel's C++ diagnostics come back through warn
            binding = target_skeleton(find_skeletons(stage), clip, options, warn)
    except UsdemoError as exc:
        if exc.path is None:
            exc.path = os.fspath(asset)
        raise
    warn_diagnostics(asset, noise, warn)
    skel_prim = binding.skeleton.GetPrim()
    anim_prim = binding.animation.GetPrim() if binding.animation is not None else None
    for prim in (skel_prim, anim_prim):
        if prim is not None and (prim.IsInstanceProxy() or prim.IsInstance()):
            raise OutputError(f"<{prim.GetPath()}> is inside an instance of the asset; an override "
                              "layer cannot author animation there (make the prim that holds it "
                              "non-instanceable)", path=asset)

    paths = list(binding.joint_paths())
    asset_names = joint_names(binding, tuple(paths))
    match = match_joints(clip, paths, asset_names)
    if not np.any(match >= 0):
        raise OutputError(f"the clip shares no joint with the asset's Skeleton <{binding.path}> (clip: "
                          f"{', '.join(clip.joints[:5])}...; asset: {', '.join(asset_names[:5])}...)",
                          path=asset)
    unused = sorted(set(range(clip.n_joints)) - set(int(i) for i in match[match >= 0]))
    if unused:
        warn(f"override layer: {len(unused)} clip joint(s) are not in the asset's Skeleton "
             f"<{binding.path}> and are ignored: {', '.join(clip.joints[i] for i in unused[:5])}"
             f"{', ...' if len(unused) > 5 else ''}")

    mpu, up = stage_units(stage)
    try:
        tcps, asset_fps = check_rates(stage.GetTimeCodesPerSecond(), stage.GetFramesPerSecond())
    except InputError as exc:
        exc.path = os.fspath(asset)
        raise
    start = _start_time(stage, binding)
    times = start + np.arange(clip.n_frames, dtype=np.float64) * (tcps / clip.fps)
    if clip.metadata.get("usd_placement") == "baked into the root joints":
        # the reader baked an animated Skeleton transform into the roots; the asset applies it
        # again above the animation, so take it back out at each time the layer authors
        clip, _ = bake_placement(clip, np.linalg.inv(skeleton_to_world(binding, times)))
    ct, cq, cs = clip_in_asset_space(clip, mpu, up)
    rest_t, rest_q, rest_s, _ = rest_pose(binding)
    skel_index = {p: j for j, p in enumerate(paths)}

    anim_paths = ([str(j) for j in (anim_prim.GetAttribute("joints").Get() or ())]
                  if anim_prim is not None else [])
    has_rest = len(binding.skeleton.GetRestTransformsAttr().Get() or ()) == len(paths)
    listed = set(anim_paths)
    # joints to append: the ones the clip drives, or every one when UsdSkel cannot fill the rest
    extra = [p for j, p in enumerate(paths) if p not in listed and (match[j] >= 0 or not has_rest
                                                                   or not anim_paths)]
    out_paths = anim_paths + extra
    t, q, s = _current_values(binding, anim_paths, times, (rest_t, rest_q, rest_s), skel_index)
    if extra:
        ex = np.array([skel_index[p] for p in extra])
        f = len(times)
        t = np.concatenate([t, np.broadcast_to(rest_t[ex], (f, len(ex), 3))], axis=1)
        q = np.concatenate([q, np.broadcast_to(rest_q[ex], (f, len(ex), 4))], axis=1)
        s = np.concatenate([s, np.broadcast_to(rest_s[ex], (f, len(ex), 3))], axis=1)
    slot = np.array([match[skel_index[p]] if p in skel_index else -1 for p in out_paths])
    driven = slot >= 0
    t[:, driven] = ct[:, slot[driven]]
    q[:, driven] = cq[:, slot[driven]]
    s[:, driven] = cs[:, slot[driven]]
    q = rot.make_continuous(q, axis=0)

    asset_root = stage.GetRootLayer()
    layer = Sdf.Layer.CreateAnonymous("usdemo_over" + out.suffix.lower())
    rel = _relative_asset_path(asset, out)
    provenance = dict(options.get("provenance") or {})
    provenance["over"] = {"asset": rel, "asset_sha256": _asset_sha256(asset, provenance),
                          "skeleton": binding.path}
    new_anim_path = None
    needs_binding_api = not skel_prim.HasAPI(UsdSkel.BindingAPI)
    if anim_prim is None:
        parent = skel_prim.GetPath()
        new_anim_path = parent.AppendChild(_free_child_name(stage, parent, ANIMATION_NAME))
    with Sdf.ChangeBlock():
        layer.subLayerPaths.append(rel)
        if asset_root.HasDefaultPrim():
            layer.defaultPrim = asset_root.defaultPrim
        for key in ("upAxis", "metersPerUnit"):
            if asset_root.pseudoRoot.HasInfo(key):
                layer.pseudoRoot.SetInfo(key, asset_root.pseudoRoot.GetInfo(key))
        layer.timeCodesPerSecond = tcps
        layer.framesPerSecond = asset_fps
        layer.startTimeCode = float(times[0])
        layer.endTimeCode = float(times[-1])
        layer.customLayerData = {"usdemo": to_usd_dict(provenance)}
        if anim_prim is not None:
            spec = Sdf.CreatePrimInLayer(layer, anim_prim.GetPath())
            spec.specifier = Sdf.SpecifierOver
            _author(layer, spec, times, t, q, s, out_paths if extra else None)
        else:
            skel_spec = Sdf.CreatePrimInLayer(layer, skel_prim.GetPath())
            skel_spec.specifier = Sdf.SpecifierOver
            if needs_binding_api:
                skel_spec.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=["SkelBindingAPI"]))
            rel_spec = Sdf.RelationshipSpec(skel_spec, "skel:animationSource", custom=False)
            rel_spec.targetPathList.explicitItems = [new_anim_path]
            anim_spec = Sdf.PrimSpec(skel_spec, new_anim_path.name, Sdf.SpecifierDef, "SkelAnimation")
            _author(layer, anim_spec, times, t, q, s, out_paths)
    export_layer(layer, out, "the override layer")
