"""The ``runner-usd`` command line: one subcommand per capability.

Each subcommand lives in its own module of this package and provides ``HELP`` (one line),
``EXAMPLES`` (shown under ``--help``), ``add_arguments(parser)`` and ``run(args) -> int``; each
also has ``main(argv=None)`` so it can be called on its own. The command line only composes the
rest of the package.

Exit codes: 0 success, 1 failure (the work ran and failed, e.g. no feasible gene), 2 bad input
(one line on stderr naming the file, key or value and what is allowed), 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from .. import __version__, variant
from ..bodies import resolve
from ..errors import RunnerError
from ..genes import for_body

__all__ = ["main", "COMMANDS", "EXIT_OK", "EXIT_FAILURE", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED"]

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130

# subcommand name -> module in this package
COMMANDS: dict[str, str] = {
    "demo": "demo",
    "simulate": "simulate",
    "bench": "bench",
    "evolve": "evolve",
    "schema-path": "schema_path",
    "validate": "validate",
    "inspect": "inspect",
    "replay": "replay",
    "blend": "blend",
    "ramp": "ramp",
    "retarget": "retarget",
    "render": "render",
    "compare": "compare",
    "doctor": "doctor",
    "batch": "batch",
    "review": "review",
}

_EPILOG = """exit codes: 0 ok, 1 failure, 2 bad input, 130 interrupted"""


def _formatter(prog):
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=32)


class Parser(argparse.ArgumentParser):
    """argparse with bad input as one line (``PROG: error: ...; see PROG --help``), exit 2."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}; see {self.prog} --help\n")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="runner-usd", formatter_class=_formatter,
        description="Human running animation from a spring hopper and a genetic algorithm, "
                    "delivered as UsdSkel.",
        epilog="examples:\n  runner-usd demo\n  runner-usd simulate --speed 5\n"
               "  runner-usd <command> --help\n\n" + _EPILOG)
    parser.add_argument("--version", action="version", version=f"runner-usd {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for name, modname in COMMANDS.items():
        mod = importlib.import_module(f".{modname}", __name__)
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP, formatter_class=_formatter,
                           epilog="examples:\n" + mod.EXAMPLES + "\n\n" + _EPILOG)
        add_common(p)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def add_common(p: argparse.ArgumentParser) -> None:
    """Options every subcommand takes."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv: debug)")
    g.add_argument("-q", "--quiet", action="store_true", help="errors only, no progress bars")


def add_character(p: argparse.ArgumentParser) -> None:
    """``--character NAME|FILE``: the body to run (see :mod:`runner_usd.bodies`)."""
    p.add_argument("--character", default=None, metavar="NAME|FILE",
                   help="the body: a preset (adult, child, heavy, tall, long_legs) or a body "
                        "file (.toml or .json); default adult")


def add_model(p: argparse.ArgumentParser) -> None:
    """``--model paper|natural``: the model that runs (:mod:`runner_usd.variant`)."""
    p.add_argument("--model", default=None, choices=variant.NAMES,
                   help="the model: 'natural' (a rolling foot, smooth blends, a folding swing; "
                        "default) or 'paper' (the paper's as printed, a fixed flat foot); "
                        "recorded in the gene assets, and replay runs it")


def character_of(args):
    """The body ``--character`` names (the default adult when not given)."""
    return resolve(getattr(args, "character", None), "--character")


def assets_body(args, *assets):
    """The body gene assets run on: their own (they must agree, one line otherwise), or
    ``--character``'s, whose leg length and mass then replace the assets' genes in place."""
    # deferred: usd-core (pxr), loaded on first use
    from ..usd.gene_asset import common_body

    body = common_body(*assets)
    if getattr(args, "character", None) is None:
        return body

    body = character_of(args)
    for a in assets:
        a.gene = for_body(a.gene, body)
    return body


def _setup_logging(args) -> None:
    level = logging.ERROR if args.quiet else (logging.INFO if args.verbose == 1 else
                                              logging.DEBUG if args.verbose > 1 else
                                              logging.WARNING)
    logging.basicConfig(level=level, format="runner-usd: %(levelname)s: %(message)s")


def dispatch(args) -> int:
    """Run a parsed command, turning errors into one line and an exit code."""
    _setup_logging(args)
    try:
        with variant.using(getattr(args, "model", None) or variant.current()):
            return int(args._run(args) or 0)
    except RunnerError as e:
        print(f"runner-usd {args.command}: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"runner-usd {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:  # a bug: one line, the traceback only with -v
        if getattr(args, "verbose", 0):
            raise
        print(f"runner-usd {args.command}: internal error: {type(e).__name__}: {e} "
              "(run with -v for the traceback)", file=sys.stderr)
        return EXIT_FAILURE


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return EXIT_BAD_INPUT
    return dispatch(args)


def subcommand_main(name: str, argv=None) -> int:
    """``main`` for a single subcommand module."""
    return main([name, *(argv or sys.argv[1:])])


if __name__ == "__main__":
    sys.exit(main())
