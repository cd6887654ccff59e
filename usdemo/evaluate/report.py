"""The evaluation report: ``report.md`` (Markdown tables), ``results.csv`` (every row),
``sigma.csv`` (per-joint sigma of T, G and each O), plots.

report.md, in reading order:
  1. the headline: median share of the gap closed per method, overall and per group;
  2. the same per style (the emotion), one column per method;
  3. plausibility of O beside T: foot skating, bone length deviation of O against T, ground
     penetration, jerk, DTW errors against G, gait period of O against G (medians);
  4. direction agreement: does the emotion change sigma and lean the same way in the source
     and the target action (the data), and does each method's O move them G's way;
  5. the noise floor (take-to-take distance of G) and the ceiling it allows, per group;
  6. every case and method (the CSV has more columns);
  7. errors and warnings.
plots/ (only with matplotlib): ``gap_closed_<group>.png`` per-case bars of the gap closed by
each method, ``gap_closed_by_style.png``, and for each group's median case (see
:func:`median_case`) ``sigma/<case>.png``, per-joint sigma of T, each O and G, and
``filmstrip_<group>.png``, the case drawn by usdemo.preview: T, each estimator's O and G side by
side.

Medians skip NaN (a failed method, a case without a second take of G) and say how many values
they were taken over when some were missing.
"""
from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..atomic import atomic_output
from .cases import RELATIONS, SPLITS
from .runner import COLUMNS, CaseResult, Run


def _finite(values: Iterable[Any]) -> list[float]:
    out = []
    for v in values:
        try:
            f = float(v)
        except (TypeError, ValueError):
            continue
        if math.isfinite(f):
            out.append(f)
    return out


def median(values: Iterable[Any]) -> float:
    v = _finite(values)
    return float(np.median(v)) if v else float("nan")


def _wins(rows: Sequence[dict[str, Any]]) -> str:
    """``k/n``: cases where the method's O is closer to G than T is (gap closed > 0)."""
    vals = _finite(r["gap_closed"] for r in rows)
    return f"{sum(v > 0 for v in vals)}/{len(rows)}"


def _mean(values: Iterable[Any]) -> float:
    v = _finite(values)
    return float(np.mean(v)) if v else float("nan")


def _fmt(x: Any, digits: int = 2) -> str:
    if isinstance(x, str):
        return x.replace("|", "\\|")  # a case name must not split a Markdown table cell
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, float):
        s = f"{x:.{digits}f}"
        return s[1:] if s.startswith("-") and float(s) == 0 else s  # no "-0.00"
    return str(x)


def _table(headers: Sequence[str], rows: Sequence[Sequence[Any]], digits: int = 2) -> str:
    lines = ["| " + " | ".join(headers) + " |",
             "|" + "|".join("---" if i == 0 else "---:" for i in range(len(headers))) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(c, digits) for c in r) + " |")
    return "\n".join(lines)


def _groups(rows: Sequence[dict[str, Any]], key: str) -> list[str]:
    return list(dict.fromkeys(r[key] for r in rows))


def _med_cell(rows: Sequence[dict[str, Any]], col: str) -> str:
    vals = [r[col] for r in rows]
    fin = _finite(vals)
    m = median(vals)
    s = _fmt(m)
    if rows and len(fin) < len(vals):
        s += f" (n={len(fin)}/{len(vals)})"
    return s


def _gap_table(rows: Sequence[dict[str, Any]], methods: Sequence[str],
               columns: Sequence[tuple[str, Any]]) -> str:
    """Median share of the gap closed per method and column (a label and a row predicate), then the
    ceiling, the noise floor and d(T, G) of each column (from the identity rows: one per case)."""
    def cells(pred, method, col):
        return _med_cell([r for r in rows if r["method"] == method and pred(r)], col)
    head = ["method", *(label for label, _ in columns), "cases closer to G than T"]
    body = [[m, *(cells(pred, m, "gap_closed") for _, pred in columns),
             _wins([r for r in rows if r["method"] == m and any(pred(r) for _, pred in columns)])]
            for m in methods]
    for label, col in (("(ceiling: a second take of G)", "ceiling"), ("(noise floor d(G,G'), a distance)", "floor"),
                       ("(d(T,G), a distance)", "d_TG")):
        body.append([label, *(cells(pred, "identity", col) for _, pred in columns), ""])
    return _table(head, body)


