"""Write benchmarks/library/bandai.toml: the shared Bandai data as a carry library.

    python benchmarks/library/make_library.py      # USDEMO_DATA names the shared data folder

Every action of dataset-1 and dataset-2 that has emotional takes, in every style the data holds,
each take listed in take order (the k-th emotional take is measured against the k-th neutral one).
Sessions keep the two datasets apart: their "normal" takes are different captures. Paths are
relative to USDEMO_DATA, as in the evaluation case files; the clips are never copied.
"""
from __future__ import annotations

import os
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
NAME = re.compile(r"^(dataset-[12])_(?P<action>[a-z-]+)_(?P<style>[a-z-]+)_(?P<take>\d{3})\.bvh$")


def main() -> int:
    root = Path(os.environ.get("USDEMO_DATA", HERE.parents[2] / "shared" / "data"))
    groups: dict[tuple[str, str, str], list[str]] = {}
    for session in ("dataset-1", "dataset-2"):
        for f in sorted((root / "bandai" / session).glob("*.bvh")):
            m = NAME.match(f.name)
            if m:
                groups.setdefault((session, m["action"], m["style"]), []).append(f"bandai/{session}/{f.name}")
    emotional = {(s, a) for (s, a, st) in groups if st != "normal"}
    lines = ["# The shared Bandai Namco Research Motion Dataset as a carry library (usdemo learn).",
             "# Written by benchmarks/library/make_library.py; edit that script, not this file.",
             "# Paths are relative to USDEMO_DATA. Actions without emotional takes are left out.",
             'neutral = "normal"', ""]
    for (session, action, style), files in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2] != "normal", kv[0][2])):
        if (session, action) not in emotional:
            continue
        lines += ["[[entry]]", f'session = "{session}"', f'action = "{action}"', f'style = "{style}"',
                  "files = [" + ", ".join(f'"{x}"' for x in files) + "]", ""]
    (HERE / "bandai.toml").write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {HERE / 'bandai.toml'}: {sum(1 for l in lines if l == '[[entry]]')} entries")
    return 0


if __name__ == "__main__":
    sys.exit(main())
