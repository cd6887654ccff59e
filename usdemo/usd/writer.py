"""The UsdSkel writer: a Clip as a SkelRoot / Skeleton / SkelAnimation layer.

Layer written (``.usda`` text; ``.usdc`` and ``.usd`` crate)::

    #usda 1.0 (defaultPrim, upAxis, metersPerUnit, timeCodesPerSecond = framesPerSecond =
               the clip's timeline rate, startTimeCode/endTimeCode = the first/last frame's
               time code, customLayerData {usdemo = provenance})
    def SkelRoot "<Name>"
        matrix4d xformOp:transform             the clip's placement, when it has one
        def Skeleton "Skeleton" (apiSchemas = ["SkelBindingAPI"])
            uniform token[] joints            joint paths "Hips/Spine/..."
            uniform matrix4d[] bindTransforms  world rest (or the skeleton's bind) matrices
            uniform matrix4d[] restTransforms  LOCAL rest matrices (not inverse(bind))
            rel skel:animationSource = <Animation>
            def SkelAnimation "Animation"
                uniform token[] joints
                float3[] translations, quatf[] rotations, half3[] scales

Frame ``f`` is at the clip's time code ``start_time_code + f * timeline_rate / fps``
(:meth:`usdemo.clip.Clip.time_codes`): a clip read from USD keeps its source's time codes, one
read from BVH starts at 0 unless the command's ``--start-frame`` says otherwise. The clip's
placement (its skeleton-to-world matrix) is the SkelRoot's transform, so the joints are where
the source stage showed them. An animated attribute gets one time sample per frame; one that
is the same at every frame (after conversion to its USD precision) gets a default value
instead, except that a clip of several frames that holds one pose keeps its rotation samples
(defaults alone would read back as a single frame). Values are in the clip's unit (metersPerUnit says which) and up axis.

Everything is authored with Sdf inside one ``Sdf.ChangeBlock`` (no Usd call inside it), from
numpy arrays converted in bulk; the only Python loop is over frames, one bulk array per
attribute and frame. The output is deterministic: the same clip and options give a
byte-identical ``.usda`` (provenance holds no timestamp).

Options: ``provenance`` (dict, recorded as customLayerData ``usdemo``), ``root_name`` (the
SkelRoot's name; default the source file's stem, sanitised), ``over`` (an asset path: delegate
to :func:`usdemo.usd.overlay.write_over_layer`).
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Gf, Sdf, Vt

from .formats import LAYER_EXTENSIONS as EXTENSIONS
from .formats import TEXT_EXTENSIONS
from ..clip import Clip
from ..errors import OutputError
from . import names as nm
from .ranges import narrowed
from .stage_util import export_layer, matrix_array, to_usd_dict, trs_matrices

SKELETON_NAME = "Skeleton"
ANIMATION_NAME = "Animation"
DEFAULT_ROOT_NAME = "Character"


def root_name_for(clip: Clip, options: Mapping[str, Any]) -> str:
    """The SkelRoot's prim name: option ``root_name``, else the source's stem, sanitised."""
    name = options.get("root_name")
    if not name and clip.source.path:
        name = Path(clip.source.path).name.split(".")[0]
    return nm.sanitize(str(name or DEFAULT_ROOT_NAME))


def rest_matrices(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """(bind (J,4,4) world, rest (J,4,4) local) USD row-vector matrices of the skeleton."""
    sk = clip.skeleton
    rest = trs_matrices(sk.rest_translations, sk.rest_rotations)
    if sk.bind_transforms is not None:
        bind = np.array(sk.bind_transforms, dtype=np.float64)
    else:
        pos, q = sk.rest_world()
        bind = trs_matrices(pos, q)
    return bind, rest


def _constant(a: np.ndarray) -> bool:
    return bool(np.all(a == a[:1]))


def _attr(prim: Sdf.PrimSpec, name: str, type_name: Any, *, uniform: bool = False) -> Sdf.AttributeSpec:
    variability = Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying
    return Sdf.AttributeSpec(prim, name, type_name, variability)


def _author_samples(layer: Sdf.Layer, attr: Sdf.AttributeSpec, data: np.ndarray, make: Any,
                    times: np.ndarray, *, samples: bool | None = None) -> None:
    """Default value if ``data`` (F, J, k) is constant over frames, else one sample per frame
    (``samples`` True/False forces either)."""
    if samples is False or (samples is None and _constant(data)):
        attr.default = make(np.ascontiguousarray(data[0]))
        return
    path = attr.path
    for f in range(data.shape[0]):
        layer.SetTimeSample(path, float(times[f]), make(data[f]))


def build_layer(clip: Clip, layer: Sdf.Layer, options: Mapping[str, Any]) -> None:
    """Author ``clip`` into the empty ``layer`` (see the module docstring for the layout)."""
    sk = clip.skeleton
    paths = nm.joint_paths_for(sk.joints, sk.parents, sk.joint_paths)
    tokens = Vt.TokenArray(paths)
    bind, rest = rest_matrices(clip)
    src = clip.source.path or None
    translations = narrowed(clip.translations, np.float32, "the translation", sk.joints, src)
    rotations = narrowed(clip.rotations, np.float32, "the rotation", sk.joints, src)
    scales = narrowed(clip.scales_or_ones(), np.float16, "the scale", sk.joints, src)
    for name, m in (("bindTransforms", bind), ("restTransforms", rest)):
        if not np.all(np.isfinite(m)):
            raise OutputError(f"{src + ': ' if src else ''}the skeleton's {name} are not finite (offsets "
                              "too large to compose); nothing written")
    root = root_name_for(clip, options)
    provenance = options.get("provenance")
    n = clip.n_frames
    times = clip.time_codes()

    with Sdf.ChangeBlock():
        layer.defaultPrim = root
        pseudo = layer.pseudoRoot
        pseudo.SetInfo("upAxis", clip.up_axis)
        pseudo.SetInfo("metersPerUnit", float(clip.meters_per_unit))
        # framesPerSecond = timeCodesPerSecond: viewers play the layer in real time
        layer.timeCodesPerSecond = clip.timeline_rate
        layer.framesPerSecond = clip.timeline_rate
        layer.startTimeCode = float(times[0])
        layer.endTimeCode = float(times[-1])
        if provenance:
            layer.customLayerData = {"usdemo": to_usd_dict(provenance)}

        root_spec = Sdf.PrimSpec(layer.pseudoRoot, root, Sdf.SpecifierDef, "SkelRoot")
        if clip.placement is not None:
            _attr(root_spec, "xformOp:transform", Sdf.ValueTypeNames.Matrix4d).default = Gf.Matrix4d(
                *np.asarray(clip.placement, dtype=np.float64).ravel().tolist())
            _attr(root_spec, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, uniform=True).default = \
                Vt.TokenArray(["xformOp:transform"])
        skel = Sdf.PrimSpec(root_spec, SKELETON_NAME, Sdf.SpecifierDef, "Skeleton")
        skel.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=["SkelBindingAPI"]))
        if nm.needs_original_names(sk.joints, paths):
            skel.customData = {nm.CUSTOM_DATA_KEY: {nm.ORIGINAL_NAMES_KEY: Vt.StringArray(list(sk.joints))}}
        _attr(skel, "joints", Sdf.ValueTypeNames.TokenArray, uniform=True).default = tokens
        _attr(skel, "bindTransforms", Sdf.ValueTypeNames.Matrix4dArray, uniform=True).default = matrix_array(bind)
        _attr(skel, "restTransforms", Sdf.ValueTypeNames.Matrix4dArray, uniform=True).default = matrix_array(rest)

        anim = Sdf.PrimSpec(skel, ANIMATION_NAME, Sdf.SpecifierDef, "SkelAnimation")
        rel = Sdf.RelationshipSpec(skel, "skel:animationSource", False)
        rel.targetPathList.explicitItems = [anim.path]

        _attr(anim, "joints", Sdf.ValueTypeNames.TokenArray, uniform=True).default = tokens
        _author_samples(layer, _attr(anim, "translations", Sdf.ValueTypeNames.Float3Array),
                        translations, Vt.Vec3fArray.FromNumpy, times)
        # a held pose of several frames keeps its rotation samples: defaults alone would read
        # back as one frame
        held = n > 1 and _constant(translations) and _constant(rotations) and _constant(scales)
        _author_samples(layer, _attr(anim, "rotations", Sdf.ValueTypeNames.QuatfArray),
                        rotations, Vt.QuatfArray.FromNumpy, times, samples=True if held else None)
        _author_samples(layer, _attr(anim, "scales", Sdf.ValueTypeNames.Half3Array),
                        scales, Vt.Vec3hArray.FromNumpy, times)


def write_usdskel(clip: Clip, path: str | os.PathLike, options: Mapping[str, Any] | None = None) -> None:
    """Write ``clip`` to ``path`` (.usda, .usdc or .usd) as a UsdSkel layer.

    ``path`` is normally the temporary file :func:`usdemo.atomic.atomic_output` gives; it is
    overwritten. With option ``over`` the layer is an override layer over that asset instead
    (written by :mod:`usdemo.usd.overlay`).
    """
    options = dict(options or {})
    path = Path(path)
    if options.get("over"):
        try:
            from .overlay import write_over_layer
        except ImportError as exc:
            raise OutputError(f"override layers (--over) are not available: {exc}", path=path) from exc
        write_over_layer(clip, path, options)
        return
    ext = path.suffix.lower()
    if ext not in EXTENSIONS:
        raise OutputError(f"the usdskel writer writes {', '.join(EXTENSIONS)} files, not {ext or 'no extension'!r}",
                          path=path)
    layer = Sdf.Layer.CreateAnonymous("usdemo" + (".usda" if ext in TEXT_EXTENSIONS else ".usdc"))
    build_layer(clip, layer, options)
    export_layer(layer, path)
