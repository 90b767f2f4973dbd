"""Benchmark: review rendering, the animated pipeline against re-rendering a static scene.

Side by side in one process, on the same scene (one clip, the same renderer) at each size:

- *static*: the scene posed once and rendered again and again (no pose change, nothing written):
  the cost of the GL work alone;
- *animated, render only*: a new pose every frame (figure, camera, shadow light, ground);
- *animated pipeline*: a new pose every frame and each frame written as PNG by the writer thread
  (what ``runner-usd render`` does), timed until the last file is on disk;
- *pipeline + movie*: the same, each frame also encoded (with its burn-in) into an H.264 MP4 on
  the writer thread (``runner-usd render --movie``), timed until the movie is closed;
- *hard shadows*: animated, render only, on the same clip with hard shadows
  (``runner-usd render --hard-shadows``), against the soft ones of *animated, render only*.

Goals: pipeline / static ≤ 1.5 (pose updates and frame writing must not dominate); the movie
adds at most 20 % to rendering the same frames to PNG (movie / pipeline ≤ 1.2); soft shadows
cost at most 20 % more than hard ones (soft / hard ≤ 1.2).
Rounds alternate the modes and the median is reported, so a busy machine hurts all alike.

Run: ``python -m runner_usd.bench.render [--sizes 640x360,1920x1080] [--frames 24] [--json]``
(or ``runner-usd bench render`` once the bench command lists it).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np

from ..review import frames as fr
from ..review.movie import MovieWriter
from ..review.offscreen import render
from ..review.render import gl_info, parse_size, render_frame, renderer
from .usd_write import sample_motion

__all__ = ["run", "main", "report"]

SIZES = ((640, 360), (1280, 720), (1920, 1080))


def _clip_file(tmp: str, frames: int) -> str:
    """A UsdSkel clip written by the project's writer from a synthetic Motion."""
    # deferred: usd-core (pxr), loaded on first use
    from ..usd.animation import write_animation

    return str(write_animation(sample_motion(frames), os.path.join(tmp, "bench_run.usdc")))


def _time_static(scene, size, n):
    w, h = size
    scene.pose(0)
    t0 = time.perf_counter()
    for _ in range(n):
        render(scene.scene, w, h, scene.shadow_radius)
    return (time.perf_counter() - t0) / n


def _time_animated(scene, size, n, writer_dir=None, fmt="png", movie=False):
    w, h = size
    F = scene.num_frames
    mw = None
    if movie:
        mw = MovieWriter(os.path.join(writer_dir, "bench.mp4"), 24.0, w, h)
    writer = fr.FrameWriter((fmt,), movie=mw) if writer_dir else None
    meta = fr.header(scene.clip.meta, scene.clip.source, "bench", 0, 0.0)
    t0 = time.perf_counter()
    for k in range(n):
        i = (k + 1) % F  # never the static pose
        pix = render_frame(scene, i, w, h)
        if writer is not None:
            m = {**meta, "runner:frame": k}
            writer.put(pix, {fmt: fr.frame_path(writer_dir, "bench", k, fmt)}, m, k)
    if writer is not None:
        writer.close()
    if mw is not None:
        mw.close()
    return (time.perf_counter() - t0) / n


