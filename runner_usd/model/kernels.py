"""Compiled inner loops of the model (numba), for the recurrences that numpy cannot batch.

A recurrence over time (the balance rule's eq 12) runs as a Python loop of (B,)-vector numpy
operations: about a dozen temporaries and a dozen interpreter round trips per time step, for
every step of every cycle. Compiled, the same arithmetic runs in one pass with no temporaries.
Each kernel here is written operation for operation as a numpy formulation (same order, same
formulas, no ``fastmath``), and is deterministic. ``tests/test_kernels.py`` keeps that numpy
code as the reference: the stance, the steady touchdown velocity's search and the phase-node
and grid accelerations match it bit for bit; the leg kinematics to 1e-12 (the kernels' own
branch-free ``sin``, ``cos``, ``atan2`` and ``acos``, :func:`sincos`, differ from numpy's by an
ulp or two; in stance the kernel takes sin φ and cos φ from the leg's vector where the
reference takes them of φ, and leg lengths by a square root where it calls ``hypot``); the
centre of mass matches eq 10 in numpy (``balance.upper_moment``) to 1e-13, and the balance
rule eq 10–13 as printed (``tests/test_model.py``; the lean's sine and cosine come from the
arms' half angle, 2 ulp).
Kernels take plain arrays and know nothing of the model's objects; the modules that own the
equations call them.

The loops over individuals or grid points of the balance rule (:func:`balance_run`, over
individuals at each time step), eq 5's angles (:func:`leg_grid`), the legs on the grid and at
the phase nodes (:func:`leg_points`, a span of one step's stance or flight at a time), the CM
(:func:`balance_cm`) and the balance grid (:func:`balance_fill`) compile to SIMD lanes: no
calls (the trigonometry is :func:`sincos`, :func:`atan2`, :func:`acos`, the square root
:func:`sqrt`, min and max of two floats :func:`_min`, :func:`_max`), no branches (selects),
unit strides, unsigned indices where a loop starts past 0 (no wraparound selects), few enough
arrays for LLVM's alias checks, and ``error_model="numpy"`` where they divide (no
zero-division check; every divisor there is guarded positive). No fused
multiply-adds (no ``fastmath``), so a lane's bits are the scalar code's: the results do not
depend on the batch, its split or a gene's place in it. With the C library's trigonometry in
place of the polynomials the model's scores and series are bit for bit those of the libm
formulation (the test of :data:`TRIG_RTOL` keeps it); with them they move by less than
:data:`TRIG_RTOL`.

numba compiles each kernel on its first call in a process and caches the machine code beside
this module (``cache=True``), so later processes load it.
"""

from __future__ import annotations

import logging
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

__all__ = ["balance_run", "stance", "stance_samples", "steady_search", "quintic", "legs_at",
           "leg_grid", "leg_points",
           "phase_acc", "grid_acc_at", "balance_cm", "put_rows", "effort_sum",
           "effort_sum_folded", "THREADS",
           "thread_count",
           "chunks", "parallel", "each"]

# Threads that share a batch: the kernels release the GIL and every individual is computed on
# its own, so a batch split over threads gives the same numbers as one thread. RUNNER_USD_THREADS
# sets it (the farm's worker processes take their share of the cores); unset: every core.


def thread_count(value: str | None) -> int:
    """RUNNER_USD_THREADS read: a whole number ≥ 1, else every core (with one warning line)."""
    cores = os.cpu_count() or 1
    if not value:
        return cores
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        logging.getLogger(__name__).warning(
            "RUNNER_USD_THREADS = %r is not allowed; allowed: a whole number >= 1 (using %d)",
            value, cores)
        return cores
    return n


THREADS = thread_count(os.environ.get("RUNNER_USD_THREADS"))
_MIN_CHUNK = 64  # individuals: below this a thread costs more than it saves
_pool: list = []
_block_pool: list = []
_in_block = threading.local()  # set in the threads of :func:`each`


