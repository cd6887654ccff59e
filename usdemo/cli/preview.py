"""``usdemo preview FILE... -o preview.png [--frames N] [--gif]``: stick figures to look at.

Writes a filmstrip PNG (one row per input, N evenly spaced poses, one scale, a ground line);
``--gif`` also writes an animated GIF beside it (same name, ``.gif``). An output ending in
``.gif`` gives the GIF only. Needs matplotlib: ``pip install 'usdemo[preview]'``.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import UsdemoError
from .. import output_paths as paths
from . import common


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("preview", help="draw clips as stick-figure filmstrips (PNG) or animations (GIF)",
                       description="Draw one or more clips or UsdSkel layers side by side as stick figures "
                                   "in profile, at one scale, with a ground line: a filmstrip of evenly "
                                   "spaced frames (PNG), and with --gif an animation. Needs matplotlib "
                                   "(pip install 'usdemo[preview]').")
    p.add_argument("inputs", nargs="+", metavar="FILE", help="clips or layers to draw (any reader's format)")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output picture: .png (filmstrip) or .gif (animation only)")
    p.add_argument("--frames", type=int, default=6, metavar="N",
                   help="poses per clip in the filmstrip (default 6)")
    p.add_argument("--gif", action="store_true",
                   help="also write an animated GIF beside the PNG (same name, .gif)")
    p.add_argument("--label", action="append", metavar="TEXT",
                   help="caption of each input, in order (default: the file name)")
    p.add_argument("--force", action="store_true", help="replace outputs that exist")
    paths.add_mkdir_option(p)
    common.add_read_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import preview

    out = Path(args.output)
    suffix = out.suffix.lower()
    if suffix not in (".png", ".gif"):
        raise UsdemoError(f"output {out} must end in .png or .gif")
    if args.frames < 1:
        raise UsdemoError(f"--frames must be at least 1, got {args.frames}")
    labels = list(args.label or [])
    if len(labels) > len(args.inputs):
        raise UsdemoError(f"{len(labels)} --label values for {len(args.inputs)} inputs")
    labels += [Path(p).name for p in args.inputs[len(labels):]]
    png = out if suffix == ".png" else None
    gif = out if suffix == ".gif" else (out.with_suffix(".gif") if args.gif else None)
    for o in (png, gif):  # refuse before reading anything
        if o is not None:
            paths.output_file(o, inputs=args.inputs, force=args.force, mkdir=args.mkdir)
    preview._pyplot()  # fail early, with the install hint, when matplotlib is missing
    clips = [common.read_input(args, p) for p in args.inputs]
    if png is not None:
        preview.filmstrip(clips, labels, png, frames=args.frames, force=args.force, inputs=args.inputs)
        print(f"wrote {png}")
    if gif is not None:
        preview.animation(clips, labels, gif, force=args.force, inputs=args.inputs)
        print(f"wrote {gif}")
    return 0
