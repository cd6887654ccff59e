"""The host's post-processes: passes run on every estimator's output, after its ``apply``.

The chain is the built-in ``feet`` stage (:mod:`usdemo.feet`: the root's path corrected so
that planted feet do not slide, then leg IK), unless ``feet="off"``, followed by each
post-process named in ``post`` (a plugin's, :class:`usdemo.records.PostProcessSpec`), in that
order. Each gets T (as the estimator received it) and the output so far, and its params typed
(``post_params[name]``; the feet's ``mode`` is ``feet``). The output's metadata
``"postprocess"`` records what ran: ``[{"name", "version", "params", "changed"}, ...]``
(``changed``: whether it returned a new clip), which :func:`provenance` turns into the output
layer's provenance.

Why the host and not each estimator: every estimator, a plugin's included, then gets feet no
worse than the target's, and no estimator does them twice.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .clip import Clip
from .errors import PluginError, UsdemoError
from .plugins import get_host
from .records import PostProcessSpec

FEET = "feet"
#: the values of ``--feet``: the feet stage's modes, and ``off`` (no feet stage)
FEET_MODES = ("planted", "target", "off")
DEFAULT_FEET = "planted"
METADATA_KEY = "postprocess"


@dataclass(frozen=True)
class Stage:
    """One post-process of a chain with its resolved params."""

    spec: PostProcessSpec
    params: dict[str, Any]


def check_feet(mode: Any) -> str:
    """``mode`` if it is one of :data:`FEET_MODES`; a UsdemoError naming them otherwise."""
    if not isinstance(mode, str) or mode not in FEET_MODES:
        raise UsdemoError(f"feet {mode!r}: expected one of {', '.join(FEET_MODES)}")
    return mode


def resolve_chain(feet: str = DEFAULT_FEET, post: Sequence[str] = (),
                  post_params: Mapping[str, Mapping[str, Any]] | None = None) -> list[Stage]:
    """The stages to run, params resolved (module docstring); fails before any work on an
    unknown post-process, an unknown or bad parameter, or ``feet`` outside :data:`FEET_MODES`."""
    feet = check_feet(feet)
    post_params = dict(post_params or {})
    if isinstance(post, str):
        post = (post,)
    names = ([FEET] if feet != "off" else []) + list(post)
    if len(set(names)) != len(names):
        raise UsdemoError(f"post-processes {', '.join(names)}: each may run once ({FEET!r} is run by --feet)")
    unknown = sorted(set(post_params) - set(names))
    if unknown:
        raise UsdemoError(f"parameters given for post-process {unknown[0]!r}, which is not run "
                          f"(running: {', '.join(names) or 'none'})")
    host = get_host()
    stages = []
    for name in names:
        spec = host.by_name("postprocess", name)
        given = dict(post_params.get(name, {}))
        if name == FEET:
            if "mode" in given and given["mode"] != feet:
                raise UsdemoError(f"the feet mode is set by feet={feet!r} (--feet), not by its params")
            given["mode"] = feet
        stages.append(Stage(spec, spec.resolve(given)))
    return stages


def run_chain(target: Clip, output: Clip, stages: Sequence[Stage]) -> Clip:
    """``output`` after every stage in turn, its metadata recording them (module docstring)."""
    done = []
    for stage in stages:
        spec = stage.spec
        new = spec.run(target, output, dict(stage.params))
        if not isinstance(new, Clip):
            raise PluginError(f"post-process {spec.name!r} returned {type(new).__name__} from run(), "
                              "expected a Clip")
        if new.joints != output.joints:
            raise PluginError(f"post-process {spec.name!r} returned a clip with other joints than its input's")
        done.append({"name": spec.name, "version": spec.version, "params": dict(stage.params),
                     "changed": new is not output})
        output = new
    return output.replace(metadata={**output.metadata, METADATA_KEY: done})


def provenance(clip: Clip, feet: str) -> dict[str, Any]:
    """What an output layer records about its post-processes: ``feet`` (the mode asked for)
    and ``postprocess`` (what ran on ``clip``, from its metadata; empty when none ran, e.g.
    at intensity 0, where the output is the target itself)."""
    return {"feet": feet, "postprocess": [dict(r) for r in clip.metadata.get(METADATA_KEY, [])]}
