"""The model's compiled kernels (runner_usd.model.kernels) against the numpy code they replaced.

The numpy functions below are the model's own code before its loops were compiled, kept here
as the reference: the stance loop must match them bit for bit, the leg kinematics to 1e-12
(numpy's SIMD arctan2 and arccos differ from the C library's by an ulp).
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from runner_usd import variant
from runner_usd.bench.model import population
from runner_usd.character import default_character
from runner_usd.fitness import evaluate
from runner_usd.model import balance, foot, hopper, legs, simulate
from runner_usd.model.hopper import GRAVITY, REASON_HIP_GROUND, REASON_OK
from runner_usd.model.simulate import DEFAULT_H, SUPPORT_SHARE
from runner_usd.model.steps import LEFT, free_steps, steady_steps


def stance_numpy(l, xdot, kappa, m, theta0, v_td, h, keep_samples=True):
    """hopper.stance as numpy code (the model's before its loop was compiled)."""
    l, xdot, kappa, m, theta0, v_td = np.broadcast_arrays(
        *(np.asarray(a, dtype=np.float64) for a in (l, xdot, kappa, m, theta0, v_td)))
    shape = l.shape
    x0 = -l * np.sin(theta0)  # eq 1: HIP₀ = (−l sin θ₀, l cos θ₀), FOOT₀ = (0, 0)
    y_cur = l * np.cos(theta0)
    y_prev = y_cur - v_td * h  # the touchdown velocity seeds the two-step recursion of eq 2
    # The hip passes the foot and the leg lengthens past l no later than x = l.
    max_steps = int(np.ceil(np.max((l * (1 + np.sin(theta0))) / (xdot * h)))) + 3
    k_over_m = kappa / m

    n = np.full(shape, -1, dtype=np.int64)  # last compressed sample, -1 while running
    reason = np.zeros(shape, dtype=np.int64)
    running = np.ones(shape, dtype=bool)
    zeros = np.zeros(shape)
    # Samples around the crossing (n−1, n, n+1, n+2) and leg lengths at n, n+1.
    y_nm1, y_n, y_n1, y_n2, d_n, d_n1 = (zeros.copy() for _ in range(6))
    ys = [y_prev, y_cur] if keep_samples else None  # samples −1 and 0
    y_prev2 = y_prev
    d_prev = l.copy()
    for k in range(max_steps):
        x = x0 + xdot * (k * h)
        d = np.sqrt(x * x + y_cur * y_cur)
        # eq 2: y_t = g h² + κ(l − d) h² cos θ / m + 2 y_{t−h} − y_{t−2h}; the spring only
        # pushes (a leg longer than l is off the ground and cannot pull the hip down).
        cos_t = y_cur / np.maximum(d, 1e-12)
        push = np.maximum(l - d, 0.0)
        y_next = GRAVITY * h * h + k_over_m * push * h * h * cos_t + 2 * y_cur - y_prev
        if k > 0:
            crossed = running & (d > l)
            if crossed.any():
                n = np.where(crossed, k - 1, n)
                y_nm1 = np.where(crossed, y_prev2, y_nm1)
                y_n = np.where(crossed, y_prev, y_n)
                y_n1 = np.where(crossed, y_cur, y_n1)
                y_n2 = np.where(crossed, y_next, y_n2)
                d_n = np.where(crossed, d_prev, d_n)
                d_n1 = np.where(crossed, d, d_n1)
                running &= ~crossed
            ground = running & (y_cur <= 0)
            reason = np.where(ground, REASON_HIP_GROUND, reason)
            running &= ~ground
        y_prev2, y_prev, y_cur = y_prev, y_cur, y_next
        d_prev = d
        if keep_samples:
            ys.append(y_cur)
        if not running.any():
            break
    # The loop bound guarantees a crossing; anything still running is degenerate.
    reason = np.where(running, REASON_HIP_GROUND, reason)
    d_at_n, d_at_n1, y_at_n, y_at_n1 = d_n, d_n1, y_n, y_n1
    y_at_nm1, y_at_n2 = y_nm1, y_n2

    # The crossing d = l between samples n and n+1, on the quintic Hermite through them (the
    # heights, central-difference velocities and eq 2's accelerations at both samples; the one
    # runner_usd.model.steps interpolates the stance with): a linear guess, then Newton. It is
    # continuous in v_td, so the fixed-point search sees a continuous step map, and accurate
    # to far below h, so takeoff and flight do not wobble as the crossing slides past samples.
    v_n = (y_at_n1 - y_at_nm1) / (2 * h)
    v_n1 = (y_at_n2 - y_at_n) / (2 * h)
    a_n = (y_at_n1 - 2 * y_at_n + y_at_nm1) / (h * h)
    a_n1 = (y_at_n2 - 2 * y_at_n1 + y_at_n) / (h * h)
    n_safe = np.maximum(n, 0)
    f = np.clip((l - d_at_n) / np.maximum(d_at_n1 - d_at_n, 1e-15), 0.0, 1.0)
    for _ in range(3):
        y_f, vy_f = quintic_numpy(f, h, y_at_n, v_n, a_n, y_at_n1, v_n1, a_n1)
        x_f = x0 + xdot * ((n_safe + f) * h)
        d_f = np.sqrt(x_f * x_f + y_f * y_f)
        slope = (x_f * xdot + y_f * vy_f) / np.maximum(d_f, 1e-12) * h  # dd/df
        f = np.clip(f - (d_f - l) / np.where(np.abs(slope) > 1e-12, slope, 1e-12), 0.0, 1.0)
    duration = (n_safe + f) * h
    y_to, v_to = quintic_numpy(f, h, y_at_n, v_n, a_n, y_at_n1, v_n1, a_n1)
    x_to = x0 + xdot * duration

    if keep_samples:
        Y = np.stack(ys[1:], axis=-1)  # drop sample -1
        Yp = np.concatenate([ys[0][..., None], Y], axis=-1)
        V = np.empty_like(Y)
        V[..., :-1] = (Yp[..., 2:] - Yp[..., :-2]) / (2 * h)
        V[..., -1] = V[..., -2]
        A = np.empty_like(Y)
        A[..., :-1] = (Yp[..., 2:] - 2 * Yp[..., 1:-1] + Yp[..., :-2]) / (h * h)
        A[..., -1] = A[..., -2]
    else:
        Y = V = A = np.zeros(shape + (0,))
    bad = reason != REASON_OK
    return dict(y=Y, v=V, a=A, n=np.where(bad, 0, n_safe), duration=np.where(bad, 0.0, duration),
                  y_takeoff=np.where(bad, 0.0, y_to), v_takeoff=np.where(bad, 0.0, v_to),
                  x_takeoff=np.where(bad, 0.0, x_to), reason=reason)



def quintic_numpy(f, h, y0, v0, a0, y1, v1, a1):
    v0, v1, a0, a1 = v0 * h, v1 * h, a0 * (h * h), a1 * (h * h)
    f2 = f * f
    f3 = f2 * f
    f4 = f3 * f
    f5 = f4 * f
    y = ((1 - 10 * f3 + 15 * f4 - 6 * f5) * y0 + (f - 6 * f3 + 8 * f4 - 3 * f5) * v0
         + (0.5 * f2 - 1.5 * f3 + 1.5 * f4 - 0.5 * f5) * a0 + (10 * f3 - 15 * f4 + 6 * f5) * y1
         + (-4 * f3 + 7 * f4 - 3 * f5) * v1 + (0.5 * f3 - f4 + 0.5 * f5) * a1)
    dy = ((-30 * f2 + 60 * f3 - 30 * f4) * y0 + (1 - 18 * f2 + 32 * f3 - 15 * f4) * v0
          + (f - 4.5 * f2 + 6 * f3 - 2.5 * f4) * a0 + (30 * f2 - 60 * f3 + 30 * f4) * y1
          + (-12 * f2 + 28 * f3 - 15 * f4) * v1 + (1.5 * f2 - 4 * f3 + 2.5 * f4) * a1) / h
    return y, dy



def stance_height_numpy(self, flat, tau):
    B, S, K = self.y.shape
    h = self.h
    u = tau / h
    k = np.clip(np.floor(u).astype(np.int64), 0, K - 2)
    f = u - k
    at = flat * K + k  # index of sample k of that step in y.ravel()
    y, v, a = self.y, self.v, self.a
    return quintic_numpy(f, h, np.take(y, at), np.take(v, at), np.take(a, at),
                          np.take(y, at + 1), np.take(v, at + 1), np.take(a, at + 1))


def legs_at_numpy(self, t):
    """Steps.legs_at as numpy code (the model's before it was compiled)."""
    t = np.asarray(t, dtype=np.float64)
    B, _ = t.shape
    S = self.num_steps
    col = (slice(None), None)
    if self.steady:
        cycle = np.floor(t / self.duration[col] + 1e-12)
        t_loc = np.clip(t - cycle * self.duration[col], 0.0, None)
        shift = cycle * self.stride[col]
    else:
        t_loc = np.clip(t, 0.0, self.duration[col])
        shift = np.zeros_like(t)
    # The step in progress: the last one whose touchdown is not after t (a count of the
    # touchdowns passed; one comparison per step keeps the temporaries (B, Q)).
    if S <= 16:
        j = np.full(t.shape, -1, dtype=np.int64)
        for k in range(S):
            j += t_loc >= self.t0[:, k:k + 1]
        np.clip(j, 0, S - 1, out=j)
    else:
        j = np.clip(np.sum(t_loc[..., None] >= self.t0[:, None, :], axis=-1) - 1, 0, S - 1)
    flat = j + S * np.arange(B)[:, None]  # index of (individual, step j) in a (B, S) array

    def g(a):  # gather per-step values (B, S) at j (B, Q)
        return np.take(a, flat)

    tau = t_loc - g(self.t0)
    ts, T = g(self.ts), g(self.T)
    in_stance = tau < ts
    s = np.clip(tau - ts, 0.0, None)
    p = {k: getattr(self, k)[col] for k in
         ("l", "xdot", "theta0", "alpha", "Sx", "Sy", "Lx", "Ly", "thigh", "shank")}
    l = p["l"]
    y_td = l * np.cos(p["theta0"])

    # Hip: x at constant speed (§3.1.1), y by eq 2 in stance (cubic Hermite between the
    # integration samples) and eq 3 in flight.
    x_hip = -l * np.sin(p["theta0"]) + p["xdot"] * t_loc + shift
    y_st, vy_st = stance_height_numpy(self, flat, np.minimum(tau, ts))
    y_to, v_to = g(self.y_to), g(self.v_to)
    y_fl = y_to + v_to * s + 0.5 * GRAVITY * s * s  # eq 3
    vy_fl = v_to + GRAVITY * s
    y_hip = np.where(in_stance, y_st, y_fl)
    vy_hip = np.where(in_stance, vy_st, vy_fl)

    support = j % 2  # step j is supported by leg j % 2 (left first)
    foot_sup_x = g(self.foot_x) + shift

    # Stance: supporting leg from the fixed foot; lifted foot by eq 6, integrated exactly:
    # f_x = f_x0 + ẋ S_x τ, f_y = f_y0 + S_y (y(τ) − y(0)), starting at HIP + L⃗.
    x_hip_td = foot_sup_x - l * np.sin(p["theta0"])
    fa_x = x_hip_td + p["Lx"] + p["xdot"] * p["Sx"] * tau
    fa_y_raw = y_td + p["Ly"] + p["Sy"] * (y_st - y_td)
    fa_y = np.maximum(fa_y_raw, 0.0)
    # the supporting ankle: flat where it landed, or lifted with the heel (foot.toe_pivot)
    ank_x, ank_y, pitch, _, _ = foot.toe_pivot(x_hip - foot_sup_x, y_hip, l, self.toe_x[col],
                                               self.toe_y[col], foot.soft_reach())
    sup_dx = foot_sup_x + ank_x - x_hip
    sup_dy = y_hip - ank_y
    sup_phi_st = np.arctan2(sup_dx, sup_dy)
    sup_d_st = np.hypot(sup_dx, sup_dy)
    lift_dx, lift_dy = fa_x - x_hip, fa_y - y_hip
    lift_d_st = np.hypot(lift_dx, lift_dy)
    lift_phi_st = np.arctan2(lift_dx, -lift_dy)

    # Flight (eq 7, 8): θ_l linear, φ by B_c, from the takeoff configuration to the next
    # touchdown's. Takeoff leg -> L⃗; lifted leg -> length l at θ₀.
    cfg = self._takeoff_configs()
    phi_sup0, phi_lift0, thl_lift0, thl_sup0 = (g(cfg[k]) for k in ("phi_sup", "phi_lift",
                                                                     "thl_lift", "thl_sup"))
    phi_L = np.arctan2(p["Lx"], -p["Ly"])
    thl_L = legs.hip_angle(np.hypot(p["Lx"], p["Ly"]), p["thigh"], p["shank"])
    thl_l = legs.hip_angle(l, p["thigh"], p["shank"])  # the leg at rest length l
    bl = legs.blend_linear(s, T)
    bc = legs.blend_swing(s, T, p["alpha"])
    # the cubic Hermite terms that join the blends' rates to the stances' (0 on the paper's
    # model)
    u = s / T
    h0, h1 = s * (1 - u) ** 2, -T * (1 - u) * u * u

    def join(n):
        return g(cfg[f"m0_{n}"]) * h0 + g(cfg[f"m1_{n}"]) * h1

    trail_thl = np.maximum(thl_sup0 + (thl_L - thl_sup0) * bl + join("thl_sup"), 0.0)
    trail_phi = phi_sup0 + (phi_L - phi_sup0) * bc + join("phi_sup")
    land_thl = np.maximum(thl_lift0 + (thl_l - thl_lift0) * bl + join("thl_lift"), 0.0)
    land_phi = phi_lift0 + (p["theta0"] - phi_lift0) * bc + join("phi_lift")
    trail_d = legs.length_from_hip_angle(trail_thl, p["thigh"], p["shank"])
    land_d = legs.length_from_hip_angle(land_thl, p["thigh"], p["shank"])

    sup_phi = np.where(in_stance, sup_phi_st, trail_phi)
    sup_d = np.where(in_stance, sup_d_st, trail_d)
    lift_phi = np.where(in_stance, lift_phi_st, land_phi)
    reach = p["thigh"] + p["shank"]
    lift_d = np.where(in_stance, np.minimum(lift_d_st, reach), land_d)

    is_left_sup = support == LEFT
    out = {}
    for name, mine in (("left", is_left_sup), ("right", ~is_left_sup)):
        phi = np.where(mine, sup_phi, lift_phi)
        d = np.where(mine, sup_d, lift_d)
        sin_phi, cos_phi = np.sin(phi), np.cos(phi)
        fx = x_hip + d * sin_phi
        fy = y_hip - d * cos_phi
        # The supporting foot is pinned where it landed, its heel rising late in stance.
        contact = mine & in_stance
        fx = np.where(contact, foot_sup_x + ank_x, fx)
        fy = np.where(contact, ank_y, fy)
        out[name] = {"phi": phi, "d": d, "sin_phi": sin_phi, "cos_phi": cos_phi, "fx": fx,
                     "fy": fy, "contact": contact, "pitch": np.where(contact, pitch, 0.0)}
    # Flight feet stay above the ground; how far below they would have gone is reported.
    fl_low = np.where(in_stance, np.inf, np.minimum(out["left"]["fy"], out["right"]["fy"]))
    for lg in out.values():
        lg["fy"] = np.maximum(lg["fy"], 0.0)

    # eq 9: on the rolling foot, target CM on the spring's line (centre of pressure to hip) at
    # the CM's height in stance, led by ẋ·TARGET_LEAD; on the paper's fixed foot its mean centre
    # of pressure, support_x ahead of the ankle. In flight to the next touchdown's.
    w = self.half_width[col]
    z_sup = np.where(is_left_sup, -w, w)
    z_lift = -z_sup
    landing_x = foot_sup_x + p["xdot"] * (ts + T)
    frac = np.where(in_stance, 0.0, s / T)
    ratio, lead, offset = (a[col] for a in self._target_terms())
    tau_st = np.minimum(tau, ts)
    cop_x = foot_sup_x + self.cop[col] * p["xdot"] * tau_st
    hip_x = foot_sup_x - l * np.sin(p["theta0"]) + p["xdot"] * tau_st
    tgt = cop_x + (hip_x - cop_x) * ratio
    tgt_next = landing_x - l * np.sin(p["theta0"]) * ratio
    target_x = tgt + (tgt_next - tgt) * frac + p["xdot"] * lead + offset
    target_z = z_sup + (z_lift - z_sup) * frac

    mode = 2 * support + ~in_stance
    swing_low = np.minimum(np.where(in_stance, fa_y_raw, np.inf), fl_low)
    swing_reach = np.where(in_stance, lift_d_st / reach, 0.0)
    out.update(x_hip=x_hip, y_hip=y_hip, vy_hip=vy_hip, target_x=target_x,
               target_z=target_z, mode=mode, step=j, in_stance=in_stance,
               swing_low=swing_low, swing_reach=swing_reach, t_local=t_loc)
    return out



def _genes(n):
    """Genes near the default and far from it (a wide box: failures and edge cases too)."""
    rng = np.random.default_rng(3)
    wide = population(n)
    wide[:, 1] = rng.uniform(1.0, 10.0, n)  # speed
    wide[:, 2] = rng.uniform(3e2, 6e4, n)  # stiffness: the softest put the hip on the ground
    wide[:, 3] = rng.uniform(0.2, 0.7, n)  # landing angle
    return np.concatenate([population(n), wide])


def _geometry(genes):
    ch = default_character()
    s = genes[:, 0] / ch.spring_length
    toe = ch.rest_positions[ch.joint("l_toe")] - ch.rest_positions[ch.joint("l_ankle")]
    return {"thigh": s * ch.thigh, "shank": s * ch.shank, "half_width": s * ch.hip_half_width,
            "support_x": s * toe[0] * SUPPORT_SHARE, "toe_x": s * toe[0], "toe_y": s * toe[1],
            "cm_ratio": np.full(len(genes), 1.12)}


def test_the_compiled_stance_is_the_numpy_loop_bit_for_bit():
    g = _genes(256)
    l, xdot, kappa, m, th = (g[:, i] for i in (0, 1, 2, 4, 3))
    seen = set()
    for v_td in (-1.5, np.linspace(-0.05, -9.0, len(g))):
        for keep in (True, False):
            new = hopper.stance(l, xdot, kappa, m, th, v_td, DEFAULT_H, keep_samples=keep)
            old = stance_numpy(l, xdot, kappa, m, th, v_td, DEFAULT_H, keep_samples=keep)
            seen |= set(new.reason.tolist())
            for k, v in old.items():
                np.testing.assert_array_equal(getattr(new, k), v, err_msg=k)
    assert seen == {REASON_OK, REASON_HIP_GROUND}  # takeoffs and the hip on the ground
    # a (B, M) grid of touchdown velocities, as the fixed-point scan asks
    V = -np.geomspace(0.01, 8.0, 6)[None, :] * np.ones((len(g), 1))
    new = hopper.stance(*(a[:, None] for a in (l, xdot, kappa, m, th)), V, DEFAULT_H, False)
    old = stance_numpy(*(a[:, None] for a in (l, xdot, kappa, m, th)), V, DEFAULT_H, False)
    for k in ("duration", "y_takeoff", "v_takeoff", "x_takeoff", "reason", "n"):
        np.testing.assert_array_equal(getattr(new, k), old[k], err_msg=k)


def _steps_of(g, steady):
    """The steady cycles of genes g, or four free hops from a touchdown at −1 m/s."""
    geo = _geometry(g)
    return steady_steps(g, geo, DEFAULT_H) if steady else free_steps(g, geo, DEFAULT_H, 4, -1.0)


@pytest.mark.parametrize("model", variant.NAMES, indirect=True)  # natural and paper
@pytest.mark.parametrize("steady", [True, False])
def test_the_compiled_leg_kinematics_are_the_numpy_code_to_1e_12(steady, model):
    st = _steps_of(_genes(128), steady)
    ok = st.reason == 0
    assert ok.sum() > (20 if model == variant.NATURAL else 50)  # fewer run on its foot
    sub = st.take(np.flatnonzero(ok))
    t = np.linspace(0.0, 1.0, 301)[None, :] * (1.6 * sub.duration[:, None])  # past one cycle
    new, old = sub.legs_at(t), legs_at_numpy(sub, t)
    for k, v in old.items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                np.testing.assert_allclose(new[k][kk], vv, rtol=0, atol=1e-12, err_msg=k + kk)
        elif v.dtype.kind in "biu":
            np.testing.assert_array_equal(new[k], v, err_msg=k)
        else:
            np.testing.assert_allclose(new[k], v, rtol=0, atol=1e-12, err_msg=k)
    assert new["in_stance"].any() and (~new["in_stance"]).any()


@pytest.mark.parametrize("model", variant.NAMES, indirect=True)  # natural and paper
@pytest.mark.parametrize("steady", [True, False])
def test_the_fused_leg_points_are_legs_at_and_leg_grid_bit_for_bit(steady, model):
    # kernels.leg_points takes legs_at's values on through leg_grid's arithmetic without a
    # store between, a span of one step's stance or flight at a time in SIMD lanes: on a grid
    # in order, on times in no order (spans of one point) and past one cycle, its outputs are
    # those of the two kernels run one after the other, bit for bit.
    from runner_usd.model import kernels

    st = _steps_of(_genes(128), steady)
    sub = st.take(np.flatnonzero(st.reason == 0))
    B = len(sub.l)
    rng = np.random.default_rng(5)
    ordered = np.linspace(0.0, 1.0, 301)[None, :] * (1.6 * sub.duration[:, None])
    shuffled = rng.uniform(0.0, 1.2, (B, 64)) * sub.duration[:, None]
    par, step, yva = sub.kernel_inputs()
    soft = foot.soft_reach()
    ah, thigh, shank = (rng.uniform(0.05, 0.5, B) for _ in range(3))
    coef = rng.uniform(0.1, 2.0, (B, 2, 5))
    for t in (ordered, shuffled):
        t = np.ascontiguousarray(t)
        f = np.empty((24,) + t.shape)
        i = np.empty((3,) + t.shape, dtype=np.int64)
        kernels.legs_at(t, bool(sub.steady), float(sub.h), float(GRAVITY), par, step, yva, f,
                        i, soft)
        grid = np.empty((6,) + t.shape)
        kernels.leg_grid(f, ah, thigh, shank, coef, grid)
        want = np.concatenate([grid, (f[1] + ah[:, None])[None], (f[3] - f[0])[None], f[4:7]])
        got = np.empty((11,) + t.shape)
        kernels.leg_points(t, bool(sub.steady), float(sub.h), float(GRAVITY), par, step, yva,
                           soft, ah, thigh, shank, coef, got)
        np.testing.assert_array_equal(got, want)
        assert (i[2] == 1).any() and (i[2] == 0).any()


def phase_acc_numpy(theta, length):
    """simulate._phase_acc as numpy code."""
    b, P = length.shape
    th = theta.reshape(b, P, -1)
    M = th.shape[-1]
    acc = np.empty_like(th)
    acc[..., 1:-1] = th[..., 2:] - 2.0 * th[..., 1:-1] + th[..., :-2]
    acc[..., 0] = 2.0 * th[..., 0] - 5.0 * th[..., 1] + 4.0 * th[..., 2] - th[..., 3]
    acc[..., -1] = 2.0 * th[..., -1] - 5.0 * th[..., -2] + 4.0 * th[..., -3] - th[..., -4]
    dt = length / M
    h2 = np.where(dt > 0, dt * dt, np.inf)[..., None]
    weight = np.repeat(dt, M, axis=1)
    return (acc / h2).reshape(b, -1), weight


def grid_acc_at_numpy(v, grid_h, n_grid, t):
    """simulate._grid_acc_at as numpy code."""
    acc = np.zeros_like(v)
    acc[:, 1:-1] = (v[:, 2:] - 2.0 * v[:, 1:-1] + v[:, :-2]) / (grid_h[:, None] ** 2)
    acc[:, 0] = acc[:, 1]
    rows = np.arange(len(v))[:, None]
    last = n_grid[:, None]
    acc[rows, last] = acc[rows, last - 1]
    p = t / grid_h[:, None]
    i = np.clip(np.floor(p).astype(np.int64), 0, last - 1)
    f = p - i
    return (1.0 - f) * acc[rows, i] + f * acc[rows, i + 1]


def test_the_compiled_node_and_grid_accelerations_are_the_numpy_code_bit_for_bit():
    from runner_usd.model import kernels

    rng = np.random.default_rng(5)
    b, P, M = 70, 4, 12
    theta = np.cumsum(rng.standard_normal((b, P * M)), axis=1)
    length = rng.uniform(0.05, 0.3, (b, P))
    length[3, 1] = 0.0  # an empty phase weighs nothing
    acc, w = np.empty_like(theta), np.empty_like(theta)
    kernels.phase_acc(theta, length, M, acc, w)
    ra, rw = phase_acc_numpy(theta, length)
    np.testing.assert_array_equal(acc, ra)
    np.testing.assert_array_equal(w, rw)
    v = np.cumsum(rng.standard_normal((b, 50)), axis=1)
    n_grid = rng.integers(10, 49, b)
    grid_h = rng.uniform(0.002, 0.005, b)
    t = rng.uniform(0, 1, (b, 30)) * (n_grid * grid_h)[:, None]
    out = np.empty_like(t)
    kernels.grid_acc_at(v, grid_h, n_grid.astype(np.int64), t, out)
    np.testing.assert_array_equal(out, grid_acc_at_numpy(v, grid_h, n_grid, t))


def test_the_compiled_centre_of_mass_is_eq10_as_numpy_writes_it():
    # balance.Rule.cm against balance.upper_moment (eq 10 in numpy, the reference the rule's
    # own test uses)
    ub = balance.upper_body(default_character(), np.array([1.0, 0.9, 1.1]),
                            np.array([70.0, 60.0, 80.0]))
    rng = np.random.default_rng(6)
    Z, X, tl, tr = (0.2 * rng.standard_normal((3, 40)) for _ in range(4))
    rule = balance.Rule(ub, np.array([20.0, 18.0, 24.0]), np.array([0.0, 0.01, -0.02]),
                        np.full(3, 5.0), np.full(3, 4.0), np.full(3, 1 / 240),
                        np.array([39, 39, 39]))
    rule.base_x[:], rule.base_y[:] = rng.standard_normal((2, 3, 40))
    cx, cy, cz = rule.cm(slice(None), Z, X, tl, tr)
    a_l, a_r = balance.arm_angles(tl, tr, Z)
    u = np.stack([balance.upper_moment(ub, Z[:, n], X[:, n], a_l[:, n], a_r[:, n])
                  for n in range(Z.shape[1])], axis=1)  # (B, N, 3)
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    m = rule.total_mass[:, None]
    np.testing.assert_allclose(cx, (rule.base_x + ux) / m, rtol=0, atol=1e-13)
    np.testing.assert_allclose(cy, (rule.base_y + uy) / m, rtol=0, atol=1e-13)
    np.testing.assert_allclose(cz, (rule.base_z[:, None] + uz) / m, rtol=0, atol=1e-13)


def test_the_thread_count_comes_from_the_environment_or_every_core(caplog):
    import os

    from runner_usd.model import kernels

    cores = os.cpu_count() or 1
    assert kernels.thread_count(None) == cores and kernels.thread_count("3") == 3
    for bad in ("abc", "0", "-2"):
        with caplog.at_level("WARNING"):
            assert kernels.thread_count(bad) == cores
        assert "RUNNER_USD_THREADS" in caplog.text and "allowed" in caplog.text
    # a batch is the same whatever the split
    assert [(s.start, s.stop) for s in kernels.chunks(10)] == [(0, 10)]
    parts = kernels.chunks(1000)
    assert parts[0].start == 0 and parts[-1].stop == 1000
    assert all(a.stop == b.start for a, b in zip(parts, parts[1:], strict=False))



_DIGEST = """
import hashlib, sys
import numpy as np
from runner_usd.bench.model import population
from runner_usd.fitness import evaluate
from runner_usd.model import simulate
X = population(600, seed=4)
sim, sc = simulate(X), evaluate(X)
h = hashlib.sha256()
for a in (sim.Z, sim.X, sim.angles, sim.cm, sim.node_acc, sc.eval, sc.effort):
    h.update(np.ascontiguousarray(a).tobytes())
print(h.hexdigest())
"""


def test_one_thread_and_every_core_give_the_same_bits():
    # Blocks of a batch and slices of a block run on threads (kernels.each, kernels.parallel);
    # a run on one thread must give the very same arrays and scores.
    import os
    import subprocess
    import sys

    def digest(threads):
        env = dict(os.environ, RUNNER_USD_THREADS=str(threads))
        r = subprocess.run([sys.executable, "-c", _DIGEST], env=env, capture_output=True,
                           text=True, check=True)
        return r.stdout.strip()

    one, many = digest(1), digest(max(2, os.cpu_count() or 1))
    assert len(one) == 64 and one == many


def test_the_effort_sum_is_the_numpy_sum_of_eq14(paper_model):
    # fitness.angular_effort's ∫ Σ I θ̈² dt (kernels.effort_sum) against the numpy formula it
    # replaced: the same terms, summed node by node (numpy's pairwise sum rounds differently).
    from runner_usd import fitness
    from runner_usd.model import kernels, simulate

    sim = simulate(population(300, seed=7), grids=False)
    P, M, stance = fitness.phase_views(sim)
    B, K, _ = sim.node_acc.shape
    acc = sim.node_acc.reshape(B, K, P, M)
    dt = sim.node_dt.reshape(B, P, M)
    actuated = np.ones((K, P), dtype=bool)
    for p in np.flatnonzero(stance):
        leg = (p // 2) % 2
        actuated[2 * leg:2 * leg + 2, p] = False
    per_node = np.zeros((B, P, M))
    for k in range(K):
        per_node += sim.inertia[:, k, None, None] * actuated[k][None, :, None] * acc[:, k] ** 2
    reference = np.sum((per_node * dt).reshape(B, -1), axis=1)
    work = np.empty(B)
    kernels.effort_sum(np.ascontiguousarray(acc), sim.inertia, actuated.astype(np.float64),
                       np.ascontiguousarray(dt), work)
    ok = sim.feasible
    assert ok.sum() > 250
    np.testing.assert_allclose(work[ok], reference[ok], rtol=1e-13, atol=0)
    # and it is what E_θ is made of
    from runner_usd import genes as G
    from runner_usd.constants import STANDARD_GRAVITY

    g = sim.genes
    unit = (fitness.EFFORT_SCALE * g[:, G.INDEX["mass"]] * g[:, G.INDEX["speed"]]
            * STANDARD_GRAVITY / g[:, G.INDEX["leg_length"]])
    np.testing.assert_allclose(fitness.angular_effort(sim)[ok], (work / sim.distance / unit)[ok],
                               rtol=1e-15)


def steady_numpy(l, xdot, kappa, m, theta0, h, grid=24, iters=24, cop=0.0, push=0.0,
                 ramp=1.0, start=0.0):
    """hopper.steady_touchdown_velocity as batched numpy (the model's before it was compiled):
    the whole grid of candidates through hopper.step_map, then Illinois regula falsi on the
    first sign change, and on the next where that one closes on a jump (|f| > FIX_TOL)."""
    l, xdot, kappa, m, theta0 = (np.asarray(a, dtype=np.float64) for a in
                                 (l, xdot, kappa, m, theta0))
    cop, push, ramp, start = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64)
                                                   for a in (cop, push, ramp, start)), l)[:4]
    vmax = 3.0 * np.sqrt(2 * -GRAVITY * l) + 1.0
    cand = -(np.geomspace(0.01, 1.0, grid)[None, :] * vmax[:, None])
    P = [a[:, None] for a in (l, xdot, kappa, m, theta0)]
    vn, reason = hopper.step_map(*P, cand, h, cop[:, None], push[:, None], ramp[:, None],
                                 start[:, None])
    f = vn - cand
    sign_change = (f[:, :-1] * f[:, 1:] <= 0) & np.isfinite(f[:, :-1]) & np.isfinite(f[:, 1:])
    rows = np.arange(len(l))
    c_out = np.full(len(l), np.nan)
    found = np.zeros(len(l), dtype=bool)
    while True:
        has = sign_change.any(axis=1) & ~found
        if not has.any():
            break
        first = np.argmax(sign_change, axis=1)
        a, b = cand[rows, first], cand[rows, first + 1]
        fa, fb = np.where(has, f[rows, first], -1.0), np.where(has, f[rows, first + 1], 1.0)
        side = np.zeros(len(l))
        c = 0.5 * (a + b)
        fcs = np.zeros(len(l))
        todo = np.flatnonzero(has)
        for _ in range(iters):
            if not len(todo):
                break
            at, bt, fat, fbt, st = a[todo], b[todo], fa[todo], fb[todo], side[todo]
            den = fbt - fat
            ct = np.where(den != 0, (at * fbt - bt * fat) / np.where(den != 0, den, 1.0),
                          0.5 * (at + bt))
            vc, _ = hopper.step_map(l[todo], xdot[todo], kappa[todo], m[todo], theta0[todo], ct,
                                    h, cop[todo], push[todo], ramp[todo], start[todo])
            fc = np.nan_to_num(vc - ct)
            right = fc * fbt > 0
            left = ~right & (fc * fat > 0)
            exact = ~right & ~left
            fat = np.where(right & (st == -1), fat / 2, fat)
            fbt = np.where(left & (st == 1), fbt / 2, fbt)
            bt, fbt = np.where(right, ct, bt), np.where(right, fc, fbt)
            at, fat = np.where(left, ct, at), np.where(left, fc, fat)
            at, bt = np.where(exact, ct, at), np.where(exact, ct, bt)
            fat, fbt = np.where(exact, 0.0, fat), np.where(exact, 0.0, fbt)
            a[todo], b[todo], fa[todo], fb[todo], c[todo], fcs[todo] = at, bt, fat, fbt, ct, fc
            side[todo] = np.where(right, -1.0, np.where(left, 1.0, st))
            todo = todo[np.abs(bt - at) > hopper.REL_TOL * np.abs(ct)]
        ok = has & (np.abs(fcs) <= hopper.FIX_TOL)
        c_out[ok], found[ok] = c[ok], True
        jump = np.flatnonzero(has & ~ok)  # closed on a jump: that sign change is passed over
        sign_change[jump, first[jump]] = False
    fail = np.where((reason != REASON_OK).all(axis=1), reason[:, 0], hopper.REASON_NO_CYCLE)
    return c_out, np.where(found, REASON_OK, fail)


