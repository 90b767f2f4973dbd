"""Benchmark: one batch on a LocalCluster of 2 worker processes against 1, side by side.

Two batches, each measured on both clusters: a *render-heavy* one (by default 8 small but real
runs: population 64 x 10 generations, USD delivery, tiny review renders in 2 frame chunks and a
contact sheet) and an *evolution-heavy* one (the same runs at population 128 x 30 with no frames
rendered: USD delivery only). Each runs on a 1-worker and then on a
2-worker LocalCluster, each into its own folder; the wall times give the speed-up (the goal of
issue 6 is >= 1.7x on 2 cores) and the two batches are checked to give the same summaries and
byte-identical USD files. The scheduling overhead per task is measured on the 2-worker cluster:
many no-op tasks submitted at once (throughput, ms/task) and one after another (round trip).

Each worker runs the model's kernels and Mesa's GL on one thread (``--threads 1``, the default),
so the speed-up is that of the workers alone; ``--threads 0`` leaves each worker its share of
the cores as ``runner-usd batch`` does, where one worker already threads a large population
over both cores and a second worker adds less.

Cluster start-up, the workers' first imports (numpy, usd-core, pyrender) and their compiled
kernels' first load are timed apart, not in the batch times. The machine may be shared: the
load average before and after is printed with the numbers; a loaded machine lowers the
speed-up.

What limits the speed-up, each measured and the larger named in the output (``limit``): with
W workers it is W × (busy share on W / busy share on 1) / (task slow-down), so either

- the tasks ran slower side by side (``task_slowdown``: the stages' own times summed, on W
  workers over on 1): other users' load on the cores, a shared bottleneck (memory
  bandwidth, the shared cache, virtual cores on one host core), or one worker already using
  more than one core (``cores_used``: its CPU seconds over the batch's time; a render's GL
  rasterizer thread and image writer thread run beside its Python thread even at one GL
  thread); where the workers got fewer cores than they had busy tasks, the rest went to
  other load; or
- the workers stood idle (``utilization``): the batch's tail, where the last runs are fewer
  than the workers. A run's evolution is one task, so no batch finishes before its longest
  run's evolution, render chunk and finish (``tail_bound`` = the work over that critical
  path, at most W). Runs of unequal length (a β > 0 run evolves its β = 0 reference first,
  twice the work) can leave a worker idle at the end; an evolution-heavy batch has only its
  runs' evolutions to spread, where a render-heavy one also has render chunks, smaller tasks
  that fill such gaps.

Run: ``runner-usd bench farm [--quick] [--json]`` or ``python -m runner_usd.bench.farm [--runs 8]
[--population 64] [--generations 10] [--stages batch|selftest] [--threads 1]``.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from ..errors import ParameterError
from ..farm import connect, run_batch, selftest
from ..fitness import evaluate
from ..genes import default_gene

__all__ = ["run", "report", "main", "bench_runs"]

_SPEEDS = (5.0, 6.0, 7.0, 5.5, 6.5, 8.0, 4.5, 7.5)  # m/s, cycled over the runs
_BETAS = (0.0, 0.3)  # cycled: economical and brisk


def bench_runs(runs: int = 8, population: int = 64, generations: int = 10,
               size: str = "96x54", formats: str = "png", sheet: bool = True) -> list[dict]:
    """The benchmark's batch: resolved runs from a generated TOML spec (seed 11)."""
    # deferred: usd-core (pxr), loaded on first use
    from ..batch.batch_spec import loads

    lines = ["[batch]", "seed = 11", f"population = {int(population)}",
             f"generations = {int(generations)}", f'size = "{size}"', "strobe = false",
             f"sheet = {'true' if sheet else 'false'}", f'formats = "{formats}"', ""]
    for i in range(int(runs)):
        lines += ["[[run]]", f'name = "bench{i:02d}"', f"speed = {_SPEEDS[i % len(_SPEEDS)]}",
                  f"beta = {_BETAS[i % len(_BETAS)]}", ""]
    return loads("\n".join(lines), "<bench farm>").runs


