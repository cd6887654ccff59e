"""The plugin host: registration order, selection by name and extension, conflicts, unknown
names, the environment variables, check_pending, broken plugins, and ``usdemo plugins``."""
from __future__ import annotations

import importlib.metadata
import json
import textwrap
from pathlib import Path

import pytest

import usdemo
from usdemo import testing
from usdemo.cli import main
from usdemo.errors import PluginError, UsdemoWarning
from usdemo.plugins import BUILTIN_PLUGINS, PluginHost, get_host
from usdemo.records import EstimatorSpec, Param, ReaderSpec, WriterSpec

ROOT = Path(__file__).resolve().parents[1]
FIRST_PARTY = {"usdemo-fourier": ("fourier", "usdemo_fourier", "estimator", "fourier"),
               "usdemo-bvh-writer": ("bvh-writer", "usdemo_bvh_writer", "writer", "bvh")}


def _write(clip, path, options):  # a writer that writes a marker
    Path(path).write_text(f"{clip.n_frames}\n", encoding="utf-8")


def _read(path, options):
    return testing.swinging_chain(n_frames=int(Path(path).read_text().split()[0]))


class Npz:
    """A plugin object (not a module): a reader and a writer for '.npz' and '.emotion.npz'."""

    @usdemo.hookimpl
    def usdemo_readers(self):
        return [ReaderSpec("npz", (".npz",), _read, description="test npz"),
                ReaderSpec("emotion-npz", (".emotion.npz",), _read)]

    @usdemo.hookimpl
    def usdemo_writers(self):
        return [WriterSpec("npz", (".npz",), _write, description="test npz writer")]


class OtherNpzWriter:
    @usdemo.hookimpl
    def usdemo_writers(self):
        return [WriterSpec("npz2", (".npz",), _write)]


class SameName:
    @usdemo.hookimpl
    def usdemo_writers(self):
        return [WriterSpec("npz", (".xyz",), _write)]


class Misspelt:
    @usdemo.hookimpl
    def usdemo_reader(self):  # singular: not a hook
        return []


class WrongType:
    @usdemo.hookimpl
    def usdemo_estimators(self):
        return [ReaderSpec("oops", (".x",), _read)]


class Raises:
    @usdemo.hookimpl
    def usdemo_readers(self):
        raise RuntimeError("boom")


class BadSignature:
    @usdemo.hookimpl
    def usdemo_writers(self, clip):  # hooks take no arguments
        return []


def _est(neutral, emotional, params):
    raise NotImplementedError


def _apply(component, target, intensity, params):
    raise NotImplementedError


class Estimators:
    @usdemo.hookimpl
    def usdemo_estimators(self):
        return [EstimatorSpec("noop", "does nothing", _est, _apply, params={"k": Param(1, "")})]


def _host(**plugins):
    return PluginHost(autoload=False, extra_plugins=plugins)


# -- registration and listing ------------------------------------------------------------
def test_builtins_register_first_then_extras_in_order():
    host = _host(npz=Npz(), other=OtherNpzWriter())
    writers = [(r.name, r.plugin) for r in host.records["writer"]]
    builtin = [i for i, (_, p) in enumerate(writers) if p in BUILTIN_PLUGINS]
    assert builtin and max(builtin) < writers.index(("npz", "npz")) < writers.index(("npz2", "other"))
    listing = host.listing()
    row = next(r for r in listing if r["kind"] == "writer" and r["name"] == "npz")
    assert row == {"name": "npz", "kind": "writer", "plugin": "npz",
                   "distribution": "(registered in-process)", "version": "",
                   "extensions": [".npz"], "description": "test npz writer"}


def test_every_builtin_module_is_registered_under_its_name():
    host = _host()
    for name, module in BUILTIN_PLUGINS.items():
        assert host.pm.get_plugin(name) is importlib.import_module(module)


