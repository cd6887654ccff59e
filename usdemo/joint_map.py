"""Joint matching between clips of different files and skeletons.

The neutral (B), emotional (E) and target (T) clips may name their joints differently. A
match pairs joints of a *source* name list with joints of a *destination* list, in four
passes, each only among the joints the previous passes left unmatched:

1. an explicit mapping (``--joint-map map.json``), if given;
2. exact names;
3. a loose key: the part after the last namespace separator (``:``, ``|`` or ``/``, so
   ``mixamorig:LeftUpLeg`` and the USD path ``Hips/LeftUpLeg`` give ``LeftUpLeg``), lower-cased,
   with ``_``, ``-``, ``.`` and spaces removed: ``LeftUpLeg`` ~ ``left_up_leg`` ~
   ``mixamorig:LeftUpLeg``. A loose key is used only when it is unique on both sides, so two
   joints that differ only in case or separators never match by guess;
4. the loose key again after removing a prefix that *every* joint of a side shares up to a
   separator (``mixamorig_LeftUpLeg`` ~ ``LeftUpLeg``, ``Bip01 Spine`` ~ ``spine``): a prefix
   common to all joints says nothing about which joint it is.

Nothing fancier (no synonyms such as ``Thigh`` ~ ``UpLeg``, no ``L``/``Left`` rules): a wrong
guess would silently put one limb's emotion on another; use a mapping file instead.

Mapping file (JSON, UTF-8). Either a flat object, which maps component joint names (that is,
the neutral clip's names) to target joint names::

    {"Hips": "mixamorig:Hips", "LeftUpLeg": "mixamorig:LeftUpLeg"}

or an object per role, for when the emotional clip is named differently too::

    {"emotional": {"Hips": "hip"}, "target": {"Hips": "mixamorig:Hips"}}

Keys are always the neutral (component) names. Entries whose key is not a joint of the
source are ignored, with one :class:`~usdemo.errors.UsdemoWarning` naming them (one map can
serve several skeletons, so it is not an error, but a misspelt key should not go unnoticed);
an entry whose key is a joint but whose value is not a joint of the destination is an error,
as is a value used twice.
"""
from __future__ import annotations

import os
import re
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .clip import Clip, Skeleton
from .clip_ops import reduced_skeleton_parents, subset
from .errors import InputError, UsdemoWarning

ROLES = ("emotional", "target")
_NAMESPACE = re.compile(r"^.*[:|/]")
_SEPARATORS = re.compile(r"[\s_.\-]+")


def common_prefix(names: Sequence[str]) -> str:
    """The prefix all ``names`` share, up to and including its last separator (``_ : | / . -`` or
    space); "" for fewer than three names or when a name would be left empty."""
    if len(names) < 3:
        return ""
    prefix = os.path.commonprefix(list(names))
    cut = max(prefix.rfind(c) for c in "_:|/.- ")
    prefix = prefix[:cut + 1] if cut >= 0 else ""
    return prefix if prefix and all(len(n) > len(prefix) for n in names) else ""


def loose_key(name: str) -> str:
    """The case- and separator-insensitive key of a joint name, namespace prefix stripped."""
    return _SEPARATORS.sub("", _NAMESPACE.sub("", name)).lower()


@dataclass(frozen=True)
class JointMap:
    """An explicit mapping, per role: ``{"emotional": {neutral: emotional}, "target": {...}}``.

    ``path`` is the file it came from (for error messages), if any.
    """

    roles: Mapping[str, Mapping[str, str]] = field(default_factory=dict)
    path: str | None = None

    def for_role(self, role: str) -> dict[str, str]:
        return dict(self.roles.get(role, {}))

    @classmethod
    def from_mapping(cls, data: object, path: str | os.PathLike | None = None) -> "JointMap":
        """Validate a decoded mapping (flat or per role, see the module docstring)."""
        where = os.fspath(path) if path is not None else None
        if isinstance(data, JointMap):
            return data
        if not isinstance(data, Mapping):
            raise InputError(f"a joint map must be a JSON object, got {type(data).__name__}", path=where)
        if data and all(isinstance(v, Mapping) for v in data.values()):
            unknown = [k for k in data if k not in ROLES]
            if unknown:
                raise InputError(f"unknown joint-map role {unknown[0]!r}; expected "
                                 f"{' or '.join(ROLES)} (or a flat object of joint names)", path=where)
            roles = {r: _check_names(data[r], f"{r!r} map", where) for r in data}
        else:
            roles = {"target": _check_names(data, "joint map", where)}
        return cls(roles=roles, path=where)


