"""The genetic algorithm (runner_usd.evolve) against stand-in fitness functions.

The stand-ins have the interface of runner_usd.fitness.evaluate (``(B, G)`` genes and β in,
Scores with ``(B,)`` eval, gamma, effort, feasible, reason out) and known optima, so the tests
check what the algorithm promises independently of the running model: bounds and fixed genes,
determinism whatever the map, elitism, elimination counts, checkpoints that resume bit for bit,
JSON results, and the Pareto front.
"""

from __future__ import annotations

import concurrent.futures
import json
from dataclasses import dataclass

import numpy as np
import pytest

from runner_usd import genes as gt
from runner_usd.character import default_character
from runner_usd.errors import InputError, OutputExistsError, ParameterError
from runner_usd.evolve import (
    NONFINITE,
    Encoding,
    EvolveResult,
    EvolveSpec,
    GeneticAlgorithm,
    crowding_distance,
    eval_beta,
    evaluate_population,
    evolve,
    nondominated_rank,
    two_sided_rank,
)
from runner_usd.evolve.operators import (
    gaussian_mutation,
    latin_hypercube,
    polynomial_mutation,
    sbx,
    tournament,
)
from runner_usd.fitness import eval_any

# -- stand-in fitness functions -------------------------------------------------------------------

FREE = [gt.INDEX[n] for n in ("stiffness", "landing_angle", "alpha", "swing_scale_x",
                              "swing_scale_y", "swing_start_x", "swing_start_y")]
C1 = np.linspace(0.3, 0.7, len(FREE))  # optimum of γ, in the stand-in's linear unit box
C2 = C1[::-1].copy()  # optimum of E_r


@dataclass
class Scores:
    eval: np.ndarray
    gamma: np.ndarray
    effort: np.ndarray
    feasible: np.ndarray
    reason: np.ndarray


def _unit(genes):
    g = np.asarray(genes, dtype=np.float64)
    return ((g - gt.LOW) / (gt.HIGH - gt.LOW))[:, FREE]


def _scores(gamma, effort, reason, beta):
    feasible = reason == 0
    ev = np.asarray(eval_any(gamma, effort, beta)[0])  # eq 15/16 as printed
    nan = np.where(feasible, 1.0, np.nan)  # what a careless model might return
    return Scores(ev * nan, gamma * nan, effort * nan, feasible, reason)


def standin_evaluate(genes, beta=0.0):
    """Rastrigin-rippled γ around C1, E_r around C2, feasible only within 0.5 of C1 (~4 %)."""
    u = _unit(genes)
    d1 = u - C1
    gamma = 4 * np.sum(d1**2, 1) + 0.05 * np.sum(1 - np.cos(8 * np.pi * d1), 1)
    effort = 6 * np.sum((u - C2) ** 2, 1)
    reason = np.zeros(len(u), dtype=int)
    reason[np.sqrt(np.sum(d1**2, 1)) > 0.5] = 3  # "no steady cycle"
    reason[u[:, 0] < 0.15] = 2  # "no flight"
    reason[np.abs(np.asarray(genes)[:, gt.INDEX["alpha"]] - 0.5) < gt.ALPHA_SINGULAR_BAND] = 9
    return _scores(gamma, effort, reason, beta)


def sphere_evaluate(genes, beta=0.0):
    """γ = shifted sphere with minimum 0 at C1, E_r = 0; infeasible where the spring is soft."""
    u = _unit(genes)
    gamma = 10 * np.sum((u - C1) ** 2, 1)
    reason = np.where(u[:, 0] < 0.15, 2, 0)
    return _scores(gamma, np.zeros(len(u)), reason, beta)


def conflict_evaluate(genes, beta=0.0):
    """γ and E_r in conflict along C1-C2 (the two-objective front is that segment)."""
    u = _unit(genes)
    gamma = 2 * np.sum((u - C1) ** 2, 1)
    effort = 2 * np.sum((u - C2) ** 2, 1)
    reason = np.where(u[:, 0] < 0.05, 2, 0)
    return _scores(gamma, effort, reason, beta)


