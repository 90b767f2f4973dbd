"""Leg geometry of the two-leg hopper (§3.1.2 eq 5, §3.2 eq 6–8), batched.

A leg is described in its sagittal plane by the angle φ of FOOT − HIP from the downward vertical
(positive: foot ahead of the hip; the paper's θ_c) and the hip-to-foot distance d. The knee of a
two-segment leg (thigh t, shank s, t + s = l) follows from the law of cosines; with t = s this
is the paper's eq 5, θ = acos(d/l).
"""

from __future__ import annotations

import numpy as np

__all__ = ["hip_angle", "shank_angle", "hip_cosine", "shank_cosine", "length_from_hip_angle",
           "blend_linear", "blend_swing", "leg_angles", "direction", "swing_share", "foot_pitch",
           "TOE_OFF_PITCH", "PITCH_PEAK"]

# The foot in swing (a departure: the paper's foot is a point). Runners leave the ground on
# their toes with the ankle plantarflexed by about 20–30° (Novacheck 1998, Gait & Posture
# 7:77–95), the foot's plantarflexion peaking just after toe-off and returning to neutral for a
# flat-footed (midfoot) landing. Kinematic only: the hopper and the balance rule keep the foot
# flat, and the foot's pitch changes none of the dynamics.
TOE_OFF_PITCH = np.radians(25.0)  # rad, toes down, at the peak
PITCH_PEAK = 0.2  # 1, the peak's place in the swing (takeoff 0, next touchdown 1)


def hip_cosine(d, thigh, shank):
    """cos θ_l of :func:`hip_angle` (clipped into [−1, 1]); the thigh's direction needs no trig."""
    d = np.clip(d, 1e-9, thigh + shank)
    c = (d * d + thigh * thigh - shank * shank) / (2 * d * thigh)
    return np.clip(c, -1.0, 1.0)


def shank_cosine(d, thigh, shank):
    """Cosine of :func:`shank_angle` (clipped into [−1, 1])."""
    d = np.clip(d, 1e-9, thigh + shank)
    c = (d * d + shank * shank - thigh * thigh) / (2 * d * shank)
    return np.clip(c, -1.0, 1.0)


def hip_angle(d, thigh, shank):
    """Angle at the hip between thigh and the hip–foot line (eq 5, θ_l), rad.

    Eq 5 prints θ = acos(d/l) for equal segments; for unequal ones the law of cosines gives
    acos((d² + t² − s²) / (2 d t)). d is clipped into the reachable range; callers flag d > l.
    """
    return np.arccos(hip_cosine(d, thigh, shank))


def shank_angle(d, thigh, shank):
    """Angle at the foot between shank and the foot–hip line, rad (law of cosines)."""
    return np.arccos(shank_cosine(d, thigh, shank))


def length_from_hip_angle(theta_l, thigh, shank):
    """Hip-to-foot distance d for a hip angle θ_l (the inverse of :func:`hip_angle`), m.

    d = t cos θ_l + √(s² − t² sin² θ_l); with t = s this is d = l cos θ_l (eq 5 inverted).
    """
    sin_t = np.sin(theta_l)
    return thigh * np.cos(theta_l) + np.sqrt(np.maximum(shank**2 - (thigh * sin_t) ** 2, 0.0))


def blend_linear(t, T):
    """B_l(t) = t / T (eq 7)."""
    return t / T


def blend_swing(t, T, alpha):
    """B_c(t) of eq 8, with the misprint corrected (errata).

    B_c(t) = t² / (T² (1 − 2α)) − 2α t / (T (1 − 2α)): B_c(0) = 0, B_c(T) = 1, extremum at
    t = α·T. The paper prints the second denominator as "T + (1 − 2α)", which breaks
    B_c(T) = 1. α = 0.5 is singular; genes.check rejects a band around it before we get here.
    """
    u = t / T
    return (u * u - 2 * alpha * u) / (1 - 2 * alpha)


def direction(angle):
    """Unit vector at ``angle`` from the downward vertical, forward positive: (sin a, −cos a)."""
    return np.sin(angle), -np.cos(angle)


def leg_angles(phi, d, thigh, shank):
    """World angles of thigh and shank (from the downward vertical, + forward) and the knee flexion.

    Parameters
    ----------
    phi : array
        Angle of FOOT − HIP from the downward vertical, rad.
    d : array
        Hip-to-foot distance, m.

    Returns
    -------
    thigh_angle, shank_angle, knee_flexion : arrays, rad
        knee_flexion ≥ 0; the shank's world angle is thigh_angle − knee_flexion.
    """
    a = hip_angle(d, thigh, shank)
    b = shank_angle(d, thigh, shank)
    return phi + a, phi - b, a + b


def swing_share(t, stance_start, stance_end, period=None):
    """Each time's place in its leg's swing: 0 at takeoff, 1 at the next touchdown; NaN in
    stance and where a swing is not bounded by two stances.

    Parameters
    ----------
    t : (F,) float64
        Times, s (cycle times of a steady run).
    stance_start, stance_end : (n,) float64
        The leg's touchdowns and takeoffs, s, in order.
    period : float, optional
        A steady cycle's duration, s: the last swing runs to the first touchdown of the next
        cycle.

    Returns
    -------
    (F,) float64
    """
    t = np.asarray(t, dtype=np.float64)
    out = np.full(t.shape, np.nan)
    starts = list(stance_start[1:]) + ([stance_start[0] + period] if period else [])
    for a, b in zip(stance_end, starts, strict=False):  # over the leg's few swings
        if period:
            u = np.mod(t - a, period)
            inside = u < b - a
        else:
            u = t - a
            inside = (u > 0) & (t < b)
        out = np.where(inside, u / (b - a), out)
    return out


def foot_pitch(share, ankle_y, toe, peak: float = TOE_OFF_PITCH, start=0.0):
    """The foot's pitch in swing (toes down, rad): a smooth change from ``start`` (the pitch at
    takeoff) to ``peak`` by :data:`PITCH_PEAK` of the swing and back to 0 at touchdown, no more
    than keeps the toe tip on or above the ground.

    Parameters
    ----------
    share : (F,) float64
        :func:`swing_share` (NaN: stance, flat foot).
    ankle_y : (F,) float64
        The ankle's height over the ground, m.
    toe : (2,) float64
        The toe tip from the ankle with the foot flat (x forward, y down to the ground), m.
    start : float or (F,) float64
        The pitch at takeoff, rad (the heel-up foot of runner_usd.model.foot).

    Returns
    -------
    (F,) float64, rad, ≥ 0
    """
    s = np.nan_to_num(np.asarray(share, dtype=np.float64), nan=0.0)
    up = np.clip(s / PITCH_PEAK, 0.0, 1.0)
    down = np.clip((s - PITCH_PEAK) / (1.0 - PITCH_PEAK), 0.0, 1.0)
    smooth = np.where(s < PITCH_PEAK, up * up * (3 - 2 * up),
                      1.0 - down * down * (3 - 2 * down))
    psi = np.where(s < PITCH_PEAK, start + (peak - start) * smooth, peak * smooth)
    # toe tip height ankle_y + toe_y cos ψ − toe_x sin ψ ≥ 0 (toe_y < 0): the largest ψ
    r = np.hypot(toe[0], toe[1])
    limit = np.arcsin(np.clip(np.asarray(ankle_y) / r, -1.0, 1.0)) - np.arctan2(-toe[1], toe[0])
    return np.clip(np.minimum(psi, limit), 0.0, None)
