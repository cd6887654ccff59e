"""What a carry layer holds: per ordered pair of actions, how each part of an emotion carries.

For a pair (A, C) and a part p of :data:`usdemo.carry.parts.PARTS`, ``beta[p]`` (J,) holds one
coefficient per joint (timing: one for the clip): the part measured between a neutral and an
emotional take of action A, times beta, is the prediction of the same part in action C with the
same emotion. beta = 1 is "carries as is", 0 "does not carry", -1 "turns the other way" (a
style that doubles an amplitude in A and halves it in C).

``recognition`` holds the action signature (:mod:`usdemo.estimators.relation_aware.relation`) of
every neutral clip of the library, so the actions of B and T are recognised from the layer
alone.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

FORMAT_VERSION = 1


@dataclass(frozen=True)
class PairMap:
    """The mapping of one ordered pair of actions (module docstring).

    styles: the styles it was fitted on (``session/style``); beta: part -> (J,) coefficients
    (timing (1,)); overall: part -> the all-joint coefficient the per-joint ones are shrunk toward;
    held_out: part -> share of the "carries as is" prediction error removed on held-out styles
    (leave one style out; NaN with fewer than two styles)."""

    source: str
    target: str
    styles: tuple[str, ...]
    beta: dict[str, np.ndarray]
    overall: dict[str, float]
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
    recognition: tuple[NeutralSignature, ...]
    params: dict[str, Any] = field(default_factory=dict)
    sources: tuple[dict[str, str], ...] = ()
    format_version: int = FORMAT_VERSION

    def pair(self, source: str, target: str) -> PairMap | None:
        return self.pairs.get((source, target))

    def summary(self) -> dict[str, Any]:
        """JSON-able: actions, styles, and per pair the styles it rests on and its held-out quality."""
        def num(x: float) -> float | None:
            return round(float(x), 4) if np.isfinite(x) else None
        return {
            "neutral": self.neutral, "actions": list(self.actions), "styles": list(self.styles),
            "joints": len(self.joints), "neutral_clips": len(self.recognition), "params": dict(self.params),
            "sources": len(self.sources),
            "pairs": [{"source": m.source, "target": m.target, "styles": len(m.styles),
                       "overall": {k: num(v) for k, v in m.overall.items()},
                       "held_out": {k: num(v) for k, v in m.held_out.items()}}
                      for m in self.pairs.values()],
        }
