"""runner-usd simulate: run the model for one gene and report its gait and scores."""

from __future__ import annotations

import json
import sys

from .. import genes as G
from .. import run_spec as specmod
from .. import variant
from ..bodies import describe
from ..errors import ParameterError
from ..evolve.evaluation import score_gene
from ..gait import METRIC_UNITS, metrics
from ..model import REASONS, simulate
from . import add_character, add_model, character_of, subcommand_main

HELP = "simulate one gene (defaults, overrides or a spec file) and report gait metrics"
EXAMPLES = """  runner-usd simulate                         # the default adult runner at 5 m/s
  runner-usd simulate --speed 7 --set stiffness=40000 --set landing_angle=0.35
  runner-usd simulate --spec samples/fig06_one_leg.toml --json
  runner-usd simulate --character child --speed 3 --set leg_length=0.613
  runner-usd simulate --model paper           # the paper's model and default gene, 5 m/s"""


def add_arguments(p):
    p.add_argument("--spec", metavar="FILE", help="a run spec (TOML), e.g. samples/*.toml")
    p.add_argument("--speed", type=float, help="horizontal speed, m/s")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="set a gene (repeatable): " + ", ".join(G.NAMES))
    p.add_argument("--beta", type=float, default=0.0, help="emotion dial for eval (eq 16)")
    p.add_argument("--fps", type=float, default=240.0, help="frame rate for the metrics")
    p.add_argument("--fitness", default=None, metavar="MODULE:FUNCTION",
                   help="evaluation function for the scores (default runner_usd.fitness:evaluate)")
    p.add_argument("--json", action="store_true", help="print JSON")

    add_character(p)
    add_model(p)


def parse_sets(items) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in G.INDEX:
            raise ParameterError("--set", item, "NAME=VALUE with NAME one of " + ", ".join(G.NAMES))
        try:
            out[name] = float(value)
        except ValueError:
            raise ParameterError(name, value, "a number") from None
    return out


def run(args) -> int:
    if not args.spec:
        return _simulate(args, G.default_gene(variant.current()), {}, "default")
    sp = specmod.load(args.spec)
    if sp.variant is not None and args.model not in (None, sp.variant):
        raise ParameterError("--model", args.model,
                             f"{sp.variant!r}, the model this spec runs on", args.spec)
    with variant.using(sp.variant or variant.current()):  # the paper's figures name theirs
        return _simulate(args, sp.gene, sp.model, sp.name)


def _simulate(args, gene, model, name) -> int:
    over = parse_sets(args.set)

    body = character_of(args)
    if args.character is not None:  # the body's own leg and mass unless set
        for k, v in (("leg_length", body.spring_length), ("mass", body.mass)):
            over.setdefault(k, v)
    if args.speed is not None:
        over["speed"] = args.speed
    for k, v in over.items():
        gene[G.INDEX[k]] = v

    sim = simulate(gene, character=body, **model)

    out = {"name": name, "gene": G.to_dict(gene), "feasible": bool(sim.feasible[0]),
           "character": describe(body),
           "reason": REASONS[sim.reason[0]], "steady": sim.steps.steady}
    if sim.feasible[0] and sim.steps.steady:  # the fitness scores steady cycles
        sc = score_gene(gene, args.beta, args.fitness, character=body)
        out["scores"] = {k: v for k, v in sc.items() if k not in ("feasible", "reason")}
        out["scores"]["beta"] = args.beta
    if sim.feasible[0]:
        out["metrics"] = metrics(sim.motion(0, fps=args.fps))
        out["period_s"] = float(sim.steps.duration[0])
    if args.json:
        json.dump(out, sys.stdout, indent=2, sort_keys=True)
        print()
    else:
        print(f"{name}: {'feasible' if out['feasible'] else 'infeasible: ' + out['reason']}")
        for k, v in out["gene"].items():
            print(f"  {k:<16} {v:>12.6g} {G.GENES[G.INDEX[k]].unit}")
        if "scores" in out:
            s = out["scores"]
            print(f"  gamma {s['gamma']:.4g}   E_r {s['effort']:.4g}   eval {s['eval']:.6f}")
        if sim.feasible[0]:
            for k, v in out["metrics"].items():
                print(f"  {k:<22} {v:>10.4g} {METRIC_UNITS[k]}")
    return 0 if out["feasible"] else 1


def main(argv=None) -> int:
    return subcommand_main("simulate", argv)
