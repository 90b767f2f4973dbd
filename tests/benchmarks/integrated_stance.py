"""The rolling foot's stance with the horizontal motion integrated: which steady cycles exist.

A probe for the model's known defect (runner_usd/model/foot.py): eq 2 holds ẋ constant, so the
spring's horizontal force, which does not balance over the evolved stances, is dropped. Here the
hip moves under the whole spring force over the rolling centre of pressure
(runner_usd.model.foot: COP_SHARE, PUSH_RAMP; the push-off ∝ the leg's peak shortening by a
gain), and a steady cycle must repeat both touchdown velocities. With ``--collision μ`` a share
μ of the mass (the lower leg) is stopped at each touchdown, its foot moving forward at
``--foot-speed`` times the body's (Clark, Ryan & Weyand 2014, J Exp Biol 217:2037–2040: 8 % of
the mass); the push-off's work then has a loss to balance.

For every (κ, θ₀, gain) of a grid, cycles are the cells of a (touchdown vertical speed,
touchdown forward speed) grid where both residuals change sign; each is reported at its mean
speed with its contact time, cadence and peak vertical force against the published bands of
runner_usd.realism at 2, 3, 5, 7 and 10 m/s (mean speed within 10 %).

    python tests/benchmarks/integrated_stance.py                      # no loss: gain 0 only
    python tests/benchmarks/integrated_stance.py --collision 0.08 --gains 0.1,0.2,0.3,0.5,1,2
    python tests/benchmarks/integrated_stance.py --collision 0.08 \
        --gains 0.1,0.2,0.3,0.4,0.6,0.8 --kappa 6000,40000,16 --theta 0.1,0.55,16 \
        --vtd 0.05,1.2,24 --speeds 1.2,4.2,31                           # the jogs, finer
    python tests/benchmarks/integrated_stance.py --collision 0.08 \
        --gains 0.3,0.5,0.8,1.2,1.6,2.1 --kappa 8000,40000,16 --theta 0.15,0.5,16 \
        --vtd 0.05,1.5,24 --speeds 4.2,11,35                            # the runs, finer

About 1–2 minutes and 1 GiB on 2 cores. Numpy only; the model itself is not changed.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from runner_usd import genes as G
from runner_usd.constants import STANDARD_GRAVITY as g
from runner_usd.model import foot
from runner_usd.realism import RANGES

H = 1 / 2400  # s, the probe's integration step (eq 2's own is 1/240: a finer one for the
# residuals' signs)


def stance(kappa, theta0, gain, v_td, xdot_td, l, m):
    """Integrate one stance from touchdown (hip at θ₀, moving at (ẋ_td, −v_td)) to takeoff.

    All parameters broadcast to one shape (κ N/m, θ₀ rad, gain 1, v_td and ẋ_td m/s); l and m
    are scalars (m, kg). Returns the stance time (s), the takeoff's x over the centre of
    pressure, y, vx and vy (m, m/s; NaN where the hip fell) and the peak vertical force (BW).
    """
    shape = np.broadcast(kappa, theta0, gain, v_td, xdot_td).shape
    kappa, theta0, gain, v_td, xdot_td = (np.broadcast_to(a, shape).astype(float)
                                          for a in (kappa, theta0, gain, v_td, xdot_td))
    x = -l * np.sin(theta0)
    y = l * np.cos(theta0)
    vx, vy = xdot_td.copy(), -v_td
    cop = foot.COP_SHARE * xdot_td  # the centre of pressure's speed over the ground
    x0, ramp = x.copy(), foot.PUSH_RAMP * l
    squeeze = np.zeros(shape)
    alive = np.ones(shape, bool)
    t, peak = np.zeros(shape), np.zeros(shape)
    ts = np.full(shape, np.nan)
    out = [np.full(shape, np.nan) for _ in range(4)]
    for k in range(int(0.8 / H)):
        d = np.sqrt(x * x + y * y)
        squeeze = np.maximum(squeeze, np.where(alive, l - d, 0.0))
        z = np.clip((x - x0) / (ramp - x0), 0.0, 1.0)
        rest = l + gain * squeeze * z * z * (3 - 2 * z)
        ended = alive & (k > 0) & (d >= rest)
        for o, v in zip(out, (x, y, vx, vy), strict=True):
            o[ended] = v[ended]
        ts[ended] = t[ended]
        alive &= ~ended & (y > 0.2)
        if not alive.any():
            break
        f = kappa * np.maximum(rest - d, 0.0) / m / np.maximum(d, 1e-9)  # 1/s², per m of leg
        ax, ay = f * x, f * y - g
        peak = np.maximum(peak, np.where(alive, ay + g, 0.0))
        vx = vx + ax * H * alive
        vy = vy + ay * H * alive
        x = x + (vx - cop) * H * alive
        y = y + vy * H * alive
        t = t + H * alive
    return ts, out, peak / g


def cycles(kappas, thetas, gains, v_tds, xdots, collision, foot_speed, l, m):
    """The steady cycles of the grid: an (n, 9) array of κ, θ₀, gain, v_td, ẋ_td, contact
    time (s), cadence (steps/min), mean speed (m/s) and peak vertical force (BW)."""
    K, TH, GG, VT, XD = np.meshgrid(kappas, thetas, gains, v_tds, xdots, indexing="ij")
    ts, (x, y, vx, vy), peak = stance(K, TH, GG, VT, XD, l, m)
    y_td = l * np.cos(TH)
    disc = vy ** 2 + 2 * g * (y - y_td)  # the flight lands where it touched down
    good = np.isfinite(ts) & (disc > 0)
    flight = (vy + np.sqrt(np.maximum(disc, 0))) / g
    land = np.sqrt(np.maximum(disc, 0))
    # the lower leg stopped at touchdown: the body keeps (1 − μ) of its momentum less the foot's
    r1 = np.where(good, vx * (1 - collision * foot_speed) - XD, np.nan)
    r2 = np.where(good, (1 - collision) * land - VT, np.nan)

    def changes(r):  # both signs among a cell's four corners (all defined)
        c = [r[..., :-1, :-1], r[..., 1:, :-1], r[..., :-1, 1:], r[..., 1:, 1:]]
        ok = np.all([np.isfinite(a) for a in c], axis=0)
        return ok & (np.max(c, axis=0) > 0) & (np.min(c, axis=0) < 0)

    idx = np.argwhere(changes(r1) & changes(r2))
    rows = []
    for a, b, c, i, j in idx:
        at = (a, b, c, i, j)
        period = ts[at] + flight[at]
        travel = (x[at] + l * np.sin(thetas[b]) + foot.COP_SHARE * xdots[j] * ts[at]
                  + vx[at] * flight[at])
        rows.append((kappas[a], thetas[b], gains[c], v_tds[i], xdots[j], ts[at],
                     60.0 / period, travel / period, peak[at]))
    return np.array(rows).reshape(-1, 9)


def report(found: np.ndarray) -> str:
    lines = []
    for gain in np.unique(found[:, 2]):
        s = found[found[:, 2] == gain]
        lines.append(f"gain {gain:g}: {len(s)} cycles at {s[:, 7].min():.1f}-{s[:, 7].max():.1f}"
                     f" m/s, contact {np.median(s[:, 5]):.3f} s and {np.median(s[:, 6]):.0f}"
                     " steps/min (medians)")
    for v, band in RANGES.items():
        s = found[np.abs(found[:, 7] / v - 1) <= 0.1]
        (t0, t1), (c0, c1), (f0, f1) = (band[k] for k in ("contact_time", "step_frequency",
                                                          "peak_vertical_force"))
        hum = s[(s[:, 5] >= t0) & (s[:, 5] <= t1) & (s[:, 6] >= c0) & (s[:, 6] <= c1)]
        line = f"{v:g} m/s: {len(s)} cycles, {len(hum)} with a human contact and cadence"
        if len(hum):
            line += (f": kappa {hum[:, 0].min() / 1e3:.1f}-{hum[:, 0].max() / 1e3:.1f} kN/m, "
                     f"theta0 {hum[:, 1].min():.2f}-{hum[:, 1].max():.2f} rad, gain "
                     f"{','.join(f'{x:g}' for x in np.unique(hum[:, 2]))}, peak "
                     f"{hum[:, 8].min():.1f}-{hum[:, 8].max():.1f} BW (human {f0:g}-{f1:g})")
        lines.append(line)
    return "\n".join(lines)


def _floats(text):
    """Comma-separated numbers, or None."""
    try:
        return [float(s) for s in text.split(",")]
    except ValueError:
        return None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--gains", default="0,0.5,1,1.5,2.1,3", help="push-off gains (default "
                   "0,0.5,1,1.5,2.1,3; the model's is 2.101)")
    p.add_argument("--collision", type=float, default=0.0,
                   help="share of the mass stopped at touchdown (default 0; 0.08 the lower leg)")
    p.add_argument("--foot-speed", type=float, default=0.5,
                   help="the stopped mass's forward speed as a share of the body's (default 0.5)")
    grids = {"kappa": ("6000,60000,14", "N/m, spaced geometrically"),
             "theta": ("0.05,0.6,14", "rad"), "vtd": ("0.05,2,24", "m/s, downward"),
             "speeds": ("1,11,41", "m/s, forward")}
    for name, (default, unit) in grids.items():
        p.add_argument(f"--{name}", default=default,
                       help=f"touchdown grid lo,hi,n ({unit}; default {default})")
    a = p.parse_args(argv)
    gains = _floats(a.gains)
    if not gains or min(gains) < 0:
        print(f"integrated_stance.py: --gains = {a.gains!r} is not allowed; allowed: "
              "comma-separated numbers >= 0", file=sys.stderr)
        return 2
    axes = {}
    for name in grids:
        v = _floats(getattr(a, name))
        if v is None or len(v) != 3 or not 0 < v[0] < v[1] or v[2] < 2 or v[2] != int(v[2]):
            print(f"integrated_stance.py: --{name} = {getattr(a, name)!r} is not allowed; "
                  "allowed: lo,hi,n with 0 < lo < hi and a whole n >= 2", file=sys.stderr)
            return 2
        space = np.geomspace if name == "kappa" else np.linspace
        axes[name] = space(v[0], v[1], int(v[2]))
    if not (0 <= a.collision < 1 and 0 <= a.foot_speed <= 1):
        print(f"integrated_stance.py: --collision = {a.collision:g}, --foot-speed = "
              f"{a.foot_speed:g}: allowed [0, 1) and [0, 1]", file=sys.stderr)
        return 2
    gene = G.default_gene()
    l, m = gene[G.INDEX["leg_length"]], gene[G.INDEX["mass"]]
    found = cycles(axes["kappa"], axes["theta"], np.array(gains), axes["vtd"], axes["speeds"],
                   a.collision, a.foot_speed, l, m)
    print(f"collision {a.collision:g} (foot at {a.foot_speed:g} of the body's speed), "
          f"{len(found)} steady cycles")
    print(report(found) if len(found) else "no steady cycle")
    return 0


if __name__ == "__main__":
    sys.exit(main())
