"""The HIERARCHY section of a BVH file: joints, offsets and channels, in file order.

Grammar accepted (keywords compared case-insensitively)::

    HIERARCHY
    ROOT <name> { <body> }          one or more roots
    body   := OFFSET x y z | CHANNELS n <name>*n | JOINT <name> { <body> } | End Site { OFFSET x y z }
    MOTION

OFFSET and CHANNELS may come in either order, each at most once, OFFSET is required and
CHANNELS may be absent (no channels). A joint name is the rest of its line up to ``{``, so
names with colons (``mixamorig:Hips``) or spaces survive. Each joint has its own channel
count and order; channel names are ``[XYZ]position`` / ``[XYZ]rotation`` (any case), each at
most once per joint.

End Sites become joints named ``<Parent>_End`` (``_End_2``, ``_End_3``... when that name is
taken by any joint of the file), with their OFFSET and no channels.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .tokens import Token, TokenStream

#: Canonical channel names; the file's spelling is kept in ``BvhJoint.channels``.
CHANNEL_NAMES = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
_CANONICAL = {c.upper(): c for c in CHANNEL_NAMES}
_KEYWORDS = {"{", "}", "OFFSET", "CHANNELS", "JOINT", "END", "ROOT", "MOTION"}


@dataclass
class BvhJoint:
    """One joint (or End Site) as the file declares it.

    offset: (3,) OFFSET in file units. channels: channel names exactly as written.
    parent: index of the parent joint in the joint list, -1 for a root.
    """

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...] = ()
    end_site: bool = False
    line: int = 0

    @property
    def canonical_channels(self) -> tuple[str, ...]:
        return tuple(_CANONICAL[c.upper()] for c in self.channels)


@dataclass
class Hierarchy:
    """The joints of a BVH file in file (depth-first, ancestral) order."""

    joints: list[BvhJoint] = field(default_factory=list)

    @property
    def n_channels(self) -> int:
        return sum(len(j.channels) for j in self.joints)

    def column_starts(self) -> list[int]:
        """For each joint, the index of its first channel's column in a MOTION row."""
        out, col = [], 0
        for j in self.joints:
            out.append(col)
            col += len(j.channels)
        return out


def parse_hierarchy(ts: TokenStream) -> Hierarchy:
    """Parse from ``HIERARCHY`` up to and including the ``MOTION`` keyword.

    Raises InputError naming the line and column of the first problem: a missing section,
    an unknown channel name, a wrong count, unbalanced braces, a duplicate joint name.
    """
    first = ts.peek()
    if first is None:
        raise ts.error("empty file, expected a BVH file starting with HIERARCHY", line=1)
    ts.expect("HIERARCHY", "HIERARCHY (a BVH file starts with it)")
    h = Hierarchy()
    named: dict[str, int] = {}
    while True:
        tok = ts.peek()
        if tok is None:
            if not h.joints:
                raise ts.error("expected ROOT after HIERARCHY, found the end of the file", line=ts.line + 1)
            raise ts.error("missing MOTION section: expected MOTION after the hierarchy, found the end "
                           "of the file", line=ts.line + 1)
        word = tok.text.upper()
        if word == "ROOT":
            ts.next("ROOT")
            _parse_joint(ts, h, tok, parent=-1, named=named)
        elif word == "MOTION":
            if not h.joints:
                raise ts.error("expected ROOT before MOTION: the hierarchy has no joints", tok)
            ts.next("MOTION")
            break
        elif tok.text == "}":
            raise ts.error("unbalanced braces: '}' without a matching '{'", tok)
        else:
            raise ts.error(f"expected ROOT or MOTION, found {tok.text!r}", tok)
    _name_end_sites(h, set(named))
    return h


def _joint_name(ts: TokenStream, keyword: Token) -> str:
    parts = ts.rest_of_line(keyword.line)
    if not parts:
        raise ts.error(f"expected a joint name after {keyword.text}", line=keyword.line,
                       column=keyword.column + len(keyword.text))
    for p in parts:
        if p.text == "}":
            raise ts.error("unbalanced braces: '}' in a joint name", p)
    return " ".join(p.text for p in parts)


@dataclass
class _Open:
    """A joint whose ``{`` is open while its body is parsed (the explicit stack's entry)."""

    keyword: Token
    joint: BvhJoint
    index: int
    have_offset: bool = False
    have_channels: bool = False


#: most joints (End Sites included) a hierarchy may declare: far beyond any real skeleton
#: (hundreds), and a bound on what a hostile file can make the parser hold
MAX_JOINTS = 1 << 16


def _check_count(ts: TokenStream, h: Hierarchy, keyword: Token) -> None:
    if len(h.joints) >= MAX_JOINTS:
        raise ts.error(f"the hierarchy declares more than {MAX_JOINTS} joints (End Sites included); "
                       f"usdemo reads at most {MAX_JOINTS}", keyword)


