"""simulate: genes -> a batched Simulation of the whole running model (hopper + legs + balance).

A population ``(B, G)`` moves through every stage as arrays; a single gene is a batch of one.
The legs' kinematics are closed-form functions of time given the hopper's steps, so only two
things are integrated in time: the hopper's stance (eq 2, step h) and the balance rule (eq 12),
which runs on a grid that divides each individual's run into the same number N of steps
(``h_i = duration_i / N ≤ h``) so that the population's arrays stay rectangular.

Steady runs solve for the periodic orbit of the balance rule (the trunk's state at the end of a
cycle equals its state at the start), so a cycle loops without a seam.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import genes as G
from .. import variant
from ..character import Character, default_character
from ..errors import ParameterError
from ..motion import Motion
from ..roles import ROLES
from ..rotation import axis_angle, hemisphere_align, quat_multiply
from . import balance, foot, kernels, legs
from .hopper import GRAVITY
from .steps import Steps, free_steps, steady_steps

__all__ = ["simulate", "Simulation", "REASONS", "FIT_ANGLES", "DEFAULT_H", "MAX_CYCLE_PERIOD",
           "MIN_CYCLE_PERIOD"]

DEFAULT_H = 1.0 / 240.0  # s, integration step of eq 2

# Why a gene is infeasible; index = reason code.
REASONS = (
    "ok",
    "hip_ground",  # the hip reached the ground in stance
    "no_flight",  # eq 4 has no positive real jump time
    "no_cycle",  # no steady touchdown velocity (step map has no fixed point)
    "no_knee",  # the lifted foot is out of the leg's reach (eq 5 has no solution)
    "foot_below_ground",  # a lifted foot would go below the ground
    "no_balance",  # the balance rule falls over or has no periodic orbit
    "not_running",  # a steady cadence outside the human range (see MAX/MIN_CYCLE_PERIOD)
    "knee_range",  # a knee folds beyond its range of motion (natural model, KNEE_RANGE)
)
R_NO_KNEE, R_FOOT_GROUND, R_NO_BALANCE, R_NOT_RUNNING, R_KNEE_RANGE = 4, 5, 6, 7, 8

# The knee's range of motion in flexion (the natural model's limit; the paper's legs have
# none): about 135–150° in adults (Norkin & White, Measurement of Joint Motion; the AAOS
# average 135°). Unbounded, the natural model's brisk runs folded the swing knee to 170°.
KNEE_RANGE = np.radians(150.0)  # rad

# Departure (§4.1 eliminates what the model cannot run; we also eliminate what is not a human
# run): a steady cycle of two steps longer than this, i.e. a cadence below 100 steps/min, is a
# bounding hop with flights of half a metre and more. Human runners keep 150-200 steps/min from
# jogging to sprinting (e.g. Cavanagh & Kram 1989, Med Sci Sports Exerc 21(4):467-479). Left in,
# such genes form a basin the GA can settle in (periods of 1.4 s seen at 5 m/s), and their long
# grids dominate the cost of a batch.
MAX_CYCLE_PERIOD = 1.2  # s
# ... and one shorter than this, a cadence above 300 steps/min, is a vibration, not a run:
# sprinters peak near 5 steps/s (Weyand et al. 2000, J Appl Physiol 89:1991-1999). Eq 14 scores
# joint accelerations only, so left in, a stiff spring with a tiny landing angle and 50 ms
# contacts (640 steps/min, measured at 5 m/s) is the cheapest gait of the model.
MIN_CYCLE_PERIOD = 0.4  # s

# Joint angles scored by the fitness (E_r over all; γ over the legs, whose rule changes at the
# phase switches — the arms follow the thighs by a fixed ratio and the trunk is continuous).
FIT_ANGLES = ("l_hip", "l_knee", "r_hip", "r_knee", "l_shoulder", "r_shoulder",
              "spine_z", "spine_x")
_LEG_ANGLES = 4
# Inertia of each scored angle: (joint, axis) for Character.inertia_about.
_INERTIA_OF = (("l_hip", 2), ("l_knee", 2), ("r_hip", 2), ("r_knee", 2),
               ("l_shoulder", 2), ("r_shoulder", 2), ("spine", 2), ("spine", 0))

# Quadrature nodes per stance or flight phase for E_r (eq 14). The integrand θ̈² has a steep
# transient just after touchdown and before takeoff (the knee near full extension: eq 5's
# cosine), so a sum over the uniform grid depends on where the grid falls against the switch —
# measured at 5 m/s, E_r jumped by 15 % between genes 1e-6 apart, and the GA optimised that
# aliasing. On nodes placed per phase the sum is a smooth function of the genes.
EFFORT_NODES = 96

# Eq 9's supporting foot on the paper's fixed foot is its mean centre of pressure: for a
# heel-toe runner it travels from heel to toe and averages near 45 % of the foot's length from
# the heel (Cavanagh & Lafortune 1980, J Biomech 13:397–406). The character's ankle is 25 % of
# the foot from the heel and the toe 75 % ahead of it, so the support lies (45 − 25)/75 of the
# ankle–toe offset ahead of FOOT. (The rolling foot, runner_usd.model.foot, moves it instead.)
SUPPORT_SHARE = (0.45 - 0.25) / 0.75  # 1

# A steady cycle's phase nodes are computed for its first step only, the second being the first
# mirrored (_node_legs); False computes both, for the tests' comparison.
MIRROR_NODES = True
MIRROR_RTOL = 1e-9  # relative, the scores' change from mirroring the second step's nodes

CHUNK = 2048  # individuals per pass through the balance rule (bounds memory)
KIN_CHUNK = 128  # individuals per slice of the grid kinematics (temporaries stay in cache)
_FOOT_TOL = 1e-3  # m, how far a lifted foot may dip below the ground (numerical slack)
_REACH_TOL = 1e-6  # relative, lifted-foot distance beyond l


@dataclass
class Geometry:
    """Per-individual body dimensions, (B,) arrays (m, kg)."""

    scale: np.ndarray
    thigh: np.ndarray
    shank: np.ndarray
    half_width: np.ndarray
    ankle_height: np.ndarray
    toe: np.ndarray  # (B, 2) toe offset from the ankle (x, y), foot flat
    mass: np.ndarray
    seg_mass: dict  # name -> (B,) kg
    cm_ratio: float  # 1, the standing CM's height over the ankle plane per the hip's

    def as_dict(self):
        return {"thigh": self.thigh, "shank": self.shank, "half_width": self.half_width,
                "support_x": self.toe[:, 0] * SUPPORT_SHARE, "toe_x": self.toe[:, 0],
                "toe_y": self.toe[:, 1],
                "cm_ratio": np.full(len(self.scale), self.cm_ratio)}


def _geometry(character: Character, genes: np.ndarray) -> Geometry:
    l = genes[:, G.INDEX["leg_length"]]
    m = genes[:, G.INDEX["mass"]]
    s = character.scaled_to_leg(l)
    P = character.rest_positions
    ix = character.joint  # joints by role
    toe = (P[ix("l_toe")] - P[ix("l_ankle")])[:2]
    # eq 10's CM of the standing body, for eq 9's target on the spring's line
    fractions = np.array([seg.mass_fraction for seg in character.segments])
    cm_y = float(fractions @ character.segment_com(P[None])[0, :, 1] / fractions.sum())
    ah = character.ankle_height
    return Geometry(
        scale=s, thigh=s * character.thigh, shank=s * character.shank,
        half_width=s * character.hip_half_width, ankle_height=s * character.ankle_height,
        toe=s[:, None] * toe[None, :], mass=m,
        seg_mass={seg.name: m * seg.mass_fraction for seg in character.segments},
        cm_ratio=(cm_y - ah) / (P[ix("l_hip")][1] - ah))


@dataclass
class Simulation:
    """The result of :func:`simulate` for a population.

    Attributes
    ----------
    genes : (B, G) float64
    character : Character
    steps : Steps
        The hopper's steps (steady: one cycle of two steps).
    feasible : (B,) bool
    reason : (B,) int
        Index into :data:`REASONS`.
    grid_t : (B, N+1) float64
        Balance/scoring grid times, s.
    grid_h : (B,) float64
        Grid step, s (≤ the integration step h).
    grid_n : (B,) int
        Number of grid steps of each individual (``grid_t[:, grid_n:]`` is padding).
    angles : (B, K, N+1) float64
        The :data:`FIT_ANGLES` on the grid, rad.
    node_acc : (B, K, P·M) float64
        θ̈ of the :data:`FIT_ANGLES` at :data:`EFFORT_NODES` (M) midpoint nodes of each of the
        P stance and flight phases, rad/s² (the quadrature of E_r, eq 14).
    node_dt : (B, P·M) float64
        Quadrature weight of each node, s (they sum to the cycle's duration).
    node_vacc : (B, P·M) float64
        Hip vertical acceleration at the nodes, m/s² (in-phase second differences, as θ̈):
        in stance m·(ÿ − g) is the ground's vertical force on the hopper's mass (eq 2).
    node_knees : (B, 2, P·M) float64
        Each knee's (left, right) flexion at the nodes, rad.
    node_fold : (B, 2, P·M) float64
        Each leg's (left, right) moment of inertia about the hip at the nodes, as a share of
        the straight leg's (:meth:`runner_usd.character.Character.swing_inertia`).
    inertia : (B, K) float64
        Moment of inertia of each scored angle, kg·m².
    switch_rates : dict of (B, W, 4) float64
        At every phase switch W of the cycle: ``before`` θ̇_s and ``before_acc`` θ̈_s at the end
        of the phase, ``after`` θ̇ at the start of the next one (eq 14), for the four leg angles.
    distance : (B,) float64
        Forward travel over the grid, m.
    Z, X : (B, N+1) float64
        Trunk balance rotations, rad.
    cm, target : (B, N+1, 3) float64
        Current and target CM, x relative to the pelvis, m.
    """

    genes: np.ndarray
    character: Character
    steps: Steps
    geometry: Geometry
    feasible: np.ndarray
    reason: np.ndarray
    grid_t: np.ndarray
    grid_h: np.ndarray
    grid_n: np.ndarray
    angles: np.ndarray
    node_acc: np.ndarray
    node_dt: np.ndarray
    node_vacc: np.ndarray
    node_knees: np.ndarray
    node_fold: np.ndarray
    inertia: np.ndarray
    switch_rates: dict
    distance: np.ndarray
    Z: np.ndarray
    X: np.ndarray
    cm: np.ndarray
    target: np.ndarray
    balance_residual: np.ndarray

    @property
    def size(self) -> int:
        return len(self.genes)

    def reason_names(self) -> list[str]:
        return [REASONS[r] for r in self.reason]

    def motion(self, i: int = 0, fps: float = 24.0, cycles: int = 1) -> Motion:
        """One individual's Motion at ``fps`` frames per second.

        Steady runs cover ``cycles`` whole gait cycles; each cycle is retimed to a whole number
        of frames N = round(period·fps) (a change of duration ≤ 1/(2N); the feet stay pinned)
        and the last frame is the seam, equal in pose to the first. Free runs are sampled at
        exactly k/fps over their duration.
        """
        if not self.feasible[i]:
            raise ParameterError("gene", f"individual {i}",
                                 f"a feasible gene (this one: {REASONS[self.reason[i]]})")
        if not (np.isfinite(fps) and 1 <= fps <= 1000):
            raise ParameterError("fps", fps, "[1, 1000]")
        if self.Z.shape[1] == 0:
            raise ParameterError("simulation", "grids=False",
                                 "a simulation with its grid series (simulate(..., grids=True))")
        st = self.steps.take(np.array([i]))
        geo = _take_geometry(self.geometry, i)
        P = float(st.duration[0])
        if st.steady:
            if int(cycles) < 1:
                raise ParameterError("cycles", cycles, "an integer ≥ 1")
            n_per = max(1, int(round(P * fps)))
            k = np.arange(cycles * n_per + 1)
            t_sim = k * (P / n_per)
            times = k / fps
        else:
            k = np.arange(int(np.floor(P * fps + 1e-9)) + 1)
            t_sim = times = k / fps
        kin = st.kinematics(t_sim[None, :])
        t_loc = kin["t_local"][0]
        n = self.grid_n[i] + 1
        grid = self.grid_t[i, :n]
        Z = np.interp(t_loc, grid, self.Z[i, :n])
        X = np.interp(t_loc, grid, self.X[i, :n])
        # A looped clip's period is its retimed length; a free run's is its duration.
        clip_period = n_per / fps if st.steady else P
        return _build_motion(self, i, st, geo, kin, Z, X, times, fps, P,
                             looped=st.steady, cycles=int(cycles) if st.steady else 1,
                             clip_period=clip_period)


def _take_geometry(geo: Geometry, idx) -> Geometry:
    sl = idx if isinstance(idx, slice) else np.atleast_1d(np.asarray(idx))
    return Geometry(scale=geo.scale[sl], thigh=geo.thigh[sl], shank=geo.shank[sl],
                    half_width=geo.half_width[sl], ankle_height=geo.ankle_height[sl],
                    toe=geo.toe[sl], mass=geo.mass[sl],
                    seg_mass={k: v[sl] for k, v in geo.seg_mass.items()}, cm_ratio=geo.cm_ratio)


def _leg_grid(steps: Steps, geo: Geometry, character: Character, t):
    """Leg angles, the legs' mass moment (eq 10) and the CM target (eq 9) on a time grid.

    The legs' part of eq 10 is Σ m·com over thighs, shanks and feet (Winter's segment masses
    and centres of mass). Each segment's centre lies on the line of its joints (hip, knee =
    hip + thigh·(sin θ, −cos θ), ankle = FOOT, toe = ankle + toe offset), so per leg the sum is
    linear in sin θ, cos θ, the ankle and the hip height, with per-individual coefficients; the
    thigh's direction θ = φ + θ_l comes from eq 5's cosine, without more trigonometry.

    Parameters
    ----------
    t : (b, Q) float64
        Grid times, s.

    Returns
    -------
    dict of (b, Q) float64 arrays
        ``thigh_l``, ``knee_l``, ``thigh_r``, ``knee_r`` (rad), ``lower_x``, ``lower_y``
        (kg·m, x relative to the pelvis), ``pelvis_y`` (m), ``target_x`` (relative to the
        pelvis), ``target_z`` (m); and (b,) ``reach``, ``low`` (the worst
        lifted-foot reach, 1, and height, m, over the grid).
    """
    t = np.ascontiguousarray(t, dtype=np.float64)
    seg = {s.name: s for s in character.segments}
    coef = np.empty((len(t), 2, 5))
    for k, side in enumerate(("l", "r")):
        (m_t, f_t), (m_s, f_s), (m_f, f_f) = (
            (geo.mass * seg[f"{side}_{n}"].mass_fraction, seg[f"{side}_{n}"].com_fraction)
            for n in ("thigh", "shank", "foot"))
        # thigh: m_t (hip + f_t·knee_rel); shank: m_s (knee + f_s (ankle − knee)); foot:
        # m_f (ankle + f_f·toe); collected by sin θ, cos θ, ankle and hip height.
        coef[:, k, 0] = geo.thigh * (m_t * f_t + m_s * (1 - f_s))  # of sin θ (x), −cos θ (y)
        coef[:, k, 1] = m_s * f_s + m_f  # of the ankle
        coef[:, k, 2] = m_t + m_s * (1 - f_s)  # of the hip height
        coef[:, k, 3] = m_f * f_f * geo.toe[:, 0]
        coef[:, k, 4] = m_f * f_f * geo.toe[:, 1]
    # the hopper's legs (eq 1–9, kernels.legs_at) and eq 5's angles with eq 10's leg moments
    # (kernels.leg_grid), an individual at a time through a scratch that stays in cache
    par, step, yva = steps.kernel_inputs()
    g = np.empty((11,) + t.shape)
    kernels.parallel(lambda sl: kernels.leg_points(
        t[sl], bool(steps.steady), float(steps.h), float(GRAVITY), par[sl], step[sl], yva[sl],
        foot.soft_reach(), geo.ankle_height[sl], geo.thigh[sl], geo.shank[sl], coef[sl],
        g[:, sl]), kernels.chunks(len(t)))
    out = {"pelvis_y": g[6],  # the pelvis over the ground, m
           "thigh_l": g[0], "knee_l": g[1], "thigh_r": g[2], "knee_r": g[3],
           "lower_x": g[4], "lower_y": g[5], "target_x": g[7], "target_z": g[8],
           "reach": np.max(g[10], axis=1), "low": np.min(g[9], axis=1)}
    return out


def _mirrored(steps: Steps) -> bool:
    """Whether the phase nodes of the second step are the first step's mirrored.

    A steady cycle's second step is its first on the other leg (the same stance and flight,
    :func:`runner_usd.model.steps.steady_steps`), so its nodes' angles are the first step's
    with left and right exchanged, and only the first step's are computed: half the nodes'
    kinematics. Computed apart, the second step's differed from these by rounding alone (its τ
    was recovered as (t₀ + τ) − t₀, an ulp of t₀ off, and the feet's x carried t₀'s travel):
    the scores change by less than :data:`MIRROR_RTOL` (tests/test_kernels.py).
    """
    return MIRROR_NODES and steps.steady and steps.num_steps == 2


# the node series of the second step from the first's (_mirrored)
_OTHER_LEG = {"thigh_l": "thigh_r", "knee_l": "knee_r", "thigh_r": "thigh_l", "knee_r": "knee_l",
              "fold_l": "fold_r", "fold_r": "fold_l", "flex_l": "flex_r", "flex_r": "flex_l"}


def _leg_mass(geo: Geometry, character: Character):
    """The legs' mass (B,) kg and their lateral mass moment Σ m·z (B,) kg·m (constant)."""
    mass = moment = 0.0
    for side, z in (("l", -geo.half_width), ("r", geo.half_width)):
        for name in ("thigh", "shank", "foot"):
            m = geo.seg_mass[f"{side}_{name}"]
            mass = mass + m
            moment = moment + m * z
    return mass, moment


