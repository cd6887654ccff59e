"""Bad job files are rejected before any work starts, naming the file, line and column."""
from __future__ import annotations

import io
import textwrap

import pytest

from batch_support import JOB, synthetic_tree, write_job
from usdemo.batch.jobfile import KeyLocator, load_job
from usdemo.batch.plan import build_plan
from usdemo.batch.runner import BatchOptions, run_batch
from usdemo.errors import InputError


@pytest.fixture
def tree(tmp_path):
    synthetic_tree(tmp_path)
    return tmp_path


def _reject(tree, text, match):
    """Run the job; it must fail with an InputError matching ``match`` and write nothing."""
    job = write_job(tree, text)
    with pytest.raises(InputError, match=match) as info:
        run_batch(job, BatchOptions(workers=1, stream=io.StringIO()))
    assert not (tree / "out").exists(), "work started before the job was validated"
    assert info.value.path == str(job)
    return info.value


def _job(**replace):
    text = JOB.replace("INTENSITIES", "[0.5, 1.0]")
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return text


def _line_of(text, needle):
    return next(i for i, ln in enumerate(text.splitlines(), 1) if needle in ln)


def test_unknown_key_names_its_line_and_suggests(tree):
    text = _job(**{"intensities = [0.5, 1.0]": "intensity = [0.5, 1.0]"})
    e = _reject(tree, text, r"unknown key 'intensity' in \[\[apply\]\]; did you mean 'intensities'\?")
    assert (e.line, e.column) == (_line_of(text, "intensity ="), 1)


def test_unknown_top_level_table(tree):
    text = _job() + "\n[componets.x]\nneutral = 'a'\n"
    e = _reject(tree, text, "unknown key 'componets' in the job file; did you mean 'components'")
    assert e.line == _line_of(text, "[componets.x]")


def test_missing_input_names_line_and_column(tree):
    text = _job(**{'emotional = "data/walk_tired.usda"': 'emotional = "data/walk_sad.usda"'})
    e = _reject(tree, text, r"emotional clip 'data/walk_sad.usda' does not exist")
    line = _line_of(text, "walk_sad")
    assert (e.line, e.column) == (line, text.splitlines()[line - 1].index('"data/walk_sad') + 1)


def test_glob_matching_nothing_names_the_pattern(tree):
    text = _job(**{'targets = ["data/run_*.usda", "data/run_*.bvh"]':
                   'targets = [\n  "data/run_*.usda",\n  "data/jump_*.bvh",\n]'})
    e = _reject(tree, text, r"target 'data/jump_\*.bvh' matches no file")
    assert (e.line, e.column) == (_line_of(text, "jump_"), 3)


def test_output_template_making_two_items_write_one_file(tree):
    text = _job(**{'application = "{component}/{target}_x{intensity}.usda"':
                   'application = "{component}/{target}.usda"'})
    e = _reject(tree, text, r"two items would write tired/run_a.usda: 'apply tired x0.5 -> run_a.usda' "
                            r"and 'apply tired x1 -> run_a.usda'")
    assert e.line == _line_of(text, "application =")


def test_collision_across_apply_blocks_points_at_the_block_template(tree):
    text = _job() + textwrap.dedent("""
        [[apply]]
        components = ["tired"]
        targets = "data/run_a.usda"
        intensities = 1.0
        output = "tired/run_a_x1.0.usda"
        """)
    e = _reject(tree, text, "two items would write tired/run_a_x1.0.usda")
    assert e.line == _line_of(text, 'output = "tired/run_a_x1.0.usda"')


def test_output_over_an_input_is_refused(tree):
    text = _job(**{'dir = "out"': 'dir = "."',
                   'application = "{component}/{target}_x{intensity}.usda"':
                   'application = "data/{target_name}"'})
    _reject(tree.joinpath(), text, r"(two items would write|would overwrite the input)")


def test_toml_syntax_error_has_line_and_column(tree):
    text = _job(**{'estimator = "variance-bbox"': 'estimator = "variance-bbox'})
    e = _reject(tree, text, "not valid TOML")
    assert e.line == 2


