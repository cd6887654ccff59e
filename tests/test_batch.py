"""usdemo batch over synthetic clips written as .usda and .bvh: outputs, reuse, up-to-date
checks, failures, executors byte for byte, dry run, report, CLI."""
from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys

import pytest

from batch_support import no_absolute, synthetic_tree, temporaries, tree_bytes, write_job
from usdemo.api import read_clip
from usdemo.batch.manifest import MANIFEST_NAME
from usdemo.batch.progress import Progress
from usdemo.batch.runner import BatchOptions, run_batch
from usdemo.cli import main
from usdemo.component.file import load_component
from usdemo.errors import OutputError


def _run(job, **kw):
    kw.setdefault("workers", 1)
    kw.setdefault("stream", io.StringIO())
    return run_batch(job, BatchOptions(**kw))


def _status(result):
    return {o.id: o.status for o in result.outcomes}


@pytest.fixture
def tree(tmp_path):
    synthetic_tree(tmp_path)
    return tmp_path


def test_batch_extracts_each_component_once_and_applies_all(tree):
    job = write_job(tree)
    res = _run(job)
    assert res.exit_code == 0
    s = res.summary
    assert (s["extract"]["done"], s["apply"]["done"], s["total"]["failed"]) == (2, 12, 0)
    out = tree / "out"
    for comp in ("tired", "proud"):
        c = load_component(out / "components" / f"{comp}.emotion.usda")
        assert c.estimator == "variance-bbox"
        for target in ("run_a", "run_b", "run_c"):
            for x in ("0.5", "1.0"):
                clip = read_clip(out / comp / f"{target}_x{x}.usda")
                assert clip.n_joints == 22 and clip.n_frames > 10
    # intensities differ, so their layers do too
    assert (out / "tired/run_a_x0.5.usda").read_bytes() != (out / "tired/run_a_x1.0.usda").read_bytes()
    assert temporaries(out) == []


def test_outputs_record_relative_paths_not_the_tree_location(tree):
    res = _run(write_job(tree))
    assert res.exit_code == 0
    for rel, data in tree_bytes(tree / "out").items():
        assert no_absolute(data, tree), f"{rel} records an absolute path"
    text = (tree / "out/tired/run_c_x1.0.usda").read_text()
    assert 'string path = "data/run_c.bvh"' in text
    assert 'string command = "usdemo batch job.toml"' in text


def test_rerun_skips_up_to_date_and_redoes_only_what_changed(tree):
    job = write_job(tree)
    assert _run(job).exit_code == 0
    before = tree_bytes(tree / "out")

    again = _run(job)
    assert set(_status(again).values()) == {"skipped"}
    assert tree_bytes(tree / "out") == before

    # a changed target redoes only its four applications
    from usdemo import samples
    from usdemo.api import write_clip
    write_clip(samples.neutral_run(cadence=1.1), tree / "data/run_b.usda", force=True)
    res = _run(job)
    done = sorted(i for i, s in _status(res).items() if s == "done")
    assert done == ["proud/run_b_x0.5.usda", "proud/run_b_x1.0.usda",
                    "tired/run_b_x0.5.usda", "tired/run_b_x1.0.usda"]
    assert {o.reason for o in res.outcomes if o.status == "done"} == {"inputs changed (target)"}

    # a hand-edited output is rebuilt; --force redoes everything
    victim = tree / "out/proud/run_a_x1.0.usda"
    victim.write_bytes(victim.read_bytes() + b"\n")
    res = _run(job)
    assert [i for i, s in _status(res).items() if s == "done"] == ["proud/run_a_x1.0.usda"]
    res = _run(job, force=True)
    assert set(_status(res).values()) == {"done"}


