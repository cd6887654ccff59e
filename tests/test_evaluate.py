"""usdemo evaluate: case files, the runner, the report, the command (synthetic and real data)."""
from __future__ import annotations

import csv
import math
import warnings
from pathlib import Path

import pytest

import usdemo
from usdemo import api, samples
from usdemo.cli import main
from usdemo.errors import InputError, UsdemoError, UsdemoWarning
from usdemo.evaluate import cases as case_mod
from usdemo.evaluate import report, runner
from usdemo.records import EstimatorSpec
from usdemo.testing import registered_plugin

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def synth(tmp_path):
    """A data root holding sample clips as UsdSkel layers: B, E, T and two takes of G."""
    root = tmp_path / "data"
    clips = {
        "walk.usda": samples.neutral_walk(),
        "tired_walk.usda": samples.tired_walk(),
        "run.usda": samples.neutral_run(),
        # the "captured" tired run: leaning, smaller, slower (two takes that differ a little)
        "tired_run_1.usda": samples.neutral_run(lean=16.0, head_drop=12.0, amplitude=0.75, cadence=1.1),
        "tired_run_2.usda": samples.neutral_run(lean=15.0, head_drop=13.0, amplitude=0.78, cadence=1.05),
    }
    for name, clip in clips.items():
        api.write_clip(clip, root / name)
    return root


def _case_file(path: Path, root: Path, n: int = 2, extra: str = "", relations: tuple[str, ...] = ("other",)) -> Path:
    body = [f'data_root = "{root.as_posix()}"\n']
    for k in range(n):
        body.append(f'''
[[case]]
name = "synthetic-{k}"
group = "samples walk -> run"
relation = "{relations[k % len(relations)]}"
split = "{'tune' if k % 2 == 0 else 'held-out'}"
style = "{'tired' if k % 2 == 0 else 'weary'}"
B = "walk.usda"
E = "tired_walk.usda"
T = "run.usda"
G = ["tired_run_1.usda", "tired_run_2.usda"]
{extra}''')
    path.write_text("".join(body), encoding="utf-8")
    return path


def test_case_file_is_parsed_and_resolved(tmp_path, synth):
    cases = case_mod.load_cases(_case_file(tmp_path / "c.toml", synth))
    assert [c.name for c in cases] == ["synthetic-0", "synthetic-1"]
    c = cases[0]
    assert c.B == synth / "walk.usda" and c.G == (synth / "tired_run_1.usda", synth / "tired_run_2.usda")
    assert c.intensity == 1.0 and c.style == "tired" and c.source.endswith(":3")


def test_case_paths_are_relative_to_usdemo_data(tmp_path, synth, monkeypatch):
    f = tmp_path / "c.toml"
    f.write_text('[[case]]\nname = "x"\nrelation = "other"\nB = "walk.usda"\nE = "tired_walk.usda"\nT = "run.usda"\n'
                 'G = "tired_run_1.usda"\n', encoding="utf-8")
    monkeypatch.delenv("USDEMO_DATA", raising=False)
    with pytest.raises(InputError, match="USDEMO_DATA is not set") as err:
        case_mod.load_cases(f)
    assert err.value.path == str(f)
    monkeypatch.setenv("USDEMO_DATA", str(synth))
    (c,) = case_mod.load_cases(f)
    assert c.T == synth / "run.usda" and c.G == (synth / "tired_run_1.usda",)