def infeasible_evaluate(genes, beta=0.0):
    n = len(genes)
    return Scores(np.ones(n), np.full(n, np.inf), np.full(n, np.inf), np.zeros(n, bool),
                  np.full(n, 3))


class Interrupt:
    """Evaluates like ``fn`` but raises KeyboardInterrupt (Ctrl-C) at generation number ``at``:
    on the ``at``-th call with a whole generation (``population`` genes; the start search's
    calls, one gene and then its grid, are not generations)."""

    def __init__(self, fn, at, population=32):
        self.fn, self.at, self.population, self.calls = fn, at, population, 0

    def __call__(self, genes, beta=0.0):
        if len(genes) == self.population:
            self.calls += 1
            if self.calls == self.at:
                raise KeyboardInterrupt
        return self.fn(genes, beta)


def small(**kw):
    return EvolveSpec(**{"speed": 5.0, "population": 32, "generations": 12, **kw})


# -- spec and encoding ----------------------------------------------------------------------------

@pytest.mark.parametrize("kw, name", [
    ({"beta": 1.0}, "beta"), ({"beta": -0.1}, "beta"), ({"beta": float("nan")}, "beta"),
    ({"speed": 0.1}, "speed"), ({"population": 2}, "population"),
    ({"generations": 0}, "generations"), ({"fixed": {"nope": 1.0}}, "nope"),
    ({"free": ("speed",)}, "speed"), ({"free": ("wings",)}, "wings"),
    ({"fixed": {"leg_length": 5.0}}, "leg_length"), ({"fixed": {"alpha": 0.5}}, "alpha"),
    ({"fixed": {"eta": 3.0}, "free": ("eta",)}, "eta"), ({"fixed": {"speed": 4.0}}, "speed"),
])
def test_spec_rejects_bad_input_in_one_line(kw, name):
    with pytest.raises(ParameterError) as e:
        EvolveSpec(**{"speed": 5.0, **kw})
    assert name in str(e.value) and "\n" not in str(e.value)


def test_fixed_genes_follow_the_paper():
    """ẋ from the user; l and m from the character; η = 5 unless freed (§4)."""
    char = default_character()
    f = EvolveSpec(speed=3.0).fixed_values()
    assert f == {"leg_length": char.spring_length, "speed": 3.0, "mass": char.mass, "eta": 5.0}
    f = EvolveSpec(speed=3.0, free=("eta", "mass"), fixed={"leg_length": 1.0}).fixed_values()
    assert f == {"leg_length": 1.0, "speed": 3.0}


def test_asked_genes_are_in_bounds_fixed_and_never_singular():
    spec = small(speed=3.5, fixed={"stiffness": 15000.0}, free=("eta",), generations=6)
    ga = GeneticAlgorithm(spec, seed=3)
    etas = []
    while not ga.stop():
        X = ga.ask()
        assert X.shape == (32, gt.G) and X.dtype == np.float64
        assert np.array_equal(ga.ask(), X)  # asking again before tell gives the same genes
        gt.check(X)  # bounds, and α outside eq 8's singular band
        assert np.all(X[:, gt.INDEX["speed"]] == 3.5)
        assert np.all(X[:, gt.INDEX["stiffness"]] == 15000.0)
        assert np.all(X[:, gt.INDEX["leg_length"]] == default_character().spring_length)
        assert np.all(X[:, gt.INDEX["mass"]] == default_character().mass)
        etas.append(X[:, gt.INDEX["eta"]])
        ga.tell(X, standin_evaluate(X))
    assert np.ptp(np.concatenate(etas)) > 1.0  # freed η is searched