@pytest.mark.parametrize("model", variant.NAMES, indirect=True)  # natural and paper
def test_the_compiled_steady_search_is_the_batched_numpy_scan_bit_for_bit(model):
    # the compiled search stops each gene's scan at its first sign change that holds a fixed
    # point; the numbers must be those of the scan over the whole grid, failures and their
    # reasons included
    g = _genes(256)
    l, xdot, kappa, m, th = (g[:, i] for i in (0, 1, 2, 4, 3))
    rolling = foot.stance_foot(l)
    new = hopper.steady_touchdown_velocity(l, xdot, kappa, m, th, DEFAULT_H, **rolling)
    old = steady_numpy(l, xdot, kappa, m, th, DEFAULT_H, **rolling)
    np.testing.assert_array_equal(new[0], old[0])
    np.testing.assert_array_equal(new[1], old[1])
    assert {0, hopper.REASON_NO_CYCLE} <= set(new[1].tolist())  # steady and no cycle both seen


@pytest.mark.parametrize("model", variant.NAMES, indirect=True)  # natural and paper
def test_the_mirrored_second_step_scores_as_the_computed_one_to_its_tolerance(model, monkeypatch):
    # A steady cycle's second step's phase nodes are its first step's with the legs exchanged
    # (simulate._mirrored); computed apart they differ by rounding only. Same flags, scores
    # within MIRROR_RTOL (measured: < 2e-12 relative on 4,096 genes near and far from the
    # default, both models), and the grid series that do not read the nodes are unchanged.
    sim_module = importlib.import_module("runner_usd.model.simulate")
    g = _genes(128)
    mirrored = evaluate(g)
    monkeypatch.setattr(sim_module, "MIRROR_NODES", False)
    computed = evaluate(g)
    np.testing.assert_array_equal(mirrored.feasible, computed.feasible)
    np.testing.assert_array_equal(mirrored.reason, computed.reason)
    ok = mirrored.feasible
    assert ok.sum() > 20
    for k in ("eval", "gamma", "effort", "angular", "metabolic"):
        np.testing.assert_allclose(getattr(mirrored, k)[ok], getattr(computed, k)[ok],
                                   rtol=sim_module.MIRROR_RTOL, atol=0, err_msg=k)
    a = simulate(g[:32])
    monkeypatch.setattr(sim_module, "MIRROR_NODES", True)
    b = simulate(g[:32])
    np.testing.assert_array_equal(a.angles, b.angles)
    np.testing.assert_allclose(a.node_acc, b.node_acc, rtol=1e-9, atol=1e-6)


