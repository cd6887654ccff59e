"""Speed of the UsdSkel reader against a plain loop over UsdSkel's AnimQuery, in one run.

    python benchmarks/bench_usd_read.py [--data DIR] [--frames 20000] [--joints 30] [--repeat 3]

Cases: the 3,023-frame Elephant (usdskel/usd-wg/SoC-ElephantWithMonochord.usdc, 27 joints;
needs the shared data, ``--data`` or USDEMO_DATA) and a generated dense layer of ``--frames``
frames, written with usdemo's UsdSkel writer as .usdc and as .usda.

Columns (best of ``--repeat`` interleaved rounds, milliseconds; the machine's load makes medians
meaningless, the best time is the cost of the code):
  read        ``usdemo.usd.reader.read_usdskel``: open, find the skeleton, sample, build the Clip
  open+loop   ``Usd.Stage.Open`` + SkeletonQuery + a loop of
              ``AnimQuery.ComputeJointLocalTransformComponents`` at every authored time code
  sample      the reader's sampling step alone (``sample_animation`` on an open stage)
  Sdf bulk    the bulk fetch inside ``sample``: one ``GetInfo("timeSamples")`` per attribute + numpy
  Get/time    the reader's fallback for sparse keys, forced on these dense attributes:
              ``Usd.AttributeQuery.Get`` per time and attribute, stacked with numpy
  loop        the AnimQuery loop alone (returns Vt arrays, no numpy)
  loop+np     the loop with each Vt array converted to numpy (what a Clip needs)
The x columns are ratios (loop time / usdemo time).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pxr import Usd, UsdSkel

from usdemo import rotations as rot
from usdemo.api import write_clip
from usdemo.clip import Clip, Skeleton
from usdemo.usd.reader import authored_times, read_usdskel, sample_animation

ELEPHANT = "usdskel/usd-wg/SoC-ElephantWithMonochord.usdc"
ELEPHANT_SKEL = "/SoC_ElephantWithMonochord/Object/Elefant/_skel"


def best_interleaved(fns: list, repeat: int) -> list[float]:
    """Best time in ms of each function over ``repeat`` rounds; the functions take turns in
    every round so that load from other processes hits them alike."""
    out = [float("inf")] * len(fns)
    for _ in range(repeat):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            out[i] = min(out[i], time.perf_counter() - t0)
    return [t * 1e3 for t in out]


def skeleton_query(stage: Usd.Stage, skel_path: str) -> UsdSkel.SkeletonQuery:
    prim = stage.GetPrimAtPath(skel_path)
    cache = UsdSkel.Cache()
    root = UsdSkel.Root.Find(prim)
    if root:
        cache.Populate(root, Usd.PrimDefaultPredicate)
    return cache.GetSkelQuery(UsdSkel.Skeleton(prim))


def anim_loop(anim_query, times) -> list:
    return [anim_query.ComputeJointLocalTransformComponents(t) for t in times]


def anim_loop_numpy(anim_query, times) -> list:
    out = []
    for t in times:
        tr, r, s = anim_query.ComputeJointLocalTransformComponents(t)
        out.append((np.asarray(tr), np.asarray(r), np.asarray(s)))
    return out


def get_per_time(anim: UsdSkel.Animation, times) -> list:
    """The reader's fallback path: ``Usd.AttributeQuery.Get`` per time, per joint attribute."""
    out = []
    for attr in (anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr()):
        if attr.GetNumTimeSamples():
            query = Usd.AttributeQuery(attr)
            out.append(np.array([query.Get(t) for t in times]))
    return out


def sdf_bulk(anim: UsdSkel.Animation, times: np.ndarray) -> list:
    """The reader's bulk path alone: one Sdf time-sample map per attribute, stacked."""
    from usdemo.usd.samples import _bulk_from_layer
    n = len(anim.GetJointsAttr().Get())
    return [_bulk_from_layer(a, times, n, 4 if a.GetName() == "rotations" else 3)
            for a in (anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr())
            if a.GetNumTimeSamples()]


