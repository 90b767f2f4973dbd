"""Retargeting onto studio rigs (tests/rig_fixtures.py builds them: Mixamo names in a T-pose,
Z up in centimetres, with fingers; Unreal names in an A-pose with a ground root and twist
joints, joint frames turned; Rigify deform bones, Z up in metres, joint frames turned)."""

from __future__ import annotations

import hashlib
import json
import os

import numpy as np
import pytest
import rig_fixtures

from runner_usd import genes
from runner_usd.character import default_character
from runner_usd.model import simulate
from runner_usd.review.clip import read_clip
from runner_usd.usd import animation, bonemap
from runner_usd.usd.rig import read_rig
from runner_usd.usd.validate import validate

KINDS = ("mixamo", "unreal", "rigify")


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """run5.usda (two cycles of the default gene, looped) and the three rigs."""
    d = tmp_path_factory.mktemp("retarget")
    m = simulate(genes.default_gene()).motion(0, fps=24, cycles=2)
    animation.write_animation(m, d / "run5.usda", character=default_character())
    rigs = {k: rig_fixtures.build(k, d / f"{k}.usda") for k in KINDS}
    return d, m, rigs


def _sha(p):
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def outputs(work):
    from runner_usd.cli import main

    d, _, _ = work
    before = {k: _sha(d / f"{k}.usda") for k in KINDS}
    for k in KINDS:
        assert main(["retarget", str(d / "run5.usda"), "--to", str(d / f"{k}.usda"), "--out",
                     str(d / f"run5.{k}.usda"), "--write-map", str(d / f"{k}.map.json"),
                     "-q"]) == 0
    assert {k: _sha(d / f"{k}.usda") for k in KINDS} == before  # the rigs are never modified
    return {k: d / f"run5.{k}.usda" for k in KINDS}


@pytest.mark.parametrize("kind", KINDS)
def test_the_animation_is_the_rigs_own_and_valid(work, outputs, kind):
    from pxr import Usd, UsdGeom, UsdSkel

    d, m, rigs = work
    out = outputs[kind]
    assert validate(str(out)) == []  # usd-core's validators and ours
    st = Usd.Stage.Open(str(out))
    cfg = rigs[kind]["settings"]
    assert str(UsdGeom.GetStageUpAxis(st)) == cfg["up"]
    assert UsdGeom.GetStageMetersPerUnit(st) == cfg["mpu"]
    assert st.GetTimeCodesPerSecond() == m.fps
    layer = st.GetRootLayer()
    assert f"{kind}.usda" in layer.ExportToString() and not layer.subLayerPaths
    skel = UsdSkel.Skeleton(st.GetPrimAtPath("/Hero/Skel"))
    anim = UsdSkel.Animation(
        st.GetPrimAtPath(UsdSkel.BindingAPI(skel).GetAnimationSourceRel().GetTargets()[0]))
    assert list(anim.GetJointsAttr().Get()) == list(skel.GetJointsAttr().Get())  # every joint
    assert UsdSkel.Cache().GetSkelQuery(skel)  # a valid skeleton query, animation bound
    # the clip keeps what made it: genes and body (RunnerGeneAPI) ride along
    assert anim.GetPrim().GetAttribute("runner:gene:speed").Get() == m.gene[genes.INDEX["speed"]]
    assert anim.GetPrim().GetAttribute("runner:character:name").Get() == "adult"


@pytest.mark.parametrize("kind", KINDS)
def test_bone_lengths_and_unmapped_joints_hold_their_rest(work, outputs, kind):
    from pxr import Usd, UsdSkel

    _, _, rigs = work
    st = Usd.Stage.Open(str(outputs[kind]))
    skel = UsdSkel.Skeleton(st.GetPrimAtPath("/Hero/Skel"))
    anim = UsdSkel.Animation(st.GetPrimAtPath("/Hero/RunnerRetarget"))
    rest = rigs[kind]["rest"]
    names = rigs[kind]["joints"]
    mapping, _ = bonemap.auto_map(names)
    moving = {names.index(mapping["pelvis"])} | {j for j, p in enumerate(rigs[kind]["parents"])
                                                  if p < 0}
    mapped = {names.index(n) for n in mapping.values()}
    for t in (0.0, 7.0, 13.0):
        tr = np.array(anim.GetTranslationsAttr().Get(t))
        q = np.array([[x.imaginary[0], x.imaginary[1], x.imaginary[2], x.real]
                      for x in anim.GetRotationsAttr().Get(t)])
        for j in range(len(names)):
            if j not in moving:  # bone lengths: the rest pose's local translations
                np.testing.assert_allclose(tr[j], rest[j, :3, 3], atol=1e-4 * np.abs(
                    rest[j, :3, 3]).max() + 1e-6)
            if j not in mapped and j not in moving:  # twists, fingers: their rest rotation
                from runner_usd.rotation import quat_to_matrix

                np.testing.assert_allclose(quat_to_matrix(q[j]), rest[j, :3, :3], atol=1e-5)
    assert skel


