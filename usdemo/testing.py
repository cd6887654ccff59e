"""Helpers for testing usdemo plugins (and usdemo itself).

- :func:`swinging_chain`: a synthetic clip with known answers (period, amplitude, posture,
  travel) to test readers, writers and estimators against;
- :func:`humanoid_clips`: the procedural neutral walk, tired walk and neutral run of
  :mod:`usdemo.samples` (a 20-odd joint humanoid with known cadences, swings and lean);
- :func:`assert_clips_close`: compare two clips rotation by rotation (geodesic angle), with
  translations, fps and joint names;
- :func:`registered_plugin`: a context manager that makes a plugin object (a module, a class
  instance, any object with ``@usdemo.hookimpl`` functions) visible to the whole of usdemo,
  CLI included, for the duration of a test, without installing it;
- :func:`entry_point_distribution`: a context manager that makes a plugin *project folder*
  (one with a pyproject.toml declaring ``[project.entry-points.usdemo]``) visible to
  ``importlib.metadata`` exactly as ``pip install`` would, so that the host loads it through
  its entry point like a third party's;
- :func:`assert_valid_layer`: a UsdSkel layer opens and passes USD's validators;
- :func:`check_estimator`: an estimator record keeps the contract: its parameters parse back
  from their command-line text, it labels its components, and apply returns the target's joints.

Example, a pytest test of a writer plugin::

    import usdemo
    from usdemo import testing
    from usdemo.cli import main
    import my_plugin

    def test_writes(tmp_path):
        usdemo.write_clip(testing.swinging_chain(), tmp_path / "in.usda")
        with testing.registered_plugin(my_plugin, name="my-plugin"):
            assert main(["convert", str(tmp_path / "in.usda"), "-o", str(tmp_path / "out.npz")]) == 0
"""
from __future__ import annotations

import contextlib
import importlib
import importlib.metadata
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import rotations as rot
from .clip import Clip, ClipSource, Skeleton
from .plugins import PluginHost, reset_host