def _inertia(character: Character, geo: Geometry) -> np.ndarray:
    """(B, K) kg·m²: the character's rest inertias scaled by mass and length²."""
    base = np.array([character.inertia_about(j, ax) for j, ax in _INERTIA_OF])
    return base[None, :] * (geo.mass / character.mass * geo.scale**2)[:, None]


def _switch_rates(steps: Steps, geo: Geometry, h: float):
    """One-sided joint rates at every phase switch (eq 14's θ̇_s, θ̈_s, θ̇_j), leg angles only."""
    W = []
    for j in range(steps.num_steps):
        t_to = steps.t0[:, j] + steps.ts[:, j]
        W.append(t_to)  # takeoff: end of stance, start of flight
        if steps.steady or j < steps.num_steps - 1:
            W.append(t_to + steps.T[:, j])  # touchdown: end of flight, start of stance
    t_sw = np.stack(W, axis=1)  # (B, W)
    eps = 1e-9 * np.maximum(1.0, t_sw)
    # Before: t − ε, t − h − ε, t − 2h − ε (still in the ending phase); after: t, t + h.
    offs = [-eps, -h - eps, -2 * h - eps, 0 * eps, h + 0 * eps]
    t = np.concatenate([t_sw + o for o in offs], axis=1)
    kin = steps.kinematics(np.maximum(t, 0.0))
    thigh_a, _, knee = legs.leg_angles(kin["phi"], kin["d"], geo.thigh[:, None, None],
                                       geo.shank[:, None, None])
    ang = np.stack([thigh_a[..., 0], knee[..., 0], thigh_a[..., 1], knee[..., 1]], axis=-1)
    a0, a1, a2, b0, b1 = np.split(ang, 5, axis=1)
    return {
        "before": (a0 - a1) / h,
        "before_acc": (a0 - 2 * a1 + a2) / (h * h),
        "after": (b1 - b0) / h,
    }


