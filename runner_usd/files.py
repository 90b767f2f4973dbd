"""Writing files safely: build beside the target, then rename into place (the one home).

A reader never sees a half-written file: the bytes go to a temporary file in the target's own
folder (a rename within one file system is atomic) that :func:`commit` moves into place with
``os.replace``; an interruption (Ctrl-C included) leaves the old file or the new one, and the
temporary is removed. USD layers are exported the same way by usd-core itself
(:func:`runner_usd.usd.stage.export`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

__all__ = ["temp_path", "commit", "discard", "atomic_write_bytes", "write_json", "plain"]


def temp_path(path, suffix: str = "") -> Path:
    """A temporary name beside ``path`` (hidden, with this process's id); ``suffix`` keeps an
    extension for writers that choose the format by it (e.g. ``".png"``)."""
    p = Path(path)
    return p.with_name(f".{p.name}.{os.getpid()}.tmp{suffix}")


def commit(tmp, path) -> Path:
    """Move a finished temporary file into place."""
    os.replace(tmp, path)
    return Path(path)


def discard(tmp) -> None:
    """Remove a temporary file if it is there."""
    Path(tmp).unlink(missing_ok=True)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace`` (fsynced)."""
    tmp = temp_path(path)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        commit(tmp, path)
    except BaseException:  # KeyboardInterrupt too: leave no temporary behind
        discard(tmp)
        raise


def plain(v):
    """A numpy scalar or array, or a path, as plain JSON data (``json.dumps(default=plain)``)."""
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    raise TypeError(f"not JSON: {type(v).__name__}")


def write_json(path, data, indent: int = 2) -> Path:
    """Write ``data`` as sorted JSON (no NaN or Infinity, numpy values made plain), atomically."""
    text = json.dumps(data, indent=indent, sort_keys=True, allow_nan=False, default=plain) + "\n"
    atomic_write_bytes(path, text.encode("utf-8"))
    return Path(path)
