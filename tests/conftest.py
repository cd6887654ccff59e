"""Shared fixtures: :mod:`usdemo.pytest_fixtures` (a fresh plugin host per test; the shared
real data through ``data_dir`` and ``data_file``, skipped without USDEMO_DATA, failing when it
is set and a file is missing). The plugins' own tests (plugins/*/tests/) use the same."""
from __future__ import annotations

from usdemo.pytest_fixtures import data_dir, data_file, fresh_plugin_host  # noqa: F401
