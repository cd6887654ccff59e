"""usdemo.records: records are checked when made, signatures included (the Estimator protocol)."""
from __future__ import annotations

import pytest

from usdemo.errors import PluginError
from usdemo.params import Param
from usdemo.records import EstimatorSpec, ReaderSpec, WriterSpec


def _estimate(neutral, emotional, params):
    raise AssertionError("not called")


def _apply(component, target, intensity, params):
    raise AssertionError("not called")


def test_a_well_formed_estimator_record():
    spec = EstimatorSpec("ok", "", _estimate, _apply, version="2.1", params={"k": Param(3, "", minimum=1)},
                         min_frames=5)
    assert spec.default_params == {"k": 3} and spec.major_version == "2"
    assert spec.resolve({"k": "4"}) == {"k": 4}


@pytest.mark.parametrize("kwargs, message", [
    ({"estimate": lambda neutral, emotional: None},
     r"estimator 'bad': estimate\(neutral, emotional\) cannot be called as estimate\(neutral, emotional, params\)"),
    ({"apply": lambda component, target, params: None}, r"apply\(component, target, params\) cannot be called"),
    ({"apply": 3}, "apply must be callable"),
    ({"version": "one"}, "version 'one' must be MAJOR"),
    ({"version": 1}, "must be MAJOR"),
    ({"min_frames": 0}, "min_frames must be a positive integer"),
    ({"params": {"k": 3}}, "parameter 'k' must be a usdemo.params.Param, not int"),
    ({"params": {"k": Param("x", "")}}, "estimator 'bad' parameter 'k': a string parameter needs choices"),
])
def test_bad_estimator_records_are_refused(kwargs, message):
    args = {"name": "bad", "description": "", "estimate": _estimate, "apply": _apply, **kwargs}
    with pytest.raises(PluginError, match=message):
        EstimatorSpec(**args)


def test_defaults_and_star_args_satisfy_the_protocol():
    EstimatorSpec("ok", "", lambda *args: None, lambda component, target, intensity=1.0, params=None, **kw: None)


def test_reader_and_writer_signatures_are_checked():
    with pytest.raises(PluginError, match=r"reader 'r': read\(path\) cannot be called as read\(path, options\)"):
        ReaderSpec("r", (".x",), lambda path: None)
    with pytest.raises(PluginError, match=r"writer 'w': write\(clip, path\) cannot be called"):
        WriterSpec("w", (".x",), lambda clip, path: None)