__all__ = ["swinging_chain", "humanoid_clips", "assert_clips_close", "registered_plugin", "entry_point_distribution",
           "assert_valid_layer", "rotation_angles", "check_estimator"]

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _per_joint(value: float | Sequence[float], n: int, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0:
        return np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must be a number or {n} numbers, got shape {a.shape}")
    return a


def swinging_chain(*, n_joints: int = 3, n_frames: int = 121, fps: float = 30.0,
                   period: float = 1.0, amplitude: float | Sequence[float] = 30.0,
                   posture: float | Sequence[float] = 0.0, phase: float | Sequence[float] = 0.0,
                   harmonic2: float | Sequence[float] = 0.0, axis: str = "X",
                   bone_length: float = 10.0, speed: float = 0.0, bob: float = 0.0,
                   meters_per_unit: float = 0.01, names: Sequence[str] | None = None,
                   path: str | None = None) -> Clip:
    """A chain of ``n_joints`` joints, each swinging about one local axis: known answers.

    Joint j (0 is the root) rotates about ``axis`` ("X", "Y" or "Z") by the angle, in degrees,

        posture[j] + amplitude[j] * sin(2 pi t / period + phase[j])
                   + harmonic2[j] * sin(4 pi t / period + 2 phase[j])

    at time t = frame / fps seconds; ``amplitude``, ``posture``, ``phase`` (radians) and
    ``harmonic2`` are a number (every joint) or one number per joint. Each child sits
    ``bone_length`` clip units along +Y of its parent. The root travels along +Z at ``speed``
    units per second and bobs along Y by ``bob`` units twice a cycle (as hips do in a walk):
    its translation is (0, bob * sin(4 pi t / period), speed * t). ``period`` is in seconds.

    Joint names are ``names`` or ``Root``, ``J1``, ``J2``...; the skeleton's rest pose is the
    unrotated chain. Rotations are unit quaternions (x, y, z, w), continuous over frames.
    """
    if n_joints < 1 or n_frames < 1:
        raise ValueError("swinging_chain needs at least one joint and one frame")
    if axis.upper() not in _AXES:
        raise ValueError(f"axis must be X, Y or Z, got {axis!r}")
    names = tuple(names) if names is not None else ("Root",) + tuple(f"J{j}" for j in range(1, n_joints))
    if len(names) != n_joints:
        raise ValueError(f"{len(names)} names for {n_joints} joints")
    amp = _per_joint(amplitude, n_joints, "amplitude")
    post = _per_joint(posture, n_joints, "posture")
    ph = _per_joint(phase, n_joints, "phase")
    h2 = _per_joint(harmonic2, n_joints, "harmonic2")
    t = np.arange(n_frames, dtype=np.float64) / fps
    w = 2.0 * np.pi * t[:, None] / period
    angle = post + amp * np.sin(w + ph) + h2 * np.sin(2.0 * (w + ph))      # (F, J) degrees
    half = np.radians(angle) / 2.0
    ax = np.asarray(_AXES[axis.upper()])
    q = np.concatenate([np.sin(half)[..., None] * ax, np.cos(half)[..., None]], axis=-1)
    rest_t = np.zeros((n_joints, 3))
    rest_t[1:, 1] = bone_length
    trans = np.broadcast_to(rest_t, (n_frames, n_joints, 3)).copy()
    trans[:, 0, 1] = bob * np.sin(4.0 * np.pi * t / period)
    trans[:, 0, 2] = speed * t
    skel = Skeleton(joints=names, parents=np.arange(n_joints) - 1, rest_translations=rest_t,
                    rest_rotations=np.tile(rot.IDENTITY, (n_joints, 1)))
    return Clip(skeleton=skel, translations=trans, rotations=rot.make_continuous(q, axis=0), fps=fps,
                meters_per_unit=meters_per_unit,
                source=ClipSource(path=path, format="synthetic", producer="usdemo.testing"))


def humanoid_clips(**overrides: Any) -> tuple[Clip, Clip, Clip]:
    """(neutral walk, tired walk, neutral run) from :mod:`usdemo.samples`, with known answers.

    The gait parameters are ``usdemo.samples.NEUTRAL_WALK``, ``TIRED_WALK`` and ``NEUTRAL_RUN``
    (e.g. cadences 0.9, 0.7 and 1.4 cycles per second; the tired walk leans 16 degrees forward
    against 3); ``overrides`` are Gait fields applied to all three (``n_cycles=4``, ``fps=60``).
    """
    from . import samples
    return (samples.neutral_walk(**overrides), samples.tired_walk(**overrides),
            samples.neutral_run(**overrides))


def rotation_angles(clip: Clip, axis: str = "X") -> np.ndarray:
    """(F, J) signed angle in degrees, in (-180, 180], of each joint's rotation about ``axis``.

    The inverse of :func:`swinging_chain` (for rotations about one axis; the part of a rotation
    about other axes is ignored).
    """
    ax = np.asarray(_AXES[axis.upper()])
    q = np.asarray(clip.rotations)
    along = q[..., :3] @ ax
    deg = np.degrees(2.0 * np.arctan2(along, q[..., 3]))
    return 180.0 - np.mod(180.0 - deg, 360.0)


def assert_clips_close(actual: Clip, expected: Clip, *, rotation_atol: float = 1e-6,
                       translation_atol: float = 1e-6, check_fps: bool = True,
                       check_names: bool = True) -> None:
    """Assert two clips hold the same animation.

    rotation_atol: largest geodesic angle (radians) between corresponding joint rotations;
    translation_atol: largest absolute translation difference, in ``expected``'s unit (the
    actual clip is converted through ``meters_per_unit``). Raises AssertionError saying which
    frame and joint differ most.
    """
    if check_names and actual.joints != expected.joints:
        raise AssertionError(f"joints differ: {actual.joints} != {expected.joints}")
    if actual.n_joints != expected.n_joints or actual.n_frames != expected.n_frames:
        raise AssertionError(f"shape differs: {actual.n_frames} frames x {actual.n_joints} joints, "
                             f"expected {expected.n_frames} x {expected.n_joints}")
    if not np.array_equal(actual.skeleton.parents, expected.skeleton.parents):
        raise AssertionError(f"parents differ: {actual.skeleton.parents} != {expected.skeleton.parents}")
    if check_fps and not np.isclose(actual.fps, expected.fps, rtol=1e-9):
        raise AssertionError(f"fps differs: {actual.fps!r} != {expected.fps!r}")
    ang = rot.angle_between(actual.rotations, expected.rotations)
    f, j = np.unravel_index(int(np.argmax(ang)), ang.shape)
    if ang[f, j] > rotation_atol:
        raise AssertionError(f"rotation of joint {expected.joints[j]!r} at frame {f} differs by "
                             f"{ang[f, j]:.3g} rad (> {rotation_atol:g})")
    scale = actual.meters_per_unit / expected.meters_per_unit
    diff = np.abs(np.asarray(actual.translations) * scale - expected.translations).max(axis=-1)
    f, j = np.unravel_index(int(np.argmax(diff)), diff.shape)
    if diff[f, j] > translation_atol:
        raise AssertionError(f"translation of joint {expected.joints[j]!r} at frame {f} differs by "
                             f"{diff[f, j]:.3g} units (> {translation_atol:g})")


def check_estimator(spec: Any, neutral: Clip, emotional: Clip, target: Clip,
                    params: dict[str, Any] | None = None) -> tuple[Any, Clip]:
    """Run an :class:`~usdemo.records.EstimatorSpec` the way the host does, checking the contract;
    returns (component, output at intensity 1). AssertionError naming what is wrong.

    Checks: every parameter's default comes back unchanged, and with its type, from its
    command-line text (``--param KEY=VALUE``); ``estimate`` gets the resolved params (``params``
    over the defaults, typed) and returns an EmotionComponent labelled with the record's name
    and version, over the neutral's joints; ``apply`` returns a Clip with the target's joints.
    The clips must already be what the host hands over (same joints in the neutral and the
    emotional clip, at least ``min_frames`` frames each).
    """
    from .component.model import EmotionComponent

    for key, p in spec.params.items():
        text = str(p.default).lower() if isinstance(p.default, bool) else str(p.default)
        back = spec.resolve({key: text})[key]
        if back != p.default or type(back) is not type(p.default):
            raise AssertionError(f"{spec.name} parameter {key}: --param {key}={text} gives {back!r}, "
                                 f"not its default {p.default!r}")
    resolved = spec.resolve(params)
    for clip, role in ((neutral, "neutral"), (emotional, "emotional"), (target, "target")):
        if clip.n_frames < spec.min_frames:
            raise AssertionError(f"the {role} clip has {clip.n_frames} frames; {spec.name} declares "
                                 f"min_frames={spec.min_frames}")
    component = spec.estimate(neutral, emotional, resolved)
    if not isinstance(component, EmotionComponent):
        raise AssertionError(f"{spec.name}.estimate returned {type(component).__name__}, not an EmotionComponent")
    if (component.estimator, component.estimator_version) != (spec.name, spec.version):
        raise AssertionError(f"{spec.name}.estimate labelled its component {component.estimator!r} version "
                             f"{component.estimator_version!r}, not {spec.name!r} version {spec.version!r}")
    if component.joints != neutral.joints:
        raise AssertionError(f"{spec.name}.estimate's component joints are not the neutral clip's")
    out = spec.apply(component, target, 1.0, resolved)
    if not isinstance(out, Clip) or out.joints != target.joints:
        raise AssertionError(f"{spec.name}.apply must return a Clip with the target's joints")
    return component, out


@contextlib.contextmanager
def registered_plugin(plugin: Any, name: str = "test-plugin", *, autoload: bool = False,
                      **more: Any) -> Iterator[PluginHost]:
    """Install a plugin host holding the built-ins plus ``plugin`` (registered as ``name``).

    Every usdemo call inside the ``with`` block (``read_clip``, ``usdemo.cli.main``...) uses
    it; the previous host is restored afterwards. ``autoload=False`` (the default) leaves the
    installed entry-point plugins out, so a test sees only what it registered; ``more`` are
    further ``name=plugin`` pairs. Yields the host.
    """
    host = PluginHost(autoload=autoload, extra_plugins={name: plugin, **more})
    old = reset_host(host)
    try:
        yield host
    finally:
        reset_host(old)


def _read_pyproject(project: Path) -> dict[str, Any]:
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]
    with open(project / "pyproject.toml", "rb") as f:
        return tomllib.load(f)


