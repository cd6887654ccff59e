"""This plugin's test fixtures are usdemo's own (:mod:`usdemo.pytest_fixtures`): a fresh plugin
host per test, and the shared real data through ``data_dir`` / ``data_file`` (skipped without
USDEMO_DATA, failing when it is set and a file is missing). A copy of this folder keeps them."""
from __future__ import annotations

from usdemo.pytest_fixtures import data_dir, data_file, fresh_plugin_host  # noqa: F401
