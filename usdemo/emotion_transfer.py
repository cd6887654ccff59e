"""Extract an emotion component, apply it, or both, through whichever estimator plugin is named.

The host's side of the estimator contract (:class:`usdemo.records.Estimator`) lives here, the
same for every estimator: parameters resolved once and handed over typed
(:mod:`usdemo.params`), the record's ``min_frames`` for every clip, the intensity check,
intensity 0 returning the target itself, the version rule (a component is applied by the
estimator that made it, installed with the same MAJOR version number; another is refused with
"extract it again"), joint matching between clips of different skeletons, and the component's
provenance (params, sources). The estimator only ever sees clips whose joints it can use
directly:

- ``estimate(neutral, emotional, params)`` gets the two clips restricted to their common
  joints, in the neutral's order and with the neutral's names, and both in the neutral's up axis;
- ``apply(component, target, intensity, params)`` gets the full target (in the component's up
  axis) and a component re-keyed to the target's joint names (only the joints that matched);
  target joints the component lacks must keep their motion.

Joint names in a component are the neutral clip's, and so is its up axis (``extra["up_axis"]``):
a root's rotation is a world orientation, so the emotional clip is brought into the neutral's up
axis before estimating, and a target of the other axis is turned into it for ``apply`` and the
result turned back (:func:`usdemo.clip_ops.to_up_axis`). Intensity 0 returns the target itself
(exactly, whatever the estimator would do); joints without a component are reported in one
:class:`~usdemo.errors.UsdemoWarning`. After the estimator's ``apply`` the host runs the
post-processes (:mod:`usdemo.postprocess`; by default the feet stage, :mod:`usdemo.feet`) on
the output and the target in the component's up axis, before turning the output back.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import sha256_file
from .clip import Clip
from .clip_ops import to_up_axis
from .component.model import EmotionComponent
from .errors import InputError, PluginError, UsdemoError, UsdemoWarning
from .joint_map import DEFAULT_MIN_MATCH, JointMap, check_min_match, as_joint_map, describe_names, match_pair, match_target
from .plugins import get_host
from .postprocess import DEFAULT_FEET, resolve_chain, run_chain
from .records import EstimatorSpec

DEFAULT_ESTIMATOR = "variance-bbox"


# -- the contract the host keeps for every estimator --------------------------------------------
def resolve_params(spec: EstimatorSpec, params: Mapping[str, Any] | None,
                   base: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Every parameter of ``spec``, typed: its defaults, then ``base`` (a component's recorded
    params; keys the estimator no longer declares are ignored), then ``params`` (an unknown key
    is an error listing the known ones; a bad value an error naming the estimator and the key)."""
    return spec.resolve(params, stored=base)


def check_params(estimator: str, params: Mapping[str, Any] | None) -> dict[str, Any]:
    """The params ``estimator`` would use for ``params`` (for failing before reading inputs)."""
    return resolve_params(_estimator(estimator), params)


