"""Issue 15 ("what a TD meets on day one"), the command-line items: 3 (outputs checked before any
input is read, one shared helper), 5 (a directory as input; missing output directories), 6 (any
exception ends in one line), 8 (batch keeps job-relative paths of symlinked targets) and 10
(inspect's default text). Each test is named after its item.
"""
from __future__ import annotations

import importlib
import os
import re
import subprocess
from pathlib import Path

import pytest

from batch_support import synthetic_tree, write_job
from usdemo import api, samples
from usdemo.cli import COMMANDS, main


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("usdemo: error: "), err
    return lines[0]


# -- 3. outputs checked first ---------------------------------------------------------------

def _writable(d: Path) -> bool:
    try:
        (d / ".probe").write_text("")
    except OSError:
        return False
    (d / ".probe").unlink()
    return True


@pytest.fixture
def unwritable(tmp_path):
    """A directory nobody can create files in: mode 0555, and immutable when running as root
    (root ignores the mode). Skips when the file system offers neither."""
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    immutable = False
    if _writable(d) and subprocess.run(["chattr", "+i", str(d)], capture_output=True).returncode == 0:
        immutable = True
    try:
        if _writable(d):
            pytest.skip("cannot make a directory unwritable here (root without chattr +i)")
        yield d
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(d)], check=False)
        d.chmod(0o755)


def _inputs(tmp_path: Path) -> dict[str, str]:
    """Paths of inputs that do not exist: an output refusal must come before any is looked at."""
    return {k: str(tmp_path / "missing" / f"{k}.usda") for k in ("b", "e", "t")}


def _unwritable_commands(ro: Path, i: dict[str, str]) -> dict[str, list[str]]:
    c = str(ro.parent / "c.emotion.usda")
    return {
        "convert": ["convert", i["t"], "-o", str(ro / "x.usda")],
        "extract": ["extract", "--neutral", i["b"], "--emotional", i["e"], "-o", str(ro / "e.emotion.usda")],
        "apply": ["apply", c, i["t"], "-o", str(ro / "x.usda")],
        "transfer": ["transfer", "--neutral", i["b"], "--emotional", i["e"], i["t"], "-o", str(ro / "x.usda")],
        "transfer --component-out": ["transfer", "--neutral", i["b"], "--emotional", i["e"], i["t"],
                                     "-o", str(ro.parent / "ok.usda"), "--component-out",
                                     str(ro / "c.emotion.usda")],
        "demo": ["demo", "-o", str(ro / "demo")],
        "evaluate": ["evaluate", str(ro.parent / "missing.toml"), "-o", str(ro / "eval")],
        "preview": ["preview", i["t"], "-o", str(ro / "p.png")],
        "batch --report": ["batch", str(ro.parent / "missing.toml"), "--report", str(ro / "r.json")],
    }


def test_3_unwritable_output_directory_is_one_line_before_any_input(tmp_path, unwritable, capsys):
    cmds = _unwritable_commands(unwritable, _inputs(tmp_path))
    for name, argv in cmds.items():
        if name == "batch --report":
            continue  # the job file is the batch's first input: checked below with a real job
        assert main(argv) == 1, name
        line = _one_error_line(capsys.readouterr().err)
        assert f"cannot write into {unwritable}" in line, (name, line)
    # batch: a real job, a report path in the unwritable directory: refused before any item runs
    synthetic_tree(tmp_path)
    job = write_job(tmp_path)
    assert main(["batch", str(job), "--workers", "1", "--report", str(unwritable / "r.json")]) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert "--report" in line and f"cannot write into {unwritable}" in line
    assert not (tmp_path / "out").exists()
    # the job's output directory itself unwritable: one line before any item is read or run
    job.write_text(job.read_text().replace('dir = "out"', f'dir = "{unwritable / "out"}"'))
    assert main(["batch", str(job), "--workers", "1"]) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert f"cannot write into {unwritable}" in line, line


def test_3_every_output_goes_through_the_one_helper():
    """The commands refuse outputs through usdemo.output_paths (no second copy of the rules)."""
    root = Path(importlib.import_module("usdemo").__file__).parent
    for name in ("common", "demo", "evaluate", "preview"):
        text = (root / "cli" / f"{name}.py").read_text()
        assert "output_paths" in text and "check_output_path" not in text, name


# -- 5. directories ---------------------------------------------------------------------------

def test_5_a_directory_as_input_says_is_a_directory(tmp_path, capsys):
    d = tmp_path / "some"
    d.mkdir()
    for argv in (["convert", str(d), "-o", str(tmp_path / "x.usda")], ["inspect", str(d)]):
        assert main(argv) == 1
        line = _one_error_line(capsys.readouterr().err)
        assert f"{d}: is a directory" in line and "no reader" not in line, line


def test_5_missing_output_directories_are_refused_unless_mkdir(tmp_path, capsys):
    src = tmp_path / "walk.usda"
    api.write_clip(samples.neutral_walk(), src)
    out = tmp_path / "missing" / "dir" / "x.usda"
    assert main(["convert", str(src), "-o", str(out)]) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert "does not exist" in line and "--mkdir" in line
    assert not (tmp_path / "missing").exists()
    assert main(["convert", str(src), "-o", str(out), "--mkdir"]) == 0
    assert out.is_file()
    # a directory output (demo, evaluate) is created with its parents: it is what -o names
    assert main(["demo", "-o", str(tmp_path / "new" / "demo")]) == 0
    assert f"created {tmp_path / 'new' / 'demo'}" in capsys.readouterr().out


# -- 6. internal errors -----------------------------------------------------------------------

