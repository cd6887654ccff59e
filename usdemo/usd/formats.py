"""The USD file formats usdemo reads and writes (pure Python: no pxr, so the plugin glue and
the commands can check a file name without loading USD)."""
from __future__ import annotations

#: layers usdemo writes: ``.usda`` text, ``.usdc`` and ``.usd`` crate
LAYER_EXTENSIONS = (".usda", ".usdc", ".usd")
#: files USD opens for reading: the layers and ``.usdz`` packages (the first file is the layer)
READ_EXTENSIONS = LAYER_EXTENSIONS + (".usdz",)
#: text layers (the others are written as crate)
TEXT_EXTENSIONS = (".usda",)
