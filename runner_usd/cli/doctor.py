"""``runner-usd doctor``: which headless GL platforms work on this host, and why the others don't.

Each platform is tried in its own subprocess with a real pyrender render (a GL start that fails
can take the process down, and a process keeps the first platform it imports).
"""

from __future__ import annotations

import json
import os

from ..review import gl
from . import EXIT_FAILURE, EXIT_OK, subcommand_main

HELP = "check this host for review rendering: GL platforms (EGL, OSMesa), what works and why not"
EXAMPLES = """  runner-usd doctor
  runner-usd doctor --json
  RUNNER_USD_GL=osmesa runner-usd render run.usda --out review   # force a platform

exit 0 when at least one GL platform renders, 1 when none does"""


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print a JSON report")
    parser.add_argument("--timeout", type=float, default=60.0, metavar="S",
                        help="seconds per platform probe (default 60)")


def report(timeout: float = 60.0) -> dict:
    """The GL report: one entry per platform, and the one ``auto`` would pick."""
    results = gl.probe_all(timeout)
    auto = next((r["platform"] for r in results if r["ok"]), None)
    return {"platforms": results, "auto": auto, "order": list(gl.PLATFORMS),
            "env": {k: os.environ[k] for k in (gl.ENV, "PYOPENGL_PLATFORM", "EGL_PLATFORM",
                                               "EGL_DEVICE_ID") if k in os.environ}}


def print_report(rep: dict) -> None:
    print("GL platforms for review renders (auto tries " + ", ".join(rep["order"]) + "):")
    for r in rep["platforms"]:
        if r["ok"]:
            what = f"{r.get('renderer')}, OpenGL {r.get('version')}, {r.get('ms')} ms per 160x90"
            print(f"  {r['platform']:<7} works    {what}")
        else:
            print(f"  {r['platform']:<7} fails    {r['reason']}")
    for k, v in rep["env"].items():
        print(f"  env {k}={v}")
    print(f"auto picks: {rep['auto']}" if rep["auto"] else
          "auto picks: none — install Mesa's EGL (libegl-mesa0 libgl1-mesa-dri) or libosmesa6")


def run(args) -> int:
    rep = report(args.timeout)
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        print_report(rep)
    return EXIT_OK if rep["auto"] else EXIT_FAILURE


def main(argv=None) -> int:
    return subcommand_main("doctor", argv)
