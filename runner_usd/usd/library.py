"""The gait library: one USD asset whose variant sets switch between a batch's runs.

Layout of a written library (``/GaitLibrary`` is the defaultPrim)::

    def Xform "GaitLibrary" (kind = "assembly")
        def SkelRoot "Runner" (kind = "component", variants = {speed = "5ms"})
            variantSet "speed" = {
                "5ms" (variants = {emotion = "beta_0"}) {
                    variantSet "emotion" = {
                        "beta_0"   (references = @./jog/jog.loop.usda@)
                        "brisk"    (references = @./brisk/brisk.loop.usda@)
                        ...

A layout artist picks a gait with two selections on ``/GaitLibrary/Runner``: ``speed`` (the
requested speed: ``5ms``, ``3p5ms`` for 3.5 m/s) and ``emotion`` (the run's ``emotion`` label
from the batch spec, or ``beta_<β>`` such as ``beta_0p45`` when it names none). ``emotion`` is
nested in ``speed``: each speed offers the emotions evolved at that speed and selects its first
by default. Should two runs share a speed and an emotion (e.g. two characters), a third nested
set ``run`` (variants named after the runs) tells them apart.

Each variant references a run's own file (its looping run when the batch wrote one, else its
animation) by a relative asset path, so every gait also stays its own clip file for importers
that bind one animation per skeleton. Runs that failed are left out and listed, with their
reasons, in ``customLayerData["runner"]["failed"]``. The library holds no animation data; its
timeCodesPerSecond and time range are the default gait's (the spec's first that succeeded; USD
rescales a referenced layer with another rate); each gait's range is in ``customLayerData``.

Authored with Sdf only: composing in memory would resolve the relative paths against an
anonymous layer.
"""

from __future__ import annotations

import os
from pathlib import Path

from pxr import Sdf, Vt

from ..errors import InputError, OutputExistsError, ParameterError
from . import animation, schema
from . import stage as _stage

__all__ = ["LIBRARY_ROOT", "RUNNER", "VARIANT_SETS", "write_library", "build_library",
           "library_entries", "variant_prims", "speed_label", "emotion_label"]

LIBRARY_ROOT, RUNNER = "GaitLibrary", animation.ROOT  # prim names
VARIANT_SETS = ("speed", "emotion", "run")  # outer to inner; "run" only where needed


def _number_label(v: float) -> str:
    return f"{float(v):g}".replace("-", "m").replace(".", "p").replace("+", "")


def speed_label(speed: float) -> str:
    """Variant name of a speed: ``5`` -> ``"5ms"``, ``3.5`` -> ``"3p5ms"``."""
    return _number_label(speed) + "ms"


def emotion_label(beta: float) -> str:
    """Variant name of a β when the run names no emotion: ``0.2`` -> ``"beta_0p2"``."""
    return "beta_" + _number_label(beta)


def _rel(target: Path, library: Path) -> str:
    return "./" + Path(os.path.relpath(target.absolute(), library.absolute().parent)).as_posix()


def library_entries(path, runs: list[dict]) -> tuple[list[dict], dict[str, str]]:
    """Which runs go in the library and under which variants.

    Parameters
    ----------
    path : path-like
        The library file (asset paths are relative to its folder).
    runs : list of dict
        Run summaries (``runner_usd.batch.stages.finish_stage``): ``name``, ``status``,
        ``reason``, ``dir``, ``files`` (relative to ``dir``; ``loop`` or ``animation``) and
        ``run`` (the resolved run: ``speed``, ``beta``, ``emotion``).

    Returns
    -------
    entries : list of dict
        ``name``, ``speed``, ``beta``, ``speed_variant``, ``emotion``, ``file`` (Path),
        ``asset`` (relative), ``clip`` ("loop" or "animation"), in ``runs`` order.
    failed : dict of str to str
        Name -> reason of every run left out.
    """
    lib = Path(path)
    entries, failed = [], {}
    for r in runs:
        name = str(r.get("name"))
        if r.get("status") != "ok":
            failed[name] = str(r.get("reason") or r.get("status") or "failed")
            continue
        files, run = r.get("files") or {}, r.get("run") or {}
        clip = "loop" if files.get("loop") else "animation"
        if clip not in files or "dir" not in r:
            raise InputError(f"run {name}: its summary names no animation file")
        f = Path(r["dir"]) / files[clip]
        if not f.is_file():
            raise InputError(f"{f}: no such file (run {name}'s {clip})")
        beta = float(run.get("beta", 0.0))
        entries.append({"name": name, "speed": float(run["speed"]), "beta": beta,
                        "speed_variant": speed_label(run["speed"]),
                        "emotion": str(run.get("emotion") or emotion_label(beta)),
                        "file": f, "asset": _rel(f, lib), "clip": clip})
    return entries, failed


def _layer_info(f: Path) -> dict:
    layer = Sdf.Layer.OpenAsAnonymous(str(f), True)  # metadata only
    if layer is None:
        raise InputError(f"{f}: cannot be read as USD")
    root = layer.pseudoRoot
    return {"fps": float(layer.timeCodesPerSecond), "end": float(layer.endTimeCode),
            "up": str(root.GetInfo("upAxis")), "mpu": float(root.GetInfo("metersPerUnit")),
            "default": str(layer.defaultPrim)}


