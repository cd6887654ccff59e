"""Write the shipped evaluation case files (bandai-dataset-1.toml, bandai-dataset-2.toml).

    python benchmarks/cases/make_cases.py [--check]

The TOML files are the data ``usdemo evaluate`` reads; this script is how they are made, so that
the rules below are stated once and the 336 cases follow them. ``--check`` exits 1 if a file
differs from what the script would write (tests/test_evaluate.py runs it).

Every case is B (neutral source), E (emotional source), T (neutral target), G (the target action
captured with the emotion: every take that is not E's own). Relations of the source action to the
target action:

  same     the same action, other takes: B, E from take k, T from another take, G = the style's
           takes but k (dataset-2 walk -> walk, run -> run);
  related  a related action: dataset-2 walk -> walk-turn-left; dataset-1 walk -> walk-left,
           walk-right, walk-back;
  gesture  a gesture onto another take of it (dataset-2 wave-both-hands, raise-up-both-hands), or
           onto the gesture of the same kind (dataset-1 bye <-> byebye: both wave goodbye);
  other    another action: walk <-> run (dataset-2), walk -> run and walk -> dash (dataset-1).

Split (choose defaults on ``tune``, report ``held-out``): in dataset-2 by take, cases whose B, E
and T are takes 001-002 are ``tune`` and takes 003-004 ``held-out``, so no held-out input is
ever a tuning input (G, the ruler, is every other take of the style in both). Dataset-1 has one
take of most contents, so it splits by style: every other style in alphabetical order is
``tune`` (active, childish, feminine, happy, musical, old, sad), the rest ``held-out``.

Left out, and why: dataset-1 walk -> walk (its second neutral walk, walk_normal_002, is a
31-frame in-place cycle, so it can be neither a fair B nor a fair T); dataset-1 bow and guide
(one take, and no other gesture of their kind to carry them onto).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

D2_STYLES = ("active", "elderly", "exhausted", "feminine", "masculine", "youthful")
D1_STYLES = ("active", "angry", "childish", "chimpira", "feminine", "giant", "happy", "masculinity", "musical",
             "not-confident", "old", "proud", "sad", "tired")
D1_TUNE = frozenset(D1_STYLES[0::2])
TAKES = (1, 2, 3, 4)
#: same action: T is the other take of the same split (1 <-> 2, 3 <-> 4)
PARTNER = {1: 2, 2: 1, 3: 4, 4: 3}


def d2(content: str, style: str, take: int) -> str:
    return f"bandai/dataset-2/dataset-2_{content}_{style}_{take:03d}.bvh"


def d1(content: str, style: str, take: int = 1) -> str:
    return f"bandai/dataset-1/dataset-1_{content}_{style}_{take:03d}.bvh"


def d2_split(take: int) -> str:
    return "tune" if take <= 2 else "held-out"


def d1_split(style: str) -> str:
    return "tune" if style in D1_TUNE else "held-out"


def case(name: str, group: str, relation: str, split: str, style: str, b: str, e: str, t: str,
         g: list[str]) -> str:
    takes = ", ".join(f'"{p}"' for p in g)
    return (f'\n[[case]]\nname = "{name}"\ngroup = "{group}"\nrelation = "{relation}"\nsplit = "{split}"\n'
            f'style = "{style}"\nB = "{b}"\nE = "{e}"\nT = "{t}"\nG = [{takes}]\n')


def dataset2() -> list[str]:
    out = []
    # same action and gestures: B, E take k; T the partner take; G every take of the style but k
    for relation, src in (("same", "walk"), ("same", "run"), ("gesture", "wave-both-hands"),
                          ("gesture", "raise-up-both-hands")):
        for style in D2_STYLES:
            for k in TAKES:
                out.append(case(f"d2-{src}-{src}-{style}-{k}", f"dataset-2 {src} -> {src}", relation, d2_split(k),
                                style, d2(src, "normal", k), d2(src, style, k), d2(src, "normal", PARTNER[k]),
                                [d2(src, style, j) for j in TAKES if j != k]))
    # related and other: B, E, T take k; G every take of the target in the style
    for relation, src, dst in (("related", "walk", "walk-turn-left"), ("other", "walk", "run"),
                               ("other", "run", "walk")):
        for style in D2_STYLES:
            for k in TAKES:
                out.append(case(f"d2-{src}-{dst}-{style}-{k}", f"dataset-2 {src} -> {dst}", relation, d2_split(k),
                                style, d2(src, "normal", k), d2(src, style, k), d2(dst, "normal", k),
                                [d2(dst, style, j) for j in TAKES]))
    return out


def dataset1() -> list[str]:
    out = []
    # the walk has two emotional takes: both are E (B is walk normal 001; see the module docstring)
    for relation, dst in (("related", "walk-left"), ("related", "walk-right"), ("related", "walk-back"),
                          ("other", "run"), ("other", "dash")):
        for style in D1_STYLES:
            for k in (1, 2):
                out.append(case(f"d1-walk-{dst}-{style}-{k}", f"dataset-1 walk -> {dst}", relation, d1_split(style),
                                style, d1("walk", "normal"), d1("walk", style, k), d1(dst, "normal"),
                                [d1(dst, style)]))
    for src, dst in (("bye", "byebye"), ("byebye", "bye")):
        for style in D1_STYLES:
            out.append(case(f"d1-{src}-{dst}-{style}", f"dataset-1 {src} -> {dst}", "gesture", d1_split(style),
                            style, d1(src, "normal"), d1(src, style), d1(dst, "normal"), [d1(dst, style)]))
    return out


HEADERS = {
    "bandai-dataset-2.toml": """\
