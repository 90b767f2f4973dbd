"""A run's deliverables in one call: gene asset, animation and (optionally) a looping run.

``evolve`` writes them when it finds a gene; ``replay`` writes the animation again from the gene
asset alone. Both go through :func:`write_delivery` / :func:`animation_options`, so the same gene
gives the same animation bytes. The gene asset records how the animation was written (fps,
cycles, up axis, units, root motion, format) and the run's gait metrics in its
``customLayerData["runner"]``; the metrics are a deterministic function of the Motion, kept so
that a replay writes the identical file even where it does not recompute them.

Nothing here runs the model: callers pass the Motion.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass
from pathlib import Path

from pxr import Sdf

from ..character import default_character
from ..errors import ParameterError
from ..motion import Motion
from . import animation, gene_asset, loop
from . import stage as _stage

__all__ = ["Delivery", "write_delivery", "read_delivery_options", "animation_options", "paths",
           "writer_provenance"]


@dataclass(frozen=True)
class Delivery:
    """How a run is delivered.

    Attributes
    ----------
    fps : float
        Frames per second (time codes are frames).
    cycles : int
        Gait cycles in the animation file.
    up_axis : {"Y", "Z"}
    meters_per_unit : float
    root_motion : {"travel", "in_place"}
    format : {"usda", "usdc"}
        The animation's format (gene assets are always .usda).
    loop_cycles : int
        Cycles of the looping run (value clips); 0 writes no loop.
    """

    fps: float = 24.0
    cycles: int = 1
    up_axis: str = "Y"
    meters_per_unit: float = 1.0
    root_motion: str = "travel"
    format: str = "usda"
    loop_cycles: int = 0

    def check(self) -> Delivery:
        _stage.check_axes(self.up_axis, self.meters_per_unit)
        if self.root_motion not in animation.ROOT_MOTIONS:
            raise ParameterError("root_motion", self.root_motion,
                                 " or ".join(animation.ROOT_MOTIONS))
        if self.format not in ("usda", "usdc"):
            raise ParameterError("format", self.format, "usda or usdc")
        if not (1 <= int(self.cycles) <= 1000):
            raise ParameterError("cycles", self.cycles, "[1, 1000]")
        if not (0 <= int(self.loop_cycles) <= 10000):
            raise ParameterError("loop_cycles", self.loop_cycles, "[0, 10000]")
        if not (1 <= float(self.fps) <= 1000):
            raise ParameterError("fps", self.fps, "[1, 1000]")
        return self

    def to_dict(self) -> dict:
        d = asdict(self)
        return {"fps": float(d["fps"]), "cycles": int(d["cycles"]), "upAxis": d["up_axis"],
                "metersPerUnit": float(d["meters_per_unit"]), "rootMotion": d["root_motion"],
                "format": d["format"], "loopCycles": int(d["loop_cycles"])}

    @classmethod
    def from_dict(cls, d) -> Delivery:
        return cls(fps=float(d.get("fps", 24.0)), cycles=int(d.get("cycles", 1)),
                   up_axis=str(d.get("upAxis", "Y")),
                   meters_per_unit=float(d.get("metersPerUnit", 1.0)),
                   root_motion=str(d.get("rootMotion", "travel")),
                   format=str(d.get("format", "usda")),
                   loop_cycles=int(d.get("loopCycles", 0))).check()


def paths(directory, name: str, delivery: Delivery) -> dict[str, Path]:
    """File names of a run: ``<name>.gene.usda``, ``<name>.<format>``, ``<name>.loop.usda``."""
    d = Path(directory)
    out = {"gene": d / f"{name}.gene.usda", "animation": d / f"{name}.{delivery.format}"}
    if delivery.loop_cycles:
        out["loop"] = d / f"{name}.loop.usda"
    return out


def animation_options(delivery: Delivery, *, beta, scores, provenance, metrics,
                      character=None) -> dict:
    """The keyword arguments of :func:`runner_usd.usd.animation.write_animation` for a run."""
    return {"up_axis": delivery.up_axis, "meters_per_unit": delivery.meters_per_unit,
            "root_motion": delivery.root_motion, "beta": beta, "scores": scores,
            "provenance": provenance, "metrics": metrics, "character": character}


def writer_provenance(provenance) -> dict:
    """The keys a caller may give (library versions are always added by the writers)."""
    p = dict(provenance or {})
    return {k: p[k] for k in ("seed", "generation", "spec") if p.get(k) is not None}


def write_delivery(directory, name: str, motion: Motion, *, beta: float = 0.0, scores=None,
                   provenance=None, metrics=None, delivery: Delivery | None = None,
                   character=None, force: bool = False) -> dict[str, Path]:
    """Write a run's gene asset, animation and optional looping run.

    Every output is checked for existence first (nothing is written when one exists and
    ``force`` is False), each is exported atomically, and the gene asset is written last, so a
    gene asset on disk means its animation is complete.

    Parameters
    ----------
    directory : path
    name : str
        File-name stem (letters, digits, ``_``, ``-``, ``.``).
    motion : Motion
        The gene's motion, ``delivery.cycles`` cycles at ``delivery.fps``.
    beta, scores, provenance, metrics
        As for :func:`runner_usd.usd.animation.build_layer`.
    delivery : Delivery, optional
    character : runner_usd.character.Character, optional
        The body the motion ran on (default: the adult), recorded in every file.

    Returns
    -------
    dict of str to Path
        ``gene``, ``animation`` and, with loop cycles, ``loop`` and ``clip``, ``manifest``.
    """
    dl = (delivery or Delivery()).check()
    if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", name or ""):
        raise ParameterError("name", name, "letters, digits, '_', '-' and '.' (a file name)")
    if abs(motion.fps - dl.fps) > 1e-9 or motion.cycles != dl.cycles:
        raise ParameterError("motion", f"{motion.cycles} cycles at {motion.fps:g} fps",
                             f"{dl.cycles} cycles at {dl.fps:g} fps (the delivery options)")
    out = paths(directory, name, dl)
    for p in out.values():
        _stage.check_output(p, force)
    prov = writer_provenance(provenance)
    if character is None:
        character = default_character()
    opts = animation_options(dl, beta=beta, scores=scores, provenance=prov, metrics=metrics,
                             character=character)
    written = {"animation": animation.write_animation(motion, out["animation"], force=force,
                                                      **opts)}
    if dl.loop_cycles:
        opts.pop("root_motion")
        written.update(loop.write_loop(motion, out["loop"], cycles=dl.loop_cycles, force=force,
                                       **opts))
        written["loop"] = written.pop("run")
    written["gene"] = gene_asset.write_gene_asset(
        out["gene"], motion.gene, beta=beta, scores=scores, provenance=prov, force=force,
        extra={"delivery": dl.to_dict(), "metrics": dict(metrics or {})}, character=character)
    return written


def read_delivery_options(path) -> tuple[Delivery, dict]:
    """The delivery options and gait metrics a gene asset recorded (defaults if none)."""
    layer = Sdf.Layer.OpenAsAnonymous(str(path), True)  # metadata only
    info = dict(layer.customLayerData.get("runner", {})) if layer else {}
    return Delivery.from_dict(info.get("delivery", {})), dict(info.get("metrics", {}))
