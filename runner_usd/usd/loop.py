"""Looping runs: one gait cycle as a clip layer, and a run stage that repeats it with value clips.

Files written by :func:`write_loop`::

    run.usda            the run stage: /Runner references the clip file (skeleton, body, gene
                        values) and adds the forward travel (SkelRoot xformOp:translate, never
                        clipped: clips cannot add offsets); /Runner/Skel plays the clip N times
                        through value-clip metadata, for itself (the per-frame centre of mass,
                        runner:cm:current / runner:cm:target) and its SkelAnimation (joints)
    run.clip.usdc       one cycle, in place, frames 0 … n (frame n is the seam, equal to frame
                        0), itself a valid animation file
    run.manifest.usda   the clip manifest (which attributes the clip animates)

Clip times map stage time to clip time as (0, 0), (n, n), (n, 0), (2n, n), (2n, 0), …: a repeated
stage time is a jump, so stage time k·n reads clip frame 0, and k·n − ½ interpolates clip frames
n − 1 → n. That is why the seam frame n is stored equal to frame 0, so the joint transforms are
continuous across every seam.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, Vt

from ..errors import ParameterError
from ..motion import Motion
from . import animation, schema
from . import stage as _stage

__all__ = ["SEAM_TOLERANCE", "one_cycle", "clip_times", "write_loop"]

SEAM_TOLERANCE = 1e-5  # m and quaternion units: how far the seam frame may be from frame 0


def one_cycle(motion: Motion) -> Motion:
    """The first gait cycle of a looped Motion, in place, with the seam frame equal to frame 0.

    Raises
    ------
    ParameterError
        The motion is not looped, or its seam frame differs from frame 0.
    """
    if not motion.looped or motion.cycles < 1:
        raise ParameterError("motion.looped", motion.looped,
                             "a looped motion (whole cycles, last frame = seam)")
    F = motion.num_frames
    if (F - 1) % motion.cycles:
        raise ParameterError("motion.cycles", motion.cycles,
                             f"a divisor of the {F - 1} frame intervals")
    n = (F - 1) // motion.cycles
    if n < 2:
        raise ParameterError("motion.times", f"{n} frames per cycle", "at least 2")
    ip = animation.in_place(motion)
    sl = slice(0, n + 1)
    cyc = dataclasses.replace(
        ip, times=ip.times[sl].copy(), root_translation=ip.root_translation[sl].copy(),
        joint_rotations=ip.joint_rotations[sl].copy(), feet=ip.feet[sl], contact=ip.contact[sl],
        mode=ip.mode[sl], phase=ip.phase[sl], cm_target=ip.cm_target[sl].copy(),
        cm_current=ip.cm_current[sl].copy(), cycles=1, looped=True, extra=dict(ip.extra))
    q0, qn = cyc.joint_rotations[0], cyc.joint_rotations[n]
    dq = np.minimum(np.abs(qn - q0), np.abs(qn + q0)).max()
    dt = np.abs(cyc.root_translation[n] - cyc.root_translation[0]).max()
    if max(dq, dt) > SEAM_TOLERANCE:
        raise ParameterError("motion seam", f"frame {n} differs from frame 0 by {max(dq, dt):.3g}",
                             f"a seamless cycle (within {SEAM_TOLERANCE:g})")
    cyc.joint_rotations[n] = q0  # exactly: the clip jumps from frame n to frame 0
    cyc.root_translation[n] = cyc.root_translation[0]
    # The in-place CM is periodic too; frame n is never shown at a seam (the clip jumps to 0),
    # but the half frame before it interpolates towards it, so it must equal frame 0.
    cyc.cm_current[n] = cyc.cm_current[0]
    cyc.cm_target[n] = cyc.cm_target[0]
    return cyc


def clip_times(n: int, cycles: int) -> list[tuple[float, float]]:
    """Value-clip ``times`` (stage time, clip time) that play frames 0 … n ``cycles`` times."""
    out = [(0.0, 0.0), (float(n), float(n))]
    for k in range(1, cycles):
        out += [(float(k * n), 0.0), (float((k + 1) * n), float(n))]
    return out


def _rel(target: Path, start: Path) -> str:
    return "./" + os.path.relpath(target.resolve(), start.resolve().parent).replace(os.sep, "/")


def write_loop(motion: Motion, path, *, cycles: int = 4, clip_path=None, force: bool = False,
               up_axis: str = "Y", meters_per_unit: float = 1.0, **options) -> dict[str, Path]:
    """Write a run of ``cycles`` gait cycles that loops one cycle with value clips.

    Parameters
    ----------
    motion : Motion
        A looped motion (its first cycle is used).
    path : path
        The run stage (``.usda`` or ``.usdc``).
    cycles : int
        Number of cycles the run plays (>= 1).
    clip_path : path, optional
        Default: beside ``path``, named ``<stem>.clip.usdc``.
    up_axis, meters_per_unit, **options
        As for :func:`runner_usd.usd.animation.build_layer` (beta, scores, provenance, metrics).

    Returns
    -------
    dict
        ``{"run": Path, "clip": Path, "manifest": Path}``
    """
    run = _stage.check_output(path, force)
    if not (isinstance(cycles, int | np.integer) and cycles >= 1):
        raise ParameterError("cycles", cycles, "an integer >= 1")
    clip = Path(clip_path) if clip_path else run.with_name(run.stem + ".clip.usdc")
    manifest = run.with_name(run.stem + ".manifest.usda")
    for p in (clip, manifest):
        _stage.check_output(p, force)
    cyc = one_cycle(motion)
    n = cyc.num_frames - 1
    options.pop("root_motion", None)
    clip_layer = animation.build_layer(cyc, root_motion="in_place", up_axis=up_axis,
                                       meters_per_unit=meters_per_unit, **options)
    skel_path = Sdf.Path(f"/{animation.ROOT}/{animation.SKEL}")
    anim_path = skel_path.AppendChild(animation.ANIM)
    # One clip set on the Skeleton covers its subtree: the CM on the Skeleton, the joints on Anim.
    man_layer = Usd.ClipsAPI.GenerateClipManifestFromLayers([clip_layer], skel_path)
    _stage.set_layer_metadata(man_layer, fps=float(cyc.fps), up_axis=up_axis,
                              meters_per_unit=meters_per_unit, end=0.0,
                              default_prim=animation.ROOT)

    # The run layer is authored with Sdf only: composing it in memory would try to resolve the
    # (not yet written) clip file relative to an anonymous layer.
    clip_rel, man_rel = _rel(clip, run), _rel(manifest, run)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.documentation = (f"runner_usd looping run: {cycles} cycles of {clip_rel} "
                           "through value clips")
    root = Sdf.PrimSpec(layer, animation.ROOT, Sdf.SpecifierDef, "SkelRoot")
    root.referenceList.Prepend(Sdf.Reference(clip_rel, "/" + animation.ROOT))
    r, s = _stage.basis(up_axis, meters_per_unit)
    vel = cyc.extra["average_velocity"]
    travel = (np.arange(n * cycles + 1) / cyc.fps)[:, None] * (s * vel @ r.T)[None, :]
    op = Sdf.AttributeSpec(root, "xformOp:translate", Sdf.ValueTypeNames.Double3)
    with Sdf.ChangeBlock():
        for f in range(n * cycles + 1):
            layer.SetTimeSample(op.path, float(f), Gf.Vec3d(*travel[f]))
    skel = Sdf.PrimSpec(root, animation.SKEL, Sdf.SpecifierOver)
    anim = Sdf.PrimSpec(skel, animation.ANIM, Sdf.SpecifierOver)
    skel.SetInfo("clips", {"default": {
        "assetPaths": Sdf.AssetPathArray([clip_rel]),
        "primPath": skel_path.pathString,
        "active": Vt.Vec2dArray([Gf.Vec2d(0, 0)]),
        "times": Vt.Vec2dArray([Gf.Vec2d(*t) for t in clip_times(n, cycles)]),
        "manifestAssetPath": Sdf.AssetPath(man_rel),
    }})
    info = dict(clip_layer.GetPrimAtPath(anim_path).customData["runner"])
    info.update(cycles=int(cycles), looped=True, rootMotion="travel", clip=clip_rel,
                framesPerCycle=int(n))
    anim.customData = {"runner": info}
    _stage.set_layer_metadata(layer, fps=float(cyc.fps), up_axis=up_axis,
                              meters_per_unit=meters_per_unit, end=float(n * cycles),
                              default_prim=animation.ROOT)
    prov = dict(clip_layer.customLayerData["runner"])
    prov.update(kind="loop", cycles=int(cycles))
    layer.customLayerData = {"runner": prov}
    schema.require()
    out = {"clip": _stage.export(clip_layer, clip, force),
           "manifest": _stage.export(man_layer, manifest, force),
           "run": _stage.export(layer, run, force)}  # the run last: it needs the others
    return out
