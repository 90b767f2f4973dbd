"""The one read path from a USD file to skeleton arrays: what UsdSkel evaluation of the file gives.

Any file with a UsdSkel Skeleton: ``UsdSkel.Cache`` → ``SkeletonQuery`` →
``ComputeJointWorldTransforms(UsdGeom.XformCache(t))`` at each time code asked for, so the
joints include every transform above the skeleton (e.g. travelling root motion on the SkelRoot's
``xformOp:translate``) and value clips are composed. Everything is converted to the model's
convention — metres, Y up, x forward (the inverse of :func:`runner_usd.usd.stage.basis`) — so
that readers downstream (:func:`runner_usd.usd.animation.read_animation`, the review's
:func:`runner_usd.review.clip.read_clip`, inspect, retargeting) share one convention and one
reader. ``runner:*`` attribute values (RunnerGeneAPI, read as plain attributes so the schema
plugin is not needed) and ``customData["runner"]`` are gathered from the SkelAnimation, the
Skeleton and the SkelRoot, in that order of precedence; the centre-of-mass series
(:data:`CM_CURRENT`, :data:`CM_TARGET`, time-sampled in the Skeleton's space) come back in world
space.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from pxr import Tf, Usd, UsdGeom, UsdSkel

from ..errors import InputError
from . import schema
from . import stage as _stage

__all__ = ["Skel", "read_skel", "open_any", "find_skeleton", "skel_root", "time_range",
           "default_times", "to_model", "CM_CURRENT", "CM_TARGET"]

CM_CURRENT = "runner:cm:current"  # per-frame current centre of mass (eq 10), Skeleton space
CM_TARGET = "runner:cm:target"  # per-frame target centre of mass (eq 9), Skeleton space


@dataclass
class Skel:
    """A skeleton's animation evaluated from a USD file (metres, Y up, column vectors).

    Attributes
    ----------
    stage : pxr.Usd.Stage
    where : str
        The file (or layer identifier), for messages.
    skeleton : str
        Prim path of the Skeleton.
    joint_paths : tuple of str, length J
        The Skeleton's ``joints`` in its order; ``joint_names`` are their last elements.
    parents : (J,) int64
        Parent index per joint, -1 for roots.
    tcps : float
        The stage's timeCodesPerSecond.
    times : (F,) float64
        Time codes evaluated.
    world : (F, J, 4, 4) float64
        Joint world transforms C·W·U⁻¹: C the file → model change of basis, U the units.
        Positions are the model's; each joint's frame stays the file's (a Z-up file whose
        joints carry Z-up frames reads as ``world @ axes_inverse``, see :attr:`axes`).
    axes : (3, 3) float64
        The file → model rotation (identity for Y up).
    bind_world : (J, 4, 4) float64
        The Skeleton's bind transforms (world space at bind time).
    up_axis : str
    meters_per_unit : float
        The stage's own, as authored.
    attrs : dict
        ``runner:*`` attribute values by full name.
    custom : dict
        ``customData["runner"]`` of the prims, merged.
    cm : dict
        :data:`CM_CURRENT` / :data:`CM_TARGET` → (F, 3) float64 world positions, where authored.
    anim : str or None
        Prim path of the bound SkelAnimation.
    meshes : list of dict
        The Skeleton's skinned meshes, deformed at every time code: ``path``, ``faces``
        (T, 3) int32 triangles and ``points`` (F, V, 3) float64 world positions (linear blend
        skinning of UsdSkel's joint influences and skinning transforms).
    """

    stage: object
    where: str
    skeleton: str
    joint_paths: tuple
    parents: np.ndarray
    tcps: float
    times: np.ndarray
    world: np.ndarray
    bind_world: np.ndarray
    up_axis: str
    meters_per_unit: float
    axes: np.ndarray = field(default_factory=lambda: np.eye(3))
    attrs: dict = field(default_factory=dict)
    custom: dict = field(default_factory=dict)
    cm: dict = field(default_factory=dict)
    anim: str | None = None
    meshes: list = field(default_factory=list)

    @property
    def joint_names(self) -> tuple:
        return tuple(j.rsplit("/", 1)[-1] for j in self.joint_paths)

    @cached_property
    def model_world(self) -> np.ndarray:
        """:attr:`world` with each joint frame in the model's axes too (our writers express
        joint frames in the file's axes), (F, J, 4, 4) float64: what a Motion's
        :meth:`~runner_usd.motion.Motion.world_matrices` gives."""
        if np.array_equal(self.axes, np.eye(3)):
            return self.world
        back = np.eye(4)
        back[:3, :3] = self.axes.T
        return self.world @ back

    @property
    def joint_roles(self) -> tuple:
        """The role of each joint (:data:`runner_usd.roles.ROLES`) from the body the file
        records (its ``joint_names``), or () when it records none or calls the joints by their
        roles."""
        body_attr = next(a.name for a in schema.CHARACTER_ATTRS if a.key == "body")
        try:
            by_role = json.loads(self.attrs.get(body_attr) or "{}").get("joint_names") or {}
        except (json.JSONDecodeError, AttributeError):
            return ()
        role_of = {n: r for r, n in by_role.items()}
        names = self.joint_names
        return tuple(role_of[n] for n in names) if all(n in role_of for n in names) else ()


def open_any(source):
    """``(stage, where)`` for a path (any USD format) or an already open stage.

    Raises
    ------
    InputError
        Missing, a folder, or not readable as USD (one line).
    """
    schema.register()  # RunnerGeneAPI must be known before the first stage opens
    if not isinstance(source, str | os.PathLike):
        return source, str(source.GetRootLayer().identifier)
    path = os.fspath(source)
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file")
    if os.path.isdir(path):
        raise InputError(f"{path}: is a folder, not a USD file")
    try:
        stage = Usd.Stage.Open(path, Usd.Stage.LoadAll)
    except Tf.ErrorException as e:
        first = [s.strip() for s in str(e).splitlines() if s.strip()]
        why = first[-1] if first else "unreadable"
        raise InputError(f"{path}: cannot be read as USD ({why[:200]})") from None
    if stage is None:
        raise InputError(f"{path}: cannot be read as USD")
    return stage, path


def find_skeleton(stage, where):
    dp = stage.GetDefaultPrim()
    roots = [dp] if dp and dp.IsValid() else []
    roots.append(stage.GetPseudoRoot())
    for root in roots:
        for prim in Usd.PrimRange(root):
            if prim.IsA(UsdSkel.Skeleton):
                return UsdSkel.Skeleton(prim)
    kinds = sorted({p.GetTypeName() or "(untyped)" for p in stage.Traverse()})
    found = ", ".join(kinds) if kinds else "no prims"
    raise InputError(f"{where}: no UsdSkel Skeleton prim (found {found}); allowed: a file with "
                     "a SkelRoot holding a Skeleton")


def skel_root(skel):
    p = skel.GetPrim().GetParent()
    while p and p.IsValid() and not p.IsPseudoRoot():
        if p.IsA(UsdSkel.Root):
            return p
        p = p.GetParent()
    return None


def default_times(stage, query) -> np.ndarray:
    """Every whole time code of the stage's range (or of the animation's samples)."""
    a, b = time_range(stage, query)
    return a + np.arange(int(round(b - a)) + 1, dtype=np.float64)


def time_range(stage, query) -> tuple[float, float]:
    """The stage's start and end time codes, else the first and last animation samples."""
    if stage.HasAuthoredTimeCodeRange():
        return float(stage.GetStartTimeCode()), float(stage.GetEndTimeCode())
    anim = query.GetAnimQuery()
    samples = list(anim.GetJointTransformTimeSamples()) if anim else []
    return (float(samples[0]), float(samples[-1])) if samples else (0.0, 0.0)


