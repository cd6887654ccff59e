"""Validation of UsdSkel layers: OpenUSD's validators plus usdemo's own checks.

usd-core from PyPI has neither ``usdchecker`` nor the ComplianceChecker, so
:func:`validate_stage` runs ``UsdValidation.ValidationContext`` with the keywords
``UsdCoreValidators``, ``UsdGeomValidators`` and ``UsdSkelValidators`` and adds checks those
validators do not make (codes ``usdemo:<Name>``):

- DefaultPrim: the root layer names an existing defaultPrim;
- SkelBindingAPI: every Skeleton has SkelBindingAPI applied (Maya and Blender need it);
- SkelRoot: every Skeleton is inside a SkelRoot;
- AnimationSource: skel:animationSource (on the Skeleton or inherited from an ancestor)
  targets one SkelAnimation prim; a Skeleton with no animation at all is a warning;
- JointArrays: joints are unique, valid paths; bindTransforms / restTransforms have one matrix
  per joint; SkelAnimation translations / rotations / scales have one value per animated
  joint at every time sample; animated joints exist in the Skeleton;
- RestIsInverseBind: restTransforms are not the inverse of bindTransforms (a classic bug: rest
  transforms are LOCAL);
- FramesPerSecond / TimeCodesPerSecond: authored on the root layer when anything is animated
  (viewers otherwise play at 24 fps);
- Finite / UnitQuaternions: no NaN or infinity; rotations are unit quaternions.

Severity: ``error`` breaks playback or data, ``warning`` breaks a convention tools rely on,
``info`` is informative only. ``usdemo check`` fails on any error or warning.
"""
from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pxr import Sdf, Usd, UsdSkel, UsdValidation

from .opening import open_stage
from .stage_util import usd_message

KEYWORDS = ("UsdCoreValidators", "UsdGeomValidators", "UsdSkelValidators")
QUAT_TOLERANCE = 1e-3  # quatf holds ~7 digits; a written unit quaternion is within 1e-6
SEVERITIES = ("error", "warning", "info")


@dataclass(frozen=True)
class Issue:
    """One finding: ``severity`` (error, warning, info), ``code``, ``message``, ``site`` (a path)."""

    severity: str
    code: str
    message: str
    site: str = ""

    def line(self) -> str:
        """usdchecker-style one-line text."""
        where = f" (at <{self.site}>)" if self.site else ""
        return f"{self.severity.capitalize()}: {self.message}{where} [{self.code}]"

    def __str__(self) -> str:
        return self.line()

    @property
    def fails(self) -> bool:
        return self.severity in ("error", "warning")


_TYPES = {UsdValidation.ValidationErrorType.Error: "error",
          UsdValidation.ValidationErrorType.Warn: "warning",
          UsdValidation.ValidationErrorType.Info: "info"}


def _site_text(site: Any) -> str:
    if site.IsProperty():
        return str(site.GetProperty().GetPath())
    if site.IsPrim():
        return str(site.GetPrim().GetPath())
    layer = site.GetLayer()
    return layer.identifier if layer else ""


def usd_validators(stage: Usd.Stage) -> list[Issue]:
    """The issues OpenUSD's own validators (:data:`KEYWORDS`) find on ``stage``.

    Sorted by severity, code, site and message: the validators run in parallel, so the order
    they report in changes from run to run.
    """
    ctx = UsdValidation.ValidationContext(keywords=list(KEYWORDS))
    out = []
    for err in ctx.Validate(stage):
        if err.HasNoError():
            continue
        severity = _TYPES.get(err.GetType(), "error")
        validator = err.GetValidator()
        name = validator.GetMetadata().name if validator else "usd"
        sites = [_site_text(s) for s in err.GetSites()]
        out.append(Issue(severity, f"{name}.{err.GetName()}", usd_message(err.GetMessage()),
                         ", ".join(s for s in sites if s)))
    return sorted(out, key=lambda i: (SEVERITIES.index(i.severity), i.code, i.site, i.message))


# -- our checks -----------------------------------------------------------------------------

def _get(attr: Usd.Attribute) -> Any:
    return attr.Get() if attr and attr.HasAuthoredValue() else None


def _check_joints(tokens: Any, site: str, what: str) -> list[Issue]:
    issues = []
    names = [str(t) for t in tokens]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        issues.append(Issue("error", "usdemo:JointArrays", f"{what} lists joint {dup!r} twice", site))
    bad = [n for n in names if not n or not Sdf.Path.IsValidPathString(n) or Sdf.Path(n).IsAbsolutePath()]
    if bad:
        issues.append(Issue("error", "usdemo:JointArrays",
                            f"{what} has {len(bad)} invalid joint path(s), e.g. {bad[0]!r}", site))
    return issues


