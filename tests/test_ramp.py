"""Speed ramps (issue 4, gene blending): a run from gene A to gene B over K cycles without a
visible jump, written as a valid UsdSkel file by ``runner-usd ramp``.

Fixtures: tests/data/ramp_3ms.gene.usda and tests/data/ramp_7ms.gene.usda, two steady genes of
the default body at 3 and 7 m/s (written with ``gene_asset.write_gene_asset``; every blend
between them has a steady cycle).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import DATA

from runner_usd import genes, ramp, variant
from runner_usd.usd import animation, gene_asset

A_FILE, B_FILE = DATA / "ramp_3ms.gene.usda", DATA / "ramp_7ms.gene.usda"
K = 8


@pytest.fixture(scope="module", autouse=True)
def _paper_model():
    """The fixtures record no model, so they are the paper model's genes: ramp them on it."""
    with variant.using(variant.PAPER):
        yield


@pytest.fixture(scope="module")
def ab():
    return gene_asset.read_gene_asset(A_FILE).gene, gene_asset.read_gene_asset(B_FILE).gene


@pytest.fixture(scope="module")
def run24(ab):
    return ramp.ramp_motion(*ab, K, fps=24.0)


def _seam_mask(m, pad_frames=1.01):
    """Frames within a seam window (or one frame either side of it)."""
    t = m.times
    seam = np.zeros(m.num_frames, bool)
    for a, b in m.extra["seam_windows"]:
        seam |= (t >= a - pad_frames / m.fps) & (t <= b + pad_frames / m.fps)
    return seam


def _jumps(m):
    """Largest per-frame joint angular change (rad) and root velocity change (m/frame) at the
    seams and within the steady cycles: ((seam_ang, steady_ang), (seam_dv, steady_dv))."""
    q = m.joint_rotations
    ang = 2 * np.arccos(np.clip(np.abs(np.sum(q[1:] * q[:-1], -1)), 0, 1)).max(axis=1)
    r = m.root_translation
    dv = np.linalg.norm(r[2:] - 2 * r[1:-1] + r[:-2], axis=1)  # change of the frame velocity
    seam = _seam_mask(m)
    s_ang = seam[1:] | seam[:-1]  # frame intervals that touch a seam
    s_dv = seam[1:-1]
    return (ang[s_ang].max(), ang[~s_ang].max()), (dv[s_dv].max(), dv[~s_dv].max())


def test_gene_blend_is_the_blend_commands():
    from runner_usd.cli.blend import blend_genes

    a = genes.default_gene(speed=3.0, stiffness=1e3, mass=50.0)
    b = genes.default_gene(speed=7.0, stiffness=1e5, mass=90.0, landing_angle=0.3)
    w = ramp.ramp_weights(6)
    got = ramp.blend_genes(a, b, w)
    for k, x in enumerate(w):
        np.testing.assert_allclose(got[k], blend_genes(a, b, x), rtol=1e-14)
    assert (got[0] == a).all() and (got[-1] == b).all()
    # ratio-scale genes blend geometrically (half-way between 1e3 and 1e5 N/m is 1e4), the
    # others linearly (half-way between 3 and 7 m/s is 5)
    mid = blend_genes(a, b, 0.5)
    assert mid[genes.INDEX["stiffness"]] == pytest.approx(1e4, rel=1e-12)
    assert mid[genes.INDEX["speed"]] == pytest.approx(5.0, rel=1e-12)


def test_all_cycles_in_one_simulate_call(ab, monkeypatch):
    calls = []
    real = ramp.simulate  # the model's simulate, as ramp imports it

    def counted(g, *args, **kw):
        calls.append(np.shape(g))
        return real(g, *args, **kw)

    monkeypatch.setattr(ramp, "simulate", counted)
    ramp.ramp_motion(*ab, 5)
    assert calls == [(5, genes.G)]


