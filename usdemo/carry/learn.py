"""Learn a carry layer from a library: how each part of an emotion maps from action A to action C.

For a pair (A, C), a part p and a joint j, with x_s, y_s the part's vectors (:mod:`.parts`) of
style s in A and in C (each averaged over the style's takes), over the n styles both actions
hold:

    Sxy_j = sum_s x_s . y_s,   Sxx_j = sum_s |x_s|^2,   m_j = Sxx_j / n   (one style's worth)
    overall  b   = (sum_j Sxy_j + lambda_overall m) / (sum_j Sxx_j + lambda_overall m)
    per joint b_j = (Sxy_j + lambda_joint m_j b) / (Sxx_j + lambda_joint m_j)

the least-squares coefficient of y on x (no intercept: no emotion in A means none in C), shrunk
toward "carries as is" (1) by ``lambda_overall`` styles' worth of evidence, and each joint's
toward the all-joint coefficient by ``lambda_joint`` more: with two styles the layer stays near
1, with fifteen it follows the data. Coefficients are clipped to [-BETA_MAX, BETA_MAX].

Held-out quality, per pair and part: each style in turn is left out, the coefficients fitted on
the rest predict its y from its x, and the share of the "carries as is" error removed is

    q = 1 - sum_s |y_s - b^(-s) x_s|^2 / sum_s |y_s - x_s|^2          (1 = perfect, 0 = as is)
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import api
from ..clip import Clip
from ..errors import InputError
from ..estimators.relation_aware import relation
from ..provenance import source_entry
from . import parts as parts_mod
from .library import Library
from .model import CarryModel, NeutralSignature, PairMap
from .parts import PARTS, Parts

DEFAULT_PARAMS = {"lambda_overall": 1.0, "lambda_joint": 3.0, "beta_max": 3.0}


@dataclass(frozen=True)
class StyleParts:
    """A style's parts in one action, averaged over its takes: part -> (J, k)."""

    style: str
    action: str
    vectors: dict[str, np.ndarray]
    takes: int


def fit(x: np.ndarray, y: np.ndarray, p: Mapping[str, float]) -> tuple[np.ndarray, float]:
    """(per-joint coefficients (J,), overall coefficient) of y on x, both (n, J, k) (module docstring)."""
    n = x.shape[0]
    sxy = np.einsum("sjk,sjk->j", x, y)
    sxx = np.einsum("sjk,sjk->j", x, x)
    total = float(sxx.sum())
    if n == 0 or total <= 0.0:
        return np.ones(x.shape[1]), 1.0
    m = total / n
    b = (float(sxy.sum()) + p["lambda_overall"] * m) / (total + p["lambda_overall"] * m)
    b = float(np.clip(b, -p["beta_max"], p["beta_max"]))
    mj = sxx / n
    den = sxx + p["lambda_joint"] * mj
    bj = np.where(den > 0, (sxy + p["lambda_joint"] * mj * b) / np.where(den > 0, den, 1.0), b)
    return np.clip(bj, -p["beta_max"], p["beta_max"]), b


def held_out_quality(x: np.ndarray, y: np.ndarray, p: Mapping[str, float]) -> float:
    """q of the module docstring over the n styles of x, y (n, J, k); NaN below two styles or when
    "as is" is already exact."""
    n = x.shape[0]
    if n < 2:
        return math.nan
    err = as_is = 0.0
    for s in range(n):  # n styles (at most a few dozen): the fits are (n-1, J, k) einsums
        keep = np.arange(n) != s
        bj, _ = fit(x[keep], y[keep], p)
        err += float(np.sum((y[s] - bj[:, None] * x[s]) ** 2))
        as_is += float(np.sum((y[s] - x[s]) ** 2))
    return 1.0 - err / as_is if as_is > 0 else math.nan


def fit_pair(source: str, target: str, by_style: Mapping[str, Mapping[str, StyleParts]],
             p: Mapping[str, float]) -> PairMap | None:
    """The mapping from ``source`` to ``target`` over the styles both hold (None if there is none).

    ``by_style``: style -> action -> StyleParts."""
    styles = tuple(s for s, acts in by_style.items() if source in acts and target in acts)
    if not styles:
        return None
    beta, overall, held = {}, {}, {}
    for part in PARTS:
        x = np.stack([by_style[s][source].vectors[part] for s in styles])
        y = np.stack([by_style[s][target].vectors[part] for s in styles])
        beta[part], overall[part] = fit(x, y, p)
        held[part] = held_out_quality(x, y, p)
    return PairMap(source=source, target=target, styles=styles, beta=beta, overall=overall, held_out=held)


