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

from . import kernels

__all__ = ["UpperBody", "upper_body", "arm_angles", "upper_moment", "simulate", "Rule",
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
    ix = character.joint  # joints by role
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


class Rule:
    """The balance rule (eq 10–13) set up for a batch on its grid, to be run from any state.

    The periodic-orbit search runs the same grid from several states, so everything that does
    not depend on the trunk is computed once, when the grid is filled in (:meth:`fill`, in
    slices of individuals): the legs' and pelvis' part of eq 10, the arms' counter-swing (each
    arm's moment is one vector rotated by the shoulder angle, and the angle-addition formula
    splits off the part due to the thighs) and the target's part of δ (eq 11). These are
    stored time-major so that each step of the loop reads contiguous rows. Individuals come
    ordered by grid length, longest first: at step n the ones still running are a prefix, so
    the loop works on views instead of masks and the padding of shorter grids costs nothing.
    Every individual's numbers depend on its own inputs only.

    Parameters
    ----------
    geo : UpperBody
    lower_mass : (B,) float64
        Mass of the legs, kg.
    lower_z : (B,) float64
        The legs' lateral mass moment Σ mᵢ·zᵢ (constant: the legs swing in their planes), kg·m.
    eta, xdot : (B,) float64
        Sensitivity η (eq 13) and speed ẋ (m/s).
    h : (B,) float64
        Time step of the grid for each individual, s.
    n_end : (B,) int
        Each individual's last grid point, non-increasing; past it the state is held.

    Attributes
    ----------
    Z, X : (N+1, B) float64
        Trunk rotations (rad) along the last run made with ``keep=True``, time-major.
    """

    def __init__(self, geo: UpperBody, lower_mass, lower_z, eta, xdot, h, n_end):
        n_end = np.asarray(n_end, dtype=np.int64)
        if np.any(np.diff(n_end) > 0):
            raise ValueError("balance.Rule needs the individuals ordered by n_end, longest first")
        B = len(n_end)
        N1 = int(n_end[0]) + 1 if B else 1
        self.size, self.n1, self.n_end, self.geo = B, N1, n_end, geo
        self.red = red = _Reduced.of(geo)
        self.total_mass = geo.mass + lower_mass
        self.inv_m = 1.0 / self.total_mass
        self.half_gain = 0.5 * eta * h / xdot  # eq 13: zd = η·δx·h/ẋ, halved by eq 12
        self.Q = self.half_gain * self.inv_m
        self.base_z = lower_z + geo.mass * geo.spine_offset[:, 2]
        self.cx, self.cy = red.c[0], red.c[1]
        # The trunk-frame z of the upper body's moment: rotations about z leave it alone.
        self.cz = red.c[2] + red.wl[2] + red.wr[2] + red.wh[2]
        self.whx, self.why = red.wh[0], red.wh[1]
        self.A1, self.A2, self.Px, self.Pz = (np.empty((N1, B)) for _ in range(4))
        self.base_x, self.base_y = np.empty((B, N1)), np.empty((B, N1))
        self.Z, self.X = np.zeros((N1, B)), np.zeros((N1, B))

    def fill(self, sl: slice, lower, pelvis_y, target, thigh_l, thigh_r):
        """Set the grid of individuals ``sl``; arrays (b, w), w ≤ N+1, held to N+1.

        Parameters
        ----------
        lower : tuple of two (b, w) float64
            Σ mᵢ·pᵢ of the legs' mass points, x and y (world axes, x relative to the pelvis),
            kg·m.
        pelvis_y : (b, w) float64
            Pelvis height, m (the pelvis is the origin of x and z).
        target : tuple of two (b, w) float64
            Target CM x (relative to the pelvis) and z (eq 9), m.
        thigh_l, thigh_r : (b, w) float64
            Thigh angles (rad), which drive the arms' counter-swing.
        """
        # The trunk-free part of Σ m·p (eq 10): legs, plus the upper body's mass at the spine.
        # Arms: Σ over both of R_z(s + b·Z)·w = cos(bZ)·(A1, A2) + sin(bZ)·(−A2, A1) with the
        # counter-swing s = −ARM_SWING·θ_thigh (trunk frame, x and y).
        # eq 11–13: zd/2 = (η h/ẋ)/2 · (target − (base + upper)/M) = P − Q·upper.
        # Compiled (kernels.balance_fill); past its own grid each row holds its last value.
        so = self.geo.spine_offset[sl]
        per = np.stack([self.geo.mass[sl], so[:, 0], so[:, 1], self.red.wl[0][sl],
                        self.red.wl[1][sl], self.red.wr[0][sl], self.red.wr[1][sl],
                        self.half_gain[sl], self.inv_m[sl], self.base_z[sl]], axis=1)
        cols = np.arange(self.size)[sl].astype(np.int64)
        arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in
                  (lower[0], lower[1], pelvis_y, target[0], target[1], thigh_l, thigh_r)]
        kernels.parallel(lambda q: kernels.balance_fill(
            *(a[q] for a in arrays), per[q], cols[q], float(ARM_SWING), self.base_x,
            self.base_y, self.A1, self.A2, self.Px, self.Pz), kernels.chunks(len(cols)))

    def run(self, state0, idx=None, keep=False):
        """Run eq 10–13 over the grid from ``state0``.

        Parameters
        ----------
        state0 : (B', 6) float64
            (Z_0, Z_-1, Z_-2, X_0, X_-1, X_-2) of the individuals ``idx``, rad.
        idx : (B',) int, optional
            Individuals of the batch to run, ascending (all when None).
        keep : bool
            Keep the trunk angles at every grid point in :attr:`Z`, :attr:`X`.

        Returns
        -------
        state : (B', 6) float64
            The state at grid point ``n_end``, in the layout of ``state0``.
        """
        sel = None if idx is None else np.asarray(idx, dtype=np.int64)

        def cols(a):
            return a if sel is None else np.ascontiguousarray(a[..., sel])

        A1, A2, Px, Pz = (cols(a) for a in (self.A1, self.A2, self.Px, self.Pz))
        consts = [cols(a) for a in (self.cx, self.cy, self.cz, self.whx, self.why, self.Q)]
        n_end = cols(self.n_end)
        N1, Bs = self.n1, len(n_end)
        # Individuals still running at step n (n < n_end): a prefix of the batch.
        running = np.searchsorted(-n_end, -np.arange(N1), side="left")
        if keep:
            Zt, Xt = (self.Z, self.X) if sel is None else (np.empty((N1, Bs)), np.empty((N1, Bs)))
        else:
            Zt, Xt = np.empty((1, 1)), np.empty((1, 1))  # unused; apart (no aliasing)
        # eq 12 as printed: Z_t = Z_{t−h} + (Ż_{t−h}·h + Z̈_{t−h}·h² + zd_{t−h}) / 2 with Ż, Z̈
        # the backward differences of Z (so h cancels); in the differences the state keeps,
        # d1 = Z_{t−h} − Z_{t−2h} and d2 = Z_{t−2h} − Z_{t−3h}, that is
        # Z_t − Z_{t−h} = d1 + (zd − d2)/2. It settles to a change of zd per step. The loop
        # over time is compiled (kernels.balance_run).
        consts = [np.ascontiguousarray(c, dtype=np.float64) for c in consts]
        n_end = np.ascontiguousarray(n_end, dtype=np.int64)
        s0 = np.ascontiguousarray(state0, dtype=np.float64)

        def part(sl):  # each slice of individuals on its own: its own running prefix
            run = np.clip(running.astype(np.int64) - sl.start, 0, sl.stop - sl.start)
            return kernels.balance_run(
                A1, A2, Px, Pz, sl.start, *(c[sl] for c in consts), n_end[sl], run, s0[sl],
                bool(keep), Zt, Xt, float(ARM_BALANCE), float(NECK_COMPENSATION))

        state = np.concatenate(kernels.parallel(part, kernels.chunks(Bs)))
        if keep and sel is not None:
            self.Z[:, sel], self.X[:, sel] = Zt, Xt
        return state

    def trajectory(self, sl: slice = slice(None)):
        """Z, X of individuals ``sl`` along the last kept run, (b, N+1) float64 each, rad."""
        return np.ascontiguousarray(self.Z[:, sl].T), np.ascontiguousarray(self.X[:, sl].T)

    def cm(self, sl, Z, X, thigh_l, thigh_r):
        """The current CM (eq 10) of individuals ``sl`` along trunk angles ``Z``, ``X``.

        Parameters
        ----------
        Z, X, thigh_l, thigh_r : (b, N+1) float64, rad

        Returns
        -------
        x, y, z : three (b, N+1) float64
            The CM, x and z relative to the pelvis, m.
        """
        r = self.red
        red = np.stack([a[sl] for v in (r.c, r.wl, r.wr, r.wh) for a in v], axis=1)
        Z, X, thigh_l, thigh_r = (np.ascontiguousarray(a, dtype=np.float64)
                                  for a in (Z, X, thigh_l, thigh_r))
        W = Z.shape[1]
        bx, by = self.base_x[sl][:, :W], self.base_y[sl][:, :W]
        bz, m = self.base_z[sl], self.total_mass[sl]
        out = np.empty((3,) + Z.shape)
        # arm_angles and upper_moment's eq 10, fused and compiled (kernels.balance_cm)
        kernels.parallel(lambda q: kernels.balance_cm(
            Z[q], X[q], thigh_l[q], thigh_r[q], red[q], bx[q], by[q], bz[q], m[q],
            float(ARM_SWING), float(ARM_BALANCE), float(NECK_COMPENSATION), out[:, q]),
            kernels.chunks(len(Z)))
        return out[0], out[1], out[2]


