"""``runner-usd batch SPEC.toml --out DIR``: many runs, on Dask or in-process, and a gait library.

Checks the whole spec first (exit 2 on any bad key or value, before any work), skips runs whose
outputs are complete, runs the rest (evolve, write USD, render frame chunks, sheets), then
writes DIR/summary.json and the gait library DIR/library.usda and prints the summary table.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from pathlib import Path

from ..errors import OutputExistsError, ParameterError
from ..evolve import load_evaluate
from ..farm import connect, dask_log_level, run_batch
from ..files import plain
from ..review.page import build_page
from . import EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_OK, subcommand_main

HELP = "run a batch of runs from a TOML spec (Dask or serial), then a summary and a gait library"
EXAMPLES = """  runner-usd batch samples/batch_small.toml --out shots/small   # LocalCluster here
  runner-usd batch samples/library.toml --out lib --workers 2 --render-chunks 4
  runner-usd batch spec.toml --out lib --scheduler tcp://farm-head:8786 --allowed-failures 5
  runner-usd batch spec.toml --out lib --serial --json > summary.json
  runner-usd batch spec.toml --check                             # validate the spec only
  runner-usd batch spec.toml --out lib --force                   # redo complete runs too

files: DIR/NAME/ per run (gene asset, animation, loop, frames/, sheet, strobe, run.json),
DIR/summary.json, DIR/library.usda (variant sets speed x emotion). A re-run skips complete runs;
exit 1 if any run failed (reason in the table), 130 on Ctrl-C (finished runs kept: re-run to
resume)."""

log = logging.getLogger(__name__)


def add_arguments(p) -> None:
    p.add_argument("spec", metavar="SPEC.toml", help="the batch spec (see samples/*.toml)")
    p.add_argument("--out", metavar="DIR", help="batch folder (default: the spec's [batch] out)")
    p.add_argument("--force", action="store_true", help="redo runs whose outputs are complete")
    p.add_argument("--serial", action="store_true",
                   help="run in this process, no Dask (debugging, or no cluster)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: sized to the machine)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="join an existing Dask scheduler (TLS etc. from Dask's configuration)")
    p.add_argument("--allowed-failures", type=int, default=3, metavar="N",
                   help="times a task may lose its worker before it fails (default 3)")
    p.add_argument("--render-chunks", type=int, metavar="N",
                   help="frame chunks per run (default: 2 on Dask, 1 serial)")
    p.add_argument("--fitness", default=None, metavar="MODULE:FUNCTION",
                   help="evaluation function of runs whose spec names none (default "
                        "runner_usd.fitness:evaluate; a spec sets it with fitness = \"...\")")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--check", action="store_true", help="only validate the spec, then exit")


def _check_options(args) -> None:
    for name in ("workers", "render_chunks"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise ParameterError("--" + name.replace("_", "-"), v, "an integer >= 1")
    if args.allowed_failures < 0:
        raise ParameterError("--allowed-failures", args.allowed_failures, "an integer >= 0")
    if args.serial and (args.scheduler or args.workers):
        raise ParameterError("--serial", "with --scheduler/--workers",
                             "--serial alone (it uses no Dask workers)")


def _preflight(batch, out: Path, force: bool) -> None:
    """Everything that can be checked before any work: the folder and other specs' runs."""
    # deferred: usd-core (pxr), loaded on first use
    from ..batch import stale

    if out.exists() and not out.is_dir():
        raise ParameterError("--out", str(out), "a folder (this is a file)")
    for run in batch.runs:
        p = stale(run, out)
        if p is not None and not force:
            err = OutputExistsError(p)
            err.args = (f"{p}: holds run {run['name']!r} of a different spec; pass --force to "
                        "replace it or choose another --out",)
            raise err


