"""Retargeting: a runner_usd clip onto a studio's own UsdSkel rig.

The output is a small layer that *references* the rig file (never modifying it) and adds a
SkelAnimation for the rig's own Skeleton, bound through ``skel:animationSource``: every joint of
the rig in its order, the rig's upAxis and metersPerUnit, the clip's frame rate.

How a frame is made, all in the model's convention (metres, Y up):

* **Rotations in world space, relative to each rest pose.** For a mapped joint, the source
  joint's world rotation at the frame (relative to our rest pose, whose frames are the world's)
  is applied to the rig joint's rest world rotation, after a rest alignment that turns the rig's
  rest bone (joint → the joint of the next role down the chain) onto ours. So a T-pose, an
  A-pose and any joint-axis convention all give the same motion.
* **Unmapped joints** (twists, fingers, face, props) keep their rest local transform.
* **Root motion** scales with the legs: the pelvis follows our pelvis times the ratio of the
  rig's hip height to ours (a root joint on the ground above it travels forward with it), and
  every other joint keeps its rest local translation (bone lengths unchanged).
* **Feet pinned.** Each ankle's target is our ankle scaled the same way (so a planted foot stays
  planted); an analytic two-bone IK on hip–knee–ankle reaches it, the knee bending in the plane
  the retargeted pose puts it in, and the foot keeps the orientation the source gives it.
* Quaternions are made hemisphere-continuous over the frames; a loop stays a loop.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from pxr import Sdf, UsdGeom, UsdSkel, Vt

from ..character import ANKLE_SHARE, HIP_HEIGHT
from ..errors import InputError
from ..rotation import hemisphere_align, matrix_to_quat
from . import bonemap, schema
from . import stage as _stage
from .animation import author_samples
from .rig import Rig, read_rig
from .skel_read import read_skel, to_model

__all__ = ["retarget_world", "write_retarget", "retarget_file", "rig_body", "CHAIN"]

# role -> the role down the chain whose joint gives the bone's direction
CHAIN = {"pelvis": "spine", "spine": "neck", "neck": "head", "l_shoulder": "l_elbow",
         "l_elbow": "l_wrist", "r_shoulder": "r_elbow", "r_elbow": "r_wrist", "l_hip": "l_knee",
         "l_knee": "l_ankle", "l_ankle": "l_toe", "r_hip": "r_knee", "r_knee": "r_ankle",
         "r_ankle": "r_toe"}


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking direction a onto direction b, (..., 3, 3)."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    v = np.cross(a, b)
    c = np.sum(a * b, axis=-1)
    k = np.zeros(v.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    f = 1.0 / np.maximum(1.0 + c, 1e-12)
    return np.eye(3) + k + (k @ k) * f[..., None, None]


def retarget_world(src_w: np.ndarray, src_rest: np.ndarray, roles, rig: Rig,
                   mapping: dict[str, int]) -> dict:
    """Retarget source world transforms onto a rig: the whole transfer.

    Only what moves is computed per frame: world transforms of the mapped joints and the
    joints above them. Every other joint keeps its rest local transform, and so do all local
    translations but the pelvis's and a root's above it (the IK turns whole subtrees rigidly,
    which leaves the locals inside them unchanged).

    Parameters
    ----------
    src_w : (F, Js, 4, 4) float64
        The source's joint world transforms, model convention (metres, Y up; joint frames the
        world's at rest, as in our files: :attr:`runner_usd.usd.skel_read.Skel.model_world`).
    src_rest : (Js, 3) float64
        The source joints' rest world positions, m.
    roles : sequence of str, length Js
        Each source joint's role (:data:`runner_usd.roles.ROLES`).
    rig, mapping
        The rig and its checked bone map (role -> rig joint index).

    Returns
    -------
    dict
        ``rotations`` (F, J, 4) float32 x y z w and ``translations`` (F, J, 3) float32 local,
        in the rig file's units and frames; ``scale`` (rig hip height / ours).
    """
    F = len(src_w)
    src_ix = {r: i for i, r in enumerate(roles)}  # role -> source joint
    J = len(rig.joint_names)
    par = rig.parents
    up = np.maximum(par, 0)
    bind_r, bind_p = rig.bind_world[:, :3, :3], rig.bind_world[:, :3, 3]
    # rest alignment: the rig's rest bone onto ours, per mapped role (identity at chain ends)
    align = {}
    for role, j in mapping.items():
        child = CHAIN.get(role)
        if child in mapping and role in src_ix and child in src_ix:
            align[role] = _align(bind_p[mapping[child]] - bind_p[j],
                                 src_rest[src_ix[child]] - src_rest[src_ix[role]])
    for role in mapping:  # chain ends turn with the bone above them
        if role not in align:
            align[role] = align.get(bonemap.PARENT_ROLE.get(role), np.eye(3))
    by_joint = {j: role for role, j in mapping.items() if role in src_ix}
    rest_r = np.linalg.solve(bind_r[up], bind_r)  # rest local rotations, rig frames
    rest_r[par < 0] = bind_r[par < 0]
    rest_t = np.einsum("jba,jb->ja", bind_r[up], bind_p - bind_p[up])
    rest_t[par < 0] = bind_p[par < 0]
    pelvis = mapping["pelvis"]
    k = float(bind_p[pelvis, 1] / src_rest[src_ix["pelvis"], 1])
    travel = k * src_w[:, src_ix["pelvis"], :3, 3]
    above_pelvis, a = [], int(par[pelvis])
    while a >= 0:
        above_pelvis.append(a)
        a = int(par[a])
    moving = set()  # the mapped joints and every joint above one
    for j in by_joint:
        while j >= 0 and j not in moving:
            moving.add(j)
            j = int(par[j])
    R: dict[int, np.ndarray] = {}  # world rotations (F, 3, 3) and positions (F, 3), model axes
    P: dict[int, np.ndarray] = {}
    for j in sorted(moving):  # parents first
        p = int(par[j])
        if j in by_joint:
            role = by_joint[j]
            R[j] = src_w[:, src_ix[role], :3, :3] @ (align[role] @ bind_r[j])
        else:
            R[j] = R[p] @ rest_r[j] if p >= 0 else np.broadcast_to(rest_r[j], (F, 3, 3))
        if j == pelvis:
            P[j] = travel
        elif p >= 0:
            P[j] = P[p] + R[p] @ rest_t[j]
        else:
            P[j] = np.broadcast_to(rest_t[j], (F, 3)).copy()
            if j in above_pelvis:  # a ground root carries the travel, as engines expect
                P[j][:, 0] = travel[:, 0]
    # the feet: each leg turned rigidly so that the ankle lands where ours does
    kids = _children(par, moving)
    for side in ("l", "r"):
        h, kn, an = (mapping.get(f"{side}_{n}") for n in ("hip", "knee", "ankle"))
        _two_bone(R, P, kids, h, kn, an, k * src_w[:, src_ix[f"{side}_ankle"], :3, 3])
    c, _ = to_model(rig.up_axis, rig.meters_per_unit)
    axes, s = c[:3, :3] / rig.meters_per_unit, 1.0 / rig.meters_per_unit  # R⁻¹, file units/m
    roots = par < 0  # a root's transform is in skeleton space: back to the file's axes
    # at rest everywhere, then the joints that move
    rest_file = rest_r.copy()
    rest_file[roots] = axes.T @ rest_r[roots]
    q = np.empty((F, J, 4), np.float32)
    q[:] = matrix_to_quat(rest_file).astype(np.float32)
    t = np.empty((F, J, 3), np.float32)
    t_rest = rest_t.copy()
    t_rest[roots] = rest_t[roots] @ axes  # axes.T @ t, row-wise
    t[:] = (t_rest * s).astype(np.float32)
    cols = sorted(by_joint)
    local = np.empty((F, len(cols), 3, 3))
    for n, j in enumerate(cols):
        p = int(par[j])
        local[:, n] = R[j] if p < 0 else np.swapaxes(R[p], -1, -2) @ R[j]
        if p < 0:
            local[:, n] = axes.T @ local[:, n]
    q[:, cols] = hemisphere_align(matrix_to_quat(local), axis=0)
    for j in [pelvis, *above_pelvis]:
        p = int(par[j])
        tl = P[j] if p < 0 else np.einsum("fba,fb->fa", R[p], P[j] - P[p])
        t[:, j] = (tl @ axes if p < 0 else tl) * s
    return {"rotations": q, "translations": t, "scale": k}


def _children(parents, keep) -> dict[int, list[int]]:
    """Each kept joint's kept descendants, itself first (parents precede children)."""
    out: dict[int, list[int]] = {j: [j] for j in keep}
    for j in sorted(keep, reverse=True):
        p = int(parents[j])
        while p >= 0:
            if p in out:
                out[p].extend(out[j])
                break
            p = int(parents[p])
    return out


