"""``usdemo evaluate``: judge estimators against real captures on one table.

- :mod:`.cases`: TOML case files (B, E, T and the takes of G; paths under USDEMO_DATA);
- :mod:`.runner`: every case through the baselines and each estimator, one row per pair;
- :mod:`.report`: report.md, results.csv and plots.
"""
from __future__ import annotations

from .cases import RELATIONS, SPLITS, Case, load_cases, subset
from .runner import BASELINES, COLUMNS, Run, run_cases
from .report import write_report

__all__ = ["BASELINES", "COLUMNS", "RELATIONS", "SPLITS", "Case", "Run", "load_cases", "run_cases", "subset", "write_report"]
