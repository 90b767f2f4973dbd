"""Review movies: rendered frames streamed into an H.264 MP4 (or a ProRes 422 .mov) with PyAV.

PyAV's wheels bring FFmpeg with libx264 and prores_ks, so no system ffmpeg is needed. The movie is
encoded as the frames come from the renderer (no image files in between), written to a temporary
name beside the target and renamed when complete. The bytes depend on the frames and settings
only: one encoder thread (x264's output depends on its thread count), x264's macroblock tree off
(with it the bytes differed now and then between runs), every byte of the frame buffers written
(row padding included) and no creation time.
"""

from __future__ import annotations

import os
from fractions import Fraction

import numpy as np

from ..errors import InputError, OutputExistsError, ParameterError
from ..files import commit, discard, temp_path

__all__ = ["CODECS", "MovieWriter", "movie_path", "check_codec"]

# name -> (FFmpeg encoder, container, pixel format, encoder options, file suffix)
CODECS = {
    # mbtree off: with it, x264's bytes differed now and then between runs of the same frames
    "h264": ("libx264", "mp4", "yuv420p", {"crf": "18", "preset": "fast",
                                           "x264-params": "mbtree=0"}, ".mp4"),
    "prores": ("prores_ks", "mov", "yuv422p10le", {"profile": "2"}, ".mov"),  # 422 standard
}


def check_codec(codec: str) -> str:
    """A codec name of :data:`CODECS`, or one line naming the allowed ones."""
    if codec not in CODECS:
        raise ParameterError("--codec", codec, " or ".join(sorted(CODECS)))
    return codec


def movie_path(out_dir: str, name: str, codec: str = "h264") -> str:
    """``OUT/NAME.mp4`` (or ``.mov`` for ProRes)."""
    return os.path.join(out_dir, name + CODECS[check_codec(codec)][4])


def _fill(plane, rows: np.ndarray) -> None:
    """Write (height, bytes) rows into a frame plane, its row padding zeroed.

    Every byte counts: the colour conversion and the encoder read past a row's width, and
    uninitialised padding made the bytes of a movie differ between runs.
    """
    buf = np.zeros((plane.height, plane.line_size), dtype=np.uint8)
    buf[:, :rows.shape[1]] = rows
    plane.update(buf.tobytes())


class MovieWriter:
    """Encode ``(height, width, 3) uint8`` RGB frames into one movie file.

    Parameters
    ----------
    path : str
        The movie (``.mp4`` for H.264, ``.mov`` for ProRes).
    fps : float
        Frames per second (the clip's rate).
    width, height : int
        Frame size, px; even (4:2:0 video); the callers refuse odd sizes with one line.
    codec : {"h264", "prores"}
    metadata : dict of str, optional
        Container tags (title, comment, ...).
    force : bool
        Replace an existing file.
    """

    def __init__(self, path: str, fps: float, width: int, height: int, codec: str = "h264",
                 metadata: dict | None = None, force: bool = False):
        # deferred: PyAV, loaded on first use
        import av

        enc, fmt, pix, opts, _ = CODECS[check_codec(codec)]
        if os.path.exists(path) and not force:
            raise OutputExistsError(path)
        if not (np.isfinite(fps) and 0 < fps <= 1000):
            raise ParameterError("fps", fps, "(0, 1000] frames per second")
        if int(width) % 2 or int(height) % 2:
            raise ParameterError("movie size", f"{width}x{height}",
                                 "an even width and height (4:2:0 video)")
        self.path, self.width, self.height = path, int(width), int(height)
        self.frames = 0
        self._tmp = str(temp_path(path, os.path.splitext(path)[1]))
        try:
            self._c = av.open(self._tmp, "w", format=fmt, options={"movflags": "+faststart"})
        except OSError as e:
            raise InputError(f"{path}: cannot write ({e.strerror or e})") from None
        for k, v in sorted((metadata or {}).items()):
            self._c.metadata[k] = str(v)
        s = self._c.add_stream(enc, rate=Fraction(fps).limit_denominator(1001))
        s.width, s.height = self.width, self.height
        s.pix_fmt = pix
        s.codec_context.thread_count = 1  # x264's bytes depend on its thread count
        s.codec_context.options = dict(opts)
        # BT.709, limited range, tagged so that players do not guess
        cc = s.codec_context
        cc.colorspace, cc.color_primaries, cc.color_trc, cc.color_range = 1, 1, 1, 1
        self._s, self._pix = s, pix

    def add(self, rgb: np.ndarray) -> None:
        """Encode one frame, (height, width, 3) uint8 RGB."""
        # deferred: PyAV, loaded on first use
        import av

        rgb = np.asarray(rgb)
        if rgb.shape != (self.height, self.width, 3) or rgb.dtype != np.uint8:
            raise ParameterError("movie frame", f"{rgb.shape} {rgb.dtype}",
                                 f"({self.height}, {self.width}, 3) uint8")
        h, w = rgb.shape[:2]
        frame = av.VideoFrame(w, h, "rgb24")
        _fill(frame.planes[0], rgb.reshape(h, 3 * w))
        yuv = frame.reformat(format=self._pix, dst_colorspace="ITU709")
        frame = av.VideoFrame(w, h, self._pix)
        bps = 2 if self._pix.endswith(("10le", "16le")) else 1  # bytes per sample
        for src, dst in zip(yuv.planes, frame.planes, strict=True):
            rows = np.frombuffer(memoryview(src), np.uint8).reshape(src.height, src.line_size)
            _fill(dst, rows[:, :src.width * bps])
        frame.pts = self.frames
        for packet in self._s.encode(frame):
            self._c.mux(packet)
        self.frames += 1

    def close(self) -> str:
        """Flush, close and move the movie into place; returns its path."""
        for packet in self._s.encode():
            self._c.mux(packet)
        self._c.close()
        commit(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Drop the unfinished movie (nothing is left at ``path``)."""
        try:
            self._c.close()
        except Exception:  # noqa: BLE001 - a half-open container is being thrown away
            pass
        discard(self._tmp)