# --- the kernels' branch-free trigonometry (kernels.sincos, atan2, acos) --------------------

def _ulps(got, ref):
    """max |got − ref| in units of the last place of ``ref`` (ref in extended precision)."""
    scale = np.spacing(np.abs(ref.astype(np.float64))).astype(np.longdouble)
    return float(np.max(np.abs(got.astype(np.longdouble) - ref) / scale))


@pytest.mark.skipif(np.finfo(np.longdouble).eps > 1e-18, reason="needs x87 extended precision")
def test_the_branch_free_trigonometry_is_within_its_ulps_of_the_exact_values():
    import numba

    from runner_usd.model import kernels

    @numba.njit
    def sc(x, s, c):  # a loop over lanes, as the kernels' (vectorised)
        for i in range(len(x)):
            s[i], c[i] = kernels.sincos(x[i])

    @numba.njit
    def at(y, x, out):
        for i in range(len(x)):
            out[i] = kernels.atan2(y[i], x[i])

    @numba.njit
    def ac(c, out):
        for i in range(len(c)):
            out[i] = kernels.acos(c[i])

    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-30, 30, 200_000), rng.uniform(-1e-3, 1e-3, 1000),
                        [0.0, -0.0, np.pi / 2, -np.pi, 1e-300, 5e-324]])
    s, c = np.empty_like(x), np.empty_like(x)
    sc(x, s, c)
    X = x.astype(np.longdouble)
    assert _ulps(s, np.sin(X)) <= 1.6 and _ulps(c, np.cos(X)) <= 1.6
    y, xx = rng.standard_normal(200_000), rng.standard_normal(200_000)
    xx[:100], y[100:200], xx[200:300] = 0.0, 0.0, -np.abs(xx[200:300])
    a = np.empty_like(y)
    at(y, xx, a)
    assert _ulps(a, np.arctan2(y.astype(np.longdouble), xx.astype(np.longdouble))) <= 1.6
    cs = np.concatenate([rng.uniform(-1, 1, 200_000), [-1.0, 1.0, 0.0, 1 - 2**-52, -1 + 2**-53]])
    a = np.empty_like(cs)
    ac(cs, a)
    assert _ulps(a, np.arccos(cs.astype(np.longdouble))) <= 2.2
    # the edges exactly: the quadrants, signed zeros, atan2(0, 0) = 0
    a = np.empty(6)
    at(np.array([0.0, -0.0, 0.0, 1.0, -1.0, 0.0]), np.array([1.0, 1.0, 0.0, 0.0, 0.0, -1.0]), a)
    assert a.tolist() == [0.0, -0.0, 0.0, np.pi / 2, -np.pi / 2, np.pi]
    assert np.signbit(a[1])
    # a lane gives the bits of the scalar code wherever it sits in a vector
    one = np.empty(1), np.empty(1)
    for i in (0, 1, 2, 3, 5, 17):
        sc(x[i:i + 1], *one)
        assert one[0][0] == s[i] and one[1][0] == c[i]