def summary_markdown(run: Run, *, title: str = "usdemo evaluation", command: str | None = None,
                     case_file: str | None = None, plots: bool = False) -> str:
    rows = run.rows
    methods = run.methods
    groups = _groups(rows, "group")
    styles = _groups(rows, "style")
    out = io.StringIO()
    w = out.write
    w(f"# {title}\n\n")
    w(f"usdemo {__version__}; {len(run.results)} cases; methods: {', '.join(methods)}")
    if run.estimator_info:
        w(" (" + "; ".join(f"{n}: {d}" for n, d in run.estimator_info.items()) + ")")
    w(f"; every estimator's output through the feet stage, --feet {run.feet}")
    if case_file:
        w(f"; cases from `{case_file}`")
    w(".\n")
    if command:
        w(f"\nCommand: `{command}`\n")
    w("\nShare of the gap closed = 1 - d(O, G) / d(T, G): 0 = no better than the unchanged target T, "
      "1 = matches the capture G, negative = further from G than T. d is the style distance of "
      "usdemo.metrics.distance (sigma, axis box, mean posture, trunk lean; 1 = a clearly visible "
      "difference). The ceiling is what a second real take of G reaches (1 - floor / d(T, G)).\n")

    w("\n## Median share of the gap closed\n\n")
    w("One column per relation of the source action (B, E) to the target action (T, G); below, one "
      "table per relation with a column per group. The last rows are what a second real take of G "
      "reaches (the ceiling) and, as distances, the take-to-take noise floor d(G, G') and the gap "
      "d(T, G) itself.\n\n")
    relations = [r for r in RELATIONS if any(x["relation"] == r for x in rows)]
    w(_gap_table(rows, methods, [("all cases", lambda r: True)]
                 + [(RELATIONS[rel], lambda r, rel=rel: r["relation"] == rel) for rel in relations]) + "\n")
    splits = [s for s in SPLITS if any(x["split"] == s for x in rows)]
    if splits:
        w("\n### Per split\n\n")
        w("Defaults are chosen on the tune cases and reported on the held-out ones "
          "(benchmarks/cases/make_cases.py says which is which).\n\n")
        cols = [(f"{RELATIONS[rel]}: {sp}", lambda r, rel=rel, sp=sp: r["relation"] == rel and r["split"] == sp)
                for rel in relations for sp in splits
                if any(x["relation"] == rel and x["split"] == sp for x in rows)]
        w(_gap_table(rows, methods, cols) + "\n")
    for rel in relations:
        rr = [r for r in rows if r["relation"] == rel]
        n = len({r["case"] for r in rr})
        per_split = ", ".join(f"{sp} {len({r['case'] for r in rr if r['split'] == sp})}" for sp in splits
                              if any(r["split"] == sp for r in rr))
        w(f"\n### {RELATIONS[rel]}: {n} case{'' if n == 1 else 's'}" + (f" ({per_split})" if per_split else "") + "\n\n")
        w(_gap_table(rr, methods, [("all", lambda r: True)]
                     + [(g, lambda r, g=g: r["group"] == g) for g in _groups(rr, "group")]) + "\n")

    w("\n## Median share of the gap closed, per style\n\n")
    head = ["style", "cases"] + methods + ["ceiling"]
    body = []
    for s in styles:
        srows = [r for r in rows if r["style"] == s]
        n = len({r["case"] for r in srows})
        body.append([s or "(none)", str(n)] + [_med_cell([r for r in srows if r["method"] == m], "gap_closed")
                                               for m in methods]
                    + [_med_cell([r for r in srows if r["method"] == "identity"], "ceiling")])
    w(_table(head, body) + "\n")

    w("\n## Plausibility and timing (medians over cases)\n\n")
    w("Skating: median horizontal speed of feet in ground contact (m/s); bone dev.: mean |bone length "
      "of O - bone length of T| (m); penetration: mean depth of the lowest foot below the ground (m); "
      "lowest foot: median height of the lowest foot joint above the ground (m; large = floating); "
      "jerk in m/s³; DTW errors of O against G's first take after time alignment (floor: G's second "
      "take against its first); period: gait cycle "
      "(s), G's beside.\n\n")
    head = ["method", "skating O", "skating T", "bone dev. O vs T", "penetration O", "lowest foot O",
            "lowest foot T", "jerk O", "jerk T",
            "DTW pos. err (m)", "DTW rot. err (deg)", "DTW floor (m, deg)", "period O", "period G", "d(O,G)"]
    body = []
    for m in methods:
        mr = [r for r in rows if r["method"] == m]
        cells = [_fmt(median(r[c] for r in mr), 3 if c.startswith(("skating", "bone", "pen", "lowest", "dtw_pos"))
                      else 2)
                 for c in ("skating_O_mps", "skating_T_mps", "bone_dev_O_vs_T_m", "penetration_O_m",
                           "lowest_foot_O_m", "lowest_foot_T_m", "jerk_O_mps3", "jerk_T_mps3", "dtw_pos_err_m",
                           "dtw_rot_err_deg")]
        cells.append(f"{_fmt(median(r['dtw_pos_err_floor_m'] for r in mr), 3)}, "
                     f"{_fmt(median(r['dtw_rot_err_floor_deg'] for r in mr))}")
        cells += [_fmt(median(r[c] for r in mr)) for c in ("period_O_s", "period_G_s", "d_OG")]
        body.append([m] + cells)
    w(_table(head, body) + "\n")

    w("\n## Distance terms (medians): which statistic moved\n\n")
    head = ["method", "d(O,G)", "sigma", "box", "posture", "lean", "lean O (deg)", "lean G (deg)"]
    body = []
    for m in methods:
        mr = [r for r in rows if r["method"] == m]
        body.append([m] + [median(r[c] for r in mr) for c in
                           ("d_OG", "sigma_term", "box_term", "posture_term", "lean_term", "lean_O_deg",
                            "lean_G_deg")])
    w(_table(head, body) + "\n")

    w("\n## Does the emotion move things the same way in both actions?\n\n")
    w("Per-joint sigma: the share of joints where the emotion's change in the source action "
      "(sigma_E / sigma_B) has the sign of its change in the target action (sigma_G / sigma_T) — "
      "a property of the data: near 0.5, the source action's change says nothing about the "
      "target's. Then the same share for each method's O (sigma_O / sigma_T). Lean: the share of "
      "cases where the lean moves the way G's does. Means over cases.\n\n")
    head = ["group", "data: sigma", "data: lean"] + [f"{m}: sigma" for m in methods if m != "identity"] \
        + [f"{m}: lean" for m in methods if m != "identity"]
    body = []
    for g in groups + ["all cases"]:
        gr = [r for r in rows if g == "all cases" or r["group"] == g]
        ident = [r for r in gr if r["method"] == "identity"]
        line = [g or "(none)", _mean(r["sigma_dir_data"] for r in ident), _mean(r["lean_dir_data"] for r in ident)]
        line += [_mean(r["sigma_dir_O"] for r in gr if r["method"] == m) for m in methods if m != "identity"]
        line += [_mean(r["lean_dir_O"] for r in gr if r["method"] == m) for m in methods if m != "identity"]
        body.append(line)
    w(_table(head, body) + "\n")

    w("\n## Noise floor per group\n\n")
    head = ["group", "relation", "cases", "d(T,G)", "floor d(G,G')", "ceiling"]
    body = []
    for g in groups:
        gr = [r for r in rows if r["group"] == g and r["method"] == "identity"]
        rel = ", ".join(dict.fromkeys(RELATIONS[r["relation"]] for r in gr))
        body.append([g or "(none)", rel, str(len(gr)), _med_cell(gr, "d_TG"), _med_cell(gr, "floor"),
                     _med_cell(gr, "ceiling")])
    w(_table(head, body) + "\n")

    w("\n## Every case\n\n")
    head = ["case", "relation", "split", "method", "gap closed", "d(O,G)", "d(T,G)", "floor", "skating O",
            "bone dev. O", "DTW pos.", "s"]
    body = [[r["case"], r["relation"], r["split"] or "–", r["method"], r["gap_closed"], r["d_OG"], r["d_TG"], r["floor"], r["skating_O_mps"],
             r["bone_dev_O_vs_T_m"], r["dtw_pos_err_m"], r["seconds"]] for r in rows]
    w(_table(head, body) + "\n")

    errors = [r for r in rows if r["error"]]
    warned = [r for r in rows if r["warnings"]]
    if errors or warned or run.read_warnings:
        w("\n## Errors and warnings\n\n")
        for r in errors:
            w(f"- error: {r['case']} / {r['method']}: {r['error']}\n")
        for msg in sorted({r["warnings"] for r in warned}):
            n = sum(1 for r in warned if r["warnings"] == msg)
            w(f"- warning ({n} rows): {msg}\n")
        for msg in run.read_warnings:
            w(f"- reading: {msg}\n")
    if plots:
        w("\n## Plots\n\n")
        stems = _group_stems(groups)
        for g in groups:
            w(f"![gap closed, {g}](plots/{stems[g]}.png)\n\n")
        w(f"![gap closed by style](plots/{BY_STYLE}.png)\n\n")
        w("Per-joint sigma of T, O and G for each group's median case: `plots/sigma/<case>.png` (every "
          "case's values: sigma.csv).\n")
        w("\n### Filmstrips: each group's median case\n\n")
        w("T, each estimator's O and G's first take side by side (`usdemo preview`), for the case whose "
          "median share of the gap closed over the estimators is the group's median.\n\n")
        film = _film_stems(groups)
        for g in groups:
            c = median_case(rows, g, run.estimators)
            if c is not None:
                w(f"**{_fmt(g)}**: `{c}`\n\n![{_fmt(g)}: {c}](plots/{film[g]}.png)\n\n")
    w(f"\nTotal time: {run.seconds:.1f} s.\n")
    return out.getvalue()


