"""usdemo.emotion_transfer: the host keeps one contract for every estimator (built-in or plugin)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import usdemo
from usdemo import testing
from usdemo.errors import UsdemoError
from usdemo.pytest_fixtures import entry_point_fixture

ESTIMATORS = ["variance-bbox", "posture-amplitude", "fourier"]


with_fourier = entry_point_fixture(Path(__file__).resolve().parents[1] / "plugins" / "usdemo-fourier")


def _pair():
    b = testing.swinging_chain(n_frames=121, period=1.1, amplitude=[5.0, 30.0, 10.0])
    e = testing.swinging_chain(n_frames=121, period=1.3, amplitude=[5.0, 40.0, 12.0], posture=[0.0, 8.0, 0.0])
    return b, e, testing.swinging_chain(n_frames=90, period=0.8, amplitude=[4.0, 25.0, 8.0])


@pytest.mark.parametrize("name", ESTIMATORS)
def test_one_version_rule_for_every_estimator(name):
    """Same major number: applied (1.7 by an installed 1); another major: refused, one message."""
    b, e, t = _pair()
    component = usdemo.extract(b, e, estimator=name)
    major = int(usdemo.plugins.get_host().by_name("estimator", name).version.split(".")[0])
    assert component.estimator_version == str(major)
    newer_minor = dataclasses.replace(component, estimator_version=f"{major}.7")
    assert usdemo.apply(newer_minor, t).joints == t.joints
    for other in (str(major + 1), f"{major - 1}.9"):
        with pytest.raises(UsdemoError, match=rf"made by {name} version {other}, but version {major} is installed; "
                                              "extract it again"):
            usdemo.apply(dataclasses.replace(component, estimator_version=other), t)


@pytest.mark.parametrize("name", ESTIMATORS)
def test_intensity_zero_and_min_frames_are_the_hosts(name):
    b, e, t = _pair()
    component = usdemo.extract(b, e, estimator=name)
    assert usdemo.apply(component, t, intensity=0.0) is t
    spec = usdemo.plugins.get_host().by_name("estimator", name)
    short = t.sample_at([0.0, 1.0])
    with pytest.raises(UsdemoError, match=f"the target clip has 2 frames; {name} needs at least {spec.min_frames}"):
        usdemo.apply(component, short)


@pytest.mark.parametrize("name", ESTIMATORS)
def test_params_reach_every_estimator_typed(name):
    spec = usdemo.plugins.get_host().by_name("estimator", name)
    text = {k: (str(p.default).lower() if p.kind == "bool" else str(p.default)) for k, p in spec.params.items()}
    b, e, _ = _pair()
    component = usdemo.extract(b, e, estimator=name, params=text)   # every value as command-line text
    for key, p in spec.params.items():
        assert component.params[key] == p.default and type(component.params[key]) is type(p.default), key
