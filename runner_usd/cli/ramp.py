"""``runner-usd ramp A.gene.usda B.gene.usda --cycles K --out RAMP.usda``: a speed ramp (§6)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from .. import genes, ramp, variant
from ..errors import ParameterError
from . import EXIT_FAILURE, EXIT_OK, assets_body, subcommand_main

HELP = "a run whose gene moves from A to B over K gait cycles (e.g. 3 -> 7 m/s), seams blended"
EXAMPLES = """  runner-usd ramp slow.gene.usda fast.gene.usda --cycles 8 --out ramp.usda
  runner-usd ramp a.gene.usda b.gene.usda --cycles 12 --fps 30 --out ramp.usdc --force --json
  runner-usd validate ramp.usda && runner-usd render ramp.usda --out frames/

cycle k of K runs the gene k/(K-1) of the way from A to B (blended as by `runner-usd blend`),
each its own steady cycle, chained with continuous travel and crossfaded seams. Up axis, units
and root motion follow A's recorded delivery options. The RunnerGeneAPI values on the
animation are A's; customData runner.ramp lists every cycle (weight, speed, start time).
A blend with no steady cycle runs the nearest gene that has one (stiffness and landing angle
within 20 %; each such cycle is one line on stderr and in --json's "repaired").
exit 1 (nothing written) when an intermediate gene is invalid or has no steady cycle and no
repair (or --no-repair) gives one"""


def add_arguments(parser) -> None:
    parser.add_argument("a", metavar="A.gene.usda", help="gene asset of the first cycle")
    parser.add_argument("b", metavar="B.gene.usda", help="gene asset of the last cycle")
    parser.add_argument("--cycles", type=int, default=8, metavar="K",
                        help="gait cycles of the run, >= 2 (default 8)")
    parser.add_argument("--out", required=True, metavar="FILE",
                        help="the animation (.usda or .usdc)")
    parser.add_argument("--fps", type=float,
                        help="frames per second (default: A's recorded fps, usually 24)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing file")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    parser.add_argument("--character", default=None, metavar="NAME|FILE",
                        help="run the ramp on this body (default: the inputs' own)")
    parser.add_argument("--no-repair", action="store_true",
                        help="refuse a blend that has no steady cycle instead of running the "
                             "nearest gene that has one")


def run(args) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import gene_asset, stage

    out = stage.check_output(args.out, args.force)  # before any work
    if not 2 <= args.cycles <= 1000:
        raise ParameterError("--cycles", args.cycles, "an integer in [2, 1000]")
    if args.fps is not None and not (np.isfinite(args.fps) and 1 <= args.fps <= 1000):
        raise ParameterError("--fps", args.fps, "[1, 1000] frames per second")
    a, b = gene_asset.read_gene_asset(args.a), gene_asset.read_gene_asset(args.b)
    body = assets_body(args, a, b)  # one body (or --character's), or one line and exit 2
    with variant.using(gene_asset.common_model(a, b)):  # the model both ran on
        return _ramp(args, out, a, b, body)


def _ramp(args, out, a, b, body) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import animation, delivery

    dl, _ = delivery.read_delivery_options(args.a)
    fps = float(args.fps) if args.fps is not None else float(dl.fps)
    try:  # a ParameterError (e.g. bodies of different sizes) is bad input: exit 2
        motion = ramp.ramp_motion(a.gene, b.gene, args.cycles, fps=fps, character=body,
                                  repair=not args.no_repair)
    except ramp.RampInfeasibleError as err:
        print(f"runner-usd ramp: {args.a} -> {args.b}: {err}; nothing written",
              file=sys.stderr)
        return EXIT_FAILURE
    except ParameterError as err:
        raise ParameterError(err.name, err.value, err.allowed,
                             err.where or f"{args.a} -> {args.b}") from None
    e = motion.extra
    info = {"from": genes.gene_hash(a.gene), "to": genes.gene_hash(b.gene),
            "weights": e["ramp_weights"], "speeds": e["ramp_genes"][:, genes.INDEX["speed"]],
            "cycleStart": e["cycle_start"], "seamStart": e["seam_windows"][:, 0]}
    repaired = []
    for k in e["ramp_repaired"]:  # the cycles whose blend had no steady cycle
        was, ran = e["ramp_blend"][k], e["ramp_genes"][k]
        repaired.append({"cycle": int(k) + 1, **{n: [float(was[genes.INDEX[n]]),
                                                     float(ran[genes.INDEX[n]])]
                                                 for n in ("stiffness", "landing_angle")}})
        if not args.quiet:
            r = repaired[-1]
            print(f"runner-usd ramp: cycle {r['cycle']} of {args.cycles} "
                  f"({ran[genes.INDEX['speed']]:.3g} m/s): the blend has no steady cycle; ran "
                  f"stiffness {r['stiffness'][0]:.0f} -> {r['stiffness'][1]:.0f} N/m, "
                  f"landing_angle {r['landing_angle'][0]:.4g} -> {r['landing_angle'][1]:.4g} "
                  "rad", file=sys.stderr)
    if repaired:
        info["repaired"] = [r["cycle"] for r in repaired]
    spec = f"ramp {Path(args.a).name} {Path(args.b).name} cycles {args.cycles}"
    path = animation.write_animation(
        motion, out, force=args.force, up_axis=dl.up_axis, meters_per_unit=dl.meters_per_unit,
        root_motion=dl.root_motion, beta=a.beta, provenance={"spec": spec},
        custom={"ramp": info}, character=body)
    if args.json:
        print(json.dumps({
            "file": str(path), "frames": motion.num_frames, "fps": fps,
            "cycles": args.cycles, "duration": float(e["cycle_start"][-1]),
            "weights": [float(x) for x in e["ramp_weights"]],
            "speeds": [float(x) for x in info["speeds"]],
            "cycle_start": [float(x) for x in e["cycle_start"]],
            "seam_windows": e["seam_windows"].tolist(), "repaired": repaired}, indent=2))
    elif not args.quiet:
        print(path)
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("ramp", argv)
