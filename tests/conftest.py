"""Shared fixtures.

Real-data rule: tests that need ../shared/data take the ``data_dir`` fixture (or ``data_file``).
When USDEMO_DATA is unset they skip, saying so; when it is set but a file is missing they FAIL,
because then CI would silently test less than it claims.
"""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from usdemo.plugins import reset_host


@pytest.fixture(autouse=True)
def _fresh_plugin_host(monkeypatch):
    """Each test sees a plugin host built from its own environment."""
    reset_host(None)
    yield
    reset_host(None)


def _data_root() -> Path | None:
    raw = os.environ.get("USDEMO_DATA")
    return Path(raw) if raw else None


@pytest.fixture
def data_dir() -> Path:
    root = _data_root()
    if root is None:
        pytest.skip("USDEMO_DATA is not set: real-data tests need the shared motion data "
                    "(.ci/run sets USDEMO_DATA=../shared/data)")
    if not root.is_dir():
        pytest.fail(f"USDEMO_DATA={root} is set but is not a directory")
    return root


@pytest.fixture
def data_file(data_dir):
    """``data_file("bandai/dataset-2/x.bvh")``: the path, failing the test if it is missing."""
    def get(rel: str) -> Path:
        p = data_dir / rel
        if not p.exists():
            pytest.fail(f"USDEMO_DATA is set but {p} is missing")
        return p
    return get
