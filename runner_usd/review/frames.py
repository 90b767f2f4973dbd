"""Frame files through OpenImageIO: EXR (linear, half float), PNG and JPEG (8-bit sRGB).

Every header carries the review metadata (:func:`header`): the source file, gene hash, speed,
β, η, E_r, clip name, frame number and time code, as ``runner:*`` attributes where the format
keeps typed attributes (EXR) or strings (PNG), and as JSON in ``ImageDescription`` for every
format (JPEG keeps nothing else). No date or host name is written, so the same clip gives the
same bytes.

:class:`FrameWriter` writes on a background thread so that encoding overlaps rendering; files
are written to a temporary name and renamed (a crash leaves no half-written frame under the
final name).
"""

from __future__ import annotations

import json
import os
import queue
import threading

import numpy as np

from .. import __version__
from ..errors import ParameterError
from ..files import commit, discard, temp_path

__all__ = ["FORMATS", "parse_formats", "header", "to_linear", "burn_in", "write_image",
           "FrameWriter", "frame_path", "read_header", "format_value", "burned", "DISPLAY_GAMMA"]

FORMATS = ("exr", "png", "jpg")
_ALIASES = {"jpeg": "jpg", "openexr": "exr"}
DISPLAY_GAMMA = 2.2  # pyrender's fragment shader encodes with pow(c, 1/2.2); decoded with the same


def parse_formats(text) -> tuple[str, ...]:
    """``"exr,png"`` (or a sequence) to a tuple of known format names, in order, no repeats."""
    items = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for it in items:
        f = _ALIASES.get(it.strip().lower(), it.strip().lower())
        if f not in FORMATS:
            raise ParameterError("--format", it.strip(), ", ".join(FORMATS) + " (comma-separated)")
        if f not in out:
            out.append(f)
    if not out:
        raise ParameterError("--format", text, "at least one of " + ", ".join(FORMATS))
    return tuple(out)


def frame_path(out_dir: str, name: str, number: int, fmt: str) -> str:
    """``out_dir/name.NNNN.fmt`` (4 digits, more when needed; a minus sign for negatives)."""
    return os.path.join(out_dir, f"{name}.{number:04d}.{fmt}")


def format_value(v, unit: str = "", digits: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{digits}g}{unit}"
    return f"{v}{unit}"


def header(clip_meta: dict, source: str, name: str, number: int, time_code: float) -> dict:
    """The metadata of one frame, ``{attribute: value}`` (None where the file has no value).

    Keys: ``runner:source``, ``runner:clip``, ``runner:geneHash``, ``runner:speed`` (m/s),
    ``runner:beta``, ``runner:eta`` (rad/s²), ``runner:effort`` (E_r), ``runner:frame``,
    ``runner:timeCode``.
    """
    return {
        "runner:source": os.path.abspath(source) if os.path.exists(source) else source,
        "runner:clip": name,
        "runner:geneHash": clip_meta.get("gene_hash"),
        "runner:speed": clip_meta.get("speed"),
        "runner:beta": clip_meta.get("beta"),
        "runner:eta": clip_meta.get("eta"),
        "runner:effort": clip_meta.get("effort"),
        "runner:frame": int(number),
        "runner:timeCode": float(time_code),
    }


_LINEAR = ((np.arange(256) / 255.0) ** DISPLAY_GAMMA).astype(np.float16)  # 8-bit -> linear


def to_linear(srgb8: np.ndarray) -> np.ndarray:
    """8-bit display-encoded pixels to linear half floats, (H, W, C) uint8 → float16.

    A 256-entry table (3x faster than the power at 1080p); half float holds every value.
    """
    return np.take(_LINEAR, srgb8)


