"""The plugin host: built-ins first, then the ``usdemo`` entry points, then ``check_pending``.

Environment:
  ``USDEMO_DISABLE_PLUGIN_AUTOLOAD``: any non-empty value other than ``0`` skips entry points
  (built-ins still load).
  ``USDEMO_DISABLED_PLUGINS``: comma-separated plugin names (entry-point names, or the
  built-ins' names as ``usdemo plugins`` lists them) that are not loaded at all.

Selection: by explicit name (``--reader/--writer/--estimator``), else by the file's extension.
Two records of one kind with the same name are an error at load; two readers (or writers) that
claim one extension are an error only when selection by extension would have to choose.

A plugin loaded from an entry point that fails (its import raises, pluggy refuses its hooks,
a hook raises or returns a bad record, e.g. an estimator with a wrong signature) is left out
with one :class:`~usdemo.errors.UsdemoWarning` naming the plugin, its distribution and the
variable that disables it; every command that does not need it works. Selecting it (by
``--estimator NAME``, or a file extension nothing else handles) is an error that repeats the
failure. Built-in plugins and those registered in-process (:func:`usdemo.testing.registered_plugin`)
fail loudly instead: a PluginError at once.
"""
from __future__ import annotations

import importlib
import importlib.metadata
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pluggy

from . import __version__, hookspecs
from .errors import PluginError, UsdemoWarning
from .records import EstimatorSpec, PostProcessSpec, ReaderSpec, WriterSpec

