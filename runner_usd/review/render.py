"""Rendering a whole clip to review files, on the process's renderer (:mod:`.offscreen`).

:func:`render_clip` reads the USD file (:func:`~runner_usd.review.clip.read_clip`), builds the
scene once, poses and renders each frame while a writer thread encodes the previous ones, then
makes the contact sheet, strobe and plots asked for.
"""

from __future__ import annotations

import os
import time

import numpy as np

from .. import __version__
from ..errors import InputError, OutputExistsError, ParameterError
from . import frames as frames_mod
from . import gl
from .movie import MovieWriter, check_codec, movie_path
from .offscreen import SHADOW_FLAGS, gl_info, render_frame, renderer

__all__ = ["renderer", "render_frame", "render_clip", "parse_size", "gl_info", "SHADOW_FLAGS",
           "progress_bar"]

_MAX_SIDE = 8192  # px


def parse_size(text) -> tuple[int, int]:
    """``"640x360"`` or a (w, h) pair to ints in [16, 8192]."""
    try:
        w, h = (text.lower().split("x") if isinstance(text, str) else text)
        w, h = int(w), int(h)
    except (ValueError, TypeError):
        raise ParameterError("--size", text, "WIDTHxHEIGHT in pixels, e.g. 640x360") from None
    if not (16 <= w <= _MAX_SIDE and 16 <= h <= _MAX_SIDE):
        raise ParameterError("--size", text, f"WIDTHxHEIGHT, each 16..{_MAX_SIDE} px")
    return w, h


def _frame_numbers(clip, fps) -> np.ndarray:
    step = clip.fps / fps if fps else 1.0
    return np.round(clip.times / step).astype(np.int64)


