"""``runner-usd retarget RUN.usda --to RIG.usd --out OUT.usda``: a clip onto a studio's rig."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import OutputExistsError
from . import EXIT_OK, subcommand_main

HELP = "retarget a runner_usd clip onto a studio UsdSkel rig (a layer over the rig)"
EXAMPLES = """  runner-usd retarget shots/run5/run5.usda --to rigs/hero.usd --out shots/hero5.usda
  runner-usd retarget run5.usda --to hero.usd --write-map hero.map.json --out r.usda
  runner-usd retarget run5.usda --to hero.usd --map hero.map.json --out r.usda --json

joint names are mapped automatically for our names, Unreal's Mannequin, Mixamo, Blender Rigify
(DEF- bones) and Maya HumanIK; the report says what was mapped. Required roles: pelvis, both
hips, knees and ankles. A bad map is one line and exit 2, with nothing written."""


def add_arguments(p) -> None:
    p.add_argument("clip", metavar="RUN.usda", help="a runner_usd animation (or looping run)")
    p.add_argument("--to", required=True, metavar="RIG.usd", help="the rig file (not modified)")
    p.add_argument("--map", metavar="MAP.json", help="bone map: {role: joint name}")
    p.add_argument("--write-map", metavar="FILE", help="save the bone map used (JSON)")
    p.add_argument("--out", required=True, metavar="OUT.usda", help="the retargeted layer")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument("--json", action="store_true", help="print a JSON summary")


def run(args) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import bonemap, retarget

    if args.write_map and Path(args.write_map).exists() and not args.force:
        raise OutputExistsError(Path(args.write_map))
    mapping = bonemap.load(args.map) if args.map else None
    r = retarget.retarget_file(args.clip, args.to, args.out, mapping=mapping,
                               where=args.map or "", force=args.force)
    report = r["report"]
    if args.write_map:
        bonemap.save(args.write_map, r["mapping"])
    summary = {"out": str(r["out"]), "rig": str(Path(args.to)), "frames": r["frames"],
               "joints": r["joints"], "root_scale": r["root_scale"], **report}
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True))
    elif not args.quiet:
        print(f"mapped {len(report['mapped'])} roles: " + ", ".join(
            f"{k}={j}" for k, j in report["mapped"].items()))
        if report["unmapped"]:
            print("unmapped: " + ", ".join(report["unmapped"]))
        for k, js in report["ambiguous"].items():
            print(f"ambiguous: {k}: {', '.join(js)} (took {js[0]})", file=sys.stderr)
        print(f"wrote {r['out']} ({r['frames']} frames, {r['joints']} joints)")
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("retarget", argv)
