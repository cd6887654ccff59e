"""Length units a unitless format (BVH) may be read in: name -> metres per unit."""
from __future__ import annotations

METERS_PER_UNIT: dict[str, float] = {"cm": 0.01, "m": 1.0, "mm": 0.001, "inch": 0.0254}
