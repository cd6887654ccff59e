"""Shared fixtures: :mod:`usdemo.pytest_fixtures` (a fresh plugin host per test; the shared
real data through ``data_dir`` and ``data_file``, skipped without USDEMO_DATA, failing when it
is set and a file is missing), and ``clips``, the procedural humanoid of the estimator and
motion tests. The plugins' own tests (plugins/*/tests/) use the same."""
from __future__ import annotations

import pytest

from usdemo.clip import Clip
from usdemo.pytest_fixtures import data_dir, data_file, fresh_plugin_host  # noqa: F401
from usdemo.testing import humanoid_clips


@pytest.fixture(scope="module")
def clips() -> tuple[Clip, Clip, Clip]:
    """The procedural (neutral walk, tired walk, neutral run) of :func:`usdemo.testing.humanoid_clips`."""
    return humanoid_clips()
