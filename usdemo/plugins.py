"""The plugin host: built-ins first, then the ``usdemo`` entry points, then ``check_pending``.

Environment:
  ``USDEMO_DISABLE_PLUGIN_AUTOLOAD``: any non-empty value other than ``0`` skips entry points
  (built-ins still load).
  ``USDEMO_DISABLED_PLUGINS``: comma-separated plugin names (entry-point names, or the
  built-ins' names as ``usdemo plugins`` lists them) that are not loaded at all.

Selection: by explicit name (``--reader/--writer/--estimator``), else by the file's extension.
Two records of one kind with the same name are an error at load; two readers (or writers) that
claim one extension are an error only when selection by extension would have to choose.
"""
from __future__ import annotations

import importlib
import importlib.metadata
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pluggy

from . import __version__, hookspecs
from .errors import PluginError
from .records import EstimatorSpec, PostProcessSpec, ReaderSpec, WriterSpec

#: Built-in plugins, registered before any entry point under these names.
BUILTIN_PLUGINS: dict[str, str] = {
    "bvh-reader": "usdemo.builtin.bvh_reader",
    "usdskel-writer": "usdemo.builtin.usdskel_writer",
    "usdskel-reader": "usdemo.builtin.usdskel_reader",
    "variance-bbox": "usdemo.estimators.variance_bbox.plugin",
    "posture-amplitude": "usdemo.estimators.posture_amplitude.plugin",
    "feet": "usdemo.builtin.feet",
}

KINDS = {"reader": ("usdemo_readers", ReaderSpec), "writer": ("usdemo_writers", WriterSpec),
         "estimator": ("usdemo_estimators", EstimatorSpec),
         "postprocess": ("usdemo_postprocesses", PostProcessSpec)}


@dataclass(frozen=True)
class Registered:
    """A record with the plugin and distribution that provided it."""

    kind: str
    record: Any
    plugin: str
    distribution: str
    version: str

    @property
    def name(self) -> str:
        return self.record.name


def _disabled_names() -> set[str]:
    raw = os.environ.get("USDEMO_DISABLED_PLUGINS", "")
    return {n.strip() for n in raw.split(",") if n.strip()}


def _autoload_disabled() -> bool:
    return os.environ.get("USDEMO_DISABLE_PLUGIN_AUTOLOAD", "") not in ("", "0")


