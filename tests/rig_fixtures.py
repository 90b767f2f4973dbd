"""Fixture rigs, generated (no downloads): studio-like UsdSkel skeletons for retargeting tests.

Each rig is the default body's skeleton re-proportioned, renamed to a convention, re-posed
(T-pose or A-pose arms), with its own joint-axis convention (every joint's rest frame turned),
extra joints (twists, fingers, a ground root) and the stage in other axes and units.

* ``mixamo``: ``mixamorig:`` names, T-pose, Z up in centimetres, fingers and clavicles, 1.1×.
* ``unreal``: Mannequin names, A-pose, a ``root`` joint on the ground above the pelvis, twist
  joints, Y up in metres, legs 0.9× and the trunk 1.05×, joint frames turned, and a skinned
  ``Body`` mesh (a box along every bone, bound to the bone's upper joint).
* ``rigify``: ``DEF-`` names, our rest pose, Z up in metres, joint frames turned, knees 5 cm
  lower (a longer thigh on a shorter shank: the feet stay planted only through the IK).
"""

from __future__ import annotations

import numpy as np

from runner_usd.character import JOINTS, PARENTS, default_character
from runner_usd.rotation import axis_angle, quat_to_matrix
from runner_usd.usd.rig import write_rig

NAMES = {
    "mixamo": {"pelvis": "mixamorig:Hips", "spine": "mixamorig:Spine", "neck": "mixamorig:Neck",
               "head": "mixamorig:Head", "l_shoulder": "mixamorig:LeftArm",
               "l_elbow": "mixamorig:LeftForeArm", "l_wrist": "mixamorig:LeftHand",
               "r_shoulder": "mixamorig:RightArm", "r_elbow": "mixamorig:RightForeArm",
               "r_wrist": "mixamorig:RightHand", "l_hip": "mixamorig:LeftUpLeg",
               "l_knee": "mixamorig:LeftLeg", "l_ankle": "mixamorig:LeftFoot",
               "l_toe": "mixamorig:LeftToeBase", "r_hip": "mixamorig:RightUpLeg",
               "r_knee": "mixamorig:RightLeg", "r_ankle": "mixamorig:RightFoot",
               "r_toe": "mixamorig:RightToeBase"},
    "unreal": {"pelvis": "pelvis", "spine": "spine_01", "neck": "neck_01", "head": "head",
               "l_shoulder": "upperarm_l", "l_elbow": "lowerarm_l", "l_wrist": "hand_l",
               "r_shoulder": "upperarm_r", "r_elbow": "lowerarm_r", "r_wrist": "hand_r",
               "l_hip": "thigh_l", "l_knee": "calf_l", "l_ankle": "foot_l", "l_toe": "ball_l",
               "r_hip": "thigh_r", "r_knee": "calf_r", "r_ankle": "foot_r", "r_toe": "ball_r"},
    "rigify": {"pelvis": "DEF-spine", "spine": "DEF-spine.001", "neck": "DEF-spine.004",
               "head": "DEF-spine.006", "l_shoulder": "DEF-upper_arm.L",
               "l_elbow": "DEF-forearm.L", "l_wrist": "DEF-hand.L", "r_shoulder": "DEF-upper_arm.R",
               "r_elbow": "DEF-forearm.R", "r_wrist": "DEF-hand.R", "l_hip": "DEF-thigh.L",
               "l_knee": "DEF-shin.L", "l_ankle": "DEF-foot.L", "l_toe": "DEF-toe.L",
               "r_hip": "DEF-thigh.R", "r_knee": "DEF-shin.R", "r_ankle": "DEF-foot.R",
               "r_toe": "DEF-toe.R"},
}
SETTINGS = {
    "mixamo": dict(pose="T", up="Z", mpu=0.01, legs=1.1, trunk=1.1, turn=False,
                   extra=[("LeftHandIndex1", "l_wrist", (0.08, 0, 0)),
                          ("RightHandIndex1", "r_wrist", (0.08, 0, 0))]),
    "unreal": dict(pose="A", up="Y", mpu=1.0, legs=0.9, trunk=1.05, turn=True, ground=True,
                   skin=True,
                   extra=[("thigh_twist_01_l", "l_hip", (0, -0.2, 0)),
                          ("thigh_twist_01_r", "r_hip", (0, -0.2, 0)),
                          ("upperarm_twist_01_l", "l_shoulder", (0, -0.12, 0)),
                          ("upperarm_twist_01_r", "r_shoulder", (0, -0.12, 0))]),
    "rigify": dict(pose="rest", up="Z", mpu=1.0, legs=1.0, trunk=1.0, turn=True, extra=[],
                   knee=-0.05),
}


