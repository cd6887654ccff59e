"""``usdemo extract --neutral B --emotional E -o C.emotion.usda``: extract an emotion component.

Also home of what ``extract``, ``apply``, ``transfer`` and ``demo`` share: the estimator
options (``--estimator``, ``--param KEY=VALUE``, ``--joint-map``), ``--intensity``, and the
``usdemo inspect`` view of component files (:data:`COMPONENT_INSPECTOR`).
"""
from __future__ import annotations

import argparse
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .. import api
from ..clip import Clip
from ..component_file import USD_SUFFIXES, check_component_name, is_component_file
from ..emotion import EmotionComponent
from ..emotion_transfer import DEFAULT_ESTIMATOR, check_intensity, check_params, parse_params
from ..errors import InputError, OutputError
from ..joint_map import JointMap, load_joint_map
from ..provenance import make_provenance
from .. import output_paths as paths
from . import common
from .inspect import Inspector

COMPONENT_SUFFIX = ".emotion.usda"


# -- shared options -------------------------------------------------------------------------
def add_estimator_options(p: argparse.ArgumentParser, *, estimator: bool = True,
                          joint_map: bool = True, estimator_help: str | None = None) -> None:
    """--estimator NAME, --param KEY=VALUE (repeatable), --joint-map MAP.json."""
    g = p.add_argument_group("emotion")
    if estimator:
        g.add_argument("--estimator", metavar="NAME", default=None,
                       help=estimator_help or f"estimator plugin (default {DEFAULT_ESTIMATOR}; see 'usdemo plugins')")
    g.add_argument("--param", metavar="KEY=VALUE", action="append", default=[],
                   help="estimator parameter (repeatable); numbers and true/false are parsed; "
                        "unknown keys are refused with the list of known ones")
    if joint_map:
        g.add_argument("--joint-map", metavar="MAP.json",
                       help='JSON joint mapping: {"neutral name": "target name"} or '
                            '{"emotional": {...}, "target": {...}} (keys are neutral names)')


def add_intensity_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--intensity", metavar="S", default="1",
                   help="how much of the emotion to add: 0 = the target unchanged, 1 = the full "
                        "component, > 1 exaggerates (default 1)")


def params_of(args: argparse.Namespace) -> dict[str, Any]:
    return parse_params(getattr(args, "param", None))


def joint_map_of(args: argparse.Namespace) -> JointMap | None:
    path = getattr(args, "joint_map", None)
    return load_joint_map(path) if path else None


def intensity_of(args: argparse.Namespace) -> float:
    return check_intensity(args.intensity)


def check_component_output(path: str | os.PathLike, *, inputs: Iterable[str | os.PathLike] = (),
                           force: bool = False, mkdir: bool = False) -> Path:
    """Refuse a component output early: not a USD suffix, or any of
    :func:`usdemo.output_paths.output_file`'s refusals (an input, exists without --force, missing
    or unwritable directory)."""
    return paths.output_file(check_component_name(path), inputs=inputs, force=force, mkdir=mkdir)


def check_clip_output_name(path: str | os.PathLike, hint: str) -> None:
    """Refuse a clip output named like a component file (``*.emotion.usda``): ``inspect`` and
    ``apply`` would take it for one."""
    name = Path(path).name.lower()
    if any(name.endswith(".emotion" + s) for s in USD_SUFFIXES):
        raise OutputError(f"{Path(path).name!r} is a component file name (*{COMPONENT_SUFFIX}); "
                          f"name the animation layer otherwise{hint}")


def read_clip_input(args: argparse.Namespace, path: str | os.PathLike, role: str) -> Clip:
    """Read the ``role`` clip (neutral, emotional, target), refusing a component file clearly."""
    if is_component_file(path):
        raise InputError(f"is an emotion component, not a clip; the {role} must be an animation "
                         "(a component is applied with 'usdemo apply COMPONENT TARGET')", path=path)
    return common.read_input(args, path)


def estimator_record(component: EmotionComponent) -> dict[str, str]:
    return {"name": component.estimator, "version": component.estimator_version}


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