def _execute(args, batch, out: Path, progress: bool) -> list[dict]:
    if args.serial:
        # deferred: usd-core (pxr), loaded on first use
        from ..batch import run_serial

        return run_serial(batch.runs, str(out), force=args.force,
                          render_chunks=args.render_chunks or 1, progress=progress)
    # deferred: Dask, loaded on first use
    import distributed  # noqa: F401  (its import configures the "distributed" logger)

    # distributed's records also propagate to the root handler of the command line: keep
    # them at the level -v asks for (default: none)
    dlog = logging.getLogger("distributed")
    old_level = dlog.level
    dlog.setLevel(dask_log_level(getattr(args, "verbose", 0) or 0))
    try:
        return _on_dask(args, batch, out, progress, connect, run_batch)
    finally:
        dlog.setLevel(old_level)


def _on_dask(args, batch, out, progress, connect, run_batch) -> list[dict]:
    with connect(scheduler=args.scheduler, workers=args.workers,
                 allowed_failures=args.allowed_failures,
                 verbose=getattr(args, "verbose", 0) or 0) as client:
        return run_batch(client, batch.runs, str(out), force=args.force,
                         render_chunks=args.render_chunks or 2, progress=progress)


def _pending(batch, out: Path, done: list[dict]) -> list[dict]:
    """After an interrupt: complete runs from disk, the others as pending."""
    # deferred: usd-core (pxr), loaded on first use
    from ..batch import is_complete, read_run

    by_name = {r["name"]: r for r in done}
    res = []
    for run in batch.runs:
        if run["name"] in by_name:
            res.append(by_name[run["name"]])
        elif is_complete(run, str(out)):
            res.append({**read_run(run, str(out)), "skipped": True})
        else:
            res.append({"name": run["name"], "run": run, "status": "pending",
                        "reason": "interrupted before it finished; re-run to resume"})
    return res


def run(args) -> int:
    # deferred: usd-core (pxr), loaded on first use
    from ..batch import format_table, load, summarize, write_summary
    from ..usd.library import write_library

    _check_options(args)
    batch = load(args.spec)
    if args.fitness:
        load_evaluate(args.fitness)  # one line (exit 2) when it cannot be imported
        for r in batch.runs:
            if r.get("fitness") is None:
                r["fitness"] = args.fitness
    if args.check:
        if args.json:
            json.dump({"spec": args.spec, "seed": batch.seed, "out": batch.out,
                       "runs": batch.runs}, sys.stdout, indent=2)
            print()
        else:
            print(f"{args.spec}: ok, {len(batch.runs)} run(s): " + ", ".join(batch.names()))
        return EXIT_OK
    out_s = args.out or batch.out
    if not out_s:
        raise ParameterError("--out", None, "an output folder (or out = \"...\" in [batch])")
    out = Path(out_s)
    _preflight(batch, out, args.force)
    out.mkdir(parents=True, exist_ok=True)
    progress = not (args.quiet or args.json)
    t0 = time.perf_counter()
    try:
        results = _execute(args, batch, out, progress)
    except KeyboardInterrupt:
        results = _pending(batch, out, [])
        write_summary(out / "summary.json", summarize(results, spec=args.spec, out_dir=str(out)))
        n = sum(r.get("status") != "pending" for r in results)
        print(f"runner-usd batch: interrupted; {n} of {len(results)} runs complete in {out}; "
              "run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    lib = out / "library.usda"
    # the library and summary are the batch's indexes of DIR: rebuilt on every batch run
    # (the library is left untouched when nothing changed)
    write_library(lib, results, force=True)
    summary = summarize(results, spec=args.spec, out_dir=str(out), library=str(lib))
    summary["seconds"] = round(time.perf_counter() - t0, 3)
    write_summary(out / "summary.json", summary)

    page = build_page(out, summary)
    if args.json:
        json.dump(summary, sys.stdout, indent=2, sort_keys=True, allow_nan=False,
                  default=plain)
        print()
    else:
        print(format_table(results))
        c = summary["counts"]
        print(f"{c['ok']} ok, {c['failed']} failed ({c['skipped']} already complete) in "
              f"{summary['seconds']:.1f} s\n  summary  {out / 'summary.json'}\n  library  {lib}"
              f"\n  review   {page}")
    return EXIT_OK if summary["counts"]["failed"] == 0 else EXIT_FAILURE


def main(argv=None) -> int:
    return subcommand_main("batch", argv)


if __name__ == "__main__":
    sys.exit(main())
