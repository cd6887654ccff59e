"""Hostile job files and hostile output trees (issue 16, items 1-4): nothing is written outside
``[output] dir``, nothing through a symbolic link, no layer of an input's stage is replaced, and
templates are plain fields with a bounded format spec. Each test is named after the defect."""
from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from batch_support import JOB, synthetic_tree, write_job
from usdemo.atomic import check_output_path
from usdemo.batch.runner import BatchOptions, run_batch
from usdemo.batch.templates import MAX_WIDTH, NUMBER, TEXT, TemplateError, parse_template, render
from usdemo.errors import InputError, OutputError, UsdemoError

ONE = """\
[output]
dir = "out"
application = APP
[components.tired]
neutral = "data/walk_neutral.usda"
emotional = "data/walk_tired.usda"
[[apply]]
components = "*"
targets = ["data/run_a.usda"]
"""


@pytest.fixture
def tree(tmp_path):
    synthetic_tree(tmp_path)
    return tmp_path


def _job(tree, application='"{component}/{target}_x{intensity}.usda"', name="job.toml"):
    return write_job(tree, ONE.replace("APP", application), name=name)


def _run(job, **kw):
    return run_batch(job, BatchOptions(workers=1, stream=io.StringIO(), **kw))


def _files(root):
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file() or p.is_symlink())


# -- item 1: outputs stay inside [output] dir -----------------------------------------------
def test_defect_job_template_dotdot_writes_beside_the_output_dir(tree):
    job = _job(tree, '"../escape/{target}.usda"')
    before = _files(tree)
    with pytest.raises(InputError, match=r"leaves the output directory") as info:
        _run(job)
    assert (info.value.path, info.value.line) == (str(job), 3)
    assert _files(tree) == before, "the job wrote something before it was refused"


