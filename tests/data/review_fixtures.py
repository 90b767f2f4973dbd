"""Fixture USD files for the review-render tests (tests/test_review*.py).

Run ``python tests/data/review_fixtures.py`` to rewrite them; ``test_review_clip`` checks that the
committed files equal what :func:`build` makes, so they cannot drift silently.

- ``review_run.usda``: SkelRoot ``/Runner`` (defaultPrim, travelling ``xformOp:translate``) ▸
  Skeleton with the 18 joints of :mod:`runner_usd.character` ▸ SkelAnimation with a synthetic
  two-cycle run (sinusoidal hip, knee, shoulder swing; left and right in antiphase), plain
  ``runner:*`` attributes as the RunnerGeneAPI writes them, and ``runner:cm:current`` /
  ``runner:cm:target`` in the Skeleton's space. 33 frames at 24 fps, 4 m/s.
- ``review_noskel.usda``: a valid stage with a Mesh and no Skeleton.
- ``review_truncated.usda``: the first 600 bytes of ``review_run.usda``.
"""

from __future__ import annotations

import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SPEED = 4.0  # m/s
PERIOD = 16  # frames per gait cycle
FPS = 24.0
FRAMES = 2 * PERIOD + 1  # two cycles and the seam
GENE = {"legLength": 0.86, "speed": SPEED, "stiffness": 20000.0, "landingAngle": 0.35,
        "mass": 70.0, "alpha": 0.9, "swingScaleX": 1.5, "swingScaleY": 1.0, "swingStartX": -0.3,
        "swingStartY": -0.65, "eta": 5.0}
GENE_HASH = "0123456789abcdef"  # as the writer keeps it in customLayerData["runner"]


def motion(frames: int = FRAMES, period: int = PERIOD, fps: float = FPS):
    """A synthetic run on the default character.

    Returns
    -------
    dict with ``offsets`` (J, 3) m, ``root`` (F, 3) m (skeleton space, no travel), ``rot``
    (F, J, 4) x y z w, ``travel`` (F, 3) m.
    """
    from runner_usd.character import default_character
    from runner_usd.rotation import axis_angle

    ch = default_character()
    J = ch.num_joints
    t = np.arange(frames) / fps
    phi = 2 * np.pi * np.arange(frames) / period
    ang = np.zeros((frames, J))
    for s, sign in (("l", 1.0), ("r", -1.0)):
        ang[:, ch.index(f"{s}_hip")] = 0.55 * sign * np.sin(phi)
        ang[:, ch.index(f"{s}_knee")] = -0.75 - 0.6 * sign * np.cos(phi)
        ang[:, ch.index(f"{s}_shoulder")] = -0.45 * sign * np.sin(phi)
        ang[:, ch.index(f"{s}_elbow")] = 1.4
        ang[:, ch.index(f"{s}_ankle")] = 0.2 * sign * np.sin(phi)
    ang[:, ch.index("spine")] = -0.12  # lean forward
    rot = axis_angle(2, ang)  # about z: sagittal
    offsets = ch.local_offsets
    root = np.zeros((frames, 3))
    root[:, 1] = offsets[0, 1] - 0.05 + 0.03 * np.cos(2 * phi)
    travel = np.zeros((frames, 3))
    travel[:, 0] = SPEED * t
    return {"character": ch, "offsets": offsets, "root": root, "rot": rot, "travel": travel}


def _fk(ch, offsets, root, rot):
    from runner_usd.rotation import quat_to_matrix

    F, J = rot.shape[:2]
    local = np.zeros((F, J, 4, 4))
    local[..., :3, :3] = quat_to_matrix(rot)
    local[..., :3, 3] = offsets[None]
    local[:, 0, :3, 3] = root
    local[..., 3, 3] = 1
    world = np.empty_like(local)
    for j, p in enumerate(ch.parents):
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
    return world[..., :3, 3]


