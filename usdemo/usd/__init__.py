"""USD support: everything that imports pxr lives in this package, so ``import usdemo`` stays light
(an import-linter contract in pyproject.toml keeps it so).

- :mod:`.formats`     the file extensions read and written (pure Python, no pxr)
- :mod:`.names`       joint names <-> USD identifiers and joint paths (pure Python)
- :mod:`.opening`     opening stages: every failure an InputError naming the file (and line)
- :mod:`.bindings`    the skeletons on a stage, the animation each plays, rest poses
- :mod:`.timing`      the frame grid a SkelAnimation is read on (pure numpy)
- :mod:`.samples`     array attributes at many time codes, in bulk
- :mod:`.reader`      the UsdSkel reader (a Skeleton and its SkelAnimation -> Clip)
- :mod:`.writer`      the UsdSkel writer (SkelRoot / Skeleton / SkelAnimation layers)
- :mod:`.overlay`     override layers over an asset (``--over``)
- :mod:`.validate`    OpenUSD validators + usdemo's UsdSkel checks (``usdemo check``)
- :mod:`.component_layer`  the emotion component file's layer (:mod:`usdemo.component.file`)
- :mod:`.stage_util`  small pxr helpers: dictionaries, matrices, readable USD errors, layer export
"""
