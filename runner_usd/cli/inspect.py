"""``runner-usd inspect FILE``: the genes, β, scores, gait metrics and provenance of a file."""

from __future__ import annotations

import json

from .. import genes
from . import EXIT_OK, subcommand_main

HELP = "show a gene asset's or a clip's genes, beta, scores, gait metrics and provenance"
EXAMPLES = """  runner-usd inspect out/run5.gene.usda
  runner-usd inspect out/run5.usdc --json | jq .genes.speed"""


def add_arguments(parser) -> None:
    parser.add_argument("file", metavar="FILE", help="a gene asset or a runner_usd animation")
    parser.add_argument("--json", action="store_true", help="print a JSON object")


def describe(path) -> dict:
    """Everything ``inspect`` shows, as plain JSON types."""
    # deferred: usd-core (pxr), loaded on first use
    from pxr import Sdf

    from ..usd import gene_asset

    asset = gene_asset.read_gene_asset(path, composed=True)
    layer = Sdf.Layer.OpenAsAnonymous(str(path))
    if layer.GetCompositionAssetDependencies():
        # deferred: usd-core (pxr), loaded on first use
        from ..usd.stage import open_stage

        layer = open_stage(path).Flatten()  # e.g. a looping run: values come from its clip
    info = dict(layer.customLayerData.get("runner", {}))
    spec = layer.GetPrimAtPath(asset.prim)
    prim_info = dict(spec.customData.get("runner", {})) if spec else {}
    metrics = dict(prim_info.get("metrics", info.get("metrics", {})))
    out = {
        "file": str(path), "prim": asset.prim, "geneHash": genes.gene_hash(asset.gene),
        "genes": genes.to_dict(asset.gene), "beta": asset.beta, "scores": asset.scores,
        "metrics": {k: float(v) for k, v in sorted(metrics.items())},
        "provenance": asset.provenance,
    }
    if "delivery" in info:
        out["delivery"] = dict(info["delivery"])
    for k in ("rootMotion", "cycles", "looped", "framesPerCycle"):
        if k in prim_info:
            out.setdefault("clip", {})[k] = prim_info[k]
    return out


def table(d: dict) -> str:
    lines = [f"{d['file']}  ({d['prim']}, gene {d['geneHash']})", "genes:"]
    for g in genes.GENES:
        lines.append(f"  {g.name:15s} {g.symbol:4s} {d['genes'][g.name]:>12.6g} {g.unit}")
    lines.append(f"  {'beta':15s} {'β':4s} {d['beta']:>12.6g} 1")
    for section in ("scores", "metrics", "provenance", "delivery", "clip"):
        if d.get(section):
            lines.append(f"{section}:")
            for k, v in d[section].items():
                lines.append(f"  {k:15s} {v:>12.6g}" if isinstance(v, float) else
                             f"  {k:15s} {v!s:>12s}")
    return "\n".join(lines)


def run(args) -> int:
    d = describe(args.file)
    print(json.dumps(d, indent=2) if args.json else table(d))
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("inspect", argv)