def test_speed_per_cycle_rises_from_a_to_b(run24, ab):
    m = run24
    v = m.extra["cycle_speed"]  # each cycle's own mean speed
    gene_speed = m.extra["ramp_genes"][:, genes.INDEX["speed"]]
    assert np.all(np.diff(gene_speed) > 0) and np.all(np.diff(v) > 0)
    np.testing.assert_allclose(v, gene_speed, rtol=2e-3)  # cycles are not retimed
    # measured on the run: travel between cycle starts over the time between them
    t, x = m.times, m.root_translation[:, 0]
    i = np.minimum(np.searchsorted(t, m.extra["cycle_start"] - 1e-9), m.num_frames - 1)
    measured = np.diff(x[i]) / np.diff(t[i])
    assert np.all(np.diff(measured) > 0)
    assert measured[0] == pytest.approx(ab[0][genes.INDEX["speed"]], rel=0.05)
    assert measured[-1] == pytest.approx(ab[1][genes.INDEX["speed"]], rel=0.05)


def test_many_cycles_still_monotonic(ab):
    """Small steps (0.1 m/s per cycle) stay monotonic: the cycles keep their exact lengths."""
    m = ramp.ramp_motion(*ab, 41, fps=24.0)
    assert np.all(np.diff(m.extra["cycle_speed"]) > 0)


@pytest.mark.parametrize("fps", [24.0, 120.0])
def test_no_visible_jump_at_the_seams(ab, fps):
    m = ramp.ramp_motion(*ab, K, fps=fps)
    (sa, ya), (sv, yv) = _jumps(m)
    assert sa <= 1.5 * ya, f"joint angular change: seams {sa:.4f} vs steady {ya:.4f} rad/frame"
    assert sv <= 1.5 * yv, f"root velocity change: seams {sv:.5f} vs steady {yv:.5f} m/frame"
    q = m.joint_rotations
    assert (np.sum(q[1:] * q[:-1], axis=-1) >= 0).all()  # one hemisphere throughout


def test_a_hard_cut_would_jump(ab):
    """The criterion catches a seam without the crossfade (at 120 fps a cut's speed change
    shows), so the crossfade is what keeps the ramp smooth."""
    from runner_usd.model import simulate

    g = ramp.ramp_genes(*ab, K)
    sim = simulate(g)
    parts = [sim.motion(k, fps=ramp.FINE_FPS, cycles=1) for k in range(K)]
    cut = ramp.stitch(parts, 120.0, crossfade=False)
    (_, _), (sv, yv) = _jumps(cut)
    assert sv > 1.5 * yv
    smooth = ramp.stitch(parts, 120.0)
    (_, _), (sv2, yv2) = _jumps(smooth)
    assert sv2 <= 1.5 * yv2


def test_root_continuous_feet_pinned_phase_consistent(run24):
    m = run24
    step = np.linalg.norm(np.diff(m.root_translation, axis=0), axis=1)
    assert step.max() <= 1.2 * m.extra["cycle_speed"].max() / m.fps  # no position jump
    for j in range(2):  # a foot on the ground does not slide (interpolation: < 0.1 mm)
        c = m.contact[:, j]
        slide = np.linalg.norm(np.diff(m.feet[:, j], axis=0), axis=1)[c[1:] & c[:-1]]
        assert len(slide) > 0 and slide.max() < 1e-4
    pos = m.joint_positions()
    np.testing.assert_allclose(m.feet, pos[:, [m.joint_names.index("l_ankle"),
                                               m.joint_names.index("r_ankle")]], atol=1e-12)
    # phase: 0 at every cycle start (left touchdown), increasing within a cycle
    assert ((m.phase >= 0) & (m.phase < 1)).all()
    wrap = np.flatnonzero(np.diff(m.phase) < -0.5)
    assert len(wrap) == K - 1
    assert np.all(m.contact[wrap + 1, 0] | (m.phase[wrap + 1] < 0.1))
    assert not (m.contact[:, 0] & m.contact[:, 1]).any()  # never both feet (a run)
    assert np.isfinite(m.cm_current).all() and np.isfinite(m.cm_target).all()


