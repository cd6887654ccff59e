"""Meta-tests: every hook in usdemo/hookspecs.py is documented in docs/plugins.md (with its
signature) and exercised by a test; the records, the testing helpers and the environment
variables are documented; and the documentation's complete plugins and example test run."""
from __future__ import annotations

import dataclasses
import inspect
import re
import sys
import tomllib
import types
from pathlib import Path

import numpy as np
import pytest

import usdemo
from usdemo import component, hookspecs, records, testing
from usdemo.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "plugins.md").read_text(encoding="utf-8")
TESTS = {p.name: p.read_text(encoding="utf-8")
         for p in [*(ROOT / "tests").rglob("test_*.py"), *(ROOT / "plugins").glob("*/tests/test_*.py")]}


def _hooks() -> list[str]:
    return sorted(name for name, fn in vars(hookspecs).items()
                  if callable(fn) and hasattr(fn, f"{hookspecs.PROJECT}_spec"))


def _block(marker: str) -> str:
    """The fenced code block right after ``<!-- marker -->`` in docs/plugins.md."""
    m = re.search(rf"<!-- {marker} -->\s*```\w*\n(.*?)```", DOC, re.S)
    assert m, f"docs/plugins.md has no code block marked <!-- {marker} -->"
    return m.group(1)


def _module(name: str, source: str) -> types.ModuleType:
    mod = types.ModuleType(name)
    mod.__file__ = str(ROOT / "docs" / f"{name}.py")
    exec(compile(source, mod.__file__, "exec"), mod.__dict__)
    return mod


def test_there_are_hooks():
    assert _hooks() == ["usdemo_estimators", "usdemo_postprocesses", "usdemo_readers", "usdemo_writers"]


@pytest.mark.parametrize("hook", _hooks())
def test_every_hook_is_documented_with_its_signature(hook):
    sig = inspect.signature(getattr(hookspecs, hook))
    ret = sig.return_annotation
    ret = ret if isinstance(ret, str) else inspect.formatannotation(ret)
    heading = f"### `{hook}{'()' if not sig.parameters else str(sig).split(' ->')[0]} -> {ret}`"
    assert heading in DOC, f"docs/plugins.md lacks the heading {heading!r}"
    assert getattr(hookspecs, hook).__doc__, f"{hook} has no docstring"


@pytest.mark.parametrize("hook", _hooks())
def test_every_hook_is_exercised_by_a_test(hook):
    pattern = re.compile(rf"@usdemo\.hookimpl\s*\n\s*def {hook}\(")
    users = [name for name, text in TESTS.items() if pattern.search(text) and name != Path(__file__).name]
    assert users, f"no test file implements {hook} (a @usdemo.hookimpl def {hook}(...))"
    # and an implementation is registered in the real host (built-ins and installed plugins)
    from usdemo.plugins import PluginHost
    assert getattr(PluginHost().pm.hook, hook).get_hookimpls(), f"nothing implements {hook}"


@pytest.mark.parametrize("cls", [records.ReaderSpec, records.WriterSpec, records.EstimatorSpec,
                                 records.PostProcessSpec, component.EmotionComponent])
def test_every_record_field_is_documented(cls):
    for f in dataclasses.fields(cls):
        assert re.search(rf"\b{f.name}\b", DOC), f"docs/plugins.md does not mention {cls.__name__}.{f.name}"
    assert f"`{cls.__name__}" in DOC


def test_testing_helpers_and_environment_are_documented():
    for name in testing.__all__:
        assert f"`{name}(" in DOC, f"usdemo.testing.{name} is not documented in docs/plugins.md"
    for var in ("USDEMO_DISABLE_PLUGIN_AUTOLOAD", "USDEMO_DISABLED_PLUGINS"):
        assert f"`{var}`" in DOC
    for topic in ("entry-point group", "Selection and conflicts", "pip install -e", "usdemo plugins --json"):
        assert topic in DOC


def test_the_minimal_pyproject_declares_the_entry_point():
    meta = tomllib.loads(_block("minimal-pyproject"))
    assert meta["project"]["entry-points"]["usdemo"] == {"npz": "usdemo_npz"}
    assert meta["project"]["name"] == "usdemo-npz"


