"""runner-usd demo: the whole pipeline on built-in defaults.

Evolves a 5 m/s run (β = 0), writes its gene asset, animation and looped run as USD, renders
review frames and a contact sheet from the USD file, and prints where everything is.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HELP = "evolve a 5 m/s run, write its gene asset, animation and loop, render review frames"
EXAMPLES = """  runner-usd demo                      # writes ./runner-usd-demo/
  runner-usd demo --out /tmp/demo --force --json
  runner-usd demo --speed 7 --beta 0.45"""


def add_arguments(p):
    p.add_argument("--out", default="runner-usd-demo", help="output folder")
    p.add_argument("--speed", type=float, default=5.0, help="requested speed, m/s")
    p.add_argument("--beta", type=float, default=0.0, help="emotion dial, 0 <= beta < 1")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--population", type=int, default=128)
    p.add_argument("--generations", type=int, default=30)
    p.add_argument("--size", default="640x360", help="render resolution WxH")
    p.add_argument("--no-render", action="store_true", help="stop after writing USD")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--json", action="store_true", help="print a JSON summary")


def run(args) -> int:
    from .. import genes as G
    from ..errors import OutputExistsError
    from ..evolve import EvolveSpec, evolve
    from ..fitness import check_beta
    from ..gait import metrics
    from ..model import simulate
    from ..usd import delivery, schema

    check_beta(args.beta)
    out = Path(args.out)
    name = f"run_{args.speed:g}ms_beta{args.beta:g}".replace(".", "p")
    gene_path = out / f"{name}.gene.usda"
    if gene_path.exists() and not args.force:
        raise OutputExistsError(gene_path)
    out.mkdir(parents=True, exist_ok=True)
    spec = EvolveSpec(speed=args.speed, beta=args.beta, population=args.population,
                      generations=args.generations)
    result = evolve(spec, seed=args.seed, progress=not args.quiet,
                    checkpoint=out / f"{name}.checkpoint.json", force=args.force)
    if result.gene is None:
        print(f"runner-usd demo: no feasible gene found for {args.speed} m/s", file=sys.stderr)
        return 1
    sim = simulate(result.gene)
    motion = sim.motion(0, fps=24, cycles=1)
    met = metrics(sim.motion(0, fps=240))
    prov = schema.provenance(seed=args.seed, generation=result.generations, spec="demo")
    scores = {k: result.scores[k] for k in ("gamma", "effort", "eval", "feasible")}
    files = delivery.write_delivery(out, name, motion, beta=args.beta, scores=scores,
                                    provenance=prov, metrics=met, force=args.force)
    summary = {"gene": G.to_dict(result.gene), "scores": result.scores, "metrics": met,
               "files": {k: str(v) for k, v in files.items()}}
    if not args.no_render:
        from ..review.render import parse_size, render_clip

        rendered = render_clip(str(files["animation"]), str(out / f"{name}.frames"),
                               size=parse_size(args.size), sheet=True, strobe=True,
                               force=args.force, progress=not args.quiet)
        summary["render"] = rendered
    if args.json:
        json.dump(summary, sys.stdout, indent=2, default=str)
        print()
    else:
        print(f"evolved {args.speed:g} m/s, beta {args.beta:g}: eval {result.scores['eval']:.6f}"
              f"  gamma {result.scores['gamma']:.4g}  E_r {result.scores['effort']:.4g}")
        for k, v in summary["files"].items():
            print(f"  {k:<10} {v}")
        if "render" in summary:
            r = summary["render"]
            for k in ("out_dir", "sheet", "strobe"):
                if r.get(k):
                    print(f"  {k:<10} {r[k]}")
    return 0


def main(argv=None) -> int:
    from . import subcommand_main

    return subcommand_main("demo", argv)
