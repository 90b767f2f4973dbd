"""runner-usd bench: the benchmarks, each comparing side by side in one run."""

from __future__ import annotations

import argparse
import importlib
import json
import sys

from .. import variant
from ..errors import InputError
from ..files import plain
from . import add_model, subcommand_main

HELP = ("run a benchmark (model, optimizers, realism, usd-write, retarget, render, farm) and "
        "print what it measured")
EXAMPLES = """  runner-usd bench model          # gene-cycles/s at batch 1, 256, 4096
  runner-usd bench realism        # evolved runs vs published human data, 2-10 m/s
  runner-usd bench realism --model paper    # the same on the paper's model
  runner-usd bench usd-write      # our writer vs numpy and Gf attr.Set per frame, 10,000 frames
  runner-usd bench retarget       # 10,000 frames onto a 60-joint rig vs our writer
  runner-usd bench optimizers --population 128 --generations 30 --seeds 5
  runner-usd bench farm           # 2 workers vs 1: render- and evolution-heavy, what limits it
  runner-usd bench --json model --quick
  runner-usd bench render --help  # each benchmark's own options"""

# name -> module in runner_usd.bench with run() -> dict and report(dict) -> str (or main)
BENCHES = {"model": "model", "optimizers": "optimizers", "usd-write": "usd_write",
           "realism": "realism", "retarget": "retarget", "render": "render", "farm": "farm"}


def add_arguments(p):
    p.add_argument("name", choices=sorted(BENCHES), help="which benchmark")
    p.add_argument("--json", action="store_true", help="print the measurements as JSON")
    add_model(p)
    p.add_argument("options", nargs=argparse.REMAINDER,
                   help="the benchmark's own options (runner-usd bench NAME --help)")


def run(args) -> int:
    # --model may come after NAME too, among the benchmark's own options
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--model", default=None, choices=variant.NAMES)
    known, args.options = pre.parse_known_args(args.options)
    with variant.using(known.model or args.model or variant.current()):
        return _run(args)


def _run(args) -> int:
    try:
        mod = importlib.import_module(f"runner_usd.bench.{BENCHES[args.name]}")
    except ModuleNotFoundError as e:
        raise InputError(f"benchmark {args.name!r} is not available ({e})") from None
    if hasattr(mod, "main"):
        return int(mod.main([*args.options, *(["--json"] if args.json else [])]) or 0)
    if args.json:
        json.dump(mod.run(), sys.stdout, indent=2, default=plain)
        print()
        return 0
    print(mod.report(mod.run()))
    return 0


def main(argv=None) -> int:
    return subcommand_main("bench", argv)