def _two_bone(R, P, subtree, hip, knee, ankle, target) -> None:
    """Analytic two-bone IK in place: turn the hip's and the knee's subtrees rigidly so that the
    ankle reaches ``target`` (F, 3), keeping the knee's bending plane and the foot's world
    orientation."""
    if hip is None or knee is None or ankle is None:
        return
    foot = R[ankle].copy()
    H, K, A = P[hip], P[knee], P[ankle]
    a = np.linalg.norm(K - H, axis=-1)
    b = np.linalg.norm(A - K, axis=-1)
    d_vec = target - H
    d = np.clip(np.linalg.norm(d_vec, axis=-1), np.abs(a - b) + 1e-6, a + b - 1e-6)
    u = d_vec / np.linalg.norm(d_vec, axis=-1, keepdims=True)
    side = (K - H) - np.sum((K - H) * u, axis=-1, keepdims=True) * u  # the bending plane
    n = np.linalg.norm(side, axis=-1, keepdims=True)
    fallback = np.cross(u, [[0.0, 0.0, 1.0]])  # a straight leg: bend forward
    side = np.where(n > 1e-9, side / np.maximum(n, 1e-12), fallback)
    cos_h = np.clip((a * a + d * d - b * b) / (2 * a * d), -1.0, 1.0)
    K_new = H + a[:, None] * (cos_h[:, None] * u + np.sqrt(1 - cos_h * cos_h)[:, None] * side)
    _turn(R, P, subtree[hip], H.copy(), _align(K - H, K_new - H))
    K2, A2 = P[knee], P[ankle]
    T2 = K2 + b[:, None] * (target - K2) / np.linalg.norm(target - K2, axis=-1, keepdims=True)
    _turn(R, P, subtree[knee], K2.copy(), _align(A2 - K2, T2 - K2))
    Q = foot @ np.swapaxes(R[ankle], -1, -2)  # restore the foot's orientation
    _turn(R, P, subtree[ankle], P[ankle].copy(), Q)


