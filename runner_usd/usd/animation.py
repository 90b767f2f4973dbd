"""A Motion as a UsdSkel animation file, and back.

Layout of a written file (``/Runner`` is the defaultPrim)::

    def SkelRoot "Runner" (kind = "component")    xformOp:translate: forward travel (root motion)
        def Skeleton "Skel" (SkelBindingAPI)       joints, bindTransforms, restTransforms,
                                                   runner:cm:current/target at every frame,
            def SkelAnimation "Anim"               skel:animationSource -> Anim
                (RunnerGeneAPI)                    translations, rotations, scales at every frame,
                                                   the gene, beta, scores; gait metrics in
                                                   customData["runner"]
        def Mesh "Body" (SkelBindingAPI)           capsules per bone, rigidly skinned

Time codes are frame numbers 0 … F−1; timeCodesPerSecond = framesPerSecond = the Motion's fps.
Provenance goes in the layer's customLayerData["runner"].

Centre of mass: the Skeleton also carries two plain *custom* attributes (not part of
RunnerGeneAPI, so any tool reads them without the schema plugin), time-sampled at every frame:

    custom double3 runner:cm:current    the current CM of eq 10 (the posed segments' masses)
    custom double3 runner:cm:target     the target CM of eq 9 (on the ground)

Both are in the Skeleton's space, in the file's units and up axis, like the joint translations:
with travelling root motion they exclude the SkelRoot's travel (world CM = Skeleton's world
transform · value), and in place they are the in-place CM. Double precision, because the CM
error of a balanced runner is millimetres. The review's Figure 13 plot reads them. They sit on
the Skeleton rather than on the SkelAnimation because the prim with RunnerGeneAPI is read
strictly (:func:`runner_usd.usd.gene_asset.read_gene_asset` rejects unknown ``runner:``
attributes there, and replay and inspect read animation files that way); :data:`CM_PRIM`
names the prim. The looping run clips the Skeleton's subtree, so it carries them too.

Root motion: *travel* (default) puts the cycle's average forward velocity on the SkelRoot's
``xformOp:translate`` (double precision, so long runs keep their accuracy) and leaves the pelvis
with the in-place residual; *in_place* omits the travel and stores the average velocity in
customData for game engines. Either way the joint world transforms (SkelRoot included) equal the
Motion's forward kinematics, converted to the file's up axis and units.

Writing is fast because the per-frame arrays go from numpy into ``Vt.*Array.FromNumpy`` and
straight into the layer with ``Sdf.Layer.SetTimeSample`` inside one ``Sdf.ChangeBlock``. The
travel is linear in time, so it is two samples (frame 0 and the last frame).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

from .. import genes as _genes
from ..errors import InputError, ParameterError
from ..motion import Motion
from ..rotation import hemisphere_align, matrix_to_quat, quat_multiply
from . import schema
from . import stage as _stage
from .skel_read import CM_CURRENT, CM_TARGET, read_skel

__all__ = ["ROOT", "SKEL", "ANIM", "BODY", "ROOT_MOTIONS", "CM_CURRENT", "CM_TARGET", "CM_PRIM",
           "joint_paths", "build_layer", "write_animation", "read_animation", "motion_of",
           "in_place", "custom_value", "file_arrays", "author_samples", "AUTHORING"]

ROOT, SKEL, ANIM, BODY = "Runner", "Skel", "Anim", "Body"  # prim names
ROOT_MOTIONS = ("travel", "in_place")
# Per-frame centre of mass: custom double3 on the Skeleton (CM_PRIM), Skeleton space, file units.
CM_PRIM = SKEL
_CM_DOC = {
    CM_CURRENT: "Current centre of mass (eq 10) per frame, in the Skeleton's space and the "
                "stage's units and up axis (world = SkelRoot transform x value).",
    CM_TARGET: "Target centre of mass (eq 9, on the ground) per frame, in the Skeleton's space "
               "and the stage's units and up axis (world = SkelRoot transform x value).",
}

# Capsule radius per bone, named by its distal joint, m for a 1.75 m body (scaled with the body).
_RADIUS = {
    "spine": 0.11, "neck": 0.13, "head": 0.09, "l_shoulder": 0.045, "r_shoulder": 0.045,
    "l_elbow": 0.045, "r_elbow": 0.045, "l_wrist": 0.038, "r_wrist": 0.038,
    "l_hip": 0.07, "r_hip": 0.07, "l_knee": 0.07, "r_knee": 0.07, "l_ankle": 0.05,
    "r_ankle": 0.05, "l_toe": 0.04, "r_toe": 0.04,
}
_REF_HEIGHT = 1.75  # m, the default character's rest height (toe to head top)
_AROUND, _RINGS = 10, 3  # capsule resolution: segments around, rings per hemisphere


def joint_paths(names, parents) -> list[str]:
    """UsdSkel joint paths relative to the skeleton, e.g. ``pelvis/spine/neck``."""
    out: list[str] = []
    for j, (n, p) in enumerate(zip(names, parents, strict=True)):
        if not Sdf.Path.IsValidIdentifier(n):
            raise ParameterError("joint_names", n, "valid USD identifiers ([A-Za-z_][A-Za-z0-9_]*)")
        if p >= j:
            raise ParameterError("parents", list(parents), "each parent listed before its child")
        out.append(n if p < 0 else f"{out[p]}/{n}")
    return out


def _check_motion(m: Motion) -> None:
    F, J = m.num_frames, m.num_joints
    shapes = {"times": (F,), "root_translation": (F, 3), "joint_rotations": (F, J, 4),
              "joint_offsets": (J, 3), "cm_current": (F, 3), "cm_target": (F, 3)}
    for k, shape in shapes.items():
        a = np.asarray(getattr(m, k))
        if a.shape != shape:
            raise ParameterError(f"motion.{k}", f"shape {a.shape}", f"shape {shape}")
        if not np.isfinite(a).all():
            raise ParameterError(f"motion.{k}", "non-finite values", "finite numbers")
    if F < 1:
        raise ParameterError("motion.times", "no frames", "at least one frame")
    if not (np.isfinite(m.fps) and m.fps > 0):
        raise ParameterError("motion.fps", m.fps, "> 0 frames per second")
    # time codes are frame numbers, so the samples must sit at frame times
    if np.abs(m.times - np.arange(F) / m.fps).max() > 1e-6:
        raise ParameterError("motion.times", "irregular sample times",
                             f"times = frame / fps (fps = {m.fps:g})")
    n = np.sqrt(np.einsum("...i,...i->...", m.joint_rotations, m.joint_rotations))
    if np.abs(n - 1).max() > 1e-6:
        raise ParameterError("motion.joint_rotations", f"|q| up to {n.max():.6g}",
                             "unit quaternions (|q| = 1 within 1e-6)")
    if np.asarray(m.gene).shape != (_genes.G,):
        raise ParameterError("motion.gene", f"shape {np.shape(m.gene)}", f"shape ({_genes.G},)")


def _conjugate(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Rotations ``q`` (..., 4) expressed in a basis rotated by ``r`` (3, 3): r·R(q)·rᵀ."""
    qr = matrix_to_quat(r)
    qc = qr * np.array([-1.0, -1.0, -1.0, 1.0])
    left = quat_multiply(np.broadcast_to(qr, q.shape), q)
    return quat_multiply(left, np.broadcast_to(qc, q.shape))


