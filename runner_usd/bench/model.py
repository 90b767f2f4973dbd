"""Benchmark of the batched model: gene-cycles per second at batch sizes 1, 256 and 4096.

The full model (two legs + balance, one steady gait cycle, h = 1/240 s) for a population near
the default runner; one-at-a-time means the same genes simulated in a loop of batches of one.
"""

from __future__ import annotations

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


def run(sizes=(1, 256, 4096), single_reps: int = 32, h: float = 1 / 240) -> dict:
    X = population(max(sizes))
    out = {"h": h, "rows": []}
    simulate(X[:2], h=h)  # warm-up: first-call costs are not the model's
    t = time.perf_counter()
    for i in range(single_reps):
        simulate(X[i], h=h)
    single_rate = single_reps / (time.perf_counter() - t)
    out["one_at_a_time_rate"] = single_rate
    for n in sizes:
        tracemalloc.start()
        t = time.perf_counter()
        sim = simulate(X[:n], h=h)
        dt = time.perf_counter() - t
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out["rows"].append({"batch": n, "seconds": dt, "gene_cycles_per_s": n / dt,
                            "ratio_vs_one_at_a_time": n / dt / single_rate,
                            "peak_mib": peak / 2**20, "feasible": int(sim.feasible.sum())})
    return out


def report(res: dict) -> str:
    lines = [f"model benchmark (two legs + balance, one steady cycle, h = {res['h']:.5f} s)",
             f"  one at a time: {res['one_at_a_time_rate']:.1f} gene-cycles/s",
             "  batch   seconds   gene-cycles/s   x one-at-a-time   peak MiB   feasible"]
    for r in res["rows"]:
        lines.append(f"  {r['batch']:>5} {r['seconds']:>9.3f} {r['gene_cycles_per_s']:>15.1f} "
                     f"{r['ratio_vs_one_at_a_time']:>17.1f} {r['peak_mib']:>10.1f} "
                     f"{r['feasible']:>10}")
    return "\n".join(lines)


def main(argv=None) -> int:
    print(report(run()))
    return 0