def test_encoding_round_trips_and_searches_stiffness_on_a_log_scale():
    enc = Encoding(EvolveSpec(speed=5.0).fixed_values())
    u = np.random.default_rng(0).random((500, enc.n))
    x = enc.decode(u)
    a = gt.INDEX["alpha"]
    raw = gt.LOW[a] + u[:, enc.names.index("alpha")] * (gt.HIGH[a] - gt.LOW[a])
    moved = np.abs(raw - 0.5) < gt.ALPHA_SINGULAR_BAND  # decoded to the band's edge (eq 8)
    assert 0 < moved.sum() < 40
    assert np.all(np.abs(x[moved, a] - 0.5) >= gt.ALPHA_SINGULAR_BAND)
    np.testing.assert_allclose(enc.encode(x)[~moved], u[~moved], atol=1e-12)
    mid = enc.decode(np.full((1, enc.n), 0.5))[0]
    assert mid[gt.INDEX["stiffness"]] == pytest.approx(np.sqrt(200.0 * 200000.0))


# -- operators ------------------------------------------------------------------------------------

def test_operators_keep_children_in_the_box():
    rng = np.random.default_rng(1)
    p1, p2 = rng.random((400, 5)), rng.random((400, 5))
    p1[:50] = 0.0
    p2[50:100] = 1.0
    c1, c2 = sbx(rng, p1, p2, 15.0, 1.0)
    for c in (c1, c2, polynomial_mutation(rng, p1, 20.0, 1.0),
              gaussian_mutation(rng, p1, np.full(5, 0.5), 1.0), latin_hypercube(rng, 64, 5)):
        assert np.all((c >= 0) & (c <= 1))
    # SBX puts one child on each side of its parents' mean, and near the parents for large η
    mean = 0.5 * (p1 + p2)
    assert np.all(np.minimum(c1, c2) <= mean + 1e-12) and np.all(np.maximum(c1, c2) >= mean - 1e-12)
    n1, n2 = sbx(rng, p1, p2, 1e6, 1.0)
    assert np.allclose(np.sort(np.stack([n1, n2]), 0), np.sort(np.stack([p1, p2]), 0), atol=1e-3)
    assert np.array_equal(polynomial_mutation(rng, p1, 20.0, 0.0), p1)


def test_latin_hypercube_fills_every_stratum():
    x = latin_hypercube(np.random.default_rng(2), 16, 3)
    for j in range(3):
        assert sorted(np.floor(x[:, j] * 16).astype(int)) == list(range(16))


def test_tournament_prefers_the_front_of_the_pool():
    rng = np.random.default_rng(0)
    assert tournament(rng, 100, 2000, 2).mean() < tournament(rng, 100, 2000, 1).mean()
    assert tournament(rng, 1, 10, 2).tolist() == [0] * 10


# -- the algorithm --------------------------------------------------------------------------------

def test_converges_on_a_sphere_and_beats_random_search_at_the_same_budget():
    spec = small(population=48, generations=30)
    r = evolve(spec, seed=0, evaluate=sphere_evaluate, progress=False)
    assert r.scores["eval"] < 1e-3
    np.testing.assert_allclose(_unit(r.gene[None])[0], C1, atol=0.02)
    u = np.random.default_rng(0).random((spec.population * spec.generations, len(FREE)))
    X = Encoding(spec.fixed_values()).decode(u)
    assert r.scores["eval"] < 0.01 * np.nanmin(sphere_evaluate(X).eval)
    best = [h["best_eval"] for h in r.history]
    assert all(b1 <= b0 for b0, b1 in zip(best, best[1:], strict=False))  # elitism


def test_history_counts_eliminated_genes_by_reason_and_the_population_survives():
    ga = GeneticAlgorithm(small(population=64, generations=15), seed=5)
    while not ga.stop():
        X = ga.ask()
        s = standin_evaluate(X)
        ga.tell(X, s)
        h = ga.history[-1]
        codes, counts = np.unique(s.reason[~s.feasible], return_counts=True)
        assert h["eliminated"] == {str(c): int(k) for c, k in zip(codes, counts, strict=True)}
        assert h["feasible"] + sum(h["eliminated"].values()) == h["batch"] == 64
    assert ga.history[0]["feasible"] < 0.2 * 64  # most random genes are infeasible ...
    assert ga.history[-1]["feasible"] > 0.5 * 64  # ... the bred ones mostly are not
    r = ga.result()
    assert r.scores["feasible"] and r.scores["eval"] == ga.history[-1]["best_eval"]
    assert r.evaluations == 15 * 64 == ga.history[-1]["evaluations"]


