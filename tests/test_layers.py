"""The package's layering holds (the import-linter contracts in pyproject.toml), and the check
can fail: a metric that imports an estimator breaks it."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(root: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` on the package under ``root`` with the contracts of pyproject.toml."""
    if not LINT.exists():
        pytest.fail(f"{LINT} is missing: import-linter is in usdemo's test extra (pip install -e '.[test]')")
    env = {**os.environ, "PYTHONPATH": str(root)}
    return subprocess.run([str(LINT), "--no-cache", "--no-logo", str(ROOT / "pyproject.toml")], cwd=root,
                          env=env, capture_output=True, text=True, timeout=300)


def test_the_contracts_are_kept():
    proc = _lint(ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "4 kept, 0 broken" in proc.stdout


@pytest.mark.parametrize("module, line, contract", [
    ("metrics/style.py", "from ..estimators.variance_bbox import component  # noqa: F401",
     "metrics and estimators build on motion, never on each other"),
    ("motion/gait.py", "from ..metrics import timing  # noqa: F401",
     "metrics and estimators build on motion, never on each other"),
    ("estimators/posture_amplitude/component.py", "from ..variance_bbox import axes  # noqa: F401",
     "each built-in estimator stands alone"),
    ("component/file.py", "import pxr  # noqa: F401", "pxr is imported only in usdemo.usd"),
    ("feet/lock.py", "from ..metrics import plausibility  # noqa: F401",
     "the feet stage builds on the clip, kinematics, rotations and motion only"),
])
def test_a_forbidden_import_breaks_a_contract(tmp_path, module, line, contract):
    shutil.copytree(ROOT / "usdemo", tmp_path / "usdemo", ignore=shutil.ignore_patterns("__pycache__"))
    target = tmp_path / "usdemo" / module
    text = target.read_text(encoding="utf-8")
    head, sep, rest = text.partition("from __future__ import annotations\n")
    target.write_text(head + sep + line + "\n" + rest, encoding="utf-8")
    proc = _lint(tmp_path)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert f"{contract} BROKEN" in proc.stdout
