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

__all__ = ["balance_run"]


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