def test_the_first_party_plugins_follow_the_documented_shape():
    for folder, ep in (("usdemo-fourier", "fourier"), ("usdemo-bvh-writer", "bvh-writer")):
        meta = tomllib.loads((ROOT / "plugins" / folder / "pyproject.toml").read_text(encoding="utf-8"))
        assert meta["project"]["name"] == folder
        assert list(meta["project"]["entry-points"]["usdemo"]) == [ep]
        assert (ROOT / "plugins" / folder / "README.md").is_file()
        # public API only: the first-party plugins are templates
        allowed = {"usdemo", "usdemo.records", "usdemo.component", "usdemo.rotations", "usdemo.clip",
                   "usdemo.errors", "usdemo.bvh", "usdemo.params",
                   "usdemo.placement"}
        package = ROOT / "plugins" / folder / meta["tool"]["setuptools"]["packages"][0]
        for src in package.glob("*.py"):
            for mod in re.findall(r"^\s*(?:from|import) (usdemo[\w.]*)", src.read_text(), re.M):
                assert mod in allowed, f"{src.relative_to(ROOT)} imports {mod}"
    assert "plugins/usdemo-fourier/" in DOC and "plugins/usdemo-bvh-writer/" in DOC


@pytest.fixture
def npz_plugin(tmp_path):
    """The documented minimal plugin, as the module and project folder it tells you to write."""
    source = _block("minimal-plugin")
    project = tmp_path / "usdemo-npz"
    project.mkdir()
    (project / "usdemo_npz.py").write_text(source, encoding="utf-8")
    (project / "pyproject.toml").write_text(_block("minimal-pyproject"), encoding="utf-8")
    mod = _module("usdemo_npz", source)
    mod.__file__ = str(project / "usdemo_npz.py")
    sys.modules["usdemo_npz"] = mod
    yield mod
    sys.modules.pop("usdemo_npz", None)


def test_the_minimal_plugin_reads_and_writes(npz_plugin, tmp_path):
    clip = testing.swinging_chain(n_frames=12, speed=30.0)
    with testing.registered_plugin(npz_plugin, name="npz") as host:
        assert host.by_extension("writer", "x.npz").name == "npz"
        out = usdemo.write_clip(clip, tmp_path / "a.npz")
        testing.assert_clips_close(usdemo.read_clip(out), clip, rotation_atol=1e-12, translation_atol=0)
        bad = tmp_path / "bad.npz"
        bad.write_text("not a zip")
        with pytest.raises(usdemo.UsdemoError) as err:
            usdemo.read_clip(bad)
        assert err.value.path == str(bad) and "not a numpy archive" in err.value.message