def _noop(x):
    return x


def _warm() -> int:
    """A worker's first imports and its compiled kernels' first load, outside the timed batch."""
    # deferred: usd-core (pxr), loaded on first use
    import runner_usd.batch.stages  # noqa: F401

    evaluate(default_gene()[None, :])  # a steady run: loads every kernel from numba's cache
    return os.getpid()


def _usd_digest(folder: Path) -> dict[str, str]:
    """SHA-256 of every USD file under ``folder``, by relative path."""
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.suffix in (".usda", ".usdc", ".usd"):
            out[p.relative_to(folder).as_posix()] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _core(results: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in ("seconds", "dir", "skipped")}
            for r in results]


def _load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def run(runs: int = 8, population: int = 64, generations: int = 10, workers=(1, 2),
        render_chunks: int = 2, noop_tasks: int = 1000, roundtrips: int = 100,
        stages: str = "batch", progress: bool = False, repeat: int = 1,
        formats: str = "png", threads: int | None = 1) -> dict:
    """Measure, side by side in one process (``repeat`` interleaved rounds, best of each).

    ``threads``: the model's kernel threads and Mesa's GL threads in each worker
    (``RUNNER_USD_THREADS``, ``LP_NUM_THREADS``). 1 (the default) gives the speed-up of the
    workers alone; None leaves each worker the cluster's share of the cores, as
    ``runner-usd batch`` does, so one worker already threads over both cores where a batch is
    large enough and the speed-up of a second worker is smaller.

    Returns
    -------
    dict
        ``runs``, ``population``, ``generations``, ``render_chunks``, ``cpu_count``, ``stages``,
        ``threads_per_worker`` (None: the cluster's share);
        per worker count (dicts keyed by str(workers)): ``batch_s``, ``startup_s``,
        ``work_s`` (the stages' own times summed over runs; more than with 1 worker means
        tasks slowed each other down, e.g. sharing cores with other users) and
        ``utilization`` (work_s / (batch_s x workers): the rest is idle or overhead),
        ``stage_s`` (work_s by stage: evolve, render, finish), ``cores_used`` (the
        workers' CPU seconds in the batch, every thread, over batch_s),
        ``speedup`` (batch time on the fewest workers / on the most), ``task_slowdown``
        (work_s on the most workers / on the fewest: > 1 when the cores are shared),
        ``speedup_bound`` (the speed-up that slow-down allows), ``critical_s`` (the longest
        run's evolve + one render chunk + finish, s), ``tail_bound`` (work_s on the fewest
        workers / that critical path, at most the worker ratio: the speed-up the longest run
        allows), ``limit`` (which loss costs more, in words), ``ok_runs`` (runs with
        status ok), ``identical`` (same summaries), ``usd_identical`` (same USD bytes),
        ``usd_files``, ``noop_ms_per_task`` (throughput of ``noop_tasks`` tasks at once),
        ``roundtrip_ms`` (one task submitted and gathered at a time), ``load_before`` /
        ``load_after`` (1, 5, 15 min load averages).
    """
    if stages == "selftest":
        st = selftest
        batch = [{"name": r["name"], "seed": r["seed"], "evolve": r["evolve"]}
                 for r in bench_runs(runs, population, generations)]
    else:
        # deferred: usd-core (pxr), loaded on first use
        from ..batch import stages as st

        batch = bench_runs(runs, population, generations, formats=formats,
                           sheet=formats != "none")
    out: dict = {"runs": len(batch), "population": population, "generations": generations,
                 "formats": formats,
                 "render_chunks": render_chunks, "cpu_count": os.cpu_count(), "stages": stages,
                 "threads_per_worker": threads,
                 "batch_s": {}, "startup_s": {}, "work_s": {}, "utilization": {}, "stage_s": {},
                 "critical_s": {}, "cores_used": {}, "load_before": _load()}
    results, digests = {}, {}
    with tempfile.TemporaryDirectory(prefix="runner-usd-bench-farm-") as tmp:
        # interleaved repeats, best of each: load from other users only ever adds time
        for rep in range(max(1, int(repeat))):
            for n in workers:
                folder = Path(tmp) / f"w{n}-{rep}"
                m = _measure(n, batch, folder, st, render_chunks, progress,
                             (noop_tasks, roundtrips) if n == max(workers) else None, threads)
                results.setdefault(n, m["results"])
                if m["results"] != results[n]:
                    results[n] = None  # not repeatable: reported as not identical
                digests.setdefault(n, _usd_digest(folder))
                key = str(n)
                if key not in out["batch_s"] or m["batch_s"] < out["batch_s"][key]:
                    for k in ("batch_s", "startup_s", "work_s", "utilization", "stage_s",
                              "critical_s", "cores_used"):
                        out[k][key] = m[k]
                    if "noop_ms_per_task" in m:
                        out.update({k: m[k] for k in ("noop_tasks", "noop_ms_per_task",
                                                      "roundtrip_ms")})
    lo, hi = min(workers), max(workers)
    out["repeat"] = max(1, int(repeat))
    out["speedup"] = out["batch_s"][str(lo)] / out["batch_s"][str(hi)]
    # Tasks running side by side each took this much longer than alone: the cores were not
    # all ours (other users' load) or shared a bottleneck. The speed-up it leaves, at best:
    if out["work_s"][str(lo)] > 0:
        out["task_slowdown"] = out["work_s"][str(hi)] / out["work_s"][str(lo)]
        out["speedup_bound"] = (hi / lo) / out["task_slowdown"]
    else:  # stages that report no times
        out["task_slowdown"] = out["speedup_bound"] = None
    crit = out["critical_s"][str(lo)]
    out["tail_bound"] = (min(hi / lo, out["work_s"][str(lo)] / crit) if crit > 0 else None)
    out["ok_runs"] = sum(r.get("status") == "ok" for r in results[hi] or [])
    out["identical"] = (results[lo] is not None and results[hi] is not None
                        and _core(results[lo]) == _core(results[hi]))
    out["usd_identical"] = digests[lo] == digests[hi]
    out["usd_files"] = len(digests[hi])
    out["load_after"] = _load()
    out["limit"] = _limit(out, lo, hi)
    return out


