"""``usdemo learn LIBRARY.toml -o CARRY.usda [--validate leave-one-style-out --cases CASES.toml...]``.

Learns from a labelled motion library (docs/carry.md) how each part of an emotion carries from
one action to another, and writes the carry layer that ``transfer``/``apply --carry`` use. With
``--validate leave-one-style-out`` it also runs the evaluation cases through the relation-aware
estimator without a layer, with a layer fitted without the case's style, and with the whole
library's layer, and writes the evaluation report to ``--report DIR``.
"""
from __future__ import annotations

import argparse
import sys
import time

from ..errors import UsdemoError
from ..provenance import command_line
from .. import output_paths as paths


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("learn", help="learn from a motion library how an emotion carries between actions",
                       description="Learn, from a library of labelled neutral and emotional clips (TOML; "
                                   "docs/carry.md), how each part of an emotion component (posture offset, "
                                   "amplitude, lean, timing) measured in one action maps to another, and "
                                   "write it as a carry layer for 'usdemo transfer/apply --carry'.")
    p.add_argument("library", metavar="LIBRARY.toml", help="the library file")
    p.add_argument("-o", "--output", metavar="CARRY.usda", help="the carry layer to write")
    p.add_argument("--force", action="store_true", help="replace outputs that exist")
    p.add_argument("--validate", metavar="SCHEME", type=_scheme,
                   help="also validate: leave-one-style-out (needs --cases)")
    p.add_argument("--cases", nargs="+", metavar="CASES.toml", help="evaluation case files for --validate")
    p.add_argument("--relation", action="append", metavar="REL",
                   help="with --validate: keep only the cases of this relation (repeatable; default: all)")
    p.add_argument("--report", default="carry-validation", metavar="DIR",
                   help="with --validate: report directory (default ./carry-validation)")
    p.add_argument("-v", "--verbose", action="store_true", help="print each case as it runs")
    p.set_defaults(func=run)


def _scheme(value: str) -> str:
    from ..carry.validate import SCHEMES
    if value not in SCHEMES:
        raise argparse.ArgumentTypeError(f"invalid scheme {value!r} (choose from {', '.join(SCHEMES)})")
    return value


def run(args: argparse.Namespace) -> int:
    from ..carry import layer, learn, library

    if not args.output and not args.validate:
        raise UsdemoError("nothing to do: give -o CARRY.usda, --validate leave-one-style-out, or both")
    if args.validate and not args.cases:
        raise UsdemoError("--validate needs the evaluation cases to score: --cases CASES.toml ...")
    out = paths.output_file(args.output, force=args.force) if args.output else None
    lib = library.load_library(args.library)  # every problem of the file before any clip is read
    cases = _cases(args) if args.validate else []
    start = time.perf_counter()
    measured = learn.measure_library(lib, hash_sources=out is not None)
    if out is not None:
        model = learn.fit_model(measured)
        layer.save_carry(model, out, force=args.force, argv=getattr(args, "argv", None))
        print(f"wrote {out}: {len(model.actions)} actions, {len(model.styles)} styles, {len(model.pairs)} "
              f"pairs of actions, {len(model.recognition)} neutral clips for recognition "
              f"({time.perf_counter() - start:.1f} s)")
    if args.validate:
        _validate(args, measured, cases)
    return 0


def _cases(args: argparse.Namespace) -> list:
    from ..evaluate import cases as case_mod

    out = [c for f in args.cases for c in case_mod.load_cases(f)]
    if args.relation:
        bad = [r for r in args.relation if r not in case_mod.RELATIONS]
        if bad:
            raise UsdemoError(f"invalid relation {bad[0]!r} (choose from {', '.join(case_mod.RELATIONS)})")
        out = [c for c in out if c.relation in args.relation]
    if not out:
        raise UsdemoError("no evaluation case is left to validate on")
    return out


def _validate(args: argparse.Namespace, measured, cases: list) -> None:
    from ..carry import validate
    from ..evaluate import report

    out_dir = paths.output_dir(args.report)
    for name in report.REPORT_FILES:
        paths.output_file(out_dir / name, force=args.force, mkdir=True)

    def progress(i, total, case):
        if args.verbose:
            print(f"usdemo: case {i + 1}/{total}: {case.name}", file=sys.stderr)

    run = validate.run_validation(measured, cases, out_dir, force=args.force,
                                  command=command_line(getattr(args, "argv", None)),
                                  case_files=", ".join(args.cases), progress=progress)
    md = (out_dir / "report.md").read_text(encoding="utf-8")
    start = md.index("## Median share of the gap closed")
    print(md[start:md.index("\n## ", start + 3)].strip())
    print(f"\n{len(run.results)} cases in {run.seconds:.1f} s; report: {out_dir / 'report.md'}")


def _summarize(path, args) -> dict:
    from ..carry.layer import load_carry
    summary = load_carry(path).summary()
    summary["file"] = str(path)
    return summary


def _render(s: dict) -> str:
    def q(v):
        return "   -" if v is None else f"{v:+.2f}"
    lines = [f"{s['file']}: carry layer (neutral style {s['neutral']!r}), {s['joints']} joints, "
             f"{s['sources']} source files",
             f"actions ({len(s['actions'])}): {', '.join(s['actions'])}",
             f"styles ({len(s['styles'])}): {', '.join(s['styles'])}",
             f"recognition: {s['neutral_clips']} labelled neutral clips",
             f"params: {', '.join(f'{k} {v}' for k, v in s['params'].items())}",
             "",
             "pairs: the styles each rests on; per part its held-out quality (leave one style out: the "
             "share of the 'carries as is' error removed, 1 = perfect, 0 = no better than as is)",
             f"  {'source -> target':<40} {'styles':>6}   {'posture':>9} {'lean':>9} {'amplitude':>9} "
             f"{'timing':>9}"]
    for p in s["pairs"]:
        cells = " ".join(f"{q(p['held_out'][k]):>9}" for k in ("posture", "lean", "amplitude", "timing"))
        lines.append(f"  {p['source'] + ' -> ' + p['target']:<40} {p['styles']:>6}   {cells}")
    return "\n".join(lines)


def _matches(path) -> bool:
    from ..carry.layer import is_carry_file
    return is_carry_file(path)


def _inspector():
    from .inspect import Inspector
    return Inspector(name="carry-layer", matches=_matches, summarize=_summarize, render=_render)


CARRY_INSPECTOR = _inspector()