def test_the_documented_example_tests_pass(npz_plugin, tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    monkeypatch.delenv("USDEMO_DISABLED_PLUGINS", raising=False)
    example = _module("test_npz_example", _block("test-example"))
    example.test_npz_round_trip(tmp_path)
    capsys.readouterr()
    example.test_the_entry_point(tmp_path)
    listing = capsys.readouterr().out
    row = next(line for line in listing.splitlines() if line.split()[:2] == ["reader", "npz"])
    assert "usdemo-npz" in row and "0.1.0" in row


def test_the_minimal_estimator_transfers_posture(tmp_path):
    mod = _module("usdemo_posture", _block("minimal-estimator"))
    b = testing.swinging_chain(n_frames=60)
    e = testing.swinging_chain(n_frames=60, posture=[0.0, 12.0, 0.0])
    t = testing.swinging_chain(n_frames=40, period=0.7, amplitude=10.0)
    with testing.registered_plugin(mod, name="posture"):
        out, component = usdemo.transfer(b, e, t, estimator="posture-shift")
        assert component.estimator == "posture-shift"
        shift = testing.rotation_angles(out) - testing.rotation_angles(t)
        np.testing.assert_allclose(shift, np.broadcast_to([0.0, 12.0, 0.0], shift.shape), atol=1e-6)
        paths = [usdemo.write_clip(c, tmp_path / f"{n}.usda") for n, c in (("b", b), ("e", e), ("t", t))]
        assert main(["transfer", "--neutral", str(paths[0]), "--emotional", str(paths[1]), str(paths[2]),
                     "--estimator", "posture-shift", "-o", str(tmp_path / "o.usda")]) == 0
        assert main(["transfer", "--neutral", str(paths[0]), "--emotional", str(paths[1]), str(paths[2]),
                     "--estimator", "posture-shift", "--param", "gain=0.5", "-o", str(tmp_path / "h.usda")]) == 0
        half = testing.rotation_angles(usdemo.read_clip(tmp_path / "h.usda")) - testing.rotation_angles(t)
        np.testing.assert_allclose(half[:, 1], 6.0, atol=1e-3)             # the typed gain arrived
    testing.assert_valid_layer(tmp_path / "o.usda")
    spec = mod.usdemo_estimators()[0]
    component, out = testing.check_estimator(spec, b, e, t)
    assert component.params == {"gain": 1.0} and out.n_frames == t.n_frames


def test_check_estimator_finds_a_broken_contract():
    mod = _module("usdemo_posture", _block("minimal-estimator"))
    spec = mod.usdemo_estimators()[0]
    b, t = testing.swinging_chain(n_frames=20), testing.swinging_chain(n_frames=10)

    def mislabelled(neutral, emotional, params):
        return dataclasses.replace(spec.estimate(neutral, emotional, params), estimator_version="2")

    with pytest.raises(AssertionError, match="labelled its component 'posture-shift' version '2'"):
        testing.check_estimator(dataclasses.replace(spec, estimate=mislabelled), b, b, t)
    with pytest.raises(AssertionError, match="declares min_frames=3"):
        testing.check_estimator(spec, b, b, testing.swinging_chain(n_frames=2))
    with pytest.raises(AssertionError, match="parameter k: --param k=0.1 gives 0.2"):
        testing.check_estimator(dataclasses.replace(spec, params={"k": _Lossy(0.1, "")}), b, b, t)


class _Lossy(records.Param):
    """A parameter whose text form does not come back as its default."""

    def parse(self, estimator, key, raw):
        return float(raw) * 2


# -- the testing helpers do what the documentation says ------------------------------------------
def test_swinging_chain_has_the_documented_angles():
    clip = testing.swinging_chain(n_frames=31, fps=30.0, period=1.0, amplitude=[0.0, 20.0, 10.0],
                                  posture=[0.0, 5.0, -5.0], phase=[0.0, 0.0, 1.0], speed=60.0, bob=2.0)
    t = np.arange(31) / 30.0
    want = np.array([0.0, 5.0, -5.0]) + np.array([0.0, 20.0, 10.0]) * np.sin(2 * np.pi * t[:, None] + [0, 0, 1])
    np.testing.assert_allclose(testing.rotation_angles(clip), want, atol=1e-9)
    np.testing.assert_allclose(clip.translations[:, 0], np.stack(
        [np.zeros(31), 2.0 * np.sin(4 * np.pi * t), 60.0 * t], axis=1), atol=1e-12)
    np.testing.assert_allclose(clip.translations[:, 1:, 1], 10.0)


def test_assert_clips_close_names_the_worst_joint_and_frame():
    a = testing.swinging_chain(n_frames=10)
    q = np.array(a.rotations)
    q[7, 2] = [np.sin(0.05), 0.0, 0.0, np.cos(0.05)]
    with pytest.raises(AssertionError, match=r"rotation of joint 'J2' at frame 7 differs"):
        testing.assert_clips_close(a.replace(rotations=q), a)
    metres = a.replace(translations=a.translations * 0.01, meters_per_unit=1.0)
    testing.assert_clips_close(metres, a, translation_atol=1e-12)          # units are converted
    with pytest.raises(AssertionError, match="translation of joint 'J1'"):
        testing.assert_clips_close(metres.replace(meters_per_unit=0.5), a)


def test_assert_valid_layer_fails_on_an_invalid_layer(tmp_path):
    from pxr import Usd
    bad = tmp_path / "bad.usda"
    stage = Usd.Stage.CreateNew(str(bad))
    stage.DefinePrim("/X")
    stage.Save()
    with pytest.raises(AssertionError, match="metersPerUnit"):
        testing.assert_valid_layer(bad)
    with pytest.raises(AssertionError, match="no such layer"):
        testing.assert_valid_layer(tmp_path / "missing.usda")
    good = usdemo.write_clip(testing.swinging_chain(n_frames=5), tmp_path / "good.usda")
    testing.assert_valid_layer(good)


def test_entry_point_distribution_leaves_nothing_behind(tmp_path):
    import importlib.metadata
    project = tmp_path / "usdemo-npz"
    project.mkdir()
    (project / "usdemo_npz.py").write_text(_block("minimal-plugin"), encoding="utf-8")
    (project / "pyproject.toml").write_text(_block("minimal-pyproject"), encoding="utf-8")
    path_before = list(sys.path)
    with testing.entry_point_distribution(project) as dist:
        assert dist.version == "0.1.0"
        assert "npz" in [ep.name for ep in importlib.metadata.entry_points(group="usdemo")]
        from usdemo.plugins import get_host
        assert "npz" in get_host().names("reader")
        assert "usdemo_npz" in sys.modules
    assert sys.path == path_before and "usdemo_npz" not in sys.modules
    assert "npz" not in [ep.name for ep in importlib.metadata.entry_points(group="usdemo")]