def burn_in_lines(meta: dict) -> list[str]:
    """The burn-in text: clip and frame, then speed, β, E_r."""
    t = meta.get("runner:timeCode")
    return [
        f"{meta.get('runner:clip')}   frame {meta.get('runner:frame')}"
        + (f"   t {t:g}" if isinstance(t, float) else ""),
        # ASCII names: OpenImageIO's bundled fonts have no Greek glyphs.
        f"speed {format_value(meta.get('runner:speed'), ' m/s')}   "
        f"beta {format_value(meta.get('runner:beta'))}   "
        f"eta {format_value(meta.get('runner:eta'))}   "
        f"E_r {format_value(meta.get('runner:effort'))}"
        + (f"   gene {meta['runner:geneHash']}" if meta.get("runner:geneHash") else ""),
    ]


def burned(pixels: np.ndarray, lines: list[str]) -> np.ndarray:
    """A copy of (H, W, 3) uint8 display pixels with burn-in text drawn (:func:`burn_in`)."""
    # deferred: OpenImageIO, loaded on first use
    import OpenImageIO as oiio
    from OpenImageIO import ROI, ImageBuf

    h, w = pixels.shape[:2]
    buf = ImageBuf(oiio.ImageSpec(w, h, 3, oiio.UINT8))
    buf.set_pixels(ROI(), np.ascontiguousarray(pixels))
    burn_in(buf, lines)
    return np.asarray(buf.get_pixels(oiio.UINT8)).reshape(h, w, 3)


def burn_in(buf, lines: list[str], white: float = 1.0) -> None:
    """Draw text lines at the top left of an ImageBuf, with a drop shadow, size ∝ height."""
    # deferred: OpenImageIO, loaded on first use
    from OpenImageIO import ImageBufAlgo

    h = buf.spec().height
    size = max(9, int(round(h / 22)))
    y = int(size * 1.2)
    for line in lines:
        ImageBufAlgo.render_text(buf, int(size * 0.6), y, line, size, "",
                                 (white, white, white), shadow=1)
        y += int(size * 1.3)


def _spec_for(fmt: str, w: int, h: int, meta: dict):
    # deferred: OpenImageIO, loaded on first use
    from OpenImageIO import ImageSpec

    spec = ImageSpec(w, h, 3, "half" if fmt == "exr" else "uint8")
    spec.attribute("ImageDescription", json.dumps(meta, sort_keys=True))
    spec.attribute("Software", f"runner_usd {__version__}")
    spec.attribute("DateTime", "")  # OIIO stamps the wall clock otherwise
    for k, v in meta.items():
        if v is None:
            continue
        if fmt == "exr":
            spec.attribute(k, v)  # typed: int, float, string
        elif fmt == "png":
            spec.attribute(k, str(v))  # PNG text chunks hold strings only
    if fmt == "exr":
        spec.attribute("oiio:ColorSpace", "lin_rec709_scene")
        spec.attribute("compression", "zip")
    else:
        spec.attribute("oiio:ColorSpace", "srgb_rec709_scene")
        if fmt == "png":
            spec.attribute("png:compressionLevel", 3)  # fast; files ~10 % larger than level 6
        else:
            spec.attribute("CompressionQuality", 92)
    return spec


def write_image(path: str, pixels: np.ndarray, fmt: str, meta: dict,
                text: list[str] | None = None) -> None:
    """Write one frame atomically.

    Parameters
    ----------
    path : str
    pixels : (H, W, 3) uint8
        Display-encoded (sRGB-like) pixels as the renderer gives them.
    fmt : {"exr", "png", "jpg"}
    meta : dict
        Header attributes (:func:`header`).
    text : list of str, optional
        Burn-in lines.
    """
    # deferred: OpenImageIO, loaded on first use
    from OpenImageIO import ROI, ImageBuf

    h, w = pixels.shape[:2]
    spec = _spec_for(fmt, w, h, meta)
    buf = ImageBuf(spec)
    if fmt == "exr":
        buf.set_pixels(ROI(), np.ascontiguousarray(to_linear(pixels)))
    else:
        buf.set_pixels(ROI(), np.ascontiguousarray(pixels))
    if text:
        burn_in(buf, text)
    tmp = str(temp_path(path, f".{fmt}"))  # OIIO picks the format by the extension
    if not buf.write(tmp):
        err = buf.geterror()
        discard(tmp)
        raise OSError(f"{path}: cannot write ({err})")
    commit(tmp, path)


