"""The value ranges USD stores animation in, and the refusal of a clip that does not fit them.

UsdSkel animation is ``float3[]`` translations, ``quatf[]`` rotations and ``half3[]`` scales: a
float64 translation past float32's largest value (3.4e38) becomes ``inf`` when cast, a scale
past half's (65504) too, and a layer holding them fails ``usdemo check``. :func:`narrowed`
casts after checking, so nothing non-finite is ever written, and numpy's own "overflow
encountered in cast" warning never reaches the user.
"""
from __future__ import annotations

import numpy as np

from ..errors import OutputError


def narrowed(data: np.ndarray, dtype: type, what: str, joints: list[str] | tuple[str, ...] | None = None,
             source: str | None = None) -> np.ndarray:
    """``data`` (F, J, k) cast to ``dtype`` (float32, float16), C-contiguous; an OutputError
    naming the first value (frame, joint) that the type cannot hold, or that is not finite."""
    data = np.asarray(data)
    info = np.finfo(dtype)
    if data.dtype.itemsize > np.dtype(dtype).itemsize or data.dtype.kind != "f":
        with np.errstate(invalid="ignore"):
            peak = float(np.max(np.abs(data))) if data.size else 0.0
        if not (peak <= float(info.max)):  # NaN-safe: NaN compares False
            with np.errstate(invalid="ignore"):
                bad = np.argwhere(~(np.abs(data) <= float(info.max)))[0]
            value = float(data[tuple(bad)])
            frame = int(bad[0]) if data.ndim >= 2 else 0
            joint = int(bad[1]) if data.ndim >= 3 else int(bad[0])
            name = f"joint {joints[joint]!r}" if joints is not None and joint < len(joints) else f"joint {joint}"
            where = f"{source}: " if source else ""
            kind = "is not finite" if not np.isfinite(value) else \
                f"is beyond the {np.dtype(dtype).name} range USD stores it in (largest {float(info.max):.4g})"
            raise OutputError(f"{where}{what} of {name} at frame {frame} ({value:.6g}) {kind}; "
                              "nothing written")
    with np.errstate(over="ignore", invalid="ignore"):
        return np.ascontiguousarray(data, dtype=dtype)
