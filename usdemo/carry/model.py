"""What a carry layer holds: the library's emotions measured in each action, and per ordered
pair of actions how well they predict one action from the other.

``samples[(style, action)]``: part -> vector (:mod:`usdemo.carry.parts`) of that style in that
action; a pair (A, C) maps an emotion through the styles that hold both (:mod:`.learn`,
:func:`CarryModel.predict`). ``recognition`` holds the action signature
(:mod:`usdemo.estimators.relation_aware.relation`) of every neutral clip of the library, so the
actions of B and T are recognised from the layer alone.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

FORMAT_VERSION = 1


@dataclass(frozen=True)
class PairMap:
    """The mapping of one ordered pair of actions (module docstring).

    styles: the styles it rests on (``session/style``); held_out: part -> share of the "carries
    as is" prediction error removed on held-out styles (leave one style out; NaN with fewer than
    two styles)."""

    source: str
    target: str
    styles: tuple[str, ...]
    held_out: dict[str, float]


@dataclass(frozen=True)
class NeutralSignature:
    """A labelled neutral clip of the library: its action and signature over the layer's joints."""

    action: str
    session: str
    path: str
    sigma: np.ndarray      # (J,) rad/s
    posture: np.ndarray    # (J, 4)


@dataclass(frozen=True)
class CarryModel:
    """A learned carry layer (module docstring)."""

    joints: tuple[str, ...]
    neutral: str
    actions: tuple[str, ...]
    styles: tuple[str, ...]
    pairs: dict[tuple[str, str], PairMap]
    samples: dict[tuple[str, str], dict[str, np.ndarray]]
    recognition: tuple[NeutralSignature, ...]
    params: dict[str, Any] = field(default_factory=dict)
    sources: tuple[dict[str, str], ...] = ()
    format_version: int = FORMAT_VERSION

    def pair(self, source: str, target: str) -> PairMap | None:
        return self.pairs.get((source, target))

    def predict(self, pair: PairMap, x: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The parts x (part -> vector over the layer's joints) of an emotion in ``pair.source``
        carried to ``pair.target`` (:func:`usdemo.carry.learn.predict`)."""
        from .learn import predict
        xs = [self.samples[(s, pair.source)] for s in pair.styles]
        ys = [self.samples[(s, pair.target)] for s in pair.styles]
        return predict(xs, ys, x, float(self.params.get("lambda", 0.1)))

    def summary(self) -> dict[str, Any]:
        """JSON-able: actions, styles, and per pair the styles it rests on and its held-out quality."""
        def num(x: float) -> float | None:
            return round(float(x), 4) if np.isfinite(x) else None
        return {
            "neutral": self.neutral, "actions": list(self.actions), "styles": list(self.styles),
            "joints": len(self.joints), "neutral_clips": len(self.recognition), "params": dict(self.params),
            "sources": len(self.sources),
            "pairs": [{"source": m.source, "target": m.target, "styles": len(m.styles),
                       "held_out": {k: num(v) for k, v in m.held_out.items()}}
                      for m in self.pairs.values()],
        }
