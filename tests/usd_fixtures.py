"""A synthetic, valid Motion for the USD tests (the model is not needed to test file writing).

The default character runs at 5 m/s with smooth sinusoidal joint rotations: hips, knees,
shoulders and elbows about z (the swing plane), a small spine roll about x and a pelvis twist
about y. Each cycle is 18 frames at 24 fps (0.75 s), and the last frame is the seam: its pose and
velocity equal frame 0's (root advanced by ``cycles`` strides).
"""

from __future__ import annotations

import numpy as np

from runner_usd import genes
from runner_usd.character import default_character
from runner_usd.motion import Motion
from runner_usd.rotation import axis_angle, quat_multiply

SPEED = 5.0  # m/s
PERIOD = 0.75  # s per gait cycle (two steps)
FPS = 24.0  # frames per second; 18 frames per cycle


def synthetic_motion(cycles: int = 1, fps: float = FPS, frames_per_cycle: int | None = None,
                     speed: float = SPEED) -> Motion:
    """A looped Motion of the default character, ``cycles`` whole cycles plus the seam frame."""
    ch = default_character()
    n = frames_per_cycle or int(round(PERIOD * fps))
    period = n / fps
    F = n * cycles + 1
    t = np.arange(F) / fps  # (F,) s
    w = 2 * np.pi / period  # rad/s
    s = np.sin(w * t)
    J = ch.num_joints
    q = np.zeros((F, J, 4))
    q[..., 3] = 1.0
    ix = ch.index

    def z(a):
        return axis_angle(2, a)

    q[:, ix("l_hip")] = z(0.6 * s)
    q[:, ix("r_hip")] = z(-0.6 * s)
    q[:, ix("l_knee")] = z(-0.5 - 0.45 * np.cos(w * t))
    q[:, ix("r_knee")] = z(-0.5 + 0.45 * np.cos(w * t))
    q[:, ix("l_shoulder")] = z(-0.5 * s)
    q[:, ix("r_shoulder")] = z(0.5 * s)
    q[:, ix("l_elbow")] = z(np.full(F, 1.2) + 0.2 * s)
    q[:, ix("r_elbow")] = z(np.full(F, 1.2) - 0.2 * s)
    q[:, ix("spine")] = quat_multiply(axis_angle(0, 0.05 * np.sin(2 * w * t)), z(np.full(F, -0.1)))
    q[:, ix("pelvis")] = axis_angle(1, 0.1 * s)

    offsets = ch.local_offsets
    root = np.zeros((F, 3))
    root[:, 0] = speed * t
    root[:, 1] = offsets[0, 1] - 0.05 + 0.03 * np.cos(2 * w * t)
    gene = genes.default_gene(speed=speed)
    m = Motion(
        fps=float(fps), times=t, joint_names=ch.joint_names, parents=ch.parents,
        joint_offsets=offsets, root_translation=root, joint_rotations=q,
        feet=np.zeros((F, 2, 3)), contact=np.zeros((F, 2), bool), mode=np.zeros(F, np.int8),
        phase=(t / period) % 1.0, cm_target=np.zeros((F, 3)), cm_current=np.zeros((F, 3)),
        gene=gene, period=period, stride_length=speed * period, looped=True, cycles=cycles,
        mass=ch.mass)
    pos = m.joint_positions()
    m.feet = pos[:, [ix("l_ankle"), ix("r_ankle")]]
    m.contact = m.feet[..., 1] < ch.ankle_height + 0.05
    m.cm_current = pos.mean(axis=1)
    m.cm_target = m.cm_current.copy()
    return m


METRICS = {"contact_time": 0.21, "flight_time": 0.165, "stride_length": SPEED * PERIOD,
           "duty_factor": 0.28, "average_velocity": SPEED}
SCORES = {"gamma": 0.125, "effort": 0.75, "eval": 0.4, "feasible": True}