#: Built-in plugins, registered before any entry point under these names.
BUILTIN_PLUGINS: dict[str, str] = {
    "bvh-reader": "usdemo.builtin.bvh_reader",
    "usdskel-writer": "usdemo.builtin.usdskel_writer",
    "usdskel-reader": "usdemo.builtin.usdskel_reader",
    "variance-bbox": "usdemo.estimators.variance_bbox.plugin",
    "posture-amplitude": "usdemo.estimators.posture_amplitude.plugin",
    "relation-aware": "usdemo.estimators.relation_aware.plugin",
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


@dataclass(frozen=True)
class LoadFailure:
    """An entry-point plugin that could not be loaded, and why (the whole message)."""

    plugin: str
    distribution: str
    message: str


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
        self._entry_points: set[str] = set()
        self.failures: dict[str, LoadFailure] = {}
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
        self._check_pending()
        self.records: dict[str, list[Registered]] = {k: [] for k in KINDS}
        for kind, (hook, cls) in KINDS.items():
            self._collect(kind, hook, cls)

    def _fail(self, name: str, dist: str, message: str) -> None:
        """Leave out the entry-point plugin ``name``, with one warning; see the module docstring."""
        plugin = self.pm.get_plugin(name)
        if plugin is not None:
            self.pm.unregister(plugin, name=name)
        failure = LoadFailure(name, dist, f"{message}; disable it with USDEMO_DISABLED_PLUGINS={name}")
        self.failures[name] = failure
        warnings.warn(f"{failure.message} (left out; commands that do not need it work)", UsdemoWarning,
                      stacklevel=3)

    def _check_pending(self) -> None:
        while True:
            try:
                self.pm.check_pending()
                return
            except pluggy.PluginValidationError as exc:
                who = self.pm.get_name(exc.plugin) or repr(exc.plugin)
                dist = self._dist.get(who, ("?", ""))[0]
                message = f"plugin {who!r} ({dist}) implements an unknown hook: {exc}"
                if who not in self._entry_points:
                    raise PluginError(message) from exc
                self._fail(who, dist, message)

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
                    self._fail(ep.name, dist_name, f"plugin {ep.name!r} (distribution {dist_name} {dist.version}) "
                                                   f"failed to load from entry point {ep.value!r}: "
                                                   f"{type(exc).__name__}: {exc}")
                    continue
                if self.pm.is_registered(plugin):  # the same module under another name already
                    continue
                try:
                    self._register(plugin, ep.name, dist_name)
                except PluginError as exc:
                    self._fail(ep.name, dist_name, exc.message)
                    continue
                self._entry_points.add(ep.name)
                self._dist[ep.name] = (dist_name, dist.version)

    def _collect(self, kind: str, hook: str, cls: type) -> None:
        seen: dict[str, Registered] = {r.name: r for r in self.records[kind]}
        # get_hookimpls() is already in registration order (pluggy *calls* them last-first)
        for impl in getattr(self.pm.hook, hook).get_hookimpls():
            name = impl.plugin_name
            if name in self.failures:
                continue
            dist, version = self._dist.get(name, ("?", "?"))
            try:
                items = self._records_of(impl, name, dist, hook, cls)
            except PluginError as exc:
                if name not in self._entry_points:
                    raise
                self._drop(name)
                self._fail(name, dist, exc.message)
                continue
            for rec in items:
                reg = Registered(kind, rec, name, dist, version)
                if rec.name in seen:
                    other = seen[rec.name]
                    raise PluginError(f"two {kind}s are named {rec.name!r}: from plugin {other.plugin!r} "
                                      f"({other.distribution}) and plugin {name!r} ({dist}); disable one "
                                      "with USDEMO_DISABLED_PLUGINS")
                seen[rec.name] = reg
                self.records[kind].append(reg)

    @staticmethod
    def _records_of(impl: Any, name: str, dist: str, hook: str, cls: type) -> list[Any]:
        """The records ``impl`` returns, each checked; PluginError naming the plugin otherwise."""
        try:
            items = list(impl.function() or [])
        except PluginError as exc:
            raise PluginError(f"plugin {name!r} ({dist}) is refused: {exc.message}") from exc
        except Exception as exc:
            raise PluginError(f"plugin {name!r} ({dist}) failed in {hook}(): {exc}") from exc
        for rec in items:
            if not isinstance(rec, cls):
                raise PluginError(f"plugin {name!r} ({dist}) returned {type(rec).__name__} from "
                                  f"{hook}(), expected {cls.__name__}")
        return items

    def _drop(self, name: str) -> None:
        """Forget the records plugin ``name`` contributed to kinds already collected."""
        for kind in self.records:
            self.records[kind] = [r for r in self.records[kind] if r.plugin != name]

    # -- listing -------------------------------------------------------------------------
    def listing(self) -> list[dict[str, Any]]:
        """One dict per record: name, kind, plugin, distribution, version, extensions, description,
        and for an estimator its parameters (name -> {kind, default, description, expected})."""
        out = []
        for kind in KINDS:
            for reg in self.records[kind]:
                rec = reg.record
                row = {"name": rec.name, "kind": kind, "plugin": reg.plugin,
                       "distribution": reg.distribution, "version": reg.version,
                       "extensions": list(getattr(rec, "extensions", ())),
                       "description": rec.description}
                if kind == "estimator":
                    row["estimator_version"] = rec.version
                    row["min_frames"] = rec.min_frames
                    row["intensity_range"] = list(rec.intensity_range)
                    row["params"] = {k: {"kind": p.kind, "default": p.default, "expected": p.expected(),
                                         "description": p.description} for k, p in rec.params.items()}
                out.append(row)
        return out

    # -- selection -----------------------------------------------------------------------
    def by_name(self, kind: str, name: str) -> Any:
        for reg in self.records[kind]:
            if reg.name == name:
                return reg.record
        if name in self.failures:
            raise PluginError(f"{kind} {name!r} is not available: {self.failures[name].message}")
        known = ", ".join(r.name for r in self.records[kind]) or "none"
        raise PluginError(f"unknown {kind} {name!r} (known: {known}; see 'usdemo plugins'){self._failed_note()}")

    def _failed_note(self) -> str:
        """``; plugins that failed to load (one may provide it): ...`` or ``""``."""
        if not self.failures:
            return ""
        return "; a plugin that failed to load may provide it: " + "; ".join(
            f.message for f in self.failures.values())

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
                          f"or choose one with --{kind} NAME){self._failed_note()}", path=path)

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

