"""Which BVH channels each joint gets, and its OFFSET: the hierarchy half of the writer.

Rules, per joint (a loop over joints, each vectorised over frames):

- A clip read from BVH carries ``metadata["bvh_channels"]`` (per joint, the channel names as
  the file wrote them) and ``metadata["bvh_end_sites"]``: each joint keeps its channels, names
  and order included, so that a BVH -> Clip -> BVH round trip gives the file's layout back.
  Channels are *added* only where the clip now needs them: position channels for an axis whose
  translation varies, rotation channels (completing the order, e.g. ``Zrotation Xrotation`` ->
  ``+ Yrotation``) when the rotation leaves the listed axes. Metadata that does not fit the
  clip (another joint count, an unknown channel) is ignored.
- Otherwise: a root gets ``Xposition Yposition Zposition Zrotation Xrotation Yrotation``, any
  other joint ``Zrotation Xrotation Yrotation``, with the three position channels in front
  where its translation varies over the clip.
- A joint listed in ``bvh_end_sites`` that is a leaf with a constant translation is written
  as an ``End Site`` (whose OFFSET is that translation); its rotation moves nothing and is
  not written. Without metadata no joint becomes an End Site (a leaf is a JOINT with
  channels and no children), so that reading the file back gives the clip's joints exactly.
- OFFSET: for an axis a position channel drives, the rest translation (the position channel
  replaces it, as in every BVH reader); for the others, the (constant) translation.
"""
from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from usdemo.clip import Clip

DEFAULT_ROOT = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
DEFAULT_JOINT = ("Zrotation", "Xrotation", "Yrotation")
_AXIS = "XYZ"


@dataclass(frozen=True)
class JointLayout:
    """One joint as written: ``name``, ``parent`` (clip index, -1 for a root), ``end_site``,
    ``offset`` (3,) in output units, ``channels`` (names as written) and ``rotation_order``
    (the axes of the rotation channels in channel order, completed to three axes, e.g. "ZXY")."""

    name: str
    parent: int
    end_site: bool
    offset: np.ndarray
    channels: tuple[str, ...]
    rotation_order: str


def _kind(channel: str) -> tuple[str, int] | None:
    """("position" | "rotation", axis index) of a channel name, None if it is not one."""
    m = re.fullmatch(r"([XYZ])(POSITION|ROTATION)", channel.strip().upper())
    if not m:
        return None
    return m.group(2).lower(), _AXIS.index(m.group(1))


def file_channels(clip: Clip) -> list[tuple[str, ...] | None]:
    """Per joint the channels recorded by a BVH reader, or None where there are none usable."""
    meta = clip.metadata.get("bvh_channels")
    if not isinstance(meta, Sequence) or isinstance(meta, str) or len(meta) != clip.n_joints:
        return [None] * clip.n_joints
    out: list[tuple[str, ...] | None] = []
    for chans in meta:
        if not isinstance(chans, Sequence) or isinstance(chans, str):
            out.append(None)
            continue
        chans = tuple(str(c) for c in chans)
        kinds = [_kind(c) for c in chans]
        if any(k is None for k in kinds) or len(set(kinds)) != len(kinds):
            out.append(None)
        else:
            out.append(chans)
    return out


def bvh_names(clip: Clip) -> list[str]:
    """Joint names for the file: ``metadata["original_names"]`` when it fits, else the clip's.

    Whitespace runs become one space (BVH readers join a name's words with one) and braces
    become ``_`` (they would end the name).
    """
    names: Sequence[Any] = clip.joints
    orig = clip.metadata.get("original_names")
    if (isinstance(orig, Sequence) and not isinstance(orig, str) and len(orig) == clip.n_joints
            and all(isinstance(n, str) and n.strip() for n in orig) and len(set(orig)) == len(orig)):
        names = orig
    return [re.sub(r"[{}]", "_", " ".join(str(n).split())) for n in names]


def _insert_after_last(channels: list[str], kind: str, extra: list[str], default_at: int) -> list[str]:
    idx = [i for i, c in enumerate(channels) if _kind(c)[0] == kind]
    at = idx[-1] + 1 if idx else default_at
    return channels[:at] + extra + channels[at:]


def plan(clip: Clip, translations: np.ndarray, scale: float, *, tol: float) -> list[JointLayout]:
    """The layout of every joint (clip order), rotation channels not yet completed.

    translations: (F, J, 3) in output units; ``scale`` converts clip units to output units
    (for the rest translations). tol: a translation axis whose range over the clip exceeds
    ``tol`` (output units) varies.
    """
    sk = clip.skeleton
    rest = np.asarray(sk.rest_translations) * scale
    varies = np.ptp(translations, axis=0) > tol                                # (J, 3)
    children = sk.children()
    metas = file_channels(clip)
    end_meta = clip.metadata.get("bvh_end_sites")
    end_sites = set(end_meta) if isinstance(end_meta, Sequence) and not isinstance(end_meta, str) else set()
    names = bvh_names(clip)
    out: list[JointLayout] = []
    for j in range(clip.n_joints):
        parent = int(sk.parents[j])
        if clip.joints[j] in end_sites and not children[j] and not varies[j].any() and parent >= 0:
            out.append(JointLayout(names[j], parent, True, translations[0, j].copy(), (), ""))
            continue
        chans = metas[j]
        if chans is None:
            chans = DEFAULT_ROOT if parent < 0 or varies[j].any() else DEFAULT_JOINT
        chans_l = list(chans)
        pos_axes = [_kind(c)[1] for c in chans_l if _kind(c)[0] == "position"]
        add_pos = [f"{_AXIS[a]}position" for a in range(3) if varies[j, a] and a not in pos_axes]
        if add_pos:
            chans_l = _insert_after_last(chans_l, "position", add_pos, 0)
        rot_axes = "".join(_AXIS[_kind(c)[1]] for c in chans_l if _kind(c)[0] == "rotation")
        order = rot_axes + "".join(a for a in _AXIS if a not in rot_axes)
        driven = {_kind(c)[1] for c in chans_l if _kind(c)[0] == "position"}
        offset = np.array([rest[j, a] if a in driven else translations[0, j, a] for a in range(3)])
        out.append(JointLayout(names[j], parent, False, offset, tuple(chans_l), order))
    return out


def complete_rotation(layout: JointLayout, euler: np.ndarray, tol_deg: float) -> JointLayout:
    """Add the missing rotation channels to ``layout`` if the Euler angles (F, 3) in
    ``layout.rotation_order`` use an axis its channels do not list (beyond ``tol_deg``)."""
    chans = list(layout.channels)
    listed = sum(1 for c in chans if _kind(c)[0] == "rotation")
    if listed == 3 or not np.any(np.abs(euler[:, listed:]) > tol_deg):
        return layout
    extra = [f"{a}rotation" for a in layout.rotation_order[listed:]]
    chans = _insert_after_last(chans, "rotation", extra, len(chans))
    return JointLayout(layout.name, layout.parent, False, layout.offset, tuple(chans),
                       layout.rotation_order)


def depth_first(layouts: list[JointLayout]) -> list[int]:
    """Clip joint indices in BVH file order (depth first, children in clip order)."""
    children: list[list[int]] = [[] for _ in layouts]
    roots = []
    for j, lay in enumerate(layouts):
        (roots if lay.parent < 0 else children[lay.parent]).append(j)
    order: list[int] = []
    stack = list(reversed(roots))
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    return order
