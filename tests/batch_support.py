"""Helpers for the batch tests: synthetic input trees written with the real writers, jobs.

Not a test module (no ``test_`` prefix); the batch tests import it.
"""
from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np

from usdemo import samples
from usdemo.api import write_clip
from usdemo.clip import Clip
from usdemo.rotations import as_rotation


def write_bvh(clip: Clip, path: Path) -> Path:
    """A minimal BVH of ``clip`` (identity rest rotations, as the samples have): root 6 channels,
    others 3 (Zrotation Xrotation Yrotation), no End Sites, centimetres."""
    sk = clip.skeleton
    assert np.allclose(sk.rest_rotations, [0, 0, 0, 1])
    children = sk.children()
    lines: list[str] = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        pad = "  " * depth
        kind = "ROOT" if sk.parents[j] < 0 else "JOINT"
        lines.append(f"{pad}{kind} {sk.joints[j]}")
        lines.append(pad + "{")
        off = sk.rest_translations[j]
        lines.append(f"{pad}  OFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}")
        if sk.parents[j] < 0:
            lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        else:
            lines.append(f"{pad}  CHANNELS 3 Zrotation Xrotation Yrotation")
        for c in children[j]:
            emit(c, depth + 1)
        lines.append(pad + "}")

    emit(0, 0)
    f, n = clip.n_frames, clip.n_joints
    euler = as_rotation(clip.rotations).as_euler("ZXY", degrees=True).reshape(f, n, 3)
    cols = [clip.translations[:, 0, :], euler.reshape(f, -1)]
    rows = np.concatenate(cols, axis=1)
    lines += ["MOTION", f"Frames: {f}", f"Frame Time: {1.0 / clip.fps:.7f}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def synthetic_tree(root: Path, *, run_cycles: float = 2.0) -> Path:
    """Inputs under ``root/data``: three walks (neutral, tired, proud) and three targets
    (two .usda runs, one .bvh run). Returns the data directory."""
    data = root / "data"
    data.mkdir(parents=True, exist_ok=True)
    write_clip(samples.neutral_walk(), data / "walk_neutral.usda")
    write_clip(samples.tired_walk(), data / "walk_tired.usda")
    write_clip(samples.neutral_walk(lean=-4.0, amplitude=1.2, arm_swing=24.0), data / "walk_proud.usda")
    write_clip(samples.neutral_run(n_cycles=run_cycles), data / "run_a.usda")
    write_clip(samples.neutral_run(cadence=1.25, n_cycles=run_cycles), data / "run_b.usda")
    write_bvh(samples.neutral_run(cadence=1.5, n_cycles=run_cycles), data / "run_c.bvh")
    return data


JOB = """\
[defaults]
estimator = "variance-bbox"

[output]
dir = "out"
component = "components/{component}.emotion.usda"
application = "{component}/{target}_x{intensity}.usda"

[components.tired]
neutral = "data/walk_neutral.usda"
emotional = "data/walk_tired.usda"

[components.proud]
neutral = "data/walk_neutral.usda"
emotional = "data/walk_proud.usda"

[[apply]]
components = "*"
targets = ["data/run_*.usda", "data/run_*.bvh"]
intensities = INTENSITIES
"""


def write_job(root: Path, text: str | None = None, intensities: str = "[0.5, 1.0]",
              name: str = "job.toml") -> Path:
    p = root / name
    p.write_text(textwrap.dedent(text) if text is not None else JOB.replace("INTENSITIES", intensities))
    return p


def tree_bytes(out: Path) -> dict[str, bytes]:
    """Every file under ``out`` (relative posix path -> bytes)."""
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def temporaries(out: Path) -> list[str]:
    """Leftover atomic-write temporaries (hidden files other than manifests)."""
    return [p.name for p in out.rglob(".*") if p.is_file() and p.name != ".usdemo-manifest.json"]


def no_absolute(text: bytes, *roots: Path) -> bool:
    return not any(os.fspath(r).encode() in text for r in roots)


# -- a tiny estimator registered in-process (PluginHost(extra_plugins=...)) -------------------
# Workers of the process pool re-register it by importing this module (see
# usdemo.batch.executors.plugin_modules), so it must live at module level.
from usdemo.component import EmotionComponent  # noqa: E402
from usdemo.hookspecs import hookimpl  # noqa: E402
from usdemo.records import EstimatorSpec, Param  # noqa: E402


def _tiny_estimate(neutral, emotional, params):
    ratio = emotional.n_frames / neutral.n_frames
    gain = np.full(neutral.n_joints, float(params.get("gain", 0.5)))
    return EmotionComponent(estimator="tiny", estimator_version="1", joints=neutral.joints,
                            values={"gain": gain}, frame_ratio=ratio)


def _tiny_apply(component, target, intensity, params):
    """Raise the root by ``gain * intensity`` cm: trivially checkable. With ``crash_on`` (a frame
    count), a pool worker applying to a target of that many frames dies on the spot."""
    import multiprocessing
    if params.get("crash_on") == target.n_frames and multiprocessing.parent_process() is not None:
        os._exit(3)
    t = np.array(target.translations)
    t[:, 0, 1] += component.values["gain"][0] * intensity
    return target.replace(translations=t)


@hookimpl
def usdemo_estimators():
    return [EstimatorSpec("tiny", "test estimator: raises the root", _tiny_estimate, _tiny_apply,
                          params={"gain": Param(0.5, "cm"), "crash_on": Param(-1, "frame count")})]