def _check_names(m: object, what: str, where: str | None) -> dict[str, str]:
    if not isinstance(m, Mapping):
        raise InputError(f"the {what} must be an object of joint names", path=where)
    out: dict[str, str] = {}
    for k, v in m.items():
        if not isinstance(k, str) or not isinstance(v, str):
            raise InputError(f"the {what} maps {k!r} to {v!r}; names must be strings", path=where)
        out[k] = v
    return out


def load_joint_map(path: str | os.PathLike) -> JointMap:
    """Read a mapping file; InputError with line and column on malformed JSON."""
    from .paths import check_input_file
    from .textdata import load_json
    p = check_input_file(path, "joint-map file", expected="a JSON joint-map file")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"cannot read joint map: not UTF-8 text ({exc.reason} at byte {exc.start})",
                         path=p) from None
    except OSError as exc:
        raise InputError(f"cannot read joint map: {exc.strerror or exc}", path=p) from None
    return JointMap.from_mapping(load_json(text, p, "joint map"), p)


def as_joint_map(value: JointMap | Mapping | str | os.PathLike | None) -> JointMap | None:
    """A JointMap from a JointMap, a mapping, a file path, or None."""
    if value is None or isinstance(value, JointMap):
        return value
    if isinstance(value, Mapping):
        return JointMap.from_mapping(value)
    return load_joint_map(value)


@dataclass(frozen=True)
class Match:
    """Pairs of joints: ``src[i]`` ~ ``dst[i]`` (indices), in source order.

    ``how[i]`` is ``"map"``, ``"exact"``, ``"loose"`` or ``"prefix"``; ``src_names``/``dst_names`` are the
    full name lists matched; the unmatched joints of each side are listed.
    """

    src: tuple[int, ...]
    dst: tuple[int, ...]
    how: tuple[str, ...]
    src_names: tuple[str, ...]
    dst_names: tuple[str, ...]

    @property
    def pairs(self) -> list[tuple[str, str]]:
        return [(self.src_names[s], self.dst_names[d]) for s, d in zip(self.src, self.dst)]

    @property
    def unmatched_src(self) -> list[str]:
        used = set(self.src)
        return [n for i, n in enumerate(self.src_names) if i not in used]

    @property
    def unmatched_dst(self) -> list[str]:
        used = set(self.dst)
        return [n for i, n in enumerate(self.dst_names) if i not in used]

    @property
    def renamed(self) -> dict[str, str]:
        """Destination name -> source name, for the pairs whose names differ."""
        return {d: s for s, d in self.pairs if s != d}


