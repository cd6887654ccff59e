"""The emotion component: what an estimator extracts from a neutral/emotional pair, and its file.

- :mod:`.model`  :class:`EmotionComponent`, the in-memory record (pure numpy)
- :mod:`.file`   the ``*.emotion.usda`` file: :func:`save_component`, :func:`load_component`
"""
from __future__ import annotations

from .file import is_component_file, load_component, save_component
from .model import FORMAT_VERSION, EmotionComponent

__all__ = ["FORMAT_VERSION", "EmotionComponent", "is_component_file", "load_component", "save_component"]
