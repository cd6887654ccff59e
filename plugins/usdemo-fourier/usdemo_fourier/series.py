"""Fourier series of a periodic clip, per joint, and their resynthesis.

For each joint, over a window of whole cycles of the clip's periodic stretch (see :func:`fit`):

    rotation      q(i) = m exp( c_0 + sum_k a_k cos(k w i) + b_k sin(k w i) + eps(i) )
    translation   t(i) = d_0 + u i + sum_k a'_k cos(k w i) + b'_k sin(k w i) + eps'(i)

with i the frame index (from frame 0 of the clip), w = 2 pi / period (radians per frame), m the
joint's posture over the window (the mean rotation about which the constant term c_0 is 0 to
second order), a_k, b_k rotation vectors in radians (in the joint's frame at m), u a velocity
in clip units per frame (the root's travel), eps, eps' the residual the series do not explain
(nonzero outside the window, and for motion that is not exactly periodic).

Coefficient arrays are (J, K+1, 2, 3): row 0 holds (constant, velocity) for translations and
(constant, 0) for rotations, row k in 1..K holds (cos, sin) of harmonic k.

Phase: coefficients depend on where a cycle starts. :func:`aligned` rotates them to a common
phase origin so that the coefficients of two clips can be subtracted: for the neutral clip, the
instant at which its largest fundamental peaks (:func:`reference_channel`, :func:`phase_of`);
for any other clip, the phase at which its fundamentals best match the neutral's, over all
joints (:func:`phase_to`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usdemo import rotations as rot
from usdemo.clip import Clip

from . import tangent
from .period import Cycle


@dataclass(frozen=True)
class SeriesFit:
    """A clip's Fourier model.

    cycle: the detected cycle (period in frames).
    window: (first, last + 1) frames the series were fitted over (whole cycles).
    mean: (J, 4) per-joint mean rotation over the window.
    rot_coeffs, trans_coeffs: (J, K+1, 2, 3), see the module docstring.
    rot_tangent: (F, J, 3) log(mean^-1 q(i)) for every frame of the clip.
    """

    cycle: Cycle
    window: tuple[int, int]
    mean: np.ndarray
    rot_coeffs: np.ndarray
    trans_coeffs: np.ndarray
    rot_tangent: np.ndarray

    @property
    def omega(self) -> float:
        """Fundamental frequency, radians per frame."""
        return 2.0 * np.pi / self.cycle.period

    @property
    def harmonics(self) -> int:
        return self.rot_coeffs.shape[1] - 1


def window(n_frames: int, period: float, cycles: int, span: tuple[int, int] | None = None) -> tuple[int, int]:
    """Frames (first, last + 1) of ``cycles`` whole cycles centred in ``span`` (default the whole
    clip; 0 cycles: as many as fit)."""
    a, b = (0, n_frames) if span is None else span
    first, stop = _centred(b - a, period, cycles)
    return a + first, a + stop


def _centred(n_frames: int, period: float, cycles: int) -> tuple[int, int]:
    fit = int(np.floor((n_frames - 1) / period + 1e-9))
    n = fit if cycles <= 0 else min(int(cycles), fit)
    n = max(n, 1)
    length = n * period
    start = 0.5 * ((n_frames - 1) - length)
    first = int(np.ceil(start - 1e-9))
    last = int(np.floor(start + length + 1e-9))
    return max(first, 0), min(last, n_frames - 1) + 1


def basis(phase: np.ndarray, harmonics: int) -> np.ndarray:
    """(N, K, 2) cos/sin of k * phase for k = 1..K."""
    k = np.arange(1, harmonics + 1)
    arg = np.asarray(phase, dtype=np.float64)[:, None] * k[None, :]
    return np.stack([np.cos(arg), np.sin(arg)], axis=-1)


def synthesize(coeffs: np.ndarray, phase: np.ndarray, frames: np.ndarray | None = None) -> np.ndarray:
    """(N, J, 3) series values at ``phase`` (N,) from coeffs (J, K+1, 2, 3).

    ``frames`` (N,) multiplies row 0's second slot (a velocity per frame); None ignores it.
    """
    k = coeffs.shape[1] - 1
    b = basis(phase, k)                                    # (N, K, 2)
    out = np.einsum("nks,jksc->njc", b, coeffs[:, 1:])
    out = out + coeffs[None, :, 0, 0]
    if frames is not None:
        out = out + np.asarray(frames, dtype=np.float64)[:, None, None] * coeffs[None, :, 0, 1]
    return out


def _solver(design: np.ndarray) -> np.ndarray:
    """The least-squares solver (pseudo-inverse) of a design matrix (N, P): coef = S @ y."""
    return np.linalg.pinv(design)


def fit(clip: Clip, cycle: Cycle, harmonics: int, cycles: int = 0) -> SeriesFit:
    """Fit the rotation and translation series of every joint over whole cycles of ``clip``.

    harmonics: K, the number of harmonics (the constant term is extra); K must leave at least
    as many frames in the window as unknowns. cycles: how many cycles to fit, centred in the
    clip's periodic stretch (``cycle.span``; 0 = every whole cycle it holds: averaging cycles
    lowers take-to-take noise).
    """
    first, stop = window(clip.n_frames, cycle.period, cycles, cycle.span(clip.n_frames))
    frames = np.arange(first, stop, dtype=np.float64)
    omega = 2.0 * np.pi / cycle.period
    q = np.asarray(clip.rotations)
    j = clip.n_joints
    b = basis(omega * frames, harmonics).reshape(len(frames), -1)      # (N, 2K)
    ones = np.ones((len(frames), 1))
    # rotations: [1, cos, sin] ; translations: [1, i, cos, sin]
    rot_solve = _solver(np.hstack([ones, b]))
    mean = rot.mean_rotation(q[first:stop], axis=0)
    for _ in range(3):
        # Gauss-Newton on the series' constant term: fold it into the mean until the mean *is*
        # the posture (a plain mean over a window that is not exactly whole cycles is biased
        # by the swing)
        window_tangent = tangent.relative(q[first:stop], mean)
        rc = rot_solve @ window_tangent.reshape(len(frames), -1)
        mean = rot.normalize(rot.compose_unit(mean, rot.exp(rc[0].reshape(j, 3))))
    rot_tangent = tangent.relative(q, mean, slice(first, stop))
    rc = rot_solve @ rot_tangent[first:stop].reshape(len(frames), -1)
    tc = _solver(np.hstack([ones, frames[:, None], b])) @ \
        np.asarray(clip.translations)[first:stop].reshape(len(frames), -1)
    rot_coeffs = np.zeros((j, harmonics + 1, 2, 3))
    rot_coeffs[:, 0, 0] = rc[0].reshape(j, 3)
    rot_coeffs[:, 1:] = rc[1:].reshape(harmonics, 2, j, 3).transpose(2, 0, 1, 3)
    trans_coeffs = np.zeros((j, harmonics + 1, 2, 3))
    trans_coeffs[:, 0, 0] = tc[0].reshape(j, 3)
    trans_coeffs[:, 0, 1] = tc[1].reshape(j, 3)
    trans_coeffs[:, 1:] = tc[2:].reshape(harmonics, 2, j, 3).transpose(2, 0, 1, 3)
    return SeriesFit(cycle=cycle, window=(first, stop), mean=mean, rot_coeffs=rot_coeffs,
                     trans_coeffs=trans_coeffs, rot_tangent=rot_tangent)


def reference_channel(rot_coeffs: np.ndarray) -> tuple[int, int]:
    """(joint, axis) of the largest fundamental amplitude: the phase reference."""
    amp = np.hypot(rot_coeffs[:, 1, 0], rot_coeffs[:, 1, 1])   # (J, 3)
    j, a = np.unravel_index(int(np.argmax(amp)), amp.shape)
    return int(j), int(a)


def phase_of(rot_coeffs: np.ndarray, ref: tuple[int, int]) -> float:
    """Phase (radians) of the reference channel's fundamental: a1 cos + b1 sin = A cos(th - phi)."""
    j, a = ref
    return float(np.arctan2(rot_coeffs[j, 1, 1, a], rot_coeffs[j, 1, 0, a]))