def simulate(geo: UpperBody, lower, lower_mass, pelvis_y, target, thigh_l, thigh_r, eta, xdot,
             h, n_end, state0=None):
    """Run the balance rule over a time grid, individuals in any order.

    Parameters
    ----------
    geo : UpperBody
    lower : tuple of two (B, N+1) float64 and one (B,) float64
        Σ mᵢ·pᵢ of the legs' mass points, x, y (world axes, x relative to the pelvis) and the
        constant z, kg·m.
    lower_mass : (B,) float64
    pelvis_y : (B, N+1) float64
    target : tuple of two (B, N+1) float64
    thigh_l, thigh_r : (B, N+1) float64
    eta, xdot, h : (B,) float64
    n_end : (B,) int
        See :class:`Rule` and :meth:`Rule.fill`.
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
    o = np.argsort(-np.asarray(n_end), kind="stable")  # longest first, undone below
    back = np.empty_like(o)
    back[o] = np.arange(len(o))
    ub = UpperBody(**{k: getattr(geo, k)[o] for k in geo.__dataclass_fields__})
    rule = Rule(ub, lower_mass[o], lower[2][o], eta[o], xdot[o], h[o], np.asarray(n_end)[o])
    rule.fill(slice(None), (lower[0][o], lower[1][o]), pelvis_y[o], (target[0][o], target[1][o]),
              thigh_l[o], thigh_r[o])
    state = rule.run(np.zeros((len(o), 6)) if state0 is None else np.asarray(state0)[o],
                     keep=True)
    Z, X = rule.trajectory()
    cm = np.stack(rule.cm(slice(None), Z, X, thigh_l[o], thigh_r[o]), axis=-1)
    return Z[back], X[back], cm[back], state[back]