def run(sizes=SIZES, frames: int = 24, rounds: int = 3, fmt: str = "png",
        source: str | None = None) -> dict:
    """Measure frames per second and the animated / static cost ratio at each size.

    Parameters
    ----------
    sizes : sequence of (int, int)
    frames : int
        Frames per mode and round (fewer at sizes over 1 Mpx: a third, at least 4).
    rounds : int
        Alternating rounds; medians are reported.
    fmt : str
        Frame format the pipeline writes.
    source : str, optional
        A USD clip; default: a 48-frame synthetic run written by runner_usd.usd.

    Returns
    -------
    dict
        ``gl`` (platform, renderer), ``cpus``, ``format`` and per size ``"WxH"``: ``static_s``,
        ``render_s``, ``pipeline_s``, ``movie_s``, ``hard_s`` (seconds per frame), ``fps``
        (pipeline frames per second), ``render_ratio`` (render / static), ``ratio`` (pipeline /
        static), ``movie_ratio`` (movie / pipeline) and ``soft_ratio`` (render / hard).
    """
    # deferred: usd-core (pxr), loaded on first use
    from ..review.clip import read_clip
    from ..review.scene import ReviewScene

    out = {"format": fmt, "cpus": os.cpu_count(), "rounds": rounds, "sizes": {}}
    with tempfile.TemporaryDirectory() as tmp:
        clip = read_clip(source or _clip_file(tmp, 48))
        out["source"] = "synthetic 48-frame run" if source is None else source
        for w, h in sizes:
            n = frames if w * h <= 1_000_000 else max(4, frames // 3)
            scene = ReviewScene(clip, "side", w / h)
            hard = ReviewScene(clip, "side", w / h, soft_shadows=False)
            renderer(w, h)
            for sc in (scene, hard):  # warm-up: shaders, shadow map, framebuffers
                _time_static(sc, (w, h), 2)
            res = {"static": [], "render": [], "pipeline": [], "movie": [], "hard": []}
            for r in range(rounds):
                d = os.path.join(tmp, f"{w}x{h}_{r}")
                dm = d + "_movie"
                os.makedirs(d)
                os.makedirs(dm)
                res["static"].append(_time_static(scene, (w, h), n))
                res["render"].append(_time_animated(scene, (w, h), n))
                res["pipeline"].append(_time_animated(scene, (w, h), n, d, fmt))
                res["movie"].append(_time_animated(scene, (w, h), n, dm, fmt, movie=True))
                res["hard"].append(_time_animated(hard, (w, h), n))
            med = {k: float(np.median(v)) for k, v in res.items()}
            out["sizes"][f"{w}x{h}"] = {
                "frames": n, "static_s": med["static"], "render_s": med["render"],
                "pipeline_s": med["pipeline"], "fps": 1.0 / med["pipeline"],
                "static_fps": 1.0 / med["static"],
                "render_ratio": med["render"] / med["static"],
                "ratio": med["pipeline"] / med["static"],
                "movie_s": med["movie"], "movie_ratio": med["movie"] / med["pipeline"],
                "hard_s": med["hard"], "soft_ratio": med["render"] / med["hard"],
            }
        out["gl"] = gl_info()
    return out


def report(r: dict) -> str:
    lines = [f"render: {r['source']}, side camera, shadows; pipeline writes {r['format']} on a "
             f"writer thread; {r['gl']['platform']} {r['gl']['renderer']}, {r['cpus']} CPUs, "
             f"median of {r['rounds']} rounds",
             f"  {'size':>10s}{'static':>12s}{'animated':>12s}{'pipeline':>12s}{'fps':>8s}"
             f"{'anim/static':>13s}{'pipe/static':>13s}{'+movie':>12s}{'movie/pipe':>12s}"
             f"{'hard':>10s}{'soft/hard':>11s}"]
    for k, v in r["sizes"].items():
        lines.append(f"  {k:>10s}{v['static_s'] * 1e3:10.1f}ms{v['render_s'] * 1e3:10.1f}ms"
                     f"{v['pipeline_s'] * 1e3:10.1f}ms{v['fps']:8.1f}{v['render_ratio']:12.2f}x"
                     f"{v['ratio']:12.2f}x{v['movie_s'] * 1e3:10.1f}ms{v['movie_ratio']:11.2f}x"
                     f"{v['hard_s'] * 1e3:8.1f}ms{v['soft_ratio']:10.2f}x")
    lines.append("  animated, static, pipeline and movie: soft shadows; hard: --hard-shadows, "
                 "render only")
    lines.append("  goals: pipeline / static <= 1.5x; movie / pipeline <= 1.2x; "
                 "soft / hard <= 1.2x")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m runner_usd.bench.render",
                                description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="640x360,1280x720,1920x1080",
                   help="comma-separated WxH list")
    p.add_argument("--frames", type=int, default=24, help="frames per mode and round")
    p.add_argument("--rounds", type=int, default=3, help="alternating rounds (median)")
    p.add_argument("--format", default="png", choices=("png", "exr", "jpg"))
    p.add_argument("--file", help="a USD clip to render (default: a synthetic run)")
    p.add_argument("--quick", action="store_true", help="320x180, 4 frames, one round")
    p.add_argument("--json", action="store_true", help="print the measurements as JSON")
    args = p.parse_args(argv)
    if args.quick:
        args.sizes, args.frames, args.rounds = "320x180", 4, 1
    sizes = [parse_size(s) for s in args.sizes.split(",")]
    r = run(sizes, args.frames, args.rounds, args.format, args.file)
    print(json.dumps(r, indent=2) if args.json else report(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