def in_place(m: Motion) -> Motion:
    """:meth:`Motion.in_place`, with the average velocity measured from the samples when looped.

    A looped motion's frames may be retimed to a whole number of frames per cycle, so
    ``stride_length / period`` need not be the speed of the samples; the root's travel between
    the first and the last (seam) frame over their time is, and it makes the in-place cycle
    periodic. Motions already in place are returned as they are.
    """
    if m.extra.get("in_place") is not None and bool(np.asarray(m.extra["in_place"])):
        return m
    if not (m.looped and m.num_frames > 1):
        return m.in_place()
    dt = m.times[-1] - m.times[0]
    v = np.array([(m.root_translation[-1, 0] - m.root_translation[0, 0]) / dt, 0.0, 0.0])
    shift = (m.times - m.times[0])[:, None] * v[None, :]
    return dataclasses.replace(
        m, root_translation=m.root_translation - shift, feet=m.feet - shift[:, None, :],
        cm_target=m.cm_target - shift, cm_current=m.cm_current - shift,
        extra={**m.extra, "average_velocity": v, "in_place": True})


def file_arrays(m: Motion, root_motion: str, up_axis: str, meters_per_unit: float) -> dict:
    """Everything the file holds, as numpy arrays in the file's axes and units."""
    if root_motion not in ROOT_MOTIONS:
        raise ParameterError("root_motion", root_motion, " or ".join(ROOT_MOTIONS))
    r, s = _stage.basis(up_axis, meters_per_unit)
    base = in_place(m)
    vel = np.asarray(base.extra["average_velocity"], dtype=np.float64)
    F, J = m.num_frames, m.num_joints
    local_t = np.broadcast_to(base.joint_offsets, (F, J, 3)).copy()
    local_t[:, 0] = base.root_translation
    q = np.array(base.joint_rotations, dtype=np.float64)
    if up_axis != "Y":
        q = _conjugate(q, r)
    q /= np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    q[0][q[0, :, 3] < 0] *= -1  # canonical first frame (w >= 0), then continuity in time
    q = hemisphere_align(q, axis=0)  # along the frames
    rest_world = np.zeros((J, 3))
    for j, p in enumerate(m.parents):  # over joints, not frames
        rest_world[j] = m.joint_offsets[j] + (rest_world[p] if p >= 0 else 0.0)
    travel = (m.times[:, None] * vel[None, :]) if root_motion == "travel" else None
    return {
        "translations": s * local_t @ r.T,  # (F, J, 3)
        "rotations": q,  # (F, J, 4) x y z w
        "rest_local": s * np.asarray(m.joint_offsets) @ r.T,  # (J, 3)
        "rest_world": s * rest_world @ r.T,  # (J, 3)
        "travel": None if travel is None else s * travel @ r.T,  # (F, 3) or None
        "velocity": s * vel @ r.T,  # (3,) file units per second
        # Skeleton space = the SkelRoot's space: the in-place CM (the travel is on the SkelRoot)
        "cm_current": s * np.asarray(base.cm_current, np.float64) @ r.T,  # (F, 3)
        "cm_target": s * np.asarray(base.cm_target, np.float64) @ r.T,  # (F, 3)
        "scale": s, "basis": r,
        # the body's size from its rest pose (not a gene): capsules scale with the skeleton
        "radius_scale": s * max(float(np.ptp(rest_world[:, 1])), 1e-6) / _REF_HEIGHT,
    }


