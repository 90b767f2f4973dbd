"""Benchmark of the batched model: gene-cycles per second at batch sizes 1, 256 and 4096.

The full model (two legs + balance, one steady gait cycle, h = 1/240 s) for a population near
the default runner; one-at-a-time means the same genes simulated in a loop of batches of one,
through the same code. Two calls are timed: ``simulate`` (everything a clip and the review
read: the time-grid series too) and ``evaluate``, the genetic algorithm's call (simulate and
score, with only what the scores read kept). Every timing is the best of ``repeats`` runs
(the first run of a large batch also pays for the operating system's first touch of its
memory; it is reported too).
Peak memory is measured in one more run of each size, under tracemalloc, which is not timed
because tracing slows every allocation. The machine may be shared: CPU seconds of this
process are reported beside wall-clock seconds, and the ratio is given for both.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from .. import genes as G
from .. import variant
from ..errors import InputError
from ..files import plain
from ..fitness import evaluate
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
    X = population(max(max(sizes), single_reps))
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
    out["evaluate"] = []
    for n in sizes:
        runs = [_seconds(lambda n=n: evaluate(X[:n], h=h)) for _ in range(repeats)]
        dt = min(r[0] for r in runs)
        out["evaluate"].append({"batch": n, "seconds": dt, "gene_cycles_per_s": n / dt})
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
    if res.get("evaluate"):
        lines.append("  evaluate (the genetic algorithm's call: simulate and score): "
                     + ", ".join(f"batch {r['batch']} {r['gene_cycles_per_s']:.0f} gene-cycles/s"
                                 for r in res["evaluate"]))
    lines.append(f"  load average (1 min): {res['load_average_before']:.2f} before, "
                 f"{res['load_average_after']:.2f} after (timings are wall clock)")
    return "\n".join(lines)


# One checkout's simulate and evaluate at one batch, timed in a fresh process; the genes are
# those of :func:`population`, written out so that any checkout's own code runs them.
_CHILD = """
import contextlib, importlib, json, pathlib, sys, time
sys.path.insert(0, sys.argv[1])
import numpy as np
from runner_usd import genes as G
from runner_usd.fitness import evaluate
from runner_usd.model import simulate
n, reps, want = int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
# the model asked for, where the commit has a choice (runner_usd.variant, or model.variant
# before it moved); a commit without one runs the paper's
root = pathlib.Path(sys.argv[1]).resolve()
for name in ("runner_usd.variant", "runner_usd.model.variant"):
    try:
        variant = importlib.import_module(name)
    except ImportError:
        variant = None
    # an editable install of this checkout can answer for a module the commit lacks
    if variant is not None and pathlib.Path(variant.__file__).resolve().is_relative_to(root):
        break
    variant = None
ran = "paper" if variant is None else want
ctx = contextlib.nullcontext() if variant is None else variant.using(want)
ctx.__enter__()
rng = np.random.default_rng(0)
X = np.repeat(G.default_gene()[None], n, 0)
X[:, G.INDEX["stiffness"]] *= 1 + 0.05 * rng.standard_normal(n)
X[:, G.INDEX["landing_angle"]] *= 1 + 0.02 * rng.standard_normal(n)
simulate(X[:2]), evaluate(X[:2])
def rate(fn):
    best = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        fn(X)
        best = min(best, time.perf_counter() - t)
    return n / best