def match_joints(src: Sequence[str], dst: Sequence[str], mapping: Mapping[str, str] | None = None, *,
                 map_path: str | None = None, dst_role: str = "target",
                 src_role: str = "source") -> Match:
    """Match joint names ``src`` to ``dst`` (see the module docstring for the passes).

    ``mapping``: explicit source -> destination names. Raises InputError (naming ``map_path``)
    when a mapped joint is missing from ``dst`` or two source joints map to one destination;
    entries whose key is not in ``src`` are skipped with one UsdemoWarning naming them (and
    ``map_path``) and saying the ``src_role`` has no such joints.
    """
    src = tuple(src)
    dst = tuple(dst)
    dst_index = {n: i for i, n in enumerate(dst)}
    pairs: dict[int, tuple[int, str]] = {}
    taken: dict[int, int] = {}
    mapping = mapping or {}
    src_set = set(src)
    skipped = [k for k in mapping if k not in src_set]
    if skipped:
        where = f"{map_path}: " if map_path else ""
        what = ("entry for {} is ignored: the {} has no such joint" if len(skipped) == 1 else
                "entries for {} are ignored: the {} has no such joints")
        warnings.warn(where + "the joint map's " + what.format(describe_names([repr(k) for k in skipped], 6), src_role),
                      UsdemoWarning, stacklevel=3)
    for s_name, d_name in mapping.items():
        if s_name not in src_set:
            continue
        if d_name not in dst_index:
            raise InputError(f"the joint map sends {s_name!r} to {d_name!r}, but the {dst_role} clip "
                             f"has no joint {d_name!r}", path=map_path)
        d = dst_index[d_name]
        if d in taken:
            raise InputError(f"the joint map sends both {src[taken[d]]!r} and {s_name!r} to "
                             f"{d_name!r}", path=map_path)
        s = src.index(s_name)
        pairs[s] = (d, "map")
        taken[d] = s
    for s, name in enumerate(src):
        if s not in pairs and name in dst_index and dst_index[name] not in taken:
            pairs[s] = (dst_index[name], "exact")
            taken[dst_index[name]] = s

    def unique_keys(names: Sequence[str], skip: set[int] | dict[int, object], strip: str = "") -> dict[str, int]:
        count: dict[str, int] = {}
        where: dict[str, int] = {}
        for i, n in enumerate(names):
            k = loose_key(n[len(strip):])
            count[k] = count.get(k, 0) + 1
            where[k] = i
        # keys shared by two joints of one side are ambiguous even if one is already matched
        return {k: where[k] for k, c in count.items() if c == 1 and k and where[k] not in skip}

    # pass 3, then once more without a prefix that every joint of a side shares
    # (``mixamorig_Hips`` as some USD exporters rename ``mixamorig:Hips``)
    for how, strip_src, strip_dst in (("loose", "", ""), ("prefix", common_prefix(src), common_prefix(dst))):
        if how == "prefix" and not (strip_src or strip_dst):
            break
        src_keys = unique_keys(src, pairs, strip_src)
        dst_keys = unique_keys(dst, taken, strip_dst)
        for k, s in src_keys.items():
            if k in dst_keys:
                pairs[s] = (dst_keys[k], how)
                taken[dst_keys[k]] = s
    order = sorted(pairs)
    return Match(src=tuple(order), dst=tuple(pairs[s][0] for s in order),
                 how=tuple(pairs[s][1] for s in order), src_names=src, dst_names=dst)


def describe_names(names: Iterable[str], limit: int = 12) -> str:
    """The first ``limit`` names comma-separated, then ``", ... (N in all)"`` if there are more."""
    names = list(names)
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def _match_some(src: Sequence[str], dst: Clip, joint_map: JointMap | None, dst_role: str,
                src_role: str, pair: str, src_label: str) -> Match:
    """:func:`match_joints` of ``src`` to ``dst``'s joints with the map's ``dst_role`` entries;
    an InputError naming ``dst``'s file when no joint matches (``pair``: who has none in common,
    ``src_label``: how to call ``src`` in the message)."""
    m = match_joints(src, dst.joints, joint_map.for_role(dst_role) if joint_map else None,
                     map_path=joint_map.path if joint_map else None, dst_role=dst_role,
                     src_role=src_role)
    if not m.src:
        raise InputError(
            f"{pair} have no joint in common ({src_label}: {describe_names(src, 6)}; "
            f"{dst_role}: {describe_names(dst.joints, 6)}); give a joint map with --joint-map",
            path=dst.source.path)
    return m