class PluginHost:
    """Collects readers, writers and estimators from registered plugins.

    ``extra_plugins`` (name -> module or object) are registered after the built-ins and before
    entry points; :func:`usdemo.testing.registered_plugin` uses them.
    """

    def __init__(self, *, autoload: bool | None = None, extra_plugins: dict[str, Any] | None = None):
        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        disabled = _disabled_names()
        for name in disabled:
            self.pm.set_blocked(name)
        self._dist: dict[str, tuple[str, str]] = {}
        for name, module in BUILTIN_PLUGINS.items():
            if name in disabled:
                continue
            self._register(importlib.import_module(module), name, "usdemo")
            self._dist[name] = ("usdemo", __version__)
        for name, plugin in (extra_plugins or {}).items():
            if name not in disabled:
                self._register(plugin, name, "registered in-process")
                self._dist[name] = ("(registered in-process)", "")
        if autoload is None:
            autoload = not _autoload_disabled()
        if autoload:
            self._load_entry_points()
        try:
            self.pm.check_pending()
        except pluggy.PluginValidationError as exc:
            who = self.pm.get_name(exc.plugin) or repr(exc.plugin)
            dist = self._dist.get(who, ("?", ""))[0]
            raise PluginError(f"plugin {who!r} ({dist}) implements an unknown hook: {exc}") from exc
        self.records: dict[str, list[Registered]] = {k: [] for k in KINDS}
        for kind, (hook, cls) in KINDS.items():
            self._collect(kind, hook, cls)

    def _register(self, plugin: Any, name: str, dist: str) -> None:
        try:
            self.pm.register(plugin, name=name)
        except (pluggy.PluginValidationError, ValueError) as exc:  # a bad hook signature; a name taken
            raise PluginError(f"plugin {name!r} ({dist}) cannot be registered: {exc}") from exc

    def _load_entry_points(self) -> None:
        """pluggy's load_setuptools_entrypoints, but a plugin that fails to import says who it is."""
        for dist in list(importlib.metadata.distributions()):
            for ep in dist.entry_points:
                if ep.group != hookspecs.PROJECT or self.pm.get_plugin(ep.name) or self.pm.is_blocked(ep.name):
                    continue
                dist_name = dist.metadata["name"]
                try:
                    plugin = ep.load()
                except Exception as exc:  # a broken third-party plugin must say who it is
                    raise PluginError(f"plugin {ep.name!r} (distribution {dist_name} {dist.version}) failed to "
                                      f"load from entry point {ep.value!r}: {type(exc).__name__}: {exc}; "
                                      f"disable it with USDEMO_DISABLED_PLUGINS={ep.name}") from exc
                if self.pm.is_registered(plugin):  # the same module under another name already
                    continue
                self._register(plugin, ep.name, dist_name)
                self._dist[ep.name] = (dist_name, dist.version)

    def _collect(self, kind: str, hook: str, cls: type) -> None:
        seen: dict[str, Registered] = {}
        # get_hookimpls() is already in registration order (pluggy *calls* them last-first)
        for impl in getattr(self.pm.hook, hook).get_hookimpls():
            name = impl.plugin_name
            dist, version = self._dist.get(name, ("?", "?"))
            try:
                result = impl.function()
                items = list(result or [])
            except Exception as exc:
                raise PluginError(f"plugin {name!r} ({dist}) failed in {hook}(): {exc}") from exc
            for rec in items:
                if not isinstance(rec, cls):
                    raise PluginError(f"plugin {name!r} ({dist}) returned {type(rec).__name__} from "
                                      f"{hook}(), expected {cls.__name__}")
                reg = Registered(kind, rec, name, dist, version)
                if rec.name in seen:
                    other = seen[rec.name]
                    raise PluginError(f"two {kind}s are named {rec.name!r}: from plugin {other.plugin!r} "
                                      f"({other.distribution}) and plugin {name!r} ({dist}); disable one "
                                      "with USDEMO_DISABLED_PLUGINS")
                seen[rec.name] = reg
                self.records[kind].append(reg)

    # -- listing -------------------------------------------------------------------------
    def listing(self) -> list[dict[str, Any]]:
        """One dict per record: name, kind, plugin, distribution, version, extensions, description."""
        out = []
        for kind in KINDS:
            for reg in self.records[kind]:
                rec = reg.record
                out.append({"name": rec.name, "kind": kind, "plugin": reg.plugin,
                            "distribution": reg.distribution, "version": reg.version,
                            "extensions": list(getattr(rec, "extensions", ())),
                            "description": rec.description})
        return out

    # -- selection -----------------------------------------------------------------------
    def by_name(self, kind: str, name: str) -> Any:
        for reg in self.records[kind]:
            if reg.name == name:
                return reg.record
        known = ", ".join(r.name for r in self.records[kind]) or "none"
        raise PluginError(f"unknown {kind} {name!r} (known: {known}; see 'usdemo plugins')")

    def by_extension(self, kind: str, path: str | os.PathLike, name: str | None = None) -> Any:
        if name:
            return self.by_name(kind, name)
        p = Path(path)
        suffixes = [s.lower() for s in p.suffixes]
        # the longest matching compound suffix wins: ".emotion.usda" before ".usda"
        for n in range(len(suffixes), 0, -1):
            ext = "".join(suffixes[-n:])
            found = [r for r in self.records[kind] if ext in r.record.extensions]
            if len(found) == 1:
                return found[0].record
            if len(found) > 1:
                names = ", ".join(f"{r.name} ({r.distribution})" for r in found)
                raise PluginError(f"several {kind}s handle {ext} files: {names}; choose one with "
                                  f"--{kind} NAME", path=path)
        exts = sorted({e for r in self.records[kind] for e in r.record.extensions})
        raise PluginError(f"no {kind} for this file type (known extensions: {', '.join(exts) or 'none'}; "
                          f"or choose one with --{kind} NAME)", path=path)

    def names(self, kind: str) -> list[str]:
        return [r.name for r in self.records[kind]]


_HOST: PluginHost | None = None


def get_host() -> PluginHost:
    """The process-wide plugin host, built on first use."""
    global _HOST
    if _HOST is None:
        _HOST = PluginHost()
    return _HOST


def reset_host(host: PluginHost | None = None) -> PluginHost | None:
    """Replace the process-wide host (None: rebuild on next use); returns the previous one."""
    global _HOST
    old, _HOST = _HOST, host
    return old

