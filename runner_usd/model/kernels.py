"""Compiled inner loops of the model (numba), for the recurrences that numpy cannot batch.

A recurrence over time (the balance rule's eq 12) runs as a Python loop of (B,)-vector numpy
operations: about a dozen temporaries and a dozen interpreter round trips per time step, for
every step of every cycle. Compiled, the same arithmetic runs in one pass with no temporaries.
Each kernel here is written operation for operation as the numpy code it replaced (same order,
same functions, no ``fastmath``): on 4096 genes the whole model's output was the numpy code's
to the last bit, and it is deterministic; ``tests/test_model.py`` checks the balance rule
against eq 10–13 as printed. Kernels take plain arrays and know nothing of the model's
objects; the modules that own the equations call them.

numba compiles each kernel on its first call in a process and caches the machine code beside
this module (``cache=True``), so later processes load it.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["balance_run", "stance", "quintic"]


@numba.njit(cache=True, nogil=True)
def balance_run(A1, A2, Px, Pz, cx, cy, cz, whx, why, Q, n_end, running, s0, keep, Zt, Xt,
                arm_balance, neck):  # pragma: no cover - compiled
    """Eq 10–13 over a time grid: :meth:`runner_usd.model.balance.Rule.run`'s loop.

    Parameters
    ----------
    A1, A2, Px, Pz : (N+1, B) float64
        The grid terms of :meth:`~runner_usd.model.balance.Rule.fill`, time-major.
    cx, cy, cz, whx, why, Q : (B,) float64
        The upper body's constant moments and the gain of eq 13 over the total mass.
    n_end : (B,) int64
        Each individual's last grid point, non-increasing.
    running : (N+1,) int64
        How many individuals are still running at each step (a prefix of the batch).
    s0 : (B, 6) float64
        (Z_0, Z_-1, Z_-2, X_0, X_-1, X_-2), rad.
    keep : bool
        Write the trunk angles at every grid point into ``Zt``, ``Xt`` (N+1, B), held past
        each individual's end.
    arm_balance, neck : float
        :data:`~runner_usd.model.balance.ARM_BALANCE`,
        :data:`~runner_usd.model.balance.NECK_COMPENSATION`.

    Returns
    -------
    (B, 6) float64
        The state at ``n_end``, in the layout of ``s0``.
    """
    N1, B = A1.shape[0], len(n_end)
    z = s0[:, 0].copy()
    x = s0[:, 3].copy()
    d1 = s0[:, 0] - s0[:, 1]
    d2 = s0[:, 1] - s0[:, 2]
    e1 = s0[:, 3] - s0[:, 4]
    e2 = s0[:, 4] - s0[:, 5]
    n_run = n_end[0] if B else 0
    for n in range(n_run):  # time outside, individuals inside: rows are contiguous
        for i in range(running[n]):
            zi, xi = z[i], x[i]
            if keep:
                Zt[n, i] = zi
                Xt[n, i] = xi
            # eq 10: the upper body's Σ m·p in the trunk frame; arms and head turn with Z
            bz = arm_balance * zi
            cb, sb = np.cos(bz), np.sin(bz)
            hz = neck * zi
            ch, sh = np.cos(hz), np.sin(hz)
            a1, a2 = A1[n, i], A2[n, i]
            ux = cx[i] + cb * a1 - sb * a2 + whx[i] * ch - why[i] * sh
            uy = cy[i] + cb * a2 + sb * a1 + whx[i] * sh + why[i] * ch
            # trunk frame -> world: roll X about x, then lean (−Z about z)
            cr, sr = np.cos(xi), np.sin(xi)
            y_r = uy * cr - cz[i] * sr
            z_r = uy * sr + cz[i] * cr
            u_x = ux * np.cos(zi) + y_r * np.sin(zi)
            # eq 11–13 and eq 12 as printed, in backward differences (balance.Rule.run)
            step_z = d1[i] - 0.5 * d2[i] + (Px[n, i] - Q[i] * u_x)
            step_x = e1[i] - 0.5 * e2[i] + (Pz[n, i] - Q[i] * z_r)
            d2[i] = d1[i]
            d1[i] = step_z
            z[i] = zi + step_z
            e2[i] = e1[i]
            e1[i] = step_x
            x[i] = xi + step_x
    if keep:
        for i in range(B):
            for n in range(n_end[i], N1):
                Zt[n, i] = z[i]
                Xt[n, i] = x[i]
    out = np.empty((B, 6))
    for i in range(B):
        z1 = z[i] - d1[i]
        out[i, 0], out[i, 1], out[i, 2] = z[i], z1, z1 - d2[i]
        out[i, 3], out[i, 4], out[i, 5] = x[i], x[i] - e1[i], x[i] - e1[i] - e2[i]
    return out


@numba.njit(cache=True, nogil=True)
def quintic(f, h, y0, v0, a0, y1, v1, a1):  # pragma: no cover - compiled
    """:func:`runner_usd.model.hopper.quintic`: the quintic Hermite through two samples, for
    scalars or arrays (numba fuses the array expression into one loop)."""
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


@numba.njit(cache=True, nogil=True)
def stance(l, xdot, k_over_m, theta0, v_td, h, max_steps, gravity,
           keep):  # pragma: no cover - compiled
    """Eq 2 from touchdown to takeoff: :func:`runner_usd.model.hopper.stance`'s loop.

    Parameters
    ----------
    l, xdot, k_over_m, theta0, v_td : (N,) float64
        Leg length (m), speed (m/s), κ/m (1/s²), landing angle (rad), touchdown velocity (m/s).
    h : float
        Integration step, s.
    max_steps : int
        The loop bound (the hip passes the foot and the leg lengthens past l by then).
    gravity : float
        Signed g, m/s².
    keep : bool
        Return the heights at every sample.

    Returns
    -------
    reason : (N,) int64
        0, or 1 where the hip reached the ground.
    takeoff : (N, 4) float64
        Duration (s), height y (m), vertical velocity (m/s) and x (m) at takeoff.
    n : (N,) int64
        The last compressed sample (0 where there is none).
    samples : (N, K) float64
        With ``keep``: the heights y₋₁, y₀, … of the whole batch's loop (which runs until its
        last individual takes off, every individual's recursion to that end); else (N, 0).
    """
    N = len(l)
    reason = np.zeros(N, dtype=np.int64)
    takeoff = np.empty((N, 4))
    n_out = np.zeros(N, dtype=np.int64)
    last_k = -1  # the batch's loop: the iteration at which its last individual stopped
    for i in range(N):  # each individual's recursion, as far as it runs
        x0 = -l[i] * np.sin(theta0[i])
        y_cur = l[i] * np.cos(theta0[i])
        y_prev = y_cur - v_td[i] * h
        y_prev2 = y_prev
        d_prev = l[i]
        n, y_nm1, y_n, y_n1, y_n2, d_n, d_n1 = -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        running = True
        stop = max_steps - 1
        for k in range(max_steps):
            x = x0 + xdot[i] * (k * h)
            d = np.sqrt(x * x + y_cur * y_cur)
            cos_t = y_cur / max(d, 1e-12)
            push = max(l[i] - d, 0.0)
            y_next = gravity * h * h + k_over_m[i] * push * h * h * cos_t + 2 * y_cur - y_prev
            if k > 0:
                if d > l[i]:
                    n, y_nm1, y_n, y_n1, y_n2 = k - 1, y_prev2, y_prev, y_cur, y_next
                    d_n, d_n1 = d_prev, d
                    running = False
                elif y_cur <= 0:
                    reason[i] = 1
                    running = False
            y_prev2, y_prev, y_cur = y_prev, y_cur, y_next
            d_prev = d
            if not running:
                stop = k
                break
        if running:  # the loop bound guarantees a crossing: anything still running is degenerate
            reason[i] = 1
        last_k = max(last_k, stop)
        # the crossing d = l on the quintic through samples n, n+1: a linear guess, then Newton
        v_n = (y_n1 - y_nm1) / (2 * h)
        v_n1 = (y_n2 - y_n) / (2 * h)
        a_n = (y_n1 - 2 * y_n + y_nm1) / (h * h)
        a_n1 = (y_n2 - 2 * y_n1 + y_n) / (h * h)
        n_safe = max(n, 0)
        f = min(max((l[i] - d_n) / max(d_n1 - d_n, 1e-15), 0.0), 1.0)
        for _ in range(3):
            y_f, vy_f = quintic(f, h, y_n, v_n, a_n, y_n1, v_n1, a_n1)
            x_f = x0 + xdot[i] * ((n_safe + f) * h)
            d_f = np.sqrt(x_f * x_f + y_f * y_f)
            slope = (x_f * xdot[i] + y_f * vy_f) / max(d_f, 1e-12) * h
            f = min(max(f - (d_f - l[i]) / (slope if abs(slope) > 1e-12 else 1e-12), 0.0), 1.0)
        duration = (n_safe + f) * h
        y_to, v_to = quintic(f, h, y_n, v_n, a_n, y_n1, v_n1, a_n1)
        takeoff[i, 0], takeoff[i, 1], takeoff[i, 2] = duration, y_to, v_to
        takeoff[i, 3] = x0 + xdot[i] * duration
        n_out[i] = n_safe
    K = last_k + 3 if keep else 0
    samples = np.empty((N, K))
    for i in range(N if keep else 0):  # the heights over the batch's loop
        x0 = -l[i] * np.sin(theta0[i])
        y_cur = l[i] * np.cos(theta0[i])
        y_prev = y_cur - v_td[i] * h
        samples[i, 0], samples[i, 1] = y_prev, y_cur
        for k in range(K - 2):
            x = x0 + xdot[i] * (k * h)
            d = np.sqrt(x * x + y_cur * y_cur)
            cos_t = y_cur / max(d, 1e-12)
            push = max(l[i] - d, 0.0)
            y_next = gravity * h * h + k_over_m[i] * push * h * h * cos_t + 2 * y_cur - y_prev
            y_prev, y_cur = y_cur, y_next
            samples[i, k + 2] = y_cur
    return reason, takeoff, n_out, samples
