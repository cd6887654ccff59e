"""pytest fixtures for usdemo's tests and for a plugin's own (``plugins/<name>/tests/``).

Import them into a ``conftest.py``::

    from usdemo.pytest_fixtures import data_dir, data_file, fresh_plugin_host  # noqa: F401
    from usdemo.pytest_fixtures import entry_point_fixture

    # every test of this plugin sees it loaded through its entry point
    this_plugin = entry_point_fixture(Path(__file__).resolve().parents[1])

Real-data rule: tests that need the shared motion data take ``data_dir`` (or ``data_file``).
When ``USDEMO_DATA`` is unset they skip, saying so; when it is set but a file is missing they
FAIL, because then CI would silently test less than it claims.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from .plugins import reset_host
from .testing import plugin_distribution


@pytest.fixture(autouse=True)
def fresh_plugin_host() -> Iterator[None]:
    """Each test sees a plugin host built from its own environment."""
    reset_host(None)
    yield
    reset_host(None)


@pytest.fixture
def data_dir() -> Path:
    """The shared motion data folder (``USDEMO_DATA``); skips when unset, fails when not a folder."""
    raw = os.environ.get("USDEMO_DATA")
    if not raw:
        pytest.skip("USDEMO_DATA is not set: real-data tests need the shared motion data "
                    "(.ci/run sets USDEMO_DATA=../shared/data)")
    root = Path(raw)
    if not root.is_dir():
        pytest.fail(f"USDEMO_DATA={root} is set but is not a directory")
    return root


@pytest.fixture
def data_file(data_dir: Path) -> Callable[[str], Path]:
    """``data_file("bandai/dataset-2/x.bvh")``: the path, failing the test if it is missing."""
    def get(rel: str) -> Path:
        p = data_dir / rel
        if not p.exists():
            pytest.fail(f"USDEMO_DATA is set but {p} is missing")
        return p
    return get


def entry_point_fixture(project: str | os.PathLike, *, autouse: bool = True) -> Callable:
    """A fixture that makes the plugin project folder ``project`` load through its entry point
    (the installed distribution, else the folder as one: :func:`usdemo.testing.plugin_distribution`),
    with ``USDEMO_DISABLE_PLUGIN_AUTOLOAD`` and ``USDEMO_DISABLED_PLUGINS`` cleared."""
    @pytest.fixture(autouse=autouse)
    def installed(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
        monkeypatch.delenv("USDEMO_DISABLE_PLUGIN_AUTOLOAD", raising=False)
        monkeypatch.delenv("USDEMO_DISABLED_PLUGINS", raising=False)
        with plugin_distribution(project):
            yield
    return installed
