"""Finding the skeletons on a stage and the animation each one plays.

A Skeleton plays the SkelAnimation named by ``skel:animationSource``, authored on the Skeleton
itself or inherited from an ancestor inside its SkelRoot. :class:`UsdSkel.Cache` resolves that
inheritance when populated from each SkelRoot; a Skeleton outside any SkelRoot gets only its
own binding. Every Skeleton prim is found (instance proxies included) whether or not any
geometry is skinned to it.

The rest pose is read from ``restTransforms``; when that is missing or has the wrong length it
is derived from ``bindTransforms`` (``local = bind[j] * inverse(bind[parent])``), and failing
both it is the identity. Matrices are decomposed in float64: translation from the last row,
scale from the norms of the rows of the 3x3 block (USD row-vector matrices are ``S R T``),
rotation from the block with the scales divided out; a negative determinant gives the x
scale a negative sign.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pxr import Sdf, Tf, Usd, UsdSkel, Vt

from .. import rotations as rot
from ..errors import InputError
from .stage_util import tf_error_text

JOINT_ATTRS = ("translations", "rotations", "scales")


@dataclass
class SkelBinding:
    """One Skeleton on a stage with what it plays.

    skeleton: the Skeleton schema; root: its SkelRoot or None; query: the SkeletonQuery
    (None when the topology is invalid, see ``problem``); animation: the bound SkelAnimation
    or None; problem: why this skeleton has no readable joint animation (None if it has one).
    """

    skeleton: UsdSkel.Skeleton
    root: UsdSkel.Root | None
    query: UsdSkel.SkeletonQuery | None
    animation: UsdSkel.Animation | None
    problem: str | None

    @property
    def path(self) -> str:
        return str(self.skeleton.GetPrim().GetPath())

    @property
    def animated(self) -> bool:
        return self.problem is None

    def joint_paths(self) -> tuple[str, ...]:
        joints = self.skeleton.GetJointsAttr().Get()
        if not isinstance(joints, Vt.TokenArray):  # unauthored, or of another type (reported)
            return ()
        return tuple(str(j) for j in joints)

    def parents(self) -> np.ndarray:
        """(J,) parent indices, -1 for roots (from the validated topology)."""
        return np.asarray(self.query.GetTopology().GetParentIndices(), dtype=np.int64)


def authored_type(attr: Usd.Attribute) -> str:
    """The type name the strongest layer authors ``attr`` with (the schema's when unauthored)."""
    stack = attr.GetPropertyStack()
    if stack and isinstance(stack[0], Sdf.AttributeSpec):
        return str(stack[0].typeName)
    return str(attr.GetTypeName())


def token_array_problem(attr: Usd.Attribute, what: str) -> str | None:
    """Why ``attr`` (a ``joints`` attribute) is not a token array, or None."""
    value = attr.Get()
    if value is None or isinstance(value, Vt.TokenArray):
        return None
    return f"its {what} <{attr.GetPath()}> is {authored_type(attr)}, expected uniform token[]"


def _animation_problem(anim: UsdSkel.Animation) -> str | None:
    path = anim.GetPrim().GetPath()
    bad = token_array_problem(anim.GetJointsAttr(), "SkelAnimation joints")
    if bad:
        return bad
    joints = anim.GetJointsAttr().Get()
    weights = anim.GetBlendShapeWeightsAttr()
    if not joints:
        if weights.HasAuthoredValue():
            return f"its SkelAnimation <{path}> animates only blend shapes (no joints)"
        return f"its SkelAnimation <{path}> lists no joints"
    missing = [name for name, attr in zip(JOINT_ATTRS, (anim.GetTranslationsAttr(),
                                                         anim.GetRotationsAttr(),
                                                         anim.GetScalesAttr()))
               if not attr.HasValue()]
    if missing:
        return (f"its SkelAnimation <{path}> has no value for {', '.join(missing)} (UsdSkel needs "
                "translations, rotations and scales all authored, else viewers show the rest pose)")
    return None


def _skel_root(prim: Usd.Prim) -> UsdSkel.Root | None:
    p = prim.GetParent()
    while p and not p.IsPseudoRoot():
        if p.IsA(UsdSkel.Root):
            return UsdSkel.Root(p)
        p = p.GetParent()
    return None


def find_skeletons(stage: Usd.Stage) -> list[SkelBinding]:
    """Every Skeleton prim on ``stage`` (stage order) with its binding and, if it has no
    readable joint animation, the reason."""
    predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    cache = UsdSkel.Cache()
    populated: set[Sdf.Path] = set()
    unbindable: dict[Sdf.Path, str] = {}  # SkelRoots UsdSkel could not populate, and why
    out: list[SkelBinding] = []
    for prim in stage.Traverse(predicate):
        if not prim.IsA(UsdSkel.Skeleton):
            continue
        skel = UsdSkel.Skeleton(prim)
        root = _skel_root(prim)
        if root is not None and root.GetPrim().GetPath() not in populated:
            populated.add(root.GetPrim().GetPath())
            try:
                cache.Populate(root, predicate)
            except Tf.ErrorException as exc:  # e.g. skel:skeleton authored as an attribute
                unbindable[root.GetPrim().GetPath()] = tf_error_text(exc)[0]
        if root is not None and root.GetPrim().GetPath() in unbindable:
            out.append(SkelBinding(skel, root, None, None,
                                   f"UsdSkel cannot bind it: {unbindable[root.GetPrim().GetPath()]}"))
            continue
        bad = token_array_problem(skel.GetJointsAttr(), "joints attribute")
        if bad:
            out.append(SkelBinding(skel, root, None, None, bad))
            continue
        joints = skel.GetJointsAttr().Get()
        if joints:
            ok, why = UsdSkel.Topology(joints).Validate()
            if not ok:
                out.append(SkelBinding(skel, root, None, None,
                                       f"its joints attribute is not a valid hierarchy: {why}"))
                continue
        try:
            query = cache.GetSkelQuery(skel)
        except Tf.ErrorException as exc:  # e.g. a binding property of the wrong kind on an ancestor
            out.append(SkelBinding(skel, root, None, None, f"UsdSkel cannot bind it: {tf_error_text(exc)[0]}"))
            continue
        if not query:
            out.append(SkelBinding(skel, root, None, None, "UsdSkel cannot build a query for it"))
            continue
        anim_query = query.GetAnimQuery()
        anim = UsdSkel.Animation(anim_query.GetPrim()) if anim_query else None
        if anim is not None and not anim.GetPrim().IsA(UsdSkel.Animation):
            anim = None
        if anim is None:
            src = UsdSkel.BindingAPI(prim).GetAnimationSourceRel().GetTargets()
            problem = ("it is bound to no SkelAnimation (no skel:animationSource on it or its "
                       "ancestors)" if not src else
                       f"its skel:animationSource <{src[0]}> is not an active SkelAnimation")
        else:
            problem = _animation_problem(anim)
        if not joints:
            problem = "the Skeleton lists no joints" + (f" and {problem}" if problem else "")
            query = None
        out.append(SkelBinding(skel, root, query, anim, problem))
    return out


def stage_path_of(prim: Usd.Prim, near: Usd.Prim) -> str:
    """The path of ``prim`` as seen from ``near``'s instance: a SkelAnimation UsdSkel resolves
    inside an instance's prototype (``/__Prototype_1/Anim``) becomes the instance-proxy path
    (``/World/B/Anim``); prototype names are not stable from one opening to the next."""
    path = prim.GetPath()
    if not prim.IsInPrototype():
        return str(path)
    p = near
    while p and not p.IsPseudoRoot():
        if p.IsInstance():
            proto = p.GetPrototype().GetPath()
            if path.HasPrefix(proto):
                return str(path.ReplacePrefix(proto, p.GetPath()))
        p = p.GetParent()
    return str(path)


def describe(bindings: Sequence[SkelBinding]) -> str:
    """``</A/Skel> (27 joints, plays </A/Anim>), ...`` for error messages."""
    parts = []
    limit = 6
    for b in bindings[:limit]:
        n = len(b.joint_paths())
        what = (f"plays <{stage_path_of(b.animation.GetPrim(), b.skeleton.GetPrim())}>"
                if b.animated and b.animation else b.problem)
        parts.append(f"<{b.path}> ({n} joints; {what})")
    if len(bindings) > limit:
        parts.append(f"and {len(bindings) - limit} more")
    return "; ".join(parts)


def choose_skeleton(bindings: Sequence[SkelBinding], wanted: str | None, *,
                    require_animation: bool = True) -> SkelBinding:
    """The skeleton to read: the one at prim path ``wanted`` (a Skeleton, or a SkelRoot that
    holds exactly one), else the only candidate. InputError listing what exists otherwise."""
    if not bindings:
        raise InputError("no Skeleton prim on the stage, so no joint animation to read")
    if wanted:
        want = str(wanted).rstrip("/") or "/"
        exact = [b for b in bindings if b.path == want]
        if not exact:
            exact = [b for b in bindings if b.root is not None
                     and str(b.root.GetPrim().GetPath()) == want]
            if len(exact) > 1:
                raise InputError(f"SkelRoot <{want}> holds {len(exact)} skeletons; choose one with "
                                 f"--skeleton: {describe(exact)}")
        if not exact:
            raise InputError(f"no Skeleton at <{want}>; the stage has: {describe(bindings)}")
        b = exact[0]
        if require_animation and not b.animated:
            raise InputError(f"Skeleton <{b.path}> has no joint animation: {b.problem}")
        if b.query is None:
            raise InputError(f"Skeleton <{b.path}> cannot be read: {b.problem}")
        return b
    candidates = [b for b in bindings if (b.animated if require_animation else b.query is not None)]
    if len(candidates) == 1:
        return candidates[0]
    if not candidates:
        raise InputError(f"no joint animation on the stage: {describe(bindings)}")
    raise InputError(f"the stage has {len(candidates)} animated skeletons; choose one with "
                     f"--skeleton PRIM_PATH: {describe(candidates)}")


# -- rest pose ----------------------------------------------------------------------------

def decompose_matrices(m: np.ndarray, what: str = "matrix") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """USD row-vector matrices (N, 4, 4) -> translations (N, 3), rotations (N, 4) xyzw,
    scales (N, 3), float64, such that the matrix is ``T R S`` in column-vector terms.

    InputError (naming ``what`` and the element) for a matrix that is not finite or whose
    3x3 block is singular (a zero scale: no rotation can be recovered from it)."""
    m = np.asarray(m, dtype=np.float64)
    finite = np.isfinite(m).all(axis=(1, 2))
    if not finite.all():
        i = int(np.argmin(finite))
        raise InputError(f"{what} element {i} holds a non-finite value; expected a finite matrix")
    t = m[:, 3, :3].copy()
    block = m[:, :3, :3]
    s = np.linalg.norm(block, axis=2)
    with np.errstate(over="ignore", invalid="ignore"):
        det = np.abs(np.linalg.det(block))
    tiny = ~(det > 1e-12 * np.maximum(np.prod(np.maximum(s, 1e-300), axis=1), 1e-300))
    if tiny.any():
        i = int(np.argmax(tiny))
        raise InputError(f"{what} element {i} has a zero (or degenerate) scale; expected an invertible "
                         "rotation-and-scale block")
    neg = np.linalg.det(block) < 0
    s[neg, 0] *= -1.0
    safe = np.where(np.abs(s) > 1e-12, s, 1.0)
    r_row = block / safe[:, :, None]           # rows of R^T
    q = rot.from_matrix(np.swapaxes(r_row, 1, 2))
    return t, q, s


def _as_matrices(value, n: int) -> np.ndarray | None:
    """(n, 4, 4) float64 of a matrix4d[] value; None when unauthored, of another size or of
    another type (an unregistered one included), which the caller treats as not valid."""
    if not isinstance(value, Vt.Matrix4dArray) or len(value) != n:
        return None
    return np.array(value, dtype=np.float64).reshape(n, 4, 4)


def rest_pose(binding: SkelBinding, warn: Callable[[str], None] | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """(rest translations (J,3), rest rotations (J,4), rest scales (J,3), bind (J,4,4) or None)."""
    skel = binding.skeleton
    n = len(binding.joint_paths())
    parents = binding.parents()
    bind = _as_matrices(skel.GetBindTransformsAttr().Get(), n)
    rest = _as_matrices(skel.GetRestTransformsAttr().Get(), n)
    if rest is None and bind is not None:
        decompose_matrices(bind, f"bindTransforms of <{binding.path}>")  # refuses a singular one
        inv = np.linalg.inv(bind)
        rest = bind.copy()
        has_parent = parents >= 0
        rest[has_parent] = bind[has_parent] @ inv[parents[has_parent]]
        if warn is not None:
            warn(f"Skeleton <{binding.path}> has no valid restTransforms; the rest pose is derived "
                 "from bindTransforms")
    if rest is None:
        if warn is not None:
            warn(f"Skeleton <{binding.path}> has neither restTransforms nor bindTransforms; the rest "
                 "pose is the identity")
        rest = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    t, q, s = decompose_matrices(rest, f"restTransforms of <{binding.path}>")
    return t, q, s, bind
