"""``usdemo convert IN -o OUT``: any reader to any writer (BVH -> UsdSkel, USD -> USD, ...)."""
from __future__ import annotations

import argparse

from . import common


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "convert", help="convert a clip from one format to another (e.g. BVH to UsdSkel)",
        description="Read IN with the reader for its extension (or --reader) and write it to OUT "
                    "with the writer for OUT's extension (or --writer). The output is written "
                    "atomically; it may not be an input, and an existing output is replaced only "
                    "with --force.")
    p.add_argument("input", metavar="IN", help="input clip (.bvh, .usda, .usdc, .usd, ...)")
    common.add_read_options(p)
    common.add_write_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = common.check_output(args, inputs=[args.input], over_asset=args.input)
    clip = common.read_input(args, args.input)
    common.write_output(args, clip, out, inputs=[(args.input, "source")])
    print(common.wrote_line(args, clip, out))
    return 0
