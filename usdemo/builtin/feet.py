"""Built-in plugin: the ``feet`` post-process (:func:`usdemo.feet.plant`), run after every estimator."""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..clip import Clip
from ..feet import IK_MAX, IK_PASSES, IK_UNTIL, SMOOTHING, plant
from ..feet.lock import MODES
from ..hookspecs import hookimpl
from ..params import Param
from ..records import PostProcessSpec

NAME = "feet"
VERSION = "1"

#: parameter -> Param; ``mode`` is what ``--feet planted|target`` sets (``off`` skips the stage)
PARAMS: dict[str, Param] = {
    "mode": Param("planted", "'planted' = feet O puts down stay put, 'target' = feet move as in T "
                             "while T plants them", choices=MODES),
    "smoothing": Param(SMOOTHING, "frames^2: weight of the root correction's smoothness against its "
                                  "contacts (0 = exact contacts, linear between)", minimum=0.0),
    "ik": Param(True, "after the root correction, two-bone leg IK holds each planted ankle in place"),
    "ik_max": Param(IK_MAX, "metres: one IK pass moves an ankle or a toe at most this far", minimum=0.0),
    "ik_passes": Param(IK_PASSES, "the most passes of the leg IK (each plants the contacts the last one left)",
                       minimum=1.0),
    "ik_until": Param(IK_UNTIL, "no further IK pass once O skates at most this times T's skating "
                                "(0 = every pass)", minimum=0.0),
    "roll": Param(True, "the IK holds the toe too, turning the foot about the ankle"),
}


def run(target: Clip, output: Clip, params: Mapping[str, Any]) -> Clip:
    """:func:`usdemo.feet.plant` with the resolved ``params``."""
    return plant(target, output, params["mode"], smoothing=params["smoothing"], ik=params["ik"],
                 ik_max=params["ik_max"], ik_passes=int(params["ik_passes"]), roll=params["roll"],
                 ik_until=params["ik_until"])


@hookimpl
def usdemo_postprocesses():
    return [PostProcessSpec(name=NAME, description="planted feet kept planted: the root's path corrected, "
                                                   "then two-bone leg IK (--feet planted|target|off)",
                            run=run, version=VERSION, params=PARAMS)]