def _check_matrices(value: Any, n: int, site: str, name: str) -> tuple[list[Issue], np.ndarray | None]:
    m = np.array(value, dtype=np.float64).reshape(-1, 4, 4)
    if len(m) != n:
        return [Issue("error", "usdemo:JointArrays", f"{name} has {len(m)} matrices for {n} joints", site)], None
    if not np.all(np.isfinite(m)):
        return [Issue("error", "usdemo:Finite", f"{name} holds NaN or infinite values", site)], None
    return [], m


def _rest_is_inverse_bind(bind: np.ndarray, rest: np.ndarray) -> bool:
    eye = np.eye(4)
    if np.allclose(bind, eye, atol=1e-6) and np.allclose(rest, eye, atol=1e-6):
        return False  # identity rest and bind: consistent either way
    try:
        inv = np.linalg.inv(bind)
    except np.linalg.LinAlgError:
        return False
    scale = max(1.0, float(np.max(np.abs(bind[:, 3, :3]))))
    return bool(np.allclose(rest, inv, atol=1e-6 * scale, rtol=1e-6))


def _animation_binding(prim: Usd.Prim) -> tuple[Usd.Prim | None, list[Sdf.Path]]:
    """The nearest prim (the Skeleton or an ancestor) with authored skel:animationSource targets."""
    p = prim
    while p and not p.IsPseudoRoot():
        rel = UsdSkel.BindingAPI(p).GetAnimationSourceRel()
        if rel and rel.HasAuthoredTargets():
            return p, list(rel.GetForwardedTargets())
        p = p.GetParent()
    return None, []


def check_skeleton(prim: Usd.Prim) -> list[Issue]:
    """Our checks on one Skeleton prim (binding, joint arrays, rest vs bind, animation source)."""
    site = str(prim.GetPath())
    skel = UsdSkel.Skeleton(prim)
    issues: list[Issue] = []
    if not prim.HasAPI(UsdSkel.BindingAPI):
        issues.append(Issue("warning", "usdemo:SkelBindingAPI",
                            "Skeleton does not have SkelBindingAPI applied (Maya and Blender need it)", site))
    if not UsdSkel.Root.Find(prim):
        issues.append(Issue("warning", "usdemo:SkelRoot", "Skeleton is not inside a SkelRoot", site))
    joints = _get(skel.GetJointsAttr())
    if joints is None or len(joints) == 0:
        # legitimate for blend-shape-only skeletons; nothing further to check
        issues.append(Issue("info", "usdemo:JointArrays", "Skeleton has no joints", site))
        return issues
    issues += _check_joints(joints, site, "Skeleton joints")
    n = len(joints)
    bind = rest = None
    value = _get(skel.GetBindTransformsAttr())
    if value is not None:
        found, bind = _check_matrices(value, n, site + ".bindTransforms", "bindTransforms")
        issues += found
    value = _get(skel.GetRestTransformsAttr())
    if value is None:
        issues.append(Issue("warning", "usdemo:JointArrays",
                            "Skeleton has no restTransforms (needed where an animation omits joints)", site))
    else:
        found, rest = _check_matrices(value, n, site + ".restTransforms", "restTransforms")
        issues += found
    if bind is not None and rest is not None and _rest_is_inverse_bind(bind, rest):
        issues.append(Issue("error", "usdemo:RestIsInverseBind",
                            "restTransforms are the inverse of bindTransforms; rest transforms must be "
                            "joint-LOCAL rest matrices", site + ".restTransforms"))
    owner, targets = _animation_binding(prim)
    if owner is None:
        issues.append(Issue("warning", "usdemo:AnimationSource",
                            "no skel:animationSource on the Skeleton or its ancestors: nothing animates it", site))
    else:
        rel_site = f"{owner.GetPath()}.skel:animationSource"
        if len(targets) != 1:
            issues.append(Issue("error", "usdemo:AnimationSource",
                                f"skel:animationSource has {len(targets)} targets, expected one", rel_site))
        else:
            target = prim.GetStage().GetPrimAtPath(targets[0])
            if not target or not target.IsA(UsdSkel.Animation):
                issues.append(Issue("error", "usdemo:AnimationSource",
                                    f"skel:animationSource targets <{targets[0]}>, which is not a SkelAnimation "
                                    "prim on the stage", rel_site))
            else:
                anim_joints = _get(UsdSkel.Animation(target).GetJointsAttr())
                if anim_joints is not None:
                    missing = [str(j) for j in anim_joints if j not in set(joints)]
                    if missing:
                        issues.append(Issue("error", "usdemo:JointArrays",
                                            f"SkelAnimation animates {len(missing)} joint(s) the Skeleton lacks, "
                                            f"e.g. {missing[0]!r}", str(target.GetPath())))
    return issues


def _attr_values(attr: Usd.Attribute) -> list[tuple[float | None, Any]]:
    """(time or None for the default, value) for every authored value of ``attr``."""
    out: list[tuple[float | None, Any]] = []
    if not attr or not attr.HasAuthoredValue():
        return out
    times = attr.GetTimeSamples()
    if times:
        out = [(t, attr.Get(t)) for t in times]
    default = attr.Get(Usd.TimeCode.Default())
    if default is not None:
        out.append((None, default))
    return out


