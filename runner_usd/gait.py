"""Gait metrics of a Motion: what a reviewer reads beside every clip.

Computed from the Motion's arrays alone (so they can be recomputed from a USD file's samples).
They resolve time to the Motion's frame rate: the toolkit computes them from a 240 fps Motion
of the same cycle, which resolves contact and peak force finely.
"""

from __future__ import annotations

import numpy as np

from .constants import STANDARD_GRAVITY
from .motion import Motion

__all__ = ["metrics", "METRIC_UNITS"]

METRIC_UNITS = {
    "contact_time": "s", "flight_time": "s", "step_frequency": "steps/min",
    "stride_frequency": "strides/min", "stride_length": "m", "duty_factor": "1",
    "cm_vertical_excursion": "m", "peak_vertical_force": "body weights",
    "trunk_lean": "deg", "foot_slide": "m", "average_velocity": "m/s",
    "knee_lift": "deg", "arm_swing": "deg",
}
_G = STANDARD_GRAVITY  # m/s²


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs of the True runs of a 1-D mask (end exclusive)."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def metrics(motion: Motion) -> dict[str, float]:
    """Gait metrics of one motion, in the units of :data:`METRIC_UNITS`.

    contact and flight time are per step; duty factor is one foot's contact share of the
    stride; peak vertical force is m·(ÿ − g) / (m·|g|) at the pelvis (the hopper's mass); trunk lean
    is the mean forward pitch of the spine (+: forward); foot slide is the largest horizontal
    travel of a foot's pinned point while it is in contact, the ankle or the toe tip, whichever
    moved less (0 when the feet are pinned). Knee lift is the left thigh's (hip to knee) peak
    angle forward of straight down; arm swing the range of the left upper arm's (shoulder to
    elbow) angle forward of straight down over the clip; both in the plane of travel and the
    world's up axis, y (0 without those joints). They are what a brisker run changes besides
    its cadence.
    """
    fps = motion.fps
    dt = 1.0 / fps
    F = motion.num_frames
    # The seam frame of a looped clip repeats frame 0; leave it out of the counts.
    n = F - 1 if motion.looped else F
    contact = motion.contact[:n]
    any_contact = contact.any(axis=1)
    duration = n * dt
    steps = 2 * motion.cycles if motion.looped else max(1, len(_runs(any_contact)))
    contact_time = np.sum(any_contact) * dt / steps
    flight_time = np.sum(~any_contact) * dt / steps
    stride_time = duration / (steps / 2)
    duty = np.mean(contact[:, 0]) if n else 0.0
    y = motion.cm_current[:, 1]
    # Vertical force from the pelvis, the hopper's mass point (eq 2): the whole-body CM also
    # carries the limbs' rate jumps at phase switches, which are not ground force.
    yp = motion.root_translation[:, 1]
    acc = (yp[2:] - 2 * yp[1:-1] + yp[:-2]) / (dt * dt)
    peak_force = float(np.max(1.0 + acc / _G)) if len(acc) else 1.0
    spine = motion.joint("spine")
    q = motion.joint_rotations[:n, spine]
    # forward pitch of the trunk's up axis: rotate (0, 1, 0) and read its x
    x, yq, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    up_x = 2 * (x * yq - z * w)
    up_y = 1 - 2 * (x * x + z * z)
    lean = float(np.degrees(np.mean(np.arctan2(up_x, up_y))))
    # The slide of the point a foot in contact is pinned at: its ankle while it is flat, its
    # toe tip once the heel rises (runner_usd.model.foot); a foot that slides moves both.
    slide = 0.0
    points = [motion.feet]
    if motion.has_joints("l_toe", "r_toe"):
        points.append(motion.joint_positions()[:, [motion.joint("l_toe"), motion.joint("r_toe")]])
    for k in range(2):
        for a, b in _runs(motion.contact[:, k]):
            travel = [float(np.max(np.linalg.norm(p[a:b, k][:, [0, 2]] - p[a, k][[0, 2]],
                                                  axis=1))) for p in points]
            slide = max(slide, min(travel))
    travel = motion.root_translation[-1, 0] - motion.root_translation[0, 0]
    span = motion.times[-1] - motion.times[0]
    lift = swing = 0.0
    if motion.has_joints("l_hip", "l_knee", "l_shoulder", "l_elbow"):
        pos = motion.joint_positions()[:n]
        ahead = np.sign(travel) if travel else 1.0  # +x, the model's travel, or back along it

        def forward_of_down(a, b):  # deg, the segment a → b's angle forward of straight down
            d = pos[:, motion.joint(b)] - pos[:, motion.joint(a)]
            return np.degrees(np.arctan2(ahead * d[:, 0], -d[:, 1]))

        lift = float(np.max(forward_of_down("l_hip", "l_knee")))
        swing = float(np.ptp(forward_of_down("l_shoulder", "l_elbow")))
    return {
        "contact_time": float(contact_time),
        "flight_time": float(flight_time),
        "step_frequency": float(60.0 * steps / duration) if duration else 0.0,
        "stride_frequency": float(60.0 / stride_time) if stride_time else 0.0,
        "stride_length": float(motion.stride_length),
        "duty_factor": float(duty),
        "cm_vertical_excursion": float(np.ptp(y)),
        "peak_vertical_force": peak_force,
        "trunk_lean": lean,
        "foot_slide": slide,
        "average_velocity": float(travel / span) if span else 0.0,
        "knee_lift": lift,
        "arm_swing": swing,
    }
