"""Motion: one runner's animation as plain arrays, sampled at frames.

A Motion is what the model hands to everything downstream (gait metrics, USD writing). It holds
no simulation state and knows nothing of USD. Axes: x forward, y up, z to the runner's right;
lengths in m, times in s, quaternions x y z w.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from .rotation import quat_to_matrix

__all__ = ["Motion", "MODE_NAMES"]

# Per-frame mode codes: the supporting leg, or the flight that follows its stance.
MODE_NAMES = ("stance_l", "flight_after_l", "stance_r", "flight_after_r")


@dataclass
class Motion:
    """One individual's animation.

    Attributes
    ----------
    fps : float
        Frames per second of the samples.
    times : (F,) float64
        Sample times, s, starting at 0.
    joint_names : tuple of str, length J
        What the skeleton calls its joints.
    parents : tuple of int, length J
        Parent index of each joint (-1 for the root, the pelvis).
    joint_offsets : (J, 3) float64
        Rest translation of each joint relative to its parent, m (scaled to the gene's leg).
        The root's entry is its rest position in the world.
    root_translation : (F, 3) float64
        World position of the root joint (pelvis), m.
    joint_rotations : (F, J, 4) float64
        Local rotation of each joint relative to its parent frame, quaternion x y z w; the root's
        is its world rotation. Successive frames lie in the same hemisphere.
    feet : (F, 2, 3) float64
        World positions of the left and right ankle (the hopper's FOOT points), m.
    contact : (F, 2) bool
        Whether the left / right foot is on the ground.
    mode : (F,) int8
        Index into :data:`MODE_NAMES`.
    phase : (F,) float64
        Gait-cycle phase in [0, 1): 0 at left touchdown.
    cm_target, cm_current : (F, 3) float64
        Target (eq 9) and current (eq 10) centre of mass, m.
    gene : (G,) float64
        The gene that made this motion.
    period : float
        Duration of one gait cycle (two steps) in the clip, s (a looped cycle is retimed to a
        whole number of frames, so this can differ slightly from the simulated cycle).
    stride_length : float
        Forward travel per cycle, m.
    looped : bool
        True when the samples are exactly whole cycles and the last frame is the seam, i.e.
        its pose and velocity equal the first frame's (root advanced by ``cycles`` strides).
    cycles : int
        Number of gait cycles covered.
    mass : float
        Body mass, kg.
    extra : dict of str to array
        Optional data: e.g. ``average_velocity`` for in-place motions.
    joint_roles : tuple of str, length J, or ()
        The role of each joint (:data:`runner_usd.roles.ROLES`); () when the joint names are
        the roles (a skeleton read from a file that records no body).
    """

    fps: float
    times: np.ndarray
    joint_names: tuple
    parents: tuple
    joint_offsets: np.ndarray
    root_translation: np.ndarray
    joint_rotations: np.ndarray
    feet: np.ndarray
    contact: np.ndarray
    mode: np.ndarray
    phase: np.ndarray
    cm_target: np.ndarray
    cm_current: np.ndarray
    gene: np.ndarray
    period: float
    stride_length: float
    looped: bool
    cycles: int
    mass: float
    extra: dict = field(default_factory=dict)
    joint_roles: tuple = ()

    @property
    def num_frames(self) -> int:
        return len(self.times)

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    def joint(self, role: str) -> int:
        """The index of the joint that plays ``role`` (ValueError when none does)."""
        return (self.joint_roles or self.joint_names).index(role)

    def has_joints(self, *roles: str) -> bool:
        """Whether a joint plays each of ``roles``."""
        return all(r in (self.joint_roles or self.joint_names) for r in roles)

    def local_matrices(self) -> np.ndarray:
        """Local joint transforms, (F, J, 4, 4) float64, column-vector convention."""
        F, J = self.num_frames, self.num_joints
        m = np.zeros((F, J, 4, 4))
        m[..., :3, :3] = quat_to_matrix(self.joint_rotations)
        m[..., :3, 3] = self.joint_offsets[None]
        m[:, 0, :3, 3] = self.root_translation
        m[..., 3, 3] = 1.0
        return m

    def world_matrices(self) -> np.ndarray:
        """World joint transforms by forward kinematics, (F, J, 4, 4) float64, column vectors."""
        local = self.local_matrices()
        world = np.empty_like(local)
        for j, p in enumerate(self.parents):  # over joints (J is small), not individuals
            world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
        return world

    def joint_positions(self) -> np.ndarray:
        """World joint positions, (F, J, 3) float64, m."""
        return self.world_matrices()[..., :3, 3]

    def in_place(self) -> Motion:
        """The same motion with the average forward travel removed.

        The hips stay over the origin on average; the cycle's mean velocity is kept in
        ``extra["average_velocity"]`` (m/s, (3,)) for game engines that drive root motion.
        """
        v = np.array([self.stride_length / self.period, 0.0, 0.0])
        shift = self.times[:, None] * v[None, :]
        out = replace(self, root_translation=self.root_translation - shift,
                      feet=self.feet - shift[:, None, :],
                      cm_target=self.cm_target - shift, cm_current=self.cm_current - shift,
                      extra={**self.extra, "average_velocity": v, "in_place": True})
        return out

    def save_npz(self, path) -> None:
        """Write all arrays to an .npz (for fixtures and caching)."""
        data = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "extra":
                for k, x in v.items():
                    data[f"extra.{k}"] = np.asarray(x)
            else:
                data[f.name] = np.asarray(v)
        np.savez(path, **data)

    @classmethod
    def load_npz(cls, path) -> Motion:
        with np.load(path, allow_pickle=False) as z:
            kw, extra = {}, {}
            for k in z.files:
                if k.startswith("extra."):
                    extra[k[6:]] = z[k]
                else:
                    kw[k] = z[k]
        for k in ("fps", "period", "stride_length", "mass"):
            kw[k] = float(kw[k])
        kw["cycles"] = int(kw["cycles"])
        kw["looped"] = bool(kw["looped"])
        kw["joint_names"] = tuple(str(x) for x in kw["joint_names"])
        kw["joint_roles"] = tuple(str(x) for x in kw.get("joint_roles", ()))
        kw["parents"] = tuple(int(x) for x in kw["parents"])
        return cls(**kw, extra=extra)