def to_model(up_axis: str, meters_per_unit: float) -> tuple[np.ndarray, np.ndarray]:
    """(4, 4) file → model change of basis C (axes and units), and the unit scale U⁻¹ that a
    transform is conjugated with: W becomes C·W·U⁻¹ (positions in model metres and axes, each
    joint's frame as the file authors it)."""
    r, s = _stage.basis("Z" if up_axis.upper() == "Z" else "Y", meters_per_unit)
    c = np.eye(4)
    c[:3, :3] = r.T / s  # basis() gives R, model → file; here R⁻¹, scaled to metres
    return c, np.diag([s, s, s, 1.0])


def read_skel(source, times: Callable | None = None, meshes: bool = True,
              cm: bool = True) -> Skel:
    """Evaluate the first Skeleton of a USD file at the time codes asked for.

    Parameters
    ----------
    source : str, os.PathLike or pxr.Usd.Stage
    times : callable, optional
        ``times(stage, skel_query, where) -> (F,) time codes``; default :func:`default_times`.
    meshes : bool
        Deform the skinned meshes too (what a render draws); False leaves :attr:`Skel.meshes`
        empty for readers of the joints alone (motion, retarget), whose time it would dominate.
    cm : bool
        Read the centre-of-mass series (:attr:`Skel.cm`); False leaves it empty.

    Raises
    ------
    InputError
        No Skeleton, an invalid one, a bad metersPerUnit, non-finite transforms or CM values.
    """
    stage, where = open_any(source)
    skel = find_skeleton(stage, where)
    root = skel_root(skel)
    cache = UsdSkel.Cache()
    if root is not None:
        cache.Populate(UsdSkel.Root(root), Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(skel)
    spath = skel.GetPrim().GetPath()
    if not query:
        raise InputError(f"{where}: {spath}: the Skeleton is not valid (check its joints, "
                         "bindTransforms and restTransforms)")
    order = tuple(str(j) for j in query.GetJointOrder())
    if not order:
        raise InputError(f"{where}: {spath}.joints: empty; a skeleton needs at least one joint")
    parents = np.array(query.GetTopology().GetParentIndices(), dtype=np.int64)
    t = np.asarray((times or (lambda s, q, w: default_times(s, q)))(stage, query, where),
                   dtype=np.float64)
    up = str(UsdGeom.GetStageUpAxis(stage))
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not math.isfinite(mpu) or mpu <= 0:
        raise InputError(f"{where}: metersPerUnit = {mpu!r}; allowed: a number > 0")
    conv, unconv = to_model(up, mpu)
    xf = UsdGeom.XformCache()
    J = len(order)
    world = np.empty((len(t), J, 4, 4))
    skel_world = np.empty((len(t), 4, 4))
    for i, tc in enumerate(t):  # over time codes: reading, not a hot path
        xf.SetTime(Usd.TimeCode(float(tc)))
        m = query.ComputeJointWorldTransforms(xf)
        if len(m) != J:
            raise InputError(f"{where}: {spath}: {len(m)} joint transforms at time {tc:g}, "
                             f"expected {J} (the joints array)")
        world[i] = np.asarray(m).transpose(0, 2, 1)  # Gf is row-vector: transpose
        skel_world[i] = np.asarray(xf.GetLocalToWorldTransform(skel.GetPrim())).T
    # positions in metres and the model's axes; rotations stay orthonormal
    if not (np.array_equal(conv, np.eye(4)) and np.array_equal(unconv, np.eye(4))):
        world = conv[None, None] @ world @ unconv  # (Y up in metres needs none)
    if not np.isfinite(world).all():
        f = int(np.argwhere(~np.isfinite(world).reshape(len(t), -1).all(1))[0, 0])
        raise InputError(f"{where}: {spath}: joint transforms at time {t[f]:g} are not "
                         "finite (NaN or inf in the animation)")
    bind = np.asarray(query.GetJointWorldBindTransforms()).reshape(-1, 4, 4).transpose(0, 2, 1)
    bind = conv[None] @ bind @ unconv
    meshes = _skinned_meshes(cache, root, skel, query, t, skel_world, conv) if meshes else []
    anim = query.GetAnimQuery()
    prims = [anim.GetPrim() if anim else None, skel.GetPrim(), root]
    attrs = _runner_attributes(prims)
    custom: dict = {}
    for prim in prims:
        if prim is not None and isinstance(prim.GetCustomDataByKey("runner"), dict):
            custom = {**prim.GetCustomDataByKey("runner"), **custom}
    series, cm = (CM_CURRENT, CM_TARGET) if cm else (), {}
    for name in series:
        v = _read_cm(prims, name, t, skel_world, conv)
        if v is not None:
            cm[name] = v
    return Skel(stage=stage, where=where, skeleton=str(spath), joint_paths=order,
                parents=parents, tcps=float(stage.GetTimeCodesPerSecond()), times=t,
                world=world, bind_world=bind, up_axis=up, meters_per_unit=mpu,
                axes=conv[:3, :3] / mpu, attrs=attrs,
                custom=custom, cm=cm, anim=str(anim.GetPrim().GetPath()) if anim else None,
                meshes=meshes)


def _triangles(counts, indices) -> np.ndarray:
    """Fan triangulation of a mesh's faces, (T, 3) int32."""
    tris, at = [], 0
    for c in counts:
        tris += [(indices[at], indices[at + k], indices[at + k + 1]) for k in range(1, c - 1)]
        at += c
    return np.array(tris, dtype=np.int32).reshape(-1, 3)


def _skinned_meshes(cache, root, skel, query, times, skel_world, conv) -> list[dict]:
    """Each skinned Mesh bound to ``skel``, deformed at ``times`` (linear blend skinning)."""
    if root is None:
        return []
    binding = cache.ComputeSkelBinding(UsdSkel.Root(root), skel, Usd.PrimDefaultPredicate)
    out = []
    for sq in (binding.GetSkinningTargets() if binding else []):
        prim = sq.GetPrim()
        if not prim.IsA(UsdGeom.Mesh) or not sq.HasJointInfluences():
            continue
        mesh = UsdGeom.Mesh(prim)
        pts = np.asarray(mesh.GetPointsAttr().Get() or [], dtype=np.float64)
        counts = mesh.GetFaceVertexCountsAttr().Get() or []
        faces = _triangles(list(counts), list(mesh.GetFaceVertexIndicesAttr().Get() or []))
        idx, wts = sq.ComputeJointInfluences()
        n = sq.GetNumInfluencesPerComponent()
        if len(pts) == 0 or idx is None or len(idx) != len(pts) * n:
            continue  # constant (rigid) influences are left to the mannequin
        idx = np.asarray(idx, dtype=np.int64).reshape(-1, n)
        wts = np.asarray(wts, dtype=np.float64).reshape(-1, n)
        geom = np.asarray(sq.GetGeomBindTransform()).T
        mapper = sq.GetJointMapper()
        ph = np.c_[pts, np.ones(len(pts))] @ geom.T  # (V, 4) in skeleton bind space
        frames = np.empty((len(times), len(pts), 3))
        for i, tc in enumerate(times):  # over time codes: reading, not a hot path
            xf = query.ComputeSkinningTransforms(Usd.TimeCode(float(tc)))
            if mapper and not mapper.IsIdentity():  # the mesh names its own joint order
                skinned = sq.ComputeSkinnedPoints(xf, mesh.GetPointsAttr().Get(), float(tc))
                p = np.c_[np.asarray(skinned, dtype=np.float64), np.ones(len(pts))]
            else:
                s = np.asarray(xf).transpose(0, 2, 1)  # (J, 4, 4), column vectors
                p = np.zeros((len(pts), 4))
                for k in range(n):  # linear blend skinning, influence by influence
                    p += wts[:, k, None] * np.einsum("vab,vb->va", s[idx[:, k]], ph)
            frames[i] = (p @ (conv @ skel_world[i]).T)[:, :3]
        out.append({"path": str(prim.GetPath()), "faces": faces, "points": frames})
    return out


def _runner_attributes(prims) -> dict:
    out = {}
    for prim in prims:
        if prim is None:
            continue
        for attr in prim.GetAttributes():
            name = attr.GetName()
            if name.startswith("runner:") and name not in out and attr.HasAuthoredValue():
                v = attr.Get()
                if v is None:
                    continue
                if hasattr(v, "__len__") and not isinstance(v, str):
                    v = [float(x) if isinstance(x, float) else x for x in v]
                out[name] = v
    return out


def _read_cm(prims, name, times, skel_world, conv):
    for prim in prims:
        if prim is None:
            continue
        attr = prim.GetAttribute(name)
        if not attr or not attr.HasAuthoredValue():
            continue
        out = np.ones((len(times), 4))
        for i, t in enumerate(times):
            v = attr.Get(t)
            if v is None or len(v) != 3:
                raise InputError(f"{prim.GetPath()}.{name}: expected a 3-vector at time "
                                 f"{t:g}, got {v!r}")
            out[i, :3] = v
        out = np.einsum("ab,fbc,fc->fa", conv, skel_world, out)[:, :3]
        if not np.isfinite(out).all():
            raise InputError(f"{prim.GetPath()}.{name}: NaN or infinite values; allowed: "
                             "finite numbers")
        return out
    return None