# -- selection ---------------------------------------------------------------------------
def test_selection_by_extension_prefers_the_longest_compound_suffix():
    host = _host(npz=Npz())
    assert host.by_extension("reader", "a/walk.npz").name == "npz"
    assert host.by_extension("reader", "a/tired.emotion.npz").name == "emotion-npz"
    assert host.by_extension("reader", "A/WALK.NPZ").name == "npz"        # case-insensitive
    assert host.by_extension("reader", "walk.npz", "emotion-npz").name == "emotion-npz"  # name wins


def test_selection_by_name_and_unknown_names():
    host = _host(npz=Npz())
    assert host.by_name("writer", "npz").extensions == (".npz",)
    with pytest.raises(PluginError) as err:
        host.by_name("writer", "npx")
    msg = str(err.value)
    assert "unknown writer 'npx'" in msg and "npz" in msg and "usdemo plugins" in msg


def test_unknown_extension_lists_the_known_ones():
    host = _host(npz=Npz())
    with pytest.raises(PluginError) as err:
        host.by_extension("writer", "out.fbx")
    assert err.value.path == "out.fbx"
    assert ".npz" in err.value.message and "--writer NAME" in err.value.message


def test_two_writers_for_one_extension_conflict_only_when_chosen_by_extension():
    host = _host(npz=Npz(), other=OtherNpzWriter())          # loading is fine
    with pytest.raises(PluginError) as err:
        host.by_extension("writer", "out.npz")
    msg = err.value.message
    assert "several writers handle .npz files" in msg and "npz (" in msg and "npz2 (" in msg
    assert "--writer NAME" in msg
    assert host.by_extension("writer", "out.npz", "npz2").name == "npz2"


def test_two_records_with_one_name_are_an_error_at_load():
    with pytest.raises(PluginError) as err:
        _host(npz=Npz(), same=SameName())
    msg = err.value.message
    assert "two writers are named 'npz'" in msg and "'npz'" in msg and "'same'" in msg
    assert "USDEMO_DISABLED_PLUGINS" in msg


# -- malformed plugins -------------------------------------------------------------------
def test_check_pending_catches_a_misspelt_hook():
    with pytest.raises(PluginError) as err:
        _host(typo=Misspelt())
    assert "'typo'" in err.value.message and "usdemo_reader" in err.value.message
    assert "unknown hook" in err.value.message


def test_a_hook_returning_the_wrong_record_type_is_refused():
    with pytest.raises(PluginError, match=r"plugin 'wrong' .* returned ReaderSpec from usdemo_estimators\(\), "
                                          r"expected EstimatorSpec"):
        _host(wrong=WrongType())


def test_a_hook_that_raises_names_the_plugin():
    with pytest.raises(PluginError, match=r"plugin 'raises' .* failed in usdemo_readers\(\): boom"):
        _host(raises=Raises())


def test_a_hook_with_arguments_is_refused_with_the_plugin_name():
    with pytest.raises(PluginError, match=r"plugin 'bad' .* cannot be registered"):
        _host(bad=BadSignature())


def test_records_validate_themselves():
    with pytest.raises(PluginError, match="must be lower-case"):
        WriterSpec("NPZ", (".npz",), _write)
    with pytest.raises(PluginError, match="must start with a dot"):
        ReaderSpec("npz", ("npz",), _read)
    # a bare string was split into characters ("extension '.' must start with a dot")
    with pytest.raises(PluginError, match=r"extensions must be a tuple of strings, e.g. \('.npz',\)"):
        ReaderSpec("npz", ".npz", _read)
    assert WriterSpec("npz", [".NPZ"], _write).extensions == (".npz",)
    with pytest.raises(PluginError, match="must be callable"):
        EstimatorSpec("x", "d", None, _est)


# -- environment -------------------------------------------------------------------------
def _project(tmp_path: Path, name: str, body: str, ep_name: str | None = None) -> Path:
    """A third-party plugin project: pyproject.toml + one module."""
    module = name.replace("-", "_")
    proj = tmp_path / name
    proj.mkdir()
    (proj / f"{module}.py").write_text(textwrap.dedent(body), encoding="utf-8")
    (proj / "pyproject.toml").write_text(textwrap.dedent(f"""\
        [project]
        name = "{name}"
        version = "2.5.1"
        [project.entry-points.usdemo]
        {ep_name or name.removeprefix('usdemo-')} = "{module}"
        """), encoding="utf-8")
    return proj