def check_intensity(intensity: Any) -> float:
    """``intensity`` as a finite float (strings are parsed); UsdemoError otherwise."""
    value = intensity
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            raise UsdemoError(f"intensity must be a number, got {intensity!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise UsdemoError(f"intensity must be a number, got {intensity!r}")
    value = float(value)
    if not math.isfinite(value):
        raise UsdemoError(f"intensity must be a finite number, got {intensity!r}")
    return value


def check_intensity_for(estimator: str, intensity: Any) -> float:
    """``intensity`` as a float within ``estimator``'s declared range (for failing before reading
    inputs); UsdemoError otherwise."""
    return _estimator(estimator).check_intensity(check_intensity(intensity))


def _estimator(name: str) -> EstimatorSpec:
    return get_host().by_name("estimator", name)


def _check_length(clip: Clip, role: str, spec: EstimatorSpec) -> None:
    """The estimator's ``min_frames``, for the ``role`` clip; InputError naming the file."""
    if clip.n_frames < spec.min_frames:
        reason = f" ({spec.min_frames_reason})" if spec.min_frames_reason else ""
        raise InputError(f"the {role} clip has {clip.n_frames} frame{'s' if clip.n_frames != 1 else ''}; "
                         f"{spec.name} needs at least {spec.min_frames}{reason}", path=clip.source.path)


def _major(version: str) -> str:
    """The MAJOR of a ``MAJOR[.MINOR...]`` version string (the whole string when it has none)."""
    m = re.match(r"\s*(\d+)", str(version))
    return m.group(1) if m else str(version).strip()


def _source_entry(clip: Clip, role: str) -> dict[str, str]:
    entry = {"role": role}
    src = clip.source
    if src.path:
        entry["path"] = os.fspath(src.path)
    sha = src.sha256
    if not sha and src.path and Path(src.path).is_file():
        sha = sha256_file(src.path)
    if sha:
        entry["sha256"] = sha
    if src.format:
        entry["format"] = src.format
    return entry


# -- the three operations ---------------------------------------------------------------------
def extract(neutral: Clip, emotional: Clip, estimator: str = DEFAULT_ESTIMATOR,
            params: Mapping[str, Any] | None = None,
            joint_map: JointMap | Mapping | str | os.PathLike | None = None) -> EmotionComponent:
    """The emotion component of ``emotional`` relative to ``neutral`` (same action, any skeletons).

    ``params`` are validated against the estimator's ``default_params`` and merged over them;
    the component records the merged params and the two clips as its sources. ``joint_map``:
    a JointMap, a mapping or a mapping-file path (see :mod:`usdemo.joint_map`).
    """
    spec = _estimator(estimator)
    merged = resolve_params(spec, params)
    jm = as_joint_map(joint_map)
    _check_length(neutral, "neutral", spec)
    _check_length(emotional, "emotional", spec)
    # a Y-up and a Z-up take of one action: compare them in one world (the roots' rotations
    # would otherwise differ by the 90 deg between the axes, and that would become the emotion)
    n_sub, e_sub, match = match_pair(neutral, to_up_axis(emotional, neutral.up_axis), jm)
    missing = [(role, names) for role, names in (("neutral", match.unmatched_src),
                                                ("emotional", match.unmatched_dst)) if names]
    if missing:
        warnings.warn("joints with no counterpart get no emotion component: " + "; ".join(
            f"{role}: {describe_names(names, 20)}" for role, names in missing), UsdemoWarning, stacklevel=2)
    component = spec.estimate(n_sub, e_sub, merged)
    if not isinstance(component, EmotionComponent):
        raise PluginError(f"estimator {spec.name!r} returned {type(component).__name__} from estimate(), "
                          "expected an EmotionComponent")
    if component.estimator != spec.name:
        raise PluginError(f"estimator {spec.name!r} returned a component labelled {component.estimator!r}")
    changes: dict[str, Any] = {"params": {**merged, **component.params},
                               "extra": {**component.extra, "up_axis": neutral.up_axis}}
    if not component.sources:
        changes["sources"] = [_source_entry(neutral, "neutral"), _source_entry(emotional, "emotional")]
    return dataclasses.replace(component, **changes)


def _rekey(component: EmotionComponent, src: tuple[int, ...], names: list[str]) -> EmotionComponent:
    """The component restricted to joints ``src`` (indices) and renamed to ``names``."""
    idx = np.asarray(src, dtype=np.int64)
    rename = {component.joints[i]: n for i, n in zip(src, names)}
    fallbacks = []
    for fb in component.fallbacks:
        joint = fb.get("joint")
        if joint is None or joint in rename:
            fallbacks.append({**fb, "joint": rename[joint]} if joint is not None else dict(fb))
    return dataclasses.replace(component, joints=tuple(names),
                               values={k: v[idx] for k, v in component.values.items()},
                               fallbacks=fallbacks)


def _component_estimator(component: EmotionComponent, estimator: str | None,
                         path: str | os.PathLike | None = None) -> EstimatorSpec:
    """The installed estimator that made ``component``; errors as :func:`apply` documents,
    naming ``path`` (the file the component was loaded from) when given."""
    if estimator is not None and estimator != component.estimator:
        raise UsdemoError(f"the component was made by estimator {component.estimator!r}, not {estimator!r}; "
                          "apply uses the component's own estimator (drop --estimator)", path=path)
    try:
        spec = _estimator(component.estimator)
    except PluginError as exc:
        raise PluginError(f"the component was made by estimator {component.estimator!r}, which is not "
                          f"available: {exc.message}", path=path) from None
    if _major(component.estimator_version) != spec.major_version:
        raise UsdemoError(f"the component was made by {spec.name} version {component.estimator_version}, "
                          f"but version {spec.version} is installed; extract it again", path=path)
    return spec


def effective_params(component: EmotionComponent, params: Mapping[str, Any] | None = None, *,
                     estimator: str | None = None, path: str | os.PathLike | None = None
                     ) -> dict[str, Any]:
    """The params :func:`apply` would use: defaults, then the component's, then ``params``.

    Refuses the component as :func:`apply` does (another estimator, one not installed, another
    major version); ``path``, the file the component was loaded from, is named in those errors.
    """
    return resolve_params(_component_estimator(component, estimator, path), params, base=component.params)


def apply(component: EmotionComponent, target: Clip, intensity: float = 1.0,
          params: Mapping[str, Any] | None = None,
          joint_map: JointMap | Mapping | str | os.PathLike | None = None, *,
          estimator: str | None = None, min_match: float = DEFAULT_MIN_MATCH, feet: str = DEFAULT_FEET,
          post: Sequence[str] = (), post_params: Mapping[str, Mapping[str, Any]] | None = None) -> Clip:
    """``target`` with ``component`` added at ``intensity`` (0: the target, 1: the full effect).

    ``min_match``: the share of the target's animated joints that must get a component
    (:func:`usdemo.joint_map.check_min_match`; 0 applies to whatever matched).

    The estimator is the one that made the component; ``estimator``, if given, must agree.
    Its params are the component's, updated by ``params``. A component whose estimator
    version has another major number than the installed estimator's is refused.

    Then the post-processes run (:mod:`usdemo.postprocess`): the feet stage in mode ``feet``
    (``"planted"``, ``"target"``, or ``"off"`` for the estimator's own output), then each one
    named in ``post``, with ``post_params[name]``; the output's metadata records them.
    """
    intensity = check_intensity(intensity)
    stages = resolve_chain(feet, post, post_params)
    if not isinstance(component, EmotionComponent):
        raise UsdemoError(f"apply needs an EmotionComponent, got {type(component).__name__}")
    spec = _component_estimator(component, estimator)
    spec.check_intensity(intensity)
    merged = resolve_params(spec, params, base=component.params)
    _check_length(target, "target", spec)
    jm = as_joint_map(joint_map)
    match = match_target(component.joints, target, jm)
    check_min_match(match, target, min_match)
    notes = []
    if match.unmatched_dst:
        notes.append("target joints with no emotion component keep their motion: "
                     + describe_names(match.unmatched_dst, 20))
    if match.unmatched_src:
        notes.append(f"component joints not in the target are unused: {describe_names(match.unmatched_src, 20)}")
    if notes:
        warnings.warn("; ".join(notes), UsdemoWarning, stacklevel=2)
    if intensity == 0.0:
        return target
    keyed = _rekey(component, match.src, [match.dst_names[d] for d in match.dst])
    keyed = dataclasses.replace(keyed, params=merged)
    posed = _in_component_world(component, target)
    out = spec.apply(keyed, posed, intensity, merged)
    if not isinstance(out, Clip):
        raise PluginError(f"estimator {spec.name!r} returned {type(out).__name__} from apply(), expected a Clip")
    if out.joints != target.joints:
        raise PluginError(f"estimator {spec.name!r} returned a clip with other joints than the target's")
    out = run_chain(posed, out, stages)
    if posed is not target:
        out = to_up_axis(out, target.up_axis).replace(skeleton=target.skeleton)
    return out


def _in_component_world(component: EmotionComponent, target: Clip) -> Clip:
    """The target in the up axis the component was measured in (``extra["up_axis"]``, written by
    :func:`extract`; a component without it is applied to the target as it is)."""
    up = component.extra.get("up_axis")
    if up is None:
        return target
    if up not in ("Y", "Z"):
        raise UsdemoError(f"the component records up axis {up!r}; expected Y or Z")
    return to_up_axis(target, up)


def transfer(neutral: Clip, emotional: Clip, target: Clip, estimator: str = DEFAULT_ESTIMATOR,
             params: Mapping[str, Any] | None = None, intensity: float = 1.0,
             joint_map: JointMap | Mapping | str | os.PathLike | None = None, *,
             min_match: float = DEFAULT_MIN_MATCH, feet: str = DEFAULT_FEET, post: Sequence[str] = (),
             post_params: Mapping[str, Mapping[str, Any]] | None = None
             ) -> tuple[Clip, EmotionComponent]:
    """Extract the component of (neutral, emotional) and apply it to ``target``: (output, component).

    ``feet``, ``post`` and ``post_params``: the post-processes, as :func:`apply` runs them."""
    intensity = _estimator(estimator).check_intensity(check_intensity(intensity))
    resolve_chain(feet, post, post_params)  # fail before the extraction
    jm = as_joint_map(joint_map)
    _check_length(target, "target", _estimator(estimator))
    component = extract(neutral, emotional, estimator=estimator, params=params, joint_map=jm)
    return apply(component, target, intensity=intensity, joint_map=jm, min_match=min_match, feet=feet,
                 post=post, post_params=post_params), component
