"""``usdemo check FILE``: validate a USD layer, usdchecker-style.

Runs OpenUSD's validators (UsdCoreValidators, UsdGeomValidators, UsdSkelValidators) and
usdemo's own UsdSkel checks (:mod:`usdemo.usd.validate`). Prints each issue as one line, then
``Success!`` (exit 0) or ``Failed!`` (exit 1). Errors AND warnings fail the check; ``info``
lines are shown only with ``--verbose`` and never fail it.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from ..usd.formats import READ_EXTENSIONS as USD_EXTENSIONS
from ..errors import InputError
from . import common



def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check", help="validate a USD layer (OpenUSD validators + UsdSkel checks)",
        description="Validate FILE with OpenUSD's UsdCoreValidators, UsdGeomValidators and "
                    "UsdSkelValidators and usdemo's UsdSkel checks (defaultPrim, SkelBindingAPI, "
                    "animationSource, joint arrays, rest vs bind, framesPerSecond, finite values, "
                    "unit quaternions). Exit 0 on success, 1 if there is any error or warning.")
    p.add_argument("file", metavar="FILE", help="a .usda, .usdc, .usd or .usdz file")
    p.add_argument("-v", "--verbose", action="store_true", help="also print informational findings")
    p.add_argument("--json", action="store_true", help="print the issues as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    path = Path(args.file)
    if path.suffix.lower() not in USD_EXTENSIONS:
        raise InputError(f"usdemo check validates USD files ({', '.join(USD_EXTENSIONS)})", path=path)
    from ..usd.validate import failed, validate_file
    issues = validate_file(path, warn=common.warn)
    bad = failed(issues)
    shown = [i for i in issues if args.verbose or i.fails]
    if args.json:
        print(json.dumps({"path": str(path), "passed": not bad,
                          "issues": [dataclasses.asdict(i) for i in shown]}, indent=2))
    else:
        for issue in shown:
            print(issue.line())
        print("Failed!" if bad else "Success!")
    return 1 if bad else 0
