"""``write_bvh(clip, path, options)``: a Clip as a BioVision Hierarchy file.

Decisions (BVH has no field for them, so they are fixed here and documented in README.md):

- Units: BVH has none. Lengths are written in centimetres (the de facto BVH unit and what
  usdemo's BVH reader assumes by default), converted from the clip's ``meters_per_unit``; the
  ``units`` option ("cm", "m", "mm", "inch") picks another. Reading the file back with the
  same ``--units`` gives the clip's lengths back (in that unit).
- Placement: BVH has no transform above its roots. A clip's placement (a USD Skeleton's
  world transform, e.g. the ``Z_UP`` turn of a glTF conversion) is baked into the root
  joints (:func:`usdemo.placement.bake_placement`), so the joints are where the source stage
  showed them; a placement with shear or non-uniform scale is approximated, with a warning.
- Time codes: BVH has none; frame 0 of the file is the clip's first frame (its
  ``start_time_code`` is not written).
- Up axis: BVH is Y-up by convention (and usdemo's reader always reports Y). A Z-up clip is
  turned Y-up by rotating each root -90 degrees about X (its rotation and translation), so
  that a viewer shows it standing; the motion is the same in world terms.
- Numbers: ``precision`` significant digits (default 10, ``%.10g``): a round trip changes a
  rotation by < 1e-9 rad and a length by < 1e-9 relative. Euler angles are unwrapped over
  frames (no 180 -> -180 jumps), so curve editors show continuous channels.
- Joint order: BVH lists joints depth first; a clip in another ancestral order comes back
  from the file in depth-first order. Several roots are written as several ROOT blocks.
- Scale: BVH has no scale channels; a clip with non-unit scales has them baked into the joint
  translations (:func:`usdemo.placement.bake_scales`: every joint stays where UsdSkel puts it,
  position channels are added where that animates a translation) and a warning says so.
- Frame Time: ``1 / fps`` with every digit (``repr``), so fps survives the round trip.

The MOTION block is formatted in bulk: one ``%`` operation per block of rows (no Python loop
over frames or joints), about as fast as ``np.savetxt`` without its per-row loop.
"""
from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from usdemo import rotations as rot
from usdemo.bvh import UNITS  # metres per BVH length unit: the reader's ``units`` table
from usdemo.clip import Clip
from usdemo.errors import UsdemoError, UsdemoWarning
from usdemo.placement import bake_placement, bake_scales

from .layout import JointLayout, _kind, complete_rotation, depth_first, plan

DEFAULT_PRECISION = 10
# values per block formatted at once: bounds the temporary list of Python floats
_BLOCK_VALUES = 1 << 18
# rotation from Z-up to Y-up: -90 degrees about X (+Z -> +Y, +Y -> -Z)
_Z_TO_Y = np.array([-np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)])


def _options(options: Mapping[str, Any]) -> tuple[float, int]:
    units = options.get("units") or "cm"
    if units not in UNITS:
        raise UsdemoError(f"unknown BVH units {units!r} for the bvh writer; expected one of "
                          f"{', '.join(UNITS)}")
    precision = options.get("precision", DEFAULT_PRECISION)
    if isinstance(precision, bool) or not isinstance(precision, (int, np.integer)) or not 4 <= precision <= 17:
        raise UsdemoError(f"bvh writer precision must be an integer from 4 to 17, got {precision!r}")
    return UNITS[units], int(precision)


def _warn(options: Mapping[str, Any], message: str) -> None:
    sink = options.get("warn")
    if callable(sink):
        sink(message)
    else:
        warnings.warn(message, UsdemoWarning, stacklevel=3)


def _y_up(clip: Clip, translations: np.ndarray, rotations: np.ndarray) -> None:
    """Turn a Z-up clip Y-up in place: each root's rotation and translation rotated -90 about X."""
    roots = np.flatnonzero(np.asarray(clip.skeleton.parents) < 0)
    rotations[:, roots] = rot.compose(_Z_TO_Y, rotations[:, roots])
    translations[:, roots] = rot.rotate(_Z_TO_Y, translations[:, roots])


def _euler(order: str, q: np.ndarray) -> np.ndarray:
    """(F, 3) intrinsic Euler angles in degrees, unwrapped over frames."""
    with warnings.catch_warnings():
        # at gimbal lock scipy sets the third angle to 0 and says so; the rotation is still exact
        warnings.filterwarnings("ignore", message="Gimbal lock detected", category=UserWarning)
        e = rot.to_euler(order, q)
    return np.unwrap(e, period=360.0, axis=0)