def check_animation(prim: Usd.Prim) -> list[Issue]:
    """Our checks on one SkelAnimation prim: array sizes at every sample, finite, unit quaternions."""
    site = str(prim.GetPath())
    anim = UsdSkel.Animation(prim)
    joints = _get(anim.GetJointsAttr())
    if joints is None:
        if any(a and a.HasAuthoredValue() for a in (anim.GetTranslationsAttr(), anim.GetRotationsAttr(),
                                                     anim.GetScalesAttr())):
            return [Issue("error", "usdemo:JointArrays",
                          "SkelAnimation has joint transforms but no joints authored", site)]
        return [Issue("info", "usdemo:JointArrays", "SkelAnimation animates no joints", site)]
    issues = _check_joints(joints, site, "SkelAnimation joints")
    n = len(joints)
    for name, attr, width in (("translations", anim.GetTranslationsAttr(), 3),
                              ("rotations", anim.GetRotationsAttr(), 4),
                              ("scales", anim.GetScalesAttr(), 3)):
        values = _attr_values(attr)
        asite = f"{site}.{name}"
        if not values:
            issues.append(Issue("info", "usdemo:JointArrays", f"{name} not authored", asite))
            continue
        sizes = np.array([len(v) for _, v in values])
        wrong = np.flatnonzero(sizes != n)
        if len(wrong):
            t, _ = values[int(wrong[0])]
            when = "the default value" if t is None else f"time {t:g}"
            issues.append(Issue("error", "usdemo:JointArrays",
                                f"{name} has {sizes[wrong[0]]} values for {n} joints at {when} "
                                f"({len(wrong)} sample(s) wrong)", asite))
            continue
        data = np.concatenate([np.array(v, dtype=np.float64).reshape(-1, width) for _, v in values]) \
            if n else np.zeros((0, width))
        if not np.all(np.isfinite(data)):
            issues.append(Issue("error", "usdemo:Finite", f"{name} holds NaN or infinite values", asite))
            continue
        if name == "rotations" and len(data):
            err = np.abs(np.linalg.norm(data, axis=1) - 1.0)
            if np.max(err) > QUAT_TOLERANCE:
                issues.append(Issue("error", "usdemo:UnitQuaternions",
                                    f"rotations holds non-unit quaternions (norm off by up to {np.max(err):.3g})",
                                    asite))
    return issues


def check_stage_metadata(stage: Usd.Stage, animated: bool) -> list[Issue]:
    """defaultPrim names a prim; timing authored when anything is animated."""
    issues = []
    layer = stage.GetRootLayer()
    root = layer.pseudoRoot
    if not layer.defaultPrim:
        issues.append(Issue("error", "usdemo:DefaultPrim", "the root layer has no defaultPrim", layer.identifier))
    elif not stage.GetDefaultPrim():
        issues.append(Issue("error", "usdemo:DefaultPrim",
                            f"defaultPrim {layer.defaultPrim!r} is not a prim on the stage", layer.identifier))
    if animated:
        if not root.HasInfo("framesPerSecond"):
            issues.append(Issue("warning", "usdemo:FramesPerSecond",
                                "framesPerSecond is not authored: viewers will play at 24 fps", layer.identifier))
        if not root.HasInfo("timeCodesPerSecond"):
            issues.append(Issue("warning", "usdemo:TimeCodesPerSecond",
                                "timeCodesPerSecond is not authored: time codes are read as 24 per second",
                                layer.identifier))
    return issues


def validate_stage(stage: Usd.Stage) -> list[Issue]:
    """Every issue on ``stage``: OpenUSD's validators first, then ours."""
    issues = usd_validators(stage)
    have = {i.code.rsplit(".", 1)[-1] for i in issues}
    animated = False
    ours: list[Issue] = []
    for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if prim.IsA(UsdSkel.Skeleton):
            ours += check_skeleton(prim)
        elif prim.IsA(UsdSkel.Animation):
            ours += check_animation(prim)
            anim = UsdSkel.Animation(prim)
            animated = animated or any(a.GetNumTimeSamples() > 0 for a in (
                anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr()) if a)
    meta = check_stage_metadata(stage, animated)
    if "MissingDefaultPrim" in have:
        meta = [i for i in meta if i.code != "usdemo:DefaultPrim"]
    return issues + meta + ours


def validate_file(path: str | os.PathLike, warn: Callable[[str], None] | None = None) -> list[Issue]:
    """Open ``path`` (InputError if it cannot be read) and validate its stage.

    USD's own diagnostics while opening go to ``warn`` (one message each), dropped without it;
    composition errors are not raised but reported by the validators."""
    return validate_stage(open_stage(path, warn))


#: the name :func:`usdemo.testing.assert_valid_layer` looks for
validate_layer = validate_file


def failed(issues: list[Issue]) -> bool:
    """True if any issue is an error or a warning."""
    return any(i.fails for i in issues)