def build(path: str | None = None, cm: bool = True, up_axis: str = "Y",
          meters_per_unit: float = 1.0, frames: int = FRAMES):
    """The review_run stage, in memory (``path`` None) or as a new layer at ``path``.

    ``up_axis``/``meters_per_unit`` change the stage units (values are converted, so the figure
    is the same in metres).
    """
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

    from runner_usd.character import JOINTS

    m = motion(frames)
    ch, offsets, root, rot, travel = (m[k] for k in
                                      ("character", "offsets", "root", "rot", "travel"))
    s = 1.0 / meters_per_unit
    conv = np.eye(3)
    if up_axis == "Z":
        conv = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # y up -> z up
    conv = conv * s

    stage = Usd.Stage.CreateInMemory() if path is None else Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if up_axis == "Z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    stage.SetTimeCodesPerSecond(FPS)
    stage.SetFramesPerSecond(FPS)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(frames - 1)
    skel_root = UsdSkel.Root.Define(stage, "/Runner")
    stage.SetDefaultPrim(skel_root.GetPrim())
    op = UsdGeom.Xformable(skel_root).AddTranslateOp()
    # Z-up: the root joint rotates the rig; y-up rig space below a z-up stage.
    skel = UsdSkel.Skeleton.Define(stage, "/Runner/Skel")
    if up_axis == "Z":
        UsdGeom.Xformable(skel).AddRotateXOp().Set(90.0)
    paths, names = [], {}
    for j, n in enumerate(JOINTS):
        p = ch.parents[j]
        names[j] = n if p < 0 else names[p] + "/" + n
        paths.append(names[j])
    rest = ch.rest_positions * s
    skel.CreateJointsAttr(paths)
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray(
        [Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(*map(float, p))) for p in rest]))
    local_rest = offsets * s
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray(
        [Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(*map(float, p))) for p in local_rest]))
    anim = UsdSkel.Animation.Define(stage, "/Runner/Skel/Anim")
    anim.CreateJointsAttr(paths)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets(
        [anim.GetPrim().GetPath()])
    UsdSkel.BindingAPI.Apply(skel_root.GetPrim())
    ta, ra = anim.CreateTranslationsAttr(), anim.CreateRotationsAttr()
    anim.CreateScalesAttr().Set(Vt.Vec3hArray.FromNumpy(np.ones((len(JOINTS), 3), np.float16)))
    pos = _fk(ch, offsets, root, rot)
    from runner_usd.review.clip import Clip, derive_cm

    c = Clip("", "", "", FPS, np.arange(frames, dtype=float), JOINTS, np.array(ch.parents),
             np.tile(np.eye(4), (frames, len(JOINTS), 1, 1)))
    c.world[..., :3, 3] = pos
    cm_cur, cm_tar = derive_cm(c)
    cm_attr = anim.GetPrim().CreateAttribute("runner:cm:current", Sdf.ValueTypeNames.Double3)
    tar_attr = anim.GetPrim().CreateAttribute("runner:cm:target", Sdf.ValueTypeNames.Double3)
    for f in range(frames):
        tr = offsets * s
        tr[0] = root[f] * s
        ta.Set(Vt.Vec3fArray.FromNumpy(tr.astype(np.float32)), f)
        ra.Set(Vt.QuatfArray.FromNumpy(rot[f].astype(np.float32)), f)
        op.Set(Gf.Vec3d(*map(float, conv @ travel[f])), f)
        if cm:
            cm_attr.Set(Gf.Vec3d(*map(float, cm_cur[f] * s)), f)
            tar_attr.Set(Gf.Vec3d(*map(float, cm_tar[f] * s)), f)
    if not cm:
        anim.GetPrim().RemoveProperty("runner:cm:current")
        anim.GetPrim().RemoveProperty("runner:cm:target")
    prim = anim.GetPrim()
    for usd_name, v in GENE.items():  # fixed here, so the file does not follow genes.py defaults
        prim.CreateAttribute(f"runner:gene:{usd_name}", Sdf.ValueTypeNames.Double).Set(v)
    stage.GetRootLayer().customLayerData = {"runner": {"geneHash": GENE_HASH}}
    for n, v in (("runner:beta", 0.2), ("runner:score:effort", 0.8125),
                 ("runner:score:gamma", 0.015625), ("runner:score:eval", 0.5)):
        prim.CreateAttribute(n, Sdf.ValueTypeNames.Double).Set(v)
    return stage


def main() -> None:
    from pxr import Sdf, UsdGeom

    run = os.path.join(HERE, "review_run.usda")
    stage = build()  # keep the stage alive while its layer is exported
    stage.GetRootLayer().Export(run)
    stage_path = os.path.join(HERE, "review_noskel.usda")
    lay = Sdf.Layer.CreateAnonymous(".usda")
    from pxr import Usd

    st = Usd.Stage.Open(lay)
    UsdGeom.SetStageUpAxis(st, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(st, 1.0)
    UsdGeom.Cube.Define(st, "/World/Box")
    st.SetDefaultPrim(st.GetPrimAtPath("/World"))
    lay.Export(stage_path)
    with open(run, "rb") as f:
        head = f.read(600)
    with open(os.path.join(HERE, "review_truncated.usda"), "wb") as f:
        f.write(head)


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.dirname(HERE)))
    main()