def test_no_feasible_gene_gives_a_clean_result():
    ga = GeneticAlgorithm(small(generations=3), seed=0)
    asked = []
    while not ga.stop():
        asked.append(ga.ask())
        ga.tell(asked[-1], infeasible_evaluate(asked[-1]))
    assert not np.array_equal(asked[1], asked[2])  # resampled, not bred from the eliminated
    r = ga.result()
    assert r.gene is None and not r.feasible and r.scores["eval"] is None
    assert r.history[-1]["eliminated"] == {"3": 32} and r.history[-1]["best_eval"] is None
    json.loads(r.to_json(), parse_constant=pytest.fail)  # no NaN / Infinity


def test_feasible_flag_with_nonfinite_scores_is_eliminated():
    def evaluate(genes, beta):
        s = sphere_evaluate(genes, beta)
        s.feasible[:5] = True
        s.eval[:5] = np.nan  # a model bug must not become the best gene
        return s

    ga = GeneticAlgorithm(small(generations=1), seed=0)
    X = ga.ask()
    ga.tell(X, evaluate(X, 0.0))
    assert ga.history[0]["eliminated"].get(str(NONFINITE), 0) >= 1
    assert np.isfinite(ga.result().scores["eval"])


def test_same_seed_same_gene_bit_for_bit_whatever_the_map():
    spec = small()
    ref = evolve(spec, seed=7, evaluate=standin_evaluate, progress=False)
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        runs = [
            evolve(spec, seed=7, evaluate=standin_evaluate, map=map, chunks=5, progress=False),
            evolve(spec, seed=7, evaluate=standin_evaluate, map=pool.map, chunks=3,
                   progress=False),
            # a Dask-like map that hands back futures
            evolve(spec, seed=7, evaluate=standin_evaluate, chunks=4, progress=False,
                   map=lambda f, xs: [pool.submit(f, x) for x in xs]),
        ]
    for r in runs:
        assert r.gene.tobytes() == ref.gene.tobytes()
        assert r.to_json() == ref.to_json()
    other = evolve(spec, seed=8, evaluate=standin_evaluate, progress=False)
    assert other.gene.tobytes() != ref.gene.tobytes()


def test_evaluate_population_through_chunks_equals_one_batch():
    X = GeneticAlgorithm(small(population=50), seed=1).ask()
    one = evaluate_population(X, standin_evaluate, 0.2)
    many = evaluate_population(X, standin_evaluate, 0.2, map=map, chunks=7)
    for k in one:
        assert np.array_equal(one[k], many[k])
    assert np.all(np.isinf(one["eval"][~one["feasible"]]))


def test_progress_bar_shows_generation_best_and_feasible_share(capsys):
    evolve(small(generations=3), seed=0, evaluate=standin_evaluate, progress=True)
    err = capsys.readouterr().err
    assert "3/3" in err and "best" in err and "feasible" in err and "%" in err


# -- checkpoints and results ----------------------------------------------------------------------

def test_resume_after_ctrl_c_gives_the_uninterrupted_result_bit_for_bit(tmp_path):
    spec = small()
    ref = evolve(spec, seed=2, evaluate=standin_evaluate, progress=False)
    ck = tmp_path / "run.ckpt.npz"
    with pytest.raises(KeyboardInterrupt):
        evolve(spec, seed=2, evaluate=Interrupt(standin_evaluate, at=6), checkpoint=ck,
               progress=False)
    assert [p.name for p in tmp_path.iterdir()] == [ck.name]  # no temporary left behind
    assert GeneticAlgorithm.load(ck).generation == 5
    resumed = evolve(spec, seed=2, evaluate=standin_evaluate, checkpoint=ck, resume=True,
                     progress=False)
    assert resumed.to_json() == ref.to_json()
    assert resumed.gene.tobytes() == ref.gene.tobytes()