class ClipSet:
    """The library's clips, read once each, checked to share the first clip's joints."""

    def __init__(self, read: Callable[[Path], Clip] | None = None):
        self.read = read or api.read_clip
        self.clips: dict[Path, Clip] = {}
        self.joints: tuple[str, ...] | None = None

    def __call__(self, path: Path) -> Clip:
        if path not in self.clips:
            clip = self.read(path)
            if self.joints is None:
                self.joints = tuple(clip.joints)
            elif tuple(clip.joints) != self.joints:
                missing = [j for j in self.joints if j not in clip.joints]
                raise InputError("its joints are not the library's (those of its first clip)"
                                 + (f": it lacks {', '.join(missing[:5])}" if missing else ": another order"),
                                 path=path)
            self.clips[path] = clip
        return self.clips[path]


def measure_styles(lib: Library, clips: ClipSet) -> dict[str, dict[str, StyleParts]]:
    """style -> action -> its parts averaged over its takes (:mod:`.library`: the k-th take against
    the k-th neutral take)."""
    out: dict[str, dict[str, StyleParts]] = {}
    for e in lib.entries:
        if e.style == lib.neutral:
            continue
        neutral = lib.neutral_entry(e.session, e.action)
        assert neutral is not None  # load_library refuses it
        measured: list[Parts] = [parts_mod.measure(clips(neutral.files[k % len(neutral.files)]), clips(f))
                                 for k, f in enumerate(e.files)]
        vectors = {part: np.mean([m.vector(part) for m in measured], axis=0) for part in PARTS}
        out.setdefault(e.style_key, {})[e.action] = StyleParts(e.style_key, e.action, vectors, len(measured))
    return out


def neutral_signatures(lib: Library, clips: ClipSet) -> tuple[NeutralSignature, ...]:
    """The signature of every neutral clip of the library, for recognition."""
    out = []
    for e in lib.entries:
        if e.style != lib.neutral:
            continue
        for f in e.files:
            sig = relation.signature(clips(f))
            out.append(NeutralSignature(action=e.action, session=e.session, path=str(f),
                                        sigma=sig["relation_sigma"], posture=sig["relation_posture"]))
    return tuple(out)


@dataclass
class Measured:
    """What learning reads from a library, measured once: style -> action -> parts, the neutral
    signatures, the joints, and the sources (path, SHA-256, labels) per style key ("" for neutral)."""

    library: Library
    by_style: dict[str, dict[str, StyleParts]]
    recognition: tuple[NeutralSignature, ...]
    joints: tuple[str, ...]
    sources: list[tuple[str, dict[str, Any]]]


def measure_library(lib: Library, *, clips: ClipSet | None = None, hash_sources: bool = True) -> Measured:
    """Read every clip of ``lib`` once and measure what :func:`fit_model` needs."""
    clips = clips or ClipSet()
    by_style = measure_styles(lib, clips)
    recog = neutral_signatures(lib, clips)
    sources = []
    for e in lib.entries:
        key = "" if e.style == lib.neutral else e.style_key
        for f in e.files:
            entry = source_entry(f) if hash_sources else {"path": str(f)}
            sources.append((key, {**entry, "action": e.action, "style": e.style, "session": e.session}))
    return Measured(lib, by_style, recog, clips.joints or (), sources)


def fit_model(measured: Measured, *, params: Mapping[str, float] | None = None,
              leave_out: Iterable[str] = ()) -> CarryModel:
    """The carry layer (module docstring) of the measured library without the styles in ``leave_out``."""
    p = {**DEFAULT_PARAMS, **(params or {})}
    skip = set(leave_out)
    by_style = {k: v for k, v in measured.by_style.items() if k not in skip}
    lib = measured.library
    actions = tuple(lib.actions)
    pairs = {}
    for a in actions:
        for c in actions:
            if a != c:
                m = fit_pair(a, c, by_style, p)
                if m is not None:
                    pairs[(a, c)] = m
    record: dict[str, Any] = dict(p)
    if skip:
        record["left_out"] = sorted(skip)
    return CarryModel(joints=measured.joints, neutral=lib.neutral, actions=actions,
                      styles=tuple(s for s in lib.styles if s not in skip), pairs=pairs,
                      recognition=measured.recognition, params=record,
                      sources=tuple(src for key, src in measured.sources if key not in skip))


def learn(lib: Library, *, params: Mapping[str, float] | None = None, clips: ClipSet | None = None,
          leave_out: Iterable[str] = (), hash_sources: bool = True) -> CarryModel:
    """The carry layer of ``lib`` (module docstring), without the styles in ``leave_out``."""
    return fit_model(measure_library(lib, clips=clips, hash_sources=hash_sources), params=params,
                     leave_out=leave_out)