def _open_joint(ts: TokenStream, h: Hierarchy, keyword: Token, parent: int,
                named: dict[str, int]) -> _Open:
    _check_count(ts, h, keyword)
    name = _joint_name(ts, keyword)
    if name in named:
        raise ts.error(f"duplicate joint name {name!r} (first declared on line {named[name]}); "
                       "expected unique joint names", keyword)
    named[name] = keyword.line
    ts.expect("{", f"'{{' to open {keyword.text} {name}")
    joint = BvhJoint(name=name, parent=parent, offset=np.zeros(3), line=keyword.line)
    h.joints.append(joint)
    return _Open(keyword, joint, len(h.joints) - 1)


def _parse_joint(ts: TokenStream, h: Hierarchy, keyword: Token, parent: int,
                 named: dict[str, int]) -> None:
    """A ROOT (or JOINT) and everything below it. Iterative, with an explicit stack: a chain of
    any depth parses (Python's recursion limit would stop a recursive parser near 1,000)."""
    stack = [_open_joint(ts, h, keyword, parent, named)]
    while stack:
        top = stack[-1]
        name = top.joint.name
        tok = ts.peek()
        if tok is None or tok.text.upper() == "MOTION":
            raise ts.error(f"unbalanced braces: {top.keyword.text} {name} (line {top.keyword.line}) is never "
                           f"closed; expected '}}', found {'the end of the file' if tok is None else 'MOTION'}",
                           tok, line=ts.line + 1 if tok is None else None)
        word = tok.text.upper()
        if word == "OFFSET":
            ts.next("OFFSET")
            if top.have_offset:
                raise ts.error(f"second OFFSET in {name}; expected one", tok)
            top.joint.offset = np.array([ts.number(f"OFFSET {axis} of {name}") for axis in "XYZ"])
            top.have_offset = True
        elif word == "CHANNELS":
            ts.next("CHANNELS")
            if top.have_channels:
                raise ts.error(f"second CHANNELS in {name}; expected one", tok)
            top.joint.channels = _parse_channels(ts, name)
            top.have_channels = True
        elif word == "JOINT":
            ts.next("JOINT")
            stack.append(_open_joint(ts, h, tok, top.index, named))
        elif word == "END":
            ts.next("End Site")
            ts.expect("Site", "'Site' after 'End'")
            _parse_end_site(ts, h, tok, parent=top.index)
        elif tok.text == "}":
            ts.next("}")
            if not top.have_offset:
                raise ts.error(f"{top.keyword.text} {name} has no OFFSET; expected 'OFFSET x y z'", top.keyword)
            stack.pop()
        else:
            raise ts.error(f"expected OFFSET, CHANNELS, JOINT, End Site or '}}' in {name}, "
                           f"found {tok.text!r}", tok)


def _parse_channels(ts: TokenStream, name: str) -> tuple[str, ...]:
    count = ts.integer(f"the channel count of {name}")
    out: list[str] = []
    seen: set[str] = set()
    for k in range(count):
        tok = ts.next(f"channel {k + 1} of {count} of {name}")
        canon = _CANONICAL.get(tok.text.upper())
        if canon is None and tok.text.upper() in _KEYWORDS:
            raise ts.error(f"'CHANNELS {count}' in {name} lists only {k} channel name{'s' if k != 1 else ''}; "
                           f"expected {count}, found {tok.text!r}", tok)
        if canon is None:
            raise ts.error(f"unknown channel name {tok.text!r} in {name} (channel {k + 1} of {count}); "
                           f"expected one of {', '.join(CHANNEL_NAMES)}", tok)
        if canon in seen:
            raise ts.error(f"channel {tok.text!r} appears twice in {name}; expected each channel once", tok)
        seen.add(canon)
        out.append(tok.text)
    return tuple(out)


def _parse_end_site(ts: TokenStream, h: Hierarchy, keyword: Token, parent: int) -> None:
    _check_count(ts, h, keyword)
    ts.expect("{", "'{' after End Site")
    ts.expect("OFFSET", "OFFSET in End Site")
    offset = np.array([ts.number("End Site OFFSET " + axis) for axis in "XYZ"])
    tok = ts.next("'}' to close End Site")
    if tok.text != "}":
        raise ts.error(f"expected '}}' to close the End Site opened on line {keyword.line}, "
                       f"found {tok.text!r}", tok)
    h.joints.append(BvhJoint(name="", parent=parent, offset=offset, end_site=True, line=keyword.line))


def _name_end_sites(h: Hierarchy, taken: set[str]) -> None:
    used = set(taken)
    next_k: dict[str, int] = {}  # per base name, the suffix to try next: linear in End Sites
    for j in h.joints:
        if not j.end_site:
            continue
        base = h.joints[j.parent].name + "_End"
        name, k = base, next_k.get(base, 1)
        if k > 1:
            name = f"{base}_{k}"
        while name in used:
            k += 1
            name = f"{base}_{k}"
        next_k[base] = k + 1
        used.add(name)
        j.name = name
