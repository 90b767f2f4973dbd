"""Benchmark of the batched model: gene-cycles per second at batch sizes 1, 256 and 4096.

The full model (two legs + balance, one steady gait cycle, h = 1/240 s) for a population near
the default runner; one-at-a-time means the same genes simulated in a loop of batches of one,
through the same code. Every timing is the best of ``repeats`` runs (the first run of a large
batch also pays for the operating system's first touch of its memory; it is reported too).
Peak memory is measured in one more run of each size, under tracemalloc, which is not timed
because tracing slows every allocation. The machine may be shared: CPU seconds of this
process are reported beside wall-clock seconds, and the ratio is given for both.
"""

from __future__ import annotations

import os
import time
import tracemalloc

import numpy as np

from .. import genes as G
from ..model import simulate


def population(n: int, seed: int = 0) -> np.ndarray:
    """(n, G) genes around the default runner (a few % spread in κ and θ₀)."""
    rng = np.random.default_rng(seed)
    X = np.repeat(G.default_gene()[None], n, 0)
    X[:, G.INDEX["stiffness"]] *= 1 + 0.05 * rng.standard_normal(n)
    X[:, G.INDEX["landing_angle"]] *= 1 + 0.02 * rng.standard_normal(n)
    return X


def _seconds(fn) -> tuple[float, float]:
    """Wall-clock and CPU seconds of one call of ``fn``."""
    t, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t, time.process_time() - c


def run(sizes=(1, 256, 4096), single_reps: int = 32, h: float = 1 / 240,
        repeats: int = 2) -> dict:
    """Measure; returns a dict (see :func:`report` for what is in it)."""
    X = population(max(sizes))
    out = {"h": h, "repeats": repeats, "single_reps": single_reps,
           "load_average_before": os.getloadavg()[0], "rows": []}
    simulate(X[:2], h=h)  # warm-up: first-call costs are not the model's

    def singles():
        for i in range(single_reps):
            simulate(X[i], h=h)

    runs = [_seconds(singles) for _ in range(repeats)]
    single, single_cpu = (min(r[k] for r in runs) / single_reps for k in (0, 1))
    out["one_at_a_time_ms"] = single * 1e3
    out["one_at_a_time_cpu_ms"] = single_cpu * 1e3
    out["one_at_a_time_rate"] = 1.0 / single
    for n in sizes:
        runs = [_seconds(lambda n=n: simulate(X[:n], h=h)) for _ in range(repeats)]
        tracemalloc.start()
        sim = simulate(X[:n], h=h)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        dt, cpu = min(r[0] for r in runs), min(r[1] for r in runs)
        out["rows"].append({"batch": n, "seconds": dt, "first_seconds": runs[0][0],
                            "cpu_seconds": cpu, "ms_per_gene": dt / n * 1e3,
                            "gene_cycles_per_s": n / dt,
                            "ratio_vs_one_at_a_time": single / (dt / n),
                            "cpu_ratio_vs_one_at_a_time": single_cpu / (cpu / n),
                            "peak_mib": peak / 2**20, "feasible": int(sim.feasible.sum())})
    out["load_average_after"] = os.getloadavg()[0]
    return out


def report(res: dict) -> str:
    lines = [f"model benchmark (two legs + balance, one steady cycle, h = {res['h']:.5f} s; "
             f"best of {res['repeats']} runs)",
             f"  one at a time: {res['one_at_a_time_ms']:.1f} ms per gene, "
             f"{res['one_at_a_time_cpu_ms']:.1f} ms CPU ({res['one_at_a_time_rate']:.1f} "
             f"gene-cycles/s, {res['single_reps']} genes)",
             "  batch   seconds  (first)   ms/gene   gene-cycles/s   x one-at-a-time"
             "   x (CPU time)   peak MiB   feasible"]
    for r in res["rows"]:
        lines.append(f"  {r['batch']:>5} {r['seconds']:>9.3f} {r['first_seconds']:>8.3f} "
                     f"{r['ms_per_gene']:>9.3f} {r['gene_cycles_per_s']:>15.1f} "
                     f"{r['ratio_vs_one_at_a_time']:>17.1f} "
                     f"{r['cpu_ratio_vs_one_at_a_time']:>14.1f} {r['peak_mib']:>10.1f} "
                     f"{r['feasible']:>10}")
    lines.append(f"  load average (1 min): {res['load_average_before']:.2f} before, "
                 f"{res['load_average_after']:.2f} after (timings are wall clock)")
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse
    import json

    p = argparse.ArgumentParser(prog="runner-usd bench model", description=__doc__.splitlines()[0],
                                epilog="example: runner-usd bench model --quick")
    p.add_argument("--sizes", default="1,256,4096", help="batch sizes (default 1,256,4096)")
    p.add_argument("--repeats", type=int, default=2, help="best of N runs (default 2)")
    p.add_argument("--quick", action="store_true", help="a minute's check: batches 1 and 256")
    p.add_argument("--json", action="store_true", help="print the measurements as JSON")
    a = p.parse_args(argv)
    try:
        sizes = tuple(int(v) for v in ("1,256" if a.quick else a.sizes).split(","))
    except ValueError:
        p.error(f"--sizes {a.sizes!r}: comma-separated integers, e.g. 1,256,4096")
    if min(sizes) < 1 or a.repeats < 1:
        p.error("--sizes and --repeats must be >= 1")
    r = run(sizes, single_reps=8 if a.quick else 32, repeats=1 if a.quick else a.repeats)
    print(json.dumps(r, indent=2, default=float) if a.json else report(r))
    return 0
