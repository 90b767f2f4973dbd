"""``runner-usd evolve``: evolve the genes of a run for a speed and β.

The result (best gene, scores, history, the best gene's Motion summary and gait metrics) is JSON;
``--usd DIR`` also delivers the run as USD: gene asset, animation and looping run side by side.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .. import genes as gt
from ..errors import OutputExistsError, ParameterError
from ..evolve import EvolveSpec, evolve, load_evaluate
from ..evolve.result import delivered_effort_parts
from ..farm import add_cluster_arguments, evolve_map
from ..model import REASONS, simulate
from . import EXIT_FAILURE, EXIT_OK, add_character, add_model, character_of, subcommand_main

HELP = "evolve the genes of a run for a speed and beta (genetic algorithm, paper §4)"
EXAMPLES = """\
  runner-usd evolve --speed 5 --beta 0 --seed 1 --out run5.json
  runner-usd evolve --speed 10 --beta 0.7 --population 128 --generations 60 --json
  runner-usd evolve --speed 5 --seed 1 --out run5.json --resume    # continue after Ctrl-C
  runner-usd evolve --speed 7 --pareto --out front7.json            # front over (gamma, E_r)
  runner-usd evolve --speed 5 --free eta --set leg_length=1.0       # evolve eta, fix l
  runner-usd evolve --speed 5 --seed 1 --usd shots/run5 --name run5  # + gene asset, clip, loop
  runner-usd evolve --speed 5 --population 4096 --workers 2          # generations split on Dask
  runner-usd evolve --speed 3 --character child --usd shots/kid --name kid3  # another body
  runner-usd evolve --speed 5 --model paper --usd shots/pap5 --name pap5   # the paper's model
  runner-usd evolve --speed 5 --character samples/unreal_names.body.toml --usd shots/ue
                                                        # files with Unreal's joint names
  runner-usd evolve --speed 5 --deliver-on rigs/hero.usd --usd shots/hero     # onto a rig"""


def add_arguments(p) -> None:
    p.add_argument("--speed", type=float, required=True, help="horizontal speed, m/s (fixed)")
    p.add_argument("--beta", type=float, default=0.0,
                   help="emotion, 0 <= beta < 1: 0 most economical, larger brisker (eq 16)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--population", type=int, default=64, help="individuals per generation")
    p.add_argument("--generations", type=int, default=40,
                   help="generations, the first one random (budget = population x generations)")
    p.add_argument("--eta", type=float, default=None,
                   help="fix the balance sensitivity eta, rad/s^2 (default 5)")
    p.add_argument("--set", action="append", default=[], metavar="GENE=VALUE",
                   help="fix any gene (repeatable), e.g. --set leg_length=0.9")
    p.add_argument("--free", action="append", default=[], metavar="GENE",
                   help="evolve a gene that is fixed by default: leg_length, mass, eta")
    p.add_argument("--pareto", action="store_true",
                   help="multi-objective: evolve the front over (gamma, E_r); the result holds "
                        "it, and its best gene is the one eq 16 prefers at --beta")
    p.add_argument("--out", type=Path, default=None, help="write the result JSON here")
    p.add_argument("--checkpoint", type=Path, default=None,
                   help="checkpoint file (default OUT.ckpt.npz with --out); removed on success")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    p.add_argument("--force", action="store_true",
                   help="overwrite OUT and start over even if a checkpoint exists")
    p.add_argument("--chunks", type=int, default=1,
                   help="split each generation into this many evaluation calls")
    p.add_argument("--fitness", default=None, metavar="MODULE:FUNCTION",
                   help="evaluation function (default runner_usd.fitness:evaluate)")
    p.add_argument("--usd", type=Path, default=None, metavar="DIR",
                   help="also write NAME.gene.usda, NAME.usda and NAME.loop.usda into DIR")
    p.add_argument("--name", default=None,
                   help="file-name stem for --usd (default run_<speed>ms_beta<beta>)")
    p.add_argument("--fps", type=float, default=24.0, help="frames per second of the clip")
    p.add_argument("--loop-cycles", type=int, default=8,
                   help="cycles of the looping run written with --usd (0: none)")
    p.add_argument("--json", action="store_true", help="print the result JSON on stdout")

    add_character(p)
    add_model(p)
    p.add_argument("--deliver-on", metavar="RIG.usd", default=None,
                   help="evolve with this UsdSkel rig's proportions and also write the run "
                        "retargeted onto it, NAME.<rig>.usda in the --usd folder")

    add_cluster_arguments(p, retries=False)


