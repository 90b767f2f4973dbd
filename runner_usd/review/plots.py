"""Plots a reviewer looks at instead of reading numbers, drawn with numpy and OpenImageIO.

- :func:`cm_plot`: current vs target centre of mass, the paper's Figure 13 (target dashed,
  current solid), seen from above (forward vs lateral) and from the side (forward vs height),
  from the file's ``runner:cm:current`` / ``runner:cm:target`` (:func:`cm_series`); only a
  clip without them falls back to an approximation, and its title says so.
- :func:`angle_plot`: sagittal joint angles over one gait cycle (hips, knees, shoulders,
  elbows; left blue, right orange) from the joint positions the file evaluates to.
- :func:`fitness_plot`: a fitness history over generations from a JSON file.

No plotting library: matplotlib is not a dependency of the project, and lines, boxes and text
from ``ImageBufAlgo`` are enough. Output: 8-bit PNG.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from ..errors import InputError
from .clip import Clip, side_of
from .frames import header, write_image
from .scene import cycle_frames, heading

__all__ = ["Canvas", "cm_series", "cm_plot", "angle_plot", "fitness_plot", "joint_angles"]

_LEFT = (0.15, 0.35, 0.85)
_RIGHT = (0.90, 0.40, 0.10)
_INK = (0.10, 0.10, 0.10)
_GRID = (0.85, 0.85, 0.85)
_SERIES = [(0.15, 0.35, 0.85), (0.90, 0.40, 0.10), (0.20, 0.60, 0.25), (0.60, 0.20, 0.60),
           (0.45, 0.45, 0.45), (0.80, 0.10, 0.15)]


def _nice_ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return np.array([lo])
    raw = (hi - lo) / max(n, 1)
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
    return np.arange(math.ceil(lo / step) * step, hi + step * 1e-6, step)


class Canvas:
    """A white image with rectangular panels that map data to pixels.

    Parameters
    ----------
    width, height : int
        px.
    """

    def __init__(self, width: int, height: int):
        # deferred: OpenImageIO, loaded on first use
        from OpenImageIO import ImageBuf, ImageBufAlgo, ImageSpec

        self.w, self.h = int(width), int(height)
        self.buf = ImageBuf(ImageSpec(self.w, self.h, 3, "float"))
        ImageBufAlgo.fill(self.buf, (1.0, 1.0, 1.0))
        self.font = max(10, self.h // 40)

    def text(self, x, y, s, color=_INK, size=None, align="left"):
        # deferred: OpenImageIO, loaded on first use
        from OpenImageIO import ImageBufAlgo

        ImageBufAlgo.render_text(self.buf, int(x), int(y), str(s), int(size or self.font), "",
                                 tuple(color), alignx=align)

    def line(self, x0, y0, x1, y1, color=_INK):
        # deferred: OpenImageIO, loaded on first use
        from OpenImageIO import ImageBufAlgo

        ImageBufAlgo.render_line(self.buf, int(round(x0)), int(round(y0)), int(round(x1)),
                                 int(round(y1)), tuple(color), skip_first_point=False)

    def panel(self, x, y, w, h, xlim, ylim, title="", xlabel="", ylabel="", equal=False):
        """A framed panel with ticks; returns a function (xs, ys) → (px, py) arrays."""
        (x0, x1), (y0, y1) = _pad(xlim), _pad(ylim)
        if equal:  # same metres per pixel on both axes
            sx, sy = (x1 - x0) / w, (y1 - y0) / h
            s = max(sx, sy)
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            x0, x1 = cx - s * w / 2, cx + s * w / 2
            y0, y1 = cy - s * h / 2, cy + s * h / 2

        def to_px(xs, ys):
            xs, ys = np.asarray(xs, float), np.asarray(ys, float)
            return x + (xs - x0) / (x1 - x0) * w, y + h - (ys - y0) / (y1 - y0) * h

        f = self.font
        for t in _nice_ticks(x0, x1):
            px, _ = to_px(t, y0)
            self.line(px, y, px, y + h, _GRID)
            self.text(px, y + h + f * 1.2, f"{t:g}", size=f * 0.9, align="center")
        for t in _nice_ticks(y0, y1):
            _, py = to_px(x0, t)
            self.line(x, py, x + w, py, _GRID)
            self.text(x - 4, py + f * 0.35, f"{t:g}", size=f * 0.9, align="right")
        for a, b, c, d in ((x, y, x + w, y), (x, y + h, x + w, y + h), (x, y, x, y + h),
                           (x + w, y, x + w, y + h)):
            self.line(a, b, c, d, _INK)
        if title:
            self.text(x, y - f * 0.5, title, size=f * 1.1)
        if xlabel:
            self.text(x + w / 2, y + h + f * 2.5, xlabel, align="center")
        if ylabel:
            self.text(x + 2, y + f * 1.1, ylabel, size=f * 0.9)
        return to_px

    def polyline(self, px, py, color, dash: float = 0.0, width: int = 2):
        """Connected segments through points; ``dash`` > 0 gives dashes of that many px."""
        px, py = np.asarray(px, float), np.asarray(py, float)
        ok = np.isfinite(px) & np.isfinite(py)
        offsets = [(0, 0)] + ([(0, 1), (1, 0)] if width > 1 else [])
        if dash > 0:  # resample by arc length, draw every other piece
            seg = np.hypot(np.diff(px), np.diff(py))
            s = np.r_[0, np.cumsum(seg)]
            if s[-1] <= 0:
                return
            ss = np.arange(0, s[-1], dash / 2)
            px, py = np.interp(ss, s, px), np.interp(ss, s, py)
            ok = np.ones(len(px), bool)
            pairs = [(i, i + 1) for i in range(0, len(px) - 1, 4)] + \
                    [(i + 1, i + 2) for i in range(0, len(px) - 2, 4)]
        else:
            pairs = [(i, i + 1) for i in range(len(px) - 1)]
        for i, j in pairs:
            if ok[i] and ok[j]:
                for dx, dy in offsets:
                    self.line(px[i] + dx, py[i] + dy, px[j] + dx, py[j] + dy, color)

    def legend(self, x, y, items):
        f = self.font
        for k, (label, color, dash) in enumerate(items):
            yy = y + k * f * 1.4
            self.polyline([x, x + 2.5 * f], [yy, yy], color, dash=f * 0.5 if dash else 0)
            self.text(x + 3 * f, yy + f * 0.35, label, size=f * 0.9)

    def save(self, path: str, meta: dict | None = None) -> None:
        pix = np.asarray(self.buf.get_pixels("float")).reshape(self.h, self.w, 3)
        img = (np.clip(pix, 0, 1) * 255 + 0.5).astype(np.uint8)
        write_image(path, img, "png", meta or {})


def _pad(lim, frac=0.06):
    lo, hi = float(np.nanmin(lim)), float(np.nanmax(lim))
    if not (math.isfinite(lo) and math.isfinite(hi)):
        lo, hi = 0.0, 1.0
    span = hi - lo
    if span < 1e-9:
        span = max(abs(lo), 1.0) * 0.1
        lo, hi = lo - span / 2, hi + span / 2
    return lo - frac * span, hi + frac * span


def _meta(clip: Clip, what: str) -> dict:
    m = header(clip.meta, clip.source, clip.name, int(round(clip.times[0])),
               float(clip.times[0]))
    m.pop("runner:frame")
    m.pop("runner:timeCode")
    m["runner:plot"] = what
    return m


def _frame_axes(clip: Clip):
    f = heading(clip)
    up = np.array([0.0, 1.0, 0.0])
    return f, up, np.cross(f, up)


def cm_series(clip: Clip) -> dict:
    """The centre-of-mass series that :func:`cm_plot` draws.

    From the file's ``runner:cm:current`` / ``runner:cm:target`` (the Motion's eq 10 and eq 9
    CM, written by :mod:`runner_usd.usd.animation`) when it has them; otherwise from
    :func:`~runner_usd.review.clip.derive_cm`: the current CM from the joints (eq 10 over the
    segments) and the target *approximated* by the supporting ankle on the ground.

    Returns
    -------
    dict
        ``source`` (:attr:`Clip.cm_source`), ``current`` and ``target`` (F, 3) float64 (world,
        metres, Y up), the plot axes ``forward``, ``up``, ``lateral`` (3,) and, for both
        series, their ``*_forward``, ``*_lateral``, ``*_height`` components (F,) m.
    """
    f, up, r = _frame_axes(clip)
    cur, tar = np.asarray(clip.cm_current, float), np.asarray(clip.cm_target, float)
    out = {"source": clip.cm_source, "current": cur, "target": tar, "forward": f, "up": up,
           "lateral": r}
    for k, v in (("current", cur), ("target", tar)):
        out[f"{k}_forward"], out[f"{k}_lateral"], out[f"{k}_height"] = v @ f, v @ r, v @ up
    return out


def _cm_title(clip: Clip) -> str:
    if clip.cm_source == "file":
        return (f"{clip.name}: centre of mass from the file (runner:cm:*), target (dashed) and "
                "current (solid)")
    if clip.cm_source.startswith("file"):
        return (f"{clip.name}: current CM from the file (runner:cm:current), target "
                "APPROXIMATED (supporting ankle)")
    return (f"{clip.name}: no CM in the file: current from the joints, target APPROXIMATED "
            "(supporting ankle)")


def cm_plot(clip: Clip, path: str, width: int = 1000, height: int = 640) -> dict:
    """The paper's Figure 13 for this clip: target (dashed) and current (solid) CM paths.

    The series are :func:`cm_series`: the file's own CM when it stores it; the title says when
    they are derived instead.

    Returns
    -------
    dict
        ``cm_source`` (:attr:`Clip.cm_source`), ``title``, and the mean absolute lateral and
        forward CM error (target − current), m.
    """
    cs = cm_series(clip)
    a_c, a_t = cs["current_forward"], cs["target_forward"]
    z_c, z_t = cs["current_lateral"], cs["target_lateral"]
    y_c, y_t = cs["current_height"], cs["target_height"]
    c = Canvas(width, height)
    fs = c.font
    xlim = np.r_[a_c, a_t]
    left, pw = int(fs * 5), width - int(fs * 7)
    ph = (height - int(fs * 12)) // 2
    title = _cm_title(clip)
    c.text(left, fs * 1.4, title, size=fs * 1.1)
    top = int(fs * 4)
    to = c.panel(left, top, pw, ph, xlim, np.r_[z_c, z_t], "top view",
                 "", "lateral (m, + right)")
    c.polyline(*to(a_t, z_t), _RIGHT, dash=fs * 0.8)
    c.polyline(*to(a_c, z_c), _LEFT)
    to2 = c.panel(left, top + ph + int(fs * 4), pw, ph, xlim, np.r_[y_c, y_t, 0.0], "side view",
                  "forward (m)", "height (m)")
    c.polyline(*to2(a_t, y_t), _RIGHT, dash=fs * 0.8)
    c.polyline(*to2(a_c, y_c), _LEFT)
    approx = "" if cs["source"] == "file" else ", approx."
    c.legend(left + pw - fs * 12, top + fs * 1.5, [(f"target CM (eq 9{approx})", _RIGHT, True),
                                                   ("current CM (eq 10)", _LEFT, False)])
    meta = _meta(clip, "cm")
    meta["runner:cmSource"] = cs["source"]
    c.save(path, meta)
    return {"cm_source": cs["source"], "title": title,
            "mean_abs_lateral_error": float(np.mean(np.abs(z_t - z_c))),
            "mean_abs_forward_error": float(np.mean(np.abs(a_t - a_c)))}


def _theta(v, f, up):
    """Sagittal angle of vectors from straight down, rad, + forward, (..., 3) → (...)."""
    return np.arctan2(v @ f, -(v @ up))


def joint_angles(clip: Clip) -> dict[str, np.ndarray]:
    """Sagittal joint angles per frame, degrees, from joint positions.

    Flexion is positive: hip and shoulder = limb segment relative to the trunk line (neck →
    pelvis); knee = thigh − shank; elbow = forearm − upper arm. For a rig without the
    character's joint names: the sagittal angle from vertical of every limb bone.

    Returns
    -------
    dict of str to (F,) float64
        Keys like ``"l_knee"``.
    """
    f, up, _ = _frame_axes(clip)
    p = clip.positions
    ix = clip.index
    out = {}
    need = ("pelvis", "neck", "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle")
    if all(ix(n) is not None for n in need):
        trunk = _theta(p[:, ix("pelvis")] - p[:, ix("neck")], f, up)

        def seg(a, b):
            return _theta(p[:, ix(b)] - p[:, ix(a)], f, up)

        for s in ("l", "r"):
            thigh, shank = seg(f"{s}_hip", f"{s}_knee"), seg(f"{s}_knee", f"{s}_ankle")
            out[f"{s}_hip"] = thigh - trunk
            out[f"{s}_knee"] = thigh - shank
            if ix(f"{s}_shoulder") is not None and ix(f"{s}_elbow") is not None:
                upper = seg(f"{s}_shoulder", f"{s}_elbow")
                out[f"{s}_shoulder"] = upper - trunk
                if ix(f"{s}_wrist") is not None:
                    out[f"{s}_elbow"] = seg(f"{s}_elbow", f"{s}_wrist") - upper
    else:
        for c_i, par in enumerate(clip.parents):
            if par >= 0 and clip.side(c_i) != 0:
                out[clip.joint_names[int(par)]] = _theta(p[:, c_i] - p[:, int(par)], f, up)
    return {k: np.degrees(np.unwrap(v)) for k, v in out.items()}


def _pairs(names):
    """Group keys into (panel title, left key or None, right key or None)."""
    groups: dict[str, list] = {}
    for n in names:
        s = side_of(n)
        base = n.lower()
        for pre in ("l_", "r_", "left", "right", "l.", "r."):
            if base.startswith(pre):
                base = base[len(pre):]
                break
        for suf in ("_l", "_r", ".l", ".r"):
            if base.endswith(suf):
                base = base[:-len(suf)]
        g = groups.setdefault(base, [None, None])
        g[0 if s < 0 else 1] = n
    return [(k, v[0], v[1]) for k, v in groups.items()]


def angle_plot(clip: Clip, path: str, width: int = 1000, height: int = 640) -> dict:
    """Sagittal joint-angle curves over one gait cycle (:func:`~scene.cycle_frames`).

    Returns
    -------
    dict
        ``cycle_frames`` and, per joint, the angle range over the cycle (degrees).
    """
    n = min(cycle_frames(clip) + 1, clip.num_frames)
    ang = {k: v[:n] for k, v in joint_angles(clip).items()}
    phase = np.arange(n) / max(n - 1, 1)
    groups = _pairs(ang)[:6]
    c = Canvas(width, height)
    fs = c.font
    cols = 2 if len(groups) > 1 else 1
    rows = max(1, -(-len(groups) // cols))
    c.text(fs * 4, fs * 1.4, f"{clip.name}: sagittal joint angles over one cycle ({n - 1} frames)"
                             ", left blue, right orange, flexion +", size=fs * 1.15)
    top, left = int(fs * 4), int(fs * 5)
    pw = (width - left - int(fs * 2)) // cols - int(fs * 4)
    ph = (height - top - int(fs * 2)) // rows - int(fs * 5)
    for g, (title, lk, rk) in enumerate(groups):
        r_, c_ = divmod(g, cols)
        x = left + c_ * (pw + int(fs * 6))
        y = top + r_ * (ph + int(fs * 5))
        vals = np.concatenate([ang[k] for k in (lk, rk) if k])
        to = c.panel(x, y, pw, ph, (0.0, 1.0), vals, title, "phase of the cycle", "deg")
        if lk:
            c.polyline(*to(phase, ang[lk]), _LEFT)
        if rk:
            c.polyline(*to(phase, ang[rk]), _RIGHT)
    c.save(path, _meta(clip, "joint angles"))
    return {"cycle_frames": int(n - 1),
            "range_deg": {k: float(np.ptp(v)) for k, v in ang.items()}}


def _series(data) -> tuple[np.ndarray | None, dict[str, np.ndarray]]:
    if isinstance(data, dict) and "history" in data:
        data = data["history"]
    cols: dict[str, list] = {}
    if isinstance(data, list) and data and all(isinstance(d, dict) for d in data):
        keys = [k for k in data[0] if all(_num(d.get(k)) for d in data)]
        cols = {k: [float(d[k]) for d in data] for k in keys}
    elif isinstance(data, dict):
        cols = {k: [float(x) for x in v] for k, v in data.items()
                if isinstance(v, list) and v and all(_num(x) for x in v)}
    if not cols:
        return None, {}
    x = cols.pop("generation", None) or cols.pop("gen", None)
    return (np.asarray(x) if x else None), {k: np.asarray(v) for k, v in cols.items()}


def _num(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(float(v))


def fitness_plot(history_path: str, path: str, width: int = 1000, height: int = 500) -> dict:
    """A fitness history over generations.

    Parameters
    ----------
    history_path : str
        JSON: a list of per-generation objects (``[{"generation": 0, "best_eval": ...}, ...]``),
        an object of equal-length lists, or either under a ``"history"`` key (an evolve result).
        Series whose name contains ``eval`` are plotted (all numeric series if none does).

    Raises
    ------
    InputError
        Missing file, bad JSON, or no numeric series.
    """
    try:
        with open(history_path, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as e:
        raise InputError(f"{history_path}: cannot read ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise InputError(f"{history_path}: not JSON (line {e.lineno}: {e.msg})") from None
    x, cols = _series(data)
    chosen = {k: v for k, v in cols.items() if "eval" in k.lower()} or cols
    if not chosen:
        raise InputError(f"{history_path}: no fitness history found; expected a list of "
                         "per-generation objects with numeric values (e.g. best_eval), or "
                         "an object of lists, optionally under 'history'")
    n = len(next(iter(chosen.values())))
    x = x if x is not None and len(x) == n else np.arange(n, dtype=float)
    c = Canvas(width, height)
    fs = c.font
    name = os.path.basename(history_path)
    c.text(fs * 4, fs * 1.4, f"fitness history: {name}", size=fs * 1.15)
    left, top = int(fs * 6), int(fs * 4)
    pw, ph = width - left - int(fs * 2), height - top - int(fs * 5)
    vals = np.concatenate(list(chosen.values()))
    to = c.panel(left, top, pw, ph, x, vals, "", "generation", "eval")
    items = []
    for k, (key, v) in enumerate(chosen.items()):
        col = _SERIES[k % len(_SERIES)]
        c.polyline(*to(x, v), col)
        items.append((key, col, False))
    c.legend(left + pw - fs * 14, top + fs * 1.5, items)
    c.save(path, {"runner:plot": "fitness", "runner:source": os.path.abspath(history_path)})
    return {"series": sorted(chosen), "generations": int(n)}