@pytest.fixture(scope="module")
def libm_kernels():
    """runner_usd.model.kernels compiled apart (uncached) with the C library's sin, cos, atan2
    and acos in place of the branch-free polynomials: the formulation before them (its scores
    are main's bit for bit; only the trigonometry differs)."""
    import importlib.util

    import numba
    from numba.core.caching import NullCache
    from numba.core.registry import CPUDispatcher

    from runner_usd.model import kernels

    spec = importlib.util.spec_from_file_location("runner_usd_kernels_libm", kernels.__file__)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)

    @numba.njit(inline="always")
    def sincos(x):
        return np.sin(x), np.cos(x)

    @numba.njit(inline="always")
    def atan2(y, x):
        return np.arctan2(y, x)

    @numba.njit(inline="always")
    def acos(c):
        return np.arccos(c)

    mod.sincos, mod.atan2, mod.acos = sincos, atan2, acos
    for v in vars(mod).values():
        if isinstance(v, CPUDispatcher):
            v._cache = NullCache()  # compiled here, never from (or into) the module's cache
    return mod


def _use_kernels(monkeypatch, mod):
    for name in ("runner_usd.model.simulate", "runner_usd.model.balance",
                 "runner_usd.model.steps", "runner_usd.model.hopper", "runner_usd.fitness"):
        m = importlib.import_module(name)
        if hasattr(m, "kernels"):
            monkeypatch.setattr(m, "kernels", mod)