@contextlib.contextmanager
def _threads(n: int | None):
    """Workers spawned inside get ``n`` kernel and GL threads each (None: their share)."""
    keys = ("RUNNER_USD_THREADS", "LP_NUM_THREADS")
    old = {k: os.environ.get(k) for k in keys}
    if n is not None:
        os.environ.update({k: str(int(n)) for k in keys})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _measure(n: int, batch, folder: Path, st, render_chunks: int, progress: bool,
             overhead, threads: int | None) -> dict:
    """One batch on a fresh n-worker LocalCluster (and the no-op overhead if asked)."""
    m: dict = {}
    t0 = time.perf_counter()
    with _threads(threads), connect(workers=n) as client:
        client.run(_warm)
        cpu0 = client.run(_cpu_s)
        m["startup_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = run_batch(client, batch, folder, render_chunks=render_chunks,
                        progress=progress, stages=st)
        m["batch_s"] = time.perf_counter() - t0
        cpu1 = client.run(_cpu_s)
        # CPU seconds the workers' processes used in the batch, all their threads
        # (kernels, GL rasterizer, image writer); a worker that died in it is not counted
        m["cores_used"] = sum(cpu1[a] - cpu0[a] for a in cpu1 if a in cpu0) / m["batch_s"]
        if overhead is not None:
            m.update(_overhead(client, *overhead))
    m["results"] = _core(res)
    # the stages' own times: per-task slow-down from sharing cores, idle workers
    m["stage_s"] = {k: sum((r.get("seconds") or {}).get(k) or 0.0 for r in res)
                    for k in ("evolve", "render", "finish")}
    m["work_s"] = sum((r.get("seconds") or {}).get("total") or 0.0 for r in res)
    m["utilization"] = m["work_s"] / (m["batch_s"] * n)
    # the longest chain of one run's tasks: its evolution, one render chunk, its finish
    m["critical_s"] = max((_critical(r.get("seconds") or {}, render_chunks) for r in res),
                          default=0.0)
    return m


