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
  declared on the record as :class:`~usdemo.params.Param` (bool, int, float or choice); the host
  resolves them once and hands ``estimate`` and ``apply`` a complete ``dict`` of typed values.

Every callable a record holds is checked when the record is made: ``inspect.signature`` must
accept the arguments the host passes (the :class:`Estimator` protocol for estimators), so a
plugin with a wrong signature is refused at registration, naming it, not at its first use.

A post-process (:class:`PostProcessSpec`) runs after an estimator's ``apply``:
``run(target, output, params) -> Clip``; the host's built-in one plants the feet
(:mod:`usdemo.feet`).
"""
from __future__ import annotations

import inspect
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from .errors import PluginError, UsdemoError
from .params import Param, defaults, resolve

if TYPE_CHECKING:
    from pathlib import Path

    from .clip import Clip
    from .component.model import EmotionComponent

__all__ = ["Estimator", "EstimatorSpec", "Param", "PostProcessSpec", "ReaderSpec", "WriterSpec"]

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


def _checked_params(kind: str, name: str, params: Any) -> dict[str, Param]:
    """``params`` as a dict of well-formed :class:`Param` declarations; PluginError naming the
    record (``kind`` ``name``) otherwise."""
    if not isinstance(params, Mapping):
        raise PluginError(f"{kind} {name!r}: params must be a mapping of names to Param")
    for key, p in params.items():
        if not isinstance(p, Param):
            raise PluginError(f"{kind} {name!r}: parameter {key!r} must be a usdemo.params.Param, "
                              f"not {type(p).__name__}")
        if kind == "estimator":  # a Param subclass may override check(estimator, key)
            p.check(name, key)
        else:
            p.check(name, key, owner=kind)
    return dict(params)


def _protocol_args(method: Callable) -> tuple[str, ...]:
    """The positional parameter names of a protocol method, without ``self``."""
    return tuple(inspect.signature(method).parameters)[1:]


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
        _check_callable("reader", self.name, "read", self.read, ("path", "options"))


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
        _check_callable("writer", self.name, "write", self.write, ("clip", "path", "options"))


class Estimator(Protocol):
    """What an estimator provides: the two functions its :class:`EstimatorSpec` holds.

    The host calls them only with what the record promises to handle: clips of at least
    ``min_frames`` frames, ``params`` complete and typed (every declared :class:`Param`), a
    component this estimator made with a version of the same major number, and an intensity
    other than 0 (the host returns the target itself for 0).
    """

    def estimate(self, neutral: "Clip", emotional: "Clip", params: Mapping[str, Any]) -> "EmotionComponent":
        """The component of ``emotional`` relative to ``neutral``: Clips of one action with the
        same joints in the same order and the same up axis (the host matches them first)."""
        ...

    def apply(self, component: "EmotionComponent", target: "Clip", intensity: float,
              params: Mapping[str, Any]) -> "Clip":
        """``target`` with ``component`` added at ``intensity`` (1: the estimator's full effect;
        the component is re-keyed to the target's joint names, target joints it lacks keep their
        motion); the result has the target's joints."""
        ...


_VERSION = re.compile(r"^\d+(\.\d+)*$")
#: The intensities an estimator takes when its record does not say: none below 0, up to double.
DEFAULT_INTENSITY_RANGE = (0.0, 2.0)


@dataclass(frozen=True)
class EstimatorSpec:
    """An emotion-component estimator.

    estimate, apply: the :class:`Estimator` protocol's functions (signatures checked here).
    version: ``MAJOR[.MINOR...]``, recorded in every component. The host applies a component
      with the estimator that made it when the installed version has the same MAJOR number
      (``1.1`` applies components of ``1`` and ``1.2``); another major number is refused with
      "extract it again". Raise the major number when old components would be misread.
    params: ``{name: Param}``, every parameter the estimator takes (:mod:`usdemo.params`).
    min_frames: the fewest frames the estimator can use in each clip (neutral, emotional,
      target); the host refuses shorter clips, naming the file and ``min_frames_reason``.
    intensity_range: ``(lowest, highest)`` intensity the estimator's output stays meaningful
      at, both included; it must hold 0 (the target unchanged) and 1 (the full component).
      The host refuses any other intensity with one line before reading a clip, and
      ``usdemo plugins`` lists it. A range below 0 says the estimator documents what a
      negative intensity does (the emotion taken away); the built-ins do not.
    """

    name: str
    description: str
    estimate: Callable[["Clip", "Clip", Mapping[str, Any]], "EmotionComponent"]
    apply: Callable[["EmotionComponent", "Clip", float, Mapping[str, Any]], "Clip"]
    version: str = "1"
    params: Mapping[str, Param] = field(default_factory=dict)
    min_frames: int = 3
    min_frames_reason: str = ""
    intensity_range: tuple[float, float] = DEFAULT_INTENSITY_RANGE

    def __post_init__(self) -> None:
        _check_name("estimator", self.name)
        _check_callable("estimator", self.name, "estimate", self.estimate, _protocol_args(Estimator.estimate))
        _check_callable("estimator", self.name, "apply", self.apply, _protocol_args(Estimator.apply))
        if not isinstance(self.version, str) or not _VERSION.match(self.version):
            raise PluginError(f"estimator {self.name!r}: version {self.version!r} must be MAJOR[.MINOR...], "
                              "e.g. '1' or '2.1'")
        if isinstance(self.min_frames, bool) or not isinstance(self.min_frames, int) or self.min_frames < 1:
            raise PluginError(f"estimator {self.name!r}: min_frames must be a positive integer")
        object.__setattr__(self, "params", _checked_params("estimator", self.name, self.params))
        try:
            lo, hi = (float(x) for x in self.intensity_range)
        except (TypeError, ValueError):
            raise PluginError(f"estimator {self.name!r}: intensity_range must be (lowest, highest)") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= 0.0 and hi >= 1.0):
            raise PluginError(f"estimator {self.name!r}: intensity_range {self.intensity_range!r} must be "
                              "finite and hold 0 and 1")
        object.__setattr__(self, "intensity_range", (lo, hi))

    def check_intensity(self, intensity: float) -> float:
        """``intensity`` if it lies in :attr:`intensity_range`; a UsdemoError in one line otherwise."""
        lo, hi = self.intensity_range
        if not lo <= intensity <= hi:
            neg = "" if lo < 0 else "; negative values are refused"
            raise UsdemoError(f"estimator {self.name!r} takes an intensity from {lo:g} to {hi:g} (0 = the "
                              f"target unchanged, 1 = the full component, more exaggerates){neg}; got {intensity:g}")
        return intensity

    @property
    def default_params(self) -> dict[str, Any]:
        """``{name: default}`` of every parameter."""
        return defaults(self.params)

    @property
    def major_version(self) -> str:
        return self.version.split(".")[0]

    def resolve(self, *layers: Mapping[str, Any] | None, stored: Mapping[str, Any] | None = None
                ) -> dict[str, Any]:
        """Every parameter's typed value (:func:`usdemo.params.resolve`): defaults, then
        ``stored`` (a component's), then each layer."""
        return resolve(self.name, self.params, *layers, stored=stored)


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
        object.__setattr__(self, "params", _checked_params("post-process", self.name, self.params))

    def resolve(self, *layers: Mapping[str, Any] | None) -> dict[str, Any]:
        """Every parameter's typed value (:func:`usdemo.params.resolve`): defaults, then each layer."""
        return resolve(self.name, self.params, *layers, owner="post-process")
