"""A clip as the review sees it: what UsdSkel evaluation of a USD file gives, as arrays.

Reads any file with a UsdSkel Skeleton: ``UsdSkel.Cache`` → ``SkeletonQuery`` →
``ComputeJointWorldTransforms(UsdGeom.XformCache(t))`` at each sampled time code, so the figure
includes every transform above the skeleton (e.g. travelling root motion on the SkelRoot's
``xformOp:translate``). Nothing here knows about the model's Python objects: a review shows what
a studio ingests. Positions are converted to metres and Y-up (the stage's ``metersPerUnit`` and
``upAxis``), so the renderer has one convention: x forward, y up, z to the runner's right.

Metadata comes from ``runner:*`` attributes (the RunnerGeneAPI schema, read as plain attributes so
the schema plugin is not needed) on the SkelAnimation, the Skeleton or the SkelRoot.
The centre of mass per frame comes from ``runner:cm:current`` and ``runner:cm:target`` (time-sampled
``double3``/``float3`` in the Skeleton's space, on any of those prims) when the file has them;
otherwise it is derived from the joints (:func:`derive_cm`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from .. import genes
from ..character import JOINTS, SEGMENTS
from ..errors import ParameterError
from ..usd import schema
from ..usd.skel_read import CM_CURRENT, CM_TARGET, read_skel, time_range  # noqa: F401  (re-exported for readers)

__all__ = ["Clip", "read_clip", "derive_cm", "parse_frames", "CM_CURRENT", "CM_TARGET", "side_of"]

_MAX_FRAMES = 1_000_000  # a sanity bound on a requested range


@dataclass
class Clip:
    """One skeleton's animation, evaluated from a USD file.

    Attributes
    ----------
    source : str
        The file (or layer identifier) it was read from.
    name : str
        Clip name for burn-ins and file names (the file's stem).
    skeleton : str
        Prim path of the Skeleton that was evaluated.
    fps : float
        Stage timeCodesPerSecond (time codes per second).
    times : (F,) float64
        Time codes sampled.
    joint_names : tuple of str, length J
        Last element of each joint path.
    parents : (J,) int64
        Parent index per joint, -1 for roots.
    world : (F, J, 4, 4) float64
        Joint world transforms, column-vector convention, metres, Y-up.
    meta : dict
        ``runner:*`` attribute values by full name, plus ``gene`` (name → value for the genes of
        :mod:`runner_usd.genes` found), ``gene_hash`` (or None), ``speed``, ``beta``, ``eta``,
        ``effort`` (E_r), ``gamma``, ``eval`` (floats or None), ``up_axis``,
        ``meters_per_unit``, ``period`` (s, gait cycle, or None) and ``custom`` (the
        ``customData["runner"]`` dictionary of the prims, e.g. gait metrics).
    cm_current, cm_target : (F, 3) float64 or None
        Centre of mass, metres, Y-up world.
    cm_source : str
        ``"file"`` when both series are read from the file, ``"file current, target
        approximated"`` when the file has only the current CM, ``"joints"`` when derived.
    meshes : list of dict
        The skeleton's skinned meshes, deformed (:attr:`runner_usd.usd.skel_read.Skel.meshes`).
    joint_roles : tuple of str
        Each joint's role where the file records its body (:attr:`runner_usd.usd.skel_read.Skel.
        joint_roles`), else (): :meth:`index` then finds roles by name.
    """

    source: str
    name: str
    skeleton: str
    fps: float
    times: np.ndarray
    joint_names: tuple
    parents: np.ndarray
    world: np.ndarray
    meta: dict = field(default_factory=dict)
    cm_current: np.ndarray | None = None
    cm_target: np.ndarray | None = None
    cm_source: str = "joints"
    meshes: list = field(default_factory=list)
    joint_roles: tuple = ()

    @property
    def num_frames(self) -> int:
        return len(self.times)

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def positions(self) -> np.ndarray:
        """World joint positions, (F, J, 3) float64, m."""
        return self.world[..., :3, 3]

    @property
    def root_positions(self) -> np.ndarray:
        """World position of the first root joint, (F, 3) float64, m."""
        return self.positions[:, int(np.argmax(self.parents < 0))]

    def side(self, j: int) -> int:
        """-1 for a left limb joint, +1 for a right one, 0 for the mid-line (by role or name)."""
        return side_of((self.joint_roles or self.joint_names)[j])

    def index(self, name: str) -> int | None:
        """The joint that plays role ``name`` (where the file records roles) or is called
        ``name``; None if none."""
        for names in (self.joint_roles, self.joint_names):
            if name in names:
                return names.index(name)
        return None


def side_of(name: str) -> int:
    # "mixamorig:LeftArm" (or "mixamorig_LeftArm", as USD exporters write it) -> "leftarm"
    n = name.rsplit(":", 1)[-1].lower().removeprefix("mixamorig_")
    if n.startswith(("l_", "l.", "left")) or n.endswith(("_l", ".l")):
        return -1
    if n.startswith(("r_", "r.", "right")) or n.endswith(("_r", ".r")):
        return 1
    return 0


def parse_frames(text: str | None) -> tuple[float | None, float | None]:
    """``"A:B"`` (either side may be empty) or ``"N"`` to a (start, end) pair of time codes."""
    if text is None or text.strip() in ("", ":"):
        return None, None
    s = text.strip()
    try:
        if ":" in s:
            a, b = s.split(":", 1)
            out = (float(a) if a.strip() else None, float(b) if b.strip() else None)
        else:
            out = (float(s), float(s))
    except ValueError:
        raise ParameterError("--frames", text, "A:B, A:, :B or N with numbers A <= B") from None
    if any(v is not None and not math.isfinite(v) for v in out) or (
            None not in out and out[0] > out[1]):
        raise ParameterError("--frames", text, "A:B with finite numbers A <= B")
    return out


def _sample_times(stage, skel_query, start, end, fps, where) -> np.ndarray:
    tcps = float(stage.GetTimeCodesPerSecond())
    a, b = time_range(stage, skel_query)
    lo, hi = a, b
    a = a if start is None else start
    b = b if end is None else end
    if a < lo - 1e-9 or b > hi + 1e-9:
        raise ParameterError("--frames", f"{a:g}:{b:g}",
                             f"a range within the file's time codes {lo:g}:{hi:g}", where)
    if b < a:
        raise ParameterError("--frames", f"{a:g}:{b:g}", "a range with start <= end", where)
    if fps is not None and (not math.isfinite(fps) or fps <= 0):
        raise ParameterError("--fps", fps, "a number > 0 (frames per second)", where)
    step = tcps / fps if fps else 1.0
    n = int(math.floor((b - a) / step + 1e-9)) + 1
    if n > _MAX_FRAMES:
        raise ParameterError("--frames", f"{a:g}:{b:g}", f"at most {_MAX_FRAMES} frames", where)
    return a + step * np.arange(n, dtype=np.float64)


def _scalar(meta: dict, *names) -> float | None:
    for n in names:
        v = meta.get(n)
        if isinstance(v, bool):
            continue
        if isinstance(v, int | float) and math.isfinite(float(v)):
            return float(v)
    return None


def _meta(attrs: dict, stage) -> dict:
    gene = {}
    for a in schema.GENE_ATTRS:
        v = _scalar(attrs, a.name)
        if v is not None:
            gene[a.key] = v
    score = {a.key: a.name for a in schema.SCORE_ATTRS}
    gene_hash = None
    if not gene_hash:
        cld = stage.GetRootLayer().customLayerData or {}
        runner = cld.get("runner", {}) if isinstance(cld, dict) else {}
        gene_hash = runner.get("geneHash") or runner.get("gene_hash")
    if not gene_hash and len(gene) == genes.G:
        gene_hash = genes.gene_hash(np.array([gene[n] for n in genes.NAMES]))
    meta = dict(attrs)
    meta.update(
        gene=gene, gene_hash=str(gene_hash) if gene_hash else None,
        speed=gene.get("speed"),
        beta=_scalar(attrs, schema.BETA_ATTR.name),
        eta=gene.get("eta"),
        effort=_scalar(attrs, score["effort"]),
        gamma=_scalar(attrs, score["gamma"]),
        eval=_scalar(attrs, score["eval"]),
    )
    return meta


def derive_cm(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass from joint positions when the file does not store it.

    Current CM: eq 10 over the character's segment mass points (Winter 2009 fractions,
    :data:`runner_usd.character.SEGMENTS`) when the skeleton has the character's joint names,
    else the mean of the joint positions. Target CM: eq 9 approximated from what a file shows —
    the lower ankle (the supporting foot), on the ground — or the root projected to the ground
    when there are no ankles.

    Returns
    -------
    cm_current, cm_target : (F, 3) float64, m
    """
    pos = clip.positions
    idx = [clip.index(n) for n in JOINTS]
    if None not in idx:
        p = pos[:, idx]
        prox = np.array([s.proximal for s in SEGMENTS])
        dist = np.array([s.distal for s in SEGMENTS])
        frac = np.array([s.com_fraction for s in SEGMENTS])
        mass = np.array([s.mass_fraction for s in SEGMENTS])
        com = p[:, prox] + (p[:, dist] - p[:, prox]) * frac[None, :, None]
        current = (com * mass[None, :, None]).sum(1) / mass.sum()  # eq 10
    else:
        current = pos.mean(axis=1)
    ankles = [clip.index(n) for n in ("l_ankle", "r_ankle")]
    if None not in ankles:
        a = pos[:, ankles]  # (F, 2, 3)
        low = np.argmin(a[..., 1], axis=1)
        target = a[np.arange(len(a)), low].copy()
    else:
        target = clip.root_positions.copy()
    target[:, 1] = 0.0
    return current, target


def read_clip(source, frames: str | tuple | None = None, fps: float | None = None) -> Clip:
    """Evaluate a USD file's skeleton at every sampled time code.

    Parameters
    ----------
    source : str, os.PathLike or pxr.Usd.Stage
        A USD file (any format), or an open stage (tests use in-memory stages).
    frames : str or (start, end) or None
        Time-code range, inclusive (``"A:B"``); None: the stage's start..end time codes.
    fps : float, optional
        Sampling rate, frames per second of *output*; None: one sample per time code.

    Returns
    -------
    Clip

    Raises
    ------
    InputError
        Missing or unreadable file, no Skeleton, an invalid skeleton, non-finite transforms.
    ParameterError
        A bad frame range or fps.
    """
    start, end = parse_frames(frames) if isinstance(frames, str | type(None)) else frames
    sk = read_skel(source, lambda st, q, where: _sample_times(st, q, start, end, fps, where))
    stage, where, custom = sk.stage, sk.where, sk.custom
    meta = _meta(sk.attrs, stage)
    period = custom.get("period")
    meta.update(up_axis=sk.up_axis, meters_per_unit=sk.meters_per_unit, custom=custom,
                period=float(period) if isinstance(period, int | float) and period > 0
                else None)
    if not meta["gene_hash"] and isinstance(custom.get("geneHash"), str):
        meta["gene_hash"] = custom["geneHash"]
    name = os.path.splitext(os.path.basename(where))[0] if os.path.sep in where or "." in where \
        else str(stage.GetDefaultPrim().GetName() or "clip")
    clip = Clip(source=where, name=name or "clip", skeleton=sk.skeleton, fps=sk.tcps,
                times=sk.times, joint_names=sk.joint_names, parents=sk.parents, world=sk.world,
                meta=meta, meshes=sk.meshes, joint_roles=sk.joint_roles)
    cur, tar = sk.cm.get(CM_CURRENT), sk.cm.get(CM_TARGET)
    if cur is not None and tar is not None:
        clip.cm_source = "file"
    elif cur is not None:
        clip.cm_source = "file current, target approximated"
    dcur, dtar = (None, None) if (cur is not None and tar is not None) else derive_cm(clip)
    clip.cm_current = cur if cur is not None else dcur
    clip.cm_target = tar if tar is not None else dtar
    return clip