def test_wrong_types_and_values(tree):
    _reject(tree, _job(**{"intensities = [0.5, 1.0]": 'intensities = ["high"]'}),
            "intensities must be a number or a non-empty list of numbers, got 'high' in the list")
    # the messages name the offending value (they said "got an array" / "one value twice")
    _reject(tree, _job(**{"intensities = [0.5, 1.0]": 'intensities = [0.5, 1, "x"]'}), "got 'x' in the list")
    _reject(tree, _job(**{"intensities = [0.5, 1.0]": 'intensities = [0.5, 1, 0.5]'}), "lists 0.5 twice")
    _reject(tree, _job(**{"intensities = [0.5, 1.0]": 'intensities = [0.5, inf]'}), "finite numbers, got inf")
    _reject(tree, _job(**{'[defaults]': '[defaults]\nunits = "furlong"'}), "units must be one of cm, m, mm, inch")
    _reject(tree, _job(**{'components = "*"': 'components = ["tierd"]'}),
            "unknown component 'tierd'; did you mean 'tired'")
    _reject(tree, _job(**{'[defaults]': '[defaults]\nover = 3'}), "over must be true, false or an asset path")


def test_unknown_template_field(tree):
    text = _job(**{'{target}_x{intensity}': '{target}_x{strength}'})
    e = _reject(tree, text, r"unknown field \{strength\}")
    line = _line_of(text, "{strength}")
    assert (e.line, e.column) == (line, text.splitlines()[line - 1].index("{strength") + 1)


def test_unknown_estimator_and_parameter(tree):
    _reject(tree, _job(**{'estimator = "variance-bbox"': 'estimator = "varience"'}), "unknown estimator 'varience'")
    text = _job(**{'emotional = "data/walk_proud.usda"':
                   'emotional = "data/walk_proud.usda"\nparams = { smoothing = 2 }'})
    e = _reject(tree, text, "estimator 'variance-bbox' has no parameter 'smoothing'")
    assert e.line == _line_of(text, "smoothing")


def test_no_reader_for_a_target(tree):
    (tree / "data/run_d.txt").write_text("x")
    _reject(tree, _job(**{'"data/run_*.bvh"': '"data/run_*.txt"'}), "no reader for this file type")


def test_missing_joint_map_and_required_keys(tree):
    _reject(tree, _job(**{'[defaults]': '[defaults]\njoint_map = "maps/none.json"'}),
            "joint map 'maps/none.json' does not exist")
    _reject(tree, _job(**{'emotional = "data/walk_tired.usda"\n': ''}), "component 'tired' needs 'emotional'")


def test_a_valid_job_plans_every_item(tree):
    plan = build_plan(load_job(write_job(tree)))
    assert [i.id for i in plan.extractions()] == ["components/tired.emotion.usda",
                                                  "components/proud.emotion.usda"]
    apps = plan.applications()
    assert len(apps) == 12 and len({a.key for a in apps}) == 12
    assert apps[0].target.rel == "data/run_a.usda" and apps[0].component_rel == "out/components/tired.emotion.usda"


def test_key_locator_handles_arrays_strings_inline_tables_and_array_tables():
    text = textwrap.dedent('''\
        title = """
        [[apply]]
        fake = 1
        """
        [defaults]
        params = { a = 1, "b" = 2 }
        [[apply]]
        targets = [
          "x",
          "y",
        ]
        [[apply]]
        targets = "z"
        [apply.params]
        k = 3
        ''')
    loc = KeyLocator(text)
    assert loc.locate(("apply", 0)) == (7, 1)
    assert loc.locate(("apply", 1, "targets")) == (13, 1)
    assert loc.locate(("apply", 0, "targets"), '"y"') == (10, 3)
    assert loc.locate(("defaults", "params", "b")) == (6, 19)
    assert loc.locate(("apply", 1, "params", "k")) == (15, 1)
    assert loc.locate(("apply", 0, "fake")) == (7, 1)          # inside the string: not a key
    assert loc.locate(("nowhere",)) == (None, None)


def test_parameter_values_are_checked_and_defaults_are_located(tree):
    text = _job(**{'estimator = "variance-bbox"': 'estimator = "variance-bbox"\nparams = { max_ratio = "lots" }'})
    e = _reject(tree, text, "max_ratio")
    assert e.line == _line_of(text, "max_ratio")        # in [defaults], not the component's header
    text = _job(**{'estimator = "variance-bbox"': 'estimator = "nope"'})
    e = _reject(tree, text, "unknown estimator 'nope'")
    assert e.line == _line_of(text, 'estimator = "nope"')