def test_resume_from_any_generation_of_every_phase_is_bit_exact(tmp_path):
    # 12 generations: islands 4 → 2 (0-4), two refinements (5-7), the better one alone (8-11).
    spec = small()
    ref = evolve(spec, seed=3, evaluate=standin_evaluate, progress=False).to_json()
    assert [h["phase"] for h in json.loads(ref)["history"]] == ["islands"] * 5 + ["refine"] * 7
    for at in range(2, 13):
        ck = tmp_path / f"c{at}.npz"
        with pytest.raises(KeyboardInterrupt):
            evolve(spec, seed=3, evaluate=Interrupt(standin_evaluate, at=at), checkpoint=ck,
                   progress=False)
        again = evolve(spec, seed=3, evaluate=standin_evaluate, checkpoint=ck, resume=True,
                       progress=False)
        assert again.to_json() == ref, at


def test_resume_with_more_generations_extends_the_run(tmp_path):
    # The phases are planned when a run starts; more generations go on refining its best gene.
    ck, ck2 = tmp_path / "c.npz", tmp_path / "c2.npz"
    longer = small(generations=16)
    short = evolve(small(), seed=4, evaluate=standin_evaluate, checkpoint=ck, progress=False)
    ck2.write_bytes(ck.read_bytes())
    extended = evolve(longer, seed=4, evaluate=standin_evaluate, checkpoint=ck, resume=True,
                      progress=False)
    assert extended.generations == 16 and extended.history[:12] == short.history
    assert [h["phase"] for h in extended.history[12:]] == ["refine"] * 4
    assert extended.scores["eval"] <= short.scores["eval"]
    assert GeneticAlgorithm.load(ck).plan == 12
    # ... and an extension interrupted and resumed is the uninterrupted extension, bit for bit.
    with pytest.raises(KeyboardInterrupt):
        evolve(longer, seed=4, evaluate=Interrupt(standin_evaluate, at=3), checkpoint=ck2,
               resume=True, progress=False)
    again = evolve(longer, seed=4, evaluate=standin_evaluate, checkpoint=ck2, resume=True,
                   progress=False)
    assert again.to_json() == extended.to_json()


def test_checkpoint_guards(tmp_path):
    ck = tmp_path / "c.npz"
    evolve(small(generations=2), seed=1, evaluate=standin_evaluate, checkpoint=ck,
           progress=False)
    with pytest.raises(OutputExistsError, match="--resume"):
        evolve(small(generations=2), seed=1, evaluate=standin_evaluate, checkpoint=ck,
               progress=False)
    with pytest.raises(InputError, match="seed"):
        evolve(small(generations=2), seed=2, evaluate=standin_evaluate, checkpoint=ck,
               resume=True, progress=False)
    with pytest.raises(InputError, match="beta"):
        evolve(small(generations=2, beta=0.5), seed=1, evaluate=standin_evaluate,
               checkpoint=ck, resume=True, progress=False)
    r = evolve(small(generations=2), seed=2, evaluate=standin_evaluate, checkpoint=ck,
               force=True, progress=False)
    assert r.seed == 2
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="bad.npz"):
        GeneticAlgorithm.load(bad)


def test_result_json_round_trips_exactly_and_has_no_clock(tmp_path):
    r = evolve(small(pareto=True), seed=3, evaluate=conflict_evaluate, progress=False)
    text = r.to_json()
    back = EvolveResult.from_json(text)
    assert back.to_json() == text
    assert back.gene.tobytes() == r.gene.tobytes()
    assert np.array_equal(back.front.genes, r.front.genes)
    doc = json.loads(text, parse_constant=pytest.fail)
    assert not {"time", "date", "host", "elapsed"} & set(doc)
    path = r.save(tmp_path / "r.json")
    with pytest.raises(OutputExistsError):
        r.save(path)
    assert EvolveResult.load(path).to_json() == text
    (tmp_path / "junk.json").write_text("{")
    with pytest.raises(InputError, match="junk.json"):
        EvolveResult.load(tmp_path / "junk.json")


# -- multi-objective mode -------------------------------------------------------------------------

