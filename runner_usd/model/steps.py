"""A run as a sequence of hopper steps, and the legs' kinematics at any time (eq 6, 7, 9).

Step j starts at touchdown of its supporting leg (left for even j). During its stance the
supporting FOOT is fixed (or, on the natural model of :mod:`runner_usd.variant`, stays
where it landed, flat and then heel up about its toe, while its centre of pressure rolls
forward) and the other foot moves by eq 6; during its flight both legs are interpolated by eq 7
towards the next touchdown: the lifted leg to the landing configuration (straight, at θ₀) and
the takeoff leg to the lifted configuration L⃗ = FOOT − HIP (on the natural model with the
stances' rates at both ends, :meth:`Steps._takeoff_configs`). Because every touchdown
reproduces (θ₀, L⃗),
successive steps join up, and a steady run (a fixed point of the step map) repeats exactly: its
gait cycle is two mirrored steps.

Hopper coordinates are used throughout: x forward, y up from the ankle plane (the FOOT point is
the landed ankle; the spring stands on the centre of pressure in that plane), z lateral (left
leg at −w, right at +w). Arrays are ``(B, ...)`` over a population.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import genes as G
from .. import variant
from ..constants import STANDARD_GRAVITY
from . import foot, hopper, kernels, legs

__all__ = ["Steps", "steady_steps", "free_steps", "LEFT", "RIGHT"]

LEFT, RIGHT = 0, 1

# On the rolling foot (runner_usd.model.foot), eq 9's target leads the spring's line by the
# distance the body covers in this time (fitted with runner_usd.fitness.NATURAL_WEIGHTS): a CM
# kept on the line itself, where the ground force has no moment about it, holds the trunk
# upright on average, while runners lean forward a few degrees, more at speed (Novacheck 1998,
# Gait & Posture 7:77–95).
TARGET_LEAD = 0.00471  # s
_RATE_DT = 1e-6  # s, the one-sided difference for a stance's rates at its ends


@dataclass
class Steps:
    """A batched run of S steps; see the module docstring.

    Attributes (shapes: B individuals, S steps, K stance samples)
    ----------
    l, xdot, theta0, alpha, Sx, Sy, Lx, Ly, thigh, shank, half_width : (B,) float64
        Gene values and leg geometry (m, m/s, rad).
    support_x : (B,) float64
        On the paper's fixed foot, how far ahead of the ankle (FOOT) its mean centre of
        pressure lies, m (eq 9).
    toe_x, toe_y : (B,) float64
        The toe tip from the ankle with the foot flat, m (toe_y < 0).
    cm_ratio : (B,) float64
        The standing body's centre of mass over the ankle plane, in units of the hip's height
        over it (eq 9's target lies on the spring's line at that height).
    cop, push, ramp, start : (B,) float64
        The rolling foot (:mod:`runner_usd.model.foot`): the centre of pressure's speed share
        (1), the push-off's gain (1), where it is complete (m) and where it starts (1).
    h : float
        Integration step of eq 2, s.
    t0, ts, T : (B, S) float64
        Touchdown time, stance duration and flight duration of each step, s.
    y, v : (B, S, K) float64
        Hip height (m) and vertical velocity (m/s) in stance at t0 + k·h.
    y_to, v_to, x_to : (B, S) float64
        Hip height, vertical velocity and x relative to the centre of pressure at takeoff.
    foot_x : (B, S) float64
        x of the supporting foot's ankle where it landed (the centre of pressure's start), m.
    v_td : (B, S) float64
        Touchdown vertical velocity, m/s.
    duration : (B,) float64
        Length of the run (free) or of one gait cycle (steady), s.
    steady : bool
        True: the S = 2 steps are one cycle that repeats forever.
    reason : (B,) int
        Infeasibility code (0: ok).
    """

    l: np.ndarray
    xdot: np.ndarray
    theta0: np.ndarray
    alpha: np.ndarray
    Sx: np.ndarray
    Sy: np.ndarray
    Lx: np.ndarray
    Ly: np.ndarray
    thigh: np.ndarray
    shank: np.ndarray
    half_width: np.ndarray
    support_x: np.ndarray
    toe_x: np.ndarray
    toe_y: np.ndarray
    cm_ratio: np.ndarray
    cop: np.ndarray
    push: np.ndarray
    ramp: np.ndarray
    start: np.ndarray
    h: float
    t0: np.ndarray
    ts: np.ndarray
    T: np.ndarray
    y: np.ndarray
    v: np.ndarray
    a: np.ndarray
    y_to: np.ndarray
    v_to: np.ndarray
    x_to: np.ndarray
    foot_x: np.ndarray
    v_td: np.ndarray
    duration: np.ndarray
    steady: bool
    reason: np.ndarray
    # The kernel's per-individual and per-step inputs (legs_arrays), computed once per batch and
    # model and sliced by take(): every block of the grid and the phase nodes reads them.
    _inputs: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def num_steps(self) -> int:
        return self.t0.shape[1]

    @property
    def stride(self) -> np.ndarray:
        """Forward travel per duration (one cycle when steady), (B,) m."""
        return self.xdot * self.duration

    def horizontal_impulse(self, gravity: float = STANDARD_GRAVITY) -> np.ndarray:
        """The spring's net horizontal impulse over the stances, a share of its vertical, (B,).

        Eq 2 integrates the spring's vertical component and holds ẋ constant; its horizontal
        component, F_x = F_y·x/y along the line from the centre of pressure to the hip (x the
        hip's place over it, x₀ + (1 − cop)·ẋ·t), is what this sums over the stance samples
        (+: forward). A real run at a steady speed has none: its braking and propulsive
        impulses are equal (Munro, Miller & Fuglevand 1987, J Biomech 20:147–155). The
        paper's symmetric stance over a fixed foot has almost none (0.002 for its default
        gene); the rolling foot's, whose push-off lengthens the leg until it takes off far
        behind, +0.22 to +0.36 (:mod:`runner_usd.model.foot`).
        """
        t = np.arange(self.y.shape[-1]) * self.h
        inside = t <= self.ts[..., None]
        x0 = (-self.l * np.sin(self.theta0))[:, None, None]
        x = x0 + ((1.0 - self.cop) * self.xdot)[:, None, None] * t
        fy = np.where(inside, np.maximum(1.0 + self.a / gravity, 0.0), 0.0)  # body weights
        fx = fy * x / np.maximum(self.y, 1e-9)
        return np.sum(fx, axis=(1, 2)) / np.maximum(np.sum(fy, axis=(1, 2)), 1e-12)

    def take(self, idx) -> Steps:
        """The individuals ``idx`` (an index array or slice) as a new batch."""
        kw = {}
        for name, f in self.__dataclass_fields__.items():
            if f.init:
                v = getattr(self, name)
                kw[name] = v[idx] if isinstance(v, np.ndarray) else v
        out = Steps(**kw)
        out._inputs.update({k: tuple(a[idx] for a in v) for k, v in self._inputs.items()})
        return out

    # -- kinematics -------------------------------------------------------------------------

    def kinematics(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """Hip, feet, leg angles, modes and CM target at times ``t``.

        Parameters
        ----------
        t : (B, Q) float64
            Times from the first touchdown, s. A steady run repeats its cycle for any t ≥ 0.

        Returns
        -------
        dict of arrays, each (B, Q) unless noted:
            ``hip`` (B, Q, 2) x, y; ``hip_vy``; ``phi`` (B, Q, 2) and ``d`` (B, Q, 2) per leg
            (left, right); ``foot`` (B, Q, 2, 2) per leg x, y; ``contact`` (B, Q, 2) bool;
            ``mode`` int (see runner_usd.motion.MODE_NAMES); ``step`` int; ``in_stance`` bool;
            ``target`` (B, Q, 2) CM target x, z (eq 9); ``swing_low`` lowest lifted-foot
            height before clamping, m; ``swing_reach`` lifted hip-foot distance / (thigh + shank);
            ``pitch`` (B, Q, 2) the supporting foot's pitch, rad (heel up; 0 in flight).
        """
        k = self.legs_at(t)
        legs2 = [k["left"], k["right"]]

        def both(name):
            return np.stack([lg[name] for lg in legs2], axis=-1)

        return {
            "hip": np.stack([k["x_hip"], k["y_hip"]], axis=-1), "hip_vy": k["vy_hip"],
            "phi": both("phi"), "d": both("d"),
            "foot": np.stack([np.stack([lg["fx"], lg["fy"]], axis=-1) for lg in legs2], axis=-2),
            "contact": both("contact"), "mode": k["mode"], "step": k["step"],
            "in_stance": k["in_stance"],
            "target": np.stack([k["target_x"], k["target_z"]], axis=-1),
            "swing_low": k["swing_low"], "swing_reach": k["swing_reach"], "t_local": k["t_local"],
            "pitch": both("pitch"),
        }

    def legs_at(self, t: np.ndarray) -> dict:
        """The work behind :meth:`kinematics`, with each leg's arrays kept apart.

        The population's hot path (the balance grid) reads these directly and so skips the
        stacking of :meth:`kinematics`, which would copy every (B, Q) array once more.

        Parameters
        ----------
        t : (B, Q) float64
            Times from the first touchdown, s.

        Returns
        -------
        dict
            ``x_hip``, ``y_hip``, ``vy_hip``, ``target_x``, ``target_z``, ``swing_low``,
            ``swing_reach``, ``t_local`` (B, Q) float64; ``mode``, ``step`` (B, Q) int;
            ``in_stance`` (B, Q) bool; ``left`` and ``right``: dicts of (B, Q) arrays ``phi``,
            ``d`` (hip–foot angle from the downward vertical, rad, and distance, m), ``sin_phi``,
            ``cos_phi``, ``fx``, ``fy`` (the ankle: in stance where it landed, or lifted with
            the heel; in flight clamped above the ground, m), ``contact`` (bool) and ``pitch``
            (the supporting foot's heel-up pitch, rad; 0 in flight).
        """
        f, i = self.legs_arrays(t)
        out = {name: {"phi": f[o], "d": f[o + 1], "sin_phi": f[o + 2], "cos_phi": f[o + 3],
                      "fx": f[o + 4], "fy": f[o + 5], "contact": f[o + 6] > 0.5,
                      "pitch": f[22 + k]}
               for k, (name, o) in enumerate((("left", 8), ("right", 15)))}
        out.update(x_hip=f[0], y_hip=f[1], vy_hip=f[2], target_x=f[3], target_z=f[4],
                   swing_low=f[5], swing_reach=f[6], t_local=f[7], mode=i[0], step=i[1],
                   in_stance=i[2] > 0)
        return out

    def legs_arrays(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`legs_at` as the two arrays behind it, for compiled readers.

        Returns
        -------
        f : (24, B, Q) float64
            x_hip, y_hip, vy_hip, target_x, target_z, swing_low, swing_reach, t_local, then
            per leg (left, right) φ, d, sin φ, cos φ, fx, fy, contact (0 or 1), then the two
            feet's pitch.
        i : (3, B, Q) int64
            mode, step, in stance (0 or 1).
        """
        t = np.ascontiguousarray(t, dtype=np.float64)
        B, Q = t.shape
        # Per individual and per step, what every time reads; the rest is one compiled pass
        # over the (B, Q) grid (kernels.legs_at), which follows eq 1–9 as annotated there:
        # the hip at constant speed (§3.1.1), y by eq 2 in stance (the quintic Hermite through
        # the integration samples) and eq 3 in flight; in stance the supporting leg from the
        # fixed foot and the lifted foot by eq 6, integrated exactly, f_x = f_x0 + ẋ S_x τ,
        # f_y = f_y0 + S_y (y(τ) − y(0)) from HIP + L⃗; in flight (eq 7, 8) θ_l linear and φ
        # by B_c from the takeoff configuration to the next touchdown's (takeoff leg -> L⃗,
        # lifted leg -> length l at θ₀); flight feet clamped above the ground.
        # eq 9's target: "the foot placed on the ground" in stance, moving in flight to FOOT_a,
        # read as the lifted foot's landing point (where it supports next; its current
        # position would drag the target behind the body for most of the flight and lean the
        # trunk backwards). On the paper's fixed foot "the foot" is its mean centre of
        # pressure, support_x ahead of the ankle (with the ankle the CM sat behind the foot's
        # support and the trunk leaned back); on the rolling foot the point of the spring's
        # line (centre of pressure to hip) at the CM's height (_target_terms).
        par, step, yva = self.kernel_inputs()
        f = np.empty((24, B, Q))
        i = np.empty((3, B, Q), dtype=np.int64)
        kernels.parallel(lambda sl: kernels.legs_at(
            t[sl], bool(self.steady), float(self.h), float(hopper.GRAVITY), par[sl], step[sl],
            yva[sl], f[:, sl], i[:, sl], foot.soft_reach()), kernels.chunks(B))
        return f, i

    def kernel_inputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The per-individual inputs of :func:`runner_usd.model.kernels.legs_at`, computed once
        for the model that runs (:mod:`runner_usd.variant`) and kept (sliced by :meth:`take`).

        Returns
        -------
        par : (B, 22) float64
        step : (B, S, 18) float64
        yva : (B, S, K, 3) float64
            See :func:`runner_usd.model.kernels.legs_at`.
        """
        model = variant.current()
        if model not in self._inputs:
            cfg = self._takeoff_configs()
            par = np.stack([self.l, self.xdot, self.theta0, self.alpha, self.Sx, self.Sy,
                            self.Lx, self.Ly, self.thigh, self.shank, self.half_width,
                            self.duration, self.stride, np.arctan2(self.Lx, -self.Ly),
                            legs.hip_angle(np.hypot(self.Lx, self.Ly), self.thigh, self.shank),
                            legs.hip_angle(self.l, self.thigh, self.shank), self.toe_x,
                            self.toe_y, self.cop] + self._target_terms(), axis=1)
            step = np.stack([self.t0, self.ts, self.T, self.y_to, self.v_to, self.foot_x,
                             cfg["phi_sup"], cfg["phi_lift"], cfg["thl_lift"], cfg["thl_sup"]]
                            + [cfg[f"m{e}_{n}"] for e in (0, 1)
                               for n in ("phi_sup", "thl_sup", "phi_lift", "thl_lift")], axis=-1)
            yva = np.stack([self.y, self.v, self.a], axis=-1)
            self._inputs[model] = (par, step, yva)
        return self._inputs[model]

    def _target_terms(self) -> list:
        """Eq 9's target terms for the kernel, (B,) each: the share of the spring's line at the
        CM's height, the lead time (s) and a fixed offset ahead of the centre of pressure (m).
        The rolling foot's target is on the spring's line; the paper's fixed foot's is its
        mean centre of pressure, support_x ahead of the ankle."""
        B = len(self.l)
        if variant.natural():
            return [self.cm_ratio, np.full(B, TARGET_LEAD), np.zeros(B)]
        return [np.zeros(B), np.zeros(B), self.support_x]

    def takeoff_pitch(self) -> np.ndarray:
        """The supporting foot's heel-up pitch at each step's takeoff, (B, S) rad."""
        return self._takeoff_configs()["pitch"]

    def _stance_height(self, flat, tau):
        """Quintic Hermite interpolation of the stance samples at time tau, (B, Q).

        Matching height, velocity and eq 2's acceleration at every sample makes ÿ continuous,
        so the leg angles' θ̈ (scored by E_r) has no jumps at the integration samples, as it
        had with a cubic Hermite (:func:`runner_usd.model.hopper.quintic`; takeoff is found on
        the same curve).
        ``flat`` (B, Q) indexes (individual, step) in a (B, S) array.
        """
        B, S, K = self.y.shape
        h = self.h
        u = tau / h
        k = np.clip(np.floor(u).astype(np.int64), 0, K - 2)
        f = u - k
        at = flat * K + k  # index of sample k of that step in y.ravel()
        y, v, a = self.y, self.v, self.a
        return hopper.quintic(f, h, np.take(y, at), np.take(v, at), np.take(a, at),
                              np.take(y, at + 1), np.take(v, at + 1), np.take(a, at + 1))

    def _stance_legs(self, hx, hy, tau):
        """Both legs in stance with the hip at (hx, hy) over the supporting flat ankle (m) at
        time tau from touchdown (s), (B, S) each: the supporting leg from its foot
        (foot.toe_pivot) and the lifted one by eq 6 (φ rad, θ_l rad, the foot's pitch, heel
        up)."""
        col = (slice(None), None)
        l, th, sh = self.l[col], self.thigh[col], self.shank[col]
        y_td = l * np.cos(self.theta0[col])
        ax, ay, pitch, d_sup, up = foot.toe_pivot(hx, hy, l, self.toe_x[col], self.toe_y[col],
                                                  foot.soft_reach())
        # eq 6, relative to the hip: f_x − x = L_x + ẋ (S_x − 1) τ, f_y = y_td + L_y + S_y Δy
        dx = self.Lx[col] + self.xdot[col] * (self.Sx[col] - 1) * tau
        dy = np.maximum(y_td + self.Ly[col] + self.Sy[col] * (hy - y_td), 0.0) - hy
        d_lift = np.minimum(np.hypot(dx, dy), th + sh)
        return {
            "phi_sup": np.arctan2(ax - hx, hy - ay), "pitch": pitch,
            # eq 7's blend starts from the leg as it leaves (its length is l to within a hair)
            "thl_sup": np.where(up, legs.hip_angle(d_sup, th, sh), legs.hip_angle(l, th, sh)),
            # the same from the leg's length itself, for the rates at either end of a stance
            "thl_sup_d": legs.hip_angle(np.hypot(ax - hx, hy - ay), th, sh),
            "phi_lift": np.arctan2(dx, -dy), "thl_lift": legs.hip_angle(d_lift, th, sh),
        }

    def _takeoff_configs(self) -> dict[str, np.ndarray]:
        """Leg configurations at each step's takeoff, (B, S) each (the start values of eq 7),
        and the rate corrections of eq 7's blends at takeoff (``m0_*``) and at touchdown
        (``m1_*``), rad/s: zero on the paper's model."""
        col = (slice(None), None)
        l, xdot = self.l[col], self.xdot[col]
        # Supporting leg: the hip over the flat ankle is x_to over the centre of pressure plus
        # the centre of pressure's travel; the heel has risen (foot.toe_pivot).
        hx = self.x_to + self.cop[col] * xdot * self.ts
        out = self._stance_legs(hx, self.y_to, self.ts)
        names = ("phi_sup", "thl_sup", "phi_lift", "thl_lift")
        if not variant.natural():
            return out | {f"m{e}_{n}": np.zeros_like(hx) for e in (0, 1) for n in names}
        # Departure (eq 7, the natural model): the paper's blends start and end at rates of
        # their own, so every joint's rate jumps at every phase switch (the knee of the leg
        # leaving the ground from 0 to 10–20 rad/s), which no joint does without an impact.
        # Each blend gets the cubic Hermite terms s(1 − u)² and −T(1 − u)u² (u = s/T) that
        # match the rate its leg's stance ends with (takeoff) and, for the swinging leg, the
        # rate eq 6 starts the next stance with (touchdown), keeping eq 7/8's shape in between.
        # The landing leg keeps eq 7's end: touchdown is an impact. Rates by a one-sided
        # difference over _RATE_DT. Made C¹, eq 14's γ (a rate jump) scores the landings.
        dt = _RATE_DT
        before = self._stance_legs(hx - xdot * dt, self.y_to - self.v_to * dt, self.ts - dt)
        x_td, y_td = -l * np.sin(self.theta0[col]), l * np.cos(self.theta0[col])
        # the next stance's vertical velocity at its start (its quintic's, as the kernel reads it)
        v_next = np.roll(self.v[:, :, 0], -1, axis=1)
        at = np.broadcast_to(x_td, hx.shape), np.broadcast_to(y_td, hx.shape)
        td = self._stance_legs(at[0], at[1], np.zeros_like(hx))
        after = self._stance_legs(at[0] + xdot * dt, at[1] + v_next * dt, np.full_like(hx, dt))
        T, a = self.T, self.alpha[col]
        bc0, bc1 = -2 * a / (T * (1 - 2 * a)), (2 - 2 * a) / (T * (1 - 2 * a))  # B_c'(0), B_c'(T)
        th, sh = self.thigh[col], self.shank[col]
        ends = {"phi_sup": np.arctan2(self.Lx, -self.Ly)[col],  # takeoff leg -> L⃗
                "thl_sup": legs.hip_angle(np.hypot(self.Lx, self.Ly)[col], th, sh),
                "phi_lift": self.theta0[col],  # lifted leg -> landing, straight at θ₀
                "thl_lift": legs.hip_angle(l, th, sh)}
        slope = {"phi_sup": (bc0, bc1), "phi_lift": (bc0, bc1),
                 "thl_sup": (1 / T, 1 / T), "thl_lift": (1 / T, 1 / T)}
        rate = {"phi_sup": "phi_sup", "thl_sup": "thl_sup_d", "phi_lift": "phi_lift",
                "thl_lift": "thl_lift"}  # the quantity whose rate the stance ends with
        joins = {"phi_sup": "phi_lift", "thl_sup": "thl_lift"}  # the takeoff leg lifts next
        last = np.zeros(self.T.shape, dtype=bool)
        if not self.steady:
            last[:, -1] = True  # the run ends in this flight: nothing to join at its end
        for n in names:
            span = ends[n] - out[n]
            out[f"m0_{n}"] = (out[rate[n]] - before[rate[n]]) / dt - span * slope[n][0]
            if n in joins:
                r1 = (after[joins[n]] - td[joins[n]]) / dt
                out[f"m1_{n}"] = np.where(last, 0.0, r1 - span * slope[n][1])
            else:  # the landing leg keeps eq 7's end
                out[f"m1_{n}"] = np.zeros_like(span)
        return out


def _params(genes: np.ndarray, geometry: dict):
    c = {n: genes[:, G.INDEX[n]] for n in G.NAMES}
    base = dict(l=c["leg_length"], xdot=c["speed"], theta0=c["landing_angle"],
                alpha=c["alpha"], Sx=c["swing_scale_x"], Sy=c["swing_scale_y"],
                Lx=c["swing_start_x"], Ly=c["swing_start_y"], thigh=geometry["thigh"],
                shank=geometry["shank"], half_width=geometry["half_width"],
                support_x=geometry["support_x"], toe_x=geometry["toe_x"],
                toe_y=geometry["toe_y"], cm_ratio=geometry["cm_ratio"],
                **foot.stance_foot(c["leg_length"]))
    return c, base


def _assemble(base, h, stances, Ts, v_tds, steady, reason) -> Steps:
    """Stack per-step results (lists over steps) into a Steps batch."""
    ok = reason == hopper.REASON_OK
    K = max(s.y.shape[-1] for s in stances)

    def pad(a):
        if a.shape[-1] == K:
            return a
        extra = np.repeat(a[..., -1:], K - a.shape[-1], axis=-1)
        return np.concatenate([a, extra], axis=-1)

    ts = np.stack([np.where(ok, s.duration, 0.1) for s in stances], axis=1)
    T = np.stack([np.where(ok, t, 0.1) for t in Ts], axis=1)
    step_len = ts + T
    t0 = np.concatenate([np.zeros((len(ok), 1)), np.cumsum(step_len, axis=1)[:, :-1]], axis=1)
    xdot = base["xdot"][:, None]
    foot_x = xdot * t0  # eq 1: the first foot is at x = 0, the hip at −l sin θ₀
    duration = np.sum(step_len, axis=1)
    return Steps(**base, h=h, t0=t0, ts=ts, T=T,
                 y=np.stack([pad(s.y) for s in stances], axis=1),
                 v=np.stack([pad(s.v) for s in stances], axis=1),
                 a=np.stack([pad(s.a) for s in stances], axis=1),
                 y_to=np.stack([np.where(ok, s.y_takeoff, base["l"]) for s in stances], 1),
                 v_to=np.stack([np.where(ok, s.v_takeoff, 0.0) for s in stances], 1),
                 x_to=np.stack([np.where(ok, s.x_takeoff, 0.0) for s in stances], 1),
                 foot_x=foot_x, v_td=np.stack(v_tds, axis=1), duration=duration,
                 steady=steady, reason=reason)


def steady_steps(genes: np.ndarray, geometry: dict, h: float) -> Steps:
    """The steady gait cycle of each gene: two mirrored steps at the step map's fixed point.

    Parameters
    ----------
    genes : (B, G) float64
    geometry : dict
        ``thigh``, ``shank``, ``half_width``, ``support_x``, ``toe_x``, ``toe_y`` (B,) m and
        ``cm_ratio`` (B,) 1.
    h : float
        Integration step of eq 2, s.
    """
    c, base = _params(genes, geometry)
    args = (c["leg_length"], c["speed"], c["stiffness"], c["mass"], c["landing_angle"])
    rolling = {k: base[k] for k in ("cop", "push", "ramp", "start")}
    v, reason = hopper.steady_touchdown_velocity(*args, h, **rolling)
    ok = reason == hopper.REASON_OK
    v_safe = np.where(ok, v, -1.0)
    st = hopper.stance(*args, v_safe, h, **rolling)
    T, flight_ok = hopper.jump_time(st.y_takeoff, st.v_takeoff, c["leg_length"] *
                                    np.cos(c["landing_angle"]))
    reason = np.where(ok & (st.reason != 0), st.reason, reason)
    reason = np.where((reason == 0) & ~flight_ok, hopper.REASON_NO_FLIGHT, reason)
    return _assemble(base, h, [st, st], [T, T], [v_safe, v_safe], True, reason)


def free_steps(genes: np.ndarray, geometry: dict, h: float, n_steps: int, v0=0.0,
               stiffness_scale=(1.0, 1.0)) -> Steps:
    """A run of ``n_steps`` hops from the initial state of eq 1, not necessarily steady.

    Each touchdown uses the previous landing velocity; the first uses ``v0`` (m/s; the paper
    leaves it open). ``stiffness_scale`` multiplies κ per leg (left, right): a stiffer
    "staggering" leg has a shorter stance (Figures 12–13).
    """
    c, base = _params(genes, geometry)
    B = len(genes)
    v = np.broadcast_to(np.asarray(v0, dtype=np.float64), (B,)).copy()
    reason = np.zeros(B, dtype=np.int64)
    stances, Ts, v_tds = [], [], []
    for j in range(n_steps):  # steps follow one another; the population moves together
        kappa = c["stiffness"] * stiffness_scale[j % 2]
        ok = reason == 0
        v_safe = np.where(ok, v, -1.0)
        st = hopper.stance(c["leg_length"], c["speed"], kappa, c["mass"], c["landing_angle"],
                           v_safe, h, cop=base["cop"], push=base["push"], ramp=base["ramp"],
                           start=base["start"])
        T, fok = hopper.jump_time(st.y_takeoff, st.v_takeoff,
                                  c["leg_length"] * np.cos(c["landing_angle"]))
        reason = np.where(ok & (st.reason != 0), st.reason, reason)
        reason = np.where((reason == 0) & ~fok, hopper.REASON_NO_FLIGHT, reason)
        stances.append(st)
        Ts.append(np.where(reason == 0, T, 0.1))
        v_tds.append(v_safe)
        v = np.where(reason == 0, st.v_takeoff + hopper.GRAVITY * np.nan_to_num(T), -1.0)
    return _assemble(base, h, stances, Ts, v_tds, False, reason)
