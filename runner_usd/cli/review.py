"""``runner-usd review DIR``: rebuild a batch folder's review page, ``DIR/review/index.html``."""

from __future__ import annotations

from ..review.page import build_page
from . import EXIT_OK, subcommand_main

HELP = "rebuild the review page of a batch folder (DIR/review/index.html), one card per run"
EXAMPLES = """  runner-usd review shots/natural
  chromium shots/natural/review/index.html     # works from file:// and any static web server

runner-usd batch writes the page itself; review rebuilds it from DIR/summary.json and the media
(movies with movie = true in the spec, strobes, sheets, plots) beside each run's files"""


def add_arguments(parser) -> None:
    parser.add_argument("dir", metavar="DIR", help="a batch folder (holding summary.json)")


def run(args) -> int:
    path = build_page(args.dir)
    if not args.quiet:
        print(path)
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("review", argv)