@pytest.mark.parametrize("model", variant.NAMES, indirect=True)  # natural and paper
def test_the_polynomial_trigonometry_scores_as_the_c_librarys_to_its_tolerance(
        model, monkeypatch, libm_kernels):
    # The same flags on 4,096 genes near the default and far from it, the scores within
    # kernels.TRIG_RTOL (measured: 9e-13 relative at most, E_θ; γ 7e-14), the trunk's and the
    # legs' grid series within 1e-13 rad.
    from runner_usd.model import kernels

    g = _genes(2048)
    new, sim_new = evaluate(g), simulate(g[:256])
    _use_kernels(monkeypatch, libm_kernels)
    old, sim_old = evaluate(g), simulate(g[:256])
    np.testing.assert_array_equal(new.feasible, old.feasible)
    np.testing.assert_array_equal(new.reason, old.reason)
    ok = new.feasible
    assert 1000 < ok.sum() < len(g)
    for k in ("eval", "gamma", "effort", "angular", "metabolic"):
        np.testing.assert_allclose(getattr(new, k)[ok], getattr(old, k)[ok],
                                   rtol=kernels.TRIG_RTOL, atol=0, err_msg=k)
    for k in ("angles", "Z", "X", "cm"):
        np.testing.assert_allclose(getattr(sim_new, k), getattr(sim_old, k), rtol=0, atol=1e-13,
                                   err_msg=k)


def test_a_short_evolution_returns_the_same_gene_with_either_trigonometry(monkeypatch,
                                                                           libm_kernels):
    from runner_usd.evolve import EvolveSpec, evolve

    spec = EvolveSpec(speed=4.0, population=48, generations=8)
    new = evolve(spec, seed=1, progress=False)
    _use_kernels(monkeypatch, libm_kernels)
    old = evolve(spec, seed=1, progress=False)
    np.testing.assert_array_equal(new.gene, old.gene)
    assert new.scores["eval"] == pytest.approx(old.scores["eval"], rel=1e-11)
