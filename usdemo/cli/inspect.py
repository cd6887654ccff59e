"""``usdemo inspect FILE [--json]``: what a file holds, for a person or (``--json``) a script.

Dispatch: each kind of file has an :class:`Inspector` (a predicate on the path, a function
that summarises the file as a JSON-able dict, and one that renders that dict as text). The
inspectors in :data:`INSPECTORS` are tried in order and the first whose ``matches`` is true
wins; the clip inspector (any file a reader can read) is the fallback. Another module adds
its own in one of two ways:

- at import time: ``usdemo.cli.inspect.register_inspector(Inspector(...))``;
- lazily: an entry ``name -> "module:ATTRIBUTE"`` in :data:`INSPECTOR_PATHS` (the attribute
  is an Inspector), imported only when ``usdemo inspect`` runs. Emotion component files
  (``*.emotion.usda``) are meant to be handled this way.
"""
from __future__ import annotations

import argparse
import importlib
import json
import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import rotations as rot
from ..usd.formats import READ_EXTENSIONS as USD_EXTENSIONS
from ..clip import Clip
from ..paths import check_input_file
from . import common



@dataclass(frozen=True)
class Inspector:
    """``matches(path) -> bool``; ``summarize(path, args) -> dict`` (JSON-able);
    ``render(summary) -> str`` (text for people)."""

    name: str
    matches: Callable[[Path], bool]
    summarize: Callable[[Path, argparse.Namespace], dict[str, Any]]
    render: Callable[[dict[str, Any]], str]


#: Inspectors tried before the clip inspector, in order.
INSPECTORS: list[Inspector] = []

#: Lazily imported inspectors: name -> "module:ATTRIBUTE" (tried after INSPECTORS, in order).
INSPECTOR_PATHS: dict[str, str] = {
    "carry-layer": "usdemo.cli.learn:CARRY_INSPECTOR",
    "emotion-component": "usdemo.cli.extract:COMPONENT_INSPECTOR",
}


def register_inspector(inspector: Inspector, *, first: bool = True) -> None:
    """Add ``inspector`` (replacing one of the same name), tried first unless ``first=False``."""
    INSPECTORS[:] = [i for i in INSPECTORS if i.name != inspector.name]
    if first:
        INSPECTORS.insert(0, inspector)
    else:
        INSPECTORS.append(inspector)


def _candidates() -> list[Inspector]:
    out = list(INSPECTORS)
    for name, target in INSPECTOR_PATHS.items():
        if any(i.name == name for i in out):
            continue
        module, _, attr = target.partition(":")
        out.append(getattr(importlib.import_module(module), attr))
    out.append(CLIP_INSPECTOR)
    return out


def select(path: Path) -> Inspector:
    """The inspector for ``path``: the first that matches; the clip inspector otherwise."""
    for insp in _candidates():
        if insp.matches(path):
            return insp
    return CLIP_INSPECTOR


# -- the clip inspector ---------------------------------------------------------------------

def joint_summary(clip: Clip) -> list[dict[str, Any]]:
    """Per joint: parent, rotation about the rest (min/max degrees over frames), spread (largest
    angle from the joint's mean rotation, degrees), translation range (clip units) and whether
    translation / scale is animated (changes by more than 1e-5 of the skeleton height)."""
    sk = clip.skeleton
    about_rest = np.degrees(rot.angle_between(clip.rotations, sk.rest_rotations[None]))  # (F, J)
    mean = rot.mean_rotation(clip.rotations, axis=0)  # (J, 4)
    spread = np.degrees(rot.angle_between(clip.rotations, mean[None])).max(axis=0)
    tol = 1e-5 * sk.height()
    t_range = np.ptp(clip.translations, axis=0).max(axis=1)  # (J,)
    s_range = np.ptp(clip.scales, axis=0).max(axis=1) if clip.scales is not None else np.zeros(clip.n_joints)
    paths = sk.paths()
    out = []
    for j, name in enumerate(sk.joints):
        p = int(sk.parents[j])
        out.append({
            "name": name, "parent": sk.joints[p] if p >= 0 else None, "path": paths[j],
            "rotation_about_rest_deg": [round(float(about_rest[:, j].min()), 4),
                                        round(float(about_rest[:, j].max()), 4)],
            "rotation_spread_deg": round(float(spread[j]), 4),
            "translation_animated": bool(t_range[j] > tol),
            "translation_range": round(float(t_range[j]), 6),
            "scale_animated": bool(s_range[j] > 1e-6),
        })
    return out


def usd_stage_info(path: Path) -> dict[str, Any]:
    from ..usd.stage_util import layer_info
    return layer_info(path)


def placement_text(clip: Clip) -> str:
    """How the clip's skeleton is placed in the world, in words."""
    how = clip.metadata.get("usd_placement")
    if clip.placement is not None:
        return "by the Skeleton's world transform (written on the SkelRoot)"
    if how == "baked into the root joints":
        return "by an animated world transform, baked into the root joints"
    return "none (the skeleton's space is the world)"


