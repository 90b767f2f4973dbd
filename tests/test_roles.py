"""Joint roles: the model finds joints by role, so a body whose joints have a studio's names
runs the same motion, and its files carry those names and still read back by role."""

from __future__ import annotations

import json

import numpy as np
import pytest

from runner_usd import bodies, genes, roles
from runner_usd.character import JOINTS, default_character
from runner_usd.errors import RunnerError
from runner_usd.gait import metrics as gait_metrics
from runner_usd.model import simulate
from runner_usd.realism import gait_summary

# Unreal Mannequin names for every role (a body a studio might define)
UNREAL = {"pelvis": "pelvis", "spine": "spine_02", "neck": "neck_01", "head": "head",
          "l_shoulder": "upperarm_l", "l_elbow": "lowerarm_l", "l_wrist": "hand_l",
          "r_shoulder": "upperarm_r", "r_elbow": "lowerarm_r", "r_wrist": "hand_r",
          "l_hip": "thigh_l", "l_knee": "calf_l", "l_ankle": "foot_l", "l_toe": "ball_l",
          "r_hip": "thigh_r", "r_knee": "calf_r", "r_ankle": "foot_r", "r_toe": "ball_r"}


@pytest.fixture(scope="module")
def pair():
    adult = default_character()
    named = adult.with_joint_names(UNREAL)
    g = genes.default_gene()
    return simulate(g, character=adult), simulate(g, character=named), named


def test_roles_are_the_characters_joints_in_order():
    assert roles.ROLES == JOINTS and len(set(roles.ROLES)) == len(roles.ROLES)
    assert set(roles.REQUIRED) | set(roles.OPTIONAL) == set(roles.ROLES)
    ch = default_character()
    for role, parent in roles.PARENT_ROLE.items():  # parents precede children
        assert ch.parents[roles.index(role)] == roles.index(parent)
    assert roles.of("r", "knee") == "r_knee"


def test_a_renamed_body_runs_the_same_motion_under_its_own_names(pair):
    a, b, named = pair
    assert a.feasible[0] and b.feasible[0]
    ma, mb = a.motion(0), b.motion(0)
    assert mb.joint_names == tuple(UNREAL[r] for r in roles.ROLES) != ma.joint_names
    assert mb.joint_roles == ma.joint_roles == roles.ROLES
    np.testing.assert_array_equal(ma.joint_rotations, mb.joint_rotations)
    np.testing.assert_array_equal(ma.root_translation, mb.root_translation)
    assert gait_metrics(ma) == gait_metrics(mb)
    assert gait_summary(a) == gait_summary(b)
    assert mb.joint("l_knee") == mb.joint_names.index("calf_l")
    # the body records its names and is another body (another hash) of the same shape
    assert json.loads(named.to_json())["joint_names"]["l_knee"] == "calf_l"
    assert named.content_hash() != default_character().content_hash()
    assert "joint_names" not in default_character().to_dict()


def test_the_files_carry_the_names_and_read_back_by_role(pair, tmp_path):
    from runner_usd.review.clip import read_clip
    from runner_usd.usd import animation, delivery, validate

    _, b, named = pair
    m = b.motion(0, fps=24.0, cycles=2)
    out = delivery.write_delivery(tmp_path, "named", m, character=named,
                                  delivery=delivery.Delivery(cycles=2, loop_cycles=0))
    assert validate.validate(out["animation"]) == []
    back = animation.read_animation(out["animation"])
    assert back.joint_names == m.joint_names and back.joint_roles == roles.ROLES
    np.testing.assert_allclose(back.feet, m.feet, atol=1e-5)
    clip = read_clip(out["animation"])
    assert clip.joint_names[clip.index("l_knee")] == "calf_l"
    assert clip.side(clip.index("r_ankle")) == 1
    from runner_usd.usd.gene_asset import read_gene_asset
    assert read_gene_asset(out["gene"]).character == named


def test_a_body_file_names_joints_and_refuses_bad_names(tmp_path):
    # fixture: written here, unreal.body.toml
    f = tmp_path / "unreal.body.toml"
    f.write_text('[joint_names]\nl_knee = "calf_l"\nr_knee = "calf_r"\n')
    b = bodies.load_body(f)
    assert b.joint_names[b.joint("l_knee")] == "calf_l"
    assert b.joint_names[b.joint("l_hip")] == "l_hip"  # unnamed roles keep theirs
    np.testing.assert_array_equal(b.rest_positions, default_character().rest_positions)
    for text, says in [('[joint_names]\nknee = "calf_l"\n', "joint_names.knee"),
                       ('[joint_names]\nl_knee = "calf:l"\n', "not a USD identifier"),
                       ('[joint_names]\nl_knee = "l_hip"\n', "names two roles")]:
        f.write_text(text)
        with pytest.raises(RunnerError) as e:
            bodies.load_body(f)
        assert says in str(e.value) and "\n" not in str(e.value)


def test_the_sample_body_with_unreal_names_loads_with_them():
    # fixture: samples/unreal_names.body.toml
    from pathlib import Path

    b = bodies.load_body(Path(__file__).parent.parent / "samples" / "unreal_names.body.toml")
    assert b.roles == {**{r: r for r in roles.ROLES}, **UNREAL}


def test_a_clip_with_studio_names_retargets_as_the_default_one(pair, tmp_path):
    # fixture: tests/rig_fixtures.py's Mixamo rig, built here
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    import rig_fixtures

    from runner_usd.usd import delivery
    from runner_usd.usd.retarget import retarget_file
    from runner_usd.usd.skel_read import read_skel

    a, b, named = pair
    rig_fixtures.build("mixamo", tmp_path / "mixamo.usda")
    worlds = []
    for tag, sim, body in (("ours", a, default_character()), ("named", b, named)):
        out = delivery.write_delivery(tmp_path / tag, tag, sim.motion(0, fps=24.0, cycles=1),
                                      character=body,
                                      delivery=delivery.Delivery(cycles=1, loop_cycles=0))
        retarget_file(out["animation"], tmp_path / "mixamo.usda", tmp_path / f"{tag}.rt.usda")
        worlds.append(read_skel(str(tmp_path / f"{tag}.rt.usda")).world)
    np.testing.assert_allclose(worlds[0], worlds[1], atol=1e-6)