def simulate(genes, character: Character | None = None, h: float = DEFAULT_H, *,
             steady: bool = True, n_steps: int = 6, initial_velocity: float = 0.0,
             stiffness_scale=(1.0, 1.0), balance_iterations: int = 6,
             balance_tol: float = 1e-9, grids: bool = True) -> Simulation:
    """Run the model for a population of genes.

    Parameters
    ----------
    genes : (B, G) or (G,) array-like, mapping or list of mappings
        See :func:`runner_usd.genes.as_batch`.
    character : Character, optional
        The body (default: :func:`runner_usd.character.default_character`), scaled to each
        gene's leg length; its segment masses are scaled to the gene's mass.
    h : float
        Integration step of eq 2, s (the paper uses 0.005 and 0.01).
    steady : bool
        True: the steady gait cycle (the fixed point of the step map, with the periodic
        balance orbit). False: ``n_steps`` hops from the initial state of eq 1 with touchdown
        velocity ``initial_velocity`` (m/s) — the paper's Figures 6–9 and 12–13.
    stiffness_scale : (2,) floats
        Free runs only: κ multiplier of the left and right leg (a staggering leg).
    grids : bool
        Keep the time-grid series (``grid_t``, ``angles``, ``Z``, ``X``, ``cm``, ``target``)
        that :meth:`Simulation.motion` and the review read. False keeps only what the scores
        read (the phase nodes, switch rates, steps): the genetic algorithm's call
        (:func:`runner_usd.fitness.evaluate`), which then skips writing those arrays; the
        scores are bit for bit the same.

    Returns
    -------
    Simulation

    Raises
    ------
    ParameterError
        Non-finite, out-of-range or inconsistent parameters (never for physically infeasible
        genes, which are flagged in ``Simulation.feasible`` / ``reason``).
    """
    genes = G.as_batch(genes)
    G.check(genes)
    if not (np.isfinite(h) and 1e-4 <= h <= 0.02):
        raise ParameterError("h", h, "[0.0001, 0.02] s")
    if not steady and not (1 <= int(n_steps) <= 1000):
        raise ParameterError("n_steps", n_steps, "[1, 1000]")
    sc = np.asarray(stiffness_scale, dtype=np.float64)
    if sc.shape != (2,) or not np.all(np.isfinite(sc)) or np.any(sc <= 0):
        raise ParameterError("stiffness_scale", stiffness_scale, "two positive numbers")
    if not np.isfinite(initial_velocity) or abs(initial_velocity) > 50:
        raise ParameterError("initial_velocity", initial_velocity, "[-50, 50] m/s")
    character = character or default_character()
    geo = _geometry(character, genes)
    if steady:
        steps = steady_steps(genes, geo.as_dict(), h)
    else:
        steps = free_steps(genes, geo.as_dict(), h, int(n_steps), initial_velocity, tuple(sc))
    reason = steps.reason.copy()
    if steady:
        cadence_ok = (steps.duration <= MAX_CYCLE_PERIOD) & (steps.duration >= MIN_CYCLE_PERIOD)
        reason[(reason == 0) & ~cadence_ok] = R_NOT_RUNNING

    # Only individuals whose hopper runs go further; they move on as one compacted batch.
    B = len(genes)
    live = np.flatnonzero(reason == 0)
    # Each individual's grid has its own N_b = ceil(duration/h) steps (so its result does not
    # depend on the rest of the batch); arrays are padded to the longest.
    n_grid = np.where(reason == 0, np.maximum(8, np.ceil(steps.duration / h - 1e-9)), 8)
    n_grid = n_grid.astype(np.int64)
    N = int(np.max(n_grid[live])) if len(live) else 8
    # Longest grids first: a chunk then spans similar lengths (little padding to compute) and
    # the balance rule's running set is a prefix. The order is undone on output.
    live = live[np.argsort(-n_grid[live], kind="stable")]
    K = len(FIT_ANGLES)
    W = 2 * steps.num_steps - (0 if steady else 1)
    Wg = N + 1 if grids else 0  # the grid series' length (none kept for scoring only)
    out = {
        "grid_t": np.zeros((B, Wg)), "grid_h": np.full(B, h), "angles": np.zeros((B, K, Wg)),
        "Z": np.zeros((B, Wg)),
        "X": np.zeros((B, Wg)), "cm": np.zeros((B, Wg, 3)),
        "target": np.zeros((B, Wg, 3)), "residual": np.zeros(B),
        "rates": {k: np.zeros((B, W, _LEG_ANGLES)) for k in ("before", "before_acc", "after")},
        "node_acc": np.zeros((B, K, 2 * steps.num_steps * EFFORT_NODES)),
        "node_dt": np.zeros((B, 2 * steps.num_steps * EFFORT_NODES)),
        "node_vacc": np.zeros((B, 2 * steps.num_steps * EFFORT_NODES)),
        "node_knees": np.zeros((B, 2, 2 * steps.num_steps * EFFORT_NODES)),
        "node_fold": np.zeros((B, 2, 2 * steps.num_steps * EFFORT_NODES)),
    }
    # Chunks bound memory; results do not depend on them.
    for c in range(0, len(live), CHUNK):
        idx = live[c:c + CHUNK]
        reason[idx] = _run_live(steps.take(idx), _take_geometry(geo, idx), genes[idx], character,
                                n_grid[idx], h, steady, balance_iterations, balance_tol,
                                out, idx, grids)
    feasible = reason == 0
    # Infeasible individuals keep finite placeholder arrays (never NaN), set in place.
    for arr in (out["angles"], out["node_acc"], out["node_vacc"],
                out["node_knees"], out["node_fold"],
                *out["rates"].values()):
        _finite(arr)
        arr[~feasible] = 0.0
    for k in ("Z", "X", "cm"):
        _finite(out[k])
    xdot = genes[:, G.INDEX["speed"]]
    return Simulation(
        genes=genes, character=character, steps=steps, geometry=geo, feasible=feasible,
        reason=reason, grid_t=out["grid_t"], grid_h=out["grid_h"], grid_n=n_grid,
        angles=out["angles"], node_acc=out["node_acc"], node_dt=out["node_dt"],
        node_vacc=out["node_vacc"], node_knees=out["node_knees"], node_fold=out["node_fold"],
        inertia=_inertia(character, geo),
        switch_rates=out["rates"], distance=np.where(feasible, xdot * steps.duration, 1.0),
        Z=out["Z"], X=out["X"], cm=out["cm"], target=out["target"],
        balance_residual=np.nan_to_num(out["residual"], nan=np.inf))