def chunks(n: int) -> list[slice]:
    """Contiguous slices of ``n`` individuals, one per thread (one when n is small, or when
    called from a thread of :func:`each`, which already keeps the cores busy)."""
    if getattr(_in_block, "on", False):
        return [slice(0, n)]
    k = max(1, min(THREADS, n // _MIN_CHUNK))
    edges = [n * i // k for i in range(k + 1)]  # (a linspace costs more than the split saves)
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def parallel(fn, parts) -> list:
    """``[fn(part) for part in parts]``, the parts on threads when there are several."""
    if len(parts) <= 1:
        return [fn(p) for p in parts]
    if not _pool:
        _pool.append(ThreadPoolExecutor(max_workers=THREADS, thread_name_prefix="runner-model"))
    return list(_pool[0].map(fn, parts))


def each(fn, items) -> list:
    """``[fn(item) for item in items]`` with the items on threads, each running its kernels on
    one thread (:func:`chunks`): for independent blocks of a batch whose work mixes kernels with
    numpy, so that one block's numpy overlaps another's kernels. The items must write disjoint
    places; the results are those of the plain loop."""
    items = list(items)
    if THREADS <= 1 or len(items) <= 1:
        return [fn(i) for i in items]
    if not _block_pool:
        _block_pool.append(ThreadPoolExecutor(max_workers=THREADS,
                                              thread_name_prefix="runner-block"))

    def run(item):
        _in_block.on = True
        try:
            return fn(item)
        finally:
            _in_block.on = False

    return list(_block_pool[0].map(run, items))



# Trigonometry of the per-step loops, branch-free, so that a loop over individuals compiles to
# SIMD lanes (a libm call per element stops LLVM's vectoriser: the balance rule's eq 12 spent
# most of its time in six such calls per step, the legs in atan2 and acos). Each function is a
# fixed sequence of IEEE operations and selects (no fused multiply-add: numba contracts nothing
# without fastmath), so a lane gives the bits of the scalar code whatever its place in a vector
# or batch. Accuracy (tests/test_kernels.py, against extended precision): sin and cos 1.5 ulp
# (|x| ≤ 30), atan2 1.5 ulp, acos 2.1 ulp; the C library's are 0.5 ulp. The model's scores move
# by TRIG_RTOL at most (tests/test_kernels.py: against the libm formulation kept there).
TRIG_RTOL = 1e-11  # relative, the scores' change from the polynomial trigonometry

_INV_PIO2 = 6.36619772367581382433e-01
# π/2 in three parts of 33 bits (fdlibm's pio2_1, pio2_2, pio2_3: k·part is exact for
# |k| < 2²⁰) and the rest (pio2_3t), so that r keeps its bits near a zero of sin or cos too
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e+00, 6.07710050630396597660e-11, \
    2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32
# fdlibm's __kernel_sin and __kernel_cos minimax coefficients on [−π/4, π/4]
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, \
    -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, \
    1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, \
    2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, \
    -1.13596475577881948265e-11
# Cephes atan: the reduction's thresholds, tan(3π/8), and its rational P(z)/Q(z), z = t²
_T3P8, _MOREBITS = 2.41421356237309504880, 6.123233995736765886130e-17
_P0, _P1, _P2, _P3, _P4 = (-8.750608600031904122785e-01, -1.615753718733365076637e+01,
                           -7.500855792314704667340e+01, -1.228866684490136173410e+02,
                           -6.485021904942025371773e+01)
_Q0, _Q1, _Q2, _Q3, _Q4 = (2.485846490142306297962e+01, 1.650270098316988542046e+02,
                           4.328810604912902668951e+02, 4.853903996359136964868e+02,
                           1.945506571482613964425e+02)
_PI_HI, _PI_LO = 3.14159265358979311600e+00, 1.22464679914735317720e-16
_PIO2, _PIO4 = 1.57079632679489661923, 0.785398163397448309616


@intrinsic
def sqrt(typingctx, x):  # pragma: no cover - compiled
    """√x for a float64 as LLVM's ``llvm.sqrt`` (the processor's correctly rounded square root,
    the bits of ``np.sqrt``), which the vectoriser takes into SIMD lanes; numba's ``np.sqrt``
    calls the C library's ``sqrt``, a call that stops it."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):
        fn = builder.module.declare_intrinsic("llvm.sqrt", [ir.DoubleType()])
        return builder.call(fn, [args[0]])

    return types.float64(types.float64), codegen


@numba.njit(cache=True, nogil=True, inline="always")
def sincos(x):  # pragma: no cover - compiled
    """(sin x, cos x), 1.5 ulp for |x| < 2²⁰·π/2, branch-free (see :data:`TRIG_RTOL`).

    x = k·π/2 + r, |r| ≤ π/4 (Cody–Waite, four parts), fdlibm's kernels on r, and the
    quadrant k mod 4 by selects."""
    k = np.floor(x * _INV_PIO2 + 0.5)
    r = (((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3) - k * _PIO2_3T
    z = r * r
    s = r + (r * z) * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz)
             + (z * z) * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    q = k - 4.0 * np.floor(k * 0.25)  # 0, 1, 2, 3
    odd = (q == 1.0) | (q == 3.0)
    sn = c if odd else s
    cs = s if odd else c
    sn = -sn if q >= 2.0 else sn
    cs = -cs if (q == 1.0) | (q == 2.0) else cs
    return sn, cs


@numba.njit(cache=True, nogil=True, inline="always")
def atan2(y, x):  # pragma: no cover - compiled
    """atan2(y, x) in (−π, π], 1.5 ulp, branch-free (Cephes' atan on the ratio's reduced form,
    with one division for the reduction; atan2(±0, x ≥ 0) = ±0, atan2(0, 0) = 0)."""
    ay, ax = abs(y), abs(x)
    big = ay > _T3P8 * ax
    mid = ay > 0.66 * ax
    num = -ax if big else (ay - ax if mid else ay)
    den = ay if big else (ay + ax if mid else ax)
    t = num / (den if den > 0.0 else 1.0)
    base = _PIO2 if big else (_PIO4 if mid else 0.0)
    extra = _MOREBITS if big else (0.5 * _MOREBITS if mid else 0.0)
    z = t * t
    p = (z * ((((_P0 * z + _P1) * z + _P2) * z + _P3) * z + _P4)
         / (((((z + _Q0) * z + _Q1) * z + _Q2) * z + _Q3) * z + _Q4))
    a = base + ((t * p + t) + extra)
    a = (_PI_HI - a) + _PI_LO if x < 0.0 else a
    return np.copysign(a, y)  # the sign of y, a zero's too (as the C library's)


@numba.njit(cache=True, nogil=True, inline="always")
def acos(c):  # pragma: no cover - compiled
    """arccos c for c in [−1, 1], 2.1 ulp: atan2(√((1 − c)(1 + c)), c), branch-free."""
    return atan2(sqrt((1.0 - c) * (1.0 + c)), c)


@numba.njit(cache=True, nogil=True)
def balance_run(A1, A2, Px, Pz, col, cx, cy, cz, whx, why, Q, n_end, running, s0, keep, Zt, Xt,
                arm_balance, neck):  # pragma: no cover - compiled
    """Eq 10–13 over a time grid: :meth:`runner_usd.model.balance.Rule.run`'s loop.

    Parameters
    ----------
    A1, A2, Px, Pz : (N+1, B') float64
        The grid terms of :meth:`~runner_usd.model.balance.Rule.fill`, time-major; this call's
        individuals are the columns ``col`` to ``col + B`` (whole rows are passed, so that the
        compiled loop sees unit strides and runs in SIMD lanes).
    col : int
    cx, cy, cz, whx, why, Q : (B,) float64
        The upper body's constant moments and the gain of eq 13 over the total mass.
    n_end : (B,) int64
        Each individual's last grid point, non-increasing.
    running : (N+1,) int64
        How many individuals are still running at each step (a prefix of the batch).
    s0 : (B, 6) float64
        (Z_0, Z_-1, Z_-2, X_0, X_-1, X_-2), rad.
    keep : bool
        Write the trunk angles at every grid point into ``Zt``, ``Xt`` (N+1, B'), columns
        ``col`` on, held past each individual's end.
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
    half = arm_balance == 0.5  # ARM_BALANCE: the arms turn by half the lean
    for n in range(n_run):  # time outside, individuals inside: rows are contiguous
        if keep:  # apart from the step's loop, which then touches no more arrays (SIMD lanes)
            for i in range(running[n]):
                Zt[n, col + i] = z[i]
                Xt[n, col + i] = x[i]
        for i in range(running[n]):
            zi, xi = z[i], x[i]
            # eq 10: the upper body's Σ m·p in the trunk frame; arms and head turn with Z
            bz = arm_balance * zi
            sb, cb = sincos(bz)
            hz = neck * zi
            sh, ch = sincos(hz)
            a1, a2 = A1[n, col + i], A2[n, col + i]
            ux = cx[i] + cb * a1 - sb * a2 + whx[i] * ch - why[i] * sh
            uy = cy[i] + cb * a2 + sb * a1 + whx[i] * sh + why[i] * ch
            # trunk frame -> world: roll X about x, then lean (−Z about z)
            sr, cr = sincos(xi)
            y_r = uy * cr - cz[i] * sr
            z_r = uy * sr + cz[i] * cr
            if half:  # the lean from the arms' half angle (2 ulp): two of eight sines saved
                c_z, s_z = cb * cb - sb * sb, 2.0 * sb * cb
            else:
                s_z, c_z = sincos(zi)
            u_x = ux * c_z + y_r * s_z
            # eq 11–13 and eq 12 as printed, in backward differences (balance.Rule.run)
            step_z = d1[i] - 0.5 * d2[i] + (Px[n, col + i] - Q[i] * u_x)
            step_x = e1[i] - 0.5 * e2[i] + (Pz[n, col + i] - Q[i] * z_r)
            d2[i] = d1[i]
            d1[i] = step_z
            z[i] = zi + step_z
            e2[i] = e1[i]
            e1[i] = step_x
            x[i] = xi + step_x
    if keep:
        for i in range(B):
            for n in range(n_end[i], N1):
                Zt[n, col + i] = z[i]
                Xt[n, col + i] = x[i]
    out = np.empty((B, 6))
    for i in range(B):
        z1 = z[i] - d1[i]
        out[i, 0], out[i, 1], out[i, 2] = z[i], z1, z1 - d2[i]
        out[i, 3], out[i, 4], out[i, 5] = x[i], x[i] - e1[i], x[i] - e1[i] - e2[i]
    return out


@numba.njit(cache=True, nogil=True)
def put_rows(dst, rows, src):  # pragma: no cover - compiled
    """``dst[rows, :w] = src`` and ``dst[rows, w:] = src[:, -1:]`` for a (b, w) ``src``: a copy,
    as numpy's, without its generic path for scattered rows of strided views (the simulation's
    result arrays are filled a slice of individuals at a time)."""
    b, w = src.shape
    W = dst.shape[1]
    for r in range(b):
        i = rows[r]
        for c in range(w):
            dst[i, c] = src[r, c]
        last = src[r, w - 1]
        for c in range(w, W):
            dst[i, c] = last


@numba.njit(cache=True, nogil=True, inline="always")
def _effort_sum(acc, fold, folded, inertia, actuated, dt, out):  # pragma: no cover - compiled
    """:func:`effort_sum`, and with ``folded`` the hips' θ̈ (angles 0 and 2) scaled by √fold."""
    b, K, P, M = acc.shape
    for i in range(b):
        total = 0.0
        for p in range(P):
            for m in range(M):
                node = 0.0
                for k in range(K):  # a fixed order, as the numpy sum's
                    a = acc[i, k, p, m]
                    if folded and (k == 0 or k == 2):
                        a = a * np.sqrt(fold[i, k // 2, p, m])
                    node += (inertia[i, k] * actuated[k, p]) * (a * a)
                total += node * dt[i, p, m]
        out[i] = total


@numba.njit(cache=True, nogil=True)
def effort_sum(acc, inertia, actuated, dt, out):  # pragma: no cover - compiled
    """∫ Σ_k I_k θ̈_k² dt over the phase nodes: ``runner_usd.fitness.angular_effort``'s sum.

    Parameters
    ----------
    acc : (b, K, P, M) float64
        θ̈ at the nodes, rad/s².
    inertia : (b, K) float64
        kg·m².
    actuated : (K, P) float64
        1 where angle k is scored in phase p, else 0.
    dt : (b, P, M) float64
        The nodes' weights, s.
    out : (b,) float64
        Written, kg·m²/s³·s.
    """
    _effort_sum(acc, acc, False, inertia, actuated, dt, out)


@numba.njit(cache=True, nogil=True)
def effort_sum_folded(acc, fold, inertia, actuated, dt, out):  # pragma: no cover - compiled
    """:func:`effort_sum` with the hips' θ̈ (angles 0 and 2) each times √fold of its leg,
    ``fold`` (b, 2, P, M) (the natural model: the leg's inertia falls as the knee folds): the
    product ``acc[:, (0, 2)] * np.sqrt(fold)`` rounded as numpy's, without a copy of ``acc``."""
    _effort_sum(acc, fold, True, inertia, actuated, dt, out)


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


@numba.njit(cache=True, nogil=True, inline="always")
def _eq2(x, y_cur, y_prev, l, k_over_m, h, gravity):  # pragma: no cover - compiled
    """One step of eq 2: the leg length d and the next height, y_t = g h² + κ(l − d) h² cos θ /
    m + 2 y_{t−h} − y_{t−2h}; the spring only pushes (a leg longer than l is off the ground).
    ``l`` is the rest length at this sample (:func:`_rest`)."""
    d = np.sqrt(x * x + y_cur * y_cur)
    cos_t = y_cur / max(d, 1e-12)
    push = max(l - d, 0.0)
    return d, gravity * h * h + k_over_m * push * h * h * cos_t + 2 * y_cur - y_prev


@numba.njit(cache=True, nogil=True, inline="always")
def _rest(x, x_start, l, push, ramp):  # pragma: no cover - compiled
    """The spring's rest length with the push-off (runner_usd.model.foot): l until the hip
    passes x_start, then a smoothstep to l + push by x = ramp; and its derivative in x.
    ``push`` (m) is the push-off's gain times the leg's peak shortening so far, l − d
    (:func:`_stance_one`)."""
    if push == 0.0 or x <= x_start:
        return l, 0.0
    span = ramp - x_start
    z = min((x - x_start) / span, 1.0)
    if z >= 1.0:
        return l + push, 0.0
    return l + push * (z * z * (3.0 - 2.0 * z)), push * 6.0 * z * (1.0 - z) / span


@numba.njit(cache=True, nogil=True, inline="always")
def _norm(x, y):  # pragma: no cover - compiled
    """√(x² + y²), as eq 2's own leg length (:func:`_eq2`). np.hypot guards against overflow
    and underflow, which lengths of a metre never meet, at about nine times the cost of the
    square root (27 ns against 3 here); the two differ in the last bit at most."""
    return np.sqrt(x * x + y * y)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _toe_pivot(hx, hy, reach, toe_x, toe_y, soft):  # pragma: no cover - compiled
    """runner_usd.model.foot.toe_pivot for scalars, operation for operation: the supporting
    ankle (from its flat place), the foot's pitch and the hip-to-ankle distance."""
    d = _norm(hx, hy)
    r0, delta = (1.0 - soft) * reach, soft * reach
    if not (soft > 0 and hx > 0 and d > r0):
        return 0.0, 0.0, 0.0, d
    r = r0 + delta * np.tanh((d - r0) / delta)
    ex, ey = hx - toe_x, hy - toe_y
    D = max(_norm(ex, ey), 1e-12)
    ex, ey = ex / D, ey / D
    rb2 = toe_x * toe_x + toe_y * toe_y
    rb = np.sqrt(rb2)
    a = min(max((rb2 - r * r + D * D) / (2 * D), -rb), rb)
    hh = np.sqrt(max(rb2 - a * a, 0.0))
    ax = toe_x + a * ex - hh * ey
    ay = toe_y + a * ey + hh * ex
    ux, uy, vx, vy = ax - toe_x, ay - toe_y, -toe_x, -toe_y
    return ax, ay, atan2(ux * vy - uy * vx, ux * vx + uy * vy), r


@numba.njit(cache=True, nogil=True, inline="always")
def _reach(theta_l, thigh, shank):  # pragma: no cover - compiled
    """Hip-to-foot distance for a hip angle θ_l (legs.length_from_hip_angle)."""
    st, ct = sincos(theta_l)
    return thigh * ct + np.sqrt(max(shank * shank - (thigh * st) * (thigh * st), 0.0))


@numba.njit(cache=True, nogil=True, inline="always")
def _stance_one(l, xdot, k_over_m, theta0, v_td, h, max_steps, gravity, cop, push, ramp,
                start):  # pragma: no cover - compiled
    """One individual's eq 2 from touchdown to takeoff: the body of :func:`stance`'s loop.

    Returns
    -------
    reason : int
        0, or 1 where the hip reached the ground.
    duration, y_to, v_to, x_to : float
        At takeoff (s, m, m/s, m from the centre of pressure).
    n : int
        The last compressed sample (0 where there is none).
    stop : int
        The iteration at which it stopped.
    """
    reason = 0
    x0 = -l * np.sin(theta0)
    u = xdot * (1.0 - cop)  # the hip's speed over the centre of pressure
    y_cur = l * np.cos(theta0)
    y_prev = y_cur - v_td * h
    y_prev2 = y_prev
    d_prev = l
    n, y_nm1, y_n, y_n1, y_n2, d_n, d_n1 = -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    r_n, r_n1 = l, l
    running = True
    stop = max_steps - 1
    r_prev = l
    squeeze = 0.0  # the leg's peak shortening so far, l − d, m (< l: the loop bound's cap)
    for k in range(max_steps):
        x = x0 + u * (k * h)
        r, _ = _rest(x, x0 * start, l, push * squeeze, ramp)
        d, y_next = _eq2(x, y_cur, y_prev, r, k_over_m, h, gravity)
        # a running maximum over the samples, with no condition on which count: the push-off,
        # and so the step map, is continuous in the touchdown velocity
        squeeze = max(squeeze, l - d)
        if k > 0:
            if d > r:
                n, y_nm1, y_n, y_n1, y_n2 = k - 1, y_prev2, y_prev, y_cur, y_next
                d_n, d_n1, r_n, r_n1 = d_prev, d, r_prev, r
                running = False
            elif y_cur <= 0:
                reason = 1
                running = False
        y_prev2, y_prev, y_cur = y_prev, y_cur, y_next
        d_prev, r_prev = d, r
        if not running:
            stop = k
            break
    if running:  # the loop bound guarantees a crossing: anything still running is degenerate
        reason = 1
    # the crossing d = rest on the quintic through samples n, n+1: a linear guess, then Newton
    v_n = (y_n1 - y_nm1) / (2 * h)
    v_n1 = (y_n2 - y_n) / (2 * h)
    a_n = (y_n1 - 2 * y_n + y_nm1) / (h * h)
    a_n1 = (y_n2 - 2 * y_n1 + y_n) / (h * h)
    n_safe = max(n, 0)
    f = min(max((r_n - d_n) / max((d_n1 - d_n) - (r_n1 - r_n), 1e-15), 0.0), 1.0)
    for _ in range(3):
        y_f, vy_f = quintic(f, h, y_n, v_n, a_n, y_n1, v_n1, a_n1)
        x_f = x0 + u * ((n_safe + f) * h)
        d_f = np.sqrt(x_f * x_f + y_f * y_f)
        r_f, dr_f = _rest(x_f, x0 * start, l, push * squeeze, ramp)
        slope = ((x_f * u + y_f * vy_f) / max(d_f, 1e-12) - dr_f * u) * h
        f = min(max(f - (d_f - r_f) / (slope if abs(slope) > 1e-12 else 1e-12), 0.0), 1.0)
    duration = (n_safe + f) * h
    y_to, v_to = quintic(f, h, y_n, v_n, a_n, y_n1, v_n1, a_n1)
    return reason, duration, y_to, v_to, x0 + u * duration, n_safe, stop


@numba.njit(cache=True, nogil=True)
def stance(l, xdot, k_over_m, theta0, v_td, h, max_steps, gravity, cop, push, ramp,
           start):  # pragma: no cover - compiled
    """Eq 2 from touchdown to takeoff: :func:`runner_usd.model.hopper.stance`'s loop.

    Parameters
    ----------
    l, xdot, k_over_m, theta0, v_td : (N,) float64
        Leg length (m), speed (m/s), κ/m (1/s²), landing angle (rad), touchdown velocity (m/s).
    h : float
        Integration step, s.
    max_steps : int
        The loop bound (the hip passes the foot and the leg lengthens past its rest by then).
    gravity : float
        Signed g, m/s².
    cop, push, ramp, start : (N,) float64
        The rolling foot (runner_usd.model.foot): the centre of pressure's speed as a share of
        ẋ (1), the push-off's gain (1: the rest length grows by it times the leg's peak
        shortening so far, l − d), the hip's place over the centre of pressure
        where it is complete (m) and where it starts, as a share of the touchdown's (1: at
        touchdown, 0: over the centre of pressure). With cop = push = 0 this is eq 2 as
        printed.

    Returns
    -------
    reason : (N,) int64
        0, or 1 where the hip reached the ground.
    takeoff : (N, 4) float64
        Duration (s), height y (m), vertical velocity (m/s) and x (m, from the centre of
        pressure) at takeoff.
    n : (N,) int64
        The last compressed sample (0 where there is none).
    last_k : int
        The iteration at which the last individual stopped: a batch's loop runs until its
        last individual takes off, so its samples (:func:`stance_samples`) number last_k + 3.
    """
    N = len(l)
    reason = np.zeros(N, dtype=np.int64)
    takeoff = np.empty((N, 4))
    n_out = np.zeros(N, dtype=np.int64)
    last_k = -1  # the batch's loop: the iteration at which its last individual stopped
    for i in range(N):  # each individual's recursion, as far as it runs
        r, dur, y_to, v_to, x_to, n, stop = _stance_one(
            l[i], xdot[i], k_over_m[i], theta0[i], v_td[i], h, max_steps, gravity, cop[i],
            push[i], ramp[i], start[i])
        reason[i] = r
        takeoff[i, 0], takeoff[i, 1], takeoff[i, 2], takeoff[i, 3] = dur, y_to, v_to, x_to
        n_out[i] = n
        last_k = max(last_k, stop)
    return reason, takeoff, n_out, last_k


@numba.njit(cache=True, nogil=True, inline="always")
def _step_map_one(l, xdot, k_over_m, theta0, y_f, v_td, h, max_steps, gravity, cop, push, ramp,
                  start):  # pragma: no cover - compiled
    """runner_usd.model.hopper.step_map for one touchdown velocity, operation for operation:
    eq 2's stance, then eq 4's flight back to the touchdown height ``y_f``. Returns the next
    touchdown velocity (NaN where the step fails) and the reason code (0, 1 or 2)."""
    reason, _, y_to, v_to, _, _, _ = _stance_one(l, xdot, k_over_m, theta0, v_td, h, max_steps,
                                                 gravity, cop, push, ramp, start)
    if reason != 0:
        return np.nan, reason
    disc = v_to * v_to + 2 * gravity * (y_f - y_to)  # eq 4 (hopper.jump_time)
    if not disc >= 0:
        return np.nan, 2
    T = (-v_to - np.sqrt(disc)) / gravity
    if not T > 0:
        return np.nan, 2
    return v_to + gravity * T, 0


@numba.njit(cache=True, nogil=True)
def steady_search(l, xdot, k_over_m, theta0, y_f, max_steps, cand, h, gravity, cop, push, ramp,
                  start, iters, rel_tol, fix_tol, v_out, reason_out):  # pragma: no cover - compiled
    """The steady touchdown velocity: :func:`runner_usd.model.hopper.steady_touchdown_velocity`.

    Each individual's candidates are tried in order (from small |v| to large) only until the
    first sign change of f(v) = step(v) − v whose bracket holds a root; each bracket is closed
    by Illinois regula falsi, operation for operation as the batched numpy (whose bits it
    gives).

    Parameters
    ----------
    l, xdot, k_over_m, theta0 : (N,) float64
        As :func:`stance`.
    y_f : (N,) float64
        The touchdown height l·cos θ₀, m (eq 4's end).
    max_steps : (N,) int64
        Each individual's loop bound of eq 2 (:func:`stance`'s; a larger one gives the same).
    cand : (N, M) float64
        The candidate touchdown velocities, m/s, from small |v| to large.
    h, gravity : float
    cop, push, ramp, start : (N,) float64
        The rolling foot, as :func:`stance`.
    iters : int
        At most this many rounds of regula falsi.
    rel_tol : float
        The bracket's closing width relative to |v|.
    fix_tol : float
        The largest |step(v) − v| (m/s) accepted as a fixed point: a bracket whose regula
        falsi closes on a jump of the step map, not on a root, is passed over and the scan
        goes on to the next sign change.
    v_out : (N,) float64
        Written: the steady touchdown velocity, m/s (NaN where none).
    reason_out : (N,) int64
        Written: 0, 3 (no cycle) or the failure of every candidate (1 or 2).
    """
    N, M = cand.shape
    for i in range(N):
        li, xi, ki, ti, yi, ms = l[i], xdot[i], k_over_m[i], theta0[i], y_f[i], max_steps[i]
        ci, pi, ri, si = cop[i], push[i], ramp[i], start[i]
        found = False
        all_failed = True
        first_reason = 0
        c = 0.0
        f_prev = np.nan
        j = 0
        while j < M and not found:
            vn, r = _step_map_one(li, xi, ki, ti, yi, cand[i, j], h, ms, gravity, ci, pi, ri,
                                  si)
            if j == 0:
                first_reason = r
            if r == 0:
                all_failed = False
            f = vn - cand[i, j]
            if j > 0 and f_prev * f <= 0 and np.isfinite(f_prev) and np.isfinite(f):
                c, fc = _regula_falsi(cand[i, j - 1], cand[i, j], f_prev, f, li, xi, ki, ti,
                                      yi, h, ms, gravity, ci, pi, ri, si, iters, rel_tol)
                # a sign change across a jump of the step map is no fixed point: scan on
                found = abs(fc) <= fix_tol
            f_prev = f
            j += 1
        if not found:
            v_out[i] = np.nan
            reason_out[i] = first_reason if all_failed else 3
            continue
        v_out[i] = c
        reason_out[i] = 0


@numba.njit(cache=True, nogil=True, inline="always")
def _regula_falsi(a, b, fa, fb, li, xi, ki, ti, yi, h, ms, gravity, ci, pi, ri, si, iters,
                  rel_tol):  # pragma: no cover - compiled
    """Illinois regula falsi on f(v) = step(v) − v in the bracket [a, b] (f(a)·f(b) ≤ 0),
    operation for operation as the batched numpy; returns the root and f there."""
    side = 0.0
    c = 0.5 * (a + b)
    fc = 0.0
    for _ in range(iters):
        den = fb - fa
        c = (a * fb - b * fa) / den if den != 0 else 0.5 * (a + b)
        vc, _ = _step_map_one(li, xi, ki, ti, yi, c, h, ms, gravity, ci, pi, ri, si)
        fc = vc - c
        if np.isnan(fc):  # np.nan_to_num
            fc = 0.0
        elif np.isinf(fc):
            fc = 1.7976931348623157e308 if fc > 0 else -1.7976931348623157e308
        right = fc * fb > 0  # c replaces b
        left = (not right) and fc * fa > 0  # c replaces a
        if right:
            if side == -1:
                fa = fa / 2
            b, fb, side = c, fc, -1.0
        elif left:
            if side == 1:
                fb = fb / 2
            a, fa, side = c, fc, 1.0
        else:
            a, b, fa, fb = c, c, 0.0, 0.0
        if not abs(b - a) > rel_tol * abs(c):
            break
    return c, fc


@numba.njit(cache=True, nogil=True)
def stance_samples(l, xdot, k_over_m, theta0, v_td, h, gravity, K, cop, push, ramp,
                   start):  # pragma: no cover - compiled
    """The heights y₋₁, y₀, … y_{K−2} of eq 2's recursion (:func:`stance`'s), (N, K)."""
    N = len(l)
    samples = np.empty((N, K))
    for i in range(N):
        x0 = -l[i] * np.sin(theta0[i])
        u = xdot[i] * (1.0 - cop[i])
        y_cur = l[i] * np.cos(theta0[i])
        y_prev = y_cur - v_td[i] * h
        samples[i, 0], samples[i, 1] = y_prev, y_cur
        squeeze = 0.0  # as _stance_one's
        for k in range(K - 2):
            x = x0 + u * (k * h)
            r, _ = _rest(x, x0 * start[i], l[i], push[i] * squeeze, ramp[i])
            d, y_next = _eq2(x, y_cur, y_prev, r, k_over_m[i], h, gravity)
            squeeze = max(squeeze, l[i] - d)
            y_prev, y_cur = y_cur, y_next
            samples[i, k + 2] = y_cur
    return samples


@numba.njit(cache=True, nogil=True, error_model="numpy")
def legs_at(t, steady, h, gravity, par, step, yva, out_f, out_i,
            soft):  # pragma: no cover - compiled
    """Hip, legs, feet and CM target at times ``t``: :meth:`runner_usd.model.steps.Steps.legs_at`.

    Parameters
    ----------
    t : (B, Q) float64
        Times from the first touchdown, s.
    steady : bool
    h, gravity : float
        Integration step (s) and signed g (m/s²).
    par : (B, 22) float64
        Per individual: l, ẋ, θ₀, α, S_x, S_y, L_x, L_y, thigh, shank, half width,
        duration, stride, φ_L, θ_l(L⃗), θ_l(l), toe x, toe y, the centre of pressure's speed
        share, and eq 9's share of the spring's line, lead time and offset (m, m/s, rad, 1, s).
    step : (B, S, 18) float64
        Per step: t0, ts, T, y_to, v_to, foot x, the takeoff configuration φ_sup, φ_lift,
        θ_l lift, θ_l sup (s, m, m/s, rad), and the rate corrections of eq 7's blends at
        takeoff, then at touchdown, for φ_sup, θ_l sup, φ_lift, θ_l lift (rad/s).
    yva : (B, S, K, 3) float64
        The stance samples: height, velocity, acceleration.
    out_f : (24, B, Q) float64
        Written: x_hip, y_hip, vy_hip, target_x, target_z, swing_low, swing_reach, t_local,
        then per leg (left, right) φ, d, sin φ, cos φ, fx, fy, contact (0 or 1), then each
        leg's foot pitch (rad, heel up; 0 out of stance).
    out_i : (3, B, Q) int64
        Written: mode, step, in stance (0 or 1).
    soft : float
        runner_usd.model.foot.soft_reach() (0: the paper's flat foot).
    """
    B, Q = t.shape
    S, K = yva.shape[1], yva.shape[2]
    for b in range(B):
        l, xdot, theta0, alpha = par[b, 0], par[b, 1], par[b, 2], par[b, 3]
        Sx, Sy, Lx, Ly = par[b, 4], par[b, 5], par[b, 6], par[b, 7]
        thigh, shank, w = par[b, 8], par[b, 9], par[b, 10]
        duration, stride, phi_L, thl_L, thl_l = (par[b, 11], par[b, 12], par[b, 13],
                                                 par[b, 14], par[b, 15])
        toe_x, toe_y, cop, cm_ratio, lead, offset = (par[b, 16], par[b, 17], par[b, 18],
                                                     par[b, 19], par[b, 20], par[b, 21])
        y_td = l * np.cos(theta0)
        sin_t0 = np.sin(theta0)
        reach = thigh + shank
        for q in range(Q):
            tq = t[b, q]
            if steady:
                cycle = np.floor(tq / duration + 1e-12)
                t_loc = max(tq - cycle * duration, 0.0)
                shift = cycle * stride
            else:
                t_loc = min(max(tq, 0.0), duration)
                shift = 0.0
            # the step in progress: the last one whose touchdown is not after t
            j = -1
            for k in range(S):
                if t_loc >= step[b, k, 0]:
                    j += 1
            j = min(max(j, 0), S - 1)
            tau = t_loc - step[b, j, 0]
            ts, T = step[b, j, 1], step[b, j, 2]
            in_stance = tau < ts
            s = max(tau - ts, 0.0)
            # hip: x at constant speed (§3.1.1), y by eq 2 in stance, eq 3 in flight
            x_hip = -l * sin_t0 + xdot * t_loc + shift
            y_st, vy_st = 0.0, 0.0  # read in stance only: the quintic is half the point's cost
            if in_stance:
                u = min(tau, ts) / h
                k = min(max(np.int64(np.floor(u)), 0), K - 2)
                f = u - k
                y_st, vy_st = quintic(f, h, yva[b, j, k, 0], yva[b, j, k, 1], yva[b, j, k, 2],
                                      yva[b, j, k + 1, 0], yva[b, j, k + 1, 1],
                                      yva[b, j, k + 1, 2])
            y_to, v_to = step[b, j, 3], step[b, j, 4]
            y_fl = y_to + v_to * s + 0.5 * gravity * s * s  # eq 3
            vy_fl = v_to + gravity * s
            y_hip = y_st if in_stance else y_fl
            vy_hip = vy_st if in_stance else vy_fl
            support = j % 2
            foot_sup_x = step[b, j, 5] + shift
            fa_y_raw = y_td + Ly + Sy * (y_st - y_td)
            lift_d_st = 0.0
            ank_x, ank_y, pitch = 0.0, 0.0, 0.0
            if in_stance:  # the lifted foot by eq 6, integrated exactly from HIP + L⃗
                x_hip_td = foot_sup_x - l * sin_t0
                fa_x = x_hip_td + Lx + xdot * Sx * tau
                fa_y = max(fa_y_raw, 0.0)
                # the supporting ankle: flat where it landed, or lifted with the heel
                ank_x, ank_y, pitch, _ = _toe_pivot(x_hip - foot_sup_x, y_hip, l, toe_x, toe_y,
                                                    soft)
                sup_dx = foot_sup_x + ank_x - x_hip
                sup_dy = y_hip - ank_y
                sup_phi = atan2(sup_dx, sup_dy)
                sup_d = _norm(sup_dx, sup_dy)
                lift_dx, lift_dy = fa_x - x_hip, fa_y - y_hip
                lift_d_st = _norm(lift_dx, lift_dy)
                lift_phi = atan2(lift_dx, -lift_dy)
                lift_d = min(lift_d_st, reach)
                # sin φ and cos φ from the leg vectors themselves (no more trigonometry)
                sup_sin, sup_cos = sup_dx / max(sup_d, 1e-300), sup_dy / max(sup_d, 1e-300)
                lift_sin = lift_dx / max(lift_d_st, 1e-300)
                lift_cos = -lift_dy / max(lift_d_st, 1e-300)
            else:  # flight (eq 7, 8): θ_l linear, φ by B_c, from takeoff to the next touchdown
                bl = s / T
                uu = s / T
                bc = (uu * uu - 2 * alpha * uu) / (1 - 2 * alpha)
                phi_sup0, phi_lift0, thl_lift0 = step[b, j, 6], step[b, j, 7], step[b, j, 8]
                thl_sup0 = step[b, j, 9]
                # the cubic Hermite terms that join each blend's rates to the stances' (0 on
                # the paper's model: runner_usd.model.steps.Steps._takeoff_configs)
                h0 = s * (1.0 - uu) * (1.0 - uu)
                h1 = -T * (1.0 - uu) * uu * uu
                trail_thl = (thl_sup0 + (thl_L - thl_sup0) * bl + step[b, j, 11] * h0
                             + step[b, j, 15] * h1)
                sup_phi = (phi_sup0 + (phi_L - phi_sup0) * bc + step[b, j, 10] * h0
                           + step[b, j, 14] * h1)
                land_thl = (thl_lift0 + (thl_l - thl_lift0) * bl + step[b, j, 13] * h0
                            + step[b, j, 17] * h1)
                lift_phi = (phi_lift0 + (theta0 - phi_lift0) * bc + step[b, j, 12] * h0
                            + step[b, j, 16] * h1)
                trail_thl, land_thl = max(trail_thl, 0.0), max(land_thl, 0.0)
                sup_d = _reach(trail_thl, thigh, shank)
                lift_d = _reach(land_thl, thigh, shank)
                sup_sin, sup_cos = sincos(sup_phi)
                lift_sin, lift_cos = sincos(lift_phi)
            left_sup = support == 0
            fy_low = np.inf  # the lower raw foot height (no array: this runs per grid point)
            for leg in range(2):
                mine = left_sup if leg == 0 else not left_sup
                phi = sup_phi if mine else lift_phi
                d = sup_d if mine else lift_d
                sin_phi = sup_sin if mine else lift_sin
                cos_phi = sup_cos if mine else lift_cos
                fx = x_hip + d * sin_phi
                fy = y_hip - d * cos_phi
                contact = mine and in_stance  # the supporting foot is pinned where it landed
                if contact:
                    fx, fy = foot_sup_x + ank_x, ank_y
                fy_low = min(fy_low, fy)
                o = 8 + 7 * leg
                out_f[o, b, q], out_f[o + 1, b, q] = phi, d
                out_f[o + 2, b, q], out_f[o + 3, b, q] = sin_phi, cos_phi
                out_f[o + 4, b, q], out_f[o + 5, b, q] = fx, max(fy, 0.0)
                out_f[o + 6, b, q] = 1.0 if contact else 0.0
                out_f[22 + leg, b, q] = pitch if contact else 0.0
            fl_low = np.inf if in_stance else fy_low
            # eq 9: the CM target, at the supporting foot's mean CoP, then to the landing point
            z_sup = -w if left_sup else w
            z_lift = -z_sup
            landing_x = foot_sup_x + xdot * (ts + T)
            frac = 0.0 if in_stance else s / T
            out_f[0, b, q], out_f[1, b, q], out_f[2, b, q] = x_hip, y_hip, vy_hip
            # eq 9: on the rolling foot (runner_usd.model.foot), on the spring's line at the
            # CM's height (cm_ratio): the ground force of eq 2 runs from the centre of pressure
            # through the hip, and a CM on that line feels no moment from it; on the paper's
            # fixed foot (cop = cm_ratio = lead = 0) its mean centre of pressure, offset ahead
            # of the ankle. In flight from the takeoff's point to the next touchdown's.
            cop_x = foot_sup_x + cop * xdot * min(tau, ts)
            hip_x = foot_sup_x - l * sin_t0 + xdot * min(tau, ts)
            tgt = cop_x + (hip_x - cop_x) * cm_ratio
            tgt_next = landing_x - l * sin_t0 * cm_ratio
            out_f[3, b, q] = tgt + (tgt_next - tgt) * frac + xdot * lead + offset
            out_f[4, b, q] = z_sup + (z_lift - z_sup) * frac
            out_f[5, b, q] = min(fa_y_raw if in_stance else np.inf, fl_low)
            out_f[6, b, q] = lift_d_st / reach if in_stance else 0.0
            out_f[7, b, q] = t_loc
            out_i[0, b, q] = 2 * support + (0 if in_stance else 1)
            out_i[1, b, q] = j
            out_i[2, b, q] = 1 if in_stance else 0


def _select_intrinsic(pred):
    """An intrinsic for two float64: b where ``pred`` (``fcmp``'s predicate) holds for (b, a),
    else a: numba's builtin min and max of two floats, as one compare and select (the builtin
    is a call, which LLVM inlines only after its vectoriser has passed a large loop by)."""

    def typer(typingctx, a, b):
        if a != types.float64 or b != types.float64:
            return None

        def codegen(context, builder, signature, args):
            x, y = args
            return builder.select(builder.fcmp_ordered(pred, y, x), y, x)

        return types.float64(types.float64, types.float64), codegen

    return intrinsic(typer)


_min = _select_intrinsic("<")  # min(a, b) of two float64, as the builtin
_max = _select_intrinsic(">")  # max(a, b) of two float64, as the builtin


@numba.njit(cache=True, nogil=True, inline="always")
def _quintic_at(f, h, y0, v0, a0, y1, v1, a1):  # pragma: no cover - compiled
    """:func:`quintic` for scalars, inlined (the same operations, so the same bits)."""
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


@numba.njit(cache=True, nogil=True, inline="always")
def _reach_v(theta_l, thigh, shank):  # pragma: no cover - compiled
    """:func:`_reach` inlined, its square root in SIMD lanes (:func:`sqrt`: the same bits)."""
    st, ct = sincos(theta_l)
    return thigh * ct + sqrt(_max(shank * shank - (thigh * st) * (thigh * st), 0.0))


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _stance_at(W, q, pivot, foot_x, cs, c):  # pragma: no cover - compiled
    """One stance point of a span (:func:`_row`): the hip, and the supporting leg from the
    fixed foot (or the foot lifted with the heel, with ``pivot``) and the lifted foot by eq 6.

    W (6, Q) holds the point's t_loc, shift, τ, the stance height and its rate (the quintic
    through the samples) and the heel's tanh; ``cs``: the stance's constants, ``c``: the
    individual's. Returns the point (:func:`_leg_values`' ``pt``) and the legs (``legs``)."""
    y_td, Sx, Sy, Lx, Ly, toe_x, toe_y, soft = cs
    reach, ts, T, w, xdot, l, sin_t0, cop, cm_ratio, lead, offset = c
    t_loc, shift, tau, y_st, vy_st = W[0, q], W[1, q], W[2, q], W[3, q], W[4, q]
    s = _max(tau - ts, 0.0)
    x_hip = -l * sin_t0 + xdot * t_loc + shift  # x at constant speed (§3.1.1)
    foot_sup_x = foot_x + shift
    fa_y_raw = y_td + Ly + Sy * (y_st - y_td)
    # the lifted foot by eq 6, integrated exactly from HIP + L⃗
    x_hip_td = foot_sup_x - l * sin_t0
    fa_x = x_hip_td + Lx + xdot * Sx * tau
    fa_y = _max(fa_y_raw, 0.0)
    # the supporting ankle: flat where it landed, or lifted with the heel (_toe_pivot as
    # selects, its tanh from W[5])
    ank_x, ank_y, pitch = 0.0, 0.0, 0.0
    if pivot:
        hx, hy = x_hip - foot_sup_x, y_st
        d = sqrt(hx * hx + hy * hy)
        r0, delta = (1.0 - soft) * l, soft * l
        lifted = (soft > 0) & (hx > 0) & (d > r0)
        r = r0 + delta * W[5, q]
        ex, ey = hx - toe_x, hy - toe_y
        D = _max(sqrt(ex * ex + ey * ey), 1e-12)
        ex, ey = ex / D, ey / D
        rb2 = toe_x * toe_x + toe_y * toe_y
        rb = sqrt(rb2)
        a = _min(_max((rb2 - r * r + D * D) / (2 * D), -rb), rb)
        hh = sqrt(_max(rb2 - a * a, 0.0))
        ax = toe_x + a * ex - hh * ey
        ay = toe_y + a * ey + hh * ex
        ux, uy, vx, vy = ax - toe_x, ay - toe_y, -toe_x, -toe_y
        pa = atan2(ux * vy - uy * vx, ux * vx + uy * vy)
        ank_x = ax if lifted else 0.0
        ank_y = ay if lifted else 0.0
        pitch = pa if lifted else 0.0
    sup_dx = foot_sup_x + ank_x - x_hip
    sup_dy = y_st - ank_y
    sup_phi = atan2(sup_dx, sup_dy)
    sup_d = sqrt(sup_dx * sup_dx + sup_dy * sup_dy)
    lift_dx, lift_dy = fa_x - x_hip, fa_y - y_st
    lift_d_st = sqrt(lift_dx * lift_dx + lift_dy * lift_dy)
    lift_phi = atan2(lift_dx, -lift_dy)
    lift_d = _min(lift_d_st, reach)
    # sin φ and cos φ from the leg vectors themselves (no more trigonometry)
    sup_sin, sup_cos = sup_dx / _max(sup_d, 1e-300), sup_dy / _max(sup_d, 1e-300)
    lift_sin = lift_dx / _max(lift_d_st, 1e-300)
    lift_cos = -lift_dy / _max(lift_d_st, 1e-300)
    return ((x_hip, y_st, vy_st, t_loc, s, tau, foot_sup_x, fa_y_raw, lift_d_st),
            (sup_phi, sup_d, sup_sin, sup_cos, lift_phi, lift_d, lift_sin, lift_cos, ank_x,
             ank_y, pitch))


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _flight_at(W, q, fc, c):  # pragma: no cover - compiled
    """One flight point of a span (:func:`_row`): eq 3's hip, eq 7 and 8's legs (θ_l linear, φ
    by B_c, from the takeoff's configuration to the next touchdown's). ``fc``: the step's flight
    terms; returns as :func:`_stance_at`."""
    (y_to, v_to, phi_sup0, phi_lift0, thl_lift0, thl_sup0, m0_ps, m0_ts, m0_pl, m0_tl, m1_ps,
     m1_ts, m1_pl, m1_tl, alpha, phi_L, thl_L, thl_l, theta0, thigh, shank, gravity,
     foot_x) = fc
    reach, ts, T, w, xdot, l, sin_t0, cop, cm_ratio, lead, offset = c
    t_loc, shift, tau = W[0, q], W[1, q], W[2, q]
    s = _max(tau - ts, 0.0)
    x_hip = -l * sin_t0 + xdot * t_loc + shift
    y_fl = y_to + v_to * s + 0.5 * gravity * s * s  # eq 3
    vy_fl = v_to + gravity * s
    foot_sup_x = foot_x + shift
    bl = s / T
    uu = s / T
    bc = (uu * uu - 2 * alpha * uu) / (1 - 2 * alpha)
    # the cubic Hermite terms that join each blend's rates to the stances' (0 on the paper's
    # model: runner_usd.model.steps.Steps._takeoff_configs)
    h0 = s * (1.0 - uu) * (1.0 - uu)
    h1 = -T * (1.0 - uu) * uu * uu
    trail_thl = thl_sup0 + (thl_L - thl_sup0) * bl + m0_ts * h0 + m1_ts * h1
    sup_phi = phi_sup0 + (phi_L - phi_sup0) * bc + m0_ps * h0 + m1_ps * h1
    land_thl = thl_lift0 + (thl_l - thl_lift0) * bl + m0_tl * h0 + m1_tl * h1
    lift_phi = phi_lift0 + (theta0 - phi_lift0) * bc + m0_pl * h0 + m1_pl * h1
    trail_thl, land_thl = _max(trail_thl, 0.0), _max(land_thl, 0.0)
    sup_d = _reach_v(trail_thl, thigh, shank)
    lift_d = _reach_v(land_thl, thigh, shank)
    sup_sin, sup_cos = sincos(sup_phi)
    lift_sin, lift_cos = sincos(lift_phi)
    return ((x_hip, y_fl, vy_fl, t_loc, s, tau, foot_sup_x, 0.0, 0.0),
            (sup_phi, sup_d, sup_sin, sup_cos, lift_phi, lift_d, lift_sin, lift_cos, 0.0, 0.0,
             0.0))


@numba.njit(cache=True, nogil=True, inline="always")
def _leg_values(mine, in_stance, x_hip, y_hip, legs, foot_sup_x):  # pragma: no cover - compiled
    """One leg's φ, d, sin φ, cos φ, foot x and y (raw: not clamped), contact and pitch: the
    supporting leg's (``mine``) or the lifted one's."""
    (sup_phi, sup_d, sup_sin, sup_cos, lift_phi, lift_d, lift_sin, lift_cos, ank_x, ank_y,
     pitch) = legs
    phi = sup_phi if mine else lift_phi
    d = sup_d if mine else lift_d
    sin_phi = sup_sin if mine else lift_sin
    cos_phi = sup_cos if mine else lift_cos
    fx = x_hip + d * sin_phi
    fy = y_hip - d * cos_phi
    contact = mine and in_stance  # the supporting foot is pinned where it landed
    if contact:
        fx, fy = foot_sup_x + ank_x, ank_y
    return phi, d, sin_phi, cos_phi, fx, fy, contact, pitch if contact else 0.0


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _targets(pt, c, in_stance, left_sup, fy_low):  # pragma: no cover - compiled
    """Eq 9's CM target (x, z), the lowest lifted foot and the lifted foot's reach of a point."""
    x_hip, y_hip, vy_hip, t_loc, s, tau, foot_sup_x, fa_y_raw, lift_d_st = pt
    reach, ts, T, w, xdot, l, sin_t0, cop, cm_ratio, lead, offset = c
    fl_low = np.inf if in_stance else fy_low
    # the CM target, at the supporting foot's mean CoP, then to the landing point
    z_sup = -w if left_sup else w
    z_lift = -z_sup
    landing_x = foot_sup_x + xdot * (ts + T)
    frac = 0.0 if in_stance else s / T
    # on the rolling foot (runner_usd.model.foot), on the spring's line at the CM's height
    # (cm_ratio): the ground force of eq 2 runs from the centre of pressure through the hip,
    # and a CM on that line feels no moment from it; on the paper's fixed foot (cop = cm_ratio
    # = lead = 0) its mean centre of pressure, offset ahead of the ankle. In flight from the
    # takeoff's point to the next touchdown's.
    cop_x = foot_sup_x + cop * xdot * _min(tau, ts)
    hip_x = foot_sup_x - l * sin_t0 + xdot * _min(tau, ts)
    tgt = cop_x + (hip_x - cop_x) * cm_ratio
    tgt_next = landing_x - l * sin_t0 * cm_ratio
    return (tgt + (tgt_next - tgt) * frac + xdot * lead + offset,
            z_sup + (z_lift - z_sup) * frac,
            _min(fa_y_raw if in_stance else np.inf, fl_low),
            lift_d_st / reach if in_stance else 0.0)


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _grid_out(G, q, pt, legs, c, in_stance, left_sup, gc):  # pragma: no cover - compiled
    """:func:`leg_points`' outputs at point q into G (11, Q): :func:`legs_at`'s values taken
    on through :func:`leg_grid`'s eq 5 and eq 10 without a store between (``gc``: ankle
    height, thigh, shank and the legs' coefficients)."""
    a_h, t, s, l0, l1, l2, l3, l4, r0, r1, r2, r3, r4 = gc
    x_hip, y_hip = pt[0], pt[1]
    hip_y = y_hip + a_h
    phi, d, sin_phi, cos_phi, fx, fy, _, _ = _leg_values(left_sup, in_stance, x_hip, y_hip,
                                                         legs, pt[6])
    fy_low = _min(np.inf, fy)
    th_l, kn_l, lx, ly = _leg_moment(phi, d, sin_phi, cos_phi, fx, _max(fy, 0.0), t, s, l0, l1,
                                     l2, l3, l4, x_hip, hip_y, a_h, 0.0, 0.0)
    phi, d, sin_phi, cos_phi, fx, fy, _, _ = _leg_values(not left_sup, in_stance, x_hip, y_hip,
                                                         legs, pt[6])
    fy_low = _min(fy_low, fy)
    th_r, kn_r, lx, ly = _leg_moment(phi, d, sin_phi, cos_phi, fx, _max(fy, 0.0), t, s, r0, r1,
                                     r2, r3, r4, x_hip, hip_y, a_h, lx, ly)
    tx, tz, low, rch = _targets(pt, c, in_stance, left_sup, fy_low)
    G[0, q], G[1, q], G[2, q], G[3, q] = th_l, kn_l, th_r, kn_r
    G[4, q], G[5, q] = lx, ly
    G[6, q] = y_hip + a_h
    G[7, q] = tx - x_hip
    G[8, q], G[9, q], G[10, q] = tz, low, rch


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _points_row(t, steady, h, gravity, p, st, yva, soft, G, J, W,
                gc):  # pragma: no cover - compiled
    """One individual of :func:`leg_points`: ``t`` (Q,), ``p`` (22,), ``st`` (S, 18), ``yva``
    (S, K, 3) as :func:`legs_at`'s rows, ``gc`` as :func:`_grid_out`'s; written: G (11, Q);
    J (Q,) int64 and W (6, Q) are scratch.

    A pass over the points finds each one's step and phase; the points of a step's stance and
    of its flight are consecutive (t is ordered; otherwise the spans are only shorter). A
    stance's heights (the quintic, which reads the samples at each point's own place) and the
    heel's tanh (a call) come first, in a loop of their own; then each span runs as a loop of
    one phase's formulas with the step's terms constant and no branches (selects), which
    compiles to SIMD lanes over the points. Each point's arithmetic is :func:`legs_at`'s and
    :func:`leg_grid`'s, operation for operation."""
    Q = t.shape[0]
    S, K = yva.shape[0], yva.shape[1]
    l, xdot, theta0, alpha = p[0], p[1], p[2], p[3]
    Sx, Sy, Lx, Ly = p[4], p[5], p[6], p[7]
    thigh, shank, w = p[8], p[9], p[10]
    duration, stride, phi_L, thl_L, thl_l = p[11], p[12], p[13], p[14], p[15]
    toe_x, toe_y, cop, cm_ratio, lead, offset = p[16], p[17], p[18], p[19], p[20], p[21]
    y_td = l * np.cos(theta0)
    sin_t0 = np.sin(theta0)
    reach = thigh + shank
    # legs_at's location of each point (the same arithmetic, so the same bits), written out
    # beside this kernel's SIMD loops
    for q in range(Q):
        tq = t[q]
        if steady:
            cycle = np.floor(tq / duration + 1e-12)
            t_loc = max(tq - cycle * duration, 0.0)
            shift = cycle * stride
        else:
            t_loc = min(max(tq, 0.0), duration)
            shift = 0.0
        # the step in progress: the last one whose touchdown is not after t
        j = -1
        for k in range(S):
            if t_loc >= st[k, 0]:
                j += 1
        j = min(max(j, 0), S - 1)
        W[0, q], W[1, q], W[2, q] = t_loc, shift, t_loc - st[j, 0]
        J[q] = j
    q0 = 0
    while q0 < Q:  # spans of one step's stance or flight
        j = J[q0]
        ts, T = st[j, 1], st[j, 2]
        in_stance = W[2, q0] < ts
        q1 = q0 + 1
        while q1 < Q and J[q1] == j and (W[2, q1] < ts) == in_stance:
            q1 += 1
        left = j % 2 == 0
        foot_x = st[j, 5]
        c = (reach, ts, T, w, xdot, l, sin_t0, cop, cm_ratio, lead, offset)
        n = np.uint64(q1 - q0)
        u0 = np.uint64(q0)  # unsigned indices: no wraparound selects (SIMD lanes)
        if in_stance:
            yv = yva[j]
            r0, delta = (1.0 - soft) * l, soft * l
            for q in range(q0, q1):
                shift, tau = W[1, q], W[2, q]
                u = min(tau, ts) / h
                k = min(max(np.int64(np.floor(u)), 0), K - 2)
                y_st, vy_st = _quintic_at(u - k, h, yv[k, 0], yv[k, 1], yv[k, 2], yv[k + 1, 0],
                                          yv[k + 1, 1], yv[k + 1, 2])
                W[3, q], W[4, q] = y_st, vy_st
                if soft > 0:  # the heel's lift (_toe_pivot): its tanh
                    x_hip = -l * sin_t0 + xdot * W[0, q] + shift
                    hx = x_hip - (foot_x + shift)
                    d = np.sqrt(hx * hx + y_st * y_st)
                    W[5, q] = np.tanh((d - r0) / delta) if hx > 0 and d > r0 else 0.0
            cs = (y_td, Sx, Sy, Lx, Ly, toe_x, toe_y, soft)
            if soft > 0:  # the heel's pivot a constant: a loop for each
                for i in range(n):
                    pt, legs = _stance_at(W, u0 + i, True, foot_x, cs, c)
                    _grid_out(G, u0 + i, pt, legs, c, True, left, gc)
            else:
                for i in range(n):
                    pt, legs = _stance_at(W, u0 + i, False, foot_x, cs, c)
                    _grid_out(G, u0 + i, pt, legs, c, True, left, gc)
        else:  # flight (eq 7, 8): θ_l linear, φ by B_c, from takeoff to the next touchdown
            fc = (st[j, 3], st[j, 4], st[j, 6], st[j, 7], st[j, 8], st[j, 9], st[j, 10],
                  st[j, 11], st[j, 12], st[j, 13], st[j, 14], st[j, 15], st[j, 16], st[j, 17],
                  alpha, phi_L, thl_L, thl_l, theta0, thigh, shank, gravity, foot_x)
            for i in range(n):
                pt, legs = _flight_at(W, u0 + i, fc, c)
                _grid_out(G, u0 + i, pt, legs, c, False, left, gc)
        q0 = q1


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _leg_moment(phi, d, sin_phi, cos_phi, fx, fy, t, s, arm, at_ankle, at_hip, c3, c4, x_hip,
                hip_y, ah, lower_x, lower_y):  # pragma: no cover - compiled
    """One leg of :func:`leg_grid`: its thigh and knee angles, and the lower body's mass
    moment (x, y) with this leg's added (``arm`` … ``c4``: the leg's five coefficients)."""
    dc = _min(_max(d, 1e-9), t + s)  # eq 5 by the law of cosines (legs.hip_cosine)
    cos_a = _min(_max((dc * dc + t * t - s * s) / (2 * dc * t), -1.0), 1.0)
    cos_b = _min(_max((dc * dc + s * s - t * t) / (2 * dc * s), -1.0), 1.0)
    a = acos(cos_a)
    sin_a = sqrt(1.0 - cos_a * cos_a)  # θ_l ∈ [0, π]
    sin_th = sin_phi * cos_a + cos_phi * sin_a  # sin(φ + θ_l)
    cos_th = cos_phi * cos_a - sin_phi * sin_a
    lower_x = lower_x + arm * sin_th + at_ankle * (fx - x_hip) + c3
    lower_y = lower_y + at_hip * hip_y - arm * cos_th + at_ankle * (fy + ah) + c4
    return phi + a, a + acos(cos_b), lower_x, lower_y


@numba.njit(cache=True, nogil=True, error_model="numpy")
def leg_grid(f, ah, thigh, shank, coef, out):  # pragma: no cover - compiled
    """Thigh and knee angles (eq 5) and the legs' mass moment (eq 10) on a grid.

    Parameters
    ----------
    f : (22, B, Q) float64
        :func:`legs_at`'s output.
    ah, thigh, shank : (B,) float64
        Ankle height, thigh and shank lengths, m.
    coef : (B, 2, 5) float64
        Per leg (left, right): the mass moments' coefficients of sin θ, of the ankle, of the
        hip height and the foot's own x and y terms (runner_usd.model.simulate._leg_grid).
    out : (6, B, Q) float64
        Written: thigh_l, knee_l, thigh_r, knee_r (rad), lower_x, lower_y (kg·m).
    """
    B, Q = f.shape[1], f.shape[2]
    for b in range(B):
        t, s, a_h = thigh[b], shank[b], ah[b]
        l0, l1, l2, l3, l4 = coef[b, 0, 0], coef[b, 0, 1], coef[b, 0, 2], coef[b, 0, 3], \
            coef[b, 0, 4]
        r0, r1, r2, r3, r4 = coef[b, 1, 0], coef[b, 1, 1], coef[b, 1, 2], coef[b, 1, 3], \
            coef[b, 1, 4]
        for q in range(Q):  # branch-free (the legs written out): SIMD lanes over q
            x_hip, y_hip = f[0, b, q], f[1, b, q]
            hip_y = y_hip + a_h
            th_l, kn_l, lx, ly = _leg_moment(f[8, b, q], f[9, b, q], f[10, b, q], f[11, b, q],
                                             f[12, b, q], f[13, b, q], t, s, l0, l1, l2, l3,
                                             l4, x_hip, hip_y, a_h, 0.0, 0.0)
            th_r, kn_r, lx, ly = _leg_moment(f[15, b, q], f[16, b, q], f[17, b, q],
                                             f[18, b, q], f[19, b, q], f[20, b, q], t, s, r0,
                                             r1, r2, r3, r4, x_hip, hip_y, a_h, lx, ly)
            out[0, b, q], out[1, b, q], out[2, b, q], out[3, b, q] = th_l, kn_l, th_r, kn_r
            out[4, b, q], out[5, b, q] = lx, ly


@numba.njit(cache=True, nogil=True, error_model="numpy")
def leg_points(t, steady, h, gravity, par, step, yva, soft, ah, thigh, shank, coef,
               out):  # pragma: no cover - compiled
    """:func:`legs_at` and :func:`leg_grid` one individual at a time, keeping what the balance
    grid and the phase nodes read (runner_usd.model.simulate._leg_grid).

    Each individual's points run through :func:`_row` with :func:`leg_grid`'s arithmetic on
    :func:`legs_at`'s values taken on without a store between (:func:`_grid_out`), one span of
    a step's stance or flight at a time in SIMD lanes over the points: the same numbers, bit
    for bit (tests/test_kernels.py), with eleven stores a point instead of thirty.

    Parameters
    ----------
    t, steady, h, gravity, par, step, yva, soft
        As :func:`legs_at`.
    ah, thigh, shank, coef
        As :func:`leg_grid`.
    out : (11, B, Q) float64
        Written: thigh_l, knee_l, thigh_r, knee_r (rad), lower_x, lower_y (kg·m), the pelvis
        over the ground (y_hip + ankle height, m), target_x − x_hip (m), target_z (m),
        swing_low (m) and swing_reach (1).
    """
    B, Q = t.shape
    G = np.empty((11, Q))
    J = np.empty(Q, dtype=np.int64)
    W = np.empty((6, Q))
    for b in range(B):
        gc = (ah[b], thigh[b], shank[b], coef[b, 0, 0], coef[b, 0, 1], coef[b, 0, 2],
              coef[b, 0, 3], coef[b, 0, 4], coef[b, 1, 0], coef[b, 1, 1], coef[b, 1, 2],
              coef[b, 1, 3], coef[b, 1, 4])
        _points_row(t[b], steady, h, gravity, par[b], step[b], yva[b], soft, G, J, W, gc)
        for k in range(11):
            for q in range(Q):
                out[k, b, q] = G[k, q]


@numba.njit(cache=True, nogil=True)
def phase_acc(theta, length, M, acc, weight):  # pragma: no cover - compiled
    """θ̈ at the phase nodes and their weights: ``runner_usd.model.simulate._phase_acc``.

    Parameters
    ----------
    theta : (b, P·M) float64
    length : (b, P) float64
        Phase durations, s.
    M : int
        Nodes per phase.
    acc, weight : (b, P·M) float64
        Written: rad/s² (central second differences, one-sided of second order at a phase's
        ends) and the node spacing, s.
    """
    b, P = length.shape
    for i in range(b):
        for p in range(P):
            o = p * M
            dt = length[i, p] / M
            h2 = dt * dt if dt > 0 else np.inf  # an empty phase weighs nothing
            for k in range(M):
                if k == 0:
                    a = (2.0 * theta[i, o] - 5.0 * theta[i, o + 1] + 4.0 * theta[i, o + 2]
                         - theta[i, o + 3])
                elif k == M - 1:
                    e = o + M - 1
                    a = (2.0 * theta[i, e] - 5.0 * theta[i, e - 1] + 4.0 * theta[i, e - 2]
                         - theta[i, e - 3])
                else:
                    a = theta[i, o + k + 1] - 2.0 * theta[i, o + k] + theta[i, o + k - 1]
                acc[i, o + k] = a / h2
                weight[i, o + k] = dt


@numba.njit(cache=True, nogil=True)
def grid_acc_at(v, grid_h, n_grid, t, out):  # pragma: no cover - compiled
    """θ̈ of grid series interpolated at times: ``runner_usd.model.simulate._grid_acc_at``.

    Parameters
    ----------
    v : (b, w) float64
        Values on each individual's grid (``n_grid`` steps, padded).
    grid_h : (b,) float64
    n_grid : (b,) int64
    t : (b, Q) float64
    out : (b, Q) float64
        Written.
    """
    b, w = v.shape
    Q = t.shape[1]
    acc = np.zeros(w)
    for r in range(b):
        g2 = grid_h[r] * grid_h[r]
        for j in range(1, w - 1):
            acc[j] = (v[r, j + 1] - 2.0 * v[r, j] + v[r, j - 1]) / g2
        acc[0] = acc[1]
        last = n_grid[r]
        acc[last] = acc[last - 1]  # the grid's end, as its start
        for q in range(Q):
            p = t[r, q] / grid_h[r]
            i = min(max(np.int64(np.floor(p)), 0), last - 1)
            f = p - i
            out[r, q] = (1.0 - f) * acc[i] + f * acc[i + 1]


@numba.njit(cache=True, nogil=True, inline="always")
def _turned(px, py, pz, wx, wy, wz, a):  # pragma: no cover - compiled
    """(px, py, pz) plus the moment (wx, wy, wz) turned by ``a`` about z (:func:`balance_cm`)."""
    sa, ca = sincos(a)
    return px + wx * ca - wy * sa, py + wx * sa + wy * ca, pz + wz


@numba.njit(cache=True, nogil=True, error_model="numpy")
def balance_cm(Z, X, thigh_l, thigh_r, red, base_x, base_y, base_z, mass, arm_swing,
               arm_balance, neck, out):  # pragma: no cover - compiled
    """The current CM (eq 10) along trunk angles: :meth:`runner_usd.model.balance.Rule.cm`.

    Parameters
    ----------
    Z, X, thigh_l, thigh_r : (b, W) float64, rad
    red : (b, 12) float64
        The upper body's reduced moments c, w_l, w_r, w_h (x, y, z each), kg·m.
    base_x, base_y : (b, W) float64
        The trunk-free part of Σ m·p, kg·m.
    base_z, mass : (b,) float64
    arm_swing, arm_balance, neck : float
        The balance rule's constants.
    out : (3, b, W) float64
        Written: the CM x, y, z (x and z relative to the pelvis), m.
    """
    b, W = Z.shape
    for i in range(b):
        c0, c1, c2 = red[i, 0], red[i, 1], red[i, 2]
        l0, l1, l2 = red[i, 3], red[i, 4], red[i, 5]  # left arm, right arm, head
        r0, r1, r2 = red[i, 6], red[i, 7], red[i, 8]
        h0, h1, h2 = red[i, 9], red[i, 10], red[i, 11]
        m, b_z = mass[i], base_z[i]
        for n in range(W):  # no branches (the three limbs written out): SIMD lanes over n
            z, x = Z[i, n], X[i, n]
            px, py, pz = _turned(c0, c1, c2, l0, l1, l2,
                                 -arm_swing * thigh_l[i, n] + arm_balance * z)
            px, py, pz = _turned(px, py, pz, r0, r1, r2,
                                 -arm_swing * thigh_r[i, n] + arm_balance * z)
            px, py, pz = _turned(px, py, pz, h0, h1, h2, neck * z)
            sx, cx = sincos(x)
            py, pz = py * cx - pz * sx, py * sx + pz * cx
            sz, cz = sincos(z)  # world rotation of −Z about z
            ux, uy = px * cz + py * sz, -px * sz + py * cz
            out[0, i, n] = (base_x[i, n] + ux) / m
            out[1, i, n] = (base_y[i, n] + uy) / m
            out[2, i, n] = (b_z + pz) / m


@numba.njit(cache=True, nogil=True, inline="always")
def _fill_one(lx, ly, py, tx, tz, th_l, th_r, m_u, so_x, so_y, wlx, wly, wrx, wry, hg, inv_m, bz,
              arm_swing):  # pragma: no cover - compiled
    """One grid point of :func:`balance_fill`: base x, y, A1, A2, Px, Pz."""
    bx = lx + m_u * so_x
    by = ly + m_u * (py + so_y)
    sn_l, cl = sincos(-arm_swing * th_l)
    sn_r, cr = sincos(-arm_swing * th_r)
    return (bx, by, wlx * cl - wly * sn_l + wrx * cr - wry * sn_r,
            wlx * sn_l + wly * cl + wrx * sn_r + wry * cr, hg * (tx - bx * inv_m),
            hg * (tz - bz * inv_m))


@numba.njit(cache=True, nogil=True)
def balance_fill(lower_x, lower_y, pelvis_y, target_x, target_z, thigh_l, thigh_r, per, cols,
                 arm_swing, base_x, base_y, A1, A2, Px, Pz):  # pragma: no cover - compiled
    """The balance rule's grid terms: :meth:`runner_usd.model.balance.Rule.fill`.

    Parameters
    ----------
    lower_x, lower_y, pelvis_y, target_x, target_z, thigh_l, thigh_r : (b, w) float64
    per : (b, 10) float64
        Per individual: upper-body mass, spine offset x and y, the arms' moments w_l x, y and
        w_r x, y, the half gain of eq 13, 1 / total mass, the constant z moment.
    cols : (b,) int64
        Each individual's column in the batch's arrays.
    arm_swing : float
    base_x, base_y : (B, N+1) float64
        Written at rows ``cols``, held past w.
    A1, A2, Px, Pz : (N+1, B) float64
        Written at columns ``cols``, held past w.
    """
    b, w = lower_x.shape
    N1 = A1.shape[0]
    for r in range(b):
        c = cols[r]
        m_u, so_x, so_y = per[r, 0], per[r, 1], per[r, 2]
        wlx, wly, wrx, wry = per[r, 3], per[r, 4], per[r, 5], per[r, 6]
        hg, inv_m, bz = per[r, 7], per[r, 8], per[r, 9]
        # the slice's grid, then past it its last column held (k = n, then k = w − 1: two
        # loops whose indices the vectoriser can follow)
        for n in range(min(w, N1)):
            bx, by, a1, a2, px, pz = _fill_one(
                lower_x[r, n], lower_y[r, n], pelvis_y[r, n], target_x[r, n], target_z[r, n],
                thigh_l[r, n], thigh_r[r, n], m_u, so_x, so_y, wlx, wly, wrx, wry, hg, inv_m, bz,
                arm_swing)
            base_x[c, n], base_y[c, n], A1[n, c], A2[n, c], Px[n, c], Pz[n, c] = \
                bx, by, a1, a2, px, pz
        k = w - 1
        for n in range(min(w, N1), N1):
            bx, by, a1, a2, px, pz = _fill_one(
                lower_x[r, k], lower_y[r, k], pelvis_y[r, k], target_x[r, k], target_z[r, k],
                thigh_l[r, k], thigh_r[r, k], m_u, so_x, so_y, wlx, wly, wrx, wry, hg, inv_m, bz,
                arm_swing)
            base_x[c, n], base_y[c, n], A1[n, c], A2[n, c], Px[n, c], Pz[n, c] = \
                bx, by, a1, a2, px, pz