print(json.dumps({"simulate": rate(simulate), "evaluate": rate(evaluate), "model": ran}))
"""


def against(commit: str, batch: int = 4096, rounds: int = 3) -> dict:
    """This checkout's model and ``commit``'s side by side, at one batch size.

    ``commit`` is checked out into a temporary git worktree; each round runs its ``bench
    model`` and ours in fresh processes one after the other (interleaved, best of ``rounds``;
    in each process the better of two runs), so both see the same machine. Needs this package
    to be a git checkout.

    Both run the model that runs here (:func:`runner_usd.variant.current`), on its own default
    gene; a commit from before the models had names runs the paper's, and ``models`` says
    which each side ran.

    Returns
    -------
    dict
        ``commit``, ``batch``, ``ours`` and ``theirs`` (gene-cycles/s of ``simulate``),
        ``ratio``, ``models``; ``evaluate``: the same for the genetic algorithm's call.
    """
    here = Path(__file__).resolve().parents[2]
    if not (here / ".git").exists():
        raise InputError(f"{here}: not a git checkout; --against needs the repository")
    best = {"ours": 0.0, "theirs": 0.0}
    best_eval = {"ours": 0.0, "theirs": 0.0}
    models = {}
    with tempfile.TemporaryDirectory(prefix="runner-usd-baseline-") as tmp:
        wt = Path(tmp) / "baseline"
        r = subprocess.run(["git", "-C", str(here), "worktree", "add", "--detach", str(wt),
                            commit], capture_output=True, text=True)
        if r.returncode:
            raise InputError(f"git worktree add {commit}: {r.stderr.strip().splitlines()[-1]}")
        try:
            for _ in range(rounds):
                for who, path in (("theirs", wt), ("ours", here)):
                    # best of 2 in each process: the first run of a big batch also pays
                    # for the first touch of its memory, which is the OS's, not the model's
                    out = subprocess.run([sys.executable, "-c", _CHILD, str(path), str(batch),
                                          "2", variant.current()], capture_output=True,
                                         text=True, cwd=path)
                    if out.returncode:
                        raise InputError(f"bench model at {path}: "
                                         f"{out.stderr.strip().splitlines()[-1]}")
                    row = json.loads(out.stdout.strip().splitlines()[-1])
                    best[who] = max(best[who], row["simulate"])
                    best_eval[who] = max(best_eval[who], row["evaluate"])
                    models[who] = row["model"]
        finally:
            subprocess.run(["git", "-C", str(here), "worktree", "remove", "--force", str(wt)],
                           capture_output=True)
    return {"commit": commit, "batch": batch, **best, "ratio": best["ours"] / best["theirs"],
            "models": models,
            "evaluate": {**best_eval, "ratio": best_eval["ours"] / best_eval["theirs"]}}


def roofline(batch: int = 4096, rate: float | None = None) -> dict:
    """A memory-bound ceiling for this machine, measured rather than assumed.

    A gene-cycle's result is its Simulation arrays (grid and node arrays: leg and arm angles,
    the trunk, the CM, the phase-node accelerations); writing and reading them once at the
    machine's copy bandwidth (numpy, measured here on 256 MiB) bounds the rate from above:
    ``gene_cycles_per_s`` = bandwidth / (2 × bytes per gene). Against a measured ``rate``,
    ``effective_passes`` says how many such passes the model makes in effect (its distance
    from that ceiling: the room a fused or compiled kernel has).
    """
    X = population(batch)
    sim = simulate(X)
    nbytes = sum(a.nbytes for a in (sim.angles, sim.Z, sim.X, sim.cm, sim.target, sim.grid_t,
                                    sim.node_acc, sim.node_dt, sim.node_vacc, sim.node_knees,
                                    sim.node_fold))
    per_gene = nbytes / batch
    a = np.ones(2**25)  # 256 MiB
    b = np.empty_like(a)
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t)
    bandwidth = 2 * a.nbytes / best  # bytes read + written per second
    ceiling = bandwidth / (2 * per_gene)
    return {"bytes_per_gene": per_gene, "bandwidth_gb_s": bandwidth / 1e9,
            "gene_cycles_per_s": ceiling,
            "effective_passes": None if not rate else ceiling / rate}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="runner-usd bench model", description=__doc__.splitlines()[0],
                                epilog="example: runner-usd bench model --quick")
    p.add_argument("--sizes", default="1,256,4096", help="batch sizes (default 1,256,4096)")
    p.add_argument("--repeats", type=int, default=2, help="best of N runs (default 2)")
    p.add_argument("--quick", action="store_true", help="a minute's check: batches 1 and 256")
    p.add_argument("--json", action="store_true", help="print the measurements as JSON")
    p.add_argument("--against", metavar="COMMIT", default=None,
                   help="also run COMMIT's model side by side at batch 4096 (a git worktree), "
                        "e.g. 3fbbdca")
    p.add_argument("--roofline", action="store_true",
                   help="also estimate the memory-bound ceiling on this machine")
    a = p.parse_args(argv)
    try:
        sizes = tuple(int(v) for v in ("1,256" if a.quick else a.sizes).split(","))
    except ValueError:
        p.error(f"--sizes {a.sizes!r}: comma-separated integers, e.g. 1,256,4096")
    if min(sizes) < 1 or a.repeats < 1:
        p.error("--sizes and --repeats must be >= 1")
    r = run(sizes, single_reps=8 if a.quick else 32, repeats=1 if a.quick else a.repeats)
    r["model"] = variant.current()
    if a.against:
        r["against"] = against(a.against, rounds=1 if a.quick else 3)
    if a.roofline:
        rate = r["against"]["ours"] if "against" in r else r["rows"][-1]["gene_cycles_per_s"]
        r["roofline"] = roofline(rate=rate)
    text = report(r) + f"\n  model: {r['model']}"
    if "against" in r:
        c = r["against"]
        e = c["evaluate"]
        text += (f"\n  against {c['commit']} at batch {c['batch']} (side by side, fresh "
                 f"processes, best of rounds): simulate: ours {c['ours']:.0f} gene-cycles/s, "
                 f"theirs {c['theirs']:.0f}: {c['ratio']:.2f}x; evaluate: ours "
                 f"{e['ours']:.0f}, theirs {e['theirs']:.0f}: {e['ratio']:.2f}x; models: ours "
                 f"{c['models']['ours']}, theirs {c['models']['theirs']}")
        if c["models"]["ours"] != c["models"]["theirs"]:
            text += " (not the same model: --model paper compares like with like)"
    if "roofline" in r:
        f = r["roofline"]
        text += (f"\n  memory-bound ceiling: {f['bandwidth_gb_s']:.1f} GB/s copy bandwidth / "
                 f"(read + write {f['bytes_per_gene'] / 1024:.0f} KiB per gene once) = "
                 f"{f['gene_cycles_per_s']:.0f} gene-cycles/s; the model makes "
                 f"{f['effective_passes']:.0f} such passes in effect")
    print(json.dumps(r, indent=2, default=plain) if a.json else text)
    return 0
