"""Parameter tables and input checks that estimators share (built-ins and plugins alike).

An estimator declares its parameters once, as ``{name: Param(default, description, ...)}``;
:func:`resolve_params` layers overrides (a component's stored params, then the caller's) over
the defaults and coerces them by the default's type, so CLI strings (``--param box_trim=0.1``)
and Python values are treated alike. Every refusal is a :class:`UsdemoError` naming the
estimator, the key and what was expected.
"""
from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .clip import Clip
from .errors import PluginError, UsdemoError

if TYPE_CHECKING:
    from .component.model import EmotionComponent

TRUE_WORDS = ("true", "yes", "on", "1")
FALSE_WORDS = ("false", "no", "off", "0")
_TRUE = {"true", "yes", "on"}
_FALSE = {"false", "no", "off"}
_INT = re.compile(r"^[+-]?\d+$")


# -- parameters -------------------------------------------------------------------------------
def parse_value(text: str) -> bool | int | float | str:
    """``"3"`` -> 3, ``"1e-3"`` -> 0.001, ``"true"``/``"no"`` -> bool, anything else a string."""
    t = text.strip()
    low = t.lower()
    if low in _TRUE:
        return True
    if low in _FALSE:
        return False
    if _INT.match(t):
        return int(t)
    try:
        v = float(t)
    except ValueError:
        return text
    return v


def parse_params(items: Iterable[str] | None) -> dict[str, Any]:
    """``["KEY=VALUE", ...]`` (from ``--param``) -> dict with numbers and bools parsed."""
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsdemoError(f"--param {item!r}: expected KEY=VALUE")
        if key in out:
            raise UsdemoError(f"--param {key} is given twice")
        out[key] = parse_value(value)
    return out





@dataclass(frozen=True)
class Param:
    """One estimator parameter.

    default: its value and its type (bool, str with ``choices``, or a number).
    description: one line for docs and ``usdemo plugins``.
    choices: the allowed strings, for a string parameter.
    minimum, maximum: bounds for a number; ``minimum`` is inclusive unless ``above`` (strictly
      greater), ``maximum`` is exclusive. A number is a float (bools are refused).
    """

    default: Any
    description: str
    choices: tuple[str, ...] | None = None
    minimum: float | None = None
    maximum: float | None = None
    above: bool = False

    def expected(self) -> str:
        """What a number must be, for messages: "a number in [0, 1)", "a number > 0", ..."""
        if self.minimum is not None and self.maximum is not None:
            return f"a number in {'(' if self.above else '['}{_num(self.minimum)}, {_num(self.maximum)})"
        if self.minimum is not None:
            return f"a number {'>' if self.above else '>='} {_num(self.minimum)}"
        if self.maximum is not None:
            return f"a number < {_num(self.maximum)}"
        return "a finite number"

    def coerce(self, estimator: str, key: str, raw: Any) -> Any:
        where = f"{estimator} parameter {key}={raw!r}"
        if self.choices is not None:
            if str(raw) not in self.choices:
                raise UsdemoError(f"{where}: expected one of {', '.join(self.choices)}")
            return str(raw)
        if isinstance(self.default, bool):
            if isinstance(raw, str) and raw.lower() in TRUE_WORDS + FALSE_WORDS:
                raw = raw.lower() in TRUE_WORDS
            if not isinstance(raw, (bool, np.bool_)):
                raise UsdemoError(f"{where}: expected true or false")
            return bool(raw)
        if isinstance(raw, (bool, np.bool_)):
            raise UsdemoError(f"{where}: expected a number")
        try:
            val = float(raw)
        except (TypeError, ValueError):
            raise UsdemoError(f"{where}: expected a number") from None
        ok = math.isfinite(val)
        if ok and self.minimum is not None:
            ok = val > self.minimum if self.above else val >= self.minimum
        if ok and self.maximum is not None:
            ok = val < self.maximum
        if not ok:
            raise UsdemoError(f"{where}: expected {self.expected()}")
        return val


def _num(x: float) -> str:
    return f"{x:g}"


def defaults(params: Mapping[str, Param]) -> dict[str, Any]:
    """``{name: default}``, for ``EstimatorSpec.default_params``."""
    return {k: p.default for k, p in params.items()}


def resolve_params(estimator: str, params: Mapping[str, Param],
                   *layers: Mapping[str, Any] | None) -> dict[str, Any]:
    """Defaults overridden by each layer in turn, each value coerced and checked."""
    out = defaults(params)
    for layer in layers:
        for key, raw in (layer or {}).items():
            if key not in params:
                raise UsdemoError(f"estimator {estimator!r} has no parameter {key!r} "
                                  f"(known: {', '.join(params)})")
            out[key] = raw
    return {k: params[k].coerce(estimator, k, v) for k, v in out.items()}


def stored_params(params: Mapping[str, Param], component_params: Mapping[str, Any]) -> dict[str, Any]:
    """The component's recorded params that this estimator still knows (others are ignored)."""
    return {k: v for k, v in component_params.items() if k in params}


def require_frames(estimator: str, clip: Clip, role: str, minimum: int, why: str = "") -> None:
    """Refuse a clip with fewer than ``minimum`` frames, naming the role and the file."""
    if clip.n_frames < minimum:
        where = f" ({clip.source.path})" if clip.source.path else ""
        reason = f" ({why})" if why else ""
        raise UsdemoError(f"the {role} clip{where} has {clip.n_frames} frame(s); {estimator} needs at least "
                          f"{minimum}{reason}", path=clip.source.path)


def require_same_joints(estimator: str, neutral: Clip, emotional: Clip) -> None:
    """Refuse a neutral/emotional pair whose joints differ (the host matches them by name first)."""
    if neutral.joints != emotional.joints:
        raise UsdemoError(f"{estimator}: the neutral and emotional clips must have the same joints in the "
                          "same order (match them by name first)")


def check_intensity(intensity: Any) -> float:
    """``intensity`` as a finite float (strings are parsed); UsdemoError otherwise."""
    value = intensity
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            raise UsdemoError(f"intensity must be a number, got {intensity!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise UsdemoError(f"intensity must be a number, got {intensity!r}")
    value = float(value)
    if not math.isfinite(value):
        raise UsdemoError(f"intensity must be a finite number, got {intensity!r}")
    return value


def check_component(estimator: str, component: "EmotionComponent", version: str | None = None) -> None:
    """Refuse, in ``apply``, a component another estimator made (or, given ``version``, another
    version of this one): PluginError naming the estimator to use."""
    if component.estimator != estimator:
        raise PluginError(f"this component was made by estimator {component.estimator!r}; {estimator} cannot "
                          f"apply it (use --estimator {component.estimator})")
    if version is not None and str(component.estimator_version) != version:
        raise PluginError(f"component from {estimator} version {component.estimator_version!r}; this is "
                          f"version {version}")