def _fixed(args) -> dict[str, float]:
    fixed: dict[str, float] = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            raise ParameterError("--set", item, "GENE=VALUE, e.g. leg_length=0.9")
        try:
            fixed[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(name.strip(), value, "a number") from None
    if args.eta is not None:
        fixed["eta"] = args.eta
    return fixed


def _reason(code: str) -> str:
    """The model's name for an elimination code."""
    i = int(code)
    return REASONS[i] if 0 <= i < len(REASONS) else f"reason {code}"


def _summary(result) -> str:
    s, h = result.scores, result.history
    lines = [f"evolved {result.generations} generations, {result.evaluations} genes "
             f"(speed {result.spec.speed:g} m/s, beta {result.spec.beta:g}, seed {result.seed})"]
    if h:
        last = h[-1]
        elim = ", ".join(f"{_reason(c)} {n}" for c, n in last["eliminated"].items()) or "none"
        lines.append(f"last generation: {last['feasible']}/{last['batch']} feasible, "
                     f"eliminated: {elim}")
    if not result.feasible:
        return "\n".join(lines)
    lines.append(f"best eval {s['eval']:.6f}  gamma {s['gamma']:.6g}  E_r {s['effort']:.6g}")
    for g, v in zip(gt.GENES, result.gene, strict=True):
        tag = "" if g.name not in result.fixed else "  (fixed)"
        lines.append(f"  {g.name:14s} {v:12.6g} {g.unit}{tag}")
    if result.front is not None:
        lines.append(f"Pareto front: {len(result.front)} genes, E_r "
                     f"{result.front.effort.min():.4g} .. {result.front.effort.max():.4g}")
    return "\n".join(lines)


def _delivery_plan(args, spec):
    """Check the --usd outputs before evolving (minutes of work must not end in 'file exists')."""
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import delivery as dl

    if args.usd is None:
        return None, {}
    if args.usd.exists() and not args.usd.is_dir():
        raise ParameterError("--usd", str(args.usd), "a folder")
    name = args.name or f"run_{spec.speed:g}ms_beta{spec.beta:g}".replace(".", "p")
    d = dl.Delivery(fps=args.fps, loop_cycles=args.loop_cycles).check()
    paths = dl.paths(args.usd, name, d)
    if args.deliver_on is not None:
        paths["rig"] = args.usd / f"{name}.{Path(args.deliver_on).name.split('.')[0]}.usda"
    if not args.force:
        for p in paths.values():
            if p.exists():
                raise OutputExistsError(p)
    args.name = name
    return d, paths


def _deliver(args, result, delivery):
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import delivery as dl
    from ..usd import schema

    args.usd.mkdir(parents=True, exist_ok=True)
    motion = simulate(result.gene, character=result.body).motion(0, fps=delivery.fps,
                                                                 cycles=delivery.cycles)
    prov = schema.provenance(seed=result.seed, generation=result.generations, spec="evolve")
    scores = {k: result.scores[k] for k in ("gamma", "effort", "eval", "feasible")}
    scores.update(delivered_effort_parts(result))
    return dl.write_delivery(args.usd, args.name, motion, beta=result.spec.beta, scores=scores,
                             provenance=prov, metrics=result.extra.get("metrics"),
                             delivery=delivery, character=result.body, force=args.force)


def _onto_rig(args, animation_file, usd_paths):
    """The delivered animation retargeted onto ``--deliver-on`` (runner_usd.usd.retarget)."""
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import retarget

    return retarget.retarget_file(animation_file, args.deliver_on, usd_paths["rig"],
                                  where=f"{args.deliver_on}: bone map", force=args.force)["out"]


def run(args) -> int:
    if args.deliver_on is not None:
        if args.character is not None:
            raise ParameterError("--deliver-on", args.deliver_on, "either --deliver-on or "
                                 "--character (the rig gives the body)")
        if args.usd is None:
            raise ParameterError("--deliver-on", args.deliver_on, "with --usd DIR (where the "
                                 "run and its retargeted layer go)")
        args.character = args.deliver_on
    body = character_of(args)
    spec = EvolveSpec(speed=args.speed, beta=args.beta, population=args.population,
                      generations=args.generations, fixed=_fixed(args), free=tuple(args.free),
                      pareto=args.pareto)
    if args.chunks < 1:
        raise ParameterError("--chunks", args.chunks, "an integer >= 1")
    out = args.out
    if out is not None:
        if out.exists() and not (args.force or args.resume):
            raise OutputExistsError(out)
        if not out.parent.is_dir():
            raise ParameterError("--out", str(out), "a file in an existing folder")
    delivery, usd_paths = _delivery_plan(args, spec)
    ckpt = args.checkpoint or (out.with_name(out.name + ".ckpt.npz") if out else None)
    evaluate = load_evaluate(args.fitness)

    with evolve_map(args) as (dask_map, chunks):  # in-process unless --workers / --scheduler
        result = evolve(spec, args.seed, evaluate, map=dask_map, chunks=chunks, checkpoint=ckpt,
                        resume=args.resume, force=args.force, progress=not args.quiet,
                        character=body)
    result.describe(fps=args.fps)
    if delivery and result.feasible and result.extra.get("motion") is None:
        print(f"runner-usd evolve: the model cannot run the best gene "
              f"({result.extra.get('model_reason')}); no USD written", file=sys.stderr)
        delivery = None
    written = _deliver(args, result, delivery) if result.feasible and delivery else {}
    if written and args.deliver_on is not None:
        written["rig"] = _onto_rig(args, written["animation"], usd_paths)
    if written:
        result.extra["files"] = {k: str(v) for k, v in sorted(written.items())}
    if out is not None:
        result.save(out, force=True)  # checked above; the run itself may have taken minutes
        if ckpt is not None:
            ckpt.unlink(missing_ok=True)
    if args.json:
        sys.stdout.write(result.to_json())
    else:
        print(_summary(result) + (f"\nwrote {out}" if out is not None else ""))
        for k, v in sorted(written.items()):
            print(f"wrote {k:<9} {v}")
    if not result.feasible:
        print(f"runner-usd evolve: no feasible gene in {result.evaluations} evaluations "
              f"at {spec.speed:g} m/s", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("evolve", argv)


if __name__ == "__main__":
    sys.exit(main())
