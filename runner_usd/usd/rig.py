"""A studio's rig at rest: reading one (what retargeting needs) and writing one.

:func:`read_rig` reads a file's first Skeleton — joints, parents, rest and bind transforms — in
the model's convention; :func:`write_rig` writes a SkelRoot and Skeleton from joint positions
and frames (the project's generated test and benchmark rigs).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdSkel, Vt

from ..errors import InputError
from .animation import joint_paths
from .skel_read import find_skeleton, open_any, to_model

__all__ = ["Rig", "read_rig", "write_rig"]


@dataclass
class Rig:
    """A studio rig's Skeleton at rest.

    Attributes
    ----------
    path : Path
    default_prim : str
        The rig file's defaultPrim (what the output references).
    skeleton : str
        The Skeleton's path below the default prim (``Skel`` for ``/Hero/Skel``).
    joint_paths, joint_names : tuple of str
    parents : (J,) int64
    rest_local : (J, 4, 4) float64
        restTransforms (file units and axes, column vectors).
    bind_world : (J, 4, 4) float64
        bindTransforms in the model's convention (positions in metres, Y up; frames as authored).
    up_axis : str
    meters_per_unit : float
    """

    path: Path
    default_prim: str
    skeleton: str
    joint_paths: tuple
    joint_names: tuple
    parents: np.ndarray
    rest_local: np.ndarray
    bind_world: np.ndarray
    up_axis: str
    meters_per_unit: float


def _matrices(gf) -> np.ndarray:
    return np.asarray(gf, dtype=np.float64).reshape(-1, 4, 4).transpose(0, 2, 1)


def read_rig(path) -> Rig:
    """The rig file's first Skeleton: joints, parents, rest and bind transforms."""
    stage, where = open_any(path)
    dp = stage.GetDefaultPrim()
    if not dp:
        raise InputError(f"{where}: no defaultPrim; allowed: a rig file whose defaultPrim "
                         "holds its SkelRoot (it is what the retargeted layer references)")
    skel = find_skeleton(stage, where)
    sp = skel.GetPrim().GetPath()
    if not sp.HasPrefix(dp.GetPath()):
        raise InputError(f"{where}: {sp}: not below the defaultPrim {dp.GetPath()}")
    joints = tuple(str(j) for j in (skel.GetJointsAttr().Get() or []))
    if not joints:
        raise InputError(f"{where}: {sp}.joints: empty")
    topo = UsdSkel.Topology(joints)
    ok, why = topo.Validate()
    if not ok:
        raise InputError(f"{where}: {sp}.joints: {why}")
    parents = np.array(topo.GetParentIndices(), dtype=np.int64)
    bind = skel.GetBindTransformsAttr().Get()
    rest = skel.GetRestTransformsAttr().Get()
    if bind is None or len(bind) != len(joints):
        raise InputError(f"{where}: {sp}.bindTransforms: missing or not one per joint")
    bind_file = _matrices(bind)
    if rest is None or len(rest) != len(joints):  # derive the rest pose from the bind pose
        rest_local = bind_file.copy()
        for j, p in enumerate(parents):
            if p >= 0:
                rest_local[j] = np.linalg.solve(bind_file[p], bind_file[j])
    else:
        rest_local = _matrices(rest)
    up = str(UsdGeom.GetStageUpAxis(stage))
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    c, u = to_model(up, mpu)
    return Rig(path=Path(where), default_prim=dp.GetName(),
               skeleton=str(sp.MakeRelativePath(dp.GetPath())), joint_paths=joints,
               joint_names=tuple(j.rsplit("/", 1)[-1] for j in joints), parents=parents,
               rest_local=rest_local, bind_world=c @ bind_file @ u, up_axis=up,
               meters_per_unit=mpu)


def write_rig(path, names, parents, positions, frames=None, *, up_axis: str = "Y",
              meters_per_unit: float = 1.0, root: str = "/Rig") -> dict:
    """Write a rig: a SkelRoot (the defaultPrim) holding a Skeleton ``Skel``.

    Parameters
    ----------
    path : path
        The file (any USD format); written by usd-core's ``Save``.
    names : sequence of str, length J
        The joint names (``jointNames``); in the joint paths ``:``, ``-`` and ``.`` become
        ``_``, as USD exporters write them ("mixamorig:Hips" → ``mixamorig_Hips``).
    parents : sequence of int, length J
        Parent index per joint, -1 for roots; parents before children.
    positions : (J, 3) float64
        Joint positions at bind time in the model's convention (metres, Y up).
    frames : (J, 3, 3) float64, optional
        Each joint's rest frame in the model's axes (default: the world's).
    up_axis : {"Y", "Z"}
    meters_per_unit : float

    Returns
    -------
    dict
        ``paths`` (joint paths), ``bind`` and ``rest`` (J, 4, 4) as written (file units and
        axes, column vectors), ``stage`` (the saved stage, open for more prims: meshes).
    """
    J = len(names)
    frames = np.tile(np.eye(3), (J, 1, 1)) if frames is None else np.asarray(frames)
    r = np.eye(3) if up_axis == "Y" else np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    bind = np.tile(np.eye(4), (J, 1, 1))
    bind[:, :3, :3] = r @ frames  # the frame's axes in file coordinates
    bind[:, :3, 3] = (np.asarray(positions) @ r.T) / meters_per_unit
    rest = bind.copy()
    for j, p in enumerate(parents):
        if p >= 0:
            rest[j] = np.linalg.solve(bind[p], bind[j])
    paths = joint_paths([n.replace(":", "_").replace("-", "_").replace(".", "_") for n in names],
                        parents)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if up_axis == "Z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    skel_root = UsdSkel.Root.Define(stage, root)
    stage.SetDefaultPrim(skel_root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, f"{root}/Skel")
    skel.CreateJointsAttr(Vt.TokenArray(paths))
    skel.CreateJointNamesAttr(Vt.TokenArray(list(names)))

    def gf(m):
        return Vt.Matrix4dArray([Gf.Matrix4d(*x.T.ravel().tolist()) for x in m])

    skel.CreateBindTransformsAttr(gf(bind))
    skel.CreateRestTransformsAttr(gf(rest))
    stage.GetRootLayer().Save()
    return {"paths": paths, "bind": bind, "rest": rest, "stage": stage}
