"""The emotion component: what an estimator extracts from a neutral/emotional pair.

A component is a file of its own (``*.emotion.usda``) so a studio can extract once and apply
to many clips. It holds:
  estimator, estimator_version: who made it (``apply`` refuses another estimator's component);
  format_version: of this file format (a newer one is refused);
  params: the estimator parameters used;
  joints: (J,) joint names the per-joint values refer to;
  values: name -> array whose first axis is J (e.g. ``alpha`` (J,), or Fourier
    coefficients (J, K, 3)); float64;
  frame_ratio: n_E / n_B (or the estimator's timing ratio), applied to the target's length;
  sources: list of {"role": "neutral"|"emotional", "path", "sha256"};
  fallbacks: list of {"joint", "quantity", "reason"}: where a value could not be measured
    and a fallback was used;
  extra: anything else JSON-able the estimator wants to keep; ``extra["up_axis"]`` ("Y" or "Z")
    is set by :func:`usdemo.emotion_transfer.extract`: the up axis of the neutral clip, the world
    the component was measured in (``apply`` poses a target of the other axis in it).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import UsdemoError

FORMAT_VERSION = 1


@dataclass(frozen=True, eq=False)
class EmotionComponent:
    estimator: str
    estimator_version: str
    joints: tuple[str, ...]
    values: Mapping[str, np.ndarray]
    frame_ratio: float = 1.0
    params: Mapping[str, Any] = field(default_factory=dict)
    sources: Sequence[Mapping[str, str]] = ()
    fallbacks: Sequence[Mapping[str, str]] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)
    format_version: int = FORMAT_VERSION

    def __post_init__(self) -> None:
        joints = tuple(str(j) for j in self.joints)
        object.__setattr__(self, "joints", joints)
        vals: dict[str, np.ndarray] = {}
        for k, v in self.values.items():
            a = np.array(v, dtype=np.float64)
            if a.ndim < 1 or a.shape[0] != len(joints):
                raise UsdemoError(f"component value {k!r} has shape {a.shape}; its first axis must be "
                                  f"the {len(joints)} joints")
            if not np.all(np.isfinite(a)):
                raise UsdemoError(f"component value {k!r} holds non-finite numbers")
            a.setflags(write=False)
            vals[str(k)] = a
        object.__setattr__(self, "values", vals)
        if not (np.isfinite(self.frame_ratio) and self.frame_ratio > 0):
            raise UsdemoError(f"frame_ratio must be positive and finite, got {self.frame_ratio!r}")
        object.__setattr__(self, "frame_ratio", float(self.frame_ratio))
        object.__setattr__(self, "params", dict(self.params))
        object.__setattr__(self, "sources", [dict(s) for s in self.sources])
        object.__setattr__(self, "fallbacks", [dict(f) for f in self.fallbacks])
        object.__setattr__(self, "extra", dict(self.extra))

    def value(self, name: str) -> np.ndarray:
        try:
            return self.values[name]
        except KeyError:
            raise UsdemoError(f"component from {self.estimator!r} has no value {name!r}") from None
