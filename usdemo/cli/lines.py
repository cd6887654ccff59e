"""The line a command prints for each clip it writes: what is in the file and what was done.

``wrote OUT: F frames x J joints at FPS fps, time codes A .. B[, placement ...][, retimed N -> F
frames | not retimed][ (details)]``. Every part says what the file holds or what happened to it,
never what an estimator's name or a component's ratio suggests might have happened.
"""
from __future__ import annotations

import os

from ..clip import Clip


def placement_note(clip: Clip, writer: str | None, over: bool = False) -> str:
    """Where the skeleton's world transform went (empty when it has none, or with --over, where
    the asset keeps its own)."""
    if clip.placement is None or over:
        return ""
    if writer == "usdskel":
        return ", placement on the SkelRoot"
    if writer == "bvh":
        return ", placement baked into the root joints"
    return ""


def timing_note(target: Clip, result: Clip) -> str:
    """``retimed N -> F frames`` or ``not retimed``: what the estimator did to the target's length."""
    if result.n_frames == target.n_frames and result.fps == target.fps:
        return ", not retimed"
    return f", retimed {target.n_frames} -> {result.n_frames} frames"


def wrote_clip(out: str | os.PathLike, clip: Clip, *, writer: str | None = None, over: bool = False,
               target: Clip | None = None, details: str = "") -> str:
    """The one line for an output clip (see the module docstring)."""
    codes = clip.time_codes()
    line = (f"wrote {out}: {clip.n_frames} frames x {clip.n_joints} joints at {clip.fps:g} fps, "
            f"time codes {codes[0]:g} .. {codes[-1]:g}")
    if writer == "bvh":
        line = f"wrote {out}: {clip.n_frames} frames x {clip.n_joints} joints at {clip.fps:g} fps"
    line += placement_note(clip, writer, over)
    if target is not None:
        line += timing_note(target, clip)
    return line + (f" ({details})" if details else "")
