"""Speed ramps: a run whose gene moves from A to B over K gait cycles, without a visible jump.

The paper's §6 says "by combining these genes, we can easily synthesize other motions"; a ramp
is the continuous version of ``runner-usd blend``: cycle k of K runs the gene w_k = k / (K − 1)
of the way from A to B (e.g. accelerating from 3 to 7 m/s). This module works on Motions only
and knows nothing of USD; ``runner-usd ramp`` writes the result with the animation writer.

How the run is made
-------------------
1. **Genes** are blended in the space of ``runner-usd blend`` (:func:`blend_genes`: linear,
   geometric for κ and m), and all K genes are simulated in **one** batched
   :func:`runner_usd.model.simulate` call. Every cycle is its gene's steady cycle (the fixed
   point of the step map), so each cycle on its own is a consistent hop of the model.
2. **Exact cycle lengths.** Each cycle is sampled finely (:data:`FINE_FPS`) and not retimed to
   whole output frames: a ramp is not a loop, and retiming every cycle to a whole number of
   frames would change its speed by up to 1/(2N) (≈ 4 % at 24 fps), enough to make the speed
   per cycle go down between neighbouring cycles of a long ramp. Cycle k starts at its left
   touchdown (phase 0), after cycle k − 1's last stance and the seam window (item 4); output
   frame f samples t = f / fps.
3. **Root position is continuous**: each cycle is split into its in-place residual (root minus
   v_k·τ, v_k its mean forward speed) and the forward travel D(t) = ∫ v(t) dt, integrated over
   the frames with v(t) blended between cycles.
4. **Seams are crossfaded** over the flight before each left touchdown, from the outgoing
   cycle's toe-off to the incoming cycle's touchdown, so no foot on the ground is ever blended
   (no foot slides). The two flights are registered event to event by a time warp whose rate
   goes from the outgoing flight's to the incoming one's (no speed jump at either end). The
   weight is a smoothstep (C¹); joint rotations go from cycle k − 1 to cycle k by slerp
   (quaternions in one hemisphere, :mod:`runner_usd.rotation`), residuals and speed linearly;
   cycle k's own flight is taken from its periodic continuation before its start. At the
   touchdown the pose is exactly cycle k's.
5. **Feet** are the ankle joints (forward kinematics). Outside the windows every cycle is its
   steady self shifted by a constant, so the stance feet stay pinned as in the model; the
   current CM is eq 10 of the posed skeleton, the target CM (eq 9) is blended like the root.

The bodies of A and B must be the same size (equal leg length): one skeleton carries the run.

**Repair** (*departure*: the paper blends genes and says no more). Evolved genes can sit on the
edge of the speeds at which their steady cycle exists (:mod:`runner_usd.model.foot`, measured by
``runner-usd bench realism``), so a blend of two of them can have none: between the β = 0 runs
of 3 and 7 m/s, two of eight blends did not. Such a cycle runs instead the nearest gene that has
one and differs from the blend only in the two genes that decide the hopper's cycle, κ
(geometrically) and θ₀, each by at most :data:`REPAIR_SPAN` of itself: a grid of
(2·:data:`REPAIR_STEPS` + 1)² candidates, simulated in one batch, nearest first in units of the
span. The speed, and with it the ramp's progress, stays the blend's. The repaired cycles are
reported (``ramp_repaired`` in the Motion's ``extra``); ``repair=False`` refuses instead, and so
does a ramp whose A or B itself has no steady cycle (the user's genes are not changed).
"""

from __future__ import annotations

import math

import numpy as np

from . import genes as _genes
from .character import default_character
from .errors import ParameterError, RunnerError
from .model import REASONS, simulate
from .motion import Motion
from .rotation import hemisphere_align

__all__ = ["FINE_FPS", "GEOMETRIC", "REPAIR_SPAN", "REPAIR_STEPS", "RampInfeasibleError",
           "ramp_weights", "blend_genes", "ramp_genes", "repair_genes", "ramp_motion", "stitch",
           "slerp", "smoothstep"]

