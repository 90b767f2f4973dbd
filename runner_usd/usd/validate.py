"""Checks of a USD animation file: usd-core's validators plus runner_usd's animation checks.

usd-core's UsdValidation validators check structure and metadata but none looks at animation
data (wrong joint lists, short arrays or missing scales all pass; without resolvable ``scales``
a UsdSkel query silently gives the rest pose). :func:`validate` adds those checks, one
:class:`Problem` per defect, aggregated so that a bad attribute gives one line, not one per frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import Sdf, UsdGeom, UsdSkel, UsdUtils, UsdValidation

from ..errors import RunnerError
from . import stage as _stage
from .gene_asset import read_gene_asset
from .schema import SCHEMA_NAME

__all__ = ["Problem", "validate", "usd_validators", "animation_checks", "UNIT_TOLERANCE"]

UNIT_TOLERANCE = 1e-3  # allowed | |q| - 1 | of stored (float32 / half) quaternions


@dataclass(frozen=True)
class Problem:
    """One defect.

    Attributes
    ----------
    check : str
        Which check found it (a usd-core validator name or ``runner:<check>``).
    site : str
        The prim or property path (``/`` for the stage).
    message : str
    """

    check: str
    site: str
    message: str

    def line(self, path) -> str:
        return f"{path}: {self.site}: {self.message} [{self.check}]"

    def as_dict(self) -> dict:
        return {"check": self.check, "site": self.site, "message": self.message}


def validate(path, usd: bool = True) -> list[Problem]:
    """All problems of the file at ``path`` (empty list: valid).

    Raises
    ------
    InputError
        The file is missing or not readable USD.
    """
    delegate = UsdUtils.CoalescingDiagnosticDelegate()
    st = _stage.open_stage(path)
    problems = [Problem("usd:diagnostic", "/", " ".join(str(d.commentary).split()))
                for d in delegate.TakeUncoalescedDiagnostics()]
    if usd:
        problems += usd_validators(st)
    problems += animation_checks(st)
    return problems


def usd_validators(st) -> list[Problem]:
    """Run every validator usd-core has registered (``GetOrLoadAllValidators``)."""
    reg = UsdValidation.ValidationRegistry()
    ctx = UsdValidation.ValidationContext(reg.GetOrLoadAllValidators())
    out = []
    for e in ctx.Validate(st):
        sites = [str(s.GetProperty().GetPath() if s.IsProperty() else s.GetPrim().GetPath())
                 for s in e.GetSites() if s.IsValid() and (s.IsProperty() or s.IsPrim())]
        sites = sites or ["/"]
        out.append(Problem(str(e.GetName()), sites[0], " ".join(e.GetMessage().split())))
    return out


def _finite(v) -> bool:
    return bool(np.isfinite(np.asarray(v, dtype=np.float64)).all())


def animation_checks(st) -> list[Problem]:
    """runner_usd's own checks of skeletons and their animations.

    Stage metadata (fps, time range), skeleton joint paths and transform counts, the animation's
    joint list against its skeleton's, translations/rotations/scales present at every frame
    with one entry per joint, unit quaternions in one hemisphere from frame to frame (and across
    the loop seam of looped clips), no NaN or infinity, skinning indices in range.
    """
    out: list[Problem] = []

    def bad(check, site, msg):
        out.append(Problem(f"runner:{check}", str(site), msg))

    tcps, fps = st.GetTimeCodesPerSecond(), st.GetFramesPerSecond()
    if tcps != fps:
        bad("timing", "/", f"timeCodesPerSecond = {tcps:g} but framesPerSecond = {fps:g}; "
                           "allowed: equal (time codes are frames)")
    start, end = st.GetStartTimeCode(), st.GetEndTimeCode()
    skels = [p for p in st.Traverse() if p.IsA(UsdSkel.Skeleton)]
    roots = [p for p in st.Traverse() if p.IsA(UsdSkel.Root)]
    if not skels and (roots or any(p.IsA(UsdSkel.Animation) for p in st.Traverse())):
        bad("skeleton", "/", "no Skeleton prim; allowed: one Skeleton under one SkelRoot")
    if not skels and not roots:
        _check_gene_asset(st, bad)
    if len(roots) > 1:
        bad("skelroot", "/", f"{len(roots)} SkelRoot prims; allowed: one per clip file")
    for r in roots:
        xf = UsdGeom.Xformable(r)
        times = xf.GetTimeSamples() or [start]
        if not all(_finite(xf.ComputeLocalToWorldTransform(t)) for t in times):
            bad("finite", r.GetPath(), "transform has NaN or infinite values")
    for sp in skels:
        skel = UsdSkel.Skeleton(sp)
        joints = list(skel.GetJointsAttr().Get() or [])
        if not joints:
            bad("joints", skel.GetJointsAttr().GetPath(), "no joints authored")
            continue
        _check_joint_paths(joints, skel.GetJointsAttr().GetPath(), bad)
        J = len(joints)
        for a in (skel.GetBindTransformsAttr(), skel.GetRestTransformsAttr()):
            v = a.Get()
            if v is None or len(v) != J:
                n = "none" if v is None else len(v)
                bad("lengths", a.GetPath(), f"{n} transforms for {J} joints; allowed: {J}")
            elif not _finite(v):
                bad("finite", a.GetPath(), "NaN or infinite values")
        src = UsdSkel.BindingAPI(sp).GetAnimationSourceRel()
        targets = src.GetTargets() if src else []
        if not targets:
            bad("binding", sp.GetPath(), "no skel:animationSource; allowed: a SkelAnimation")
            continue
        ap = st.GetPrimAtPath(targets[0])
        if not ap or not ap.IsA(UsdSkel.Animation):
            bad("binding", src.GetPath(), f"target {targets[0]} is not a SkelAnimation")
            continue
        _check_animation(UsdSkel.Animation(ap), joints, start, end, bad)
    for p in st.Traverse():
        if p.IsA(UsdGeom.Mesh) and p.HasAPI(UsdSkel.BindingAPI):
            _check_skinning(p, st, bad)
    return out


def _check_gene_asset(st, bad) -> None:
    """A file without a skeleton is checked as a gene asset when it carries RunnerGeneAPI."""
    layer = st.GetRootLayer()
    if SCHEMA_NAME not in str(layer.ExportToString()):
        return
    try:
        read_gene_asset(layer.realPath)
    except RunnerError as e:
        bad("gene", "/", str(e).split(": ", 1)[-1])


def _check_joint_paths(joints, site, bad) -> None:
    seen = set()
    for j in joints:
        path = Sdf.Path(str(j)) if Sdf.Path.IsValidPathString(str(j)) else None
        if path is None or path.IsAbsolutePath() or not path.IsPrimPath():
            bad("joints", site, f"joint {str(j)!r} is not a relative path of identifiers "
                                "(allowed e.g. 'pelvis/spine')")
            return
        parent = str(path.GetParentPath())
        if parent not in (".", "") and parent not in seen:
            bad("joints", site, f"joint {str(j)!r} comes before its parent {parent!r}")
            return
        seen.add(str(j))


def _check_animation(anim, skel_joints, start, end, bad) -> None:
    prim = anim.GetPrim()
    ajoints = list(anim.GetJointsAttr().Get() or [])
    if ajoints != list(skel_joints):
        k = next((i for i, (a, b) in enumerate(zip(ajoints, skel_joints, strict=False))
                  if a != b), min(len(ajoints), len(skel_joints)))
        mine = repr(str(ajoints[k])) if k < len(ajoints) else "nothing"
        theirs = repr(str(skel_joints[k])) if k < len(skel_joints) else "nothing"
        bad("joints", anim.GetJointsAttr().GetPath(),
            f"joint list differs from the skeleton's at index {k} ({mine} vs {theirs}; "
            f"{len(ajoints)} vs {len(skel_joints)} joints); allowed: the skeleton's list, "
            "identical (several importers require it)")
    J = len(ajoints)
    info = prim.GetCustomDataByKey("runner") or {}
    sample_sets = {}
    for name, attr in (("translations", anim.GetTranslationsAttr()),
                       ("rotations", anim.GetRotationsAttr()), ("scales", anim.GetScalesAttr())):
        if not attr or not attr.HasValue():
            extra = (" (without scales UsdSkel ignores the animation: rest pose)"
                     if name == "scales" else "")
            bad("resolve", attr.GetPath() if attr else prim.GetPath(),
                f"{name} has no value{extra}; allowed: values at every frame")
            continue
        # value clips add a sample just before each jump (t - 5e-9): one frame, not two
        times = sorted({round(t, 6) for t in attr.GetTimeSamples()})
        sample_sets[name] = times
        if times and (times[0] != start or times[-1] != end):
            bad("timerange", attr.GetPath(),
                f"samples cover [{times[0]:g}, {times[-1]:g}] but the stage range is "
                f"[{start:g}, {end:g}]; allowed: the same range")
        if times and len(times) != int(round(end - start)) + 1:
            bad("timerange", attr.GetPath(),
                f"{len(times)} samples for {int(round(end - start)) + 1} frames "
                f"[{start:g}, {end:g}]; allowed: one sample per frame")
        values = [attr.Get(t) for t in times] if times else [attr.Get()]  # a default only
        _check_values(name, attr.GetPath(), values, times, J, ajoints, bool(info.get("looped")),
                      bad)
    if len({tuple(v) for v in sample_sets.values()}) > 1:
        bad("timerange", prim.GetPath(),
            "translations, rotations and scales are sampled at different times; allowed: all "
            "three at every frame")


def _check_values(name, site, values, times, J, joints, looped, bad) -> None:
    lengths = {len(v) if v is not None else -1 for v in values}
    if lengths != {J}:
        wrong = sorted(lengths - {J})
        bad("lengths", site, f"{name} arrays of length {wrong} for {J} joints; allowed: {J}")
        return
    a = np.array([np.array(v, dtype=np.float64) for v in values])  # (T, J, 3 or 4)
    if not np.isfinite(a).all():
        t, j = np.argwhere(~np.isfinite(a).all(axis=-1))[0]
        when = f"time {times[t]:g}" if times else "default"
        bad("finite", site, f"{name} has NaN or infinite values (first at {when}, joint "
                            f"{joints[j]!r}); allowed: finite numbers")
        return
    if name != "rotations":
        return
    norm = np.linalg.norm(a, axis=-1)
    if np.abs(norm - 1).max() > UNIT_TOLERANCE:
        t, j = np.unravel_index(np.argmax(np.abs(norm - 1)), norm.shape)
        bad("unit", site, f"quaternion |q| = {norm[t, j]:.6g} at time {times[t]:g}, joint "
                          f"{joints[j]!r}; allowed: 1 ± {UNIT_TOLERANCE:g}")
    if len(a) > 1:
        dots = np.sum(a[1:] * a[:-1], axis=-1)  # (T-1, J)
        if (dots < 0).any():
            t, j = np.argwhere(dots < 0)[0]
            n = int((dots < 0).sum())
            bad("hemisphere", site, f"{n} quaternion sign flip(s) between successive samples "
                                    f"(first joint {joints[j]!r}, times {times[t]:g} -> "
                                    f"{times[t + 1]:g}); allowed: dot(q[t], q[t+1]) >= 0")
        if looped and (np.sum(a[0] * a[-1], axis=-1) < 0).any():
            j = int(np.argmax(np.sum(a[0] * a[-1], axis=-1) < 0))
            bad("hemisphere", site, f"joint {joints[j]!r} flips hemisphere across the loop seam "
                                    "(first vs last sample); allowed: dot >= 0")


def _check_skinning(p, st, bad) -> None:
    b = UsdSkel.BindingAPI(p)
    rel = b.GetSkeletonRel()
    targets = rel.GetTargets() if rel else []
    skel = st.GetPrimAtPath(targets[0]) if targets else None
    if not skel or not skel.IsA(UsdSkel.Skeleton):
        bad("skinning", p.GetPath(), "skel:skeleton does not target a Skeleton")
        return
    J = len(UsdSkel.Skeleton(skel).GetJointsAttr().Get() or [])
    ji, jw = b.GetJointIndicesPrimvar(), b.GetJointWeightsPrimvar()
    if not ji or not ji.HasValue() or not jw or not jw.HasValue():
        bad("skinning", p.GetPath(), "jointIndices/jointWeights missing; allowed: both")
        return
    idx = np.array(ji.Get())
    w = np.array(jw.Get())
    n_pts = len(UsdGeom.Mesh(p).GetPointsAttr().Get() or [])
    size = ji.GetElementSize()
    if len(idx) != len(w) or (ji.GetInterpolation() == "vertex" and len(idx) != n_pts * size):
        bad("skinning", ji.GetAttr().GetPath(),
            f"{len(idx)} indices, {len(w)} weights for {n_pts} points x {size}; allowed: equal")
    if len(idx) and (idx.min() < 0 or idx.max() >= J):
        bad("skinning", ji.GetAttr().GetPath(),
            f"joint index {int(idx.max() if idx.max() >= J else idx.min())} out of range; "
            f"allowed: [0, {J - 1}]")
    if not np.isfinite(w).all():
        bad("finite", jw.GetAttr().GetPath(), "NaN or infinite weights")