@contextlib.contextmanager
def plugin_distribution(project: str | os.PathLike) -> Iterator[None]:
    """The plugin project at ``project`` as an installed distribution for the ``with`` block.

    The installed one when ``pip install`` put it there (its name is read from the project's
    pyproject.toml), else the project folder made to look installed
    (:func:`entry_point_distribution`). For a plugin's own tests, so they run the same in a
    developer's checkout and after the README's set-up command.
    """
    name = _read_pyproject(Path(project).resolve())["project"]["name"]
    try:
        importlib.metadata.distribution(name)
    except importlib.metadata.PackageNotFoundError:
        with entry_point_distribution(project):
            yield
        return
    yield


@contextlib.contextmanager
def entry_point_distribution(project: str | os.PathLike) -> Iterator[importlib.metadata.Distribution]:
    """Make the plugin project at ``project`` an installed distribution for the ``with`` block.

    Writes a ``<name>-<version>.dist-info`` (METADATA and entry_points.txt, from the
    project's pyproject.toml) to a temporary folder and puts it, and the project folder (its
    packages), first on ``sys.path``: ``importlib.metadata`` and so the plugin host then find
    the project's ``usdemo`` entry points as they would after ``pip install``. Restores
    ``sys.path`` and unloads the project's top-level modules on exit. The process-wide plugin
    host is rebuilt inside the block and the previous one restored after it. Yields the
    Distribution.
    """
    project = Path(project).resolve()
    meta = _read_pyproject(project)["project"]
    name, version = meta["name"], meta["version"]
    groups = meta.get("entry-points", {})
    with tempfile.TemporaryDirectory(prefix="usdemo-ep-") as tmp:
        info = Path(tmp) / f"{name.replace('-', '_')}-{version}.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n",
                                       encoding="utf-8")
        lines = []
        for group, entries in groups.items():
            lines.append(f"[{group}]")
            lines.extend(f"{k} = {v}" for k, v in entries.items())
        (info / "entry_points.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
        modules = {v.split(":")[0].split(".")[0] for e in groups.values() for v in e.values()}
        before = list(sys.path)
        sys.path[:0] = [tmp, str(project)]
        importlib.invalidate_caches()
        old_host = reset_host(None)  # the process host is rebuilt, with the distribution, on use
        try:
            yield importlib.metadata.PathDistribution(info)
        finally:
            reset_host(old_host)
            sys.path[:] = before
            for mod in list(sys.modules):
                if mod.split(".")[0] in modules:
                    file = getattr(sys.modules[mod], "__file__", None) or ""
                    if file.startswith(str(project)):
                        del sys.modules[mod]
            importlib.invalidate_caches()


def assert_valid_layer(path: str | os.PathLike) -> None:
    """Assert that the USD layer at ``path`` opens and has no validation error.

    Uses ``usdemo.usd.validate.validate_layer`` when present, else USD's validators
    (UsdValidation, keywords UsdCoreValidators, UsdGeomValidators, UsdSkelValidators) on the
    opened stage. Warnings are allowed; errors raise AssertionError listing them.
    """
    path = Path(path)
    if not path.is_file():
        raise AssertionError(f"{path}: no such layer")
    try:
        validate = importlib.import_module("usdemo.usd.validate")
    except ModuleNotFoundError:
        validate = None
    if validate is not None and hasattr(validate, "validate_layer"):
        problems = validate.validate_layer(path)
        errors = [p for p in problems if getattr(p, "severity", "error") == "error"]
        if errors:
            raise AssertionError(f"{path}: " + "; ".join(e.line() if hasattr(e, "line") else str(e)
                                                         for e in errors))
        return
    from pxr import Usd, UsdValidation
    stage = Usd.Stage.Open(str(path))
    if stage is None:
        raise AssertionError(f"{path}: USD cannot open it")
    ctx = UsdValidation.ValidationContext(
        keywords=["UsdCoreValidators", "UsdGeomValidators", "UsdSkelValidators"])
    errors = [e for e in ctx.Validate(stage) if e.GetType() == UsdValidation.ValidationErrorType.Error]
    if errors:
        raise AssertionError(f"{path}: " + "; ".join(f"{e.GetName()}: {e.GetMessage()}" for e in errors))
