"""Measure, or refit, the natural model's objective against the published human ranges.

The fit that :data:`runner_usd.fitness.NATURAL_WEIGHTS` documents, as a script: fresh β = 0
evolutions (128 × 40, the default adult) at each speed and seed, each run's gait metrics
(:func:`runner_usd.realism.gait_summary`) against the human ranges interpolated to its speed
(:func:`runner_usd.realism.human_range_at`). A run's loss is the sum over the metrics of the
distance outside the range in units of the range's width, plus 0.3 for each metric outside;
the loss of a setting is the sum over its runs.

The parameters are the six metabolic weights (searched as logarithms), eq 9's lead
(:data:`runner_usd.model.steps.TARGET_LEAD`) and the push-off's gain and ramp
(:data:`runner_usd.model.foot.PUSH_GAIN`, :data:`runner_usd.model.foot.PUSH_RAMP`). Each
worker process sets them on those module constants before it evolves; nothing is written.

Examples::

    # the model as it is, over every half m/s from 2 to 10 (51 evolutions, about 2 minutes
    # on 2 cores): each run's metrics and, per speed, the medians outside their ranges
    python tests/benchmarks/refit_weights.py --speeds 2:10:0.5 --seeds 0,1,2

    # CMA-ES from the model's own setting (popsize 8), 10 iterations at five speeds
    python tests/benchmarks/refit_weights.py --fit --speeds 2,3,5,7,10 --seeds 0,1 \\
        --iterations 10 --sigma 0.2
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from multiprocessing import Pool

import numpy as np

# The names of the fitted parameters, in the order of a parameter vector.
PARAMS = ("log_swing", "log_force", "log_knee", "log_support", "log_bounce", "log_fold",
          "target_lead", "push_gain", "push_ramp")
MISS_PENALTY = 0.3  # added to a run's loss for each metric outside its range


def current() -> list[float]:
    """The model's own parameter vector (:data:`PARAMS` order)."""
    from runner_usd import fitness
    from runner_usd.model import foot, steps

    return ([float(np.log(w)) for w in fitness.NATURAL_WEIGHTS]
            + [steps.TARGET_LEAD, foot.PUSH_GAIN, foot.PUSH_RAMP])


def _apply(x) -> None:
    from runner_usd import fitness
    from runner_usd.model import foot, steps

    fitness.NATURAL_WEIGHTS = tuple(float(np.exp(v)) for v in x[:6])
    steps.TARGET_LEAD = float(x[6])
    foot.PUSH_GAIN, foot.PUSH_RAMP = float(x[7]), float(x[8])


def run_one(job) -> dict:
    """One evolution's metrics and loss: ``job`` = (parameters, speed, seed); parameters None
    run the model's own constants as they are."""
    x, speed, seed = job
    if x is not None:
        _apply(x)
    from runner_usd.evolve import EvolveSpec, evolve
    from runner_usd.model import simulate
    from runner_usd.realism import METRICS, gait_summary, human_range_at

    r = evolve(EvolveSpec(speed=speed, beta=0.0, population=128, generations=40), seed=seed,
               progress=False)
    if r.gene is None:  # no feasible run: as bad as every metric far outside
        return {"speed": speed, "seed": seed, "metrics": None, "outside": list(METRICS),
                "loss": len(METRICS) * (2 + MISS_PENALTY)}
    summary = gait_summary(simulate(r.gene))
    g = {k: summary[k] for k in METRICS}
    loss, outside = 0.0, []
    for k in METRICS:
        lo, hi = human_range_at(speed, k)
        d = max(lo - g[k], 0.0, g[k] - hi) / (hi - lo)
        loss += d + MISS_PENALTY * (d > 0)
        if d > 0:
            outside.append(k)
    return {"speed": speed, "seed": seed, "metrics": g, "outside": outside, "loss": loss,
            "horizontal_impulse": summary["horizontal_impulse"]}


def measure(pool, x, speeds, seeds) -> dict:
    """Every run of ``x`` (None: the model's own) at ``speeds`` × ``seeds``; the medians outside
    per speed."""
    from runner_usd.realism import METRICS, human_range_at

    runs = pool.map(run_one, [(None if x is None else list(x), v, s) for v in speeds
                              for s in seeds], chunksize=1)
    medians_outside = []
    for v in speeds:
        ok = [r["metrics"] for r in runs if r["speed"] == v and r["metrics"] is not None]
        for k in METRICS:
            lo, hi = human_range_at(v, k)
            med = float(np.median([m[k] for m in ok])) if ok else float("nan")
            if not lo <= med <= hi:
                medians_outside.append({"speed": v, "metric": k, "median": med,
                                        "human": [lo, hi]})
    return {"loss": float(sum(r["loss"] for r in runs)), "runs": runs,
            "runs_outside": int(sum(len(r["outside"]) for r in runs)),
            "medians_outside": medians_outside, "medians": len(speeds) * len(METRICS)}