def _translation_matrices(t: np.ndarray):
    """Gf row-vector matrices with translation ``t`` (J, 3) and identity rotation."""
    mats = np.tile(np.eye(4), (len(t), 1, 1))
    mats[:, 3, :3] = t  # row-vector convention: translation in the last row
    return Vt.Matrix4dArray.FromNumpy(mats)


def _capsules(rest_world: np.ndarray, names, parents, radius_scale: float):
    """A rigidly skinned capsule per bone, in the bind pose.

    Returns
    -------
    points (P, 3) float32, face counts (Fc,) int32, face indices (I,) int32,
    joint index per point (P,) int32
    """
    pts, counts, idx, jidx = [], [], [], []
    ang = np.linspace(0, 2 * np.pi, _AROUND, endpoint=False)
    lat = np.linspace(0, np.pi / 2, _RINGS + 1)[1:]  # ring latitudes from the pole, excl. pole
    for j, p in enumerate(parents):
        if p < 0:
            continue
        a, b = rest_world[p], rest_world[j]
        axis = b - a
        length = float(np.linalg.norm(axis))
        if length < 1e-9:
            continue
        d = axis / length
        helper = np.array([1.0, 0, 0]) if abs(d[0]) < 0.9 else np.array([0, 1.0, 0])
        u = np.cross(d, helper)
        u /= np.linalg.norm(u)
        v = np.cross(d, u)
        rad = _RADIUS.get(names[j], 0.04) * radius_scale
        circle = np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v  # (A, 3)
        rings = []
        for la in lat:  # lower hemisphere around a, from the pole up
            rings.append(a - d * rad * np.cos(la) + circle * rad * np.sin(la))
        for la in lat[::-1]:  # upper hemisphere around b
            rings.append(b + d * rad * np.cos(la) + circle * rad * np.sin(la))
        base = sum(len(x) for x in pts)
        verts = [(a - d * rad)[None], *rings, (b + d * rad)[None]]
        pts.append(np.concatenate(verts))
        n_ring = len(rings)
        first = base + 1
        top = base + 1 + n_ring * _AROUND
        A = _AROUND
        for k in range(A):  # bottom cap, outward (counter-clockwise seen from outside)
            counts.append(3)
            idx += [base, first + (k + 1) % A, first + k]
        for r_ in range(n_ring - 1):
            r0, r1 = first + r_ * A, first + (r_ + 1) * A
            for k in range(A):
                counts.append(4)
                idx += [r0 + k, r0 + (k + 1) % A, r1 + (k + 1) % A, r1 + k]
        last = first + (n_ring - 1) * A
        for k in range(A):
            counts.append(3)
            idx += [top, last + k, last + (k + 1) % A]
        jidx += [p] * (1 + n_ring * A + 1)
    return (np.concatenate(pts).astype(np.float32), np.array(counts, np.int32),
            np.array(idx, np.int32), np.array(jidx, np.int32))


