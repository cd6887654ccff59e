"""Argparse helpers every usdemo command shares: reading inputs, writing outputs, provenance.

A command that reads clips and writes one uses them like this::

    def add_parser(sub):
        p = sub.add_parser("mycmd", help="...")
        p.add_argument("input")
        common.add_read_options(p)           # --reader --units --drop-end-sites --skeleton
        common.add_write_options(p)          # -o/--output --writer --force --over
        p.set_defaults(func=run)

    def run(args):
        common.check_output(args, inputs=[args.input])   # refuse early, before any reading
        clip = common.read_input(args, args.input)
        common.write_output(args, clip, inputs=[(args.input, "source")])
        return 0

The commands that extract or apply an emotion component (``extract``, ``apply``, ``transfer``,
``demo``) share the estimator options (``--estimator``, ``--param KEY=VALUE``, ``--joint-map``)
and ``--intensity``, below; those that apply one (``apply``, ``transfer``, ``evaluate``) share
``--feet planted|target|off`` and ``--post NAME``.

Errors are :class:`usdemo.errors.UsdemoError`; ``usdemo.cli.main`` prints them as one line.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from .. import api
from ..clip import Clip
from ..component.file import USD_SUFFIXES, check_component_name, is_component_file
from ..component.model import EmotionComponent
from ..emotion_transfer import DEFAULT_ESTIMATOR, check_intensity
from ..errors import InputError, OutputError, UsdemoError
from ..joint_map import JointMap, load_joint_map
from ..postprocess import DEFAULT_FEET, FEET_MODES
from ..provenance import make_provenance, source_entry
from ..units import METERS_PER_UNIT
from .. import output_paths as paths

COMPONENT_SUFFIX = ".emotion.usda"

UNITS = tuple(METERS_PER_UNIT)


def warn(message: str) -> None:
    """The ``warn`` read/write option of every command: one line on stderr."""
    print(f"usdemo: warning: {message}", file=sys.stderr)


# -- arguments ------------------------------------------------------------------------------

def add_read_options(p: argparse.ArgumentParser, *, skeleton: bool = True) -> None:
    """--reader NAME, --units, --drop-end-sites and (unless ``skeleton=False``) --skeleton."""
    g = p.add_argument_group("reading")
    g.add_argument("--reader", metavar="NAME",
                   help="reader to use instead of the one for the file's extension (see 'usdemo plugins')")
    g.add_argument("--units", choices=UNITS,
                   help="length unit of files that do not say (BVH; default cm)")
    g.add_argument("--drop-end-sites", action="store_true",
                   help="drop BVH End Sites instead of keeping them as leaf joints")
    if skeleton:
        g.add_argument("--skeleton", metavar="PRIM_PATH",
                       help="USD prim path of the Skeleton to read when a stage has several")


def add_write_options(p: argparse.ArgumentParser, *, output: bool = True, over: bool = True) -> None:
    """-o/--output OUT (unless ``output=False``), --writer NAME, --force and (unless
    ``over=False``) --over: the output is an override layer over the input USD asset."""
    g = p.add_argument_group("writing")
    if output:
        g.add_argument("-o", "--output", required=True, metavar="OUT",
                       help="output file; its extension picks the writer (see 'usdemo plugins': .usda, .usdc, .usd, "
                            "and .bvh with the usdemo-bvh-writer plugin)")
    g.add_argument("--writer", metavar="NAME",
                   help="writer to use instead of the one for the output's extension")
    g.add_argument("--force", action="store_true", help="replace the output if it exists")
    paths.add_mkdir_option(g)
    g.add_argument("--start-frame", metavar="N", type=float, default=None,
                   help="time code of the output's first frame (default: the source's own, e.g. "
                        "1001 stays 1001; 0 for BVH sources, which have no time codes); BVH outputs "
                        "have no time codes and ignore it")
    if over:
        g.add_argument("--over", action="store_true",
                       help="write an override layer that sublayers the input USD asset and authors "
                            "only the animation (the asset is not modified)")


def read_options(args: argparse.Namespace) -> dict[str, Any]:
    """The standard read options (:mod:`usdemo.records`) from parsed arguments."""
    opts: dict[str, Any] = {"warn": warn}
    if getattr(args, "units", None):
        opts["units"] = args.units
    if getattr(args, "drop_end_sites", False):
        opts["drop_end_sites"] = True
    if getattr(args, "skeleton", None):
        opts["skeleton"] = args.skeleton
    return opts


# -- reading and writing --------------------------------------------------------------------

def read_input(args: argparse.Namespace, path: str | os.PathLike, **extra: Any) -> Clip:
    """Read one input clip with the command's --reader and read options (``extra`` added)."""
    return api.read_clip(path, getattr(args, "reader", None), **{**read_options(args), **extra})