@pytest.mark.parametrize("text, line, message", [
    ('[[case]]\nname = "x"\nB = "walk.usda"\nE = "tired_walk.usda"\nT = "run.usda"\n', 1, "has no G path"),
    ('\n\n[[case]]\nname = "x"\nB = "walk.usda"\nE = "nope.usda"\nT = "run.usda"\nG = "run.usda"\n', 3,
     "E file .*nope.usda does not exist"),
    ('[[case]]\nname = "x"\nB = "walk.usda"\nE = "walk.usda"\nT = "run.usda"\nG = "run.usda"\nspeed = 2\n', 1,
     "unknown key"),
    ('[[case]]\nname = "x"\nB = "walk.usda"\nE = "walk.usda"\nT = "run.usda"\nG = "run.usda"\n'
     '[[case]]\nname = "x"\nB = "walk.usda"\nE = "walk.usda"\nT = "run.usda"\nG = "run.usda"\n', 7, "used twice"),
    ('[[case]]\nname = "x"\nB = "walk.usda"\nE = 3\nT = "run.usda"\nG = "run.usda"\n', 1, "E must be a path"),
    ('[[case]]\nname = "x"\nB = "walk.usda"\nE = "walk.usda"\nT = "run.usda"\nG = "run.usda"\n'
     'params = { k = 1 }\n', 1, "table of tables"),
    ('[[case]]\nname = "x"\nB = "walk.usda"\nE = "walk.usda"\nT = "run.usda"\nG = "run.usda"\n'
     'intensity = inf\n', 1, "intensity must be a finite number, got inf"),  # was a 'refused' row per estimator
    ('\n[[case]]\nname = "x"\nB = "walk.usda"\nE = "walk.usda"\nT = "run.usda"\nG = "run.usda"\n'
     'relation = "cousin"\n', 2, "case 'x' has relation 'cousin'; expected relation = one of 'same', 'related', "
     "'gesture', 'other'"),
    ('[[case]]\nname = "x"\nB = "walk.usda"\nE = "walk.usda"\nT = "run.usda"\nG = "run.usda"\n'
     'relation = ["same"]\n', 1, "has relation \\['same'\\]; expected"),
    ('[[case]]\nname = "x"\nB = "walk.usda"\nE = "walk.usda"\nT = "run.usda"\nG = "run.usda"\n'
     'split = "test"\n', 1, "case 'x' has split 'test'; expected one of 'tune', 'held-out'"),
])
def test_case_file_errors_name_the_line(tmp_path, synth, text, line, message):
    f = tmp_path / "bad.toml"
    # (the relation every case needs comes from [defaults], after the cases so lines do not move)
    f.write_text(f'data_root = "{synth.as_posix()}"\n' + text + '\n[defaults]\nrelation = "other"\n',
                 encoding="utf-8")
    with pytest.raises(InputError, match=message) as err:
        case_mod.load_cases(f)
    assert err.value.path == str(f) and err.value.line == line + 1


def test_a_case_without_a_relation_names_its_line(tmp_path, synth):
    f = tmp_path / "bad.toml"
    f.write_text(f'data_root = "{synth.as_posix()}"\n\n[[case]]\nname = "x"\nB = "walk.usda"\nE = "walk.usda"\n'
                 'T = "run.usda"\nG = "run.usda"\n', encoding="utf-8")
    with pytest.raises(InputError, match="case 'x' has no relation; expected relation = one of") as err:
        case_mod.load_cases(f)
    assert err.value.line == 3
    assert str(err.value).startswith(f"{f}:3: ")


def test_relation_and_split_are_read_and_default(tmp_path, synth):
    f = tmp_path / "c.toml"
    f.write_text(f'data_root = "{synth.as_posix()}"\n[defaults]\nrelation = "same"\n'
                 '[[case]]\nname = "a"\nB = "walk.usda"\nE = "walk.usda"\nT = "run.usda"\nG = "run.usda"\n'
                 '[[case]]\nname = "b"\nrelation = "gesture"\nsplit = "held-out"\nB = "walk.usda"\n'
                 'E = "walk.usda"\nT = "run.usda"\nG = "run.usda"\n', encoding="utf-8")
    a, b = case_mod.load_cases(f)
    assert (a.relation, a.split) == ("same", "") and (b.relation, b.split) == ("gesture", "held-out")


