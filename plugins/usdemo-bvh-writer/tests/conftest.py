"""This plugin's test fixtures are usdemo's own (:mod:`usdemo.pytest_fixtures`): a fresh plugin
host per test, and the shared real data through ``data_dir`` / ``data_file`` (skipped without
USDEMO_DATA, failing when it is set and a file is missing), and every test sees this plugin
loaded through its entry point, as after ``pip install``. A copy of this folder keeps them."""
from __future__ import annotations

from pathlib import Path

from usdemo.pytest_fixtures import data_dir, data_file, entry_point_fixture, fresh_plugin_host  # noqa: F401

this_plugin = entry_point_fixture(Path(__file__).resolve().parents[1])
