"""runner-usd bench realism: evolved β = 0 runs against published human running data.

For each speed of :data:`runner_usd.realism.RANGES` (or any speed in 2–10 m/s, against the
bands interpolated between the published ones, :func:`runner_usd.realism.human_range_at`:
speeds the objective was not fitted at), evolves the default adult at β = 0 for a few seeds and
prints each metric: the human range and its source, ours (median and spread over the seeds),
and whether the median is inside. Also how far each run's cadence is from the safety
net of :data:`runner_usd.model.MIN_CYCLE_PERIOD` / ``MAX_CYCLE_PERIOD``, and over which speeds
around the asked one each run's gene still has a steady cycle (:func:`steady_speeds`: a run
whose cycle vanishes a step faster or slower sits on the edge of its own existence).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from .. import genes as gt
from .. import variant
from ..evolve import EvolveSpec, evolve
from ..fitness import eval_eq15, evaluate
from ..model import DEFAULT_H, MAX_CYCLE_PERIOD, MIN_CYCLE_PERIOD, foot, hopper, simulate
from ..realism import METRICS, RANGES, SPEEDS, gait_summary, human_range_at

__all__ = ["run", "report", "main", "steady_speeds", "SPEED_SPAN", "SPEED_STEP"]

SPEED_SPAN = 0.3  # m/s, how far around the asked speed steady_speeds looks
SPEED_STEP = 0.05  # m/s, its step


def run(speeds=None, seeds=(0, 1, 2), population: int = 128, generations: int = 40) -> dict:
    speeds = SPEEDS if speeds is None else tuple(float(s) for s in speeds)
    out = {"population": population, "generations": generations, "seeds": list(seeds),
           "model": variant.current(), "load_average_before": os.getloadavg()[0], "speeds": []}
    lo_cad, hi_cad = 120.0 / MAX_CYCLE_PERIOD, 120.0 / MIN_CYCLE_PERIOD  # steps/min
    for v in speeds:
        t = time.perf_counter()
        per_seed = []
        seen = []  # (γ, E_r) of every feasible gene the evolutions scored
        at_bound: dict[str, int] = {}  # free gene -> runs whose best sits within 1 % of a bound
        windows = []  # per run, the speeds (lo, hi) over which its gene has a steady cycle
        for s in seeds:
            r = evolve(EvolveSpec(speed=v, beta=0.0, population=population,
                                  generations=generations), seed=s, progress=False,
                       evaluate=_recording(seen))
            if r.gene is None:
                continue
            per_seed.append(gait_summary(simulate(r.gene)))
            windows.append(steady_speeds(r.gene))
            for name in near_bounds(r.gene, r.spec):
                at_bound[name] = at_bound.get(name, 0) + 1
        rows = []
        for k, (label, unit, src) in METRICS.items():
            vals = np.array([p[k] for p in per_seed]) if per_seed else np.array([np.nan])
            lo, hi = human_range_at(v, k) or (np.nan, np.nan)
            med = float(np.median(vals))
            rows.append({"metric": k, "label": label, "unit": unit, "source": src,
                         "human": [lo, hi], "ours": med, "min": float(vals.min()),
                         "max": float(vals.max()), "inside": bool(lo <= med <= hi)})
        cad = [p["step_frequency"] for p in per_seed]
        margin = min((min(c / lo_cad - 1, 1 - c / hi_cad) for c in cad), default=np.nan)
        out["speeds"].append({"speed": v, "runs": len(per_seed), "rows": rows,
                              "interpolated": v not in RANGES,
                              "cadence_bound_margin": float(margin),
                              "genes_at_a_bound": at_bound,
                              "steady_speeds": [list(w) for w in windows],
                              "horizontal_impulse": [p["horizontal_impulse"] for p in per_seed],
                              "gamma": gamma_ranking(np.concatenate(seen) if seen else
                                                     np.empty((0, 2))),
                              "seconds": time.perf_counter() - t})
    out["load_average_after"] = os.getloadavg()[0]
    return out


def near_bounds(gene, spec, within: float = 0.01) -> list[str]:
    """Free genes of ``spec`` whose value lies within ``within`` of its range from a bound."""
    fixed = spec.fixed_values()
    u = (np.asarray(gene) - gt.LOW) / (gt.HIGH - gt.LOW)
    return [n for i, n in enumerate(gt.NAMES)
            if n not in fixed and (u[i] < within or u[i] > 1 - within)]


def steady_speeds(gene, span: float = SPEED_SPAN, step: float = SPEED_STEP) -> tuple:
    """The speeds around a gene's own at which its hopper still has a steady cycle.

    The gene's stance and flight (eq 2–4, on the model's foot: :mod:`runner_usd.model.foot`)
    are searched for a steady touchdown velocity at ẋ + k·step for |k·step| ≤ span, all at
    once (:func:`runner_usd.model.hopper.steady_touchdown_velocity`); the other genes stay.

    Returns
    -------
    (lo, hi) : floats, m/s
        The contiguous run of speeds around the gene's own that have a steady cycle, at most
        ẋ ± span; (nan, nan) if its own speed has none.
    """
    k = int(round(span / step))
    dv = np.arange(-k, k + 1) * step
    g = np.repeat(np.asarray(gene, dtype=np.float64)[None], len(dv), 0)
    g[:, gt.INDEX["speed"]] += dv
    l, xdot, kappa, m, theta0 = (g[:, gt.INDEX[n]] for n in
                                 ("leg_length", "speed", "stiffness", "mass", "landing_angle"))
    _, reason = hopper.steady_touchdown_velocity(l, xdot, kappa, m, theta0, DEFAULT_H,
                                                 **foot.stance_foot(l))
    ok = reason == hopper.REASON_OK
    if not ok[k]:
        return (float("nan"), float("nan"))
    lo = hi = k
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < len(dv) - 1 and ok[hi + 1]:
        hi += 1
    return (round(float(xdot[lo]), 9), round(float(xdot[hi]), 9))


def _recording(seen: list):
    def scored(genes, beta=0.0, reference=None):
        sc = evaluate(genes, beta, reference=reference)
        f = sc.feasible
        seen.append(np.stack([sc.gamma[f], sc.effort[f]], axis=1))
        return sc

    return scored


def gamma_ranking(ge: np.ndarray) -> dict:
    """What γ does to eq 15 over a set of feasible genes' (γ, E_r), (K, 2).

    Returns γ's 5/50/95 percentiles, its median share of eval (the γ term 1/2 − 1/(2(1+γ)) over
    eval), and among pairs of genes whose E_r differ by under 1 %, the share that eval orders
    differently from E_r alone (γ breaking near-ties).
    """
    if len(ge) < 2:
        return {"genes": int(len(ge))}
    g, e = ge[:, 0], ge[:, 1]
    ev = eval_eq15(g, e)
    share = (0.5 - 0.5 / (1 + g)) / ev
    rng = np.random.default_rng(0)  # a fixed sample of pairs
    i, j = rng.integers(0, len(ge), (2, 200_000))
    near = (i != j) & (np.abs(e[i] - e[j]) < 0.01 * np.minimum(e[i], e[j]))
    flips = np.sign(e[i] - e[j]) != np.sign(ev[i] - ev[j])
    return {"genes": int(len(ge)), "p5": float(np.percentile(g, 5)),
            "p50": float(np.median(g)), "p95": float(np.percentile(g, 95)),
            "share_of_eval": float(np.median(share)),
            "near_tie_pairs": int(near.sum()),
            "reordered": float(flips[near].mean()) if near.any() else 0.0}


def _fmt(x, unit):
    if not np.isfinite(x):
        return "-"
    if unit == "m":
        return f"{100 * x:.1f} cm"
    if unit in ("s", "1"):
        return f"{x:.3f}"
    return f"{x:.1f}" if abs(x) < 100 else f"{x:.0f}"


def report(res: dict) -> str:
    lines = [f"realism benchmark: beta = 0, default adult, {res['model']} model, "
             f"{res['population']} x {res['generations']} per run, seeds {res['seeds']} "
             "(ours: median [min..max])"]
    for sp in res["speeds"]:
        inside = sum(r["inside"] for r in sp["rows"])
        bands = ", bands interpolated" if sp.get("interpolated") else ""
        lines.append(f"  {sp['speed']:g} m/s ({sp['runs']} runs, {sp['seconds']:.0f} s{bands}): "
                     f"{inside}/{len(sp['rows'])} inside; nearest cadence bound "
                     f"{100 * sp['cadence_bound_margin']:.0f} % away; genes within 1 % of a "
                     "bound: " + (", ".join(f"{k} ({v} runs)" for k, v in
                                            sorted(sp["genes_at_a_bound"].items())) or "none"))
        if sp.get("steady_speeds"):
            v, step = sp["speed"], SPEED_STEP
            edge = sum(min(v - lo, hi - v) < step / 2 for lo, hi in sp["steady_speeds"])
            lines.append(f"    steady cycle of each run's gene within +-{SPEED_SPAN:g} m/s: "
                         + ", ".join(f"{lo:.2f}-{hi:.2f}" for lo, hi in sp["steady_speeds"])
                         + f" m/s; {edge} of {len(sp['steady_speeds'])} runs lose it "
                         f"{step:g} m/s away")
        if sp.get("horizontal_impulse"):
            lines.append("    net horizontal impulse of each run's stance, share of the vertical "
                         "(a steady run has none; Steps.horizontal_impulse): "
                         + ", ".join(f"{x:+.3f}" for x in sp["horizontal_impulse"]))
        gm = sp.get("gamma", {})
        if "p50" in gm:
            lines.append(f"    gamma over {gm['genes']} feasible genes scored: {gm['p5']:.3f} / "
                         f"{gm['p50']:.3f} / {gm['p95']:.3f} (5/50/95 %), median share of eval "
                         f"{100 * gm['share_of_eval']:.0f} %; eval reorders "
                         f"{100 * gm['reordered']:.0f} % of {gm['near_tie_pairs']} pairs whose "
                         "E_r differ by < 1 %")
        for r in sp["rows"]:
            u = r["unit"]
            hum = f"{_fmt(r['human'][0], u)} - {_fmt(r['human'][1], u)}"
            ours = f"{_fmt(r['ours'], u)} [{_fmt(r['min'], u)}..{_fmt(r['max'], u)}]"
            unit = "" if u in ("m", "1") else f" {u}"
            lines.append(f"    {r['label'] + unit:<34} {hum:<18} {ours:<24} "
                         f"{'in ' if r['inside'] else 'OUT'}  ({r['source']})")
    lines.append(f"  load average (1 min): {res['load_average_before']:.2f} before, "
                 f"{res['load_average_after']:.2f} after")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="runner-usd bench realism", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="examples: runner-usd bench realism --speeds 3,5 --seeds 2\n"
                                       "          runner-usd bench realism --model paper "
                                       "--speeds 4,6,8  # held-out speeds")
    p.add_argument("--speeds", default=None,
                   help="comma-separated m/s (default: 2,3,5,7,10, the published ones; others "
                        "in 2-10 against bands interpolated between them)")
    p.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 per speed (default 3)")
    p.add_argument("--population", type=int, default=128)
    p.add_argument("--generations", type=int, default=40)
    p.add_argument("--quick", action="store_true", help="5 m/s, one seed, 32 x 8")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    if a.quick:
        a.speeds, a.seeds, a.population, a.generations = "5", 1, 32, 8

    speeds = None
    if a.speeds:
        try:
            speeds = [float(s) for s in a.speeds.split(",")]
        except ValueError:
            p.error(f"--speeds {a.speeds!r}: comma-separated numbers, e.g. 3,5")
        bad = [s for s in speeds if human_range_at(s, "contact_time") is None]
        if bad:
            p.error(f"--speeds {bad[0]:g}: speeds within the published data, "
                    f"{min(RANGES):g}-{max(RANGES):g} m/s")
    if a.seeds < 1 or a.population < 4 or a.generations < 1:
        p.error("--seeds >= 1, --population >= 4, --generations >= 1")
    res = run(speeds, tuple(range(a.seeds)), a.population, a.generations)
    print(json.dumps(res, indent=2) if a.json else report(res))
    return 0
