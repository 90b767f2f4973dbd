"""Two clips side by side in one review movie, in sync: frame k of each at the same time.

Each half is rendered from its own USD file (its own follow camera) with its own burn-in; the
movie lasts as long as the longer clip, a looping clip playing round again (its seam frame once
per cycle) and any other clip holding its last frame.
"""

from __future__ import annotations

import os

import numpy as np

from .. import __version__
from ..errors import InputError, OutputExistsError, ParameterError
from . import frames as fr
from . import gl
from .movie import CODECS, MovieWriter, check_codec
from .render import parse_size, progress_bar, render_frame

__all__ = ["compare_movie"]


def _frame_index(clip, k: int) -> int:
    """Which of the clip's frames shows at movie frame ``k``."""
    F = clip.num_frames
    if k < F:
        return k
    if bool(clip.meta.get("custom", {}).get("looped")) and F > 1:
        return 1 + (k - 1) % (F - 1)  # the seam (frame F-1 = frame 0) shows once per cycle
    return F - 1


def compare_movie(a: str, b: str, out: str, *, size=(1280, 720), camera: str = "side",
                  codec: str = "h264", cycles: int = 1, force: bool = False,
                  progress: bool = True, gl_platform: str | None = None) -> dict:
    """Render clips ``a`` and ``b`` side by side into the movie ``out``.

    Parameters
    ----------
    a, b : str
        USD files with a UsdSkel Skeleton; they must share a frame rate.
    out : str
        The movie (``.mp4``; ``.mov`` with ``codec="prores"``).
    size : (int, int) or str
        Size of each half, px (the movie is twice as wide); even.
    cycles : int
        Plays of the longer clip.

    Returns
    -------
    dict
        ``movie``, ``frames``, ``fps``, ``size`` (the movie's), and each clip's ``name``.
    """
    # deferred: usd-core (pxr), loaded on first use
    from .clip import read_clip
    from .scene import ReviewScene

    w, h = parse_size(size)
    check_codec(codec)
    if w % 2 or h % 2:
        raise ParameterError("--size", f"{w}x{h}", "an even width and height (4:2:0 video)")
    if not str(out).endswith(CODECS[codec][4]):
        raise ParameterError("--out", out, f"a {CODECS[codec][4]} file for codec {codec}")
    if isinstance(cycles, bool) or not isinstance(cycles, int) or not 1 <= cycles <= 1000:
        raise ParameterError("--cycles", cycles, "an integer in [1, 1000]")
    if os.path.exists(out) and not force:
        raise OutputExistsError(out)
    gl.select(gl_platform)
    clips = [read_clip(a), read_clip(b)]
    if abs(clips[0].fps - clips[1].fps) > 1e-9:
        raise ParameterError(b, f"{clips[1].fps:g} frames/s",
                             f"the frame rate of {a} ({clips[0].fps:g} frames/s)")
    scenes = [ReviewScene(c, camera, w / h) for c in clips]
    longest = max(clips, key=lambda c: c.num_frames)
    n = longest.num_frames + (cycles - 1) * max(1, longest.num_frames - 1)

    each = " | ".join(f"gene {c.meta.get('gene_hash')} speed {c.meta.get('speed')} m/s "
                      f"beta {c.meta.get('beta')}" for c in clips)
    tags = {"title": f"{clips[0].name} | {clips[1].name}",
            "comment": f"runner_usd {__version__}; {each}",
            "description": f"{os.path.basename(a)} | {os.path.basename(b)}"}
    try:
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    except OSError as e:
        raise InputError(f"{out}: cannot create its folder ({e.strerror or e})") from None
    mw = MovieWriter(str(out), clips[0].fps, 2 * w, h, codec, metadata=tags, force=force)
    bar = progress_bar(n, progress, "compare")
    try:
        for k in range(n):
            halves = []
            for c, s in zip(clips, scenes, strict=True):
                i = _frame_index(c, k)
                pix = render_frame(s, i, w, h)
                meta = fr.header(c.meta, c.source, c.name, i, float(c.times[i]))
                halves.append(fr.burned(pix, fr.burn_in_lines(meta)))
            mw.add(np.concatenate(halves, axis=1))
            bar.update(1)
        path = mw.close()
    except BaseException:
        mw.abort()
        raise
    finally:
        bar.close()
    return {"movie": path, "frames": n, "fps": clips[0].fps, "size": [2 * w, h],
            "clips": [c.name for c in clips]}
