"""``runner-usd validate FILE...``: usd-core's validators plus runner_usd's animation checks."""

from __future__ import annotations

import json

from . import EXIT_FAILURE, EXIT_OK, subcommand_main

HELP = "check USD files: every usd-core validator plus joint, array, quaternion and time checks"
EXAMPLES = """  runner-usd validate run.usda
  runner-usd validate clip.usdc loop.usda --json
  runner-usd validate run.usda --no-usd-validators   # only the animation checks

prints one line per problem (file: prim: message [check]); exit 1 if any, 2 if unreadable"""


def add_arguments(parser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="USD file(s) to check")
    parser.add_argument("--json", action="store_true", help="print a JSON report")
    parser.add_argument("--no-usd-validators", action="store_true",
                        help="skip usd-core's UsdValidation validators")


def run(args) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..usd.validate import validate

    report = {}
    for f in args.files:  # an unreadable file raises InputError: one line, exit 2
        report[f] = validate(f, usd=not args.no_usd_validators)
    if args.json:
        print(json.dumps({"ok": not any(report.values()),
                          "files": {f: [p.as_dict() for p in ps] for f, ps in report.items()}},
                         indent=2))
    else:
        for f, ps in report.items():
            for p in ps:
                print(p.line(f))
            if not ps and not args.quiet:
                print(f"{f}: ok")
    return EXIT_FAILURE if any(report.values()) else EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("validate", argv)