NPZ_PLUGIN = """\
    import usdemo
    from usdemo.records import WriterSpec

    def write(clip, path, options):
        open(path, "w").write("npz")

    @usdemo.hookimpl
    def usdemo_writers():
        return [WriterSpec("npz", (".npz",), write, description="third-party npz")]
    """


def test_an_entry_point_plugin_is_loaded_with_its_distribution(tmp_path, monkeypatch):
    monkeypatch.delenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    monkeypatch.delenv("USDEMO_DISABLED_PLUGINS", raising=False)
    proj = _project(tmp_path, "usdemo-npz", NPZ_PLUGIN)
    with testing.entry_point_distribution(proj) as dist:
        assert dist.metadata["Name"] == "usdemo-npz"
        eps = [ep for ep in importlib.metadata.entry_points(group="usdemo") if ep.name == "npz"]
        assert [ep.value for ep in eps] == ["usdemo_npz"]
        host = PluginHost()
        reg = next(r for r in host.records["writer"] if r.name == "npz")
        assert (reg.plugin, reg.distribution, reg.version) == ("npz", "usdemo-npz", "2.5.1")
        # built-ins still come first
        assert host.records["writer"][0].distribution == "usdemo"
    assert not [ep for ep in importlib.metadata.entry_points(group="usdemo") if ep.name == "npz"]


def test_disable_autoload_skips_entry_points_but_not_builtins(tmp_path, monkeypatch):
    proj = _project(tmp_path, "usdemo-npz", NPZ_PLUGIN)
    with testing.entry_point_distribution(proj):
        for value, loaded in (("1", False), ("yes", False), ("0", True), ("", True)):
            monkeypatch.setenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", value)
            host = PluginHost()
            assert ("npz" in host.names("writer")) is loaded, value
            assert set(BUILTIN_PLUGINS) <= set(host._dist)
            assert all(r.distribution == "usdemo" for k in host.records.values() for r in k) is not loaded


def test_disabled_plugins_blocks_entry_points_builtins_and_extras(tmp_path, monkeypatch):
    monkeypatch.delenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    proj = _project(tmp_path, "usdemo-npz", NPZ_PLUGIN)
    builtin = next(iter(BUILTIN_PLUGINS))
    with testing.entry_point_distribution(proj):
        monkeypatch.setenv("USDEMO_DISABLED_PLUGINS", f" npz , {builtin},extra")
        host = PluginHost(extra_plugins={"extra": Npz()})
        assert host.pm.get_plugin("npz") is None and host.pm.get_plugin(builtin) is None
        assert host.pm.get_plugin("extra") is None
        assert "npz" not in host.names("writer")
        monkeypatch.setenv("USDEMO_DISABLED_PLUGINS", "")
        assert "npz" in PluginHost().names("writer")


def _walk_bvh(tmp_path: Path) -> Path:
    """A small clip file (written before any broken plugin is installed)."""
    return usdemo.write_clip(testing.swinging_chain(n_frames=7), tmp_path / "walk.usda")