def render_clip(source, out_dir: str, *, frames=None, size=(640, 360), fps: float | None = None,
                camera: str = "side", follow: bool = True, formats=("png",),
                burn_in: bool = False,
                sheet: bool = False, strobe: bool = False, plots: bool = False,
                history: str | None = None, force: bool = False, progress: bool = True,
                gl_platform: str | None = None, movie: bool = False, cycles: int = 1,
                codec: str = "h264", soft_shadows: bool = True) -> dict:
    """Render a USD clip to review files.

    Parameters
    ----------
    source : str or pxr.Usd.Stage
        A USD file with a UsdSkel Skeleton.
    out_dir : str
        Created if missing. Frames go to ``NAME.NNNN.EXT``; sheets and plots to ``NAME.*.png``.
    frames : str, optional
        Time-code range ``"A:B"``, inclusive; default the stage's range.
    size : (int, int) or str
        Width, height in px.
    fps : float, optional
        Output frame rate (default: one frame per time code).
    camera : {"side", "three-quarter"}
    follow : bool
        The camera follows the runner (default); False: a fixed camera at the clip's middle.
    formats : sequence of {"exr", "png", "jpg"}
        Frame formats; an empty sequence writes no frames (sheets and plots only).
    burn_in, sheet, strobe, plots : bool
        Burn-in text; a contact sheet; a strobe image of one cycle; CM and joint-angle plots.
    history : str, optional
        A JSON file with a fitness history, plotted to ``NAME.fitness.png``.
    force : bool
        Overwrite existing files.
    progress : bool
        A tqdm progress bar on stderr.
    gl_platform : {"auto", "egl", "osmesa"}, optional
    movie : bool
        Also encode the frames, with their burn-in, into ``NAME.mp4`` (``.mov`` for ProRes)
        at the clip's frame rate (:mod:`runner_usd.review.movie`).
    cycles : int
        How many times the movie plays a looping clip (its seam frame is shown once per cycle).
    codec : {"h264", "prores"}
    soft_shadows : bool
        Soft shadows (default) or hard ones; one shadow-map pass either way, about the same
        time per frame.

    Returns
    -------
    dict
        A summary (JSON-ready): ``out_dir``; ``files`` (first and last frame, the frame
        pattern, and each sheet or plot made); ``sheet`` and ``strobe`` paths when made,
        ``strobe_info`` (frames shown); frame count, size, timing, GL platform, metadata.
    """
    # deferred: usd-core (pxr), loaded on first use
    from .clip import read_clip

    width, height = parse_size(size)
    fmts = frames_mod.parse_formats(formats) if formats else ()
    if movie:
        check_codec(codec)
        if width % 2 or height % 2:
            raise ParameterError("--size", f"{width}x{height}",
                                 "an even width and height for a movie (4:2:0 video)")
        if isinstance(cycles, bool) or not isinstance(cycles, int) or not 1 <= cycles <= 1000:
            raise ParameterError("--cycles", cycles, "an integer in [1, 1000]")
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise ParameterError("--fps", fps, "a number > 0 (frames per second)")
    needs_gl = bool(fmts or sheet or strobe or movie)
    if needs_gl:
        gl.select(gl_platform)  # before anything imports OpenGL
    clip = read_clip(source, frames, fps)
    name = clip.name
    numbers = _frame_numbers(clip, fps)
    paths = [{f: frames_mod.frame_path(out_dir, name, int(n), f) for f in fmts} for n in numbers]
    extra = {}
    if sheet:
        extra["sheet"] = os.path.join(out_dir, f"{name}.sheet.png")
    if strobe:
        extra["strobe"] = os.path.join(out_dir, f"{name}.strobe.png")
    if plots:
        extra["cm_plot"] = os.path.join(out_dir, f"{name}.cm.png")
        extra["angles_plot"] = os.path.join(out_dir, f"{name}.angles.png")
    if history:
        extra["fitness_plot"] = os.path.join(out_dir, f"{name}.fitness.png")
    if movie:
        extra["movie"] = movie_path(out_dir, name, codec)
    if not force:
        for p in [*(q for d in paths for q in d.values()), *extra.values()]:
            if os.path.exists(p):
                raise OutputExistsError(p)
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as e:
        raise InputError(f"{out_dir}: cannot create the output folder "
                         f"({e.strerror or type(e).__name__})") from None

    t0 = time.perf_counter()
    summary = {"source": clip.source, "out_dir": os.path.abspath(out_dir), "clip": name,
               "frames": int(clip.num_frames), "first_frame": int(numbers[0]),
               "last_frame": int(numbers[-1]), "size": [width, height], "camera": camera,
               "follow": bool(follow),
               "fps": float(fps or clip.fps), "formats": list(fmts),
               "gene_hash": clip.meta.get("gene_hash"), "speed": clip.meta.get("speed"),
               "beta": clip.meta.get("beta"), "eta": clip.meta.get("eta"),
               "effort": clip.meta.get("effort"), "cm_source": clip.cm_source, "files": {}}
    render_s = 0.0
    if fmts or sheet or movie:
        # deferred: usd-core (pxr), loaded on first use
        from .scene import ReviewScene
        from .sheet import SHEET_TILE_W

        view, first = _whole_view(source, clip, frames, fps)
        scene = ReviewScene(view, camera, width / height, follow=follow,
                            soft_shadows=soft_shadows)
        mw = None
        looped = bool(clip.meta.get("custom", {}).get("looped")) and clip.num_frames > 1
        if movie:
            m = clip.meta
            tags = {"title": name, "description": os.path.basename(clip.source),
                    "comment": f"runner_usd {__version__}; gene {m.get('gene_hash')} speed "
                               f"{m.get('speed')} m/s beta {m.get('beta')} eta {m.get('eta')} "
                               f"E_r {m.get('effort')}"}
            mw = MovieWriter(extra["movie"], float(fps or clip.fps), width, height, codec,
                             metadata=tags, force=force)
        writer = frames_mod.FrameWriter(fmts, burn_in=burn_in,
                                        thumbnails=SHEET_TILE_W if sheet else 0, movie=mw,
                                        keep_movie_frames=movie and cycles > 1)
        bar = progress_bar(clip.num_frames, progress, name)
        tr = time.perf_counter()
        try:
            try:
                for i in range(clip.num_frames):
                    pix = render_frame(scene, first + i, width, height)
                    meta = frames_mod.header(clip.meta, clip.source, name, int(numbers[i]),
                                             float(clip.times[i]))
                    writer.put(pix, paths[i], meta, i)
                    bar.update(1)
            finally:
                bar.close()
                writer.close()
            if mw is not None:
                # a looping clip plays again from its second frame (the seam shows once)
                again = writer.movie_frames[1:] if looped else writer.movie_frames
                for _ in range(cycles - 1):
                    for f in again:
                        mw.add(f)
                summary["files"]["movie"] = summary["movie"] = mw.close()
                summary["movie_frames"] = mw.frames
        except BaseException:
            if mw is not None:
                mw.abort()
            raise
        render_s = time.perf_counter() - tr
        if fmts:
            summary["files"]["frames"] = [paths[0][fmts[0]], paths[-1][fmts[0]]]
            summary["files"]["frame_pattern"] = os.path.join(out_dir, f"{name}.####.EXT")
        if sheet:
            # deferred: usd-core (pxr), loaded on first use
            from .sheet import contact_sheet

            contact_sheet(clip, writer.thumbs, numbers, extra["sheet"])
            summary["files"]["sheet"] = summary["sheet"] = extra["sheet"]
    if strobe:
        # deferred: usd-core (pxr), loaded on first use
        from .sheet import strobe_image

        info = strobe_image(clip, extra["strobe"], height=height)
        summary["files"]["strobe"] = extra["strobe"]
        summary["strobe"] = extra["strobe"]
        summary["strobe_info"] = info
    if plots or history:
        # deferred: usd-core (pxr), loaded on first use
        from . import plots as plots_mod

        if plots:
            plots_mod.cm_plot(clip, extra["cm_plot"])
            plots_mod.angle_plot(clip, extra["angles_plot"])
            summary["files"]["cm_plot"] = extra["cm_plot"]
            summary["files"]["angles_plot"] = extra["angles_plot"]
        if history:
            plots_mod.fitness_plot(history, extra["fitness_plot"])
            summary["files"]["fitness_plot"] = extra["fitness_plot"]
    if needs_gl:
        summary["gl"] = gl_info()
    summary["seconds"] = round(time.perf_counter() - t0, 3)
    if render_s > 0:
        summary["frames_per_second"] = round(clip.num_frames / render_s, 2)
    return summary


def _whole_view(source, clip, frames, fps):
    """The clip the camera is framed on, and the index of ``clip``'s first frame in it.

    The follow camera is fitted over the whole clip, so a frame's pixels depend on its frame
    number only: a range rendered in chunks (on a farm) equals the same range rendered at once.
    """
    if frames is None:
        return clip, 0
    # deferred: usd-core (pxr), loaded on first use
    from .clip import read_clip

    whole = read_clip(source, None, fps)
    first = int(np.searchsorted(whole.times, clip.times[0] - 1e-9))
    last = first + clip.num_frames
    if last <= whole.num_frames and np.allclose(whole.times[first:last], clip.times, atol=1e-9):
        return whole, first
    return clip, 0  # a range off the whole clip's sample grid: frame it on its own


def progress_bar(total, enabled, name):
    # deferred: tqdm, loaded on first use
    from tqdm import tqdm

    return tqdm(total=total, desc=f"render {name}", unit="frame", disable=not enabled,
                leave=False, dynamic_ncols=True)