def _turn(R, P, joints, pivot, Q) -> None:
    for j in joints:
        R[j] = Q @ R[j]
        P[j] = pivot + np.einsum("fab,fb->fa", Q, P[j] - pivot)


def write_retarget(result: dict, rig: Rig, out, *, fps: float, force: bool = False,
                   source: str = "", runner_values: dict | None = None) -> Path:
    """Write the retargeted animation as a layer over the rig (referenced, not modified).

    ``runner_values``: the source's RunnerGeneAPI values (genes, β, scores, provenance, body)
    to carry over onto the new SkelAnimation, so the clip keeps what made it.
    """
    out = _stage.check_output(out, force)
    stage, layer = _stage.new_stage()
    root_path = Sdf.Path("/" + rig.default_prim)
    root = stage.OverridePrim(root_path)
    ref = os.path.relpath(rig.path.resolve(), Path(out).resolve().parent)
    skel_path = root_path.AppendPath(rig.skeleton)
    anim_path = root_path.AppendChild("RunnerRetarget")
    anim = UsdSkel.Animation.Define(stage, anim_path)
    anim.CreateJointsAttr(Vt.TokenArray(list(rig.joint_paths)))
    F, J = result["rotations"].shape[:2]
    anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()
    author_samples(layer, anim_path, F, result["translations"], result["rotations"],
                   np.ones((F, J, 3), np.float16))  # our writer's samples, the same way
    if runner_values:
        schema.apply(anim.GetPrim(), dict(sorted(runner_values.items())))
    skel = stage.OverridePrim(skel_path)
    UsdSkel.BindingAPI.Apply(skel).CreateAnimationSourceRel().SetTargets([anim_path])
    anim.GetPrim().SetCustomDataByKey("runner:retarget", {
        "source": os.path.basename(source), "rig": Path(ref).as_posix(),
        "rootScale": float(result["scale"])})
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(F - 1)
    stage.SetTimeCodesPerSecond(float(fps))
    stage.SetFramesPerSecond(float(fps))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if rig.up_axis == "Z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, rig.meters_per_unit)
    stage.SetDefaultPrim(root)
    del stage, root, anim, skel  # the reference goes in last, on the layer alone: an in-memory
    # stage would try to compose it relative to itself and warn that it cannot find the rig
    layer.GetPrimAtPath(root_path).referenceList.Prepend(Sdf.Reference(Path(ref).as_posix()))
    return _stage.export(layer, out, force=force)


