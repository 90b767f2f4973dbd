"""Balancing the upper body (§3.3, eq 9–13), batched.

The legs come from the hopper; the upper body (trunk, head, arms) rotates about the spine joint
so that the current centre of mass (eq 10) follows the target (eq 9). The error δ (eq 11) drives
the trunk's rotation about z by eq 12–13 and about x from δz; the arms counter-swing to the legs
and join the balancing response; the head keeps part of the trunk's lean compensated.

Sign conventions (x forward, y up, z to the right): Z_b > 0 leans the trunk forward (a world
rotation of −Z_b about z), X_b > 0 rolls it towards +z. The paper writes xd_b = η·(−δz)·h/ẋ; its
z axis points the other way, so in our frame the roll that moves the CM towards the target is
xd_b = η·δz·h/ẋ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["UpperBody", "upper_body", "arm_angles", "upper_moment", "simulate",
           "ARM_SWING", "ARM_BALANCE", "ELBOW_FLEXION", "NECK_COMPENSATION", "MAX_LEAN"]

ARM_SWING = 0.7  # shoulder swing / same-side thigh swing (counter-phase), 1
ARM_BALANCE = 0.5  # shoulder flexion per rad of trunk balance lean, 1
ELBOW_FLEXION = 1.5  # constant elbow flexion of a runner, rad (about 86°)
NECK_COMPENSATION = 0.6  # share of trunk lean the neck undoes to keep the head up, 1
MAX_LEAN = 1.2  # |Z_b| or |X_b| beyond this (rad, ~69°) is a fall: no balanced run


@dataclass
class UpperBody:
    """Upper-body geometry per individual, relative to the spine joint in the trunk frame.

    All positions (B, 3) m at rest; masses (B,) kg.
    """

    spine_offset: np.ndarray  # spine joint above the pelvis (B, 3)
    trunk_com: np.ndarray
    neck: np.ndarray
    head_com: np.ndarray  # relative to the neck
    shoulder_l: np.ndarray
    shoulder_r: np.ndarray
    elbow: np.ndarray  # relative to the shoulder
    upper_arm_com: np.ndarray  # relative to the shoulder
    forearm_com: np.ndarray  # relative to the elbow
    m_trunk: np.ndarray
    m_head: np.ndarray
    m_upper_arm: np.ndarray
    m_forearm: np.ndarray

    @property
    def mass(self) -> np.ndarray:
        return self.m_trunk + self.m_head + 2 * (self.m_upper_arm + self.m_forearm)


def upper_body(character, scale: np.ndarray, mass: np.ndarray) -> UpperBody:
    """Scale the character's upper body to each individual.

    Parameters
    ----------
    character : runner_usd.character.Character
    scale : (B,) float64
        Uniform length scale (leg-length gene / character leg length).
    mass : (B,) float64
        Body mass, kg.
    """
    P = character.rest_positions
    ix = character.index
    seg = {s.name: s for s in character.segments}
    com = character.segment_com(P)
    seg_ix = {s.name: k for k, s in enumerate(character.segments)}
    spine = P[ix("spine")]

    def rel(v):
        return np.asarray(v)[None, :] * scale[:, None]

    return UpperBody(
        spine_offset=rel(spine - P[ix("pelvis")]),
        trunk_com=rel(com[seg_ix["trunk"]] - spine),
        neck=rel(P[ix("neck")] - spine),
        head_com=rel(com[seg_ix["head"]] - P[ix("neck")]),
        shoulder_l=rel(P[ix("l_shoulder")] - spine),
        shoulder_r=rel(P[ix("r_shoulder")] - spine),
        elbow=rel(P[ix("l_elbow")] - P[ix("l_shoulder")]),
        upper_arm_com=rel(com[seg_ix["l_upper_arm"]] - P[ix("l_shoulder")]),
        forearm_com=rel(com[seg_ix["l_forearm"]] - P[ix("l_elbow")]),
        m_trunk=mass * seg["trunk"].mass_fraction,
        m_head=mass * seg["head"].mass_fraction,
        m_upper_arm=mass * seg["l_upper_arm"].mass_fraction,
        m_forearm=mass * seg["l_forearm"].mass_fraction,
    )


def arm_angles(thigh_l, thigh_r, Z):
    """Shoulder flexion of the left and right arm, rad (+: forward).

    The arms counter-swing to the same-side thigh and reach forward with the balance lean Z_b.
    """
    return -ARM_SWING * thigh_l + ARM_BALANCE * Z, -ARM_SWING * thigh_r + ARM_BALANCE * Z


def _rot_z(v, c, s):
    """Rotate (..., 3) vectors about z by the angle with cosine c and sine s (broadcast)."""
    return np.stack([v[..., 0] * c - v[..., 1] * s, v[..., 0] * s + v[..., 1] * c, v[..., 2]], -1)


def upper_moment(geo: UpperBody, Z, X, arm_l, arm_r):
    """Σ mᵢ·pᵢ of the upper body's mass points relative to the spine joint, world axes.

    Parameters
    ----------
    geo : UpperBody with (B, 3) / (B,) fields
    Z, X, arm_l, arm_r : (B,) or (B, Q) float64, rad

    Returns
    -------
    (*Z.shape, 3) float64, kg·m
    """
    ex = (slice(None),) + (None,) * (np.ndim(Z) - 1)

    def f(a):  # (B, 3) -> broadcast against (B, Q, 3)
        return a[ex]

    def m(a):
        return a[ex]

    cn, sn = np.cos(NECK_COMPENSATION * Z)[..., None], np.sin(NECK_COMPENSATION * Z)[..., None]
    head = f(geo.neck) + _rot_z(f(geo.head_com), cn[..., 0], sn[..., 0])
    total = m(geo.m_trunk)[..., None] * f(geo.trunk_com) + m(geo.m_head)[..., None] * head
    ce, se = np.cos(ELBOW_FLEXION), np.sin(ELBOW_FLEXION)
    for sh, a in ((geo.shoulder_l, arm_l), (geo.shoulder_r, arm_r)):
        ca, sa = np.cos(a), np.sin(a)
        ua = f(sh) + _rot_z(f(geo.upper_arm_com), ca, sa)
        elbow = f(sh) + _rot_z(f(geo.elbow), ca, sa)
        cf, sf = ca * ce - sa * se, sa * ce + ca * se  # shoulder + elbow angle
        fa = elbow + _rot_z(f(geo.forearm_com), cf, sf)
        total = total + m(geo.m_upper_arm)[..., None] * ua + m(geo.m_forearm)[..., None] * fa
    # Trunk frame -> world: roll X about x, then lean: a world rotation of −Z about z.
    cx, sx = np.cos(X), np.sin(X)
    rolled = np.stack([total[..., 0], total[..., 1] * cx - total[..., 2] * sx,
                       total[..., 1] * sx + total[..., 2] * cx], -1)
    return _rot_z(rolled, np.cos(Z), -np.sin(Z))


@dataclass
class _Reduced:
    """upper_moment in closed form: C + R_z(a_l)·w_l + R_z(a_r)·w_r + R_z(k·Z)·w_h (trunk frame).

    Each arm is a rigid chain at a fixed elbow angle, so its mass moment about the shoulder is
    one vector rotated by the shoulder angle; likewise the head about the neck. (B,) arrays.
    """

    c: tuple
    wl: tuple
    wr: tuple
    wh: tuple

    @classmethod
    def of(cls, geo: UpperBody) -> _Reduced:
        ce, se = np.cos(ELBOW_FLEXION), np.sin(ELBOW_FLEXION)
        fa = geo.forearm_com
        fa_rot = np.stack([fa[:, 0] * ce - fa[:, 1] * se, fa[:, 0] * se + fa[:, 1] * ce,
                           fa[:, 2]], -1)
        w_arm = (geo.m_upper_arm[:, None] * geo.upper_arm_com
                 + geo.m_forearm[:, None] * (geo.elbow + fa_rot))
        m_arm = (geo.m_upper_arm + geo.m_forearm)[:, None]
        c = (geo.m_trunk[:, None] * geo.trunk_com + geo.m_head[:, None] * geo.neck
             + m_arm * (geo.shoulder_l + geo.shoulder_r))
        wh = geo.m_head[:, None] * geo.head_com
        return cls(tuple(c.T), tuple(w_arm.T), tuple(w_arm.T), tuple(wh.T))

    def moment(self, Z, X, a_l, a_r):
        """Σ m·p relative to the spine joint, world axes: three (B,) arrays x, y, z."""
        x, y, z = self.c
        for (wx, wy, wz), a in ((self.wl, a_l), (self.wr, a_r),
                                (self.wh, NECK_COMPENSATION * Z)):
            ca, sa = np.cos(a), np.sin(a)
            x = x + wx * ca - wy * sa
            y = y + wx * sa + wy * ca
            z = z + wz
        cx, sx = np.cos(X), np.sin(X)
        y, z = y * cx - z * sx, y * sx + z * cx
        cz, sz = np.cos(Z), np.sin(Z)  # world rotation of −Z about z
        return x * cz + y * sz, -x * sz + y * cz, z


def simulate(geo: UpperBody, lower_moment, lower_mass, pelvis, target, thigh_l, thigh_r,
             eta, xdot, h, n_end, state0=None):
    """Run the balance rule over a time grid.

    Parameters
    ----------
    geo : UpperBody
    lower_moment : (B, N+1, 3) float64
        Σ mᵢ·pᵢ of the legs' mass points (world, x relative to the pelvis), kg·m.
    lower_mass : (B,) float64
        Mass of the legs, kg.
    pelvis : (B, N+1, 3) float64
        Pelvis position (x relative to itself, i.e. 0), m.
    target : (B, N+1, 2) float64
        Target CM x (relative to the pelvis) and z (eq 9), m.
    thigh_l, thigh_r : (B, N+1) float64
        Thigh angles (rad), which drive the arms' counter-swing.
    eta, xdot : (B,) float64
        Sensitivity η (eq 13) and speed ẋ.
    h : (B,) float64
        Time step of the grid for each individual, s.
    n_end : (B,) int
        Each individual's last grid point; past it the state is held (padding).
    state0 : (B, 6) float64, optional
        (Z_0, Z_-1, Z_-2, X_0, X_-1, X_-2); zeros by default (trunk upright, at rest).

    Returns
    -------
    Z, X : (B, N+1) float64
        Trunk rotations about z and x, rad.
    cm : (B, N+1, 3) float64
        Current centre of mass (eq 10), x relative to the pelvis.
    state : (B, 6) float64
        The state at grid point ``n_end``, in the layout of ``state0``.
    """
    B, N1 = thigh_l.shape
    if state0 is None:
        state0 = np.zeros((B, 6))
    z0, z1, z2, x0, x1, x2 = (state0[:, i].copy() for i in range(6))
    red = _Reduced.of(geo)
    total_mass = geo.mass + lower_mass
    gain = eta * h / xdot  # eq 13: zd = η·δx·h/ẋ
    # Everything that does not depend on the trunk, precomputed for the whole grid, time-major
    # so that each step reads contiguous rows.
    base = lower_moment + geo.mass[:, None, None] * (pelvis + geo.spine_offset[:, None, :])
    bx, by, bz = (np.ascontiguousarray(base[..., k].T) for k in range(3))
    swing_l = np.ascontiguousarray((-ARM_SWING * thigh_l).T)
    swing_r = np.ascontiguousarray((-ARM_SWING * thigh_r).T)
    tx, tz = np.ascontiguousarray(target[..., 0].T), np.ascontiguousarray(target[..., 1].T)
    Zt, Xt = np.empty((N1, B)), np.empty((N1, B))
    cx_t, cy_t, cz_t = np.empty((N1, B)), np.empty((N1, B)), np.empty((N1, B))
    for n in range(N1):  # over time; the population moves together
        Zt[n], Xt[n] = z0, x0
        ux, uy, uz = red.moment(z0, x0, swing_l[n] + ARM_BALANCE * z0,
                                swing_r[n] + ARM_BALANCE * z0)
        cx = (bx[n] + ux) / total_mass  # eq 10
        cz = (bz[n] + uz) / total_mass
        cx_t[n], cy_t[n], cz_t[n] = cx, (by[n] + uy) / total_mass, cz
        if n == N1 - 1:
            break
        zd = gain * (tx[n] - cx)  # eq 11, eq 13
        xd = gain * (tz[n] - cz)  # roll towards the target (sign: see the module docstring)
        # eq 12 as printed: Z_t = Z_{t−h} + (Ż_{t−h}·h + Z̈_{t−h}·h² + zd_{t−h}) / 2, with Ż and Z̈
        # the backward differences of Z (so h cancels). It settles to ΔZ = zd per step.
        zn = z0 + ((z0 - z1) + (z0 - 2 * z1 + z2) + zd) / 2
        xn = x0 + ((x0 - x1) + (x0 - 2 * x1 + x2) + xd) / 2
        go = n < n_end
        z0, z1, z2 = np.where(go, zn, z0), np.where(go, z0, z1), np.where(go, z1, z2)
        x0, x1, x2 = np.where(go, xn, x0), np.where(go, x0, x1), np.where(go, x1, x2)
    Z, X = Zt.T, Xt.T
    cm = np.stack([cx_t.T, cy_t.T, cz_t.T], axis=-1)
    state = np.stack([z0, z1, z2, x0, x1, x2], axis=1)
    return Z, X, cm, state
