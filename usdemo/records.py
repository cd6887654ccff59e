"""The records plugins return from their hooks: frozen dataclasses, validated on creation.

A reader turns a file into a :class:`~usdemo.clip.Clip`; a writer turns a Clip into a file;
an estimator extracts an :class:`~usdemo.component.EmotionComponent` from a neutral/emotional
pair and applies one to a target clip.

Standard option keys (plugins ignore those they do not understand):

read options
  ``units``: ``"cm"`` (default), ``"m"``, ``"mm"`` or ``"inch"``, for formats with no unit (BVH);
  ``drop_end_sites``: bool, BVH End Sites are dropped instead of becoming leaf joints;
  ``skeleton``: USD prim path of the Skeleton to read when a stage has several;
  ``warn``: callable(str) the reader reports recoverable problems through.
write options
  ``provenance``: dict recorded in the layer's customLayerData (see :mod:`usdemo.provenance`);
  ``over``: path of an asset the output layer sublayers instead of holding the skeleton;
  ``warn``: as above.
estimator params
  a ``dict[str, str | float | int | bool]``; each estimator documents its keys and defaults.

A post-process (:class:`PostProcessSpec`) runs after an estimator's ``apply``:
``run(target, output, params) -> Clip``; the host's built-in one plants the feet
(:mod:`usdemo.feet`).

Every callable a record holds is checked when the record is made: ``inspect.signature`` must
accept the arguments the host passes, so a plugin with a wrong signature is refused at
registration, naming it, not at its first use.
"""
from __future__ import annotations

import inspect
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .errors import PluginError
from .params import Param

if TYPE_CHECKING:
    from pathlib import Path

    from .clip import Clip
    from .component.model import EmotionComponent

_NAME = re.compile(r"^[a-z0-9][a-z0-9._-]*$")


def _check_name(kind: str, name: str) -> None:
    if not isinstance(name, str) or not _NAME.match(name):
        raise PluginError(f"{kind} name {name!r} must be lower-case letters, digits, '.', '_' or '-'")


def _check_callable(kind: str, name: str, attr: str, fn: Any, args: tuple[str, ...]) -> None:
    """PluginError unless ``fn`` is callable with the positional arguments ``args``."""
    if not callable(fn):
        raise PluginError(f"{kind} {name!r}: {attr} must be callable")
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):  # a builtin without a signature: nothing to check
        return
    try:
        sig.bind(*args)
    except TypeError as exc:
        raise PluginError(f"{kind} {name!r}: {attr}{sig} cannot be called as {attr}({', '.join(args)}): "
                          f"{exc}") from None


def _check_extensions(kind: str, name: str, extensions: Any) -> tuple[str, ...]:
    if isinstance(extensions, str):  # tuple(".bvh") would be (".", "b", "v", "h")
        raise PluginError(f"{kind} {name!r}: extensions must be a tuple of strings, e.g. ({extensions!r},), "
                          f"not the string {extensions!r}")
    exts = tuple(str(e).lower() for e in extensions)
    for e in exts:
        if not e.startswith(".") or len(e) < 2:
            raise PluginError(f"{kind} {name!r}: extension {e!r} must start with a dot, e.g. '.bvh'")
    return exts


@dataclass(frozen=True)
class ReaderSpec:
    """A reader: ``read(path, options) -> Clip`` for files ending in one of ``extensions``."""

    name: str
    extensions: tuple[str, ...]
    read: Callable[["Path", Mapping[str, Any]], "Clip"]
    description: str = ""

    def __post_init__(self) -> None:
        _check_name("reader", self.name)
        object.__setattr__(self, "extensions", _check_extensions("reader", self.name, self.extensions))
        if not callable(self.read):
            raise PluginError(f"reader {self.name!r}: read must be callable")


@dataclass(frozen=True)
class WriterSpec:
    """A writer: ``write(clip, path, options)`` for outputs ending in one of ``extensions``.

    ``path`` is a temporary file with the final suffix; the host renames it when write returns.
    """

    name: str
    extensions: tuple[str, ...]
    write: Callable[["Clip", "Path", Mapping[str, Any]], None]
    description: str = ""

    def __post_init__(self) -> None:
        _check_name("writer", self.name)
        object.__setattr__(self, "extensions", _check_extensions("writer", self.name, self.extensions))
        if not callable(self.write):
            raise PluginError(f"writer {self.name!r}: write must be callable")


@dataclass(frozen=True)
class EstimatorSpec:
    """An emotion-component estimator.

    estimate(neutral, emotional, params) -> EmotionComponent
        neutral and emotional are Clips of one action with the same joint names (the host
        matches joints before calling).
    apply(component, target, intensity, params) -> Clip
        the target with the component added; intensity 0 must return the target unchanged,
        1 the estimator's full effect.
    default_params: the parameter names the estimator accepts, with their defaults.
    check_params: optional ``check_params(merged) -> merged``: the estimator's own checks
        (ranges, choices), raising UsdemoError; the host calls it before any input is read,
        so a bad ``--param`` fails at once rather than after reading the clips.
    version: recorded in every component; ``apply`` refuses components of another estimator.
    """

    name: str
    description: str
    estimate: Callable[["Clip", "Clip", Mapping[str, Any]], "EmotionComponent"]
    apply: Callable[["EmotionComponent", "Clip", float, Mapping[str, Any]], "Clip"]
    version: str = "1"
    default_params: Mapping[str, Any] = field(default_factory=dict)
    check_params: Callable[[Mapping[str, Any]], Mapping[str, Any]] | None = None

    def __post_init__(self) -> None:
        _check_name("estimator", self.name)
        if not callable(self.estimate) or not callable(self.apply):
            raise PluginError(f"estimator {self.name!r}: estimate and apply must be callable")
        if self.check_params is not None and not callable(self.check_params):
            raise PluginError(f"estimator {self.name!r}: check_params must be callable")
        object.__setattr__(self, "default_params", dict(self.default_params))


@dataclass(frozen=True)
class PostProcessSpec:
    """A post-process: a pass the host runs on an estimator's output, after ``apply``.

    run(target, output, params) -> Clip
        target: T as the estimator received it; output: O, the estimator's result (the same
        joints; its frame count may differ when the estimator retimed T); params: every
        declared parameter, typed. Returns the new output, or ``output`` itself when it has
        nothing to do. It must keep O's joints (and should keep its frame count and fps).
    params: ``{name: Param}``, every parameter it takes (:class:`usdemo.params.Param`).
    version: recorded in the output's provenance with the params.
    """

    name: str
    description: str
    run: Callable[["Clip", "Clip", Mapping[str, Any]], "Clip"]
    version: str = "1"
    params: Mapping[str, Param] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_name("post-process", self.name)
        _check_callable("post-process", self.name, "run", self.run, ("target", "output", "params"))
        if not isinstance(self.version, str) or not self.version.strip():
            raise PluginError(f"post-process {self.name!r}: version must be a non-empty string")
        if not isinstance(self.params, Mapping):
            raise PluginError(f"post-process {self.name!r}: params must be a mapping of names to Param")
        for key, p in self.params.items():
            if not isinstance(p, Param):
                raise PluginError(f"post-process {self.name!r}: parameter {key!r} must be a usdemo.params.Param, "
                                  f"not {type(p).__name__}")
        object.__setattr__(self, "params", dict(self.params))