def test_invalid_toml_gives_line_and_column(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[[case]]\nname = "x\n', encoding="utf-8")
    with pytest.raises(InputError, match="not valid TOML") as err:
        case_mod.load_cases(f)
    assert err.value.line == 2 and err.value.column is not None


def test_subset_spreads_over_groups_and_styles():
    def c(g, s, k):
        return case_mod.Case(name=f"{g}{s}{k}", style=s, group=g, B=Path("b"), E=Path("e"), T=Path("t"),
                             G=(Path("g"),))
    cases = [c(g, s, k) for g in "AB" for s in "xyz" for k in range(3)]
    picked = case_mod.subset(cases, 4)
    assert [p.name for p in picked] == ["Ax0", "Bx0", "Ay0", "By0"]
    assert case_mod.subset(cases, 100) == cases


def test_subset_covers_every_relation_first():
    def c(rel, g, s, k):
        return case_mod.Case(name=f"{rel}{g}{s}{k}", style=s, group=g, relation=rel, B=Path("b"), E=Path("e"),
                             T=Path("t"), G=(Path("g"),))
    # file order puts every 'other' case first: a plain head of the list would hold no other relation
    cases = [c(rel, g, s, k) for rel in ("other", "same", "gesture", "related") for g in "AB" for s in "xy"
             for k in range(2)]
    picked = case_mod.subset(cases, 4)
    assert [p.relation for p in picked] == ["other", "same", "gesture", "related"]
    assert [p.name for p in case_mod.subset(cases, 8)][4:] == ["otherBx0", "sameBx0", "gestureBx0", "relatedBx0"]
    assert case_mod.relations_of(cases) == ["same", "related", "gesture", "other"]


def test_runner_rows_baselines_and_estimator(tmp_path, synth):
    cases = case_mod.load_cases(_case_file(tmp_path / "c.toml", synth, n=1))
    run = runner.run_cases(cases, ["variance-bbox"])
    rows = {r["method"]: r for r in run.rows}
    assert list(rows) == ["identity", "timing-only", "variance-bbox"]
    ident = rows["identity"]
    assert ident["gap_closed"] == 0.0 and ident["d_OG"] == pytest.approx(ident["d_TG"])
    assert ident["bone_dev_O_vs_T_m"] == pytest.approx(0.0, abs=1e-9)
    assert ident["skating_O_mps"] == pytest.approx(ident["skating_T_mps"])
    # the floor is the distance between the two takes; the ceiling follows from it
    assert ident["floor"] > 0 and ident["ceiling"] == pytest.approx(1 - ident["floor"] / ident["d_TG"])
    timing_row = rows["timing-only"]
    t = samples.neutral_run()
    n_o = round(samples.tired_walk().n_frames / samples.neutral_walk().n_frames * t.n_frames)
    assert timing_row["duration_O_s"] == pytest.approx((n_o - 1) / t.fps)
    est = rows["variance-bbox"]
    assert est["error"] == "" and math.isfinite(est["gap_closed"]) and math.isfinite(est["dtw_pos_err_m"])
    # the sample tired walk leans forward more than the neutral one: the estimator must lean T forward
    assert est["lean_O_deg"] > ident["lean_O_deg"]
    assert set(run.results[0].sigma) >= {"T", "G", "identity", "timing-only", "variance-bbox"}
    # in the samples the emotion acts alike on walk and run (smaller, slower, leaning): the
    # direction agreement of the data is high, and identity has no direction of its own
    assert ident["sigma_dir_data"] > 0.7 and ident["lean_dir_data"] == 1.0
    assert math.isnan(ident["sigma_dir_O"]) and math.isnan(ident["lean_dir_O"])
    assert est["lean_dir_O"] == 1.0 and 0.0 <= est["sigma_dir_O"] <= 1.0


def _raising_plugin(name: str, exc: Exception):
    """A plugin whose estimator ``name`` raises ``exc`` on every estimate."""
    def estimate(neutral, emotional, params):
        raise exc

    class Plugin:
        @usdemo.hookimpl
        def usdemo_estimators(self):
            return [EstimatorSpec(name=name, description="raises", estimate=estimate,
                                  apply=lambda c, t, i, p: t)]
    return Plugin()


def test_a_failing_estimator_is_a_row_not_a_crash(tmp_path, synth, capsys):
    f = _case_file(tmp_path / "c.toml", synth, n=1)
    with registered_plugin(_raising_plugin("broken", ValueError("this estimator always fails")), "broken-plugin"):
        code = main(["evaluate", str(f), "--estimator", "broken", "-o", str(tmp_path / "rep"), "--no-plots"])
    assert code == 1
    err = capsys.readouterr().err
    assert "1 (case, estimator) runs crashed" in err
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "error: synthetic-0 / broken: crashed: ValueError: this estimator always fails" in md


def test_a_refusing_estimator_is_reported_but_not_an_error(tmp_path, synth, capsys):
    f = _case_file(tmp_path / "c.toml", synth, n=1)
    with registered_plugin(_raising_plugin("picky", UsdemoError("clip is not periodic")), "picky-plugin"):
        code = main(["evaluate", str(f), "--estimator", "picky", "-o", str(tmp_path / "rep"), "--no-plots"])
    assert code == 0
    assert "refused 1 (case, estimator) runs" in capsys.readouterr().err
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "synthetic-0 / picky: refused: clip is not periodic" in md
    assert "| picky | – (n=0/1) |" in md


def test_evaluate_command_writes_report_csv_and_plots(tmp_path, synth, capsys):
    f = _case_file(tmp_path / "c.toml", synth, n=2)
    out = tmp_path / "rep"
    code = main(["evaluate", str(f), "--estimator", "variance-bbox", "-o", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "## Median share of the gap closed" in printed and "variance-bbox" in printed
    md = (out / "report.md").read_text()
    for heading in ("per style", "Plausibility and timing", "Noise floor per group", "Every case"):
        assert heading in md
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * 3 and list(rows[0]) == list(runner.COLUMNS)
    assert {r["method"] for r in rows} == {"identity", "timing-only", "variance-bbox"}
    with open(out / "sigma.csv", newline="") as fh:
        sig = list(csv.DictReader(fh))
    assert len(sig) == 2 * samples.neutral_run().n_joints
    assert list(sig[0])[2:] == ["sigma_T_radps", "sigma_G_radps", "sigma_identity_radps",
                                "sigma_timing-only_radps", "sigma_variance-bbox_radps"]
    assert all(r["sigma_identity_radps"] == r["sigma_T_radps"] for r in sig)
    assert (out / "plots" / "gap_closed_samples_walk_-_run.png").stat().st_size > 1000
    assert (out / "plots" / "gap_closed_by_style.png").is_file()
    # one filmstrip and one sigma plot per group, of its median case, listed in the report
    film = out / "plots" / "filmstrip_samples_walk_-_run.png"
    assert film.stat().st_size > 10000
    median = report.median_case(runner_rows(out), "samples walk -> run", ["variance-bbox"])
    assert [p.name for p in (out / "plots" / "sigma").iterdir()] == [f"{median}.png"]
    assert f"**samples walk -> run**: `{median}`" in md and "plots/filmstrip_samples_walk_-_run.png" in md
    # a second run refuses to overwrite the report without --force
    assert main(["evaluate", str(f), "--estimator", "variance-bbox", "-o", str(out)]) == 1
    assert "exists; pass --force" in capsys.readouterr().err
    assert main(["evaluate", str(f), "--estimator", "variance-bbox", "-o", str(out), "--force",
                 "--no-plots", "--subset", "1"]) == 0


def test_report_has_a_table_per_relation_and_split(tmp_path, synth, capsys):
    f = _case_file(tmp_path / "c.toml", synth, n=3, relations=("same", "gesture"))
    out = tmp_path / "rep"
    assert main(["evaluate", str(f), "--estimator", "variance-bbox", "-o", str(out), "--no-plots", "--no-dtw"]) == 0
    printed = capsys.readouterr().out
    md = (out / "report.md").read_text()
    assert printed.split("\n\n3 cases in ")[0].strip() in md  # what is printed is the report's headline section
    head = md.split("## Median share of the gap closed\n")[1].split("\n## ")[0]
    assert "| method | all cases | same action | gesture | cases closer to G than T |" in head
    assert "| method | same action: tune | gesture: held-out |" in head  # cases 0, 2 same/tune; 1 gesture/held-out
    assert "### same action: 2 cases (tune 2)" in head and "### gesture: 1 case (held-out 1)" in head
    with open(out / "results.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["method"] == "variance-bbox"]
    by_rel = {rel: sorted(float(r["gap_closed"]) for r in rows if r["relation"] == rel) for rel in ("same", "gesture")}
    same_median = f"{(by_rel['same'][0] + by_rel['same'][1]) / 2:.2f}"
    assert f"| variance-bbox | {report._fmt(float(same_median))} |" in head.split("### same action")[1]
    ceiling = head.split("### gesture")[1].split("(ceiling: a second take of G) | ")[1].split(" |")[0]
    assert float(ceiling) > 0


def test_filters_that_leave_no_case_fail_before_running(tmp_path, synth, capsys):
    f = _case_file(tmp_path / "c.toml", synth, n=2)
    assert main(["evaluate", str(f), "--relation", "same", "-o", str(tmp_path / "rep")]) == 1
    assert f"no case of {f} is left after --relation same" in capsys.readouterr().err
    assert not (tmp_path / "rep").exists()
    with pytest.raises(SystemExit) as exc:  # an unknown relation is a usage error
        main(["evaluate", str(f), "--relation", "bogus", "-o", str(tmp_path / "rep")])
    assert exc.value.code == 2 and "invalid relation 'bogus' (choose from same, related, gesture, other)" in \
        capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", str(f), "--split", "test", "-o", str(tmp_path / "rep")])
    assert exc.value.code == 2 and "invalid split 'test' (choose from tune, held-out)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    helptext = " ".join(capsys.readouterr().out.split())
    assert f"relation (repeatable): {', '.join(case_mod.RELATIONS)}" in helptext


def runner_rows(out: Path) -> list[dict]:
    """results.csv as rows with numbers (what report.median_case reads)."""
    with open(out / "results.csv", newline="") as fh:
        return [{**r, "gap_closed": float(r["gap_closed"])} for r in csv.DictReader(fh)]


def test_median_case_is_the_lower_median_over_the_estimators():
    def row(case, method, gap, group="g"):
        return {"case": case, "group": group, "method": method, "gap_closed": gap}
    nan = float("nan")
    rows = [row("a", "e1", 0.9), row("a", "e2", 0.1),     # median 0.5
            row("b", "e1", -0.2), row("b", "e2", 0.0),    # -0.1
            row("c", "e1", 0.2), row("c", "e2", nan),     # 0.2 (the refusal skipped)
            row("d", "e1", nan), row("d", "e2", nan),     # every estimator refused: not ranked
            row("x", "e1", 5.0, group="other"),
            row("a", "timing-only", 3.0), row("b", "timing-only", 1.0)]
    assert report.median_case(rows, "g", ["e1", "e2"]) == "c"      # of -0.1, 0.2, 0.5
    assert report.median_case(rows, "g", []) == "b"                # timing-only: 1.0 and 3.0, the lower
    assert report.median_case(rows, "nothing", ["e1"]) is None


def test_without_matplotlib_it_says_it_drew_no_filmstrips(tmp_path, synth, capsys, monkeypatch):
    from usdemo import preview
    def missing():
        raise preview.MissingMatplotlib("no matplotlib here")
    monkeypatch.setattr(preview, "_pyplot", missing)
    f = _case_file(tmp_path / "c.toml", synth, n=1)
    out = tmp_path / "rep"
    assert main(["evaluate", str(f), "--estimator", "variance-bbox", "-o", str(out), "--no-dtw"]) == 0
    assert "matplotlib is not installed, so no plots and no filmstrips were drawn" in capsys.readouterr().err
    assert not (out / "plots").exists() and (out / "report.md").is_file()


def test_intensity_zero_gives_the_target(tmp_path, synth):
    f = _case_file(tmp_path / "c.toml", synth, n=1)
    out = tmp_path / "rep"
    assert main(["evaluate", str(f), "--estimator", "variance-bbox", "--intensity", "0", "-o", str(out),
                 "--no-plots"]) == 0
    with open(out / "results.csv", newline="") as fh:
        rows = {r["method"]: r for r in csv.DictReader(fh)}
    assert float(rows["variance-bbox"]["gap_closed"]) == pytest.approx(0.0, abs=1e-9)
    assert rows["variance-bbox"]["d_OG"] == rows["identity"]["d_OG"]


def test_unknown_estimator_fails_before_running(tmp_path, synth, capsys):
    f = _case_file(tmp_path / "c.toml", synth, n=1)
    assert main(["evaluate", str(f), "--estimator", "nope", "-o", str(tmp_path / "rep")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("usdemo: error: unknown estimator 'nope'") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "rep" / "report.md").exists()


def test_bad_estimator_params_in_a_case_fail_before_running(tmp_path, synth, capsys):
    # (they were "refused" rows and exit 0 after the whole run)
    f = _case_file(tmp_path / "c.toml", synth, n=2, extra='params = { "variance-bbox" = { bogus = 1 } }\n')
    assert main(["evaluate", str(f), "--estimator", "variance-bbox", "-o", str(tmp_path / "rep")]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"usdemo: error: {f}:3: case 'synthetic-0': params.variance-bbox: ") and "'bogus'" in err
    assert not (tmp_path / "rep" / "report.md").exists()


def test_params_of_an_unknown_estimator_name_are_warned_about_once(tmp_path, synth, capsys):
    # (a typo was silently ignored)
    f = _case_file(tmp_path / "c.toml", synth, n=2, extra='params = { "variance_bbox" = { max_ratio = 2.0 } }\n')
    with warnings.catch_warnings():  # main() prints warnings itself: let them through
        warnings.simplefilter("always", UsdemoWarning)
        assert main(["evaluate", str(f), "--estimator", "variance-bbox", "-o", str(tmp_path / "rep"),
                     "--no-plots", "--no-dtw"]) == 0
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("usdemo: warning:")]
    assert len(lines) == 1  # one per name, not per case
    assert lines[0].startswith(f"usdemo: warning: {f}:3: case 'synthetic-0': params for 'variance_bbox', "
                               "which is no registered estimator (known: ")


def test_a_case_array_of_non_tables_is_an_input_error(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('data_root = "."\ncase = [1, 2]\n', encoding="utf-8")
    with pytest.raises(InputError, match="case entry 1 is 1, not a table") as err:  # was a TypeError
        case_mod.load_cases(f)
    assert err.value.path == str(f)


def test_case_file_read_errors_say_what_and_where(tmp_path):
    # one TOML reader with the job file (it said "cannot read the case file: [Errno 21] ...")
    with pytest.raises(InputError, match="is a directory, expected a TOML case file"):
        case_mod.load_cases(tmp_path)
    f = tmp_path / "latin1.toml"
    f.write_bytes(b'data_root = "."\n# caf\xe9\n')
    with pytest.raises(InputError, match="case file is not UTF-8 text") as err:
        case_mod.load_cases(f)
    assert err.value.line == 2


def test_a_report_dir_below_a_file_is_refused_before_running(tmp_path, synth, capsys):
    # it ran every case, then failed to write with a NotADirectoryError traceback
    f = _case_file(tmp_path / "c.toml", synth, n=1)
    assert main(["evaluate", str(f), "--estimator", "variance-bbox", "-o", str(f / "rep")]) == 1
    assert capsys.readouterr().err == f"usdemo: error: {f / 'rep'}: {f} is a file, not a directory\n"


def test_plot_file_names_never_collide():
    # "walk/run" and "walk run" were both gap_closed_walk_run.png: the second plot then failed
    # with "exists" after the whole run, and report.md was never written
    assert report._stems(["walk/run", "walk run", "Walk_Run"]) == \
        {"walk/run": "walk_run", "walk run": "walk_run-2", "Walk_Run": "Walk_Run-3"}
    assert report._group_stems(["by style", "a"]) == {"by style": "gap_closed_by_style-2", "a": "gap_closed_a"}


def test_markdown_median_notes_missing_values():
    rows = [{"gap_closed": 0.5}, {"gap_closed": float("nan")}, {"gap_closed": 0.1}]
    assert report._med_cell(rows, "gap_closed") == "0.30 (n=2/3)"
    assert math.isnan(report.median([float("nan"), "x"]))  # nothing finite to take a median of


def test_shipped_case_files_are_what_make_cases_writes():
    """The TOML files follow the generator's rules (no hand edits that drift from the docstring)."""
    import subprocess
    import sys
    done = subprocess.run([sys.executable, str(REPO / "benchmarks" / "cases" / "make_cases.py"), "--check"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_shipped_case_files_resolve(data_dir):
    expected = {  # per file: relation -> cases
        "bandai-dataset-2.toml": {"same": 48, "related": 24, "gesture": 48, "other": 48},
        "bandai-dataset-1.toml": {"related": 84, "gesture": 28, "other": 56},
    }
    for name, counts in expected.items():
        cases = case_mod.load_cases(REPO / "benchmarks" / "cases" / name)
        assert {r: sum(c.relation == r for c in cases) for r in counts} == counts
        assert len(cases) == sum(counts.values())
        assert all(p.is_file() for c in cases for p in c.paths())
        # both splits in every group, and half the cases in each
        for g in {c.group for c in cases}:
            gc = [c for c in cases if c.group == g]
            assert sum(c.split == "tune" for c in gc) == sum(c.split == "held-out" for c in gc) == len(gc) // 2
        # G never holds E's own take, and no held-out input is a tuning input (dataset-2: by take)
        assert all(c.E not in c.G for c in cases)
        tune_inputs = {p for c in cases if c.split == "tune" for p in (c.B, c.E, c.T)}
        held_inputs = {p for c in cases if c.split == "held-out" for p in (c.B, c.E, c.T)}
        if name == "bandai-dataset-2.toml":
            assert not tune_inputs & held_inputs
        else:  # dataset-1 splits by style: the emotional inputs differ, the neutral ones are shared
            assert not {p for p in tune_inputs & held_inputs if "_normal_" not in p.name}
    same = [c for c in case_mod.load_cases(REPO / "benchmarks" / "cases" / "bandai-dataset-2.toml")
            if c.relation == "same"]
    assert all(c.B.name.split("_")[1] == c.T.name.split("_")[1] and c.B.name[-7:] != c.T.name[-7:] and len(c.G) == 3
               for c in same)  # the same action, another take of it


def test_quick_evaluation_on_real_data(data_dir, tmp_path, capsys):
    """The CI run: a spread of shipped dataset-2 cases, every relation, the default estimator (seconds)."""
    out = tmp_path / "rep"
    code = main(["evaluate", str(REPO / "benchmarks" / "cases" / "bandai-dataset-2.toml"), "--quick",
                 "--estimator", "variance-bbox", "-o", str(out), "--no-plots"])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len({r["case"] for r in rows}) == 4
    assert {r["relation"] for r in rows} == set(case_mod.RELATIONS)
    for r in rows:
        assert r["error"] == ""
        assert float(r["d_TG"]) > float(r["floor"]) > 0  # real takes differ, but less than T from G
        if r["method"] == "identity":
            assert float(r["gap_closed"]) == 0.0 and float(r["bone_dev_O_vs_T_m"]) < 1e-9
    # one table per relation, each with its ceiling and noise floor, printed and in the report
    for label in case_mod.RELATIONS.values():
        assert f"### {label}: 1 case (tune 1)" in printed.out
    section = printed.out.split("### same action")[1].split("###")[0]
    assert "(ceiling: a second take of G)" in section and "(noise floor d(G,G'), a distance)" in section
    assert "dataset-2 walk -> walk" in section


def test_split_and_relation_filters_on_real_data(data_dir, tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["evaluate", str(REPO / "benchmarks" / "cases" / "bandai-dataset-2.toml"), "--split", "held-out",
                 "--relation", "gesture", "--subset", "2", "--estimator", "variance-bbox", "-o", str(out),
                 "--no-plots", "--no-dtw"]) == 0
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {(r["relation"], r["split"]) for r in rows} == {("gesture", "held-out")}
    assert {r["group"] for r in rows} == {"dataset-2 wave-both-hands -> wave-both-hands",
                                          "dataset-2 raise-up-both-hands -> raise-up-both-hands"}
    assert "| method | gesture: held-out |" in (out / "report.md").read_text()