def _columns(layout: JointLayout, t: np.ndarray, euler: np.ndarray | None) -> list[np.ndarray]:
    cols = []
    for c in layout.channels:
        kind, axis = _kind(c)
        if kind == "position":
            cols.append(t[:, axis])
        else:
            cols.append(euler[:, layout.rotation_order.index("XYZ"[axis])])
    return cols


def _hierarchy(layouts: list[JointLayout], order: list[int], fmt: str) -> list[str]:
    lines = ["HIERARCHY"]
    depth: dict[int, int] = {}
    open_stack: list[int] = []

    def close_to(level: int) -> None:
        while len(open_stack) > level:
            open_stack.pop()
            lines.append("\t" * len(open_stack) + "}")

    for j in order:
        lay = layouts[j]
        level = 0 if lay.parent < 0 else depth[lay.parent] + 1
        close_to(level)
        ind = "\t" * level
        off = " ".join(fmt % v for v in lay.offset)
        if lay.end_site:
            lines += [f"{ind}End Site", f"{ind}{{", f"{ind}\tOFFSET {off}", f"{ind}}}"]
            continue
        depth[j] = level
        lines += [f"{ind}{'ROOT' if lay.parent < 0 else 'JOINT'} {lay.name}", f"{ind}{{",
                  f"{ind}\tOFFSET {off}", f"{ind}\tCHANNELS {len(lay.channels)} {' '.join(lay.channels)}".rstrip()]
        open_stack.append(j)
    close_to(0)
    return lines


def motion_text(data: np.ndarray, fmt: str) -> str:
    """Rows of ``data`` (F, C) as space-separated numbers, one line per frame."""
    f, c = data.shape
    if c == 0:
        return "\n" * f
    row = " ".join([fmt] * c) + "\n"
    step = max(1, _BLOCK_VALUES // c)
    return "".join((row * len(block)) % tuple(block.ravel().tolist())
                   for block in (data[i:i + step] for i in range(0, f, step)))


def write_bvh(clip: Clip, path: Path, options: Mapping[str, Any]) -> None:
    """Write ``clip`` to ``path`` as BVH (see the module docstring for the conventions).

    options: ``units`` ("cm" default), ``precision`` (significant digits, default 10),
    ``warn`` (callable for recoverable problems; else UsdemoWarning). Other keys are ignored.
    """
    unit, precision = _options(options)
    fmt = f"%.{precision}g"
    if clip.placement is not None:
        clip, error = bake_placement(clip)
        if error > 10.0 ** (-precision) * max(1.0, clip.skeleton.height()):
            _warn(options, "the skeleton's placement has shear or non-uniform scale, which BVH "
                           f"cannot hold: joints are off by up to {error:.3g} units")
    if clip.scales is not None and not np.allclose(clip.scales, 1.0, rtol=0, atol=1e-6):
        clip = bake_scales(clip)
        _warn(options, "BVH has no scale channels: the joints' scales are baked into the joint "
                       "translations (every joint keeps its position; the scale itself is not written)")
    scale = clip.meters_per_unit / unit
    t = np.array(clip.translations) * scale
    q = np.array(clip.rotations)
    if clip.up_axis == "Z":
        _y_up(clip, t, q)
    height = clip.skeleton.height() * scale
    layouts = plan(clip, t, scale, tol=10.0 ** (-precision) * max(1.0, height))
    columns: list[np.ndarray] = []
    order = depth_first(layouts)
    for j in order:
        lay = layouts[j]
        if lay.end_site:
            continue
        euler = _euler(lay.rotation_order, q[:, j])
        lay = layouts[j] = complete_rotation(lay, euler, tol_deg=10.0 ** (-precision))
        columns += _columns(lay, t[:, j], euler)
    data = np.stack(columns, axis=1) if columns else np.zeros((clip.n_frames, 0))
    data[data == 0.0] = 0.0  # no "-0" in the file
    header = "\n".join(_hierarchy(layouts, order, fmt))
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(header)
        f.write(f"\nMOTION\nFrames: {clip.n_frames}\nFrame Time: {1.0 / clip.fps!r}\n")
        f.write(motion_text(data, fmt))
