"""The data modules everything else builds on — genes, character, rotation, motion — and the
fitness terms γ and E_r against values worked out by hand on small cases."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from runner_usd import fitness, genes, variant
from runner_usd.character import SEGMENTS, default_character
from runner_usd.constants import STANDARD_GRAVITY
from runner_usd.errors import ParameterError
from runner_usd.model.simulate import KNEE_RANGE
from runner_usd.motion import Motion
from runner_usd.rotation import (
    axis_angle,
    hemisphere_align,
    matrix_to_quat,
    quat_multiply,
    quat_to_matrix,
)

# --- genes -----------------------------------------------------------------------------------


def test_as_batch_takes_every_form_and_fills_defaults():
    one = genes.as_batch({"speed": 7.0})
    assert one.shape == (1, genes.G) and one[0, genes.INDEX["speed"]] == 7.0
    # the rest from the default gene of the model that runs
    assert one[0, genes.INDEX["stiffness"]] == genes.default_gene()[genes.INDEX["stiffness"]]
    assert genes.as_batch(genes.DEFAULT).shape == (1, genes.G)
    assert genes.as_batch([{"mass": 60.0}, {"mass": 80.0}])[:, genes.INDEX["mass"]].tolist() \
        == [60.0, 80.0]
    with pytest.raises(ParameterError):
        genes.as_batch(np.zeros((2, 3)))
    with pytest.raises(ParameterError):
        genes.default_gene(wings=2.0)


@pytest.mark.parametrize("name, value", [("stiffness", 1e9), ("landing_angle", math.nan),
                                         ("alpha", 0.5), ("alpha", 0.51), ("speed", -1.0)])
def test_check_rejects_what_the_model_cannot_run(name, value):
    g = genes.default_gene(**{name: value})
    with pytest.raises(ParameterError) as e:
        genes.check(g[None, :])
    assert e.value.name == name


def test_gene_hash_and_dict_are_stable_and_value_sensitive():
    a = genes.default_gene()
    assert genes.gene_hash(a) == genes.gene_hash(a.copy())
    assert genes.gene_hash(a) != genes.gene_hash(genes.default_gene(speed=5.000001))
    assert list(genes.to_dict(a)) == list(genes.NAMES)


# --- character -------------------------------------------------------------------------------


def test_the_default_body_follows_winters_table():
    ch = default_character()
    assert sum(s.mass_fraction for s in SEGMENTS) == pytest.approx(1.0, abs=1e-12)
    p = ch.rest_positions
    assert p[ch.index("l_hip"), 1] == pytest.approx(0.530 * 1.75)  # Winter Fig. 4.1
    assert p[ch.index("l_knee"), 1] == pytest.approx(0.285 * 1.75)
    assert ch.leg_length == pytest.approx((0.530 - 0.039) * 1.75)
    assert np.all(p[:, 2][[ch.index("l_hip"), ch.index("l_ankle")]] < 0)  # left is −z
    # every parent comes before its child, and local offsets rebuild the rest pose
    assert all(par < i for i, par in enumerate(ch.parents) if par >= 0)
    world = np.zeros_like(p)
    for i, par in enumerate(ch.parents):
        world[i] = ch.local_offsets[i] + (world[par] if par >= 0 else 0.0)
    np.testing.assert_allclose(world, p, atol=1e-12)


def test_inertia_about_a_joint_is_the_parallel_axis_sum_by_hand():
    ch = default_character()
    # the shank and foot below the knee, about the knee's z axis, worked through by hand
    p = ch.rest_positions
    total = 0.0
    for name in ("l_shank", "l_foot"):
        s = next(x for x in SEGMENTS if x.name == name)
        a, b = p[s.proximal], p[s.distal]
        com = a + (b - a) * s.com_fraction
        m = s.mass_fraction * ch.mass
        r = com - p[ch.index("l_knee")]
        total += m * ((s.gyration * np.linalg.norm(b - a)) ** 2 + r[0] ** 2 + r[1] ** 2)
    assert ch.inertia_about("l_knee", 2) == pytest.approx(total, rel=1e-12)
    # computed once per character, and a changed character computes its own
    assert ch.inertia_about("l_knee", 2) == ch.inertia_about("l_knee", 2)
    heavy = dataclasses.replace(ch, mass=2 * ch.mass)
    assert heavy.inertia_about("l_knee", 2) == pytest.approx(2 * total, rel=1e-12)
    assert heavy.swing_inertia()[0] == pytest.approx(2 * ch.swing_inertia()[0], rel=1e-12)


# --- rotation --------------------------------------------------------------------------------


def test_quaternions_compose_like_their_matrices():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    r = rng.normal(size=(50, 4))
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    np.testing.assert_allclose(quat_to_matrix(quat_multiply(q, r)),
                               quat_to_matrix(q) @ quat_to_matrix(r), atol=1e-12)
    back = matrix_to_quat(quat_to_matrix(q))
    np.testing.assert_allclose(np.abs(np.sum(back * q, axis=1)), 1.0, atol=1e-12)  # ±q
    # a quarter turn about z takes x to y (x y z w order)
    np.testing.assert_allclose(quat_to_matrix(axis_angle(2, np.pi / 2)) @ [1, 0, 0],
                               [0, 1, 0], atol=1e-12)


def test_hemisphere_alignment_matches_a_frame_by_frame_reference():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(200, 5, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    ref = q.copy()
    for f in range(1, len(ref)):  # the reference: flip a frame that faces away from the last
        flip = np.sum(ref[f] * ref[f - 1], axis=-1) < 0
        ref[f][flip] *= -1
    got = hemisphere_align(q, axis=0)
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_allclose(quat_to_matrix(got), quat_to_matrix(q), atol=1e-12)  # same turns


# --- motion ----------------------------------------------------------------------------------


def _two_bone(F=3):
    """A root and a child 1 m up the root's y; the root turns about z by 0, 45, 90°."""
    ang = np.radians([0.0, 45.0, 90.0])[:F]
    rot = np.zeros((F, 2, 4))
    rot[..., 3] = 1.0
    rot[:, 0] = axis_angle(2, ang)
    return Motion(fps=24.0, times=np.arange(F) / 24.0, joint_names=("root", "tip"),
                  parents=(-1, 0), joint_offsets=np.array([[0, 0, 0], [0, 1.0, 0]]),
                  root_translation=np.stack([np.arange(F) * 0.5, np.zeros(F), np.zeros(F)], 1),
                  joint_rotations=rot, feet=np.zeros((F, 2, 3)), contact=np.zeros((F, 2), bool),
                  mode=np.zeros(F, np.int8), phase=np.zeros(F), cm_target=np.zeros((F, 3)),
                  cm_current=np.zeros((F, 3)), gene=genes.DEFAULT.copy(), period=1.0,
                  stride_length=12.0, looped=False, cycles=1, mass=70.0)  # 0.5 m a frame


