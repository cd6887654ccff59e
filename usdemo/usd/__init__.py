"""USD support: everything that imports pxr lives in this package, so ``import usdemo`` stays light.

- :mod:`.names`       joint names <-> USD identifiers and joint paths (pure Python)
- :mod:`.writer`      the UsdSkel writer (SkelRoot / Skeleton / SkelAnimation layers)
- :mod:`.validate`    OpenUSD validators + usdemo's UsdSkel checks (``usdemo check``)
- :mod:`.stage_util`  small pxr helpers: dictionaries, matrices, opening stages with clear errors
"""
