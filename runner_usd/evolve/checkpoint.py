"""Checkpoint files: atomic writes of the algorithm's whole state (``.npz``).

A checkpoint holds the parents (unit-box and gene arrays), their scores, the history and the
random generator's exact state (``bit_generator.state``), so a resumed run is bit for bit the
uninterrupted one. It is written atomically (:func:`runner_usd.files.atomic_write_bytes`): an
interruption (Ctrl-C included) leaves the previous checkpoint or the new one, never a torn file.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..files import atomic_write_bytes

__all__ = ["FORMAT", "VERSION", "save", "load"]

FORMAT = "runner_usd.evolve.checkpoint"
VERSION = 1


def save(path, arrays: dict[str, np.ndarray], meta: dict) -> None:
    """Write arrays and JSON metadata as one ``.npz``, atomically.

    Parameters
    ----------
    path : path-like
    arrays : dict of str to ndarray
        Numeric/bool arrays (no objects: the file loads without pickle).
    meta : dict
        JSON-serialisable; finite floats only.
    """
    buf = io.BytesIO()
    doc = dict(meta, format=FORMAT, version=VERSION)
    np.savez(buf, meta=np.array(json.dumps(doc, sort_keys=True, allow_nan=False)), **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load(path) -> tuple[dict[str, np.ndarray], dict]:
    """Read a checkpoint written by :func:`save`.

    Raises
    ------
    InputError
        Missing, unreadable, or not a checkpoint of this format and version.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise InputError(f"{path}: no such checkpoint") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise InputError(f"{path}: not a readable evolve checkpoint ({e})") from None
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except (KeyError, ValueError) as e:
        raise InputError(f"{path}: not an evolve checkpoint (no metadata: {e})") from None
    if meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise InputError(f"{path}: format {meta.get('format')!r} version {meta.get('version')!r};"
                         f" expected {FORMAT!r} version {VERSION}")
    return arrays, meta
