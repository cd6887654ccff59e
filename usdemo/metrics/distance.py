"""The style distance d(X, G) and the share of the gap closed.

d combines four style statistics of :mod:`usdemo.metrics.style`, each made dimensionless by a
scale at which a difference is clearly visible (so that 1 means "clearly different" for every
term and the terms can be averaged):

    sigma term   mean_j | ln( max(s_X,j, e_s) / max(s_G,j, e_s) ) | / ln 1.5
                 s = sigma per second (rad/s), e_s = 0.1 rad/s; joints still in both are skipped
    box term     mean_j,w | ln( max(w_X, e_w) / max(w_G, e_w) ) | / ln 1.5
                 w = latitude and longitude widths of the axis box, e_w = 0.05 rad
    posture term mean_j angle(P_X,j, P_G,j) / 10 deg      (style postures, geodesic)
    lean term    | lean_X - lean_G | / 5 deg               (mean signed trunk lean)

    d(X, G) = (sigma + box + posture + lean) / 4

Joints are matched by name; a joint without a statistic (NaN: no bone child, static root) is
skipped in that term. Ratios (logs) make the sigma and box terms independent of bone lengths
and of the unit; angles are unit-free. Speed is not in d: sigma per second already changes
when a motion is retimed, and the gait period is reported on its own
(:mod:`usdemo.metrics.timing`).

With several captured takes G_1..G_n of the truth, d(X, G) is the mean of d(X, G_k), and the
take-to-take distance (the noise floor) is the mean of d(G_i, G_k) over pairs i < k.

Share of the gap closed by a generated O over the unchanged target T:

    gap_closed = 1 - d(O, G) / d(T, G)

0: no better than leaving T unchanged; 1: O matches the capture; negative: O is further from
the capture than T. The floor gives the best a method can be expected to reach:
ceiling = 1 - floor / d(T, G).
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..clip import Clip
from ..errors import UsdemoError
from .style import StyleStats, _angle_nan, style_stats

SIGMA_FLOOR = 0.1            # rad/s: slower joints count as still
BOX_FLOOR = 0.05             # rad: narrower boxes count as this narrow (hinge joints)
RATIO_SCALE = math.log(1.5)  # a 1.5x change of sigma or box width is one unit
POSTURE_SCALE = math.radians(10.0)
LEAN_SCALE = math.radians(5.0)
TERMS = ("sigma", "box", "posture", "lean")


@dataclass(frozen=True)
class StyleDistance:
    """d and its four terms (dimensionless, see the module docstring)."""

    d: float
    sigma: float
    box: float
    posture: float
    lean: float

    def as_dict(self) -> dict[str, float]:
        return {"d": self.d, "sigma": self.sigma, "box": self.box, "posture": self.posture,
                "lean": self.lean}


def _nanmean(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else 0.0


def stats_distance(x: StyleStats, g: StyleStats) -> StyleDistance:
    """d between two clips' style statistics, over the joints both have."""
    names = [n for n in x.joints if n in set(g.joints)]
    if not names:  # a user's input (a case's G from another skeleton), not a bug: a UsdemoError
        raise UsdemoError(f"the clips share no joint names ({', '.join(x.joints[:4])}, ... against "
                          f"{', '.join(g.joints[:4])}, ...)")
    x, g = x.select(names), g.select(names)
    sx, sg = x.sigma_second, g.sigma_second
    moving = (np.nan_to_num(sx) >= SIGMA_FLOOR) | (np.nan_to_num(sg) >= SIGMA_FLOOR)
    with np.errstate(invalid="ignore"):
        ls = np.abs(np.log(np.maximum(sx, SIGMA_FLOOR) / np.maximum(sg, SIGMA_FLOOR)))
        lb = np.abs(np.log(np.maximum(x.box, BOX_FLOOR) / np.maximum(g.box, BOX_FLOOR)))
    sigma = _nanmean(ls[moving]) / RATIO_SCALE
    box = _nanmean(lb) / RATIO_SCALE
    posture = _nanmean(_angle_nan(x.posture, g.posture)) / POSTURE_SCALE
    lean = abs(x.lean - g.lean) / LEAN_SCALE
    return StyleDistance(d=(sigma + box + posture + lean) / 4, sigma=sigma, box=box, posture=posture,
                         lean=lean)


def style_distance(x: Clip | StyleStats, g: Clip | StyleStats) -> StyleDistance:
    """d(X, G) for clips (or their precomputed :class:`StyleStats`)."""
    sx = x if isinstance(x, StyleStats) else style_stats(x)
    sg = g if isinstance(g, StyleStats) else style_stats(g)
    return stats_distance(sx, sg)


def mean_distance(x: Clip | StyleStats, takes: Sequence[Clip | StyleStats]) -> StyleDistance:
    """d(X, G) averaged term by term over the captured takes of G."""
    if not takes:
        raise ValueError("no take of G to compare with")
    ds = [style_distance(x, g) for g in takes]
    return StyleDistance(*(float(np.mean([getattr(d, k) for d in ds])) for k in ("d",) + TERMS))


def noise_floor(takes: Sequence[Clip | StyleStats]) -> float:
    """Mean d(G_i, G_k) over pairs of takes; NaN with fewer than two takes."""
    stats = [t if isinstance(t, StyleStats) else style_stats(t) for t in takes]
    pairs = list(itertools.combinations(stats, 2))
    if not pairs:
        return float("nan")
    return float(np.mean([stats_distance(a, b).d for a, b in pairs]))


def gap_closed(d_og: float, d_tg: float) -> float:
    """1 - d(O, G) / d(T, G); NaN when T already equals G (d(T, G) = 0)."""
    if not d_tg > 0:
        return float("nan")
    return 1.0 - d_og / d_tg