# samples/s at which each cycle is taken from the model (the Motion allows up to 1000): output
# frames interpolate between samples, and at this rate a stance foot stays within ~0.02 mm
FINE_FPS = 960.0
# As runner_usd.cli.blend.GEOMETRIC (tests/test_ramp.py checks that they agree): ratio-scale
# genes spanning decades blend geometrically (the stance dynamics depend on κ/m).
GEOMETRIC = ("stiffness", "mass")


# A blend without a steady cycle runs the nearest gene that has one (the module docstring):
REPAIR_SPAN = 0.2  # 1, the largest change of κ and of θ₀, as a share of the blend's value
REPAIR_STEPS = 8  # candidates on each side of the blend along each of the two genes


class RampInfeasibleError(RunnerError):
    """An intermediate gene of the ramp is invalid or has no steady cycle (exit code 1)."""

    exit_code = 1


def ramp_weights(cycles: int) -> np.ndarray:
    """Blend weight of each cycle, (K,) float64: 0 (gene A) … 1 (gene B), evenly spaced."""
    if isinstance(cycles, bool) or not isinstance(cycles, int | np.integer) or not (
            2 <= int(cycles) <= 1000):
        raise ParameterError("cycles", cycles, "an integer in [2, 1000]")
    return np.linspace(0.0, 1.0, int(cycles))


def blend_genes(a, b, w) -> np.ndarray:
    """Genes ``w`` of the way from ``a`` to ``b``, in the space of ``runner-usd blend``.

    Parameters
    ----------
    a, b : (G,) float64
    w : (K,) float64 in [0, 1]

    Returns
    -------
    (K, G) float64
        Linear blend, geometric for :data:`GEOMETRIC` genes; w = 0 gives ``a`` and w = 1
        gives ``b`` exactly.
    """
    a = np.asarray(a, np.float64).reshape(_genes.G)
    b = np.asarray(b, np.float64).reshape(_genes.G)
    w = np.atleast_1d(np.asarray(w, np.float64))[:, None]  # (K, 1)
    out = (1 - w) * a[None] + w * b[None]
    for n in GEOMETRIC:
        i = _genes.INDEX[n]
        out[:, i] = np.exp((1 - w[:, 0]) * np.log(a[i]) + w[:, 0] * np.log(b[i]))
    out = np.where(w == 0, a[None], out)
    return np.where(w == 1, b[None], out)


def ramp_genes(a, b, cycles: int) -> np.ndarray:
    """The gene of every cycle, (K, G) float64 (:func:`ramp_weights`, :func:`blend_genes`)."""
    return blend_genes(a, b, ramp_weights(cycles))


def repair_genes(genes, rows, character=None, span: float = REPAIR_SPAN,
                 steps: int = REPAIR_STEPS):
    """The nearest genes with a steady cycle, for the rows of ``genes`` that have none.

    Parameters
    ----------
    genes : (K, G) float64
    rows : (R,) int
        The rows to repair.
    character : Character, optional
    span, steps : float, int
        κ is tried at κ·(1 + span)^u and θ₀ at θ₀·(1 + span·v) for u, v on 2·steps + 1 even
        points of [−1, 1], within the genes' bounds; the nearest (u² + v² least, then the
        order of the grid) with a steady cycle is taken.

    Returns
    -------
    repaired : (K, G) float64
        ``genes`` with each repairable row replaced.
    found : (R,) bool
        Whether each row found one.
    """
    genes = np.asarray(genes, np.float64)
    rows = np.asarray(rows, dtype=np.int64)
    u = np.linspace(-1.0, 1.0, 2 * steps + 1)
    U, V = (x.ravel() for x in np.meshgrid(u, u, indexing="ij"))
    order = np.argsort(U * U + V * V, kind="stable")  # nearest first
    ik, it = _genes.INDEX["stiffness"], _genes.INDEX["landing_angle"]
    cand = np.repeat(genes[rows][:, None, :], len(U), axis=1)  # (R, C, G)
    cand[:, :, ik] *= (1.0 + span) ** U[None]
    cand[:, :, it] *= 1.0 + span * V[None]
    cand = np.clip(cand, _genes.LOW, _genes.HIGH)
    sim = simulate(cand.reshape(-1, _genes.G), character=character, grids=False)
    ok = sim.feasible.reshape(len(rows), -1)[:, order]
    found = ok.any(axis=1)
    pick = order[np.argmax(ok, axis=1)]
    out = genes.copy()
    out[rows[found]] = cand[found, pick[found]]
    return out, found