def rows_csv(rows: Sequence[dict[str, Any]]) -> str:
    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
    wr.writeheader()
    for r in rows:
        wr.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def sigma_csv(run: Run) -> str:
    """Per-joint sigma (rad/s) of T, G (mean of takes) and each method's O: one row per (case, joint)."""
    labels = ["T", "G", *run.methods]
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(["case", "joint"] + [f"sigma_{k}_radps" for k in labels])
    for res in run.results:
        for j, name in enumerate(res.joints):
            vals = []
            for k in labels:
                v = res.sigma.get(k)
                vals.append(f"{v[j]:.6g}" if v is not None and len(v) == len(res.joints) else "nan")
            wr.writerow([res.case.name, name, *vals])
    return buf.getvalue()


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "all"


def _stems(names: Iterable[str], prefix: str = "", taken: Iterable[str] = ()) -> dict[str, str]:
    """A distinct file stem per name: the slug of ``prefix + name``, with ``-2``, ``-3``, ...
    where two slugs (or one and a ``taken`` stem) would be one file, case-insensitively
    ("walk/run" and "walk run" are both "walk_run")."""
    used = {t.lower() for t in taken}
    out = {}
    for n in names:
        base = stem = _slug(prefix + n)
        k = 2
        while stem.lower() in used:
            stem, k = f"{base}-{k}", k + 1
        used.add(stem.lower())
        out[n] = stem
    return out