AUTHORING = ("layer", "numpy", "gf")


def author_samples(layer, path, F: int, translations, rotations, scales,
                   authoring: str = "layer") -> None:
    """Author per-frame joint arrays on the SkelAnimation at ``path``.

    ``authoring`` picks how the samples reach the layer (every way writes identical values):
    ``"layer"`` (ours: ``Vt.*Array.FromNumpy`` straight into ``Sdf.Layer.SetTimeSample`` in one
    ``Sdf.ChangeBlock``); the benchmark's references ``"numpy"`` (what a numpy user writes:
    ``attr.Set(Vt.QuatfArray.FromNumpy(q[f]), f)`` per frame) and ``"gf"`` (per-sample
    ``attr.Set`` of lists of Gf values).
    """
    if authoring not in AUTHORING:
        raise ParameterError("authoring", authoring, " or ".join(AUTHORING))
    t32 = np.ascontiguousarray(translations, dtype=np.float32)
    q32 = np.ascontiguousarray(rotations, dtype=np.float32)
    s16 = np.ascontiguousarray(scales, dtype=np.float16)
    tp, rp, sp = (path.AppendProperty(n) for n in ("translations", "rotations", "scales"))
    if authoring != "layer":
        stage = Usd.Stage.Open(layer)
        prim = stage.GetPrimAtPath(path)
        ta, ra, sa = (prim.GetAttribute(n) for n in ("translations", "rotations", "scales"))
        for f in range(F):
            if authoring == "numpy":
                ta.Set(Vt.Vec3fArray.FromNumpy(t32[f]), f)
                ra.Set(Vt.QuatfArray.FromNumpy(q32[f]), f)
                sa.Set(Vt.Vec3hArray.FromNumpy(s16[f]), f)
                continue
            ta.Set(Vt.Vec3fArray([Gf.Vec3f(*map(float, x)) for x in t32[f]]), f)
            ra.Set(Vt.QuatfArray([Gf.Quatf(float(x[3]), float(x[0]), float(x[1]), float(x[2]))
                                  for x in q32[f]]), f)
            sa.Set(Vt.Vec3hArray([Gf.Vec3h(*map(float, x)) for x in s16[f]]), f)
        return
    const = Vt.Vec3hArray.FromNumpy(s16[0]) if (s16 == s16[0]).all() else None  # unit scales
    with Sdf.ChangeBlock():
        for f in range(F):
            layer.SetTimeSample(tp, float(f), Vt.Vec3fArray.FromNumpy(t32[f]))
            layer.SetTimeSample(rp, float(f), Vt.QuatfArray.FromNumpy(q32[f]))
            layer.SetTimeSample(sp, float(f), const if const is not None
                                else Vt.Vec3hArray.FromNumpy(s16[f]))