def _cpu_s() -> float:
    """This process's CPU time, s (user + system, every thread)."""
    t = os.times()
    return t.user + t.system


def _critical(sec: dict, render_chunks: int) -> float:
    """A run's critical path, s: evolve, then one of its render chunks, then finish."""
    return ((sec.get("evolve") or 0.0) + (sec.get("render") or 0.0) / max(1, render_chunks)
            + (sec.get("finish") or 0.0))


def _limit(out: dict, lo: int, hi: int) -> str:
    """Which of the two losses (tasks slower side by side, idle workers) costs more."""
    if out["task_slowdown"] is None:
        return "unknown: the stages report no times"
    idle = out["utilization"][str(lo)] / max(out["utilization"][str(hi)], 1e-12)
    slow = out["task_slowdown"]
    if max(idle, slow) < 1.05:  # within 5 % of the worker ratio
        return f"nothing measurable ({out['speedup']:.2f}x of {hi / lo:.0f}x)"
    if idle >= slow:
        return (f"idle workers: {out['utilization'][str(hi)]:.0%} busy on {hi} "
                f"(the batch's tail; its longest run allows {out['tail_bound']:.2f}x at best)")
    used = out["cores_used"][str(lo)]
    if used > 1.2 * lo:  # the fewer workers already kept more cores busy than their number
        return (f"tasks {slow:.2f}x slower side by side: {lo} worker(s) already kept "
                f"{used:.1f} cores busy (threads beside the Python one: GL rasterizer, image "
                f"writer), so a second worker takes what the first was using")
    got = out["cores_used"][str(hi)]
    if got < 0.8 * hi * out["utilization"][str(hi)]:  # busy tasks, yet cores left unused by us
        return (f"tasks {slow:.2f}x slower side by side: the {hi} workers got {got:.2f} cores "
                f"while busy, the rest went to other load (load average "
                f"{out['load_before'][0]:.1f} before, {out['load_after'][0]:.1f} after)")
    return (f"tasks {slow:.2f}x slower side by side with {got:.2f} cores in use: a shared "
            f"bottleneck (memory bandwidth, the shared L3 cache, or virtual cores that share "
            f"a host core)")


def _overhead(client, n: int, roundtrips: int) -> dict:
    client.gather(client.map(_noop, range(50), pure=False))  # warm the path
    t0 = time.perf_counter()
    client.gather(client.map(_noop, range(n), pure=False))
    many = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for i in range(roundtrips):
        client.submit(_noop, i, pure=False).result()
    one = (time.perf_counter() - t0) / roundtrips
    return {"noop_tasks": n, "noop_ms_per_task": many * 1e3, "roundtrip_ms": one * 1e3}


