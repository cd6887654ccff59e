"""The former home of :class:`EmotionComponent`, kept so that ``from usdemo.component import
EmotionComponent`` in existing plugins still works; the component lives in :mod:`usdemo.component`."""
from __future__ import annotations

from .component.model import FORMAT_VERSION, EmotionComponent

__all__ = ["FORMAT_VERSION", "EmotionComponent"]
