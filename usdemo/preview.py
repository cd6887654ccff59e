"""Stick-figure pictures of clips: a filmstrip PNG (as the paper's figure 2) and an animated GIF.

Each clip is drawn in profile: the view looks along the clip's mean side axis, so the horizontal
axis of the picture is the clip's mean facing direction (forward to the right) and the vertical
axis is its up axis. A skeleton that is not a biped (no pelvis with two legs) is viewed along
its root's travel instead and centred on its first joint. Every panel of every clip uses the same scale (metres, from
``meters_per_unit``), with the ground line at height 0. In each panel the figure is centred on
its pelvis's horizontal position, so a travelling clip stays in frame; the panel's caption gives
the time. Left limbs are blue, right limbs red, the trunk black (sides by joint name; see
:mod:`usdemo.motion.landmarks`).

matplotlib is an optional extra (``pip install 'usdemo[preview]'``); it is imported only when a
picture is drawn, with the Agg backend (no display needed).
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import atomic_output
from .clip import Clip
from .errors import UsdemoError
from .motion import directions, heading, landmarks

INSTALL_HINT = "pip install 'usdemo[preview]'"
LEFT, RIGHT, CENTRE = "#1f5fbf", "#c8322d", "#222222"


class MissingMatplotlib(UsdemoError):
    """matplotlib is not installed."""


def _pyplot():
    try:
        import matplotlib
    except ImportError:
        raise MissingMatplotlib(f"drawing needs matplotlib, which is not installed; install it with: "
                                f"{INSTALL_HINT}") from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    return plt


@dataclass(frozen=True)
class Projected:
    """A clip projected to its side view.

    xy: (F, K, 2) metres of the body joints (the pelvis's ancestors, such as a static BVH root,
      left out), x forward (pelvis-centred per frame when ``centred``), y up.
    joints: (K,) indices into the clip's joints of the rows of ``xy``.
    root_x: (F,) forward position of the pelvis, metres.
    segments: (S, 2) joint index pairs (parent, child) of the bones drawn.
    colours: (S,) one colour per segment.
    """

    xy: np.ndarray
    joints: np.ndarray
    root_x: np.ndarray
    segments: np.ndarray
    colours: tuple[str, ...]
    fps: float
    label: str


def project(clip: Clip, label: str = "", centred: bool = True) -> Projected:
    """Side view of ``clip``: forward (mean facing) and up coordinates of every joint, metres."""
    pos, _ = landmarks.world_m(clip)
    up = directions.up_vector(clip)
    try:
        b = landmarks.body(clip)
        pelvis = b.pelvis
        fwd = heading.facing(clip, pos).mean(axis=0)
    except UsdemoError:  # not a biped (a prop, a 2-joint test rig): centre on a root, view along travel
        pelvis = 0
        fwd = pos[-1, 0] - pos[0, 0]
        fwd = fwd - (fwd @ up) * up
    n = np.linalg.norm(fwd)
    fwd = fwd / n if n > 1e-9 else heading.heading_forward(clip)
    x = pos @ fwd
    y = pos @ up
    root_x = x[:, pelvis].copy()
    if centred:
        x = x - root_x[:, None]
    par = clip.skeleton.parents
    # the pelvis's ancestors (a static BVH root at the origin) are not body parts
    keep = [j for j in range(clip.n_joints) if not _above(clip, j, pelvis)]
    row = {j: k for k, j in enumerate(keep)}
    segs = [(row[int(par[j])], row[j]) for j in keep if par[j] >= 0 and int(par[j]) in row
            and np.linalg.norm(clip.translations[:, j], axis=-1).max() * clip.meters_per_unit > 1e-4]
    colours = tuple(_colour(clip.joints[keep[c]]) for _, c in segs)
    return Projected(xy=np.stack([x, y], axis=-1)[:, keep], joints=np.array(keep, dtype=np.int64),
                     root_x=root_x, segments=np.array(segs, dtype=np.int64).reshape(-1, 2),
                     colours=colours, fps=clip.fps, label=label)


def _above(clip: Clip, j: int, pelvis: int) -> bool:
    """Whether joint j is the pelvis's parent or further up."""
    a = int(clip.skeleton.parents[pelvis])
    while a >= 0:
        if a == j:
            return True
        a = int(clip.skeleton.parents[a])
    return False


def _colour(name: str) -> str:
    side = landmarks.side_of(name)
    return LEFT if side == "L" else RIGHT if side == "R" else CENTRE


def frame_indices(n_frames: int, count: int) -> np.ndarray:
    """``count`` evenly spaced frame indices from the first to the last (fewer if the clip is shorter)."""
    count = max(1, min(int(count), n_frames))
    return np.unique(np.round(np.linspace(0, n_frames - 1, count)).astype(np.int64))


def _limits(projs: Sequence[Projected]) -> tuple[float, float, float]:
    """Half-width, bottom and top (metres) shared by every panel."""
    xs = np.concatenate([p.xy[..., 0].ravel() for p in projs])
    ys = np.concatenate([p.xy[..., 1].ravel() for p in projs])
    top = max(float(ys.max()), 0.1)
    bottom = min(float(ys.min()), 0.0)
    half = max(float(np.abs(xs).max()), 0.25 * (top - bottom))
    pad = 0.06 * (top - bottom)
    return half + pad, bottom - pad, top + pad