# Bandai Namco Research Motion Dataset, dataset-2: takes 001-004 in 6 emotional styles against normal.
# Written by benchmarks/cases/make_cases.py (the rules, the relations and the split are in its
# docstring); edit that script, not this file. Paths are relative to USDEMO_DATA.
#   same     walk -> walk, run -> run            B, E take k; T take 1<->2, 3<->4; G the style's other 3 takes
#   gesture  wave-both-hands, raise-up-both-hands  the same, onto another take of the gesture
#   related  walk -> walk-turn-left              B, E, T take k; G all 4 takes
#   other    walk -> run, run -> walk            B, E, T take k; G all 4 takes
# split: takes 001-002 tune, 003-004 held-out. {n} cases.
""",
    "bandai-dataset-1.toml": """\
# Bandai Namco Research Motion Dataset, dataset-1: 14 emotional styles against normal, one take of
# each content but the walk (two). Written by benchmarks/cases/make_cases.py (rules in its
# docstring); edit that script, not this file. Paths are relative to USDEMO_DATA.
#   related  walk -> walk-left, walk-right, walk-back   B walk normal 001, E walk <style> 001 and 002
#   other    walk -> run, walk -> dash                   (the same B and E)
#   gesture  bye -> byebye, byebye -> bye                one take each
# G has one take here: no noise floor. split: by style (every other one alphabetically is tune).
# run_normal_001 (24 frames), dash_normal_001 (20) and walk-back_normal_001 (31) are single short
# cycles, so those targets are one cycle long while G is a whole take. {n} cases.
""",
}


def render() -> dict[str, str]:
    bodies = {"bandai-dataset-2.toml": dataset2(), "bandai-dataset-1.toml": dataset1()}
    return {name: HEADERS[name].format(n=len(cases)) + "".join(cases) for name, cases in bodies.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="exit 1 if a shipped file differs from the rules")
    args = p.parse_args(argv)
    stale = []
    for name, text in render().items():
        path = HERE / name
        if args.check:
            if not path.is_file() or path.read_text(encoding="utf-8") != text:
                stale.append(name)
        else:
            tmp = path.with_suffix(".toml.tmp")
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(path)
            print(f"wrote {path} ({text.count('[[case]]')} cases)")
    if stale:
        print(f"stale: {', '.join(stale)}; run python benchmarks/cases/make_cases.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
