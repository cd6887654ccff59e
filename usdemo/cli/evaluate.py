"""``usdemo evaluate CASES.toml... [--estimator NAME ...] [-o DIR] [--subset N | --quick]
[--relation REL ...] [--split tune|held-out]``.

Runs every case of the case files through the baselines (identity, timing-only) and each
estimator (default: all registered), writes DIR/report.md, DIR/results.csv and DIR/plots/, and
prints the headline tables (median share of the gap closed per relation, per split and per
group). ``--relation`` and ``--split`` keep only the cases of those relations / that split
(before ``--subset``/``--quick``); ``--quick`` takes at least one case of every relation. An estimator that refuses a case
(a UsdemoError, e.g. "not periodic") is listed in the report and warned about; exit code 1 if an
estimator crashed on some case (any other exception; the report lists it) or on bad input.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys

from ..errors import UsdemoError
from ..provenance import command_line
from .. import output_paths as paths
from . import common

QUICK_CASES = 4  # at least one per relation present


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("evaluate", help="judge estimators against real captures (gap closed, plausibility)",
                       description="For each case (neutral B, emotional E, target T, captured truth G) make O "
                                   "with each estimator and the baselines (identity: O = T; timing-only: "
                                   "T retimed by n_E/n_B) and measure how much of the style gap between T "
                                   "and G it closes, with foot skating, bone lengths and DTW errors. Case "
                                   "paths are relative to USDEMO_DATA.")
    p.add_argument("cases", nargs="+", metavar="CASES.toml", help="case files (see docs/evaluation.md)")
    p.add_argument("--estimator", action="append", metavar="NAME",
                   help="estimator to judge (repeatable; default: every registered estimator)")
    p.add_argument("-o", "--output", default="evaluation", metavar="DIR",
                   help="report directory (default: ./evaluation)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--subset", type=int, metavar="N",
                      help="run only N cases, spread over groups and styles")
    size.add_argument("--quick", action="store_true",
                      help=f"run {QUICK_CASES} cases (at least one of every relation) spread over relations, "
                           "groups and styles (for CI)")
    p.add_argument("--relation", action="append", type=_relation, metavar="REL",
                   help="keep only the cases of this relation (repeatable): same, related, gesture, other")
    p.add_argument("--split", type=_split, metavar="SPLIT",
                   help="keep only the cases of this split: tune (where defaults are chosen) or held-out "
                        "(where they are reported)")
    p.add_argument("--intensity", type=float, metavar="S",
                   help="apply every component at this intensity instead of the cases' own (default 1)")
    common.add_feet_options(p, post=False)
    p.add_argument("--no-plots", action="store_true", help="write the tables only")
    p.add_argument("--no-dtw", action="store_true", help="skip the DTW alignment errors")
    p.add_argument("--force", action="store_true", help="replace report files that exist")
    p.add_argument("-v", "--verbose", action="store_true", help="print each case as it runs")
    p.set_defaults(func=run)


def _choice(kind: str, value: str, allowed) -> str:
    if value not in allowed:
        raise argparse.ArgumentTypeError(f"invalid {kind} {value!r} (choose from {', '.join(allowed)})")
    return value


# (the evaluate package is imported on use: building the parser must stay cheap)
def _relation(value: str) -> str:
    from ..evaluate.cases import RELATIONS
    return _choice("relation", value, RELATIONS)


def _split(value: str) -> str:
    from ..evaluate.cases import SPLITS
    return _choice("split", value, SPLITS)


def run(args: argparse.Namespace) -> int:
    from ..evaluate import cases as case_mod
    from ..evaluate import report, runner

    out = paths.output_dir(args.output)  # refuse now, not after the (long) run (created at the end)
    for name in report.REPORT_FILES:
        paths.output_file(out / name, force=args.force, mkdir=True)  # DIR itself is what -o names
    if not args.no_plots and (out / "plots").exists() and not args.force:
        raise UsdemoError(f"output {out / 'plots'} exists; pass --force to replace its plots")
    if args.subset is not None and args.subset < 1:
        raise UsdemoError(f"--subset must be at least 1, got {args.subset}")
    cases: list = []
    seen: dict[str, str] = {}
    for path in args.cases:
        for c in case_mod.load_cases(path):
            if c.name in seen:
                raise UsdemoError(f"case name {c.name!r} appears in {seen[c.name]} and {c.source}")
            seen[c.name] = c.source
            cases.append(c)
    if args.intensity is not None:
        from ..emotion_transfer import check_intensity
        s = check_intensity(args.intensity)
        cases = [dataclasses.replace(c, intensity=s) for c in cases]
    if args.relation:
        cases = [c for c in cases if c.relation in args.relation]
    if args.split:
        cases = [c for c in cases if c.split == args.split]
    if not cases:
        raise UsdemoError(f"no case of {', '.join(args.cases)} is left after "
                          + " and ".join(x for x in (args.relation and f"--relation {' '.join(args.relation)}",
                                                     args.split and f"--split {args.split}") if x))
    n = max(QUICK_CASES, len(case_mod.relations_of(cases))) if args.quick else args.subset
    if n:
        cases = case_mod.subset(cases, n)

    def progress(i: int, total: int, case: case_mod.Case) -> None:
        if args.verbose:
            print(f"usdemo: case {i + 1}/{total}: {case.name}", file=sys.stderr)

    result = runner.run_cases(cases, args.estimator, dtw=not args.no_dtw, progress=progress,
                              feet=common.feet_of(args))
    cmd = command_line(getattr(args, "argv", None))
    written = report.write_report(result, out, force=args.force, plots=not args.no_plots, command=cmd,
                                  case_file=", ".join(args.cases))
    if not args.no_plots and len(written) == len(report.REPORT_FILES):
        print("usdemo: warning: matplotlib is not installed, so no plots and no filmstrips were drawn "
              "(pip install 'usdemo[preview]')", file=sys.stderr)
    md = (out / "report.md").read_text(encoding="utf-8")
    start = md.index("## Median share of the gap closed")
    print(md[start:md.index("\n## ", start + 3)].strip())
    print(f"\n{len(result.results)} cases in {result.seconds:.1f} s; report: {out / 'report.md'}")
    refused = [r for r in result.rows if r["error"].startswith("refused:")]
    crashed = [r for r in result.rows if r["error"].startswith("crashed:")]
    if refused:
        print(f"usdemo: warning: an estimator refused {len(refused)} (case, estimator) runs; see "
              f"{out / 'report.md'}", file=sys.stderr)
    if crashed:
        print(f"usdemo: error: {len(crashed)} (case, estimator) runs crashed; see {out / 'report.md'}",
              file=sys.stderr)
        return 1
    return 0