def test_changed_option_redoes_the_items_it_touches(tree):
    job = write_job(tree)
    assert _run(job).exit_code == 0
    text = job.read_text().replace("intensities = [0.5, 1.0]", "intensities = [0.5, 1.0, 2.0]")
    job.write_text(text)
    res = _run(job)
    done = sorted(i for i, s in _status(res).items() if s == "done")
    assert len(done) == 6 and all(i.endswith("_x2.0.usda") for i in done)
    # a component's estimator parameter changes the component and, through its key, every application
    job.write_text(text.replace('emotional = "data/walk_tired.usda"',
                                'emotional = "data/walk_tired.usda"\nparams = { static_speed = 0.06 }'))
    res = _run(job)
    done = {i for i, s in _status(res).items() if s == "done"}
    assert "components/tired.emotion.usda" in done
    assert {i for i in done if i.startswith("tired/")} == {f"tired/run_{t}_x{x}.usda" for t in "abc"
                                                          for x in ("0.5", "1.0", "2.0")}
    assert not any(i.startswith("proud/") for i in done)


def test_process_pool_gives_the_same_bytes_as_in_process(tree):
    job = write_job(tree)
    res1 = _run(job, workers=1)
    assert res1.exit_code == 0 and res1.executor == "in-process"
    shutil.move(tree / "out", tree / "out_inprocess")
    res2 = _run(job, workers=2)
    assert res2.exit_code == 0 and res2.executor == "local" and res2.workers == 2
    a, b = tree_bytes(tree / "out_inprocess"), tree_bytes(tree / "out")
    assert sorted(a) == sorted(b) and len(a) == 14 + 3  # 14 outputs + 3 manifests
    for k in a:
        assert a[k] == b[k], k


def test_one_failing_item_is_reported_and_does_not_stop_the_others(tree, capsys):
    (tree / "data/run_broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n}\n")
    job = write_job(tree)
    job.write_text(job.read_text().replace('"data/run_*.bvh"', '"data/run_*.bvh"'))
    report = tree / "report.json"
    code = main(["batch", str(job), "--workers", "1", "--report", str(report)])
    assert code == 1
    out, err = capsys.readouterr()
    data = json.loads(report.read_text())
    failed = [i for i in data["items"] if i["status"] == "failed"]
    assert len(failed) == 4 and all("run_broken" in i["id"] for i in failed)
    assert all("run_broken.bvh:4:" in i["error"] for i in failed)  # file and line of the problem
    total = data["summary"]["total"]
    assert {k: total[k] for k in ("done", "skipped", "failed", "cancelled")} == \
        {"done": 14, "skipped": 0, "failed": 4, "cancelled": 0}
    assert total["seconds"] > 0 and total["cpu_seconds"] > 0
    assert "failed" in out.splitlines()[0] and out.splitlines()[3].split()[:4] == ["total", "14", "0", "4"]
    assert err.count("usdemo: error: apply") == 4 and "Traceback" not in err
    assert not (tree / "out/tired/run_broken_x1.0.usda").exists()
    # the rerun retries only the failed items
    code = main(["batch", str(job), "--workers", "1", "--report", str(report)])
    data = json.loads(report.read_text())
    assert code == 1
    assert {i["status"] for i in data["items"] if "run_broken" not in i["id"]} == {"skipped"}
    assert {i["status"] for i in data["items"] if "run_broken" in i["id"]} == {"failed"}


@pytest.mark.parametrize("report", ["job.toml", "data/walk_tired.usda", "out/tired/run_a_x1.0.usda",
                                    "data/walk_tired.usda/r.json", "data"])