def test_defect_job_template_absolute_path_writes_anywhere(tree, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    job = _job(tree, f'"{elsewhere}/{{target}}.usda"')
    with pytest.raises(InputError, match=r"is an absolute path; outputs go below the output directory"):
        _run(job)
    assert not any(elsewhere.iterdir())


def test_defect_job_component_output_dotdot_is_refused_at_its_key(tree):
    text = ONE.replace("APP", '"{target}.usda"').replace(
        'emotional = "data/walk_tired.usda"', 'emotional = "data/walk_tired.usda"\noutput = "a/../../x.usda"')
    job = write_job(tree, text)
    with pytest.raises(InputError, match=r"'a/../../x.usda' leaves the output directory") as info:
        _run(job)
    assert info.value.line == 7


def test_defect_target_named_dotdot_cannot_climb_out(tree):
    # a target whose stem is ".." ("...usda") makes {target}/x climb out through the field value
    (tree / "data" / "...usda").write_bytes((tree / "data" / "run_a.usda").read_bytes())
    job = write_job(tree, ONE.replace("APP", '"{target}/{component}.usda"').replace(
        '"data/run_a.usda"]', '"data/...usda"]\nreader = "usdskel"'))
    with pytest.raises(InputError, match="leaves the output directory"):
        _run(job)


def test_defect_symlinked_output_subdirectory_is_followed(tree, tmp_path_factory):
    victim = tmp_path_factory.mktemp("victim")
    (tree / "out").mkdir()
    os.symlink(victim, tree / "out" / "tired")
    job = _job(tree)
    with pytest.raises(InputError, match=r"out/tired is a symbolic link; usdemo does not write through links"):
        _run(job)
    assert not any(victim.iterdir())


def test_output_dir_itself_may_be_a_link(tree, tmp_path_factory):
    # the root is the user's choice (a scratch disk linked in): only links below it are refused
    scratch = tmp_path_factory.mktemp("scratch")
    os.symlink(scratch, tree / "out")
    res = _run(_job(tree))
    assert res.exit_code == 0
    assert (scratch / "tired" / "run_a_x1.0.usda").is_file()


def test_defect_output_directory_link_swapped_in_after_the_plan(tree, tmp_path_factory, monkeypatch):
    # the worker checks again just before it writes: a link made after the plan is refused too
    victim = tmp_path_factory.mktemp("victim")
    import usdemo.batch.tasks as tasks
    real = tasks._check_contained

    def swap(item):
        d = os.path.dirname(item.output)
        if item.kind == "apply" and not os.path.islink(d):
            os.makedirs(d, exist_ok=True)
            shutil.rmtree(d)
            os.symlink(victim, d)
        real(item)

    monkeypatch.setattr(tasks, "_check_contained", swap)
    res = _run(_job(tree))
    failed = [o for o in res.outcomes if o.status == "failed"]
    assert len(failed) == 1 and "is a symbolic link" in failed[0].error
    assert not any(victim.iterdir())


# -- item 2: batch --force never writes through a symlink -----------------------------------
def test_defect_batch_force_overwrites_a_symlinked_outputs_target(tree):
    precious = tree / "precious.usda"
    precious.write_bytes(b"#usda 1.0\n# not yours\n")
    out = tree / "out" / "tired"
    out.mkdir(parents=True)
    os.symlink(precious, out / "run_a_x1.0.usda")
    job = _job(tree)
    with pytest.raises(OutputError, match=r"run_a_x1.0.usda is a symbolic link; pass --force"):
        _run(job)
    res = _run(job, force=True)
    assert res.exit_code == 0
    assert precious.read_bytes() == b"#usda 1.0\n# not yours\n"
    assert not os.path.islink(out / "run_a_x1.0.usda") and (out / "run_a_x1.0.usda").stat().st_size > 1000


def test_a_manifest_never_vouches_for_a_link(tree):
    job = _job(tree)
    assert _run(job).exit_code == 0
    out = tree / "out" / "tired" / "run_a_x1.0.usda"
    copy = tree / "copy.usda"
    copy.write_bytes(out.read_bytes())
    out.unlink()
    os.symlink(copy, out)   # same bytes as the manifest recorded: still not "up to date"
    with pytest.raises(OutputError, match="is a symbolic link"):
        _run(job)


# -- item 3: --force never replaces a layer of the input's stage ----------------------------
OVER = "#usda 1.0\n(\n    subLayers = [@./asset.usda@]\n)\n"
REF = '#usda 1.0\ndef "W" (prepend references = @./asset.usda@) {}\n'
PAYLOAD = '#usda 1.0\ndef "W" (prepend payload = @./asset.usda@) {}\n'


@pytest.mark.parametrize("how", [OVER, REF, PAYLOAD], ids=["sublayer", "reference", "payload"])
def test_defect_convert_force_replaces_a_layer_the_input_composes(tree, how):
    asset = tree / "asset.usda"
    asset.write_bytes((tree / "data" / "run_a.usda").read_bytes())
    before = asset.read_bytes()
    (tree / "shot.usda").write_text(how)
    r = subprocess.run([sys.executable, "-m", "usdemo", "convert", "shot.usda", "-o", "asset.usda", "--force"],
                       cwd=tree, capture_output=True, text=True)
    assert r.returncode == 1, r.stderr
    assert r.stderr.strip().splitlines() == [
        "usdemo: error: output asset.usda is a layer (or asset) that the input shot.usda composes; "
        "usdemo never overwrites a layer of its input's stage, even with --force"]
    assert asset.read_bytes() == before


def test_force_still_replaces_an_unrelated_output(tree):
    (tree / "asset.usda").write_bytes((tree / "data" / "run_a.usda").read_bytes())
    (tree / "shot.usda").write_text(OVER)
    (tree / "old.usda").write_text("#usda 1.0\n")
    assert check_output_path(tree / "old.usda", inputs=[tree / "shot.usda"], force=True) == tree / "old.usda"
    with pytest.raises(OutputError, match="composes"):
        check_output_path(tree / "asset.usda", inputs=[tree / "shot.usda"], force=True)


def test_defect_batch_force_replaces_a_layer_a_target_composes(tree):
    job = _job(tree)
    assert _run(job).exit_code == 0
    built = tree / "out" / "tired" / "run_a_x1.0.usda"
    # a target that sublayers an output of the job: rebuilding that output would destroy it
    (tree / "data" / "run_z.usda").write_text("#usda 1.0\n(\n    subLayers = [@../out/tired/run_a_x1.0.usda@]\n)\n")
    text = ONE.replace("APP", '"{component}/{target}_x{intensity}.usda"').replace(
        '"data/run_a.usda"', '"data/run_a.usda", "data/run_z.usda"')
    job = write_job(tree, text)
    before = built.read_bytes()
    with pytest.raises(InputError, match=r"output tired/run_a_x1.0.usda is a layer \(or asset\) that the input "
                                         r".*run_z.usda composes"):
        _run(job, force=True)
    assert built.read_bytes() == before


# -- item 4: templates are plain fields with a bounded spec ---------------------------------
APP = {"component": TEXT, "target": TEXT, "intensity": NUMBER}


@pytest.mark.parametrize("template, problem", [
    ("{target.__doc__}", "not a plain field name"),
    ("{target[0]}", "not a plain field name"),
    ("{target!r}", "conversions"),
    ("{}", "positional"),
    ("{0}", "positional"),
    ("{intensity:{w}}", "nested"),
    ("{intensity:>2000000000}", "width 2000000000"),
    ("{intensity:>65}", f"width 65 in {{intensity:>65}} is over {MAX_WIDTH}"),
    ("{intensity:.18f}", "precision 18"),
    ("{intensity:,}", "is not"),
    ("{intensity:d}", "type 'd'"),
    ("{target:+}", "numbers only"),
    ("{target:f}", "type 'f'"),
    ("{strength}", "unknown field"),
    ("a}b", "single '}'"),
    ("a{b", "never closed"),
])
def test_defect_template_attribute_access_and_unbounded_specs(template, problem):
    with pytest.raises(TemplateError, match=problem.replace("{", r"\{").replace("}", r"\}").replace("[", r"\[")):
        parse_template(template, APP)


def test_templates_in_the_language_render_as_str_format_does():
    values = {"component": "tired", "target": "run_a", "intensity": 0.5}
    for t in ["{component}/{target}_x{intensity}.usda", "{intensity:.2f}", "{intensity:+08.3f}",
              "{target:>12}", "{target:_<10s}", "{{lit}}{target}", "{intensity:e}", "{intensity:.0%}"]:
        assert render(t, APP, values) == t.format(**values)


def test_defect_template_attribute_access_refused_before_any_work(tree):
    job = _job(tree, '"{target.__doc__}.usda"')
    with pytest.raises(InputError, match=r"\{target.__doc__\} is not a plain field name") as info:
        _run(job, dry_run=True)
    assert (info.value.line, info.value.column) == (3, 16)


def test_defect_template_giant_width_takes_206_s_and_19_gb(tree, monkeypatch):
    # refused when the job file is parsed: no output path is ever formatted (that took 206 s)
    import usdemo.batch.plan as plan
    monkeypatch.setattr(plan, "render", lambda *a: pytest.fail("a template was formatted"))
    job = _job(tree, '"{intensity:>2000000000}.usda"')
    with pytest.raises(InputError, match="is over 64"):
        _run(job, dry_run=True)


def test_over_template_is_checked_at_parse_time(tree):
    text = ONE.replace("APP", '"{target}.usda"').replace("[output]", '[defaults]\nover = "{target.__class__}"\n[output]')
    with pytest.raises(InputError, match=r"over template .*not a plain field name") as info:
        _run(write_job(tree, text), dry_run=True)
    assert info.value.line == 2


def test_the_documented_job_still_plans(tree):
    res = _run(write_job(tree, JOB.replace("INTENSITIES", "[0.5, 1.0]")), dry_run=True)
    assert len(res.outcomes) == 14