def match_pair(neutral: Clip, emotional: Clip, joint_map: JointMap | None = None) -> tuple[Clip, Clip, Match]:
    """Neutral and emotional restricted to their common joints, named and ordered as the neutral's.

    Raises InputError when they share no joint, or when the shared joints form different
    hierarchies (a joint whose nearest shared ancestor differs between the two).
    """
    m = _match_some(neutral.joints, emotional, joint_map, "emotional", "neutral clip",
                    "the neutral and emotional clips", "neutral")
    # each matched joint's nearest matched ancestor, as a pair index (-1: none), in N and in E
    n_par = reduced_skeleton_parents(neutral.skeleton.parents, list(m.src))
    e_order = np.argsort(m.dst, kind="stable")  # E's p-th matched joint (in E's order) is pair e_order[p]
    e_sorted = [m.dst[i] for i in e_order]
    e_par_sorted = reduced_skeleton_parents(emotional.skeleton.parents, e_sorted)
    e_par = np.full(len(m.src), -1, dtype=np.int64)
    e_par[e_order] = np.where(e_par_sorted >= 0, e_order[np.maximum(e_par_sorted, 0)], -1)
    bad = np.nonzero(n_par != e_par)[0]
    if len(bad):
        k = int(bad[0])
        name = m.src_names[m.src[k]]
        pn = m.src_names[m.src[n_par[k]]] if n_par[k] >= 0 else "none"
        pe = m.dst_names[m.dst[e_par[k]]] if e_par[k] >= 0 else "none"
        raise InputError(f"joint {name!r} hangs under {pn!r} in the neutral clip but under {pe!r} in "
                         "the emotional one; the shared joints must form one hierarchy",
                         path=emotional.source.path)
    names = [m.src_names[s] for s in m.src]
    n_sub = subset(neutral, list(m.src)) if len(m.src) < neutral.n_joints else neutral
    if list(m.dst) == list(range(emotional.n_joints)) and names == list(emotional.joints):
        e_sub = emotional
    else:
        e_sub = _reorder(subset(emotional, e_sorted), e_order, names, n_par)
    return n_sub, e_sub, m


def _reorder(clip: Clip, order: np.ndarray, names: Sequence[str], parents: np.ndarray) -> Clip:
    """``clip`` with its joints rearranged and renamed: its joint ``p`` holds pair ``order[p]``;
    the result holds pair ``i`` at position ``i``, named ``names[i]``, with ``parents``."""
    perm = np.empty(len(order), dtype=np.int64)
    perm[np.asarray(order)] = np.arange(len(order))
    sk = clip.skeleton
    skel = Skeleton(joints=tuple(names), parents=parents, rest_translations=sk.rest_translations[perm],
                    rest_rotations=sk.rest_rotations[perm],
                    bind_transforms=None if sk.bind_transforms is None else sk.bind_transforms[perm])
    meta = dict(clip.metadata)
    return clip.replace(skeleton=skel, translations=clip.translations[:, perm],
                        rotations=clip.rotations[:, perm],
                        scales=None if clip.scales is None else clip.scales[:, perm], metadata=meta)


def match_target(component_joints: Sequence[str], target: Clip, joint_map: JointMap | None = None) -> Match:
    """Match a component's joints (neutral names) to a target clip's; InputError if none match."""
    return _match_some(component_joints, target, joint_map, "target", "emotion component",
                       "the emotion component and the target clip", "component")


#: The share of a target's animated joints that must get a component for ``apply`` to go on
#: (``--min-match``): with fewer, the match is probably wrong (another skeleton's names) and
#: the output, the target with a few joints changed, would pass for a good result.
DEFAULT_MIN_MATCH = 0.8


def animated_joints(clip: Clip) -> np.ndarray:
    """(J,) bool: joints whose rotation or translation changes over the clip."""
    from .clip import constant_joints
    return ~(constant_joints(clip.rotations) & constant_joints(clip.translations))


def check_min_match(match: Match, target: Clip, min_match: float) -> None:
    """InputError (naming the target's file) when fewer than ``min_match`` (0..1) of the
    target's animated joints (all of them for a held pose) get a component; the message lists
    the unmatched ones and says how to match them. ``min_match`` 0 never refuses."""
    min_match = float(min_match)
    if not 0.0 <= min_match <= 1.0:
        raise InputError(f"min-match must be a share from 0 to 1, got {min_match:g}")
    animated = animated_joints(target)
    if not animated.any():
        animated = np.ones(target.n_joints, dtype=bool)
    matched = np.zeros(target.n_joints, dtype=bool)
    matched[list(match.dst)] = True
    n, k = int(animated.sum()), int((animated & matched).sum())
    if k >= min_match * n:
        return
    unmatched = [target.joints[j] for j in np.flatnonzero(animated & ~matched)]
    raise InputError(
        f"only {k} of the target's {n} animated joints match the component's ({k / n:.0%} < "
        f"--min-match {min_match:g}); unmatched: {describe_names(unmatched, 3)}; map them with "
        "--joint-map MAP.json or pass --min-match 0", path=target.source.path)