def read_header(path: str) -> dict:
    """The ``runner:*`` metadata of a frame file, typed (from the JSON description)."""
    # deferred: OpenImageIO, loaded on first use
    from OpenImageIO import ImageInput

    inp = ImageInput.open(path)
    if inp is None:
        raise OSError(f"{path}: cannot open")
    try:
        spec = inp.spec()
        desc = spec.getattribute("ImageDescription")
    finally:
        inp.close()
    return json.loads(desc) if desc else {}


class FrameWriter:
    """Writes frames on a background thread (bounded queue, so memory stays flat).

    Parameters
    ----------
    formats : sequence of str
    burn_in : bool
    thumbnails : int
        Also keep a downscaled copy (this width, px) of each frame for a contact sheet.
    movie : runner_usd.review.movie.MovieWriter, optional
        Also encode each frame, with its burn-in, into this movie.
    keep_movie_frames : bool
        Keep the movie's frames (to play a looping clip again).
    max_queue : int
        Frames waiting at most; :meth:`put` blocks when full (rendering waits for writing).
    """

    def __init__(self, formats, burn_in: bool = False, thumbnails: int = 0, max_queue: int = 6,
                 movie=None, keep_movie_frames: bool = False):
        self.formats, self.burn_in, self.thumb_w = tuple(formats), burn_in, thumbnails
        self.movie, self.keep = movie, keep_movie_frames
        self.movie_frames: list[np.ndarray] = []
        self.thumbs: dict[int, np.ndarray] = {}
        self.written: list[str] = []
        self._q: queue.Queue = queue.Queue(max_queue)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._loop, name="runner-usd-frame-writer",
                                        daemon=True)
        self._thread.start()

    def put(self, pixels: np.ndarray, paths: dict[str, str], meta: dict, key: int) -> None:
        """Queue one frame: ``paths`` maps each format to its file."""
        if self._error is not None:
            raise self._error
        self._q.put((pixels, paths, meta, key))

    def _loop(self):
        while True:
            item = self._q.get()
            if item is None:
                self._q.task_done()
                return
            try:
                if self._error is None:
                    self._write(*item)
            except BaseException as e:  # reported by put/close in the rendering thread
                self._error = e
            finally:
                self._q.task_done()

    def _write(self, pixels, paths, meta, key):
        text = burn_in_lines(meta) if self.burn_in else None
        for fmt in self.formats:
            write_image(paths[fmt], pixels, fmt, meta, text)
            self.written.append(paths[fmt])
        if self.thumb_w:
            self.thumbs[key] = thumbnail(pixels, self.thumb_w)
        if self.movie is not None:  # movies always carry the burn-in
            frame = burned(pixels, text or burn_in_lines(meta))
            self.movie.add(frame)
            if self.keep:
                self.movie_frames.append(frame)

    def close(self) -> None:
        """Wait for the queue to drain; re-raise a write error."""
        self._q.put(None)
        self._thread.join()
        if self._error is not None:
            raise self._error


def thumbnail(pixels: np.ndarray, width: int) -> np.ndarray:
    """Area-averaged downscale to about ``width`` px, (H, W, 3) uint8 → (h, w', 3) uint8.

    Averages k×k blocks (k = W // width), then picks columns/rows to hit the size exactly:
    fast enough to run per frame on the writer thread.
    """
    h, w = pixels.shape[:2]
    if width >= w:
        return pixels.copy()
    k = max(1, w // width)
    hb, wb = h // k, w // k
    blocks = pixels[:hb * k, :wb * k].reshape(hb, k, wb, k, 3).mean(axis=(1, 3))
    th = max(1, int(round(h * width / w)))
    rows = np.minimum((np.arange(th) * hb / th).astype(int), hb - 1)
    cols = np.minimum((np.arange(width) * wb / width).astype(int), wb - 1)
    return np.ascontiguousarray(blocks[rows][:, cols] + 0.5).astype(np.uint8)
