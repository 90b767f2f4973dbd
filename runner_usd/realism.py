"""Published human running data: the ranges every delivered gait is checked against.

One home for the reference values (the realism benchmark and the tests import them). Each range
is an approximate band of the published means for adult recreational to trained runners, with
its source beside it; read the sources before relying on a digit. Rows are keyed by the speed
they were measured at: this is reference data, not a model — nothing in the objective reads it.

Sources:
  [C88] Cavagna, Franzetti, Heglund & Willems 1988, J Physiol 399:81–92.
  [D12] Dorn, Schache & Pandy 2012, J Exp Biol 215:1944–1956 (3.5–9 m/s).
  [W00] Weyand, Sternlight, Bellizzi & Wright 2000, J Appl Physiol 89:1991–1999.
  [K96] Keller et al. 1996, Clin Biomech 11:253–259 (vertical ground reaction force vs speed).
  [FG96] Farley & González 1996, J Biomech 29:181–186; [MC90] McMahon & Cheng 1990, J Biomech
  23 Suppl 1:65–78 (leg stiffness nearly constant with speed).
  [N98] Novacheck 1998, Gait & Posture 7:77–95 (trunk and knee kinematics; the swing knee
  folds to about 90° running and 105° sprinting, more in elite sprinters).
  [F17] Fukuchi, Fukuchi & Duarte 2017, PeerJ 5:e3298 (running kinematics, 2.5–4.5 m/s: peak
  stance knee flexion about 40–47°).
"""

from __future__ import annotations

import numpy as np

from . import genes as G
from .constants import STANDARD_GRAVITY
from .gait import metrics

__all__ = ["METRICS", "RANGES", "SPEEDS", "human_range", "human_range_at", "leg_stiffness",
           "gait_summary"]

# metric -> (label, unit, source)
METRICS = {
    "contact_time": ("contact time", "s", "D12, W00"),
    "step_frequency": ("cadence", "steps/min", "D12, C88"),
    "peak_vertical_force": ("peak vertical force", "BW", "K96, W00"),
    "duty_factor": ("duty factor", "1", "D12, C88"),
    "cm_vertical_excursion": ("CoM vertical excursion", "m", "C88"),
    "leg_stiffness": ("leg stiffness", "kN/m", "FG96, MC90"),
    "trunk_lean": ("trunk lean (+ forward)", "deg", "N98"),
    "knee_flexion_touchdown": ("knee flexion at touchdown", "deg", "N98"),
    "knee_flexion_stance": ("peak knee flexion in stance", "deg", "N98, F17"),
    "knee_flexion_swing": ("peak knee flexion in swing", "deg", "N98"),
}

# speed (m/s) -> metric -> (low, high). 2 m/s, a slow jog, continues the 3 m/s trend of the same
# sources (longer contacts, lower cadence and force); leg stiffness, trunk lean and knee flexion
# at touchdown and in stance are bands for all speeds.
_ALL = {"leg_stiffness": (7.0, 20.0), "trunk_lean": (2.0, 15.0),
        "knee_flexion_touchdown": (10.0, 30.0), "knee_flexion_stance": (35.0, 50.0),
        "knee_flexion_swing": (75.0, 130.0)}
RANGES = {
    2.0: {"contact_time": (0.28, 0.36), "step_frequency": (150, 170),
          "peak_vertical_force": (2.0, 2.6), "duty_factor": (0.35, 0.45),
          "cm_vertical_excursion": (0.06, 0.10), **_ALL},
    3.0: {"contact_time": (0.25, 0.30), "step_frequency": (160, 175),
          "peak_vertical_force": (2.2, 2.7), "duty_factor": (0.35, 0.40),
          "cm_vertical_excursion": (0.07, 0.10), **_ALL},
    5.0: {"contact_time": (0.17, 0.21), "step_frequency": (175, 190),
          "peak_vertical_force": (2.5, 2.9), "duty_factor": (0.27, 0.33),
          "cm_vertical_excursion": (0.05, 0.08), **_ALL},
    7.0: {"contact_time": (0.13, 0.16), "step_frequency": (190, 210),
          "peak_vertical_force": (2.8, 3.5), "duty_factor": (0.22, 0.28),
          "cm_vertical_excursion": (0.04, 0.06), **_ALL},
    10.0: {"contact_time": (0.09, 0.12), "step_frequency": (230, 280),
           "peak_vertical_force": (3.0, 4.5), "duty_factor": (0.17, 0.23),
           "cm_vertical_excursion": (0.03, 0.05), **_ALL},
}
SPEEDS = tuple(sorted(RANGES))


