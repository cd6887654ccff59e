"""Estimator parameters: the one mechanism every estimator (built-in or plugin) declares them with.

An estimator's record (:class:`usdemo.records.EstimatorSpec`) declares its parameters as
``{name: Param(default, description, ...)}``. The host resolves them once per call
(:func:`resolve`): the defaults, then the component's stored values (for ``apply``), then the
caller's (``--param KEY=VALUE``, a job or case file, a Python dict), each value parsed by its
Param, and hands the estimator a complete dict of typed values. An unknown key or a bad value is
refused with one line naming the estimator and the key, before any input is read.

Types, from the default (and ``choices``):

==========  ==============================================  =====================================
kind        a default of                                    accepts
==========  ==============================================  =====================================
``bool``    ``True`` / ``False``                            a bool; true/yes/on/1, false/no/off/0
``int``     an int                                          an integer (``"4"``, ``4``, ``4.0``)
``float``   a float                                         a finite number (``"0.1"``, ``1``)
``choice``  a str, with ``choices``                         one of the choices
==========  ==============================================  =====================================

``minimum`` (inclusive, or exclusive with ``above=True``) and ``maximum`` (exclusive) bound
numbers.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import PluginError, UsdemoError

TRUE_WORDS = ("true", "yes", "on", "1")
FALSE_WORDS = ("false", "no", "off", "0")
KINDS = ("bool", "int", "float", "choice")


def _num(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Param:
    """One estimator parameter (see the module docstring for the kinds).

    default: its value, which sets its kind. description: one line for docs and
    ``usdemo plugins``. choices: the allowed strings of a choice. minimum, maximum, above:
    bounds of a number.
    """

    default: Any
    description: str
    choices: tuple[str, ...] | None = None
    minimum: float | None = None
    maximum: float | None = None
    above: bool = False

    @property
    def kind(self) -> str:
        """``"bool"``, ``"int"``, ``"float"`` or ``"choice"``."""
        if isinstance(self.default, bool):
            return "bool"
        if self.choices is not None:
            return "choice"
        if isinstance(self.default, int):
            return "int"
        return "float"

    def check(self, estimator: str, key: str, owner: str = "estimator") -> None:
        """PluginError unless this is a well-formed declaration (called when a record is made);
        ``owner`` names the kind of record in messages (``"post-process"``)."""
        where = f"{owner} {estimator!r} parameter {key!r}"
        d = self.default
        if self.choices is not None:
            if isinstance(self.choices, str) or not all(isinstance(c, str) for c in self.choices):
                raise PluginError(f"{where}: choices must be a tuple of strings")
            if d not in self.choices:
                raise PluginError(f"{where}: the default {d!r} is not one of its choices")
            return
        if isinstance(d, str):
            raise PluginError(f"{where}: a string parameter needs choices (kinds: {', '.join(KINDS)})")
        if isinstance(d, bool):
            return
        if not isinstance(d, (int, float)) or isinstance(d, np.generic):
            raise PluginError(f"{where}: the default {d!r} is not a bool, int, float or choice")
        _parse(self, estimator, key, d, owner)  # the default itself must be in range

    def expected(self) -> str:
        """What a value must be, for messages: "an integer >= 1", "a number in [0, 1)", ..."""
        if self.kind == "bool":
            return "true or false"
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices or ())
        what = "an integer" if self.kind == "int" else "a number"
        if self.minimum is not None and self.maximum is not None:
            return f"{what} in {'(' if self.above else '['}{_num(self.minimum)}, {_num(self.maximum)})"
        if self.minimum is not None:
            return f"{what} {'>' if self.above else '>='} {_num(self.minimum)}"
        if self.maximum is not None:
            return f"{what} < {_num(self.maximum)}"
        return what if self.kind == "int" else "a finite number"

    def parse(self, estimator: str, key: str, raw: Any, owner: str = "estimator") -> Any:
        """``raw`` (a string from the command line or a file, or a Python value) as this
        parameter's type; a UsdemoError naming the estimator (the ``owner``) and the key otherwise."""
        where = param_where(estimator, key, raw, owner)
        kind = self.kind
        if kind == "choice":
            if not isinstance(raw, str) or raw not in (self.choices or ()):
                raise UsdemoError(f"{where}: expected {self.expected()}")
            return raw
        if kind == "bool":
            if isinstance(raw, str) and raw.strip().lower() in TRUE_WORDS + FALSE_WORDS:
                return raw.strip().lower() in TRUE_WORDS
            if isinstance(raw, (bool, np.bool_)):
                return bool(raw)
            raise UsdemoError(f"{where}: expected true or false")
        if isinstance(raw, (bool, np.bool_)):
            raise UsdemoError(f"{where}: expected {self.expected()}")
        try:
            val = float(raw.strip()) if isinstance(raw, str) else float(raw)
        except (TypeError, ValueError):
            raise UsdemoError(f"{where}: expected {self.expected()}") from None
        ok = math.isfinite(val) and (kind == "float" or val.is_integer())
        if ok and self.minimum is not None:
            ok = val > self.minimum if self.above else val >= self.minimum
        if ok and self.maximum is not None:
            ok = val < self.maximum
        if not ok:
            raise UsdemoError(f"{where}: expected {self.expected()}")
        return int(val) if kind == "int" else val


def param_where(estimator: str, key: str, value: Any, owner: str = "estimator") -> str:
    """``estimator 'NAME' parameter KEY=VALUE``: how every parameter error starts (``owner``:
    ``"post-process"`` for a post-process's)."""
    return f"{owner} {estimator!r} parameter {key}={value!r}"


def param_error(estimator: str, key: str, value: Any, message: str) -> UsdemoError:
    """The error for a parameter value an estimator refuses itself (a check one ``Param``'s
    range cannot express, e.g. one parameter below another): the same one-line shape as the
    host's, ``estimator 'NAME' parameter KEY=VALUE: message``. Raise it."""
    return UsdemoError(f"{param_where(estimator, key, value)}: {message}")


def defaults(params: Mapping[str, Param]) -> dict[str, Any]:
    """``{name: default}``."""
    return {k: p.default for k, p in params.items()}


def resolve(estimator: str, params: Mapping[str, Param], *layers: Mapping[str, Any] | None,
            stored: Mapping[str, Any] | None = None, owner: str = "estimator") -> dict[str, Any]:
    """Every parameter's typed value: the defaults, then ``stored`` (a component's recorded
    params: keys this estimator no longer declares are ignored), then each layer in turn (an
    unknown key is an error listing the known ones). ``owner`` names the kind of record in
    messages (a post-process's params are resolved the same way)."""
    out = defaults(params)
    for key, raw in (stored or {}).items():
        if key in params:
            out[key] = _parse(params[key], estimator, key, raw, owner)
    for layer in layers:
        for key, raw in (layer or {}).items():
            if key not in params:
                known = ", ".join(sorted(params)) or "none"
                raise UsdemoError(f"{owner} {estimator!r} has no parameter {key!r} (known: {known})")
            out[key] = _parse(params[key], estimator, key, raw, owner)
    return out


def _parse(param: Param, name: str, key: str, raw: Any, owner: str) -> Any:
    # ``owner`` only when it is not the default, so that a Param subclass overriding
    # parse(estimator, key, raw) keeps working for estimators
    return param.parse(name, key, raw) if owner == "estimator" else param.parse(name, key, raw, owner=owner)
