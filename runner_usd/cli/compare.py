"""``runner-usd compare A.usda B.usda --movie --out AB.mp4``: two clips side by side, in sync."""

from __future__ import annotations

import json

from ..review.compare import compare_movie
from . import EXIT_OK, subcommand_main

HELP = "a side-by-side review movie of two UsdSkel clips in sync, each with its burn-in"
EXAMPLES = """  runner-usd compare run_beta0.loop.usda run_beta0p7.loop.usda --movie --out beta.mp4
  runner-usd compare a.usda b.usda --movie --out ab.mov --codec prores --cycles 3

the movie is twice as wide as --size; a looping clip plays round until the longer one ends"""


def add_arguments(parser) -> None:
    parser.add_argument("a", metavar="A.usda", help="left clip")
    parser.add_argument("b", metavar="B.usda", help="right clip")
    parser.add_argument("--movie", action="store_true", required=True,
                        help="write the side-by-side movie (the one output so far)")
    parser.add_argument("--out", required=True, metavar="FILE.mp4", help="the movie")
    parser.add_argument("--size", default="1280x720", metavar="WxH",
                        help="size of each half in px, even (default 1280x720)")
    parser.add_argument("--camera", default="side", choices=("side", "three-quarter"))
    parser.add_argument("--cycles", type=int, default=1, metavar="N",
                        help="plays of the longer clip (default 1)")
    parser.add_argument("--codec", default="h264", choices=("h264", "prores"))
    parser.add_argument("--gl", choices=("auto", "egl", "osmesa"), default=None)
    parser.add_argument("--force", action="store_true", help="overwrite an existing movie")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")


def run(args) -> int:
    s = compare_movie(args.a, args.b, args.out, size=args.size, camera=args.camera,
                      codec=args.codec, cycles=args.cycles, force=args.force,
                      progress=not (args.quiet or args.json), gl_platform=args.gl)
    if args.json:
        print(json.dumps(s, indent=2))
    elif not args.quiet:
        print(f"{s['movie']}  ({s['frames']} frames, {s['size'][0]}x{s['size'][1]}, "
              f"{s['fps']:g} frames/s: {s['clips'][0]} | {s['clips'][1]})")
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("compare", argv)
