"""Joint names as USD stores them, and back.

USD joint names are the elements of joint paths (``"Hips/Spine/Chest"``), and every element
must be a USD identifier ``[A-Za-z_][A-Za-z0-9_]*``. Clip joint names are free text
(``"mixamorig:Hips"``), so a writer sanitises them and keeps the originals (in the Skeleton's
customData, see :data:`CUSTOM_DATA_KEY`) so that a reader gives the clip's names back.

Pure Python: no pxr import, so this module is cheap and usable by any plugin.
"""
from __future__ import annotations

import re
from collections.abc import Sequence

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_BAD = re.compile(r"[^A-Za-z0-9_]")

#: customData key on the Skeleton prim: ``{"usdemo": {"originalJointNames": string[]}}``,
#: written when any clip joint name differs from the last element of its USD joint path.
CUSTOM_DATA_KEY = "usdemo"
ORIGINAL_NAMES_KEY = "originalJointNames"


def is_identifier(name: str) -> bool:
    """True if ``name`` is a valid USD identifier (a prim or joint path element)."""
    return bool(_IDENT.match(name))


def sanitize(name: str) -> str:
    """``name`` as a USD identifier: invalid characters become ``_``; a leading digit gets ``_``.

    ``"mixamorig:Hips"`` -> ``"mixamorig_Hips"``, ``"3Spine"`` -> ``"_3Spine"``, ``""`` -> ``"_"``.
    """
    out = _BAD.sub("_", str(name))
    if not out or out[0].isdigit():
        out = "_" + out
    return out


def sanitize_unique(names: Sequence[str]) -> list[str]:
    """Sanitise every name and keep them unique (``A:B`` and ``A_B`` -> ``A_B``, ``A_B_2``).

    Names that are already valid identifiers keep their spelling and win over sanitised ones,
    so a clean skeleton is never renamed; collisions get the smallest free ``_<n>`` suffix,
    in joint order. Deterministic.
    """
    names = [str(n) for n in names]
    taken = {n for n in names if is_identifier(n)}
    out: list[str] = []
    used: set[str] = set()
    for n in names:
        s = n if is_identifier(n) else sanitize(n)
        if s in used or (s != n and s in taken):
            k = 2
            while f"{s}_{k}" in used or f"{s}_{k}" in taken:
                k += 1
            s = f"{s}_{k}"
        used.add(s)
        out.append(s)
    return out


def build_paths(elements: Sequence[str], parents: Sequence[int]) -> list[str]:
    """Joint paths from per-joint path elements and parent indices (ancestral order)."""
    out: list[str] = []
    for j, p in enumerate(parents):
        p = int(p)
        out.append(elements[j] if p < 0 else out[p] + "/" + elements[j])
    return out


def valid_paths(paths: Sequence[str], parents: Sequence[int]) -> bool:
    """True if ``paths`` are identifier paths whose prefixes agree with ``parents``."""
    if len(paths) != len(parents) or len(set(paths)) != len(paths):
        return False
    for j, (path, p) in enumerate(zip(paths, parents)):
        elems = path.split("/")
        if not all(is_identifier(e) for e in elems):
            return False
        parent_path = "/".join(elems[:-1])
        if (int(p) < 0) != (parent_path == ""):
            return False
        if int(p) >= 0 and paths[int(p)] != parent_path:
            return False
    return True


def joint_paths_for(names: Sequence[str], parents: Sequence[int],
                    existing: Sequence[str] | None = None) -> list[str]:
    """The USD joint paths to write for joints ``names`` with ``parents``.

    ``existing`` paths (e.g. ``Skeleton.joint_paths`` of a clip read from USD) are kept
    unchanged when they are valid for ``parents``; otherwise paths are built from the
    sanitised, unique names.
    """
    if existing is not None and valid_paths(existing, parents):
        return list(existing)
    return build_paths(sanitize_unique(names), parents)


def path_name(path: str) -> str:
    """The last element of a joint path: ``"Hips/Spine"`` -> ``"Spine"``."""
    return path.rsplit("/", 1)[-1]


def short_names(paths: Sequence[str]) -> list[str]:
    """Unique short names for joint paths: the last element, or the whole path with ``/``
    replaced by ``_`` where last elements repeat (``"L/Hand"`` and ``"R/Hand"`` -> ``"L_Hand"``,
    ``"R_Hand"``); a remaining clash gets a ``_<n>`` suffix. Deterministic."""
    last = [path_name(p) for p in paths]
    counts: dict[str, int] = {}
    for n in last:
        counts[n] = counts.get(n, 0) + 1
    out: list[str] = []
    used: set[str] = set()
    for p, n in zip(paths, last):
        s = n if counts[n] == 1 else p.replace("/", "_")
        if s in used:
            k = 2
            while f"{s}_{k}" in used:
                k += 1
            s = f"{s}_{k}"
        used.add(s)
        out.append(s)
    return out


def parents_from_paths(paths: Sequence[str]) -> list[int]:
    """Parent indices from joint paths (-1 where the parent path is not among ``paths``)."""
    index = {p: i for i, p in enumerate(paths)}
    return [index.get(p.rsplit("/", 1)[0], -1) if "/" in p else -1 for p in paths]


def needs_original_names(names: Sequence[str], paths: Sequence[str]) -> bool:
    """True if the clip's ``names`` cannot be recovered from ``paths`` alone."""
    return list(names) != short_names(paths)
