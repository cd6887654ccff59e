"""``usdemo plugins [--json]``: the readers, writers and estimators available, and who provides them."""
from __future__ import annotations

import argparse
import json

from ..plugins import get_host


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plugins", help="list readers, writers and estimators",
                       description="List every reader, writer and estimator with the plugin and "
                                   "distribution that provides it, each estimator's parameters "
                                   "(for --param KEY=VALUE), and any plugin that failed to load.")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--params", nargs="?", const="", metavar="ESTIMATOR",
                   help="only the estimators' parameters and intensity ranges (of ESTIMATOR if given): "
                        "type and range, default, meaning; the declaration the host checks --param against")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    host = get_host()
    rows = host.listing()
    if args.params is not None:
        if args.params:
            host.by_name("estimator", args.params)  # unknown: the error lists the known ones
        rows = [r for r in rows if r["kind"] == "estimator" and args.params in ("", r["name"])]
        if args.json:
            print(json.dumps(rows, indent=2))
        else:
            print("\n".join(_estimator_lines(r) for r in rows).lstrip("\n"))
        return 0
    if args.json:
        failed = [{"plugin": f.plugin, "distribution": f.distribution, "error": f.message}
                  for f in host.failures.values()]
        print(json.dumps({"plugins": rows, "failed": failed} if failed else rows, indent=2))
        return 0
    headers = ["kind", "name", "plugin", "extensions", "distribution", "version", "description"]
    table = [[r["kind"], r["name"], r["plugin"], " ".join(r["extensions"]), r["distribution"], r["version"],
              r["description"]] for r in rows]
    widths = [max(len(h), *(len(row[i]) for row in table)) if table else len(h)
              for i, h in enumerate(headers)]
    print("  ".join(h.ljust(w) for h, w in zip(headers, widths)).rstrip())
    for row in table:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
    for r in rows:
        if r["kind"] == "estimator":
            print(_estimator_lines(r))
    for f in host.failures.values():
        print(f"\nfailed to load: {f.message}")
    return 0


def _estimator_lines(r: dict) -> str:
    """An estimator's section: version, clip length, intensity range, then one line per parameter
    (``key = default   type and range: meaning``)."""
    lo, hi = r["intensity_range"]
    lines = [f"\nestimator {r['name']} (version {r['estimator_version']}, clips of at least "
             f"{r['min_frames']} frames, --intensity {lo:g} to {hi:g}), --param KEY=VALUE:"]
    if not r["params"]:
        lines.append("  (no parameters)")
    for key, p in r["params"].items():
        d = p["default"]
        default = str(d).lower() if p["kind"] == "bool" else f"{d:g}" if p["kind"] == "float" else d
        lines.append(f"  {key} = {default}   {p['expected']}: {p['description']}")
    return "\n".join(lines)