def _author_cm(layer, prim, F: int, series: dict, authoring: str) -> None:
    """Author the per-frame CM attributes (:data:`CM_CURRENT`, :data:`CM_TARGET`) on ``prim``.

    Plain custom ``double3`` attributes (documented in the file), one sample per frame; the
    reference ``authoring`` ways set them through ``attr.Set`` (see :func:`author_samples`).
    """
    for name, values in series.items():
        attr = prim.CreateAttribute(name, Sdf.ValueTypeNames.Double3, custom=True)
        attr.SetDocumentation(_CM_DOC[name])
        v = np.ascontiguousarray(values, dtype=np.float64)
        if authoring != "layer":
            for f in range(F):
                attr.Set(Gf.Vec3d(*map(float, v[f])), float(f))
            continue
        arr = Vt.Vec3dArray.FromNumpy(v)
        path = attr.GetPath()
        with Sdf.ChangeBlock():
            for f in range(F):
                layer.SetTimeSample(path, float(f), arr[f])


def custom_value(v):
    """customData wants Python scalars, strings and (nested) dicts."""
    if isinstance(v, dict):
        return {str(k): custom_value(x) for k, x in sorted(v.items())}
    a = np.asarray(v)
    if a.dtype == bool and a.ndim == 0:
        return bool(a)
    if a.dtype.kind in "iu" and a.ndim == 0:
        return int(a)
    if a.dtype.kind == "f" and a.ndim == 0:
        return float(a)
    if a.dtype.kind in "fiu" and a.ndim == 1:
        return Vt.DoubleArray([float(x) for x in a])
    return str(v)