def _draw_figure(ax, proj: Projected, f: int, half: float, bottom: float, top: float) -> list:
    from matplotlib.collections import LineCollection
    pts = proj.xy[f]
    lines = LineCollection(pts[proj.segments], colors=proj.colours, linewidths=2.0,
                           capstyle="round")
    ax.add_collection(lines)
    dots = ax.scatter(pts[:, 0], pts[:, 1], s=5, c=CENTRE, zorder=3)
    ax.axhline(0.0, color="#8a7a5a", linewidth=1.2)
    ax.set_xlim(-half, half)
    ax.set_ylim(bottom, top)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for s in ax.spines.values():
        s.set_visible(False)
    return [lines, dots]


def filmstrip(clips: Sequence[Clip], labels: Sequence[str], out: str | os.PathLike, *, frames: int = 6,
              force: bool = False, inputs: Sequence[str | os.PathLike] = (), dpi: int = 100) -> Path:
    """Write a PNG: one row per clip, ``frames`` evenly spaced poses per row, same scale everywhere."""
    plt = _pyplot()
    projs = [project(c, lab) for c, lab in zip(clips, labels)]
    half, bottom, top = _limits(projs)
    cols = max(len(frame_indices(c.n_frames, frames)) for c in clips)
    # explicit layout in inches (tight_layout shrinks the panels to fit long row labels)
    panel_h, band, gap, margin, head = 2.2, 0.45, 0.1, 0.15, 0.45
    panel_w = panel_h * (2 * half) / (top - bottom)
    width = 2 * margin + cols * panel_w + (cols - 1) * gap
    width_fig = max(width, 4.0)
    height = head + len(projs) * (band + panel_h) + 0.1
    fig = plt.figure(figsize=(width_fig, height))
    for r, (proj, clip) in enumerate(zip(projs, clips)):
        idx = frame_indices(clip.n_frames, frames)
        row_top = height - head - r * (band + panel_h)
        fig.text(margin / width_fig, (row_top - 0.02) / height, _short(proj.label, 100), fontsize=9,
                 fontweight="bold", ha="left", va="top")
        for c, f in enumerate(idx):
            ax = fig.add_axes(((margin + c * (panel_w + gap)) / width_fig, (row_top - band - panel_h) / height,
                               panel_w / width_fig, panel_h / height))
            _draw_figure(ax, proj, int(f), half, bottom, top)
            ax.set_title(f"{f / clip.fps:.2f} s", fontsize=8, pad=3)
    fig.suptitle(f"side view, same scale (height {top - bottom:.2f} m shown); left limbs blue, right red",
                 fontsize=9, y=1 - 0.12 / height, va="top")
    path = Path(out)
    try:
        with atomic_output(path, inputs=inputs, force=force) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return path


def animation(clips: Sequence[Clip], labels: Sequence[str], out: str | os.PathLike, *, max_frames: int = 120,
              fps: float | None = None, force: bool = False, inputs: Sequence[str | os.PathLike] = (),
              dpi: int = 72) -> Path:
    """Write an animated GIF (PillowWriter): the clips side by side, played together in real time.

    Clips are sampled at a common rate (``fps``, default the lowest clip rate, at most 30) for
    at most ``max_frames`` frames; a clip that ends early holds its last pose.
    """
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    projs = [project(c, lab) for c, lab in zip(clips, labels)]
    half, bottom, top = _limits(projs)
    rate = float(fps or min(30.0, min(c.fps for c in clips)))
    length = max(c.duration for c in clips)
    n = int(min(max_frames, np.floor(length * rate) + 1))
    rate = rate if n < max_frames else (n - 1) / max(length, 1e-9)
    times = np.arange(n) / rate
    panel_h = 3.0
    panel_w = panel_h * (2 * half) / (top - bottom)
    fig, axes = plt.subplots(1, len(projs), squeeze=False, figsize=(max(len(projs) * panel_w, 3.0), panel_h + 0.4))
    axes = axes[0]
    artists = []
    for ax, proj in zip(axes, projs):
        ax.set_title(_short(proj.label), fontsize=8)
        artists.append(_draw_figure(ax, proj, 0, half, bottom, top))
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    clock = fig.text(0.01, 0.01, "", fontsize=8, ha="left", va="bottom")

    def draw(k: int) -> list:
        # move the existing artists (no redraw of axes): far faster than drawing each frame anew
        for (lines, dots), proj, clip in zip(artists, projs, clips):
            f = int(min(round(times[k] * clip.fps), clip.n_frames - 1))
            pts = proj.xy[f]
            lines.set_segments(pts[proj.segments])
            dots.set_offsets(pts)
        clock.set_text(f"t = {times[k]:.2f} s")
        return [clock] + [a for pair in artists for a in pair]

    anim = FuncAnimation(fig, draw, frames=n, blit=False)
    path = Path(out)
    try:
        with atomic_output(path, inputs=inputs, force=force) as tmp:
            anim.save(tmp, writer=PillowWriter(fps=rate), dpi=dpi)
    finally:
        plt.close(fig)
    return path


def _short(label: str, width: int = 40) -> str:
    return label if len(label) <= width else label[:width - 1] + "…"
