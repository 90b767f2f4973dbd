"""``runner-usd replay GENE.usda``: regenerate a run's animation from its gene asset."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from .. import variant
from ..errors import ParameterError
from ..genes import for_body
from ..model import simulate
from . import EXIT_FAILURE, EXIT_OK, character_of, subcommand_main

HELP = "regenerate the animation of a gene asset (byte-identical to the one evolve wrote)"
EXAMPLES = """  runner-usd replay out/run5.gene.usda --force      # writes out/run5.usda again
  runner-usd replay run5.gene.usda --out /tmp/r.usdc --force
  runner-usd replay run5.gene.usda --out z.usda --up-axis Z --meters-per-unit 0.01
  runner-usd replay run5.gene.usda --loop 8 --out run5.loop.usda --json

  runner-usd replay run5.gene.usda --character child --out kid.usda   # the gene on another body

the options default to those recorded in the gene asset when it was written; changing one
changes the bytes (not the motion)"""


def add_arguments(parser) -> None:
    parser.add_argument("gene", metavar="GENE.usda", help="a gene asset (or any runner_usd clip)")
    parser.add_argument("--out", metavar="FILE", help="output (default: beside the gene asset, "
                                                      "<name>.usda or the recorded format)")
    parser.add_argument("--fps", type=float, help="frames per second (recorded: default 24)")
    parser.add_argument("--cycles", type=int, help="gait cycles in the animation")
    parser.add_argument("--up-axis", choices=["Y", "Z"], help="stage up axis")
    parser.add_argument("--meters-per-unit", type=float, help="1 = metres, 0.01 = centimetres")
    parser.add_argument("--in-place", action="store_true",
                        help="root motion in place (average velocity stored) instead of travel")
    parser.add_argument("--loop", type=int, metavar="N",
                        help="write a looping run of N cycles (value clips) instead")
    parser.add_argument("--force", action="store_true", help="overwrite existing files")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    parser.add_argument("--character", default=None, metavar="NAME|FILE",
                        help="run the genes on this body (its leg length and mass) instead of "
                             "the recorded one: a preset, a body file or a rig; recorded too")


def default_output(gene_path: Path, fmt: str, loop: bool = False) -> Path:
    stem = gene_path.name.removesuffix(".usda").removesuffix(".gene")
    return gene_path.with_name(f"{stem}.loop.usda" if loop else f"{stem}.{fmt}")


def run(args) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import gene_asset

    src = Path(args.gene)
    asset = gene_asset.read_gene_asset(src)  # strict: one line and exit 2 on a bad asset
    with variant.using(asset.model):  # the model that wrote it
        return _replay(args, src, asset)


def _replay(args, src: Path, asset) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import animation, delivery, loop, stage

    dl, metrics = delivery.read_delivery_options(src)
    over = {k: v for k, v in {"fps": args.fps, "cycles": args.cycles, "up_axis": args.up_axis,
                              "meters_per_unit": args.meters_per_unit}.items() if v is not None}
    if args.in_place:
        over["root_motion"] = "in_place"
    dl = dataclasses.replace(dl, **over).check()
    out = Path(args.out) if args.out else default_output(src, dl.format, bool(args.loop))
    stage.check_output(out, args.force)  # before any work
    if args.loop is not None and args.loop < 1:
        raise ParameterError("--loop", args.loop, "an integer >= 1")

    body, gene = asset.character, asset.gene
    if args.character is not None:  # the same genes on another body: its leg and mass
        body = character_of(args)
        gene = for_body(gene, body)
    sim = simulate(gene[None, :], character=body)  # the body it recorded, or the one asked
    if not bool(sim.feasible[0]):
        print(f"runner-usd replay: {src}: the gene is infeasible "
              f"({sim.reason_names()[0]}); nothing written", file=sys.stderr)
        return EXIT_FAILURE
    motion = sim.motion(0, fps=dl.fps, cycles=1 if args.loop else dl.cycles)
    opts = delivery.animation_options(dl, beta=asset.beta, scores=asset.scores or None,
                                      provenance=delivery.writer_provenance(asset.provenance),
                                      metrics=metrics or None, character=body)
    if args.loop:
        opts.pop("root_motion")
        files = loop.write_loop(motion, out, cycles=args.loop, force=args.force, **opts)
    else:
        files = {"animation": animation.write_animation(motion, out, force=args.force, **opts)}
    summary = {"gene": str(src), "files": {k: str(v) for k, v in files.items()},
               "frames": motion.num_frames, "fps": dl.fps}
    if args.json:
        print(json.dumps(summary, indent=2))
    elif not args.quiet:
        for k, v in files.items():
            print(f"{k}: {v}")
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("replay", argv)
