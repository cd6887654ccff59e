"""Mean posture and deviations from it: the two parts of each joint's motion this estimator changes.

For one joint with rotations q_f (F, 4) (see :mod:`.frames`):

    M     = mean_f q_f                           chordal (Markley) mean: the joint's posture
    d_f   = log(M^-1 q_f)                        (3,) rotation vector in the joint's own frame, rad
    C     = 1/F sum_f d_f d_f^T                  (3, 3) second moment of the deviations, rad^2

q_f = M exp(d_f) exactly, so a clip is rebuilt from (M, d) without integration and without
drift. The deviation is a tangent vector, so an oscillation about the mean keeps its sign: no
axis fold is needed (the paper's r flips to -r every half cycle; d does not).

Amplitude change from B to E, per joint, in B's principal axes (eigenvectors u_k of C_B,
eigenvalues l_k):

    g_k = sqrt( (u_k^T C_E u_k) / l_k )          the RMS amplitude ratio along u_k
    K   = U diag(g) U^T                          (3, 3), applied as d_O = K d_T

A principal direction the neutral clip barely moves in (sqrt(l_k) < ``min_amplitude`` rad) has
no measurable ratio: g_k = 1 there (a hinge's off-axis directions, which made eq. 5 give 0.004
or 1.5). Every g_k is clamped to [1/max_ratio, max_ratio]. With ``isotropic`` the single ratio
sqrt(tr C_E / tr C_B) is used for all three directions.
"""
from __future__ import annotations

import numpy as np

from .. import rotations as rot


def mean_posture(q: np.ndarray) -> np.ndarray:
    """(J, 4) chordal mean over frames of rotations q (F, J, 4)."""
    return rot.mean_rotation(q, axis=0)


def deviations(q: np.ndarray, mean: np.ndarray) -> np.ndarray:
    """(F, J, 3) rotation vectors log(M^-1 q_f), radians."""
    return rot.log(rot.compose_unit(rot.inverse(mean)[None], q))


def second_moment(d: np.ndarray) -> np.ndarray:
    """(J, 3, 3) mean outer product of deviations d (F, J, 3), rad^2."""
    dj = np.ascontiguousarray(np.moveaxis(d, 1, 0))      # (J, F, 3): a batched BLAS product
    return np.matmul(dj.transpose(0, 2, 1), dj) / max(1, d.shape[0])


def amplitude_map(c_b: np.ndarray, c_e: np.ndarray, *, min_amplitude: float, max_ratio: float,
                  isotropic: bool) -> tuple[np.ndarray, np.ndarray]:
    """(J, 3, 3) maps K and (J, 3) ratios g from second moments of B and E (module docstring)."""
    j = c_b.shape[0]
    if isotropic:
        tb = np.trace(c_b, axis1=1, axis2=2)
        te = np.trace(c_e, axis1=1, axis2=2)
        ok = np.sqrt(tb) >= min_amplitude
        g1 = np.where(ok, np.sqrt(te / np.where(ok, tb, 1.0)), 1.0)
        g1 = np.clip(g1, 1.0 / max_ratio, max_ratio)
        g = np.repeat(g1[:, None], 3, axis=1)
        return g1[:, None, None] * np.eye(3)[None], g
    lam, u = np.linalg.eigh(c_b)                          # (J, 3), (J, 3, 3) columns u_k
    proj = np.einsum("jik,jil,jlk->jk", u, c_e, u)        # u_k^T C_E u_k
    ok = np.sqrt(np.maximum(lam, 0.0)) >= min_amplitude
    g = np.where(ok, np.sqrt(np.maximum(proj, 0.0) / np.where(ok, lam, 1.0)), 1.0)
    g = np.clip(g, 1.0 / max_ratio, max_ratio)
    k = np.einsum("jik,jk,jlk->jil", u, g, u)
    return k.reshape(j, 3, 3), g


def power_map(k: np.ndarray, s: float) -> np.ndarray:
    """K^s for symmetric positive-definite maps (J, 3, 3): eigenvalues raised to s."""
    lam, u = np.linalg.eigh(k)
    return np.einsum("jik,jk,jlk->jil", u, np.maximum(lam, 1e-12) ** s, u)


def low_amplitude_fallbacks(joints: tuple[str, ...], c_b: np.ndarray, min_amplitude: float, skip: np.ndarray,
                            directions: str = "principal directions") -> list[dict[str, str]]:
    """The component's fallbacks for joints (not ``skip``ped, (J,) bool) of which some of B's
    principal directions (eigen-axes of ``c_b`` (J, 3, 3)) move less than ``min_amplitude`` rad
    RMS, so their amplitude gain stays 1 there: ``{"joint", "quantity": "amp", "reason"}``."""
    low = np.sqrt(np.maximum(np.linalg.eigvalsh(c_b), 0.0)) < min_amplitude
    return [{"joint": n, "quantity": "amp",
             "reason": f"{int(k)} of 3 {directions} move less than {min_amplitude:g} rad RMS "
                       "in the neutral clip: gain 1 there"}
            for n, k, kept in zip(joints, low.sum(axis=1), skip) if k and not kept]