def test_cli_writes_a_valid_file_that_reproduces_the_motion(tmp_path, cli_run, capsys, run24):
    import json

    from pxr import Usd, UsdGeom, UsdSkel

    from runner_usd.usd.validate import usd_validators, validate

    out = tmp_path / "ramp.usda"
    assert cli_run("ramp", [str(A_FILE), str(B_FILE), "--cycles", str(K), "--out", str(out),
                            "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["cycles"] == K and summary["frames"] == run24.num_frames
    assert summary["speeds"][0] == 3.0 and summary["speeds"][-1] == 7.0
    assert cli_run("validate", [str(out)]) == 0
    st = Usd.Stage.Open(str(out))
    assert usd_validators(st) == [] and validate(out) == []
    assert st.GetEndTimeCode() == run24.num_frames - 1 and st.GetTimeCodesPerSecond() == 24
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(st.GetDefaultPrim()), Usd.PrimDefaultPredicate)
    sq = cache.GetSkelQuery(UsdSkel.Skeleton(st.GetPrimAtPath("/Runner/Skel")))
    world = np.array([np.array(sq.ComputeJointWorldTransforms(UsdGeom.XformCache(f)))
                      for f in range(run24.num_frames)]).reshape(run24.num_frames, -1, 4, 4)
    np.testing.assert_allclose(np.swapaxes(world, -1, -2), run24.world_matrices(), atol=1e-5)
    back = animation.read_animation(out)
    np.testing.assert_allclose(back.cm_current, run24.cm_current, atol=1e-6)
    np.testing.assert_allclose(back.cm_target, run24.cm_target, atol=1e-6)
    info = st.GetPrimAtPath("/Runner/Skel/Anim").GetCustomDataByKey("runner")["ramp"]
    assert list(info["weights"]) == list(ramp.ramp_weights(K))
    assert info["from"] == genes.gene_hash(gene_asset.read_gene_asset(A_FILE).gene)
    again = tmp_path / "again.usda"  # deterministic: the same inputs give the same bytes
    assert cli_run("ramp", [str(A_FILE), str(B_FILE), "--cycles", str(K), "--out", str(again),
                            "-q"]) == 0
    assert again.read_bytes() == out.read_bytes()


def _asset(path, **kw):
    # the fixtures' leg (0.846 m, written when the default gene's spring was rounded)
    kw.setdefault("leg_length", float(gene_asset.read_gene_asset(A_FILE).gene[0]))
    return gene_asset.write_gene_asset(path, genes.default_gene(**kw))


@pytest.mark.parametrize("case,code,needle", [
    ("one_cycle", 2, "--cycles"),
    ("missing", 2, "no such file"),
    ("body", 2, "leg_length"),
    ("singular", 1, "alpha"),
    ("infeasible", 1, "no steady cycle"),
    ("exists", 2, "exists"),
])
def test_bad_input_is_one_line_and_nothing_written(tmp_path, cli_run, capsys, case, code,
                                                   needle):
    a, b, cycles = str(A_FILE), str(B_FILE), "4"
    out = tmp_path / "ramp.usda"
    if case == "one_cycle":
        cycles = "1"
    elif case == "missing":
        b = str(tmp_path / "nope.gene.usda")
    elif case == "body":
        b = str(_asset(tmp_path / "tall.gene.usda", leg_length=0.95, speed=7.0))
    elif case == "singular":  # α goes 0.3 -> 0.7 through the eq 8 singularity at 0.5
        a = str(_asset(tmp_path / "a.gene.usda", alpha=0.3))
        b = str(_asset(tmp_path / "b.gene.usda", alpha=0.7))
        cycles = "3"
    elif case == "infeasible":  # the default body has no steady cycle at 3 m/s: B itself
        b = str(_asset(tmp_path / "slow.gene.usda", speed=3.0))
    elif case == "exists":
        out.write_text("#usda 1.0\n")
    capsys.readouterr()
    assert cli_run("ramp", [a, b, "--cycles", cycles, "--out", str(out)]) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and "Traceback" not in err[0], err
    if case == "exists":
        assert out.read_text() == "#usda 1.0\n"
    else:
        assert not out.exists()


# tests/data/ramp_natural_3ms.gene.usda and ramp_natural_7ms.gene.usda: the natural model's
# β = 0 runs of the default adult at 3 and 7 m/s (`runner-usd evolve`, 128 × 40 by default,
# seed 0), whose blends at 4.71 and 6.43 m/s (cycles 4 and 7 of 8) have no steady cycle.
NATURAL = DATA / "ramp_natural_3ms.gene.usda", DATA / "ramp_natural_7ms.gene.usda"


@pytest.fixture(scope="module")
def natural_ab():
    a, b = (gene_asset.read_gene_asset(f) for f in NATURAL)
    assert a.model == b.model == variant.NATURAL
    return a.gene, b.gene


def test_a_blend_without_a_steady_cycle_runs_the_nearest_gene_that_has_one(natural_ab):
    from runner_usd.model import simulate

    with variant.using(variant.NATURAL):
        blends = ramp.ramp_genes(*natural_ab, K)
        bad = np.flatnonzero(~simulate(blends, grids=False).feasible)
        assert len(bad) >= 1  # the case the fixtures were chosen for
        with pytest.raises(ramp.RampInfeasibleError, match="has no steady cycle"):
            ramp.ramp_motion(*natural_ab, K, repair=False)
        m = ramp.ramp_motion(*natural_ab, K)
        run, blend = m.extra["ramp_genes"], m.extra["ramp_blend"]
        np.testing.assert_array_equal(blend, blends)
        np.testing.assert_array_equal(m.extra["ramp_repaired"], bad)
        assert simulate(run, grids=False).feasible.all()
        others = [n for n in genes.NAMES if n not in ("stiffness", "landing_angle")]
        cols = [genes.INDEX[n] for n in others]
        np.testing.assert_array_equal(run[:, cols], blend[:, cols])  # the speed among them
        good = np.setdiff1d(np.arange(K), bad)
        np.testing.assert_array_equal(run[good], blend[good])
        for n in ("stiffness", "landing_angle"):
            rel = np.abs(run[bad, genes.INDEX[n]] / blend[bad, genes.INDEX[n]] - 1)
            assert np.all(rel <= ramp.REPAIR_SPAN + 1e-12), (n, rel)
        speeds = run[:, genes.INDEX["speed"]]
        assert np.all(np.diff(speeds) > 0) and speeds[0] == 3.0 and speeds[-1] == 7.0


def test_cli_reports_each_repaired_cycle(tmp_path, cli_run, capsys):
    out = tmp_path / "ramp.usda"
    code = cli_run("ramp", [str(NATURAL[0]), str(NATURAL[1]), "--cycles", str(K),
                            "--out", str(out), "--json"])
    assert code == 0 and out.exists()
    cap = capsys.readouterr()
    rep = json.loads(cap.out)["repaired"]
    assert [r["cycle"] for r in rep] == [4, 7]
    lines = [x for x in cap.err.splitlines() if "the blend has no steady cycle" in x]
    assert len(lines) == 2 and "cycle 4 of 8 (4.71 m/s)" in lines[0]
    assert all(r["stiffness"][0] != r["stiffness"][1] or
               r["landing_angle"][0] != r["landing_angle"][1] for r in rep)
    code = cli_run("ramp", [str(NATURAL[0]), str(NATURAL[1]), "--cycles", str(K),
                            "--out", str(tmp_path / "refused.usda"), "--no-repair"])
    assert code == 1 and not (tmp_path / "refused.usda").exists()
    assert "nothing written" in capsys.readouterr().err
    assert cli_run("validate", [str(out)]) == 0  # the repaired ramp is a valid file
