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

from ..errors import InputError, ParameterError

__all__ = ["Clip", "read_clip", "derive_cm", "parse_frames", "CM_CURRENT", "CM_TARGET", "side_of"]

CM_CURRENT = "runner:cm:current"
CM_TARGET = "runner:cm:target"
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
        """-1 for a left limb joint, +1 for a right one, 0 for the mid-line (by name)."""
        return side_of(self.joint_names[j])

    def index(self, name: str) -> int | None:
        try:
            return self.joint_names.index(name)
        except ValueError:
            return None


def side_of(name: str) -> int:
    n = name.rsplit(":", 1)[-1].lower()  # "mixamorig:LeftArm" -> "leftarm"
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


def _open(source):
    from pxr import Tf, Usd

    from .. import usd as _usd  # noqa: F401  registers RunnerGeneAPI before the stage opens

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


def _find_skeleton(stage, where):
    from pxr import Usd, UsdSkel

    dp = stage.GetDefaultPrim()
    roots = [dp] if dp and dp.IsValid() else []
    roots.append(stage.GetPseudoRoot())
    for root in roots:
        for prim in Usd.PrimRange(root):
            if prim.IsA(UsdSkel.Skeleton):
                return UsdSkel.Skeleton(prim)
    kinds = sorted({p.GetTypeName() or "(untyped)" for p in stage.Traverse()})
    found = ", ".join(kinds) if kinds else "no prims"
    raise InputError(f"{where}: no UsdSkel Skeleton prim (found {found}); a review render "
                     "needs a SkelRoot with a Skeleton")


def _skel_root(skel):
    from pxr import UsdSkel

    p = skel.GetPrim().GetParent()
    while p and p.IsValid() and not p.IsPseudoRoot():
        if p.IsA(UsdSkel.Root):
            return p
        p = p.GetParent()
    return None


def _sample_times(stage, skel_query, start, end, fps, where) -> np.ndarray:
    tcps = float(stage.GetTimeCodesPerSecond())
    if stage.HasAuthoredTimeCodeRange():
        a, b = float(stage.GetStartTimeCode()), float(stage.GetEndTimeCode())
    else:
        anim = skel_query.GetAnimQuery()
        samples = list(anim.GetJointTransformTimeSamples()) if anim else []
        a, b = (float(samples[0]), float(samples[-1])) if samples else (0.0, 0.0)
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


def _axis_matrix(up_axis: str, meters_per_unit: float) -> np.ndarray:
    """Stage space → metres, Y-up, (4, 4) column-vector."""
    c = np.eye(4)
    if up_axis.upper() == "Z":
        c[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]  # z up → y up, y → -z (right-handed)
    c[:3, :3] *= meters_per_unit
    return c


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


def _scalar(meta: dict, *names) -> float | None:
    for n in names:
        v = meta.get(n)
        if isinstance(v, bool):
            continue
        if isinstance(v, int | float) and math.isfinite(float(v)):
            return float(v)
    return None


def _meta(attrs: dict, stage) -> dict:
    from .. import genes

    gene = {}
    for g in genes.GENES:
        v = _scalar(attrs, f"runner:gene:{g.usd_name}")
        if v is not None:
            gene[g.name] = v
    gene_hash = attrs.get("runner:geneHash") or attrs.get("runner:provenance:geneHash")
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
        beta=_scalar(attrs, "runner:beta", "runner:gene:beta"),
        eta=gene.get("eta", _scalar(attrs, "runner:eta")),
        effort=_scalar(attrs, "runner:score:effort", "runner:score:energyRate"),
        gamma=_scalar(attrs, "runner:score:gamma", "runner:score:connectivity"),
        eval=_scalar(attrs, "runner:score:eval"),
    )
    return meta