def smoothstep(x) -> np.ndarray:
    """3x² − 2x³ on [0, 1] (zero slope at both ends), clipped outside."""
    x = np.clip(np.asarray(x, np.float64), 0.0, 1.0)
    return x * x * (3 - 2 * x)


def slerp(a: np.ndarray, b: np.ndarray, s) -> np.ndarray:
    """Spherical interpolation of unit quaternions, the short way.

    Parameters
    ----------
    a, b : (..., 4) float64, x y z w
    s : (...) float64
        0 gives ``a``, 1 gives ``b`` (or −b, the same rotation, in ``a``'s hemisphere).

    Returns
    -------
    (..., 4) float64, unit
    """
    s = np.asarray(s, np.float64)[..., None]
    d = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(d < 0, -b, b)  # one hemisphere: the short way round
    d = np.clip(np.abs(d), 0.0, 1.0)
    theta = np.arccos(d)
    small = theta < 1e-6
    sin_t = np.where(small, 1.0, np.sin(theta))
    wa = np.where(small, 1 - s, np.sin((1 - s) * theta) / sin_t)
    wb = np.where(small, s, np.sin(s * theta) / sin_t)
    q = wa * a + wb * b
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _pad(arrays, n_max: int) -> np.ndarray:
    """Stack per-cycle arrays (n_k + 1, ...) into (K, n_max + 1, ...), repeating the last."""
    out = []
    for a in arrays:  # over cycles (K is small), not over frames
        pad = n_max + 1 - len(a)
        out.append(np.concatenate([a, np.repeat(a[-1:], pad, axis=0)]) if pad else a)
    return np.stack(out)


