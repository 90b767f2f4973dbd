"""Checkpoint files: atomic writes of the algorithm's whole state (``.npz``).

A checkpoint holds the parents (unit-box and gene arrays), their scores, the history and the
random generator's exact state (``bit_generator.state``), so a resumed run is bit for bit the
uninterrupted one. It is written to a temporary file beside the target and moved into place with
``os.replace``: an interruption (Ctrl-C included) leaves the previous checkpoint or the new one,
never a torn file.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["FORMAT", "VERSION", "atomic_write_bytes", "save", "load"]

FORMAT = "runner_usd.evolve.checkpoint"
VERSION = 1


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:  # KeyboardInterrupt too: leave no temporary behind
        tmp.unlink(missing_ok=True)
        raise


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
