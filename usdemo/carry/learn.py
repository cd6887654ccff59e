"""Learn a carry layer from a library: how each part of an emotion maps from action A to action C.

For a pair (A, C), the library's n styles that hold both actions give, per style s, the part
vectors (:mod:`.parts`) x_s in A and y_s in C (each averaged over the style's takes). A new
emotion measured in A as x is carried to C as

    y_p(x) = x_p + sum_s alpha_s(x) (y_s,p - x_s,p)        for each part p (posture, lean,
                                                             amplitude, timing)
    alpha(x) = (K + lambda I)^-1 k(x),   K_st = k(x_s, x_t),   k(a, b) = exp(-|a - b|^2 / 2 h^2)

on the whole-body vector (every part, each divided by its RMS over the n styles, so each counts
the same), h^2 the median squared distance between the library's styles. Kernel ridge
regression of how the emotion changes between the actions: an emotion that resembles library
emotions in A (a tired walk, an old walk) changes in C as they do (their runs), one far from all
of them (k(x) ~ 0), or a thin library (n small: the ridge term dominates), "carries as is"
(y = x). ``lambda`` is in units of the kernel's diagonal (1).

Measured on the shared Bandai data (walk <-> run, walk -> dash; benchmarks/README.md, "carry"),
kernel ridge closed a larger share of the gap on held-out styles than per-joint linear
coefficients (least squares shrunk toward 1) or a linear kernel.

Held-out quality, per pair and part: each style in turn is left out, the rest predict its y from
its x, and the share of the "carries as is" error removed is

    q = 1 - sum_s |y_s - y^(-s)(x_s)|^2 / sum_s |y_s - x_s|^2          (1 = perfect, 0 = as is)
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

DEFAULT_PARAMS = {"lambda": 0.1}


@dataclass(frozen=True)
class StyleParts:
    """A style's parts in one action, averaged over its takes: part -> (J, k)."""

    style: str
    action: str
    vectors: dict[str, np.ndarray]
    takes: int


def _flat(v: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {p: np.asarray(v[p], dtype=np.float64).ravel() for p in PARTS}


def predict(xs: list[Mapping[str, np.ndarray]], ys: list[Mapping[str, np.ndarray]], x: Mapping[str, np.ndarray],
            lam: float) -> dict[str, np.ndarray]:
    """y_p(x) of the module docstring from the library's styles: xs[s], ys[s] part -> vector (any
    shape, the same in xs, ys and x); returns part -> vector of x's shapes."""
    n = len(xs)
    if n == 0:
        return {p: np.array(x[p], dtype=np.float64) for p in PARTS}
    fx = [_flat(v) for v in xs]
    fy = [_flat(v) for v in ys]
    f = _flat(x)
    scale = {p: math.sqrt(float(np.mean([np.mean(v[p] ** 2) for v in fx]))) for p in PARTS}
    def whole(v):
        return np.concatenate([v[p] / scale[p] if scale[p] > 0 else 0.0 * v[p] for p in PARTS])
    big_x = np.stack([whole(v) for v in fx])                       # (n, D)
    d2 = np.sum((big_x[:, None] - big_x[None]) ** 2, axis=-1)      # (n, n)
    off = d2[~np.eye(n, dtype=bool)]
    h2 = float(np.median(off)) if off.size and np.median(off) > 0 else max(float(np.mean(big_x ** 2)), 1e-12)
    kern = np.exp(-d2 / (2 * h2))
    k = np.exp(-np.sum((big_x - whole(f)) ** 2, axis=-1) / (2 * h2))
    alpha = np.linalg.solve(kern + lam * np.eye(n), k)
    return {p: (f[p] + sum(a * (fy[s][p] - fx[s][p]) for s, a in enumerate(alpha))).reshape(np.shape(x[p]))
            for p in PARTS}


def held_out_quality(xs: list, ys: list, lam: float) -> dict[str, float]:
    """q of the module docstring per part over the styles; NaN below two styles or when "as is"
    is already exact."""
    n = len(xs)
    if n < 2:
        return {p: math.nan for p in PARTS}
    err = dict.fromkeys(PARTS, 0.0)
    as_is = dict.fromkeys(PARTS, 0.0)
    for s in range(n):  # n styles (a few dozen): each prediction is an (n-1)-square solve
        rest = [i for i in range(n) if i != s]
        y = predict([xs[i] for i in rest], [ys[i] for i in rest], xs[s], lam)
        for p in PARTS:
            err[p] += float(np.sum((ys[s][p] - y[p]) ** 2))
            as_is[p] += float(np.sum((ys[s][p] - xs[s][p]) ** 2))
    return {p: 1.0 - err[p] / as_is[p] if as_is[p] > 0 else math.nan for p in PARTS}


def fit_pair(source: str, target: str, by_style: Mapping[str, Mapping[str, StyleParts]],
             p: Mapping[str, float]) -> PairMap | None:
    """The mapping from ``source`` to ``target`` over the styles both hold (None if there is none).

    ``by_style``: style -> action -> StyleParts."""
    styles = tuple(s for s, acts in by_style.items() if source in acts and target in acts)
    if not styles:
        return None
    xs = [by_style[s][source].vectors for s in styles]
    ys = [by_style[s][target].vectors for s in styles]
    return PairMap(source=source, target=target, styles=styles, held_out=held_out_quality(xs, ys, p["lambda"]))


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
    samples = {(st, a): sp.vectors for st, acts in by_style.items() for a, sp in acts.items()}
    return CarryModel(joints=measured.joints, neutral=lib.neutral, actions=actions,
                      styles=tuple(s for s in lib.styles if s not in skip), pairs=pairs, samples=samples,
                      recognition=measured.recognition, params=record,
                      sources=tuple(src for key, src in measured.sources if key not in skip))


def learn(lib: Library, *, params: Mapping[str, float] | None = None, clips: ClipSet | None = None,
          leave_out: Iterable[str] = (), hash_sources: bool = True) -> CarryModel:
    """The carry layer of ``lib`` (module docstring), without the styles in ``leave_out``."""
    return fit_model(measure_library(lib, clips=clips, hash_sources=hash_sources), params=params,
                     leave_out=leave_out)
