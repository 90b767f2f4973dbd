"""Review images of a whole clip: a contact sheet of its frames, a strobe image of one cycle.

The contact sheet tiles thumbnails of the rendered frames (at most :data:`MAX_TILES`, evenly
spaced) under a title band with the clip's metadata; the strobe image shows successive poses
of one gait cycle side by side in one orthographic side view, as the paper's Figures 6–9 and
14–18 do. Both go through OpenImageIO as 8-bit PNG with the clip's metadata in the header.
"""

from __future__ import annotations

import numpy as np

from .clip import Clip
from .frames import format_value, header, write_image
from .offscreen import render
from .scene import cycle_frames, strobe_scene

__all__ = ["contact_sheet", "strobe_image", "SHEET_TILE_W", "MAX_TILES"]

SHEET_TILE_W = 200  # px, thumbnail width
MAX_TILES = 48
STROBE_MIN_H = 240  # px: smaller strobes do not show the limbs
_COLUMNS = 8
_PAD = 4  # px between tiles
_BAND = (40, 40, 44)  # title band colour, sRGB 8-bit


def _meta(clip: Clip, extra: dict) -> dict:
    m = header(clip.meta, clip.source, clip.name, int(round(clip.times[0])),
               float(clip.times[0]))
    m.pop("runner:frame")
    m.pop("runner:timeCode")
    m.update(extra)
    return m


def _title(clip: Clip, what: str) -> str:
    m = clip.meta
    return (f"{clip.name}  {what}   speed {format_value(m.get('speed'), ' m/s')}   "
            f"beta {format_value(m.get('beta'))}   eta {format_value(m.get('eta'))}   "
            f"E_r {format_value(m.get('effort'))}"
            f"   gene {m.get('gene_hash') or 'n/a'}")


def contact_sheet(clip: Clip, thumbs: dict, numbers, path: str) -> dict:
    """Tile frame thumbnails into one PNG.

    Parameters
    ----------
    clip : Clip
    thumbs : dict of int to (h, w, 3) uint8
        Thumbnail per frame index (from :class:`~runner_usd.review.frames.FrameWriter`).
    numbers : (F,) int
        Frame numbers, for the labels.
    path : str

    Returns
    -------
    dict
        ``tiles`` (frame numbers shown), ``size`` ([w, h]).
    """
    # deferred: OpenImageIO, loaded on first use
    from OpenImageIO import ROI, ImageBuf, ImageBufAlgo, ImageSpec

    keys = sorted(thumbs)
    if len(keys) > MAX_TILES:
        pick = np.unique(np.round(np.linspace(0, len(keys) - 1, MAX_TILES)).astype(int))
        keys = [keys[i] for i in pick]
    th, tw = thumbs[keys[0]].shape[:2]
    cols = min(_COLUMNS, len(keys))
    rows = -(-len(keys) // cols)
    band = max(18, tw // 8)
    W = cols * tw + (cols + 1) * _PAD
    H = band + rows * th + (rows + 1) * _PAD
    sheet = np.empty((H, W, 3), np.uint8)
    sheet[:] = _BAND
    for n, k in enumerate(keys):
        r, c = divmod(n, cols)
        y = band + _PAD + r * (th + _PAD)
        x = _PAD + c * (tw + _PAD)
        sheet[y:y + th, x:x + tw] = thumbs[k]
    buf = ImageBuf(ImageSpec(W, H, 3, "uint8"))
    buf.set_pixels(ROI(), sheet)
    size = max(9, th // 9)
    for n, k in enumerate(keys):
        r, c = divmod(n, cols)
        y = band + _PAD + r * (th + _PAD) + th - size // 2
        x = _PAD + c * (tw + _PAD) + 4
        ImageBufAlgo.render_text(buf, x, y, str(int(numbers[k])), size, "", (1, 1, 1), shadow=1)
    tsize = max(10, int(band * 0.5))
    ImageBufAlgo.render_text(buf, 8, int(band * 0.5 + tsize * 0.35),
                             _title(clip, f"{len(thumbs)} frames"), tsize, "", (1, 1, 1))
    img = np.asarray(buf.get_pixels("uint8")).reshape(H, W, 3)

    write_image(path, img, "png", _meta(clip, {"runner:sheet": "contact",
                                               "runner:tiles": len(keys)}))
    return {"tiles": [int(numbers[k]) for k in keys], "size": [W, H]}


def strobe_image(clip: Clip, path: str, count: int = 8, height: int = 360,
                 travel: bool = False) -> dict:
    """Render one cycle's successive poses side by side into one PNG.

    Parameters
    ----------
    clip : Clip
    path : str
    count : int
        Poses shown.
    height : int
        Picture height, px, at least :data:`STROBE_MIN_H` (the width follows the row of
        poses; a title band goes above).
    travel : bool
        Keep the real forward spacing instead of evenly spaced slots.

    Returns
    -------
    dict
        ``frames`` shown (frame indices of the clip), ``cycle_frames``, ``size``.
    """
    # deferred: OpenImageIO, usd-core (pxr), loaded on first use
    from OpenImageIO import ROI, ImageBuf, ImageBufAlgo, ImageSpec


    height = max(int(height), STROBE_MIN_H)
    scene, (w, h), idx = strobe_scene(clip, count, travel, height)
    w = min(w, 8192)
    color = render(scene, w, h)  # hard shadows: its spot is far above a long row of poses
    band = max(16, h // 12)  # title band above the picture, so text never covers a pose
    img = np.empty((h + band, w, 3), np.uint8)
    img[:band] = _BAND
    img[band:] = color
    buf = ImageBuf(ImageSpec(w, h + band, 3, "uint8"))
    buf.set_pixels(ROI(), img)
    size = max(9, int(band * 0.6))
    ImageBufAlgo.render_text(buf, 8, int(band * 0.5 + size * 0.35), _title(clip, "one cycle"),
                             size, "", (1, 1, 1))
    img = np.asarray(buf.get_pixels("uint8")).reshape(h + band, w, 3)
    shown = [float(clip.times[i]) for i in idx]
    write_image(path, img, "png", _meta(clip, {"runner:sheet": "strobe",
                                               "runner:timeCodes": ",".join(f"{t:g}"
                                                                            for t in shown)}))
    return {"frames": [int(i) for i in idx], "time_codes": shown,
            "cycle_frames": int(cycle_frames(clip)), "size": [w, h + band], "band": band}