def phase_to(rot_coeffs: np.ndarray, reference: np.ndarray) -> float | None:
    """The phase phi whose :func:`aligned` fundamentals best match ``reference`` (J, 2, 3).

    Least squares over every joint and axis (a 2-D Procrustes rotation of the (cos, sin) pairs),
    so the channels that swing most weigh most and no single channel decides. None when the
    fundamentals share no motion with the reference (phase undefined).
    """
    a, b = rot_coeffs[:, 1, 0], rot_coeffs[:, 1, 1]
    ra, rb = reference[:, 0], reference[:, 1]
    cos_part = float(np.sum(a * ra + b * rb))
    sin_part = float(np.sum(b * ra - a * rb))
    if np.hypot(cos_part, sin_part) <= 1e-12 * max(1.0, float(np.sum(reference ** 2))):
        return None
    return float(np.arctan2(sin_part, cos_part))


def aligned(coeffs: np.ndarray, phi: float) -> np.ndarray:
    """Coefficients re-expressed in aligned phase u = th - phi (harmonic k rotated by k phi).

    Row 0 (constant, velocity) is unchanged.
    """
    out = coeffs.copy()
    k = np.arange(1, coeffs.shape[1])
    c, s = np.cos(k * phi)[None, :, None], np.sin(k * phi)[None, :, None]
    a, b = coeffs[:, 1:, 0], coeffs[:, 1:, 1]
    out[:, 1:, 0] = a * c + b * s
    out[:, 1:, 1] = -a * s + b * c
    return out