def test_a_report_path_that_is_a_file_of_the_job_is_refused_before_any_work(tree, capsys, report):
    # --report job.toml replaced the job file (force=True) once every item had run
    job = write_job(tree)
    inputs = tree_bytes(tree / "data") | {"job.toml": job.read_bytes()}
    assert main(["batch", str(job), "--workers", "1", "--report", str(tree / report)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"usdemo: error: --report {tree / report}") and len(err.strip().splitlines()) == 1
    assert not (tree / "out/tired").exists()
    assert tree_bytes(tree / "data") | {"job.toml": job.read_bytes()} == inputs


def test_an_output_dir_below_a_file_is_an_error_before_any_work(tree, capsys):
    # the first manifest write raised NotADirectoryError (a traceback)
    job = write_job(tree)
    job.write_text(job.read_text().replace('dir = "out"', 'dir = "data/run_c.bvh/out"'))
    assert main(["batch", str(job), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("usdemo: error: ") and "run_c.bvh is a file, not a directory" in err
    assert len(err.strip().splitlines()) == 1


def test_failed_extraction_fails_only_its_applications(tree):
    (tree / "data/walk_tired.usda").write_text("#usda 1.0\ndef Xform \"NoSkeleton\" {}\n")
    res = _run(write_job(tree), workers=2)
    st = _status(res)
    assert res.exit_code == 1
    assert st["components/tired.emotion.usda"] == "failed"
    tired = [o for o in res.outcomes if o.id.startswith("tired/")]
    assert len(tired) == 6 and all(o.status == "failed" and "component 'tired' failed" in o.error
                                   for o in tired)
    assert all(s == "done" for i, s in st.items() if i.startswith("proud/"))


def test_dry_run_prints_the_plan_and_writes_nothing(tree, capsys):
    job = write_job(tree)
    assert main(["batch", str(job), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "would run 14, skip 0" in out
    assert "run  extract tired <- walk_neutral.usda + walk_tired.usda -> components/tired.emotion.usda" in out
    assert "apply proud x0.5 -> run_c.bvh -> proud/run_c_x0.5.usda  (output missing)  [needs proud]" in out
    assert not (tree / "out").exists()
    _run(job)
    assert main(["batch", str(job), "-n"]) == 0
    assert "would run 0, skip 14" in capsys.readouterr().out


def test_an_output_no_manifest_records_is_refused_without_force(tree):
    job = write_job(tree)
    stranger = tree / "out/tired/run_a_x1.0.usda"
    stranger.parent.mkdir(parents=True)
    stranger.write_text("not ours")
    with pytest.raises(OutputError, match="no batch manifest records it; pass --force"):
        _run(job)
    assert stranger.read_text() == "not ours"
    assert not (tree / "out/components").exists()     # refused before any work
    assert _run(job, force=True).exit_code == 0
    assert stranger.read_text() != "not ours"


def test_component_from_an_existing_library_file(tree):
    assert _run(write_job(tree)).exit_code == 0
    lib = tree / "library"
    lib.mkdir()
    shutil.copy(tree / "out/components/tired.emotion.usda", lib / "tired.emotion.usda")
    job = write_job(tree, """\
        [output]
        dir = "out2"
        [components.tired]
        file = "library/tired.emotion.usda"
        [[apply]]
        components = ["tired"]
        targets = "data/run_a.usda"
        intensities = 1.0
        """, name="job2.toml")
    res = _run(job)
    assert [o.id for o in res.outcomes] == ["tired/run_a_x1.0.usda"]
    a = read_clip(tree / "out/tired/run_a_x1.0.usda")
    b = read_clip(tree / "out2/tired/run_a_x1.0.usda")
    assert (a.rotations == b.rotations).all()


def test_manifest_lives_next_to_the_outputs(tree):
    _run(write_job(tree))
    m = json.loads((tree / "out/tired" / MANIFEST_NAME).read_text())
    assert sorted(m["outputs"]) == [f"run_{t}_x{x}.usda" for t in "abc" for x in ("0.5", "1.0")]
    e = m["outputs"]["run_a_x1.0.usda"]
    assert e["status"] == "done" and len(e["key"]) == 64 and len(e["output_sha256"]) == 64
    assert e["fingerprint"]["target"][0] == "data/run_a.usda"


def test_progress_bar_on_a_terminal_and_lines_otherwise():
    s = io.StringIO()
    p = Progress(3, s, tty=True)
    p.item("a", "done")
    p.item("b", "failed", error="boom")
    p.item("c", "done")
    p.close()
    text = s.getvalue()
    assert "\r" in text and "3/3" in text and "1 failed" in text and "FAILED b: boom" in text
    s = io.StringIO()
    p = Progress(2, s, tty=False)
    p.item("a", "done", 0.5)
    p.item("b", "failed", error="boom")
    assert s.getvalue().splitlines() == ["usdemo batch: [1/2] done a (0.50 s)",
                                         "usdemo batch: [2/2] FAILED b: boom"]
    assert "\r" not in s.getvalue()


def test_cli_summary_table_and_exit_code(tree, capsys):
    job = write_job(tree)
    assert main(["batch", str(job), "--workers", "1"]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0].split() == ["kind", "done", "skipped", "failed", "seconds"]
    assert lines[1].split()[:4] == ["extract", "2", "0", "0"]
    assert lines[2].split()[:4] == ["apply", "12", "0", "0"]
    assert lines[4].startswith("wall clock")
    assert "usdemo batch: [14/14] done" in err
    assert main(["batch", str(job), "--workers", "1"]) == 0
    assert capsys.readouterr().out.splitlines()[3].split()[:4] == ["total", "0", "14", "0"]


def test_cli_bad_job_is_one_error_line(tree, capsys):
    job = write_job(tree, '[defaults]\nestimater = "x"\n')
    assert main(["batch", str(job)]) == 1
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        f"usdemo: error: {job}:2:1: unknown key 'estimater' in [defaults]; did you mean 'estimator'?"]
    assert main(["batch", str(job), "--scheduler", "tcp://x:1"]) == 1
    assert "--scheduler needs --executor dask" in capsys.readouterr().err


#: every run_*.usda target gets an override layer over itself
OVER_USD_TARGETS = """\
        [defaults]
        over = true
        [components.tired]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"
        [[apply]]
        components = ["tired"]
        targets = "data/run_*.usda"
"""


def test_over_layers_sit_over_each_usd_target(tree):
    job = write_job(tree, OVER_USD_TARGETS)
    res = _run(job, workers=2)
    assert res.exit_code == 0, [o.error for o in res.outcomes]
    text = (tree / "out/tired/run_a_x1.0.usda").read_text()
    assert "subLayers = [\n        @../../data/run_a.usda@" in text or "@../../data/run_a.usda@" in text
    assert "def Skeleton" not in text
    from pxr import Usd
    assert Usd.Stage.Open(str(tree / "out/tired/run_b_x1.0.usda")).GetPrimAtPath("/Character").IsValid()


def test_over_a_bvh_target_is_rejected_before_work(tree):
    job = write_job(tree, """\
        [components.tired]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"
        [[apply]]
        components = ["tired"]
        targets = "data/run_*"
        over = true
        """)
    from usdemo.errors import InputError
    with pytest.raises(InputError, match="run_c.bvh is not one") as info:
        _run(job)
    assert info.value.line == 7
    assert not (tree / "out").exists()


def test_an_output_over_its_own_over_asset_is_rejected_before_work(tree):
    # the over asset was not among the item's inputs: with --force the layer replaced the
    # asset it sublayers (and then sublayered itself)
    job = write_job(tree, """\
        [output]
        dir = "."
        [components.tired]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"
        [[apply]]
        components = ["tired"]
        targets = "data/run_c.bvh"
        over = "data/run_a.usda"
        output = "data/run_a.usda"
        """)
    before = (tree / "data/run_a.usda").read_bytes()
    from usdemo.errors import InputError
    with pytest.raises(InputError, match="would overwrite the input data/run_a.usda"):
        _run(job, force=True)
    assert (tree / "data/run_a.usda").read_bytes() == before


def test_an_in_process_plugin_reaches_the_pool_workers(tree):
    import batch_support
    from usdemo.testing import registered_plugin
    job = write_job(tree, """\
        [defaults]
        estimator = "tiny"
        params = { gain = 2.0 }
        [components.up]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"
        [[apply]]
        components = ["up"]
        targets = ["data/run_a.usda", "data/run_c.bvh"]
        intensities = [0.5, 1.0]
        """)
    with registered_plugin(batch_support, name="tiny-test-plugin"):
        res = _run(job, workers=2)
    assert res.exit_code == 0, [o.error for o in res.outcomes if o.error]
    src = read_clip(tree / "data/run_a.usda")
    out = read_clip(tree / "out/up/run_a_x0.5.usda")
    assert load_component(tree / "out/components/up.emotion.usda").estimator == "tiny"
    assert abs(float((out.translations[0, 0, 1] - src.translations[0, 0, 1])) - 1.0) < 1e-4


def test_a_dying_worker_fails_its_items_and_the_batch_goes_on(tree):
    import batch_support
    from usdemo.testing import registered_plugin
    crash_frames = read_clip(tree / "data/run_b.usda").n_frames
    job = write_job(tree, f"""\
        [defaults]
        estimator = "tiny"
        [components.up]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_neutral.usda"
        [[apply]]
        components = ["up"]
        targets = ["data/run_a.usda", "data/run_b.usda", "data/run_c.bvh"]
        params = {{ crash_on = {crash_frames} }}
        """)
    with registered_plugin(batch_support, name="tiny-test-plugin"):
        res = _run(job, workers=2)
    st = _status(res)
    assert res.exit_code == 1
    assert st["up/run_b_x1.0.usda"] == "failed"
    err = next(o.error for o in res.outcomes if o.id == "up/run_b_x1.0.usda")
    assert "worker process died" in err
    assert st["components/up.emotion.usda"] == "done"
    assert temporaries(tree / "out") == []
    # whatever else was in flight on the broken pool failed with the same reason; a re-run redoes it
    with registered_plugin(batch_support, name="tiny-test-plugin"):
        again = _run(job, workers=2)
    assert {i for i, s in _status(again).items() if s == "done"} <= {i for i, s in st.items() if s == "failed"}


def test_an_unreadable_manifest_rebuilds_its_directory_only(tree):
    job = write_job(tree)
    assert _run(job).exit_code == 0
    (tree / "out/proud" / MANIFEST_NAME).write_text("{not json")
    stream = io.StringIO()
    res = _run(job, stream=stream)
    assert res.exit_code == 0
    assert "ignoring unreadable manifest" in stream.getvalue()
    done = {i for i, s in _status(res).items() if s == "done"}
    assert done == {f"proud/run_{t}_x{x}.usda" for t in "abc" for x in ("0.5", "1.0")}
    assert json.loads((tree / "out/proud" / MANIFEST_NAME).read_text())["format_version"] == 1


def test_stale_temporaries_of_a_killed_run_are_removed(tree):
    job = write_job(tree)
    assert _run(job).exit_code == 0
    leftover = tree / "out/tired/.run_a_x1.0.abc123_9.usda"     # as atomic_output names them
    leftover.write_text("half a layer")
    unrelated = tree / "out/tired/.notes.usda"
    unrelated.write_text("mine")
    (tree / "out/tired/run_a_x1.0.usda").unlink()
    res = _run(job)
    assert [i for i, s in _status(res).items() if s == "done"] == ["tired/run_a_x1.0.usda"]
    assert not leftover.exists() and unrelated.read_text() == "mine"


def test_help_imports_no_batch_module():
    # the CLI took EXECUTORS from batch.executors, which imports tasks, plan and jobfile (~25 ms)
    code = ("import sys; from usdemo.cli import build_parser; build_parser(); "
            "print(sorted(m for m in sys.modules if m.startswith('usdemo.batch.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_over_with_a_non_usd_output_is_rejected_before_work(tree):
    from usdemo.plugins import get_host
    if "bvh" not in get_host().names("writer"):
        pytest.skip("the usdemo-bvh-writer plugin is not installed (README's set-up command installs it)")
    job = write_job(tree, OVER_USD_TARGETS + '        output = "{target}.bvh"\n')
    from usdemo.errors import InputError
    with pytest.raises(InputError, match="override layer .* not by 'bvh'"):
        _run(job)
    assert not (tree / "out").exists()