def report(r: dict) -> str:
    """The measurements as a few lines."""
    ws = sorted(r["batch_s"], key=int)
    frames = ("no frames" if r.get("formats") in ("none", "") else
              f"{r['render_chunks']} render chunks per run")
    lines = [f"farm: {r.get('profile', '')}{r['runs']}-run batch ({r['stages']} stages: "
             f"population {r['population']} x {r['generations']} generations, {frames}; "
             f"{r['ok_runs']} runs ok) on a LocalCluster, {r['cpu_count']} CPUs, "
             + (f"{r['threads_per_worker']} model/GL thread(s) per worker"
                if r.get("threads_per_worker") else "each worker its share of the cores"),
             f"  best of {r['repeat']}:" if r["repeat"] > 1 else "  one round:",
             f"  {'workers':>8s}{'batch':>10s}{'start-up':>10s}{'task time':>11s}"
             f"{'busy':>7s}{'cores':>7s}"]
    for w in ws:
        lines.append(f"  {w:>8s}{r['batch_s'][w]:9.2f}s{r['startup_s'][w]:9.2f}s"
                     f"{r['work_s'][w]:10.2f}s{r['utilization'][w]:6.0%}"
                     f"{r['cores_used'][w]:7.2f}   ("
                     + ", ".join(f"{k} {v:.1f}s" for k, v in r["stage_s"][w].items()) + ")")
    why = "" if r["task_slowdown"] is None else (
        f"; each task ran {r['task_slowdown']:.2f}x slower side by side, which allows "
        f"{r['speedup_bound']:.2f}x at best")
    lines += [f"  speed-up {ws[0]} -> {ws[-1]} workers: {r['speedup']:.2f}x (goal >= 1.7x){why}",
              f"  limited by {r['limit']}",
              f"  same results: summaries {'yes' if r['identical'] else 'NO'}, USD bytes "
              f"{'yes' if r['usd_identical'] else 'NO'} ({r['usd_files']} files)",
              f"  scheduling overhead: {r['noop_ms_per_task']:.2f} ms/task ({r['noop_tasks']} "
              f"no-op tasks at once), {r['roundtrip_ms']:.2f} ms round trip (one at a time)",
              f"  load average (1/5/15 min): before {r['load_before']}, after {r['load_after']}"]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m runner_usd.bench.farm",
                                description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=8, help="runs in the batch (default 8)")
    p.add_argument("--population", type=int, default=64, help="per run (default 64)")
    p.add_argument("--generations", type=int, default=10, help="per run (default 10)")
    p.add_argument("--stages", choices=("batch", "selftest"), default="batch",
                   help="the real batch stages (default) or the farm's light stand-ins")
    p.add_argument("--repeat", type=int, default=1,
                   help="interleaved rounds, best time of each (default 1; more on a busy "
                        "machine)")
    p.add_argument("--profile", choices=("both", "render", "evolution"), default="both",
                   help="render-heavy (--population/--generations, frames rendered), "
                        "evolution-heavy (128 x 30 unless --quick, no frames) or both")
    p.add_argument("--threads", type=int, default=1, metavar="N",
                   help="model and GL threads per worker (default 1: the workers' own "
                        "speed-up; 0: each worker its share of the cores, as runner-usd batch)")
    p.add_argument("--quick", action="store_true", help="2 runs of 16 x 3 (32 x 6 evolving)")
    p.add_argument("--json", action="store_true", help="print the measurements as JSON")
    args = p.parse_args(argv)
    if args.quick:
        args.runs, args.population, args.generations = 2, 16, 3
    evo = (32, 6) if args.quick else (128, 30)
    if args.threads < 0:
        raise ParameterError("--threads", args.threads, "0 or a whole number >= 1")
    threads = args.threads or None
    out = {}
    if args.profile in ("both", "render"):
        out["render"] = run(args.runs, args.population, args.generations, stages=args.stages,
                            repeat=args.repeat, threads=threads)
        out["render"]["profile"] = "render-heavy "
    if args.profile in ("both", "evolution"):
        out["evolution"] = run(args.runs, *evo, stages=args.stages, repeat=args.repeat,
                               formats="none", threads=threads)
        out["evolution"]["profile"] = "evolution-heavy "
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print("\n".join(report(r) for r in out.values()))
        if len(out) == 2:
            print(f"  speed-up, evolution-heavy / render-heavy: "
                  f"{out['evolution']['speedup']:.2f}x / {out['render']['speedup']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