def build_library(path, runs: list[dict]):
    """The library layer in memory (see the module docstring): ``(layer, entries, failed)``."""
    entries, failed = library_entries(path, runs)
    infos = [_layer_info(e["file"]) for e in entries]
    fps = infos[0]["fps"] if infos else 24.0
    up = infos[0]["up"] if infos else "Y"
    mpu = infos[0]["mpu"] if infos else 1.0
    for e, i in zip(entries, infos, strict=True):
        if (i["up"], i["mpu"]) != (up, mpu):
            raise ParameterError(f"run {e['name']} upAxis/metersPerUnit", f"{i['up']}/{i['mpu']:g}",
                                 f"{up}/{mpu:g} as the library's first gait ({entries[0]['name']})")
        if i["default"] != RUNNER:
            raise InputError(f"{e['file']}: defaultPrim is {i['default']!r}, not {RUNNER!r}")
    # End times in the library's time codes (a referenced layer's rate is rescaled to ours).
    # The stage range is the default gait's, so the default selection validates as a clip.
    for e, i in zip(entries, infos, strict=True):
        e["end"] = i["end"] * fps / i["fps"]
    end = entries[0]["end"] if entries else 0.0

    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.documentation = ("runner_usd gait library: select the variants speed and emotion on "
                           f"/{LIBRARY_ROOT}/{RUNNER}")
    lib = Sdf.PrimSpec(layer, LIBRARY_ROOT, Sdf.SpecifierDef, "Xform")
    lib.SetInfo("kind", "assembly")
    runner = Sdf.PrimSpec(lib, RUNNER, Sdf.SpecifierDef, "SkelRoot")
    runner.SetInfo("kind", "component")

    by_speed: dict[str, list[dict]] = {}
    for e in sorted(entries, key=lambda e: (e["speed"], e["beta"], e["emotion"], e["name"])):
        by_speed.setdefault(e["speed_variant"], []).append(e)
    if by_speed:
        vs_speed = Sdf.VariantSetSpec(runner, "speed")
        runner.variantSetNameList.prependedItems.append("speed")
        for sv, group in by_speed.items():
            vprim = Sdf.VariantSpec(vs_speed, sv).primSpec
            vs_em = Sdf.VariantSetSpec(vprim, "emotion")
            vprim.variantSetNameList.prependedItems.append("emotion")
            by_em: dict[str, list[dict]] = {}
            for e in group:
                by_em.setdefault(e["emotion"], []).append(e)
            for em, same in by_em.items():
                eprim = Sdf.VariantSpec(vs_em, em).primSpec
                if len(same) == 1:
                    eprim.referenceList.prependedItems.append(Sdf.Reference(same[0]["asset"]))
                    same[0]["variants"] = {"speed": sv, "emotion": em}
                    continue
                vs_run = Sdf.VariantSetSpec(eprim, "run")
                eprim.variantSetNameList.prependedItems.append("run")
                for e in same:
                    rprim = Sdf.VariantSpec(vs_run, e["name"]).primSpec
                    rprim.referenceList.prependedItems.append(Sdf.Reference(e["asset"]))
                    e["variants"] = {"speed": sv, "emotion": em, "run": e["name"]}
                eprim.variantSelections["run"] = same[0]["name"]
            vprim.variantSelections["emotion"] = group[0]["emotion"]
        first = entries[0]  # the spec's first gait is the default selection
        runner.variantSelections["speed"] = first["speed_variant"]

    _stage.set_layer_metadata(layer, fps=fps, up_axis=up, meters_per_unit=mpu, end=end,
                              default_prim=LIBRARY_ROOT)
    prov = schema.provenance()
    gaits = {e["name"]: {"speed": e["speed"], "beta": e["beta"], "emotion": e["emotion"],
                         "asset": e["asset"], "clip": e["clip"], "variants": e["variants"],
                         "endTimeCode": e["end"]}
             for e in entries}
    info = {**prov, "kind": "library", "gaits": gaits,
            "failed": Vt.StringArray(sorted(failed))}
    if failed:
        info["failedReasons"] = dict(sorted(failed.items()))
    layer.customLayerData = {"runner": info}
    return layer, entries, failed


def write_library(path, runs: list[dict], force: bool = False) -> Path:
    """Write the gait library of ``runs`` to ``path`` (``.usda``), atomically.

    A library identical to the file already there is not rewritten (its mtime stays), so a
    batch re-run that changed nothing leaves it alone; a different one needs ``force``.

    Parameters
    ----------
    path : path-like
    runs : list of dict
        Run summaries (see :func:`library_entries`).
    force : bool

    Returns
    -------
    Path
    """
    p = Path(path)
    if p.suffix.lower() not in _stage.EXTENSIONS:
        raise ParameterError("library", str(p), "a file name ending in .usda, .usdc or .usd")
    layer, _, _ = build_library(p, runs)
    if p.is_file() and p.suffix.lower() == ".usda":
        try:
            if p.read_text(encoding="utf-8") == layer.ExportToString():
                return p
        except (OSError, UnicodeDecodeError):
            pass
    if p.exists() and not force:
        raise OutputExistsError(p)
    return _stage.export(layer, p, force=True)


def variant_prims(stage) -> list[dict]:
    """Every variant combination of a library stage: ``[{speed, emotion[, run]}, ...]``."""
    layer = stage.GetRootLayer()
    runner = layer.GetPrimAtPath(Sdf.Path(f"/{LIBRARY_ROOT}/{RUNNER}"))
    out: list[dict] = []

    def walk(spec, sel, depth):
        sets = list(spec.variantSets.keys()) if spec is not None else []
        if not sets:
            if sel:
                out.append(dict(sel))
            return
        for name in sets:
            for vname, v in spec.variantSets[name].variants.items():
                walk(v.primSpec, {**sel, name: vname}, depth + 1)

    walk(runner, {}, 0)
    return out
