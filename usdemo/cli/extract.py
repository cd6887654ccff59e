"""``usdemo extract --neutral B --emotional E -o C.emotion.usda``: extract an emotion component.

Also home of the ``usdemo inspect`` view of component files (:data:`COMPONENT_INSPECTOR`); the
options ``extract``, ``apply``, ``transfer`` and ``demo`` share are :mod:`usdemo.cli.common`'s.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .. import api
from ..component.file import USD_SUFFIXES, is_component_file
from ..emotion_transfer import DEFAULT_ESTIMATOR, check_params
from ..provenance import make_provenance
from .. import output_paths as paths
from . import common
from .common import COMPONENT_SUFFIX, add_estimator_options, check_component_output, joint_map_of, params_of, \
    read_clip_input
from .inspect import Inspector


# -- the command ------------------------------------------------------------------------------
def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "extract", help="extract an emotion component from a neutral/emotional pair",
        description="Measure how EMOTIONAL differs from NEUTRAL (the same action, e.g. a walk and a "
                    "tired walk) joint by joint, and write that emotion component to a "
                    f"{COMPONENT_SUFFIX} file that 'usdemo apply' adds to other motions. Inputs may "
                    "be BVH or USD, in any mix; joints are matched by name (see --joint-map).")
    p.add_argument("--neutral", required=True, metavar="B", help="the neutral (basic) motion")
    p.add_argument("--emotional", required=True, metavar="E", help="the same action with the emotion")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help=f"component file to write (*{COMPONENT_SUFFIX})")
    p.add_argument("--force", action="store_true", help="replace the output if it exists")
    paths.add_mkdir_option(p)
    add_estimator_options(p)
    common.add_read_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    inputs = [args.neutral, args.emotional]
    out = check_component_output(args.output, inputs=inputs, force=args.force, mkdir=args.mkdir)
    params = params_of(args)
    check_params(args.estimator or DEFAULT_ESTIMATOR, params)  # fail before reading the inputs
    jm = joint_map_of(args)
    neutral = read_clip_input(args, args.neutral, "neutral")
    emotional = read_clip_input(args, args.emotional, "emotional")
    component = api.extract(neutral, emotional, estimator=args.estimator or DEFAULT_ESTIMATOR,
                            params=params, joint_map=jm)
    prov = make_provenance((), argv=getattr(args, "argv", None))
    prov.pop("sources", None)  # the component keeps its own sources
    api.save_component(component, out, force=args.force, inputs=inputs, provenance=prov)
    note = f", {len(component.fallbacks)} fallback(s)" if component.fallbacks else ""
    print(f"wrote {out}: {component.estimator} component of {len(component.joints)} joints, "
          f"frame ratio {component.frame_ratio:.4g}{note}")
    return 0


# -- usdemo inspect for component files ---------------------------------------------------------
def _matches(path: Path) -> bool:
    name = path.name.lower()
    if any(name.endswith(".emotion" + s) for s in USD_SUFFIXES):
        return True
    return is_component_file(path)


def summarize_component(path: Path, args: argparse.Namespace | None = None) -> dict[str, Any]:
    """A JSON-able summary: metadata, and per joint every value and its fallback notes."""
    c = api.load_component(path)
    notes: dict[str, list[str]] = {}
    general: list[str] = []
    for fb in c.fallbacks:
        text = ": ".join(str(fb[k]) for k in ("quantity", "reason") if fb.get(k) not in (None, ""))
        if fb.get("joint") in c.joints:
            notes.setdefault(str(fb["joint"]), []).append(text or "fallback")
        else:
            general.append(", ".join(f"{k}={v}" for k, v in fb.items()))
    joints = []
    for j, name in enumerate(c.joints):
        row: dict[str, Any] = {"joint": name}
        for key, arr in c.values.items():
            row[key] = arr[j].tolist() if arr.ndim > 1 else float(arr[j])
        row["fallbacks"] = notes.get(name, [])
        joints.append(row)
    return {"kind": "emotion-component", "path": str(path), "estimator": c.estimator,
            "estimator_version": c.estimator_version, "format_version": c.format_version,
            "frame_ratio": c.frame_ratio, "params": dict(c.params), "sources": list(c.sources),
            "values": {k: list(v.shape) for k, v in c.values.items()}, "joints": joints,
            "other_fallbacks": general, "extra": dict(c.extra)}


def render_component(s: dict[str, Any]) -> str:
    lines = [f"{s['path']}: emotion component (format {s['format_version']})",
             f"  estimator    {s['estimator']} {s['estimator_version']}",
             f"  frame ratio  {s['frame_ratio']:.6g}",
             "  params       " + (", ".join(f"{k}={v}" for k, v in s["params"].items()) or "none")]
    for src in s["sources"]:
        sha = str(src.get("sha256", ""))[:12]
        lines.append(f"  source       {src.get('role', '?')}: {src.get('path', '?')}" + (f"  sha256 {sha}..." if sha else ""))
    scalar = [k for k, shape in s["values"].items() if len(shape) == 1]
    other = [k for k, shape in s["values"].items() if len(shape) > 1]
    headers = ["joint", *scalar, *(f"{k} {tuple(s['values'][k][1:])}" for k in other), "fallbacks"]
    rows = []
    for row in s["joints"]:
        cells = [row["joint"], *(f"{row[k]:.4g}" for k in scalar)]
        for k in other:
            flat = _flatten(row[k])
            cells.append(" ".join(f"{v:.3g}" for v in flat[:4]) + (" ..." if len(flat) > 4 else ""))
        cells.append(", ".join(n.split(":", 1)[0] for n in row["fallbacks"]))
        rows.append(cells)
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
    lines.append("")
    lines.append("  ".join(h.ljust(w) for h, w in zip(headers, widths)).rstrip())
    for r in rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
    notes = [(row["joint"], n) for row in s["joints"] for n in row["fallbacks"]]
    if notes or s["other_fallbacks"]:
        lines.append("")
        lines.append("fallbacks (where a value could not be measured):")
        lines.extend(f"  {joint}: {n}" for joint, n in notes)
        lines.extend(f"  {g}" for g in s["other_fallbacks"])
    return "\n".join(lines)


def _flatten(v: Any) -> list[float]:
    if isinstance(v, list):
        return [x for item in v for x in _flatten(item)]
    return [float(v)]


#: Registered in usdemo.cli.inspect.INSPECTOR_PATHS as "usdemo.cli.extract:COMPONENT_INSPECTOR".
COMPONENT_INSPECTOR = Inspector("emotion-component", _matches, summarize_component, render_component)