def test_nondominated_rank_and_crowding_on_a_known_set():
    f = np.array([[0, 3], [1, 1], [3, 0], [2, 2], [3, 3], [np.inf, np.inf]], dtype=float)
    assert nondominated_rank(f).tolist() == [0, 0, 0, 1, 2, 3]
    d = crowding_distance(f[:3], np.zeros(3, int))
    assert np.isinf(d[0]) and np.isinf(d[2]) and np.isfinite(d[1])
    # the brisk side keeps the least-γ gene at high effort, which min-min sorting drops
    g, e = np.array([0.0, 1.0, 0.5]), np.array([0.0, 2.0, 3.0])
    assert nondominated_rank(np.stack([g, e], 1)).tolist() == [0, 1, 1]
    assert two_sided_rank(g, e, 9.0).tolist() == [0, 1, 0]


def test_eval_beta_is_eq16_and_aims_above_the_economical_run_with_a_reference(paper_model):
    g, e = np.array([0.0, 0.3, 2.0]), np.array([0.25, 1.0, 4.0])
    # as printed: E = (β/(1−β) − E_r)²
    np.testing.assert_allclose(eval_beta(g, e, 0.2),
                               1 - 0.5 / (1 + g) - 0.5 / (1 + (0.25 - e) ** 2))
    assert eval_beta(0.0, 0.25, 0.2) == 0.0  # γ = 0 and E_r on target
    from runner_usd import fitness

    for beta in (0.0, 0.2, 0.7):
        ref = fitness.eval_eq15(g, e) if beta == 0 else fitness.eval_beta(g, e, beta)[0]
        np.testing.assert_allclose(eval_beta(g, e, beta), ref)
    # with the β = 0 run's effort 0.5 and angular 0.1: x = (E_θ − 0.1)/0.5, E = (t − x)² + E_m/0.5
    angular, metab = np.array([0.1, 0.225, 1.0]), np.array([0.4, 0.4, 0.4])
    ev, E = fitness.eval_beta(g, angular + metab, 0.2, {"effort": 0.5, "angular": 0.1}, angular,
                              metab)
    x = (angular - 0.1) / 0.5
    np.testing.assert_allclose(E, (0.25 - x) ** 2 + 0.8)
    assert np.argmin(E) == 1  # 25 % of the economical effort more, in the limbs
    from runner_usd import variant

    with variant.using(variant.NATURAL):  # x: E_r's excess over 0.5 in units of E_θ,0 = 0.1
        angular = np.array([0.1, 0.125, 0.225])
        _, E = fitness.eval_beta(g, angular + metab, 0.2, {"effort": 0.5, "angular": 0.1},
                                 angular, metab)
        np.testing.assert_allclose(E, (0.25 - (angular + metab - 0.5) / 0.1) ** 2 + 0.8)
        assert np.argmin(E) == 1  # a quarter of the economical run's limb effort more


def test_pareto_front_serves_every_beta_without_evolving_again():
    """One front run, at the budget of the four single-β runs it replaces, picks as well."""
    r = evolve(small(pareto=True, population=128, generations=50), seed=1,
               evaluate=conflict_evaluate, progress=False)
    front = r.front
    assert len(front) >= 10 and np.all(np.diff(front.effort) >= 0)
    assert r.history[-1]["front_size"] == len(front)
    betas = [0.0, 0.2, 0.45, 0.7]
    picks = [r.pick(b) for b in betas]
    efforts = [s["effort"] for _, s in picks]
    assert all(b >= a for a, b in zip(efforts, efforts[1:], strict=False)), efforts
    assert efforts[-1] > efforts[1] + 1.0  # brisk β picks a clearly more effortful gene
    for b, (gene, s) in zip(betas, picks, strict=True):
        direct = evolve(small(beta=b, population=64, generations=25), seed=1,
                        evaluate=conflict_evaluate, progress=False)
        assert s["eval"] <= direct.scores["eval"] + 0.01, (b, s, direct.scores)
        np.testing.assert_allclose(conflict_evaluate(gene[None], b).eval[0], s["eval"])
    with pytest.raises(ParameterError):
        r.pick(1.0)
