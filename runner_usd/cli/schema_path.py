"""``runner-usd schema-path``: print the RunnerGeneAPI schema plugin folder."""

from __future__ import annotations

import json

from . import subcommand_main

HELP = "print the folder of the RunnerGeneAPI USD schema plugin (for PXR_PLUGINPATH_NAME)"
EXAMPLES = """  runner-usd schema-path
  export PXR_PLUGINPATH_NAME=$(runner-usd schema-path)   # then usdview, Houdini, Omniverse
  runner-usd schema-path --json"""


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print a JSON object")


def run(args) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import schema

    path = schema.schema_dir()
    if args.json:
        print(json.dumps({"path": str(path), "schema": schema.SCHEMA_NAME,
                          "registered": schema.is_registered()}))
    else:
        print(path)
    return 0


def main(argv=None) -> int:
    return subcommand_main("schema-path", argv)