def build_layer(motion: Motion, *, up_axis: str = "Y", meters_per_unit: float = 1.0,
                root_motion: str = "travel", beta: float | None = None, scores=None,
                provenance=None, metrics=None, custom=None, character=None,
                authoring: str = "layer"):
    """Build the animation of ``motion`` in an anonymous (in-memory) layer.

    Parameters
    ----------
    motion : Motion
        Frames at ``motion.fps`` (time code f is ``motion.times[f]``).
    up_axis : {"Y", "Z"}
    meters_per_unit : float
        1 for metres, 0.01 for centimetres; lengths are converted on writing.
    root_motion : {"travel", "in_place"}
    beta : float, optional
        The eq 16 β the gene was evolved with.
    scores : mapping, optional
        ``gamma``, ``effort`` (E_r), ``eval``, ``feasible``.
    provenance : mapping, optional
        ``seed``, ``generation``, ``spec`` (library versions are added).
    metrics : mapping of str to float, optional
        Gait metrics, kept in the SkelAnimation's ``customData["runner"]["metrics"]``.
    custom : mapping, optional
        More entries of the SkelAnimation's ``customData["runner"]`` (numbers, strings, 1-D
        arrays, nested mappings), e.g. a speed ramp's cycles; they may not replace the
        writer's own keys.
    character : runner_usd.character.Character, optional
        The body the motion ran on: its name, content hash and the body itself are authored.
    authoring : {"layer", "numpy", "gf"}
        How the per-frame samples are authored (:func:`author_samples`); the same file either
        way. The other two are the benchmark's references.

    Returns
    -------
    pxr.Sdf.Layer
    """
    _check_motion(motion)
    arr = file_arrays(motion, root_motion, up_axis, meters_per_unit)
    F, J = motion.num_frames, motion.num_joints
    prov = schema.provenance(**(provenance or {}))
    # checks the keys before any work
    vals = schema.values(motion.gene, beta, scores, prov,
                         schema.character_values(character, with_body=True))
    stage, layer = _stage.new_stage()
    layer.documentation = ("runner_usd running animation: UsdSkel with the RunnerGeneAPI schema "
                           "(PXR_PLUGINPATH_NAME: runner-usd schema-path)")
    root_path = Sdf.Path("/" + ROOT)
    skel_path = root_path.AppendChild(SKEL)
    anim_path = skel_path.AppendChild(ANIM)
    body_path = root_path.AppendChild(BODY)

    root = UsdSkel.Root.Define(stage, root_path)
    root.GetPrim().SetMetadata("kind", "component")
    op = root.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble)
    if arr["travel"] is not None:
        # The travel is exactly linear in time (v·t; the residual is on the pelvis), so two
        # samples reproduce every frame under USD's linear interpolation, to double rounding.
        for f in sorted({0, F - 1}):
            layer.SetTimeSample(op.GetAttr().GetPath(), float(f), Gf.Vec3d(*arr["travel"][f]))
    else:
        op.Set(Gf.Vec3d(0, 0, 0))

    jp = joint_paths(motion.joint_names, motion.parents)
    skel = UsdSkel.Skeleton.Define(stage, skel_path)
    skel.CreateJointsAttr(Vt.TokenArray(jp))
    skel.CreateJointNamesAttr(Vt.TokenArray(list(motion.joint_names)))
    skel.CreateBindTransformsAttr(_translation_matrices(arr["rest_world"]))
    skel.CreateRestTransformsAttr(_translation_matrices(arr["rest_local"]))
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim_path])

    anim = UsdSkel.Animation.Define(stage, anim_path)
    anim.CreateJointsAttr(Vt.TokenArray(jp))
    for a in (anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()):
        a.GetPath()  # created (typed specs) before the samples go straight into the layer
    author_samples(layer, anim_path, F, arr["translations"], arr["rotations"],
                   np.ones((F, J, 3)), authoring)
    schema.apply(anim.GetPrim(), vals)
    cm_prim = {SKEL: skel, ANIM: anim}[CM_PRIM].GetPrim()
    _author_cm(layer, cm_prim, F, {CM_CURRENT: arr["cm_current"], CM_TARGET: arr["cm_target"]},
               authoring)
    info = {
        "rootMotion": root_motion, "cycles": int(motion.cycles), "looped": bool(motion.looped),
        "period": float(motion.period), "strideLength": float(motion.stride_length * arr["scale"]),
        "averageVelocity": Gf.Vec3d(*arr["velocity"]), "geneHash": _genes.gene_hash(motion.gene),
        "mass": float(motion.mass),
    }
    if motion.looped and motion.cycles > 0 and (F - 1) % motion.cycles == 0:
        info["framesPerCycle"] = (F - 1) // motion.cycles
    if metrics:
        info["metrics"] = custom_value(dict(metrics))
    for k, v in sorted(dict(custom or {}).items()):
        if k in info:
            raise ParameterError(f"custom[{k!r}]", "a key the writer sets",
                                 "a new key (not " + ", ".join(sorted(info)) + ")")
        info[str(k)] = custom_value(v)
    anim.GetPrim().SetCustomDataByKey("runner", info)

    pts, counts, idx, jidx = _capsules(arr["rest_world"], motion.joint_names, motion.parents,
                                       arr["radius_scale"])
    mesh = UsdGeom.Mesh.Define(stage, body_path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(counts))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(idx))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(
        Vt.Vec3fArray([Gf.Vec3f(0.8, 0.55, 0.35)]))
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel_path])
    binding.CreateJointIndicesPrimvar(False, 1).Set(Vt.IntArray.FromNumpy(jidx))
    binding.CreateJointWeightsPrimvar(False, 1).Set(
        Vt.FloatArray.FromNumpy(np.ones(len(jidx), np.float32)))
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))

    _stage.set_metadata(stage, fps=float(motion.fps), up_axis=up_axis,
                        meters_per_unit=meters_per_unit, start=0.0, end=float(F - 1),
                        default_prim=ROOT)
    layer.customLayerData = {"runner": custom_value(
        {**prov, "geneHash": _genes.gene_hash(motion.gene), "kind": "animation"})}
    return layer


