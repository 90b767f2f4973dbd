"""Stage plumbing shared by the writers: in-memory layers, stage metadata, atomic export, axes.

Every writer builds its layer in memory (an anonymous layer) and hands it to :func:`export`,
which refuses to overwrite an existing file unless ``force`` and then calls ``layer.Export``
(usd-core writes a temporary file and renames it, so an interrupted write leaves no partial
file; a re-saved .usdc would instead grow in place).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom

from ..errors import InputError, OutputExistsError, ParameterError

__all__ = ["EXTENSIONS", "UP_AXES", "check_output", "new_stage", "set_metadata", "export",
           "basis", "open_stage",
           "usd_error_message"]

EXTENSIONS = (".usda", ".usdc", ".usd")
UP_AXES = ("Y", "Z")


def check_output(path, force: bool = False) -> Path:
    """Check an output path before any work: a USD extension, and no file there unless force.

    Returns
    -------
    Path
    """
    p = Path(path)
    if p.suffix.lower() not in EXTENSIONS:
        raise ParameterError("output", str(p), "a file name ending in " + ", ".join(EXTENSIONS))
    if p.exists() and not force:
        raise OutputExistsError(p)
    if p.exists() and p.is_dir():
        raise ParameterError("output", str(p), "a file path, not a folder")
    return p


def new_stage():
    """A stage on a fresh anonymous (in-memory) layer: ``(stage, layer)``."""
    layer = Sdf.Layer.CreateAnonymous(".usda")
    return Usd.Stage.Open(layer), layer


def set_metadata(stage, *, fps: float, up_axis: str = "Y", meters_per_unit: float = 1.0,
                 start: float = 0.0, end: float = 0.0, default_prim: str | None = None) -> None:
    """Author the stage metadata every runner_usd file carries.

    upAxis, metersPerUnit, timeCodesPerSecond = framesPerSecond = fps (time codes are frame
    numbers), startTimeCode/endTimeCode and defaultPrim.
    """
    check_axes(up_axis, meters_per_unit)
    if not (math.isfinite(fps) and fps > 0):
        raise ParameterError("fps", fps, "a finite number > 0 frames per second")
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if up_axis == "Y" else UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, float(meters_per_unit))
    stage.SetTimeCodesPerSecond(float(fps))
    stage.SetFramesPerSecond(float(fps))
    stage.SetStartTimeCode(float(start))
    stage.SetEndTimeCode(float(end))
    if default_prim:
        stage.SetDefaultPrim(stage.GetPrimAtPath("/" + default_prim))


def set_layer_metadata(layer, *, fps: float, up_axis: str, meters_per_unit: float,
                       end: float, default_prim: str) -> None:
    """:func:`set_metadata` on a bare Sdf layer (for layers authored without a stage)."""
    check_axes(up_axis, meters_per_unit)
    layer.pseudoRoot.SetInfo("upAxis", up_axis)
    layer.pseudoRoot.SetInfo("metersPerUnit", float(meters_per_unit))
    layer.timeCodesPerSecond = fps
    layer.framesPerSecond = fps
    layer.startTimeCode = 0.0
    layer.endTimeCode = float(end)
    layer.defaultPrim = default_prim


def check_axes(up_axis: str, meters_per_unit: float) -> None:
    if up_axis not in UP_AXES:
        raise ParameterError("up_axis", up_axis, "Y or Z")
    if not (math.isfinite(meters_per_unit) and meters_per_unit > 0):
        raise ParameterError("meters_per_unit", meters_per_unit,
                             "a finite number > 0 (1 = metres, 0.01 = centimetres)")


def basis(up_axis: str = "Y", meters_per_unit: float = 1.0) -> tuple[np.ndarray, float]:
    """The change of basis from the model's axes (x forward, y up, metres) to the file's.

    Returns
    -------
    rotation : (3, 3) float64
        Identity for Y up; +90° about x for Z up (y → z, z → −y: x stays forward).
    scale : float
        File units per metre, ``1 / meters_per_unit``.
    """
    check_axes(up_axis, meters_per_unit)
    r = np.eye(3)
    if up_axis == "Z":
        r = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    return r, 1.0 / float(meters_per_unit)


def export(layer, path, force: bool = False) -> Path:
    """Write an in-memory layer to ``path`` atomically (the format follows the extension)."""
    p = check_output(path, force)
    try:
        ok = layer.Export(str(p))
    except Tf.ErrorException as e:
        raise InputError(f"{p}: cannot write: {str(e).strip().splitlines()[-1]}") from None
    if not ok:
        raise InputError(f"{p}: cannot write (layer.Export failed)")
    return p


def open_stage(path):
    """Open a USD file as a stage, turning every failure into one :class:`InputError` line."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such file")
    try:
        stage = Usd.Stage.Open(str(p))
    except Tf.ErrorException as e:
        raise InputError(f"{p}: not a readable USD file ({_first_line(e)})") from None
    if stage is None:
        raise InputError(f"{p}: not a readable USD file")
    return stage


def usd_error_message(e: Exception) -> str:
    """The first message of a ``Tf.ErrorException`` on one line, without C++ decoration."""
    text = str(e)
    msgs = re.findall(r"in file \S+ : '(.*?)'(?=\s*(?:Error in|$))", text, re.S)
    msg = " ".join((msgs[0] if msgs else text).split())
    return re.sub(r"pxrInternal_v\w+?__pxrReserved__::", "", msg)[:300]


_first_line = usd_error_message
