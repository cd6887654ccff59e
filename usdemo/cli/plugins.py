"""``usdemo plugins [--json]``: the readers, writers and estimators available, and who provides them."""
from __future__ import annotations

import argparse
import json

from ..plugins import get_host


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plugins", help="list readers, writers and estimators",
                       description="List every reader, writer and estimator with the plugin and "
                                   "distribution that provides it.")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rows = get_host().listing()
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    headers = ["kind", "name", "extensions", "distribution", "version", "description"]
    table = [[r["kind"], r["name"], " ".join(r["extensions"]), r["distribution"], r["version"],
              r["description"]] for r in rows]
    widths = [max(len(h), *(len(row[i]) for row in table)) if table else len(h)
              for i, h in enumerate(headers)]
    print("  ".join(h.ljust(w) for h, w in zip(headers, widths)).rstrip())
    for row in table:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
    return 0
