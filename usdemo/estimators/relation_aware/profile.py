"""A joint's deviation as a function of phase, fitted by least squares over all frames at once.

For deviations d_f (F, D) at phases u_f (:mod:`.phase`), the profile is S(u) = Phi(u) c with

    cycle:     Phi(u) = [1, cos 2 pi u, sin 2 pi u, ..., cos 2 pi H u, sin 2 pi H u]   (Unuma's series)
    progress:  Phi(u) = [1, cos pi u, cos 2 pi u, ..., cos H pi u]                   (a cosine basis on [0, 1])

c (N, D) = argmin sum_f w_f |Phi(u_f) c - d_f|^2, one weighted least-squares solve (normal
equations) for every joint and axis. Products are einsum loops, not BLAS calls: these are small
(N <= 13) and BLAS's thread pool, woken for each, took 0.2 s per call on a loaded 2-core machine (w_f: how much of the cycle frame f holds). The constant term is fitted (so that it does
not bias the others) and dropped from differences of profiles: the change of mean posture is the
component's posture offset, not part of the profile.
"""
from __future__ import annotations

import numpy as np

KINDS = ("cycle", "progress")


def basis(u: np.ndarray, kind: str, harmonics: int) -> np.ndarray:
    """(F, N) basis functions at phases u (F,): N = 2H + 1 for a cycle, H + 1 for progress."""
    u = np.asarray(u, dtype=np.float64)[:, None]
    h = np.arange(1, harmonics + 1, dtype=np.float64)[None]
    if kind == "cycle":
        a = 2 * np.pi * h * u
        return np.concatenate([np.ones_like(u), np.cos(a), np.sin(a)], axis=1)
    return np.concatenate([np.ones_like(u), np.cos(np.pi * h * u)], axis=1)


def fit(d: np.ndarray, u: np.ndarray, kind: str, harmonics: int, weights: np.ndarray | None = None
        ) -> np.ndarray:
    """(N, D) coefficients of the profile of deviations d (F, D) at phases u (F,)."""
    phi = basis(u, kind, harmonics)
    wphi = phi if weights is None else phi * np.maximum(weights, 0.0)[:, None]
    # the normal equations: an (N, N) solve instead of an SVD of the (F, N) basis per call (N <= 13);
    # a ridge of 1e-3 of the mean diagonal keeps a basis the phases do not cover from blowing up
    # (its coefficients come out near 0)
    a = np.einsum("fn,fm->nm", wphi, phi)
    a[np.diag_indices_from(a)] += 1e-3 * max(float(np.trace(a)) / len(a), 1e-300)
    return np.linalg.solve(a, np.einsum("fn,fd->nd", wphi, d))


def evaluate(coef: np.ndarray, u: np.ndarray, kind: str) -> np.ndarray:
    """(F, D) the profile without its constant term, at phases u (F,)."""
    n = coef.shape[0]
    harmonics = (n - 1) // 2 if kind == "cycle" else n - 1
    phi = basis(u, kind, harmonics)
    return np.einsum("fn,nd->fd", phi[:, 1:], coef[1:])


#: phase shifts tried by :func:`best_shift`, cycles
SHIFTS = 120


def best_shift(coef: np.ndarray, reference: np.ndarray) -> float:
    """The shift delta (cycles, in [-0.5, 0.5)) with S(u + delta) closest to the reference
    profile S_ref(u), both cycle profiles (N, D) without their constant terms: the delta that
    maximises sum_u S(u + delta) . S_ref(u) over a grid of phases, all shifts at once.

    A profile fitted at a phase that is off by delta is S_ref(u - delta); subtract the shift
    from the phase (u - delta) and fit again to bring it to the reference's phase.
    """
    grid = np.arange(64) / 64.0
    ref = evaluate(reference, grid, "cycle")                            # (G, D)
    shifts = np.arange(SHIFTS) / SHIFTS - 0.5
    val = evaluate(coef, (grid[None] + shifts[:, None]).ravel(), "cycle").reshape(SHIFTS, len(grid), -1)
    score = np.einsum("sgd,gd->s", val, ref)
    return float(shifts[int(np.argmax(score))])


def aligned_fit(x: np.ndarray, u: np.ndarray, kind: str, harmonics: int, weights: np.ndarray,
                reference: np.ndarray) -> np.ndarray:
    """Profile (N, D) of deviations x (F, D) at phases u, a cycle's phase first shifted (u is
    changed in place) so that the profile best matches B's ``reference`` (:func:`best_shift`):
    the projection on B's plane leaves an offset where the style changes the cycle's shape."""
    coef = fit(x, u, kind, harmonics, weights)
    if kind == "cycle":
        u -= best_shift(coef, reference)
        coef = fit(x, u, kind, harmonics, weights)
    return coef