def retarget_file(clip, rig_path, out, *, mapping: dict | None = None, where: str = "",
                  force: bool = False, timings: dict | None = None) -> dict:
    """Retarget a clip file onto a rig file and write the layer: the whole command, once.

    The clip is read once (its motion and its RunnerGeneAPI values, which the layer carries);
    ``mapping`` is a bone map (default: mapped by name), checked against the rig (one line on
    a bad one, before anything is written).

    ``timings``: a dict that receives the seconds of each step (``read``, ``map_ik``,
    ``write``), for the benchmark.

    Returns
    -------
    dict
        ``out`` (Path), ``rig``, ``mapping``, ``report`` (:func:`bonemap.auto_map`'s),
        ``frames``, ``joints``, ``root_scale``.
    """
    clock = time.perf_counter()
    _stage.check_output(out, force)
    rig = read_rig(rig_path)
    if mapping is None:
        mapping, report = bonemap.auto_map(rig.joint_names)
        where = where or f"{rig_path}: automatic bone map"
    else:
        report = {"mapped": dict(mapping), "ambiguous": {},
                  "unmapped": [r for r in bonemap.ROLES if r not in mapping]}
    index = bonemap.check(mapping, rig.joint_names, rig.parents, where or "bone map")
    sk = read_skel(_stage.open_stage(clip), meshes=False, cm=False)
    if sk.anim is None:
        raise InputError(f"{clip}: {sk.skeleton}: no bound SkelAnimation")
    names = {a.name for a in schema.ATTRIBUTES}
    carried = {k: v for k, v in sk.attrs.items() if k in names}
    steps = [time.perf_counter()]
    result = retarget_world(sk.model_world, sk.bind_world[:, :3, 3],
                            sk.joint_roles or sk.joint_names, rig, index)
    steps.append(time.perf_counter())
    path = write_retarget(result, rig, out, fps=sk.tcps, force=force, source=str(clip),
                          runner_values=carried)
    steps.append(time.perf_counter())
    if timings is not None:
        timings.update(read=steps[0] - clock, map_ik=steps[1] - steps[0],
                       write=steps[2] - steps[1])
    return {"out": path, "rig": rig, "mapping": mapping, "report": report,
            "frames": len(sk.times), "joints": len(rig.joint_names),
            "root_scale": float(result["scale"])}


def rig_body(path, mapping: dict | None = None, mass: float = 70.0) -> dict:
    """A body table (the keys of :mod:`runner_usd.bodies`) with a rig's leg proportions.

    The hip height (the pelvis joint's bind height) sets the stature by Winter's proportion
    (:data:`runner_usd.character.HIP_HEIGHT`); thigh, shank and foot lengths are the rig's own
    (hip–knee, knee–ankle and, with toes mapped, ankle–toe bind distances, averaged over the
    sides); the rest follows Winter's (2009) tables. ``mapping``: a bone map (default: mapped
    automatically by name). :func:`runner_usd.bodies.resolve` turns it into a Character.
    """
    rig = read_rig(path)
    if mapping is None:
        mapping, _ = bonemap.auto_map(rig.joint_names)
    ix = bonemap.check(mapping, rig.joint_names, rig.parents, f"{path}: bone map")
    p = rig.bind_world[:, :3, 3]

    def length(a, b):
        return float(np.mean([np.linalg.norm(p[ix[f"{s}_{b}"]] - p[ix[f"{s}_{a}"]])
                              for s in ("l", "r")]))

    segments = {"thigh": length("hip", "knee"), "shank": length("knee", "ankle")}
    if "l_toe" in ix and "r_toe" in ix:
        toe = np.mean([np.linalg.norm((p[ix[f"{s}_toe"]] - p[ix[f"{s}_ankle"]])[[0, 2]])
                       for s in ("l", "r")])
        segments["foot"] = float(toe / (1 - ANKLE_SHARE))
    height = float(p[ix["pelvis"], 1] / HIP_HEIGHT)
    return {"name": Path(path).stem, "height": min(max(height, 0.5), 3.5), "mass": float(mass),
            "segments": segments}