BY_STYLE = "gap_closed_by_style"


def _group_stems(groups: Iterable[str]) -> dict[str, str]:
    return _stems(groups, "gap_closed_", taken=(BY_STYLE,))


def _film_stems(groups: Iterable[str]) -> dict[str, str]:
    return _stems(groups, "filmstrip_")


def median_case(rows: Sequence[dict[str, Any]], group: str, estimators: Sequence[str]) -> str | None:
    """The group's median case: the lower median, over its cases, of each case's median share of
    the gap closed by the estimators (timing-only when none ran); refused runs are skipped, and
    cases every estimator refused. None if no case has a value."""
    methods = list(estimators) or ["timing-only"]
    scores = []
    for case in _groups([r for r in rows if r["group"] == group], "case"):
        m = median(r["gap_closed"] for r in rows if r["case"] == case and r["method"] in methods)
        if math.isfinite(m):
            scores.append((m, case))
    if not scores:
        return None
    scores.sort()
    return scores[(len(scores) - 1) // 2][1]


def _write_text(path: Path, text: str, force: bool) -> None:
    with atomic_output(path, force=force) as tmp:
        tmp.write_text(text, encoding="utf-8")


REPORT_FILES = ("report.md", "results.csv", "sigma.csv")


def write_report(run: Run, out_dir: str | os.PathLike, *, force: bool = False, plots: bool = True,
                 command: str | None = None, case_file: str | None = None) -> list[Path]:
    """Write report.md, results.csv, sigma.csv and (if ``plots`` and matplotlib is there) plots/; the paths written."""
    out = Path(out_dir)
    written: list[Path] = []
    if plots:
        written += write_plots(run, out / "plots", force=force)
    md = summary_markdown(run, command=command, case_file=case_file, plots=bool(written))
    _write_text(out / "results.csv", rows_csv(run.rows), force)
    _write_text(out / "sigma.csv", sigma_csv(run), force)
    _write_text(out / "report.md", md, force)
    return [out / "report.md", out / "results.csv", out / "sigma.csv", *written]


def write_plots(run: Run, out: Path, *, force: bool = False) -> list[Path]:
    """Bar charts of the gap closed and per-joint sigma plots; [] (nothing drawn) without matplotlib."""
    from ..preview import MissingMatplotlib, _pyplot
    try:
        plt = _pyplot()
    except MissingMatplotlib:
        return []
    written = []
    rows = run.rows
    methods = [m for m in run.methods if m != "identity"]  # identity is 0 by definition: the axis line
    colours = plt.get_cmap("tab10")
    group_stems = _group_stems(_groups(rows, "group"))
    for g, stem in group_stems.items():
        cases = _groups([r for r in rows if r["group"] == g], "case")
        fig, ax = plt.subplots(figsize=(max(6.0, 0.35 * len(cases) * len(methods) / 2 + 2), 4.0))
        width = 0.8 / max(1, len(methods))
        x = np.arange(len(cases))
        for k, m in enumerate(methods):
            vals = [next((r["gap_closed"] for r in rows if r["case"] == c and r["method"] == m), np.nan)
                    for c in cases]
            ax.bar(x + (k - (len(methods) - 1) / 2) * width, vals, width, label=m, color=colours((k + 1) % 10))
        ceil = [next((r["ceiling"] for r in rows if r["case"] == c and r["method"] == "identity"), np.nan)
                for c in cases]
        ax.scatter(x, ceil, marker="_", s=200, color="black", label="ceiling (second take of G)", zorder=3)
        ax.axhline(0.0, color="#444444", linewidth=0.8, label="identity (O = T) = 0")
        ax.set_xticks(x)
        ax.set_xticklabels(cases, rotation=60, ha="right", fontsize=7)
        ax.set_ylabel("share of the gap closed")
        ax.set_title(f"{g}: 1 - d(O,G)/d(T,G) per case", fontsize=10)
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        written.append(_save(fig, plt, out / f"{stem}.png", force))
    styles = _groups(rows, "style")
    fig, ax = plt.subplots(figsize=(max(6.0, 0.6 * len(styles) * len(methods) / 2 + 2), 4.0))
    width = 0.8 / max(1, len(methods))
    x = np.arange(len(styles))
    for k, m in enumerate(methods):
        vals = [median(r["gap_closed"] for r in rows if r["style"] == s and r["method"] == m) for s in styles]
        ax.bar(x + (k - (len(methods) - 1) / 2) * width, vals, width, label=m, color=colours((k + 1) % 10))
    ax.axhline(0.0, color="#444444", linewidth=0.8, label="identity (O = T) = 0")
    ax.set_xticks(x)
    ax.set_xticklabels([s or "(none)" for s in styles], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("median share of the gap closed")
    ax.set_title("median share of the gap closed per style (all groups)", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    written.append(_save(fig, plt, out / f"{BY_STYLE}.png", force))
    # per-joint sigma for each group's median case (every case's values are in sigma.csv: a plot
    # per case was most of the run's time, 336 plots for 336 cases)
    case_stems = _stems(res.case.name for res in run.results)
    medians = {median_case(rows, g, run.estimators) for g in _groups(rows, "group")}
    for res in run.results:
        if res.case.name in medians:
            written.append(sigma_plot(res, plt, out / "sigma" / f"{case_stems[res.case.name]}.png", force))
    written += write_filmstrips(run, out, force=force)
    return written


def write_filmstrips(run: Run, out: Path, *, force: bool = False, frames: int = 6) -> list[Path]:
    """One filmstrip per group (``filmstrip_<group>.png``) of its :func:`median_case`: T, each
    estimator's O (made again from the run's clips) and G's first take; the paths written."""
    from .. import preview
    rows = run.rows
    by_name = {res.case.name: res.case for res in run.results}
    written = []
    for g, stem in _film_stems(_groups(rows, "group")).items():
        name = median_case(rows, g, run.estimators)
        if name is None:
            continue
        case = by_name[name]
        gap = {r["method"]: r["gap_closed"] for r in rows if r["case"] == name}
        clips, labels = [], []
        for label, clip in run.outputs(case):
            if label == "T":
                text = f"{case.name}: T (target) {case.T.name}"
            elif label == "G":
                text = f"G (capture): {case.G[0].name}" + (f", take 1 of {len(case.G)}" if len(case.G) > 1 else "")
            else:
                text = f"O: {label}, gap closed {_fmt(gap.get(label, float('nan')))}"
            clips.append(clip)
            labels.append(text)
        path = out / f"{stem}.png"
        preview.filmstrip(clips, labels, path, frames=frames, force=force)
        written.append(path)
    return written


def sigma_plot(res: CaseResult, plt: Any, path: Path, force: bool) -> Path:
    """Per-joint sigma (rad/s) of T, each method's O and G, for the joints that have one."""
    keep = [i for i, _ in enumerate(res.joints)
            if any(np.isfinite(v[i]) and v[i] > 0 for v in res.sigma.values() if len(v) == len(res.joints))]
    names = [res.joints[i] for i in keep]
    labels = [k for k in res.sigma if k != "identity"]  # identity's O is T
    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * len(names) + 2), 3.8))
    x = np.arange(len(names))
    width = 0.8 / max(1, len(labels))
    cmap = plt.get_cmap("tab10")
    for k, lab in enumerate(labels):
        vals = res.sigma[lab]
        if len(vals) != len(res.joints):
            continue
        colour = "#999999" if lab == "T" else "black" if lab == "G" else cmap((k + 1) % 10)
        ax.bar(x + (k - (len(labels) - 1) / 2) * width, vals[keep], width,
               label={"T": "T (target)", "G": "G (capture, mean of takes)"}.get(lab, f"O: {lab}"), color=colour)
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("sigma (rad/s)")
    ax.set_title(f"{res.case.name}: per-joint sigma", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, plt, path, force)


def _save(fig: Any, plt: Any, path: Path, force: bool) -> Path:
    try:
        with atomic_output(path, force=force) as tmp:
            fig.savefig(tmp, format="png", dpi=90)
    finally:
        plt.close(fig)
    return path