def _read_cm(prims, name, times, skel_prim, conv, xf_cache_cls):
    for prim in prims:
        if prim is None:
            continue
        attr = prim.GetAttribute(name)
        if not attr or not attr.HasAuthoredValue():
            continue
        out = np.empty((len(times), 3))
        for i, t in enumerate(times):
            v = attr.Get(t)
            if v is None or len(v) != 3:
                raise InputError(f"{prim.GetPath()}.{name}: expected a 3-vector at time "
                                 f"{t:g}, got {v!r}")
            m = np.array(xf_cache_cls(t).GetLocalToWorldTransform(skel_prim)).T
            out[i] = (conv @ m @ np.array([v[0], v[1], v[2], 1.0]))[:3]
        if not np.isfinite(out).all():
            raise InputError(f"{prim.GetPath()}.{name}: not finite")
        return out
    return None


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
    from ..character import JOINTS, SEGMENTS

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
    from pxr import Usd, UsdGeom, UsdSkel

    stage, where = _open(source)
    start, end = parse_frames(frames) if isinstance(frames, str | type(None)) else frames
    skel = _find_skeleton(stage, where)
    root = _skel_root(skel)
    cache = UsdSkel.Cache()
    if root is not None:
        cache.Populate(UsdSkel.Root(root), Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(skel)
    spath = skel.GetPrim().GetPath()
    if not query:
        raise InputError(f"{where}: {spath}: the Skeleton is not valid (check its joints, "
                         "bindTransforms and restTransforms)")
    order = [str(j) for j in query.GetJointOrder()]
    if not order:
        raise InputError(f"{where}: {spath}.joints: empty; a skeleton needs at least one joint")
    parents = np.array(query.GetTopology().GetParentIndices(), dtype=np.int64)
    times = _sample_times(stage, query, start, end, fps, where)

    up = str(UsdGeom.GetStageUpAxis(stage))
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not math.isfinite(mpu) or mpu <= 0:
        raise InputError(f"{where}: metersPerUnit = {mpu!r}; allowed: a number > 0")
    conv = _axis_matrix(up, mpu)
    xf = UsdGeom.XformCache()
    J = len(order)
    world = np.empty((len(times), J, 4, 4))
    for i, t in enumerate(times):
        xf.SetTime(Usd.TimeCode(float(t)))
        m = query.ComputeJointWorldTransforms(xf)
        if len(m) != J:
            raise InputError(f"{where}: {spath}: {len(m)} joint transforms at time {t:g}, "
                             f"expected {J} (the joints array)")
        world[i] = np.asarray(m).transpose(0, 2, 1)  # Gf is row-vector: transpose
    # Conjugate by the unit scale: translations in metres, rotations stay orthonormal.
    unscale = np.diag([1.0 / mpu, 1.0 / mpu, 1.0 / mpu, 1.0])
    world = conv[None, None] @ world @ unscale
    if not np.isfinite(world).all():
        f = int(np.argwhere(~np.isfinite(world).reshape(len(times), -1).all(1))[0, 0])
        raise InputError(f"{where}: {spath}: joint transforms at time {times[f]:g} are not "
                         "finite (NaN or inf in the animation)")

    anim = query.GetAnimQuery()
    prims = [anim.GetPrim() if anim else None, skel.GetPrim(), root]
    attrs = _runner_attributes(prims)
    meta = _meta(attrs, stage)
    custom = {}
    for prim in prims:  # gait info the writer keeps in customData["runner"] (period, metrics)
        if prim is not None and isinstance(prim.GetCustomDataByKey("runner"), dict):
            custom = {**prim.GetCustomDataByKey("runner"), **custom}
    period = custom.get("period")
    meta.update(up_axis=up, meters_per_unit=mpu, custom=custom,
                period=float(period) if isinstance(period, int | float) and period > 0
                else None)
    if not meta["gene_hash"] and isinstance(custom.get("geneHash"), str):
        meta["gene_hash"] = custom["geneHash"]
    name = os.path.splitext(os.path.basename(where))[0] if os.path.sep in where or "." in where \
        else str(stage.GetDefaultPrim().GetName() or "clip")
    clip = Clip(source=where, name=name or "clip", skeleton=str(spath), fps=float(
        stage.GetTimeCodesPerSecond()), times=times,
        joint_names=tuple(j.rsplit("/", 1)[-1] for j in order), parents=parents, world=world,
        meta=meta)
    cur = _read_cm(prims, CM_CURRENT, times, skel.GetPrim(), conv, UsdGeom.XformCache)
    tar = _read_cm(prims, CM_TARGET, times, skel.GetPrim(), conv, UsdGeom.XformCache)
    if cur is not None and tar is not None:
        clip.cm_source = "file"
    elif cur is not None:
        clip.cm_source = "file current, target approximated"
    dcur, dtar = (None, None) if (cur is not None and tar is not None) else derive_cm(clip)
    clip.cm_current = cur if cur is not None else dcur
    clip.cm_target = tar if tar is not None else dtar
    return clip
