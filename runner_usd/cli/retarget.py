"""``runner-usd retarget RUN.usda --to RIG.usd --out OUT.usda``: a clip onto a studio's rig."""

from __future__ import annotations

import json
import sys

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
    from pathlib import Path

    from ..errors import OutputExistsError
    from ..usd import animation, bonemap, retarget, stage

    stage.check_output(args.out, args.force)
    if args.write_map and Path(args.write_map).exists() and not args.force:
        raise OutputExistsError(Path(args.write_map))
    rig = retarget.read_rig(args.to)
    if args.map:
        mapping = bonemap.load(args.map)
        report = {"mapped": dict(mapping), "unmapped": [r for r in bonemap.ROLES
                                                        if r not in mapping], "ambiguous": {}}
        where = args.map
    else:
        mapping, report = bonemap.auto_map(rig.joint_names)
        where = f"{args.to}: automatic bone map"
    index = bonemap.check(mapping, rig.joint_names, rig.parents, where)
    motion = animation.read_animation(args.clip)
    result = retarget.retarget(motion, rig, index)
    from ..usd import schema
    from ..usd.skel_read import read_skel

    names = {a.name for a in schema.ATTRIBUTES}
    carried = {k: v for k, v in read_skel(args.clip).attrs.items() if k in names}
    out = retarget.write_retarget(result, rig, args.out, fps=motion.fps, force=args.force,
                                  source=args.clip, runner_values=carried)
    if args.write_map:
        bonemap.save(args.write_map, mapping)
    summary = {"out": str(out), "rig": str(Path(args.to)), "frames": int(motion.num_frames),
               "joints": len(rig.joint_names), "root_scale": float(result["scale"]), **report}
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True))
    elif not args.quiet:
        print(f"mapped {len(report['mapped'])} roles: " + ", ".join(
            f"{r}={j}" for r, j in report["mapped"].items()))
        if report["unmapped"]:
            print("unmapped: " + ", ".join(report["unmapped"]))
        for r, js in report["ambiguous"].items():
            print(f"ambiguous: {r}: {', '.join(js)} (took {js[0]})", file=sys.stderr)
        print(f"wrote {out} ({motion.num_frames} frames, {len(rig.joint_names)} joints)")
    return EXIT_OK


def main(argv=None) -> int:
    return subcommand_main("retarget", argv)