@pytest.mark.parametrize("kind", KINDS)
def test_feet_stay_planted_above_the_ground_and_knees_bend_forward(work, outputs, kind):
    d, m, rigs = work
    clip = read_clip(str(outputs[kind]))  # metres, Y up, whatever the rig's units and axes
    names = rigs[kind]["joints"]
    mp, _ = bonemap.auto_map(names)
    ix = {r: names.index(n) for r, n in mp.items()}
    src = m.joint_positions()
    for side, k in (("l", 0), ("r", 1)):
        ankle, toe = clip.positions[:, ix[f"{side}_ankle"]], clip.positions[:, ix[f"{side}_toe"]]
        # contact: the source's own contact flags; the foot may not slide over 1 cm: its toe
        # stays where it landed (the heel rises about it in late stance)
        c = m.contact[:, k]
        starts = np.flatnonzero(c & ~np.roll(c, 1))
        for a in starts:
            b = a
            while b + 1 < len(c) and c[b + 1]:
                b += 1
            xz = toe[a:b + 1][:, [0, 2]]
            assert np.linalg.norm(xz - xz[0], axis=1).max() < 0.01
        assert min(ankle[:, 1].min(), toe[:, 1].min()) > -1e-3  # no ground penetration
        hip, knee = clip.positions[:, ix[f"{side}_hip"]], clip.positions[:, ix[f"{side}_knee"]]
        assert np.all((knee - 0.5 * (hip + ankle))[:, 0] > -1e-3)  # knees bend forward
    # the figure travels as the source does, scaled by the legs
    k = read_rig(d / f"{kind}.usda").bind_world[ix["pelvis"], 1, 3] / m.joint_offsets[0, 1]
    travel = clip.positions[-1, ix["pelvis"], 0] - clip.positions[0, ix["pelvis"], 0]
    assert travel == pytest.approx(k * (src[-1, 0, 0] - src[0, 0, 0]), rel=1e-5)


@pytest.mark.parametrize("kind", KINDS)
def test_a_loop_retargets_to_a_loop(work, outputs, kind):
    _, m, _ = work
    assert m.looped
    clip = read_clip(str(outputs[kind]))
    w = clip.world
    rel = w[:, :, :3, :3]
    np.testing.assert_allclose(rel[-1], rel[0], atol=1e-5)  # the seam frame repeats frame 0


def test_a_saved_map_reproduces_the_automatic_one(work, outputs, tmp_path, cli_run):
    d, _, _ = work
    again = tmp_path / "again.usda"
    assert cli_run("retarget", [str(d / "run5.usda"), "--to", str(d / "unreal.usda"), "--map",
                                str(d / "unreal.map.json"), "--out", str(again), "-q"]) == 0
    # the layer references the rig by a relative path: compare all but that line
    a = [ln for ln in again.read_text().splitlines() if "unreal.usda" not in ln]
    b = [ln for ln in outputs["unreal"].read_text().splitlines() if "unreal.usda" not in ln]
    assert a == b
    saved = json.loads((d / "unreal.map.json").read_text())
    assert saved["l_hip"] == "thigh_l" and saved["pelvis"] == "pelvis"


def test_auto_map_reports_what_it_found(work):
    _, _, rigs = work
    mp, rep = bonemap.auto_map(rigs["mixamo"]["joints"])
    assert mp["l_knee"] == "mixamorig_LeftLeg" and mp["l_shoulder"] == "mixamorig_LeftArm"
    assert rep["unmapped"] == [] and "mixamorig_LeftHandIndex1" not in rep["mapped"].values()
    mp, rep = bonemap.auto_map(["pelvis", "thigh_l", "calf_l", "foot_l"])
    assert "r_hip" in rep["unmapped"] and mp == {"pelvis": "pelvis", "l_hip": "thigh_l",
                                                  "l_knee": "calf_l", "l_ankle": "foot_l"}