def check_output(args: argparse.Namespace, output: str | os.PathLike | None = None, *,
                 inputs: Iterable[str | os.PathLike] = (),
                 over_asset: str | os.PathLike | None = None) -> Path:
    """Refuse the output early (equal to an input; exists without --force; no writer for it;
    --over with a non-USD writer or a non-USD ``over_asset``; a missing or unwritable directory:
    :func:`usdemo.output_paths.output_file`), before any input is read. Returns the output path."""
    out = Path(output if output is not None else args.output)
    from ..plugins import get_host
    spec = get_host().by_extension("writer", out, getattr(args, "writer", None))
    _check_over(args, spec.name, over_asset)
    return paths.output_file(out, inputs=inputs, force=getattr(args, "force", False),
                             mkdir=getattr(args, "mkdir", False))


def _check_over(args: argparse.Namespace, writer: str, asset: str | os.PathLike | None) -> None:
    """--over needs the USD writer (chosen by name or by the output's extension) and a USD asset."""
    if not getattr(args, "over", False):
        return
    if getattr(args, "start_frame", None) is not None:
        raise UsdemoError("--start-frame cannot be used with --over: an override layer plays on the "
                          "asset's own time codes")
    if writer != "usdskel":
        raise UsdemoError(f"--over writes a USD override layer (.usda, .usdc, .usd); the output's writer "
                          f"is {writer!r}")
    if asset is not None:
        from ..usd.formats import READ_EXTENSIONS as ASSET_EXTENSIONS
        if Path(asset).suffix.lower() not in ASSET_EXTENSIONS:
            raise UsdemoError(f"--over sits over a USD asset ({', '.join(ASSET_EXTENSIONS)}); this input is "
                              "not one", path=asset)


def provenance(args: argparse.Namespace, inputs: Sequence[tuple[str | os.PathLike, str | None]] = (),
               *, clips: Iterable[Clip] = (), **extra: Any) -> dict[str, Any]:
    """The provenance dict for an output: version, command line, each input's path and SHA-256
    (``inputs`` are ``(path, role)`` pairs), and ``extra`` (e.g. estimator, params).

    A SHA-256 the reader already computed (``clip.source.sha256`` of one of ``clips`` read from
    that path) is reused instead of hashing the file again.
    """
    known = {os.path.abspath(c.source.path): c.source.sha256 for c in clips
             if c.source.path and c.source.sha256}
    sources = [source_entry(p, role, sha256=known.get(os.path.abspath(p))) for p, role in inputs]
    return make_provenance(sources, argv=getattr(args, "argv", None), **extra)


def with_start_frame(args: argparse.Namespace, clip: Clip) -> Clip:
    """``clip`` starting at ``--start-frame`` when given (the clip the command writes)."""
    start = getattr(args, "start_frame", None)
    if start is None:
        return clip
    if not math.isfinite(start):
        raise UsdemoError(f"--start-frame must be a finite number, got {start:g}")
    return clip.replace(start_time_code=start)


def wrote_line(args: argparse.Namespace, clip: Clip, out: str | os.PathLike, *,
               target: Clip | None = None, details: str = "") -> str:
    """What a command prints for the clip it wrote to ``out`` (:mod:`usdemo.cli.lines`)."""
    from ..plugins import get_host
    from .lines import wrote_clip
    writer = get_host().by_extension("writer", Path(out), getattr(args, "writer", None)).name
    return wrote_clip(out, with_start_frame(args, clip), writer=writer,
                      over=bool(getattr(args, "over", False)), target=target, details=details)


def write_output(args: argparse.Namespace, clip: Clip, output: str | os.PathLike | None = None, *,
                 inputs: Sequence[tuple[str | os.PathLike, str | None]] = (),
                 over_asset: str | os.PathLike | None = None,
                 provenance_extra: dict[str, Any] | None = None, source_clips: Iterable[Clip] = (),
                 **options: Any) -> Path:
    """Write ``clip`` atomically to ``output`` (default ``args.output``) with --writer/--force.

    ``inputs``: (path, role) pairs, recorded with their SHA-256 and never overwritten.
    ``over_asset``: with --over, the asset the override layer sublayers (default: the first
    input). ``source_clips``: the clips read from ``inputs`` (their readers' SHA-256 is reused).
    ``options`` go to the writer as they are.
    """
    out = Path(output if output is not None else args.output)
    clip = with_start_frame(args, clip)
    opts: dict[str, Any] = {"warn": warn, **options}
    opts["provenance"] = provenance(args, inputs, clips=[clip, *source_clips], **(provenance_extra or {}))
    if getattr(args, "over", False):
        asset = over_asset if over_asset is not None else (inputs[0][0] if inputs else None)
        if asset is None:
            raise UsdemoError("--over needs a USD asset to override")
        from ..plugins import get_host
        _check_over(args, get_host().by_extension("writer", out, getattr(args, "writer", None)).name, asset)
        opts["over"] = os.fspath(asset)
        if getattr(args, "skeleton", None):
            opts["skeleton"] = args.skeleton  # which of the asset's Skeletons the layer animates
    return api.write_clip(clip, out, getattr(args, "writer", None), force=getattr(args, "force", False),
                          inputs=[p for p, _ in inputs], **opts)