def summarize_clip(path: Path, args: argparse.Namespace) -> dict[str, Any]:
    warnings: list[str] = []
    clip = common.read_input(args, path, warn=warnings.append)
    codes = clip.time_codes()
    out: dict[str, Any] = {
        "kind": "clip", "path": str(path), "format": clip.source.format,
        "frames": clip.n_frames, "fps": clip.fps, "duration_s": clip.duration,
        "first_time_code": float(codes[0]), "last_time_code": float(codes[-1]),
        "time_codes_per_second": clip.timeline_rate,
        "meters_per_unit": clip.meters_per_unit, "up_axis": clip.up_axis,
        "n_joints": clip.n_joints, "height": sk_height(clip),
        "placement": placement_text(clip),
        "placement_matrix": None if clip.placement is None else clip.placement.tolist(),
        "warnings": warnings,
        "joints": joint_summary(clip),
    }
    if path.suffix.lower() in USD_EXTENSIONS:
        out["usd"] = usd_stage_info(path)
    meta = {k: v for k, v in clip.metadata.items() if k not in ("bvh_channels", "original_names")}
    if meta:
        out["metadata"] = meta
    return out


def sk_height(clip: Clip) -> float:
    return round(float(clip.skeleton.height()), 6)


def _short(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _table(headers: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(headers, widths)).rstrip()]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    return lines


def render_clip(s: dict[str, Any], verbose: bool = False) -> str:
    """The clip summary for people; ``verbose`` adds the USD stage metadata and the timing facts."""
    lines = [f"{s['path']}  ({s.get('format') or 'clip'})",
             f"  frames      {s['frames']} at {s['fps']:g} fps ({s['duration_s']:.3f} s)",
             f"  time codes  {s['first_time_code']:g} .. {s['last_time_code']:g} "
             f"({s['time_codes_per_second']:g} per second)",
             f"  units       metersPerUnit {s['meters_per_unit']:g}, up axis {s['up_axis']}",
             f"  skeleton    {s['n_joints']} joints, rest height {s['height']:g}",
             f"  placement   {s['placement']}"]
    usd = s.get("usd") or {}
    prov = usd.get("usdemo")
    if isinstance(prov, dict):
        lines.append(f"  written by  usdemo {prov.get('version', '?')}: {prov.get('command', '')}")
    for w in s.get("warnings") or ():
        lines += textwrap.wrap(w, width=100, initial_indent="  warning     ", subsequent_indent=" " * 14)
    if usd and verbose:
        def show(key: str) -> str:
            v = usd.get(key)
            return "unset" if v is None else f"{v:g}" if isinstance(v, float) else str(v)
        lines.append(f"  USD stage timeCodesPerSecond {show('timeCodesPerSecond')}, framesPerSecond "
                     f"{show('framesPerSecond')}, start {show('startTimeCode')}, end {show('endTimeCode')}, "
                     f"defaultPrim {show('defaultPrim')}")
    timing = (s.get("metadata") or {}).get("usd_timing")
    if isinstance(timing, dict) and verbose:
        text = ", ".join(f"{k} {_short(v)}" for k, v in timing.items())
        lines += textwrap.wrap(text, width=100, initial_indent="  timing    ", subsequent_indent=" " * 12)
    rows = []
    for j in s["joints"]:
        lo, hi = j["rotation_about_rest_deg"]
        tr = f"animated (range {j['translation_range']:.4g})" if j["translation_animated"] else "static"
        if j["scale_animated"]:
            tr += ", scale animated"
        rows.append([j["name"], j["parent"] or "-", f"{lo:.1f} .. {hi:.1f}", f"{j['rotation_spread_deg']:.1f}", tr])
    lines.append("")
    lines += ["  " + line for line in _table(
        ["joint", "parent", "rotation about rest (deg)", "spread (deg)", "translation"], rows)]
    return "\n".join(lines)


CLIP_INSPECTOR = Inspector("clip", lambda path: True, summarize_clip, render_clip)


# -- the command ----------------------------------------------------------------------------

def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "inspect", help="describe a clip file (skeleton, frames, timing, channels)",
        description="Describe FILE: the skeleton (joints and parents), frames, fps, duration, units, "
                    "up axis, and per joint how far it rotates from the rest pose and whether it "
                    "translates; for a USD file also the stage's timing metadata.")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--json", action="store_true", help="print JSON instead of text (everything --verbose shows)")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="also show the USD stage metadata and every timing fact the reader recorded")
    common.add_read_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    path = check_input_file(args.file, "file", expected="a file to inspect")
    insp = select(path)
    summary = insp.summarize(path, args)
    if args.json:
        print(json.dumps(summary, indent=2, default=_json_default))
    else:
        print(_render(insp, summary, args.verbose))
    return 0


def _render(insp: Inspector, summary: dict[str, Any], verbose: bool) -> str:
    if insp is CLIP_INSPECTOR:
        return render_clip(summary, verbose)
    return insp.render(summary)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    return str(o)
