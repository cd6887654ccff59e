"""An independent, deliberately naive BVH evaluator: the test oracle for BVH readers and writers.

Shares no code with usdemo and uses no scipy: the file is split into whitespace tokens, the
hierarchy is walked recursively, and every joint's local 4x4 matrix is built per frame as

    T(position) @ R_a(angle_1) @ R_b(angle_2) @ R_c(angle_3)

from elementary rotation matrices, in the order the rotation channels appear (a position
channel replaces that axis of the OFFSET; rotations act on column vectors, angles in degrees).
World = parent world @ local; a joint's world position is the translation column.
End Sites are leaf joints named ``<Parent>_End`` (``_End_2``, ... if that name is taken), with
their OFFSET, unless ``drop_end_sites``.

Usage::

    names, positions = reference_world_positions(path)          # positions (F, J, 3)
    names, positions = reference_world_positions(path, frames=[0, 10, 20])
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    m = _eye(len(a))
    m[:, 1, 1], m[:, 1, 2], m[:, 2, 1], m[:, 2, 2] = c, -s, s, c
    return m


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    m = _eye(len(a))
    m[:, 0, 0], m[:, 0, 2], m[:, 2, 0], m[:, 2, 2] = c, s, -s, c
    return m


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    m = _eye(len(a))
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1] = c, -s, s, c
    return m


def _eye(n):
    return np.tile(np.eye(4), (n, 1, 1))


_ROT = {"X": _rx, "Y": _ry, "Z": _rz}


def _parse(path):
    with open(path, encoding="utf-8-sig", newline=None) as f:
        tokens = f.read().split()
    joints = []  # dicts: name, parent, offset, channels, end
    pos = [0]

    def take():
        t = tokens[pos[0]]
        pos[0] += 1
        return t

    def joint(parent):
        name = take()
        assert take() == "{"
        me = len(joints)
        joints.append({"name": name, "parent": parent, "offset": [0.0, 0.0, 0.0], "channels": [],
                       "end": False})
        while True:
            t = take()
            if t == "OFFSET":
                joints[me]["offset"] = [float(take()), float(take()), float(take())]
            elif t == "CHANNELS":
                joints[me]["channels"] = [take() for _ in range(int(take()))]
            elif t == "JOINT":
                joint(me)
            elif t == "End":
                take()  # Site
                assert take() == "{"
                assert take() == "OFFSET"
                off = [float(take()), float(take()), float(take())]
                assert take() == "}"
                joints.append({"name": None, "parent": me, "offset": off, "channels": [], "end": True})
            elif t == "}":
                return

    assert take() == "HIERARCHY"
    while tokens[pos[0]] == "ROOT":
        take()
        joint(-1)
    assert take() == "MOTION"
    assert take() == "Frames:"
    take()
    assert take() == "Frame" and take() == "Time:"
    take()
    n_channels = sum(len(j["channels"]) for j in joints)
    values = np.array([float(t) for t in tokens[pos[0]:]])
    motion = values.reshape(-1, n_channels)
    used = {j["name"] for j in joints if not j["end"]}
    for j in joints:
        if j["end"]:
            base = joints[j["parent"]]["name"] + "_End"
            name, k = base, 2
            while name in used:
                name, k = f"{base}_{k}", k + 1
            used.add(name)
            j["name"] = name
    return joints, motion


def reference_world_positions(path: str | Path, drop_end_sites: bool = False,
                              frames=None) -> tuple[list[str], np.ndarray]:
    """(joint names, world positions (F, J, 3)) of a BVH file, in file units.

    frames: optional frame indices to evaluate (default: all).
    """
    joints, motion = _parse(path)
    if frames is not None:
        motion = motion[np.asarray(frames)]
    n = len(motion)
    world = []
    col = 0
    for j in joints:
        local_t = np.tile(np.array(j["offset"], dtype=float), (n, 1))
        rotation = _eye(n)
        for ch in j["channels"]:
            values = motion[:, col]
            col += 1
            axis, kind = ch[0].upper(), ch[1:].lower()
            if kind == "position":
                local_t[:, "XYZ".index(axis)] = values
            elif kind == "rotation":
                rotation = rotation @ _ROT[axis](values * (math.pi / 180.0))
            else:
                raise ValueError(f"unknown channel {ch}")
        translate = _eye(n)
        translate[:, :3, 3] = local_t
        local = translate @ rotation
        world.append(local if j["parent"] < 0 else world[j["parent"]] @ local)
    keep = [i for i, j in enumerate(joints) if not (drop_end_sites and j["end"])]
    names = [joints[i]["name"] for i in keep]
    positions = np.stack([world[i][:, :3, 3] for i in keep], axis=1)
    return names, positions