def write_animation(motion: Motion, path, *, force: bool = False, **options) -> Path:
    """Write ``motion`` as a UsdSkel file (``.usda`` text or ``.usdc`` binary), atomically.

    Takes the options of :func:`build_layer`. Refuses to overwrite an existing file unless
    ``force`` (:class:`~runner_usd.errors.OutputExistsError`), checked before any work.

    Returns
    -------
    Path
    """
    _stage.check_output(path, force)
    layer = build_layer(motion, **options)
    return _stage.export(layer, path, force=force)


def read_animation(path) -> Motion:
    """Read a runner_usd (or any single-skeleton UsdSkel) animation back into a Motion.

    Read back: joint transforms (converted back to y up, metres, the SkelRoot's travel folded
    into the root), the gene, the period and the per-frame centre of mass
    (:data:`CM_CURRENT`, :data:`CM_TARGET`, from Skeleton space to world, so that they match
    the root; on composed looping runs too). Feet are the ankle joints' world positions; contact
    and mode are not stored and come back as zeros, and so do the CM arrays of a file without
    the CM attributes (``extra["cm_in_file"]``: True when both were read).

    Returns
    -------
    Motion
    """
    return motion_of(read_skel(_stage.open_stage(path), meshes=False), path)


def motion_of(sk, path="") -> Motion:
    """The Motion of an evaluated skeleton (:func:`runner_usd.usd.skel_read.read_skel`), for
    readers that also want the rest of what the file holds (its attributes) from one read."""
    if sk.anim is None:
        raise InputError(f"{path}: {sk.skeleton}: no bound SkelAnimation")
    parents = tuple(int(p) for p in sk.parents)
    names = sk.joint_names
    F = len(sk.times)
    fps = sk.tcps
    cm = sk.cm
    world = sk.model_world
    # local rotations from the world ones (rigid joints: the parent's inverse is its transpose);
    # the root's translation is its world one and carries the SkelRoot's travel
    par = np.array(parents)
    kid = par >= 0
    rot3 = world[..., :3, :3].copy()
    rot3[:, kid] = np.swapaxes(world[:, par[kid], :3, :3], -1, -2) @ world[:, kid, :3, :3]
    rest_t = sk.bind_world[:, :3, 3]  # positions: no frame to undo
    offsets = np.empty((len(names), 3))
    for j, p in enumerate(parents):
        offsets[j] = rest_t[j] - (rest_t[p] if p >= 0 else 0.0)
    q = hemisphere_align(matrix_to_quat(rot3), axis=0)
    info = sk.custom
    gene = _genes.DEFAULT.copy()
    for a in schema.GENE_ATTRS:
        v = sk.attrs.get(a.name)
        if isinstance(v, int | float) and not isinstance(v, bool):
            gene[_genes.INDEX[a.key]] = float(v)
    times = np.arange(F) / fps
    period = float(info.get("period", times[-1] if F > 1 else 1.0))
    m = Motion(
        fps=float(fps), times=times, joint_names=names, parents=parents, joint_offsets=offsets,
        root_translation=world[:, 0, :3, 3].copy(), joint_rotations=q, feet=np.zeros((F, 2, 3)),
        contact=np.zeros((F, 2), bool), mode=np.zeros(F, np.int8),
        phase=(times / period) % 1.0 if period > 0 else np.zeros(F),
        cm_target=cm.get(CM_TARGET, np.zeros((F, 3))),
        cm_current=cm.get(CM_CURRENT, np.zeros((F, 3))), gene=gene, period=period,
        stride_length=float(info.get("strideLength", 0.0)) * sk.meters_per_unit,
        looped=bool(info.get("looped", 0)),
        cycles=int(info.get("cycles", 1)), mass=float(info.get("mass", gene[_genes.INDEX["mass"]])),
        extra={"source": str(path), "cm_in_file": np.array(len(cm) == 2)},
        joint_roles=sk.joint_roles)
    if m.has_joints("l_ankle", "r_ankle"):
        m.feet = world[:, [m.joint("l_ankle"), m.joint("r_ankle")]][..., :3, 3]
    return m

