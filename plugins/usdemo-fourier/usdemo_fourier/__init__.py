"""usdemo-fourier: the Fourier-series emotion estimator of Unuma, Anjyo and Takeuchi (1995).

A usdemo plugin distribution, registered through the ``usdemo`` entry-point group (see this
folder's pyproject.toml). It provides one estimator, ``fourier``::

    usdemo transfer --neutral walk.bvh --emotional tired_walk.bvh run.bvh --estimator fourier -o tired_run.usda

The method and the component's values are described in :mod:`usdemo_fourier.estimator`.
Only usdemo's public API is imported, so this package is a template for estimator plugins.
"""
from __future__ import annotations

import usdemo
from usdemo.records import EstimatorSpec

from .estimator import NAME, PARAMS, VERSION, apply, estimate

__version__ = "0.1.0"

DESCRIPTION = ("Unuma, Anjyo & Takeuchi 1995: per-joint Fourier series over whole cycles; "
               "coefficient differences and frequency ratio (periodic motion only)")


# harmonic gains raised to s: about 20 degrees of joint change per unit on the Bandai exhausted
# walk; at 3 the largest is 110 degrees, at 6 172 (usdemo's benchmarks/bench_intensity.py)
SPEC = EstimatorSpec(name=NAME, description=DESCRIPTION, estimate=estimate, apply=apply, version=VERSION,
                     params=PARAMS, intensity_range=(0.0, 3.0))


@usdemo.hookimpl
def usdemo_estimators():
    return [SPEC]