@pytest.mark.parametrize("edit, needle", [
    ({"l_knee": "no_such_joint"}, "no such joint"),
    ({"r_knee": "calf_l"}, "mapped twice"),
    ({"l_ankle": None}, "required role l_ankle"),
    ({"l_knee": "thigh_twist_01_r"}, "not below"),
    ({"wing": "hand_l"}, "unknown role"),
])
def test_a_bad_map_is_one_line_and_nothing_written(work, tmp_path, cli_run, capsys, edit,
                                                   needle):
    d, _, rigs = work
    mp, _ = bonemap.auto_map(rigs["unreal"]["joints"])
    for k, v in edit.items():
        if v is None:
            mp.pop(k)
        else:
            mp[k] = v
    (tmp_path / "bad.json").write_text(json.dumps(mp))
    out = tmp_path / "out.usda"
    assert cli_run("retarget", [str(d / "run5.usda"), "--to", str(d / "unreal.usda"), "--map",
                                str(tmp_path / "bad.json"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and needle in err, err
    assert not out.exists()


def test_a_rig_is_a_body_with_its_own_legs(work):
    from runner_usd import bodies

    d, _, rigs = work
    body = bodies.resolve(str(d / "rigify.usda"))  # --character RIG.usda reads the same way
    pos = rigs["rigify"]["bind"][:, :3, 3]  # Z up, metres: the height is the z
    names = rigs["rigify"]["joints"]
    hip, knee = pos[names.index("DEF_thigh_L")], pos[names.index("DEF_shin_L")]
    assert body.name == "rigify" and body.thigh == pytest.approx(np.linalg.norm(knee - hip))
    assert body.thigh > body.shank  # the fixture's knees sit 5 cm low


def test_evolve_delivers_onto_a_rig_in_one_step(work, tmp_path, cli_run, capsys):
    from runner_usd.usd import gene_asset

    d, _, _ = work
    rig = str(d / "unreal.usda")
    assert cli_run("evolve", ["--speed", "5", "--population", "48", "--generations", "8",
                              "--deliver-on", rig, "--usd", str(tmp_path), "--name", "hero",
                              "-q"]) == 0
    out = tmp_path / "hero.unreal.usda"
    assert out.exists() and validate(str(out)) == []
    asset = gene_asset.read_gene_asset(tmp_path / "hero.gene.usda")
    assert asset.character.name == "unreal"  # evolved with the rig's proportions
    capsys.readouterr()
    assert cli_run("evolve", ["--speed", "5", "--deliver-on", rig]) == 2  # needs --usd
    assert "--usd" in capsys.readouterr().err


def test_a_skinned_rig_is_deformed_and_rendered(work, outputs, tmp_path):
    """The Unreal fixture has a skinned Body mesh: read back deformed (every box follows its
    bone) and drawn by the review in place of the mannequin."""
    from runner_usd.review.render import render_clip
    from runner_usd.review.scene import ReviewScene

    _, _, rigs = work
    clip = read_clip(str(outputs["unreal"]))
    assert len(clip.meshes) == 1 and clip.meshes[0]["path"] == "/Hero/Body"
    pts = clip.meshes[0]["points"]
    assert pts.shape[0] == clip.num_frames and len(clip.meshes[0]["faces"]) > 0
    bones = [(p, j) for j, p in enumerate(rigs["unreal"]["parents"]) if p >= 0]
    roots = {j for j, p in enumerate(rigs["unreal"]["parents"]) if p < 0}
    for b, (p, j) in enumerate(bones):
        if p in roots:  # bound to the ground root: the pelvis moves away from it
            continue
        mid = 0.5 * (clip.positions[:, p] + clip.positions[:, j])
        np.testing.assert_allclose(pts[:, 8 * b:8 * b + 8].mean(1), mid, atol=1e-4)
    from runner_usd.review.render import render_frame

    scene = ReviewScene(clip, aspect=16 / 9)  # the rig's mesh replaces the mannequin
    shown = render_frame(scene, 3, 160, 90)
    assert not any(n.mesh.is_visible for n in scene.bone_nodes)
    assert len(scene.skin_nodes) == 1 and scene.skin_nodes[0].mesh.is_visible
    scene.set_figure_visible(False)
    plate = render_frame(scene, 3, 160, 90)
    assert (np.abs(shown.astype(int) - plate.astype(int)).max(-1) > 30).sum() > 50  # drawn
    bare = ReviewScene(read_clip(str(outputs["rigify"])), aspect=16 / 9)  # no mesh: mannequin
    bare.pose(3)
    assert bare.skin_nodes == [] and all(n.mesh.is_visible for n in bare.bone_nodes)
    r = render_clip(str(outputs["unreal"]), str(tmp_path), frames="3:3", size=(160, 90),
                    progress=False)
    assert all(os.path.exists(f) for f in r["files"]["frames"])
