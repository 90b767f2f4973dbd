"""``runner-usd blend A.usda B.usda --weight w``: a new gene asset between two genes (§6)."""

from __future__ import annotations

import json
import sys

import numpy as np

from .. import genes, variant
from ..errors import ParameterError
from ..evolve.evaluation import score_gene
from ..model import REASONS
from ..ramp import blend_genes as blend
from . import EXIT_FAILURE, EXIT_OK, assets_body, subcommand_main

HELP = "blend two gene assets into a new one (paper §6); infeasible blends are reported"
EXAMPLES = """  runner-usd blend slow.gene.usda fast.gene.usda --weight 0.5 --out mid.gene.usda
  runner-usd blend a.gene.usda b.gene.usda -w 0.25 --out q.gene.usda --json
  runner-usd replay mid.gene.usda          # then make its animation

the new asset runs on the inputs' body; two assets of different bodies are refused (exit 2)
exit 1 (nothing written) when the blend is infeasible for the model"""

def blend_genes(a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    """The gene ``w`` of the way from ``a`` to ``b``, (G,) float64.

    One blend space for the whole toolkit: :func:`runner_usd.ramp.blend_genes` (linear, and
    geometric for the ratio-scale genes :data:`runner_usd.ramp.GEOMETRIC`).
    """
    return blend(a, b, [float(w)])[0]


def add_arguments(parser) -> None:
    parser.add_argument("a", metavar="A.usda", help="gene asset at weight 0")
    parser.add_argument("b", metavar="B.usda", help="gene asset at weight 1")
    parser.add_argument("-w", "--weight", type=float, required=True, help="0 = A, 1 = B")
    parser.add_argument("--out", required=True, metavar="FILE.usda", help="the new gene asset")
    parser.add_argument("--force", action="store_true", help="overwrite an existing file")
    parser.add_argument("--fitness", default=None, metavar="MODULE:FUNCTION",
                        help="evaluation function (default runner_usd.fitness:evaluate)")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    parser.add_argument("--character", default=None, metavar="NAME|FILE",
                        help="score and record the blend on this body (default: the inputs' own)")


def run(args) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import gene_asset, stage

    w = args.weight
    if not (np.isfinite(w) and 0.0 <= w <= 1.0):
        raise ParameterError("--weight", w, "[0, 1]")
    stage.check_output(args.out, args.force)
    a, b = gene_asset.read_gene_asset(args.a), gene_asset.read_gene_asset(args.b)
    body = assets_body(args, a, b)  # one body (or --character's), or one line and exit 2
    with variant.using(gene_asset.common_model(a, b)):  # the model both ran on
        return _blend(args, a, b, body)


def _blend(args, a, b, body) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import delivery, gene_asset

    w = args.weight
    gene = blend_genes(a.gene, b.gene, w)
    beta = (1 - w) * a.beta + w * b.beta
    try:
        genes.check(gene[None, :])
    except ParameterError as e:
        print(f"runner-usd blend: the blend at weight {w:g} is invalid ({e}); nothing written",
              file=sys.stderr)
        return EXIT_FAILURE

    sc = score_gene(gene, beta, args.fitness, character=body)
    if not sc["feasible"]:
        why = REASONS[sc["reason"]] if 0 <= sc["reason"] < len(REASONS) else "non-finite scores"
        print(f"runner-usd blend: the blend at weight {w:g} is infeasible ({why}); "
              "nothing written", file=sys.stderr)
        return EXIT_FAILURE
    scores = {k: v for k, v in sc.items() if k != "reason"}
    dl, _ = delivery.read_delivery_options(args.a)
    spec = f"blend {a.path} {b.path} weight {w:g}"
    path = gene_asset.write_gene_asset(args.out, gene, beta=beta, scores=scores,
                                       provenance={"spec": spec}, force=args.force,
                                       extra={"delivery": dl.to_dict()}, character=body)
    if args.json:
        print(json.dumps({"file": str(path), "genes": genes.to_dict(gene), "beta": beta,
                          "scores": scores}, indent=2))
    elif not args.quiet:
        print(path)
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("blend", argv)