def _at(table: np.ndarray, k: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``table`` (K, N+1, ...) at cycle k, fine position u (F,)."""
    i0 = np.floor(u).astype(np.int64)
    i0 = np.clip(i0, 0, table.shape[1] - 2)
    frac = (u - i0).reshape((-1,) + (1,) * (table.ndim - 2))
    return (1 - frac) * table[k, i0] + frac * table[k, i0 + 1]


def _at_quat(table: np.ndarray, k: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Slerp of quaternion ``table`` (K, N+1, J, 4) at cycle k, fine position u (F,)."""
    i0 = np.clip(np.floor(u).astype(np.int64), 0, table.shape[1] - 2)
    frac = np.broadcast_to((u - i0)[:, None], (len(u), table.shape[2]))
    return slerp(table[k, i0], table[k, i0 + 1], frac)


def _nearest_before(table: np.ndarray, k: np.ndarray, u: np.ndarray) -> np.ndarray:
    i0 = np.clip(np.floor(u + 1e-9).astype(np.int64), 0, table.shape[1] - 1)
    return table[k, i0]


def _both(table: np.ndarray, k: np.ndarray, u: np.ndarray) -> np.ndarray:
    """True where the samples on both sides of u are (a foot on the ground all through)."""
    i0 = np.clip(np.floor(u + 1e-9).astype(np.int64), 0, table.shape[1] - 1)
    i1 = np.clip(np.ceil(u - 1e-9).astype(np.int64), 0, table.shape[1] - 1)
    return table[k, i0] & table[k, i1]


def _flight_start(m: Motion) -> int:
    """Sample index of the last stance sample before the seam (the flight starts after it)."""
    c = m.contact[:-1].any(axis=1)  # the seam sample is already the next touchdown
    return int(np.flatnonzero(c)[-1]) if c.any() else 0


def _warp(fa: float, fb: float, n: int = 256):
    """The seam's time warp: flight progress u ∈ [0, 1] against time, s.

    u advances at d u/dt = (1 − s)/F_a + s/F_b with s = smoothstep(u), so the blend starts at
    cycle a's own rate (its flight lasts F_a) and ends at cycle b's (F_b): both flights are
    registered event to event (toe-off to touchdown) and no velocity jumps at either end.

    Returns
    -------
    u, t : (n + 1,) float64
        Matching samples of progress and time since the window start (t[-1] its length).
    """
    u = np.linspace(0.0, 1.0, n + 1)
    sw = smoothstep(u)
    dt_du = 1.0 / ((1 - sw) / fa + sw / fb)
    t = np.r_[0.0, np.cumsum(0.5 * (dt_du[1:] + dt_du[:-1]) * np.diff(u))]
    return u, t


def stitch(cycles: list[Motion], fps: float, character=None, crossfade: bool = True) -> Motion:
    """Chain steady gait cycles into one run, crossfading each seam (see the module notes).

    Each seam is the flight before cycle k's left touchdown: from the outgoing cycle's last
    stance sample (toe-off) to the incoming cycle's touchdown. The two flights are registered
    by a time warp (:func:`_warp`), so the crossfade never blends a foot on the ground with a
    foot in the air and no stance foot slides.

    Parameters
    ----------
    cycles : list of K Motion
        One looped cycle each (``cycles == 1``, last sample the seam), all at the same sample
        rate and of the same skeleton (joint names, parents, offsets), starting at the left
        touchdown (phase 0). A fine sample rate (:data:`FINE_FPS`) keeps the resampling exact.
    fps : float
        Output frames per second.
    character : Character, optional
        For the current CM (eq 10) of the posed skeleton (default:
        :func:`runner_usd.character.default_character`).
    crossfade : bool
        False: a hard cut at each touchdown instead (for comparison).

    Returns
    -------
    Motion
        ``looped`` False, ``cycles`` K, ``gene`` the first cycle's, ``period`` and
        ``stride_length`` the means per cycle. ``extra`` holds ``cycle_start`` (K+1,) s (the
        last entry is the end), ``cycle_speed`` (K,) m/s, ``seam_windows`` (K−1, 2) s (start
        and end of each crossfade), ``blend_weight`` (F,) (0 outside the windows) and
        ``cycle`` (F,) int (the cycle each frame's pose comes from, mostly).
    """
    K = len(cycles)
    if K < 1:
        raise ParameterError("cycles", K, "at least one Motion")
    if not (math.isfinite(fps) and 1 <= fps <= 1000):
        raise ParameterError("fps", fps, "[1, 1000] frames per second")
    m0 = cycles[0]
    rate = m0.fps
    for k, m in enumerate(cycles):
        if not (m.looped and m.cycles == 1 and m.num_frames >= 3):
            raise ParameterError("cycles", f"cycle {k}", "one looped cycle (>= 2 frames)")
        if m.fps != rate or m.joint_names != m0.joint_names or m.parents != m0.parents:
            raise ParameterError("cycles", f"cycle {k}", "the first cycle's rate and skeleton")
        if np.abs(m.joint_offsets - m0.joint_offsets).max() > 1e-9:
            raise ParameterError("cycles", f"cycle {k}: a body of another size",
                                 "one body for the whole run (equal leg lengths)")
    character = character or default_character()
    n = np.array([m.num_frames - 1 for m in cycles])  # sample intervals per cycle
    P = n / rate  # (K,) s, each cycle's duration
    v = np.array([(m.root_translation[-1, 0] - m.root_translation[0, 0]) / p
                  for m, p in zip(cycles, P, strict=True)])  # (K,) m/s, mean forward speed
    toe = np.array([_flight_start(m) for m in cycles]) / rate  # (K,) s, local toe-off time
    if not crossfade:
        toe = P.copy()

    # The timeline: cycle k is pure from its start S[k] (local 0) to S[k] + toe[k]; then the
    # seam window of length L[k+1] ends at S[k+1] (the next cycle's touchdown).
    warps = [None] + [_warp(P[k - 1] - toe[k - 1], P[k] - toe[k]) if crossfade else None
                      for k in range(1, K)]
    L = np.array([0.0] + [w[1][-1] if w else 0.0 for w in warps[1:]])  # (K,) s
    S = np.zeros(K + 1)
    for k in range(1, K):  # over seams (K is small)
        S[k] = S[k - 1] + toe[k - 1] + L[k]
    S[K] = S[K - 1] + P[K - 1]

    F = int(math.floor(S[K] * fps + 1e-6)) + 1
    t = np.arange(F) / fps
    own = np.clip(np.searchsorted(S, t, side="right") - 1, 0, K - 1)  # (F,) cycle started last
    ka = own.copy()
    kb = own.copy()
    tau_a = np.minimum(t - S[own], P[own])  # local time in cycle a
    tau_b = tau_a.copy()
    s = np.zeros(F)
    for k in range(1, K):  # the window before seam k: cycle k-1 (a) fades into cycle k (b)
        if not crossfade:
            break
        w0 = S[k] - L[k]
        sel = (t >= w0) & (t < S[k])
        if not sel.any():
            continue
        u = np.interp(t[sel] - w0, warps[k][1], warps[k][0])
        ka[sel], kb[sel] = k - 1, k
        tau_a[sel] = toe[k - 1] + u * (P[k - 1] - toe[k - 1])
        tau_b[sel] = toe[k] + u * (P[k] - toe[k])  # cycle k's own flight, before its start
        s[sel] = smoothstep(u)
    ua, ub = tau_a * rate, tau_b * rate  # fractional sample positions

    def residual(a, m, vk):  # (n+1, ..., 3) minus the cycle's own travel v·τ along x
        r = np.array(a, np.float64)
        r[..., 0] -= (vk * (m.times - m.times[0])).reshape((-1,) + (1,) * (r.ndim - 2))
        return r

    nm = int(n.max())
    Q = _pad([hemisphere_align(m.joint_rotations, axis=0) for m in cycles], nm)
    R = _pad([residual(m.root_translation, m, vk) for m, vk in zip(cycles, v, strict=True)], nm)
    CT = _pad([residual(m.cm_target, m, vk) for m, vk in zip(cycles, v, strict=True)], nm)
    C = _pad([m.contact for m in cycles], nm)
    M = _pad([m.mode for m in cycles], nm)

    J = m0.num_joints
    q = slerp(_at_quat(Q, ka, ua), _at_quat(Q, kb, ub), np.broadcast_to(s[:, None], (F, J)))
    q = hemisphere_align(q, axis=0)
    s3 = s[:, None]
    res = (1 - s3) * _at(R, ka, ua) + s3 * _at(R, kb, ub)
    cmt = (1 - s3) * _at(CT, ka, ua) + s3 * _at(CT, kb, ub)
    vel = (1 - s) * v[ka] + s * v[kb]  # (F,) m/s, forward
    # D(t) = ∫ v dt by the trapezoid rule: exact (linear) where v is constant
    D = np.r_[0.0, np.cumsum(0.5 * (vel[1:] + vel[:-1]) / fps)]
    root = res.copy()
    root[:, 0] += D
    cmt[:, 0] += D
    pa, pb = tau_a / P[ka], tau_b / P[kb]  # the model's phase, τ / P: 0 at the left touchdown
    phase = (pa + s * (((pb - pa + 0.5) % 1.0) - 0.5)) % 1.0
    take_b = s >= 0.5
    contact = np.where(take_b[:, None], _both(C, kb, ub), _both(C, ka, ua))
    mode = np.where(take_b, _nearest_before(M, kb, ub), _nearest_before(M, ka, ua))

    out = Motion(
        fps=float(fps), times=t, joint_names=m0.joint_names, joint_roles=m0.joint_roles,
        parents=m0.parents,
        joint_offsets=m0.joint_offsets.copy(), root_translation=root, joint_rotations=q,
        feet=np.zeros((F, 2, 3)), contact=contact.astype(bool), mode=mode.astype(np.int8),
        phase=phase, cm_target=cmt, cm_current=np.zeros((F, 3)), gene=m0.gene.copy(),
        period=float(S[K] / K), stride_length=float((root[-1, 0] - root[0, 0]) / K),
        looped=False, cycles=K, mass=float(np.mean([m.mass for m in cycles])),
        extra={"cycle_start": S, "cycle_speed": v,
               "seam_windows": np.stack([S[1:K] - L[1:], S[1:K]], axis=-1).reshape(-1, 2),
               "blend_weight": s, "cycle": np.where(take_b, kb, ka).astype(np.int64)})
    pos = out.joint_positions()
    if out.has_joints("l_ankle", "r_ankle"):
        out.feet = pos[:, [out.joint("l_ankle"), out.joint("r_ankle")]]
    masses = np.array([seg.mass_fraction for seg in character.segments])
    out.cm_current = np.einsum("s,fsk->fk", masses, character.segment_com(pos))  # eq 10
    return out


def ramp_motion(a, b, cycles: int, fps: float = 24.0, character=None,
                repair: bool = True) -> Motion:
    """The speed ramp from gene ``a`` to gene ``b`` over ``cycles`` gait cycles.

    Parameters
    ----------
    a, b : (G,) float64
        Start and end genes (same leg length).
    cycles : int
        K >= 2 cycles; cycle k runs the gene ``k / (K - 1)`` of the way from a to b.
    fps : float
        Output frames per second.
    character : Character, optional
    repair : bool
        Run a blend that has no steady cycle on the nearest gene that has one
        (:func:`repair_genes`); False: refuse.

    Returns
    -------
    Motion
        See :func:`stitch`; ``extra`` also holds ``ramp_genes`` (K, G, the genes run),
        ``ramp_blend`` (K, G, the blends), ``ramp_weights`` (K,) and ``ramp_repaired`` (the
        indices of the cycles whose gene is not the blend).

    Raises
    ------
    ParameterError
        Bad genes, cycles or fps, or genes of differently sized bodies.
    RampInfeasibleError
        An intermediate gene is invalid (e.g. α crosses the eq 8 singularity) or has no
        steady cycle (and no repair found one); the message names the first such cycle, its
        weight and speed.
    """
    ga = np.asarray(a, np.float64).reshape(-1)
    gb = np.asarray(b, np.float64).reshape(-1)
    for name, g in (("A", ga), ("B", gb)):
        if g.shape != (_genes.G,):
            raise ParameterError(f"gene {name}", f"shape {g.shape}", f"({_genes.G},)")
        _genes.check(g[None], where=f"gene {name}")
    if not (isinstance(fps, int | float) and math.isfinite(fps) and 1 <= fps <= 1000):
        raise ParameterError("fps", fps, "[1, 1000] frames per second")
    il = _genes.INDEX["leg_length"]
    if ga[il] != gb[il]:
        raise ParameterError("leg_length", f"{ga[il]:g} m (A) vs {gb[il]:g} m (B)",
                             "the same leg length in both genes (one skeleton for the run)")
    w = ramp_weights(cycles)
    G = blend_genes(ga, gb, w)
    K = len(G)
    speed = G[:, _genes.INDEX["speed"]]

    def where(k):
        return f"cycle {k + 1} of {K} (weight {w[k]:.3g}, speed {speed[k]:.3g} m/s)"

    try:
        _genes.check(G)
    except ParameterError as e:
        k = int(e.where.split()[-1]) if e.where.startswith("individual") else 0
        raise RampInfeasibleError(f"{where(k)}: invalid gene ({e.name} = {e.value!r}; allowed: "
                                  f"{e.allowed})") from None
    sim = simulate(G, character=character)  # all K cycles in one batch
    bad = np.flatnonzero(~sim.feasible)
    run = G
    ends = bad[(bad == 0) | (bad == K - 1)]  # A and B themselves: the user's genes, not repaired
    if len(bad) and repair and not len(ends):
        run, found = repair_genes(G, bad, character=sim.character)
        if found.all():
            sim = simulate(run, character=character)
            bad = np.flatnonzero(~sim.feasible)  # none: each repaired gene was simulated
        else:
            bad = bad[~found]
    if len(bad):
        k = int(bad[0])
        more = f"; {len(bad)} of {K} cycles infeasible" if len(bad) > 1 else ""
        fix = " and no repair found one" if repair and not len(ends) else ""
        raise RampInfeasibleError(f"{where(k)} has no steady cycle "
                                  f"({REASONS[int(sim.reason[k])]}){fix}{more}")
    rate = FINE_FPS if fps <= FINE_FPS else float(fps)
    parts = [sim.motion(k, fps=rate, cycles=1) for k in range(K)]  # one Motion per cycle
    out = stitch(parts, fps, character=sim.character)
    out.extra.update(ramp_genes=run, ramp_blend=G, ramp_weights=w,
                     ramp_repaired=np.flatnonzero(np.any(run != G, axis=1)))
    return out