def human_range(speed: float, metric: str) -> tuple[float, float]:
    """The published band of ``metric`` at ``speed`` (a row of :data:`RANGES`), (low, high)."""
    return RANGES[float(speed)][metric]


def human_range_at(speed: float, metric: str) -> tuple[float, float] | None:
    """The band at any speed within the published ones: linear between the two nearest rows
    (an interpolation, not a measurement); None outside [2, 10] m/s."""
    v = float(speed)
    if not SPEEDS[0] <= v <= SPEEDS[-1]:
        return None
    hi = next(s for s in SPEEDS if s >= v)
    lo = max(s for s in SPEEDS if s <= v)
    if hi == lo:
        return RANGES[lo][metric]
    f = (v - lo) / (hi - lo)
    a, b = RANGES[lo][metric], RANGES[hi][metric]
    return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))


def leg_stiffness(peak_force, drop, speed, contact_time, leg):
    """Leg stiffness as runners' is measured, N/m: the peak vertical force over the leg's
    compression ΔL = Δy + L₀ − √(L₀² − (ẋ·t_c/2)²), Δy the body's drop from touchdown to its
    lowest point and L₀ the standing leg (McMahon & Cheng 1990, J Biomech 23 Suppl 1:65–78;
    Farley & González 1996, J Biomech 29:181–186; Morin et al. 2005, J Appl Biomech
    21:167–180).

    Parameters
    ----------
    peak_force : float, N
    drop : float, m
    speed : float, m/s
    contact_time : float, s
    leg : float, m
        Standing hip-joint height L₀.
    """
    half = 0.5 * speed * contact_time
    dl = drop + leg - np.sqrt(max(leg * leg - half * half, 0.0))
    return float(peak_force / dl) if dl > 0 else float("inf")


def gait_summary(sim, i: int = 0) -> dict[str, float]:
    """The :data:`METRICS` of one individual of a Simulation, in their units.

    The gait metrics come from its 240 fps Motion (:func:`runner_usd.gait.metrics`); leg
    stiffness as the sources measure it (:func:`leg_stiffness`; the spring's κ is the stiffness
    of the model's leg from hip to ankle, not of the sources' leg from hip to ground); the knee
    flexion at touchdown is read from the Motion's knee rotation at the first frame of a
    contact, its peaks in stance (the contact frames) and in swing (the others). Besides, with
    no band: ``horizontal_impulse``, the stance's net horizontal impulse as a share of its
    vertical (:meth:`runner_usd.model.steps.Steps.horizontal_impulse`; 0 in a real steady run).
    """
    m = sim.motion(i, fps=240)
    out = {k: float(v) for k, v in metrics(m).items() if k in METRICS}
    knee = m.joint("l_knee")
    c = m.contact[:, 0]
    first = int(np.argmax(c[1:] & ~c[:-1]) + 1) if (c[1:] & ~c[:-1]).any() else 0
    down = first + int(np.argmax(~c[first:])) if (~c[first:]).any() else len(c)
    y = m.root_translation[first:down, 1]
    hip = float(sim.character.rest_positions[sim.character.joint("l_hip")][1]
                * sim.geometry.scale[i])
    out["leg_stiffness"] = leg_stiffness(out["peak_vertical_force"] * m.mass * STANDARD_GRAVITY,
                                         float(y[0] - y.min()) if len(y) else 0.0,
                                         float(sim.genes[i, G.INDEX["speed"]]),
                                         out["contact_time"], hip) / 1000.0
    q = m.joint_rotations[first, knee]  # x y z w, a rotation about z
    out["knee_flexion_touchdown"] = float(np.degrees(2 * np.arctan2(np.linalg.norm(q[:3]),
                                                                    abs(q[3]))))
    qs = m.joint_rotations[:, knee][c]  # the left knee while its foot is down
    flex = 2 * np.arctan2(np.linalg.norm(qs[:, :3], axis=1), np.abs(qs[:, 3]))
    out["knee_flexion_stance"] = float(np.degrees(flex.max())) if len(flex) else 0.0
    qw = m.joint_rotations[:, knee][~c]  # and while it swings
    fold = 2 * np.arctan2(np.linalg.norm(qw[:, :3], axis=1), np.abs(qw[:, 3]))
    out["knee_flexion_swing"] = float(np.degrees(fold.max())) if len(fold) else 0.0
    out["horizontal_impulse"] = float(sim.steps.take(slice(i, i + 1)).horizontal_impulse()[0])
    return out
