"""Speed of the variance-bbox method against reading the clips, and its component on real data.

    python benchmarks/bench_method.py [--frames 20000] [--joints 60] [--repeat 3]
    python benchmarks/bench_method.py --threads 1,2 [--repeat 5]
    USDEMO_DATA=/work/shared/data python benchmarks/bench_method.py --bandai

Speed: three synthetic clips (F frames x J joints, a random tree, two-axis swings plus a
twist, the root travelling) are written as BVH files to a temporary folder, read back with
the registered BVH reader, and the estimator's estimate (neutral + emotional) and apply
(onto the target) are timed. Target: estimate + apply in less time than the three reads.
Times are the best of ``--repeat`` runs, wall clock, seconds.

--threads 1,2: the same clips, estimate and apply with each USDEMO_THREADS value in turn, in one
process (the values interleaved in every round, so that the machine's load hits them alike):
best and median wall and CPU seconds per value. The method's joint groups use threads only when
USDEMO_THREADS is set (usdemo.parallel); this is the measurement behind that choice.

--bandai: per-joint alpha, beta, gamma (and the fallbacks) of walk normal -> walk exhausted,
dataset-2 take 001, and how far the rebuilt run is from T: the paper read literally, with one
choice changed, and the defaults.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

import usdemo
from usdemo import rotations as rot
from usdemo.estimators.variance_bbox import plugin as vb

P = vb.SPEC.resolve  # every parameter, typed, as the host hands them over


def synthetic_bvh(path: Path, frames: int, joints: int, amp: float, seed: int, fps: float = 30.0) -> None:
    """A BVH file: random tree, Y up, every joint ZXY, the root with 6 channels."""
    rng = np.random.default_rng(seed)
    parents = [-1] + [int(rng.integers(max(0, j - 4), j)) for j in range(1, joints)]
    offsets = rng.normal(size=(joints, 3)) * 8.0
    t = np.arange(frames) / fps
    axes = rng.normal(size=(joints, 2, 3))
    phase = rng.uniform(0, 2 * np.pi, size=joints)
    rv = (amp * 0.4 * np.sin(2 * np.pi * t[:, None] + phase)[..., None] * axes[None, :, 0]
          + amp * 0.2 * np.cos(2 * np.pi * t[:, None] + phase)[..., None] * axes[None, :, 1])
    euler = Rotation.from_rotvec(rv.reshape(-1, 3)).as_euler("ZXY", degrees=True).reshape(frames, joints, 3)
    root = np.stack([t * 120.0, 90 + 2 * np.sin(4 * np.pi * t), np.zeros(frames)], axis=1)
    children: list[list[int]] = [[] for _ in range(joints)]
    for j, p in enumerate(parents[1:], start=1):
        children[p].append(j)
    lines = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        pad = "\t" * depth
        kind = "ROOT" if j == 0 else "JOINT"
        lines.append(f"{pad}{kind} j{j}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET {offsets[j, 0]:.6f} {offsets[j, 1]:.6f} {offsets[j, 2]:.6f}")
        chans = "6 Xposition Yposition Zposition" if j == 0 else "3"
        lines.append(f"{pad}\tCHANNELS {chans} Zrotation Xrotation Yrotation")
        for c in children[j]:
            emit(c, depth + 1)
        if not children[j]:
            lines.append(f"{pad}\tEnd Site")
            lines.append(pad + "\t{")
            lines.append(f"{pad}\t\tOFFSET 0.0 0.0 0.0")
            lines.append(pad + "\t}")
        lines.append(pad + "}")

    sys.setrecursionlimit(max(1000, 4 * joints))
    emit(0, 0)
    order = []

    def walk(j: int) -> None:
        order.append(j)
        for c in children[j]:
            walk(c)

    walk(0)
    rows = np.concatenate([root, euler[:, order].reshape(frames, -1)], axis=1)
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {1.0 / fps:.7f}"]
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
        np.savetxt(fh, rows, fmt="%.5f")


def best(fn, repeat: int) -> tuple[tuple[float, float], object]:
    """(best wall-clock seconds, best CPU seconds of this process) over ``repeat`` runs, and the result."""
    wall, cpu, out = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return (min(wall), min(cpu)), out




def speed(frames: int, joints: int, repeat: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for role, amp, seed, n in (("neutral", 1.0, 1, frames), ("emotional", 1.3, 1, int(frames * 1.1)),
                                   ("target", 0.8, 1, frames)):
            paths[role] = Path(tmp) / f"{role}.bvh"
            synthetic_bvh(paths[role], n, joints, amp, seed)
        clips, rows = {}, []
        for role, p in paths.items():
            t, clips[role] = best(lambda p=p: usdemo.read_clip(p), repeat)
            rows.append((f"read {role} ({clips[role].n_frames} x {clips[role].n_joints})", t))
        read_total = tuple(sum(t[i] for _, t in rows) for i in (0, 1))
        t_est, comp = best(lambda: vb.estimate(clips["neutral"], clips["emotional"], P({})), repeat)
        t_app, out = best(lambda: vb.apply(comp, clips["target"], 1.0, P({})), repeat)
        t_plain, _ = best(lambda: vb.apply(comp, clips["target"], 1.0, P(vb.LITERAL_PARAMS)), repeat)
    both = (t_est[0] + t_app[0], t_est[1] + t_app[1])
    rows += [("read total", read_total), ("estimate", t_est), (f"apply -> {out.n_frames} frames", t_app),
             ("estimate + apply", both), ("apply, the paper literally (no drift window)", t_plain)]
    print(f"\nspeed: {frames} frames x {joints} joints (+ End Sites), best of {repeat}, seconds "
          f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    print(f"{'step':44s} {'wall':>8s} {'cpu':>8s}")
    for name, t in rows:
        print(f"{name:44s} {t[0]:8.3f} {t[1]:8.3f}")
    for i, kind in enumerate(("wall", "cpu")):
        r = both[i] / read_total[i]
        print(f"estimate + apply / read total ({kind}) = {r:.2f} ({'meets' if r < 1 else 'MISSES'} the target < 1)")


def thread_comparison(frames: int, joints: int, repeat: int, values: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for role, amp, n in (("neutral", 1.0, frames), ("emotional", 1.3, int(frames * 1.1)), ("target", 0.8, frames)):
            paths[role] = Path(tmp) / f"{role}.bvh"
            synthetic_bvh(paths[role], n, joints, amp, 1)
        clips = {role: usdemo.read_clip(p) for role, p in paths.items()}
    comp = vb.estimate(clips["neutral"], clips["emotional"], P({}))
    times: dict[str, list[tuple[float, float, float, float]]] = {v: [] for v in values}
    saved = os.environ.get("USDEMO_THREADS")
    try:
        for _ in range(repeat):
            for v in values:
                os.environ["USDEMO_THREADS"] = v
                (we, ce), _ = best(lambda: vb.estimate(clips["neutral"], clips["emotional"], P({})), 1)
                (wa, ca), _ = best(lambda: vb.apply(comp, clips["target"], 1.0, P({})), 1)
                times[v].append((we, ce, wa, ca))
    finally:
        if saved is None:
            os.environ.pop("USDEMO_THREADS", None)
        else:
            os.environ["USDEMO_THREADS"] = saved
    print(f"\nthreads: {frames} frames x {joints} joints, {repeat} interleaved rounds, seconds "
          f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    print(f"{'USDEMO_THREADS':>14s} {'estimate best':>14s} {'median':>7s} {'cpu':>6s} "
          f"{'apply best':>11s} {'median':>7s} {'cpu':>6s}")
    for v, rows in times.items():
        a = np.array(rows)
        print(f"{v:>14s} {a[:, 0].min():14.3f} {np.median(a[:, 0]):7.3f} {a[:, 1].min():6.3f} "
              f"{a[:, 2].min():11.3f} {np.median(a[:, 2]):7.3f} {a[:, 3].min():6.3f}")


def bandai() -> None:
    root = Path(os.environ.get("USDEMO_DATA", "")) / "bandai" / "dataset-2"
    if not root.is_dir():
        print("--bandai needs USDEMO_DATA (the shared data folder)")
        return
    get = lambda c, s: usdemo.read_clip(root / f"dataset-2_{c}_{s}_001.bvh")  # noqa: E731
    b, e, t = get("walk", "normal"), get("walk", "exhausted"), get("run", "normal")
    comp = vb.estimate(b, e, P({}))
    print(f"\nwalk normal ({b.n_frames} fr) -> walk exhausted ({e.n_frames} fr), dataset-2 take 001; "
          f"frame_ratio {comp.frame_ratio:.4f}")
    print(f"{'joint':12s} {'alpha':>7s} {'beta':>7s} {'gamma':>7s} {'rmsB':>7s} {'rmsE':>7s} "
          f"{'dxB':>6s} {'dxE':>6s} {'dyB':>6s} {'dyE':>6s}   (rms rad/s, widths deg)")
    v = comp.values
    for j, name in enumerate(comp.joints):
        wb, we = np.degrees(v["widths_neutral"][j]), np.degrees(v["widths_emotional"][j])
        print(f"{name:12s} {v['alpha'][j]:7.3f} {v['beta'][j]:7.3f} {v['gamma'][j]:7.3f} "
              f"{v['rms_neutral'][j]:7.3f} {v['rms_emotional'][j]:7.3f} {wb[0]:6.1f} {we[0]:6.1f} "
              f"{wb[1]:6.1f} {we[1]:6.1f}")
    print(f"fallbacks: {len(comp.fallbacks)}")
    for fb in comp.fallbacks:
        print(f"  {fb['joint']:12s} {fb['quantity']:6s} {fb['reason']}")
    print("\nrun normal + component: mean / max angle (deg) between O (resampled to n_T) and T per setting")
    print(f"{'setting':34s} {'mean':>7s} {'max':>7s} {'n_O':>5s}")
    for label, params in (("the paper literally", vb.LITERAL_PARAMS),
                          ("literal, pose_offset=mean", {**vb.LITERAL_PARAMS, "pose_offset": "mean"}),
                          ("literal, drift_window=2 s", {**vb.LITERAL_PARAMS, "drift_window": 2.0}),
                          ("defaults", {})):
        out = vb.apply(comp, t, 1.0, P(params))
        back = out.resample(t.n_frames)
        ang = np.degrees(rot.angle_between(back.rotations, t.rotations))
        print(f"{label:34s} {ang.mean():7.2f} {ang.max():7.2f} {out.n_frames:5d}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--joints", type=int, default=60)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bandai", action="store_true", help="the real-data table instead of the speed one")
    ap.add_argument("--threads", metavar="N,M", help="compare USDEMO_THREADS values, interleaved in one process")
    args = ap.parse_args()
    if args.bandai:
        bandai()
    elif args.threads:
        thread_comparison(args.frames, args.joints, args.repeat, [v.strip() for v in args.threads.split(",")])
    else:
        speed(args.frames, args.joints, args.repeat)


if __name__ == "__main__":
    main()
