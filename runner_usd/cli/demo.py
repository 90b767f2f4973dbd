"""runner-usd demo: the whole pipeline on built-in defaults.

Evolves a 5 m/s run (β = 0), writes its gene asset, animation and looped run as USD, renders
review frames, a contact sheet and a strobe image from the USD file, and prints where
everything is. It is a batch of one run through the batch stages
(:mod:`runner_usd.batch.stages`), written flat into ``--out``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .. import genes as gt
from .. import variant
from ..errors import OutputExistsError, ParameterError
from ..files import plain
from ..fitness import check_beta
from ..review.render import parse_size
from . import add_model, subcommand_main

HELP = "evolve a 5 m/s run, write its gene asset, animation and loop, render review frames"
EXAMPLES = """  runner-usd demo                      # writes ./runner-usd-demo/
  runner-usd demo --out /tmp/demo --force --json
  runner-usd demo --speed 7 --beta 0.45
  runner-usd demo --model paper        # on the paper's model (fixed flat foot)"""

LOOP_CYCLES = 4  # cycles of the looped run


def add_arguments(p):
    p.add_argument("--out", default="runner-usd-demo", help="output folder")
    p.add_argument("--speed", type=float, default=5.0, help="requested speed, m/s")
    p.add_argument("--beta", type=float, default=0.0, help="emotion dial, 0 <= beta < 1")
    add_model(p)
    p.add_argument("--seed", type=int, default=1)
    # 256 x 60: a human 5 m/s run (189 steps/min, 0.20 s contacts, 2.7 BW for seed 1) in
    # about 4 s of evolution here; 128 x 30 finds one as economical for this seed, with a
    # margin for the seeds and speeds a user asks for
    p.add_argument("--population", type=int, default=256, help="individuals per generation")
    p.add_argument("--generations", type=int, default=60, help="generations")
    p.add_argument("--size", default="640x360", help="render resolution WxH")
    p.add_argument("--no-render", action="store_true", help="stop after writing USD")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--fitness", default=None, metavar="MODULE:FUNCTION",
                   help="evaluation function (default runner_usd.fitness:evaluate)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")


def demo_run(args) -> dict:
    """The demo's options as a resolved batch run (checked like a batch spec)."""
    # deferred: usd-core (pxr), loaded on first use
    from ..batch.batch_spec import resolve

    check_beta(args.beta)
    lo, hi = gt.LOW[gt.INDEX["speed"]], gt.HIGH[gt.INDEX["speed"]]
    if not lo <= args.speed <= hi:
        raise ParameterError("--speed", args.speed, f"[{lo:g}, {hi:g}] m/s")
    w, h = parse_size(args.size)
    for name in ("population", "generations"):
        if getattr(args, name) < (4 if name == "population" else 1):
            raise ParameterError("--" + name, getattr(args, name),
                                 "an integer >= " + ("4" if name == "population" else "1"))
    name = f"run_{args.speed:g}ms_beta{args.beta:g}".replace(".", "p")
    render = not args.no_render
    run = {"name": name, "speed": args.speed, "beta": args.beta, "seed": args.seed,
           "population": args.population, "generations": args.generations,
           "loop_cycles": LOOP_CYCLES, "size": [w, h], "formats": "png" if render else "none",
           "sheet": render, "strobe": render}
    if args.fitness:
        run["fitness"] = args.fitness
    run["model"] = args.model or variant.current()
    return resolve({"batch": {}, "run": [run]}, "runner-usd demo options").runs[0]


def run(args) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..batch.stages import evolve_into, finish_stage, render_stage

    run_ = demo_run(args)
    name = run_["name"]
    out = Path(args.out)
    gene_path = out / f"{name}.gene.usda"
    if gene_path.exists() and not args.force:
        raise OutputExistsError(gene_path)
    progress = not args.quiet
    evolved = evolve_into(run_, out, force=args.force, progress=progress)
    if evolved["status"] != "ok":
        print(f"runner-usd demo: {evolved.get('reason')}", file=sys.stderr)
        return 1
    renders = [] if args.no_render else [render_stage(evolved, 0, 1, progress=progress)]
    res = finish_stage(evolved, renders, progress=progress)
    if res["status"] != "ok":
        print(f"runner-usd demo: {res.get('reason')}", file=sys.stderr)
        return 1
    d = Path(res["dir"])
    files = {k: str(d / v) for k, v in res["files"].items()}
    files["summary"] = str(d / "run.json")
    summary = {"gene": res["gene"], "scores": res["scores"], "metrics": res["metrics"],
               "files": files}
    if not args.no_render:
        summary["render"] = {"out_dir": str(d / "frames"), "frames": res.get("rendered"),
                             "sheet": files.get("sheet"), "strobe": files.get("strobe")}
    s = res["scores"]
    if args.json:
        json.dump(summary, sys.stdout, indent=2, default=plain)
        print()
    else:
        print(f"evolved {args.speed:g} m/s, beta {args.beta:g}: eval {s['eval']:.6f}"
              f"  gamma {s['gamma']:.4g}  E_r {s['effort']:.4g}")
        for k, v in files.items():
            if k not in ("sheet", "strobe"):
                print(f"  {k:<12} {v}")
        if "render" in summary:
            r = summary["render"]
            for k in ("out_dir", "sheet", "strobe"):
                if r.get(k):
                    print(f"  {k:<12} {r[k]}")
    return 0


def main(argv=None) -> int:
    return subcommand_main("demo", argv)