@pytest.mark.filterwarnings("always::usdemo.errors.UsdemoWarning")
def test_a_broken_entry_point_plugin_warns_and_unrelated_commands_work(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    monkeypatch.delenv("USDEMO_DISABLED_PLUGINS", raising=False)
    walk = _walk_bvh(tmp_path)
    proj = _project(tmp_path, "usdemo-broken", "import no_such_module_anywhere\n")
    with testing.entry_point_distribution(proj):
        with pytest.warns(UsdemoWarning) as warned:
            host = PluginHost()
        msg = str(warned[0].message)
        assert "plugin 'broken'" in msg and "usdemo-broken 2.5.1" in msg
        assert "ModuleNotFoundError" in msg and "USDEMO_DISABLED_PLUGINS=broken" in msg
        assert "variance-bbox" in host.names("estimator") and "broken" in host.failures
        # a command that does not need it works, with the warning as one line
        assert main(["convert", str(walk), "-o", str(tmp_path / "out.usda")]) == 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("usdemo: warning: plugin 'broken'"), err
        # selecting it repeats the load failure
        assert main(["transfer", "--neutral", str(walk), "--emotional", str(walk), str(walk),
                     "-o", str(tmp_path / "o.usda"), "--estimator", "broken"]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("usdemo: error: estimator 'broken' is not available: plugin 'broken' "
                                  "(distribution usdemo-broken 2.5.1) failed to load"), err
        assert "ModuleNotFoundError" in err[-1]
        # an extension no loaded plugin handles: the failure is named, it may be the one
        assert main(["convert", str(walk), "-o", str(tmp_path / "out.npz")]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert "no writer for this file type" in err[-1] and "plugin 'broken'" in err[-1], err
        assert main(["plugins"]) == 0
        assert "failed to load: plugin 'broken'" in capsys.readouterr().out
        monkeypatch.setenv("USDEMO_DISABLED_PLUGINS", "broken")
        assert not PluginHost().failures                      # blocking it is the way out, silently


@pytest.mark.filterwarnings("always::usdemo.errors.UsdemoWarning")
def test_a_misspelt_hook_in_an_installed_plugin_is_left_out_with_a_warning(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    monkeypatch.delenv("USDEMO_DISABLED_PLUGINS", raising=False)
    proj = _project(tmp_path, "usdemo-typo", """\
        import usdemo

        @usdemo.hookimpl
        def usdemo_estimator():
            return []
        """)
    with testing.entry_point_distribution(proj):
        assert main(["plugins"]) == 0
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("usdemo: warning: plugin 'typo' (usdemo-typo)"), err
    assert "usdemo_estimator" in err[0] and "variance-bbox" in captured.out


WRONG_SIGNATURE = """\
    import usdemo
    from usdemo.records import EstimatorSpec

    def estimate(neutral, emotional, params):
        raise AssertionError

    def apply(component, target):            # the protocol passes intensity and params too
        raise AssertionError

    @usdemo.hookimpl
    def usdemo_estimators():
        return [EstimatorSpec("wrongsig", "an apply without intensity and params", estimate, apply)]
    """


@pytest.mark.filterwarnings("always::usdemo.errors.UsdemoWarning")
def test_an_estimator_with_a_wrong_signature_is_refused_at_registration(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    monkeypatch.delenv("USDEMO_DISABLED_PLUGINS", raising=False)
    proj = _project(tmp_path, "usdemo-wrongsig", WRONG_SIGNATURE)
    walk = _walk_bvh(tmp_path)
    with testing.entry_point_distribution(proj):
        with pytest.warns(UsdemoWarning, match=r"plugin 'wrongsig' \(usdemo-wrongsig\) is refused: estimator "
                                               r"'wrongsig': apply\(component, target\) cannot be called as "
                                               r"apply\(component, target, intensity, params\)"):
            host = PluginHost()
        assert "wrongsig" not in host.names("estimator")
        assert main(["extract", "--neutral", str(walk), "--emotional", str(walk), "-o",
                     str(tmp_path / "c.emotion.usda"), "--estimator", "wrongsig"]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("usdemo: error: estimator 'wrongsig' is not available: plugin 'wrongsig'")
        assert "cannot be called as apply(component, target, intensity, params)" in err[-1]
    # registered in-process (a plugin author's test), the same refusal is an error at once
    namespace: dict = {}
    exec(textwrap.dedent(WRONG_SIGNATURE), namespace)
    plugin = type("P", (), {"usdemo_estimators": staticmethod(namespace["usdemo_estimators"])})()
    with pytest.raises(PluginError, match="plugin 'wrongsig' .* is refused: estimator 'wrongsig': apply"):
        PluginHost(autoload=False, extra_plugins={"wrongsig": plugin})


# -- registered_plugin ---------------------------------------------------------------------
def test_registered_plugin_installs_and_restores_the_process_host(tmp_path):
    before = get_host()
    with testing.registered_plugin(Npz(), name="npz") as host:
        assert get_host() is host and "npz" in host.names("writer")
        out = usdemo.write_clip(testing.swinging_chain(n_frames=7), tmp_path / "a.npz")
        assert out.read_text() == "7\n"
        assert usdemo.read_clip(out).n_frames == 7
    assert get_host() is before
    with pytest.raises(PluginError):
        usdemo.write_clip(testing.swinging_chain(), tmp_path / "b.npz")


def test_registered_plugin_restores_the_host_after_an_error():
    before = get_host()
    with pytest.raises(RuntimeError):
        with testing.registered_plugin(Estimators(), name="est"):
            raise RuntimeError("test body failed")
    assert get_host() is before


# -- the first-party distributions, installed ------------------------------------------------
@pytest.mark.parametrize("dist_name", sorted(FIRST_PARTY))
def test_first_party_distribution_is_installed_with_its_entry_point(dist_name):
    ep_name, module, _, _ = FIRST_PARTY[dist_name]
    try:
        dist = importlib.metadata.distribution(dist_name)
    except importlib.metadata.PackageNotFoundError:
        pytest.fail(f"{dist_name} is not installed: pip install -e plugins/{dist_name} "
                    "(.ci/run and the README's set-up line do)")
    eps = [(ep.name, ep.value) for ep in dist.entry_points if ep.group == "usdemo"]
    assert eps == [(ep_name, module)]
    project = testing._read_pyproject(ROOT / "plugins" / dist_name)["project"]
    assert dist.version == project["version"]
    assert project["entry-points"]["usdemo"] == {ep_name: module}


def test_usdemo_plugins_lists_builtins_and_first_party_plugins(capsys, monkeypatch):
    monkeypatch.delenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    monkeypatch.delenv("USDEMO_DISABLED_PLUGINS", raising=False)
    assert main(["plugins", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert all(set(r) >= {"name", "kind", "distribution", "version", "plugin", "extensions",
                          "description"} for r in rows)
    by = {(r["kind"], r["name"]): r for r in rows}
    for dist_name, (ep_name, _, kind, name) in FIRST_PARTY.items():
        row = by[(kind, name)]
        assert (row["distribution"], row["version"], row["plugin"]) == (dist_name, "0.1.0", ep_name)
    assert by[("writer", "bvh")]["extensions"] == [".bvh"]
    assert by[("reader", "bvh")]["distribution"] == "usdemo"
    assert main(["plugins"]) == 0
    table = capsys.readouterr().out.splitlines()
    # the plugin column is the entry point's name (what USDEMO_DISABLED_PLUGINS takes; issue 15 item 11)
    assert table[0].split() == ["kind", "name", "plugin", "extensions", "distribution", "version", "description"]
    fourier = next(line for line in table if line.split()[:2] == ["estimator", "fourier"])
    assert fourier.split()[2] == "fourier" and "usdemo-fourier" in fourier and "0.1.0" in fourier
    writer = next(line for line in table if line.split()[:2] == ["writer", "bvh"])
    assert writer.split()[2] == "bvh-writer"


def test_usdemo_plugins_without_autoload_shows_only_builtins(capsys, monkeypatch):
    monkeypatch.setenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", "1")
    assert main(["plugins", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows and {r["distribution"] for r in rows} == {"usdemo"}


def test_blocking_the_first_party_plugins_by_name(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    monkeypatch.setenv("USDEMO_DISABLED_PLUGINS", "")
    host = PluginHost()
    if "fourier" not in host.names("estimator") or "bvh" not in host.names("writer"):
        pytest.fail("the first-party plugins are not installed: pip install -e plugins/usdemo-fourier "
                    "-e plugins/usdemo-bvh-writer")
    monkeypatch.setenv("USDEMO_DISABLED_PLUGINS", "fourier,bvh-writer")
    host = PluginHost()
    assert "fourier" not in host.names("estimator") and "bvh" not in host.names("writer")
    clip = usdemo.write_clip(testing.swinging_chain(n_frames=5), tmp_path / "a.usda")
    assert main(["convert", str(clip), "-o", str(tmp_path / "a.bvh")]) == 1
    err = capsys.readouterr().err
    assert "no writer for this file type" in err and not (tmp_path / "a.bvh").exists()
