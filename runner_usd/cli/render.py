"""``runner-usd render RUN.usda --out DIR``: review frames, sheets and plots from a USD clip.

The figure comes from UsdSkel evaluation of the file (any UsdSkel clip works), rendered
headless with pyrender (EGL, else OSMesa) and written through OpenImageIO.
"""

from __future__ import annotations

import json

from ..errors import ParameterError
from ..review.render import render_clip
from . import EXIT_FAILURE, EXIT_OK, subcommand_main
from .doctor import print_report, report

HELP = "render review frames, a contact sheet, a strobe image and plots from a UsdSkel clip"
EXAMPLES = """  runner-usd render run.usda --out review
  runner-usd render run.usda --out review --format exr,png --burn-in --sheet --strobe
  runner-usd render run.usda --out review --frames 0:47 --size 1920x1080 --camera three-quarter
  runner-usd render run.usda --out review --format none --plots --history evolve.json
  runner-usd render run.loop.usda --out review --format none --movie --cycles 4
  runner-usd render run.usda --out review --movie --codec prores   # ProRes 422 .mov
  runner-usd render run.usda --out review --gl osmesa --json
  runner-usd render --check        # which GL platforms work here (as `runner-usd doctor`)

frames: DIR/NAME.NNNN.{exr,png,jpg} (EXR linear half float, PNG/JPEG 8-bit sRGB), metadata in
every header (source, gene hash, speed, beta, eta, E_r, frame); DIR/NAME.sheet.png,
NAME.strobe.png, NAME.cm.png (paper Fig. 13), NAME.angles.png, NAME.fitness.png;
NAME.mp4 (H.264, yuv420p, the clip's frame rate, burn-in, gene hash in the metadata) or NAME.mov"""


def add_arguments(parser) -> None:
    parser.add_argument("file", nargs="?", metavar="RUN.usda", help="USD file with a Skeleton")
    parser.add_argument("--out", metavar="DIR", help="output folder (created if missing)")
    parser.add_argument("--frames", metavar="A:B", help="time-code range, inclusive "
                        "(A:, :B or N also work; default: the stage's range)")
    parser.add_argument("--size", default=None, metavar="WxH",
                        help="frame size in px (default 640x360; 1280x720 with --movie)")
    parser.add_argument("--fps", type=float, metavar="N",
                        help="output frames per second (default: the stage's time codes)")
    parser.add_argument("--camera", default="side", choices=("side", "three-quarter"),
                        help="side (follows the runner, default) or three-quarter")
    parser.add_argument("--fixed-camera", action="store_true",
                        help="keep the camera at the clip's middle (the runner crosses the frame)")
    parser.add_argument("--format", default="png", metavar="LIST",
                        help="frame formats, comma-separated: exr, png, jpg, or none "
                             "(default png)")
    parser.add_argument("--burn-in", action="store_true",
                        help="draw clip, frame, speed, beta, eta, E_r on each frame")
    parser.add_argument("--sheet", action="store_true", help="a contact sheet of the clip")
    parser.add_argument("--strobe", action="store_true",
                        help="one cycle's successive poses side by side in one image")
    parser.add_argument("--plots", action="store_true",
                        help="CM target vs current (Fig. 13) and joint-angle plots")
    parser.add_argument("--history", metavar="JSON", help="plot a fitness history from JSON")
    parser.add_argument("--movie", action="store_true",
                        help="also a review movie with burn-in (NAME.mp4, or .mov for ProRes)")
    parser.add_argument("--cycles", type=int, default=1, metavar="N",
                        help="plays of a looping clip in the movie (default 1)")
    parser.add_argument("--codec", default="h264", choices=("h264", "prores"),
                        help="movie codec: H.264 MP4 (default) or ProRes 422 .mov")
    parser.add_argument("--hard-shadows", action="store_true",
                        help="hard-edged shadows instead of soft ones (about the same speed)")
    parser.add_argument("--gl", choices=("auto", "egl", "osmesa"), default=None,
                        help="GL platform (default: $RUNNER_USD_GL or auto: EGL, then OSMesa)")
    parser.add_argument("--force", action="store_true", help="overwrite existing files")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    parser.add_argument("--check", action="store_true",
                        help="only report which GL platforms work here, then exit")


def run(args) -> int:
    if args.check:
        rep = report()
        print(json.dumps(rep, indent=2)) if args.json else print_report(rep)
        return EXIT_OK if rep["auto"] else EXIT_FAILURE
    if not args.file:
        raise ParameterError("RUN.usda", None, "a USD file to render (or --check)")
    if not args.out:
        raise ParameterError("--out", None, "an output folder")
    fmt = args.format.strip().lower()
    formats = () if fmt in ("none", "") else args.format

    summary = render_clip(
        args.file, args.out, frames=args.frames,
        size=args.size or ("1280x720" if args.movie else "640x360"), fps=args.fps,
        camera=args.camera, follow=not args.fixed_camera, formats=formats,
        burn_in=args.burn_in, sheet=args.sheet, strobe=args.strobe, plots=args.plots,
        history=args.history, force=args.force, progress=not (args.quiet or args.json),
        gl_platform=args.gl, movie=args.movie, cycles=args.cycles, codec=args.codec,
        soft_shadows=not args.hard_shadows)
    if args.json:
        print(json.dumps(summary, indent=2))
    elif not args.quiet:
        files = summary["files"]
        rate = summary.get("frames_per_second")
        print(f"rendered {summary['clip']}: {summary['frames']} frames "
              f"{summary['size'][0]}x{summary['size'][1]} {summary['camera']}"
              + (f" at {rate} frames/s" if rate else "")
              + (f" ({summary['gl']['platform']}: {summary['gl']['renderer']})"
                 if "gl" in summary else ""))
        if "frames" in files:
            print(f"  frames  {files['frame_pattern']}  ({', '.join(summary['formats'])})")
        for k in ("sheet", "strobe", "cm_plot", "angles_plot", "fitness_plot", "movie"):
            if k in files:
                print(f"  {k.replace('_plot', ' plot'):<7} {files[k]}")
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("render", argv)