def _positions(legs: float, trunk: float, pose: str, knee: float = 0.0) -> np.ndarray:
    ch = default_character()
    p = ch.rest_positions.copy()
    leg = np.array([n.split("_", 1)[-1] in ("hip", "knee", "ankle", "toe") for n in JOINTS])
    hip_y = p[ch.index("pelvis"), 1]
    p[leg, :2] *= legs
    p[~leg, 1] = legs * hip_y + trunk * (p[~leg, 1] - hip_y)
    p[~leg, 0] *= trunk
    for side in ("l", "r"):
        p[ch.index(f"{side}_knee"), 1] += knee
    if pose in ("T", "A"):  # arms out sideways from the shoulders: 90° (T) or 45° (A)
        ang = np.radians(90.0 if pose == "T" else 45.0)
        for side, sz in (("l", -1.0), ("r", 1.0)):
            s = p[ch.index(f"{side}_shoulder")]
            rot = quat_to_matrix(axis_angle(0, sz * ang))  # about x: the arm swings out in z
            for n in ("elbow", "wrist"):
                j = ch.index(f"{side}_{n}")
                p[j] = s + rot @ (p[j] - s)
    return p


def _skin(stage, joints, parents, half: float) -> None:
    """/Hero/Body: a box around every bone (upper joint → joint), rigidly bound to the upper
    joint (UsdSkel jointIndices / jointWeights, one influence per point)."""
    from pxr import Gf, UsdGeom, UsdSkel, Vt

    pts, counts, idx, ji = [], [], [], []
    for j, p in enumerate(parents):
        if p < 0:
            continue
        a, b = joints[p], joints[j]
        d = b - a
        if np.linalg.norm(d) < 1e-6:
            continue
        u = d / np.linalg.norm(d)
        v = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
        v /= np.linalg.norm(v)
        w = np.cross(u, v)
        base = len(pts)
        for end in (a, b):
            for sv, sw in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                pts.append(end + half * (sv * v + sw * w))
        for q in ((0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3),
                  (3, 7, 4, 0)):
            counts.append(4)
            idx += [base + k for k in q]
        ji += [p] * 8
    mesh = UsdGeom.Mesh.Define(stage, "/Hero/Body")
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, x)) for x in pts]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray(counts))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(idx))
    b = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    b.CreateSkeletonRel().SetTargets(["/Hero/Skel"])
    b.CreateJointIndicesPrimvar(False, 1).Set(Vt.IntArray(ji))
    b.CreateJointWeightsPrimvar(False, 1).Set(Vt.FloatArray([1.0] * len(ji)))
    b.CreateGeomBindTransformAttr(Gf.Matrix4d(1))


def build(kind: str, path) -> dict:
    """Write the rig ``kind`` to ``path``; returns its joint names, parents and settings."""
    cfg = SETTINGS[kind]
    names = NAMES[kind]
    pos = _positions(cfg["legs"], cfg["trunk"], cfg["pose"], cfg.get("knee", 0.0))
    joints = [names.get(n, f"{kind}_{n}") for n in JOINTS]
    parents = list(PARENTS)
    world = list(pos)
    for name, role, off in cfg["extra"]:
        joints.append(name)
        parents.append(JOINTS.index(role))
        world.append(pos[JOINTS.index(role)] + np.array(off) * cfg["legs"])
    if cfg.get("ground"):  # a root joint on the ground under the pelvis
        joints = ["root"] + joints
        parents = [-1] + [p + 1 if p >= 0 else 0 for p in parents]
        world = [np.zeros(3)] + world
    world = np.array(world)
    J = len(joints)
    rng = np.random.default_rng(7)
    frames = np.tile(np.eye(3), (J, 1, 1))
    if cfg["turn"]:  # another joint-axis convention: each rest frame turned its own way
        q = rng.normal(size=(J, 4))
        frames = quat_to_matrix(q / np.linalg.norm(q, axis=1, keepdims=True))
    out = write_rig(path, joints, parents, world, frames, up_axis=cfg["up"],
                    meters_per_unit=cfg["mpu"], root="/Hero")
    paths, bind, local = out["paths"], out["bind"], out["rest"]
    if cfg.get("skin"):
        _skin(out["stage"], bind[:, :3, 3], parents, 0.035 / cfg["mpu"])
        out["stage"].GetRootLayer().Save()
    return {"joints": tuple(p.rsplit("/", 1)[-1] for p in paths), "names": joints,
            "parents": np.array(parents), "settings": cfg, "bind": bind, "rest": local}