# -- the estimator options ------------------------------------------------------------------
def add_estimator_options(p: argparse.ArgumentParser, *, estimator: bool = True,
                          joint_map: bool = True, estimator_help: str | None = None) -> None:
    """--estimator NAME, --param KEY=VALUE (repeatable), --joint-map MAP.json."""
    g = p.add_argument_group("emotion")
    if estimator:
        g.add_argument("--estimator", metavar="NAME", default=None,
                       help=estimator_help or f"estimator plugin (default {DEFAULT_ESTIMATOR}; see 'usdemo plugins')")
    g.add_argument("--param", metavar="KEY=VALUE", action="append", default=[],
                   help="estimator parameter (repeatable), parsed by the estimator's declaration "
                        "('usdemo plugins' lists them); unknown keys are refused with the known ones")
    if joint_map:
        g.add_argument("--joint-map", metavar="MAP.json",
                       help='JSON joint mapping: {"neutral name": "target name"} or '
                            '{"emotional": {...}, "target": {...}} (keys are neutral names)')


def add_intensity_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--intensity", metavar="S", default="1",
                   help="how much of the emotion to add: 0 = the target unchanged, 1 = the full "
                        "component, > 1 exaggerates (default 1); each estimator declares its range "
                        "(variance-bbox 0 to 2; see 'usdemo plugins'), and retiming stays within "
                        "x8 of the target's length")


def add_feet_options(p: argparse.ArgumentParser, *, post: bool = True) -> None:
    """--feet planted|target|off and (unless ``post=False``) --post NAME (repeatable): the
    post-processes the host runs on the estimator's output (:mod:`usdemo.postprocess`)."""
    g = p.add_argument_group("feet and post-processes")
    g.add_argument("--feet", choices=FEET_MODES, default=DEFAULT_FEET,
                   help="after the estimator, keep planted feet planted: 'planted' = feet the output puts "
                        "down stay put, 'target' = feet move as the target's do while it plants them, "
                        f"'off' = the estimator's own output (default {DEFAULT_FEET})")
    if post:
        g.add_argument("--post", metavar="NAME", action="append", default=[],
                       help="also run this post-process after the feet (repeatable, in order; "
                            "see 'usdemo plugins')")


def feet_of(args: argparse.Namespace) -> str:
    return getattr(args, "feet", DEFAULT_FEET)


def post_of(args: argparse.Namespace) -> list[str]:
    return list(getattr(args, "post", None) or [])


def parse_params(items: Iterable[str] | None) -> dict[str, str]:
    """``["KEY=VALUE", ...]`` (from ``--param``) -> ``{KEY: "VALUE"}``; the estimator's
    :class:`~usdemo.params.Param` declarations type the values (:mod:`usdemo.params`)."""
    out: dict[str, str] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsdemoError(f"--param {item!r}: expected KEY=VALUE")
        if key in out:
            raise UsdemoError(f"--param {key} is given twice")
        out[key] = value
    return out


def params_of(args: argparse.Namespace) -> dict[str, str]:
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
    return read_input(args, path)


def estimator_record(component: EmotionComponent) -> dict[str, str]:
    return {"name": component.estimator, "version": component.estimator_version}


def estimator_report(result: Any) -> dict | None:
    """What the estimator measured while applying (``metadata["estimator_report"]`` of its output:
    the relation-aware estimator's relation and weights), or None."""
    rep = result.metadata.get("estimator_report") if hasattr(result, "metadata") else None
    return dict(rep) if isinstance(rep, dict) else None


def print_estimator_report(report: dict | None) -> None:
    """One line per report: the relation of the neutral clip's action to the target's and the weights."""
    if not report:
        return
    if "relation" in report:
        w = ", ".join(f"{k} {v:.2f}" for k, v in report.get("weights", {}).items())
        print(f"{report.get('estimator', 'estimator')}: relation {report['relation']:.2f} "
              f"({report.get('label', '')}, distance {report.get('distance', float('nan')):.2f}); weights {w}")


def add_carry_option(p: argparse.ArgumentParser) -> None:
    """--carry CARRY.usda: a carry layer from 'usdemo learn' (relation-aware components only)."""
    p.add_argument("--carry", metavar="CARRY.usda",
                   help="a carry layer from 'usdemo learn': the actions of the neutral clip and the target "
                        "are recognised from the clips and each part of the emotion is mapped as the layer "
                        "learned (relation-aware estimator; falls back to its own weights, saying why, when "
                        "an action is unknown or recognition unsure)")


def carry_of(args: argparse.Namespace):
    """The CarryModel --carry names, or None."""
    if not getattr(args, "carry", None):
        return None
    from ..carry.layer import load_carry
    return load_carry(args.carry)
