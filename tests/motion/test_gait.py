"""usdemo.motion.gait: the gait period from the autocorrelation; its peak finder is scipy's."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from usdemo.metrics import timing
from usdemo.motion import gait

from biped_support import biped


def test_gait_period_from_autocorrelation():
    for period in (0.8, 1.1):
        c = biped(n=150, period=period, speed=1.0)
        assert timing.gait_period(c) == pytest.approx(period, abs=0.5 / c.fps)
    # one in-place cycle (a loop) is its own period; a fragment is not periodic
    loop = biped(n=30, period=1.0)
    assert timing.gait_period(loop) == pytest.approx(1.0)
    assert math.isnan(timing.gait_period(biped(n=12, period=1.0)))


def test_local_maxima_is_find_peaks_without_scipy_signal():
    from scipy.signal import find_peaks
    rng = np.random.default_rng(7)
    for n in range(0, 30):
        for x in (rng.normal(size=n), rng.integers(0, 3, n).astype(float)):  # plateaus in the second
            np.testing.assert_array_equal(gait.local_maxima(x), find_peaks(x)[0])
    code = "import sys, usdemo.metrics; print('scipy.signal' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"  # ~0.4 s of imports for one function