def _finite(a):
    """np.nan_to_num in place, without a pass over the array when it is all finite."""
    if not np.isfinite(a).all():
        np.nan_to_num(a, copy=False)


def _put(dst, rows, src):
    """dst[rows, :w] = src (b, w), holding its last column over the padding dst[rows, w:]."""
    kernels.put_rows(dst, np.asarray(rows, dtype=np.int64), np.asarray(src, dtype=np.float64))


def _hold(a, w):
    """``a`` (b, v) cut or extended to width ``w``, its last column held over the extension."""
    if a.shape[1] >= w:
        return a[:, :w]
    return np.concatenate([a, np.repeat(a[:, -1:], w - a.shape[1], axis=1)], axis=1)


def _run_live(steps: Steps, geo: Geometry, genes, character, n_grid, h, steady, iterations,
              tol, out, idx, grids=True):
    """Kinematics, feasibility of the swing, balance and scoring inputs for a live batch.

    The batch comes ordered longest grid first; its results go to the rows ``idx`` of the
    arrays in ``out`` (padded to the longest grid of the whole population, shorter grids
    holding their last value). The grid is worked through in slices of :data:`KIN_CHUNK`
    individuals, so that the temporaries stay in cache; only the balance rule runs the batch
    at once. Without ``grids`` the grid series are not written (:func:`simulate`).

    Returns
    -------
    reason : (b,) int
    """
    reason = steps.reason.copy()
    B = len(genes)
    steps.kernel_inputs()  # once for the batch; the blocks' steps.take(sl) slice them
    grid_h = steps.duration / n_grid  # ≤ h
    out["grid_h"][idx] = grid_h
    eta = genes[:, G.INDEX["eta"]]
    xdot = genes[:, G.INDEX["speed"]]
    lower_mass, lower_z = _leg_mass(geo, character)
    ub = balance.upper_body(character, geo.scale, geo.mass)
    rule = balance.Rule(ub, lower_mass, lower_z, eta, xdot, grid_h, n_grid)
    blocks = [slice(a, min(a + KIN_CHUNK, B)) for a in range(0, B, KIN_CHUNK)]
    reach, low, knee_max = np.empty(B), np.empty(B), np.empty(B)
    node_t = {}  # block start -> its quadrature nodes, used again after the balance rule
    thighs = {}  # block start -> the thighs on its grid, read again after the balance rule
    cols = np.arange(int(n_grid.max()) + 1 if B else 1)
    I_a, I_b = character.swing_inertia()
    def kinematics(sl):  # one block: its grid and its phase nodes (blocks run on threads)
        rows = idx[sl]
        w = int(n_grid[sl.start]) + 1  # the longest grid of the slice
        n_b = n_grid[sl, None]
        t = grid_h[sl, None] * np.minimum(cols[:w], n_b)  # padding holds the last time
        st_sl, geo_sl = steps.take(sl), _take_geometry(geo, sl)
        g = _leg_grid(st_sl, geo_sl, character, t)
        thighs[sl.start] = g["thigh_l"], g["thigh_r"]
        if grids:
            _put(out["grid_t"], rows, t)
            for j, k in enumerate(("thigh_l", "knee_l", "thigh_r", "knee_r")):
                _put(out["angles"][:, j], rows, g[k])
            _put(out["target"][..., 0], rows, g["target_x"])
            _put(out["target"][..., 2], rows, g["target_z"])
        rule.fill(sl, (g["lower_x"], g["lower_y"]), g["pelvis_y"], (g["target_x"], g["target_z"]),
                  g["thigh_l"], g["thigh_r"])
        t_nodes, length = node_t[sl.start] = _phase_nodes(st_sl, EFFORT_NODES)
        # A steady cycle's second step is its first mirrored: its nodes' values are the first
        # step's with the legs exchanged (_mirrored), computed once.
        mirror = _mirrored(st_sl)
        half = t_nodes.shape[1] // 2 if mirror else t_nodes.shape[1]
        gn = _leg_grid(st_sl, geo_sl, character, t_nodes[:, :half])
        ln = length[:, :length.shape[1] // 2] if mirror else length
        node = {}
        for k in ("thigh_l", "knee_l", "thigh_r", "knee_r"):
            node[k], dt = _phase_acc(gn[k], ln)
        hip_y = gn["pelvis_y"] - geo_sl.ankle_height[:, None]
        node["vacc"], _ = _phase_acc(hip_y, ln)
        # each leg's inertia about the hip as a share of the straight leg's
        for k in ("l", "r"):
            node[f"fold_{k}"] = (I_a + I_b * np.cos(gn[f"knee_{k}"])) / (I_a + I_b)
            node[f"flex_{k}"] = gn[f"knee_{k}"]
        dst = [(out["node_acc"][:, j], k) for j, k in enumerate(("thigh_l", "knee_l", "thigh_r",
                                                                "knee_r"))]
        dst += [(out["node_dt"], "dt"), (out["node_vacc"], "vacc"),
                (out["node_fold"][:, 0], "fold_l"), (out["node_fold"][:, 1], "fold_r"),
                (out["node_knees"][:, 0], "flex_l"), (out["node_knees"][:, 1], "flex_r")]
        node["dt"] = dt
        for a, k in dst:
            a[rows, :half] = node[k]
            if mirror:  # the second step: the other leg's
                a[rows, half:] = node[_OTHER_LEG.get(k, k)]
        reach[sl], low[sl] = g["reach"], g["low"]
        knee_max[sl] = np.maximum(np.max(g["knee_l"], axis=1), np.max(g["knee_r"], axis=1))

    kernels.each(kinematics, blocks)

    # The lifted foot must stay within reach (eq 5) and above the ground.
    reason = np.where((reason == 0) & (reach > 1 + _REACH_TOL), R_NO_KNEE, reason)
    reason = np.where((reason == 0) & (low < -_FOOT_TOL), R_FOOT_GROUND, reason)
    if variant.natural():
        reason = np.where((reason == 0) & (knee_max > KNEE_RANGE), R_KNEE_RANGE, reason)

    if steady:
        residual = _periodic_balance(rule, iterations, tol)
    else:
        rule.run(np.zeros((B, 6)), keep=True)
        residual = np.zeros(B)
    lean = np.empty(B)
    def trunk(sl):  # one block: the trunk's series and its accelerations at the nodes
        rows = idx[sl]
        Z, X = rule.trajectory(sl)
        w = Z.shape[1]
        thigh_l, thigh_r = (_hold(a, w) for a in thighs[sl.start])
        if grids:
            arm_l, arm_r = balance.arm_angles(thigh_l, thigh_r, Z)
            for j, v in ((4, arm_l), (5, arm_r), (6, Z), (7, X)):
                _put(out["angles"][:, j], rows, v)
        # The trunk is smooth: its θ̈ on the grid, interpolated to the nodes. The arms are linear
        # in the thighs (at the nodes) and the trunk.
        t_nodes, _ = node_t[sl.start]
        Za, Xa = (_grid_acc_at(v, grid_h[sl], n_grid[sl], t_nodes) for v in (Z, X))
        acc = out["node_acc"]
        acc[rows, 4], acc[rows, 5] = balance.arm_angles(acc[rows, 0], acc[rows, 2], Za)
        acc[rows, 6], acc[rows, 7] = Za, Xa
        if grids:
            _put(out["Z"], rows, Z)
            _put(out["X"], rows, X)
            for j, v in enumerate(rule.cm(sl, Z, X, thigh_l, thigh_r)):
                _put(out["cm"][..., j], rows, v)
        lean[sl] = np.maximum(np.max(np.abs(Z), axis=1), np.max(np.abs(X), axis=1))

    kernels.each(trunk, blocks)
    fallen = (lean > balance.MAX_LEAN) | ~np.isfinite(residual) | (residual > 1e-6)
    reason = np.where((reason == 0) & fallen, R_NO_BALANCE, reason)
    out["residual"][idx] = residual
    for k, v in _switch_rates(steps, geo, h).items():
        out["rates"][k][idx] = v
    return reason


def _phase_nodes(steps: Steps, M: int):
    """Quadrature nodes of every stance and flight phase: M midpoints of M equal parts.

    Returns
    -------
    t : (b, P·M) float64
        Node times, s: M per phase, P = 2 × steps, stance then flight of each step; never on a
        switch itself.
    length : (b, P) float64
        Duration of each phase, s.
    """
    b = len(steps.t0)
    start = np.stack([steps.t0, steps.t0 + steps.ts], axis=2).reshape(b, -1)
    length = np.stack([steps.ts, steps.T], axis=2).reshape(b, -1)
    t = start[..., None] + length[..., None] * ((np.arange(M) + 0.5) / M)
    return t.reshape(b, -1), length


def _phase_acc(theta, length):
    """θ̈ at the nodes of :func:`_phase_nodes`, and each node's quadrature weight.

    Central second differences; one-sided (4 points, second order) at a phase's ends, so that
    no stencil crosses a switch.

    Parameters
    ----------
    theta : (b, P·M) float64
    length : (b, P) float64

    Returns
    -------
    acc : (b, P·M) float64, rad/s²
    weight : (b, P·M) float64, s
        The node spacing of its phase (midpoint rule).
    """
    b, P = length.shape
    M = theta.shape[1] // P
    theta = np.ascontiguousarray(theta, dtype=np.float64)
    acc, weight = np.empty_like(theta), np.empty_like(theta)
    kernels.parallel(lambda sl: kernels.phase_acc(theta[sl], length[sl], M, acc[sl], weight[sl]),
                     kernels.chunks(b))
    return acc, weight


def _grid_acc_at(v, grid_h, n_grid, t):
    """θ̈ of a grid series (central differences) interpolated linearly at times ``t``.

    Parameters
    ----------
    v : (b, w) float64
        Values on each individual's grid (``n_grid`` steps, padded).
    grid_h : (b,) float64
    n_grid : (b,) int
    t : (b, Q) float64, within [0, n_grid · grid_h]
    """
    v = np.ascontiguousarray(v, dtype=np.float64)
    t = np.ascontiguousarray(t, dtype=np.float64)
    n = np.ascontiguousarray(n_grid, dtype=np.int64)
    out = np.empty_like(t)
    kernels.parallel(lambda sl: kernels.grid_acc_at(v[sl], grid_h[sl], n[sl], t[sl], out[sl]),
                     kernels.chunks(len(v)))
    return out


def _periodic_balance(rule: balance.Rule, iterations, tol):
    """The balance state that repeats after one cycle (vector Aitken on the slow mode).

    Within a cycle of N ≥ 8 grid steps the fast mode of eq 12 (|r| = 1/√2 per step) has died
    out, so the cycle map is a contraction along one slow direction per axis. After one plain
    cycle from rest (whose transient would throw off the first ratio: 7.9 cycles per gene in
    all with it, 9.4 without, on bench model's population), three iterates give its ratio, and
    the extrapolated fixed point is checked by one more cycle, whose end state seeds the next
    round for the individuals not yet converged. Only the checking cycle
    keeps its trajectory (in ``rule.Z``, ``rule.X``).

    Returns
    -------
    residual : (B,) float64
        max |state after the cycle − state before|, rad.
    """
    B = rule.size
    s0 = rule.run(np.zeros((B, 6)))  # a plain cycle first: the transient from rest dies out
    s1 = rule.run(s0)
    residual = np.full(B, np.inf)
    todo = np.arange(B)
    for _ in range(iterations):
        sub = None if len(todo) == B else todo
        s2 = rule.run(s1, sub)
        d1, d2 = s1 - s0, s2 - s1
        star = s2.copy()
        for ax in (slice(0, 3), slice(3, 6)):
            num = np.sum(d1[:, ax] * d2[:, ax], axis=1)
            den = np.sum(d1[:, ax] * d1[:, ax], axis=1)
            # λ is capped at 0.97 (an extrapolation of at most 32 cycles): an estimate nearer 1,
            # from a first round whose fast mode has not died out, threw the trunk past the
            # range where the CM responds linearly to it, and the orbit was lost; slower
            # modes converge over the rounds instead.
            lam = np.clip(np.where(den > 1e-300, num / np.where(den > 0, den, 1), 0.0),
                          -0.9, 0.97)
            star[:, ax] = s2[:, ax] + d2[:, ax] * (lam / (1 - lam))[:, None]
        s_end = rule.run(star, sub, keep=True)
        res = np.max(np.abs(s_end - star), axis=1)
        residual[todo] = res
        more = (res >= tol) & np.isfinite(res)
        if not more.any():
            break
        todo, s0, s1 = todo[more], star[more], s_end[more]
    return residual


def _build_motion(sim: Simulation, i, st: Steps, geo: Geometry, kin, Z, X, times, fps, P,
                  looped, cycles, clip_period) -> Motion:
    ch = sim.character
    J = ch.num_joints
    ix = ch.joint  # joints by role
    F = len(times)
    phi, d = kin["phi"][0], kin["d"][0]
    thigh_a, shank_a, knee = legs.leg_angles(phi, d, geo.thigh[0], geo.shank[0])
    arm_l, arm_r = balance.arm_angles(thigh_a[:, 0], thigh_a[:, 1], Z)
    q = np.zeros((F, J, 4))
    q[..., 3] = 1.0
    # Trunk: lean (world −Z about z) after roll X about x; the neck undoes part of the lean.
    q[:, ix("spine")] = quat_multiply(axis_angle(2, -Z), axis_angle(0, X))
    q[:, ix("neck")] = axis_angle(2, balance.NECK_COMPENSATION * Z)
    q[:, ix("l_shoulder")] = axis_angle(2, arm_l)
    q[:, ix("r_shoulder")] = axis_angle(2, arm_r)
    q[:, ix("l_elbow")] = axis_angle(2, np.full(F, balance.ELBOW_FLEXION))
    q[:, ix("r_elbow")] = axis_angle(2, np.full(F, balance.ELBOW_FLEXION))
    t0, ts = st.t0[0], st.ts[0]
    pitch_to = st.takeoff_pitch()[0]  # (S,) the heel-up pitch at each takeoff
    t_loc = kin["t_local"][0]
    for k, side in enumerate(("l", "r")):
        q[:, ix(f"{side}_hip")] = axis_angle(2, thigh_a[:, k])
        q[:, ix(f"{side}_knee")] = axis_angle(2, -knee[:, k])
        # in stance flat, then heel up (foot.toe_pivot); in swing from the takeoff's pitch to
        # toes down, and flat again for the landing
        share = legs.swing_share(t_loc, t0[k::2], t0[k::2] + ts[k::2], P if st.steady else None)
        ends = t0[k::2] + ts[k::2]  # the swing after takeoff j starts at the pitch of j
        last = np.clip(np.searchsorted(ends, t_loc, side="right") - 1, 0, len(ends) - 1)
        start = np.where(t_loc < ends[0], pitch_to[k::2][-1], pitch_to[k::2][last])
        pitch = legs.foot_pitch(share, kin["foot"][0][:, k, 1] + geo.ankle_height[0],
                                geo.toe[0], start=start)
        pitch = np.where(np.isnan(share), kin["pitch"][0][:, k], pitch)
        q[:, ix(f"{side}_ankle")] = axis_angle(2, -shank_a[:, k] - pitch)
    q = hemisphere_align(q, axis=0)
    ah = geo.ankle_height[0]
    hip = kin["hip"][0]
    root = np.stack([hip[:, 0], hip[:, 1] + ah, np.zeros(F)], axis=-1)
    w = geo.half_width[0]
    foot = kin["foot"][0]
    feet = np.stack([foot[..., 0], foot[..., 1] + ah, np.stack([np.full(F, -w),
                                                                np.full(F, w)], -1)], -1)
    target = kin["target"][0]
    cm_target = np.stack([target[:, 0], np.zeros(F), target[:, 1]], axis=-1)
    motion = Motion(
        fps=float(fps), times=np.asarray(times, dtype=np.float64),
        joint_names=tuple(ch.joint_names), parents=tuple(ch.parents),
        joint_offsets=ch.local_offsets * geo.scale[0], root_translation=root,
        joint_rotations=q, feet=feet, contact=kin["contact"][0], mode=kin["mode"][0]
        .astype(np.int8), phase=kin["t_local"][0] / P, cm_target=cm_target,
        cm_current=np.zeros((F, 3)), gene=sim.genes[i].copy(), period=clip_period,
        stride_length=float(st.stride[0]), looped=bool(looped), cycles=int(cycles),
        mass=float(geo.mass[0]), joint_roles=ROLES)
    motion.joint_offsets[0] = root[0] * 0 + ch.rest_positions[0] * geo.scale[0]
    # eq 10 at the frames, from the posed skeleton itself.
    com = ch.segment_com(motion.joint_positions())
    masses = np.array([s.mass_fraction for s in ch.segments])
    motion.cm_current = np.einsum("s,fsk->fk", masses, com)
    return motion
