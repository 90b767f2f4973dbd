"""Leg geometry of the two-leg hopper (§3.1.2 eq 5, §3.2 eq 6–8), batched.

A leg is described in its sagittal plane by the angle φ of FOOT − HIP from the downward vertical
(positive: foot ahead of the hip; the paper's θ_c) and the hip-to-foot distance d. The knee of a
two-segment leg (thigh t, shank s, t + s = l) follows from the law of cosines; with t = s this
is the paper's eq 5, θ = acos(d/l).
"""

from __future__ import annotations

import numpy as np

__all__ = ["hip_angle", "shank_angle", "hip_cosine", "shank_cosine", "length_from_hip_angle",
           "blend_linear", "blend_swing", "leg_angles", "direction"]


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
