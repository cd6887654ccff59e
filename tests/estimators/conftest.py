"""Fixtures of the estimator tests."""
from __future__ import annotations

import pytest

from usdemo.clip import Clip
from usdemo.testing import humanoid_clips


@pytest.fixture(scope="module")
def clips() -> tuple[Clip, Clip, Clip]:
    """The procedural (neutral walk, tired walk, neutral run) of :func:`usdemo.testing.humanoid_clips`."""
    return humanoid_clips()