#: minimal arguments that parse for each command (the forced error comes before they are used)
MINIMAL_ARGV = {
    "plugins": ["plugins"],
    "convert": ["convert", "in.bvh", "-o", "x.usda"],
    "inspect": ["inspect", "f.usda"],
    "check": ["check", "f.usda"],
    "extract": ["extract", "--neutral", "b.bvh", "--emotional", "e.bvh", "-o", "c.emotion.usda"],
    "apply": ["apply", "c.emotion.usda", "t.bvh", "-o", "o.usda"],
    "transfer": ["transfer", "--neutral", "b.bvh", "--emotional", "e.bvh", "t.bvh", "-o", "o.usda"],
    "demo": ["demo", "-o", "d"],
    "batch": ["batch", "job.toml"],
    "evaluate": ["evaluate", "c.toml"],
    "learn": ["learn", "lib.toml", "-o", "c.carry.usda"],
    "preview": ["preview", "a.bvh", "-o", "p.png"],
}


def test_6_internal_error_in_every_command_is_one_line_exit_1(monkeypatch, capsys):
    assert set(MINIMAL_ARGV) == set(COMMANDS)  # a new command must be added here
    for command in COMMANDS:
        module = importlib.import_module(f"usdemo.cli.{command}")

        def boom(args, _command=command):
            raise RuntimeError(f"forced in {_command}\nsecond line")

        monkeypatch.setattr(module, "run", boom)
        assert main(MINIMAL_ARGV[command]) == 1, command
        err = capsys.readouterr().err
        line = _one_error_line(err)
        assert line == (f"usdemo: error: internal error in 'usdemo {command}': RuntimeError: "
                        f"forced in {command} (...) (a bug; run with --debug for the traceback)"), line
        assert "Traceback" not in err


def test_6_internal_error_deep_inside_and_debug_shows_the_traceback(tmp_path, monkeypatch, capsys):
    src = tmp_path / "walk.usda"
    api.write_clip(samples.neutral_walk(), src)

    def broken(*args, **kwargs):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(api, "write_clip", broken)
    assert main(["convert", str(src), "-o", str(tmp_path / "x.usda")]) == 1
    assert _one_error_line(capsys.readouterr().err) == (
        "usdemo: error: internal error in 'usdemo convert': ZeroDivisionError: division by zero "
        "(a bug; run with --debug for the traceback)")
    assert main(["--debug", "convert", str(src), "-o", str(tmp_path / "x.usda")]) == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err
    assert err.strip().splitlines()[-1].endswith("(a bug; the traceback is above)")


# -- 8. batch and symbolic links --------------------------------------------------------------

def test_8_batch_keeps_the_job_relative_path_of_a_symlinked_target(tmp_path, capsys):
    data = synthetic_tree(tmp_path)
    elsewhere = tmp_path.parent / f"{tmp_path.name}-takes"
    elsewhere.mkdir()
    real = elsewhere / "take_0042.usda"
    (data / "run_a.usda").rename(real)
    os.symlink(real, data / "hero.usda")
    job = write_job(tmp_path, """\
        [output]
        dir = "out"
        component = "components/{component}.emotion.usda"
        application = "{component}/{target}.usda"

        [components.tired]
        neutral = "data/walk_neutral.usda"
        emotional = "data/walk_tired.usda"
        estimator = "variance-bbox"

        [[apply]]
        components = "*"
        targets = ["data/hero.usda"]
        intensities = [1.0]
        """)
    assert main(["batch", str(job), "--workers", "1"]) == 0, capsys.readouterr().err
    out = tmp_path / "out" / "tired" / "hero.usda"  # {target} is the link's name
    assert out.is_file()
    text = out.read_text()
    assert 'string path = "data/hero.usda"' in text and "take_0042" not in text
    manifest = (out.parent / ".usdemo-manifest.json").read_text()
    assert "data/hero.usda" in manifest and str(elsewhere) not in manifest


# -- 10. inspect ------------------------------------------------------------------------------

def test_10_inspect_default_text_and_verbose(tmp_path, capsys):
    layer = tmp_path / "walk.usda"
    api.write_clip(samples.neutral_walk().replace(start_time_code=1001.0), layer)
    capsys.readouterr()
    assert main(["inspect", str(layer)]) == 0
    text = capsys.readouterr().out
    n = samples.neutral_walk().n_frames
    for expected in (f"frames      {n} at 30 fps", f"time codes  1001 .. {1000 + n} (30 per second)",
                     "units       metersPerUnit 0.01, up axis Y", "skeleton    22 joints",
                     "placement   none"):
        assert expected in text, (expected, text)
    assert "read {" not in text and "timing" not in text  # the facts dump is for --verbose/--json
    assert main(["inspect", str(layer), "--verbose"]) == 0
    verbose = capsys.readouterr().out
    assert "timing" in verbose and "read {'translations'" in verbose and "USD stage" in verbose


def test_10_inspect_brainstem_warning_in_one_sentence(data_file, capsys):
    assert main(["inspect", str(data_file("usdskel/usd-wg/BrainStem.usdz"))]) == 0
    captured = capsys.readouterr()
    warning = " ".join(line.strip() for line in captured.out.splitlines()
                       if line.startswith("  warning") or line.startswith("              "))
    assert warning.startswith("warning     the motion is timed at 37 time codes per second")
    assert "a viewer plays it at 0.649x speed" in warning
    assert "usdemo keeps the motion's own timing: 1309 frames at 37.5 fps" in warning
    assert not re.search(r"\w\. [A-Z]", warning)  # one sentence
    assert captured.err == ""  # in the text, not twice