def open_and_loop(path: str, skel_path: str) -> None:
    stage = Usd.Stage.Open(path)
    aq = skeleton_query(stage, skel_path).GetAnimQuery()
    anim_loop(aq, aq.GetJointTransformTimeSamples())


def measure(name: str, path: str, skel_path: str | None, repeat: int) -> list[str]:
    opts = {"warn": lambda m: None}
    if skel_path:
        opts["skeleton"] = skel_path
    clip = read_usdskel(path, opts)
    skel_path = clip.metadata["usd_skeleton"]
    stage = Usd.Stage.Open(path)
    aq = skeleton_query(stage, skel_path).GetAnimQuery()
    anim = UsdSkel.Animation(aq.GetPrim())
    times = sorted({float(t) for ts in authored_times(anim) for t in ts})
    grid = np.asarray(times)
    t_read, t_open_loop, t_sample, t_bulk, t_get, t_loop, t_loop_np = best_interleaved([
        lambda: read_usdskel(path, opts),
        lambda: open_and_loop(path, skel_path),
        lambda: sample_animation(anim, grid),
        lambda: sdf_bulk(anim, grid),
        lambda: get_per_time(anim, times),
        lambda: anim_loop(aq, times),
        lambda: anim_loop_numpy(aq, times)], repeat)
    how = "/".join(sorted(set(clip.metadata["usd_timing"]["read"].values())))
    return [name, f"{clip.n_frames}x{clip.n_joints}", how, f"{t_read:.1f}", f"{t_open_loop:.1f}",
            f"{t_open_loop / t_read:.2f}", f"{t_sample:.1f}", f"{t_bulk:.1f}", f"{t_get:.1f}", f"{t_loop:.1f}",
            f"{t_loop_np:.1f}",
            f"{t_loop / t_sample:.2f}", f"{t_loop_np / t_sample:.2f}"]


def synthetic_clip(frames: int, joints: int) -> Clip:
    """A dense chain of ``joints`` joints whose every rotation and the root translation move."""
    rng = np.random.default_rng(7)
    parents = np.arange(joints) - 1
    rest_t = np.tile([0.0, 10.0, 0.0], (joints, 1))
    sk = Skeleton(joints=tuple(f"J{j}" for j in range(joints)), parents=parents,
                  rest_translations=rest_t, rest_rotations=np.tile(rot.IDENTITY, (joints, 1)))
    phase = rng.uniform(0, 2 * np.pi, (1, joints, 3))
    f = np.arange(frames)[:, None, None] / 30.0
    q = rot.from_euler("XYZ", 20.0 * np.sin(2 * np.pi * 0.5 * f + phase))
    t = np.broadcast_to(rest_t, (frames, joints, 3)).copy()
    t[:, 0] += np.cumsum(np.full((frames, 3), 0.1), axis=0)
    return Clip(skeleton=sk, translations=t, rotations=q, fps=30.0)


def table(rows: list[list[str]]) -> str:
    headers = ["case", "frames x joints", "read as", "read ms", "open+loop ms", "x",
               "sample ms", "Sdf bulk ms", "Get/time ms", "loop ms", "loop+np ms", "x loop", "x loop+np"]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(headers, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=os.environ.get("USDEMO_DATA"), help="the shared data folder")
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--joints", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    rows = []
    if args.data and (Path(args.data) / ELEPHANT).exists():
        rows.append(measure("Elephant .usdc", str(Path(args.data) / ELEPHANT), ELEPHANT_SKEL, args.repeat))
    else:
        print("(no shared data: skipping the Elephant; pass --data or set USDEMO_DATA)", file=sys.stderr)
    with tempfile.TemporaryDirectory() as tmp:
        clip = synthetic_clip(args.frames, args.joints)
        for ext in (".usdc", ".usda"):
            path = write_clip(clip, Path(tmp) / f"dense{ext}")
            rows.append(measure(f"generated {ext}", str(path), None, args.repeat))
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