def test_forward_kinematics_by_hand():
    m = _two_bone()
    tip = m.joint_positions()[:, 1]
    s = math.sqrt(0.5)
    np.testing.assert_allclose(tip, [[0, 1, 0], [0.5 - s, s, 0], [1.0 - 1.0, 0, 0]], atol=1e-12)


def test_in_place_removes_the_average_travel_and_keeps_the_pose():
    m = _two_bone()
    p = m.in_place()
    assert p.root_translation[:, 0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    np.testing.assert_array_equal(p.joint_rotations, m.joint_rotations)


# --- γ and E_r by hand -----------------------------------------------------------------------


def test_gamma_of_one_switch_by_hand():
    # leg angles' rates before (θ̇_s, θ̈_s) and after (θ̇_j) two switches, one individual
    before = np.array([[[1.0, 2.0, 0.0, -1.0], [1.0, 1.0, 1.0, 1.0]]])
    acc = np.array([[[10.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]])
    after = np.array([[[1.0, 2.0, 3.0, 1.0], [1.0, 1.0, 1.0, 1.0]]])
    h, l = 0.01, STANDARD_GRAVITY  # ω₀ = √(g/l) = 1 rad/s
    g = fitness.gamma({"before": before, "before_acc": acc, "after": after}, h, np.array([l]))
    # r = (a − b) / (|a| + |b| + 1) with b = θ̇_s + θ̈_s h:
    r = [(1 - 1.1) / (1 + 1.1 + 1), 0.0, 3 / (3 + 0 + 1), 2 / (1 + 1 + 1)] + [0.0] * 4
    assert g[0] == pytest.approx(np.mean(np.square(r)), rel=1e-12)
    assert 0.0 <= g[0] <= 1.0


def test_angular_effort_of_a_small_case_by_hand():
    # one step (stance + flight), 2 nodes per phase, 8 angles; only angle 4 (an arm) moves
    P, M, K = 2, 2, 8
    acc = np.zeros((1, K, 2 * P * M))
    acc[0, 4] = [1.0, 2.0, 3.0, 4.0, 0, 0, 0, 0]  # rad/s², step 0 stance then flight
    acc[0, 0] = [100.0, 100.0, 0, 0, 0, 0, 0, 0]  # the supporting hip in its stance: not scored
    dt = np.full((1, 2 * P * M), 0.05)
    inertia = np.full((1, K), 2.0)
    g = genes.default_gene(speed=4.0, mass=50.0, leg_length=1.0)[None, :]
    # node_fold: each leg's inertia share (the natural model weights the hips' θ̈ by it)
    sim = SimpleNamespace(node_acc=acc, node_dt=dt, inertia=inertia, distance=np.array([2.0]),
                          node_fold=np.ones((1, 2, 2 * P * M)),
                          genes=g, steps=SimpleNamespace(num_steps=2), feasible=np.array([True]))
    work = 2.0 * (1 + 4 + 9 + 16) * 0.05  # Σ I θ̈² dt
    unit = fitness.EFFORT_SCALE * 50.0 * 4.0 * STANDARD_GRAVITY / 1.0
    assert fitness.angular_effort(sim)[0] == pytest.approx(work / 2.0 / unit, rel=1e-12)


def test_metabolic_parts_of_a_small_case_by_hand():
    # the paper's model (the natural one adds the folding leg's share and a bounce cost); one
    # gene, two steps (stance, flight, stance, flight), 2 nodes per phase; leg l = 1 m at
    # 4 m/s over 2 m in 0.5 s, so 2 strides per second
    g_, l, v = STANDARD_GRAVITY, 1.0, 4.0
    P, M = 4, 2
    vacc = np.zeros((1, P * M))  # body's vertical acceleration at the nodes, m/s²
    vacc[0, 0:2] = [g_, g_]  # first stance: 2 BW at both nodes
    vacc[0, 4:6] = [g_, -2 * g_]  # second stance: 2 BW, then a pull (no negative force: 0 BW)
    vacc[0, 2:4] = vacc[0, 6:8] = -g_  # flights: free fall
    ref = fitness.KNEE_REFERENCE
    knee = np.full((1, P * M), 2 * math.asin(2 * math.sin(ref / 2)))  # twice the moment arm
    sim = SimpleNamespace(
        node_acc=np.zeros((1, 8, P * M)), node_dt=np.full((1, P * M), 0.05), node_vacc=vacc,
        node_knees=np.repeat(knee[:, None], 2, axis=1), distance=np.array([2.0]), size=1,
        genes=genes.default_gene(speed=v, leg_length=l)[None, :],
        steps=SimpleNamespace(num_steps=2, duration=np.array([0.5]), ts=np.array([[0.2, 0.25]])))
    with variant.using(variant.PAPER):
        m = fitness.metabolic(sim)
    swing = (2.0 * math.sqrt(l / g_)) ** 4 * math.sqrt(g_ * l) / v  # (f √(l/g))⁴ √(gl) / ẋ
    unit = math.sqrt(g_ * l) / 2.0  # √(gl) per metre
    force = unit * (2 ** 3 * 0.05) * 3  # three nodes at 2 BW, one at 0
    knee_cost = unit * ((2 * 2) ** 3 * 0.05) * 3
    support = l * (1 / 0.2 + 1 / 0.25) / 2 / v
    assert m["swing"][0] == pytest.approx(swing, rel=1e-12)
    assert m["force"][0] == pytest.approx(force, rel=1e-12)
    assert m["knee"][0] == pytest.approx(knee_cost, rel=1e-12)
    assert m["support"][0] == pytest.approx(support, rel=1e-12)
    assert m["total"][0] == pytest.approx(
        fitness.SWING_WEIGHT * swing + fitness.FORCE_WEIGHT * force
        + fitness.KNEE_WEIGHT * knee_cost + fitness.SUPPORT_WEIGHT * support, rel=1e-12)


def test_natural_metabolic_parts_of_a_small_case_by_hand():
    # the case above on the natural model: the swing cost weighted by the swinging legs'
    # inertia share (leg 0 folded to 0.5 of its straight inertia, leg 1 to 0.8), a bounce and
    # the folded knees' passive moment
    g_, l, v = STANDARD_GRAVITY, 1.0, 4.0
    P, M, K, h = 4, 2, 6, 0.05
    body = default_character()
    A, B = body.swing_inertia()
    fold = np.empty((1, 2, P * M))
    fold[0, 0], fold[0, 1] = 0.5, 0.8
    knees = [math.acos((s * (A + B) - A) / B) for s in (0.5, 0.8)]  # the knee flexions, rad
    y = np.array([[[0.90, 0.85, 0.80, 0.85, 0.90, 0.70],  # the stances' hip heights, m;
                   [0.90, 0.86, 0.82, 0.84, 0.88, 0.91]]])  # past takeoff (0.2 s) not read
    vel = np.zeros((1, 2, K))  # at rest at each low point: the low is the sample itself
    steps = SimpleNamespace(num_steps=2, duration=np.array([0.5]), ts=np.array([[0.2, 0.25]]),
                            h=h, y=y, v=vel, a=np.ones((1, 2, K)), y_to=np.array([[0.9, 0.9]]),
                            v_to=np.array([[1.0, 0.5]]))
    sim = SimpleNamespace(
        node_acc=np.zeros((1, 8, P * M)), node_dt=np.full((1, P * M), 0.05),
        node_vacc=np.zeros((1, P * M)), node_fold=fold,
        node_knees=np.array(knees)[None, :, None].repeat(P * M, axis=2),
        distance=np.array([2.0]), size=1, character=body,
        genes=genes.default_gene(speed=v, leg_length=l)[None, :], steps=steps)
    with variant.using(variant.NATURAL):
        m = fitness.metabolic(sim)
    # the lifted leg in each stance (leg 1, then leg 0) and both legs in flight, equal times
    share = (0.8 + (0.5 + 0.8) / 2 + 0.5 + (0.5 + 0.8) / 2) / 4
    swing = (2.0 * math.sqrt(l / g_)) ** 4 * math.sqrt(g_ * l) / v * share
    # from the lowest point in stance (0.80 m) to the highest flight peak, y + v²/(2g), per
    # metre: 2 steps over 2 m
    bounce = (0.9 + 1.0 / (2 * g_) - 0.80) * 2 / 2.0
    assert m["swing"][0] == pytest.approx(swing, rel=1e-12)
    assert m["bounce"][0] == pytest.approx(bounce, rel=1e-12)
    # each knee held for the whole 0.4 s cycle, its passive moment cubed relative to the range's
    top = KNEE_RANGE
    fold_cost = math.sqrt(g_ * l) / 2.0 * sum(
        0.4 * math.exp(3 * (k - top) / fitness.FOLD_SCALE) for k in knees)
    assert m["fold"][0] == pytest.approx(fold_cost, rel=1e-12)
    w = fitness.NATURAL_WEIGHTS
    assert m["total"][0] == pytest.approx(w[0] * swing + w[1] * m["force"][0] + w[2] * m["knee"][0]
                                          + w[3] * m["support"][0] + w[4] * bounce
                                          + w[5] * fold_cost, rel=1e-12)