def _speeds(text: str) -> list[float]:
    if ":" in text:
        a, b, step = (float(t) for t in text.split(":"))
        return [round(v, 6) for v in np.arange(a, b + step / 2, step)]
    return [float(t) for t in text.split(",")]


def _report(res) -> str:
    lines = []
    for r in res["runs"]:
        if r["metrics"] is None:
            lines.append(f"{r['speed']:5g} m/s seed {r['seed']}: no feasible run")
            continue
        m = r["metrics"]
        lines.append(f"{r['speed']:5g} m/s seed {r['seed']}: contact {m['contact_time']:.3f} s, "
                     f"{m['step_frequency']:.0f} steps/min, {m['peak_vertical_force']:.2f} BW, "
                     f"{m['leg_stiffness']:.1f} kN/m, lean {m['trunk_lean']:.1f} deg; outside: "
                     + (", ".join(r["outside"]) or "none"))
    lines.append(f"loss {res['loss']:.3f}; {res['runs_outside']} run metrics outside; "
                 f"{len(res['medians_outside'])} medians of {res['medians']} outside"
                 + "".join(f"\n  {o['speed']:g} m/s {o['metric']}: {o['median']:.3g} "
                           f"(human {o['human'][0]:g}-{o['human'][1]:g})"
                           for o in res["medians_outside"]))
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog="example: python tests/benchmarks/refit_weights.py "
                                       "--speeds 2:10:0.5 --seeds 0,1,2")
    p.add_argument("--speeds", default="2,3,5,7,10",
                   help="m/s, a list (2,3,5) or a range (2:10:0.5); default 2,3,5,7,10")
    p.add_argument("--seeds", default="0,1,2", help="evolution seeds (default 0,1,2)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="processes (default: one per core)")
    p.add_argument("--fit", action="store_true", help="refit by CMA-ES instead of measuring")
    p.add_argument("--iterations", type=int, default=10, help="CMA-ES iterations (default 10)")
    p.add_argument("--sigma", type=float, default=0.2, help="CMA-ES step size (default 0.2)")
    p.add_argument("--start", help="a parameter vector as JSON (default: the model's own)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    a = p.parse_args(argv)
    os.environ["RUNNER_USD_THREADS"] = "1"  # one thread per process: the processes are the pool
    try:
        speeds, seeds = _speeds(a.speeds), [int(s) for s in a.seeds.split(",")]
    except ValueError:
        print(f"refit_weights: --speeds {a.speeds} --seeds {a.seeds}; allowed: speeds in m/s "
              "as 2,3,5 or 2:10:0.5, seeds as 0,1,2", file=sys.stderr)
        return 2
    try:
        x0 = json.loads(a.start) if a.start else current()
    except json.JSONDecodeError as e:
        print(f"refit_weights: --start is not JSON ({e.msg}); allowed: a list of "
              f"{len(PARAMS)} numbers ({', '.join(PARAMS)})", file=sys.stderr)
        return 2
    if not isinstance(x0, list) or len(x0) != len(PARAMS):
        print(f"refit_weights: --start is {a.start}; allowed: a list of {len(PARAMS)} numbers "
              f"({', '.join(PARAMS)})", file=sys.stderr)
        return 2
    with Pool(a.workers) as pool:
        if not a.fit:
            res = measure(pool, x0 if a.start else None, speeds, seeds)
            res["params"] = dict(zip(PARAMS, x0, strict=True))
            print(json.dumps(res, indent=1) if a.json else _report(res))
            return 0
        import cma

        # step sizes per parameter, in units of sigma: the lead is in seconds (about 5 ms)
        stds = [1.0] * 6 + [0.01, 1.0, 0.5]
        es = cma.CMAEvolutionStrategy(x0, a.sigma, {"popsize": 8, "seed": 1, "verbose": -9,
                                                    "maxiter": a.iterations, "CMA_stds": stds})
        best = (np.inf, x0)
        while not es.stop():
            X = [list(map(float, x)) for x in es.ask()]
            losses = [measure(pool, x, speeds, seeds)["loss"] for x in X]
            es.tell(X, losses)
            i = int(np.argmin(losses))
            if losses[i] < best[0]:
                best = (losses[i], X[i])
            print(f"iteration {es.countiter}: best loss {min(losses):.3f}, best so far "
                  f"{best[0]:.3f}", flush=True)
        out = {"loss": best[0], "params": dict(zip(PARAMS, best[1], strict=True)),
               "weights": [float(np.exp(v)) for v in best[1][:6]]}
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
