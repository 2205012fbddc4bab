"""Scene theories: the three fusion stages, relation priors, GA against brute force."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mvrec.errors import ConfigError, InputError
from mvrec.fusion.dempster_shafer import BinaryCombination, BinaryMass, combine_binary, combine_binary_many
from mvrec.fusion.part_masses import (
    AbsentPart,
    PartMassConfig,
    PresentPart,
    absent_part_mass,
    accumulate_parts,
)
from mvrec.fusion.scene_theory import (
    RELATIONS,
    ObjectHypothesis,
    PartMass,
    PartWeight,
    Relation,
    SceneKnowledge,
    SceneProblem,
    SceneTheoryConfig,
    metric_mass,
    prepare_scene,
    scene_mass,
    search_brute_force,
    search_ga,
    semantic_mass,
    theory_mass,
)

MODELS = ("chair", "table", "monitor", "cup")


def _hyp(model: str, segments: tuple[int, ...], *masses: tuple[float, float, bool]) -> ObjectHypothesis:
    parts = tuple(
        PartMass(part=f"p{i}", mass=BinaryMass.from_support(h, n), found=f)
        for i, (h, n, f) in enumerate(masses)
    )
    return ObjectHypothesis(model=model, segments=frozenset(segments), parts=parts)


def _combined(*ms: BinaryMass) -> BinaryMass:
    r = combine_binary_many(ms)
    if not isinstance(r, BinaryCombination):
        pytest.fail(f"unexpected total conflict: {r}")
    return r.mass


# ---------------------------------------------------------------- stages


def test_metric_stage_weights_found_and_missing_parts() -> None:
    seat, back = BinaryMass(0.5, 0.1, 0.4), BinaryMass(0.0, 0.6, 0.4)
    h = ObjectHypothesis(
        model="chair",
        segments=frozenset({1}),
        parts=(PartMass(part="seat", mass=seat, found=True), PartMass(part="back", mass=back, found=False)),
    )
    assert metric_mass(h).as_tuple() == pytest.approx(_combined(seat, back).as_tuple())
    kb = SceneKnowledge(part_weights={("chair", "seat"): PartWeight(positive=2.0, negative=0.1)})
    want = _combined(seat.weighted(2.0), back)  # positive weight for the found seat, 1 for the back
    assert metric_mass(h, kb).as_tuple() == pytest.approx(want.as_tuple())
    kb2 = SceneKnowledge(part_weights={("chair", "back"): PartWeight(positive=5.0, negative=0.5)})
    assert metric_mass(h, kb2).as_tuple() == pytest.approx(_combined(seat, back.weighted(0.5)).as_tuple())


def test_metric_stage_total_conflict_rejects() -> None:
    h = _hyp("chair", (1,), (1.0, 0.0, True), (0.0, 1.0, False))
    assert metric_mass(h).is_rejection


def test_from_evidence_uses_the_part_masses() -> None:
    cfg = PartMassConfig(variant="full", null_q=0.0)  # the paper's eq. 13 (no null candidate)
    seat = PresentPart(part="seat", segment=4, q=0.8, s=0.2, area_m2=0.2, model_area_m2=0.25, distance_m=1.0)
    h = ObjectHypothesis.from_evidence("chair", [seat], [AbsentPart(part="back", visibility=0.9)], config=cfg)
    assert h.segments == frozenset({4})
    masses = {p.part: (p.mass.as_tuple(), p.found) for p in h.parts}
    assert masses["seat"][0] == pytest.approx((0.48, 0.12, 0.4)) and masses["seat"][1]
    assert masses["back"][0] == pytest.approx((0.0, 0.8, 0.2)) and not masses["back"][1]


def test_from_tracks_after_accumulation() -> None:
    tracks = accumulate_parts({}, {"seat": BinaryMass(0.6, 0.1, 0.3)}, {"back": absent_part_mass(0.3)})
    h = ObjectHypothesis.from_tracks("chair", tracks, segments=[2])
    found = {p.part: p.found for p in h.parts}
    assert found == {"seat": True, "back": False}


def test_semantic_stage_priors_and_categorical_rejection() -> None:
    metric = BinaryMass(0.5, 0.2, 0.3)
    positive = BinaryMass(0.3, 0.0, 0.7)
    assert semantic_mass(metric, [positive]).h > metric.h
    assert semantic_mass(metric, []).as_tuple() == pytest.approx(metric.as_tuple())
    impossible = BinaryMass(0.0, 1.0, 0.0)
    assert semantic_mass(metric, [positive, impossible]).is_rejection
    # against certain metric evidence too (eq. 6 is in total conflict; the rule wins)
    assert semantic_mass(BinaryMass(1.0, 0.0, 0.0), [impossible]).is_rejection


def test_scene_stage_scales_by_one_tenth_unless_rejected() -> None:
    one = scene_mass([BinaryMass(0.6, 0.2, 0.2)])
    assert one.as_tuple() == pytest.approx((0.06, 0.02, 0.92))
    two = scene_mass([BinaryMass(0.6, 0.2, 0.2), BinaryMass(0.5, 0.0, 0.5)])
    ref = combine_binary(BinaryMass(0.06, 0.02, 0.92), BinaryMass(0.05, 0.0, 0.95))
    assert isinstance(ref, BinaryCombination)
    assert two.as_tuple() == pytest.approx(ref.mass.as_tuple())
    with_rejected = scene_mass([BinaryMass(0.9, 0.0, 0.1), BinaryMass(0.0, 1.0, 0.0)])
    assert with_rejected.is_rejection and with_rejected.h == 0.0
    assert scene_mass([]).is_vacuous


# ---------------------------------------------------------------- relations


def test_categorical_rejection_makes_the_theory_impossible() -> None:
    chair = _hyp("chair", (0,), (0.7, 0.1, True))
    monitor = _hyp("monitor", (1,), (0.8, 0.1, True))
    kb = SceneKnowledge(relation_priors={("chair", "above", "monitor"): BinaryMass(0.0, 1.0, 0.0)})
    p = prepare_scene([chair, monitor], [Relation(0, "above", 1)], kb)
    both = theory_mass(p, [0, 1])
    assert both.impossible and both.mass.h == 0.0 and both.mass.is_rejection
    assert not theory_mass(p, [0]).impossible and theory_mass(p, [0]).mass.h > 0
    best = search_brute_force(p)
    assert best.chosen == (1,) and not best.impossible  # the stronger one alone
    assert search_ga(p, rng=0).chosen == (1,)
    # without the rule both are accepted
    free = prepare_scene([chair, monitor], [Relation(0, "above", 1)], SceneKnowledge())
    assert search_brute_force(free).chosen == (0, 1)


def test_positive_relation_prior_raises_the_theory() -> None:
    monitor = _hyp("monitor", (0,), (0.5, 0.3, True))
    table = _hyp("table", (1,), (0.5, 0.3, True))
    kb = SceneKnowledge(relation_priors={("monitor", "above", "table"): BinaryMass(0.4, 0.0, 0.6)})
    plain = theory_mass(prepare_scene([monitor, table]), [0, 1])
    with_prior = theory_mass(prepare_scene([monitor, table], [Relation(0, "above", 1)], kb), [0, 1])
    assert with_prior.mass.h > plain.mass.h
    assert with_prior.object_masses[0].h > plain.object_masses[0].h
    assert with_prior.object_masses[1].as_tuple() == pytest.approx(plain.object_masses[1].as_tuple())


def test_relation_bad_input() -> None:
    with pytest.raises(InputError, match="unknown relation 'on_top_of'"):
        Relation(0, "on_top_of", 1)
    with pytest.raises(InputError, match="unknown relation 'near'"):
        SceneKnowledge(relation_priors={("cup", "near", "table"): BinaryMass(0.2, 0.0, 0.8)})
    with pytest.raises(InputError, match="two different hypotheses"):
        Relation(1, "beside", 1)
    with pytest.raises(InputError, match="hypothesis index ≥ 1"):
        prepare_scene([_hyp("cup", (0,), (0.5, 0.1, True))], [Relation(0, "beside", 1)])
    assert set(RELATIONS) == {"above", "below", "beside"}


def test_inconsistent_theory_is_rejected_as_input() -> None:
    p = prepare_scene([_hyp("cup", (0, 1), (0.5, 0.1, True)), _hyp("chair", (1,), (0.5, 0.1, True))])
    with pytest.raises(InputError, match=r"both use segment\(s\) \[1\]"):
        theory_mass(p, [0, 1])
    with pytest.raises(InputError, match="at least one segment"):
        _hyp("cup", ())
    with pytest.raises(ConfigError, match="scale"):
        SceneTheoryConfig(scale=0.0)


# ---------------------------------------------------------------- search


def _random_scene(
    rng: np.random.Generator, n_hyp: int, n_seg: int, n_rel: int, config: SceneTheoryConfig | None = None
) -> SceneProblem:
    hyps = []
    for _ in range(n_hyp):
        segs = tuple(int(s) for s in rng.choice(n_seg, size=int(rng.integers(1, 4)), replace=False))
        masses = []
        for _ in segs:
            h = rng.uniform(0.1, 0.9)
            masses.append((h, (1.0 - h) * rng.uniform(0.0, 0.6), True))
        for _ in range(int(rng.integers(0, 3))):
            masses.append((0.0, rng.uniform(0.0, 1.0), False))
        hyps.append(_hyp(str(rng.choice(MODELS)), segs, *masses))
    rels = []
    for _ in range(n_rel):
        a, b = rng.choice(n_hyp, size=2, replace=False)
        rels.append(Relation(int(a), str(rng.choice(RELATIONS)), int(b)))
    priors = {}
    for key in itertools.product(MODELS, RELATIONS, MODELS):
        u = rng.random()
        priors[key] = (
            BinaryMass(0.0, 1.0, 0.0)
            if u < 0.1
            else BinaryMass.from_support(rng.uniform(0, 0.5), 0.0)
            if u < 0.6
            else BinaryMass.from_support(0.0, rng.uniform(0, 0.5))
        )
    return prepare_scene(hyps, rels, SceneKnowledge(relation_priors=priors), config)


def _independent_best(p: SceneProblem) -> float:
    """Max of the scalar theory_mass over every consistent theory, enumerated with itertools."""
    best = 0.0
    n = p.n_hypotheses
    for k in range(1, n + 1):
        for combo in itertools.combinations(range(n), k):
            if any(p.clash[a, b] for a, b in itertools.combinations(combo, 2)):
                continue
            tm = theory_mass(p, combo)
            if not tm.impossible:
                best = max(best, tm.mass.h)
    return best


def test_brute_force_matches_independent_enumeration() -> None:
    rng = np.random.default_rng(7)
    for _ in range(4):
        p = _random_scene(rng, 8, 6, 6)
        assert search_brute_force(p).fitness == pytest.approx(_independent_best(p), abs=1e-12)


def test_vectorised_fitness_equals_the_scalar_stages() -> None:
    from mvrec.fusion.scene_theory import _Fitness  # the search's inner loop

    rng = np.random.default_rng(21)
    p = _random_scene(rng, 14, 10, 60)
    fit = _Fitness(p)
    rows = []
    for _ in range(200):  # random consistent theories
        sel = np.zeros(p.n_hypotheses, dtype=bool)
        for j in rng.permutation(p.n_hypotheses):
            if rng.random() < 0.6 and not np.any(p.clash[j] & sel):
                sel[j] = True
        rows.append(sel)
    h, n, impossible = fit(np.array(rows))
    for k, sel in enumerate(rows):
        ref = theory_mass(p, np.flatnonzero(sel))
        assert bool(impossible[k]) == ref.impossible
        assert (h[k], n[k]) == pytest.approx((ref.mass.h, ref.mass.not_h), abs=1e-12)
    assert impossible.any() and not impossible.all()


@pytest.mark.parametrize(
    ("scene_seed", "fitness"), [(s, "belief") for s in range(6)] + [(6, "margin"), (7, "margin")]
)
def test_ga_finds_the_brute_force_optimum(scene_seed: int, fitness: str) -> None:
    cfg = SceneTheoryConfig(fitness=fitness)  # type: ignore[arg-type]
    p = _random_scene(np.random.default_rng(100 + scene_seed), 12, 9, 10, cfg)
    optimum = search_brute_force(p)
    for seed in range(3):
        ga = search_ga(p, rng=seed)
        assert ga.fitness == pytest.approx(optimum.fitness, abs=1e-12)
        assert not ga.impossible


def test_ga_result_is_consistent_and_reproducible() -> None:
    p = _random_scene(np.random.default_rng(3), 20, 12, 15)
    a, b = search_ga(p, rng=5), search_ga(p, rng=5)
    assert a.chosen == b.chosen and a.mass.as_tuple() == b.mass.as_tuple()
    covered = [g for g, s in enumerate(p.segments) for j in a.chosen if s in p.hypotheses[j].segments]
    assert len(covered) == len(set(covered))  # no segment used twice
    for g, j in enumerate(a.assignment):
        if j >= 0:
            assert j in a.chosen and p.segments[g] in p.hypotheses[j].segments
        else:
            assert all(p.segments[g] not in p.hypotheses[c].segments for c in a.chosen)
    assert a.mass.as_tuple() == pytest.approx(theory_mass(p, a.chosen).mass.as_tuple())
    assert len(a.object_masses) == len(a.chosen)


def test_ga_is_fast_on_thirty_hypotheses_over_twenty_segments() -> None:
    p = _random_scene(np.random.default_rng(11), 30, 20, 40)
    t0 = time.perf_counter()
    r = search_ga(p, rng=0)
    elapsed = time.perf_counter() - t0
    assert elapsed < 1.0, f"GA took {elapsed:.2f} s"
    assert r.fitness > 0 and r.evaluations > 0


def test_empty_scene_and_nothing_worth_choosing() -> None:
    empty = search_ga(prepare_scene([]), rng=0)
    assert empty.chosen == () and empty.mass.is_vacuous
    weak = [_hyp("cup", (0,), (0.1, 0.6, True)), _hyp("table", (1,), (0.0, 0.9, False))]
    # the paper's fitness m(h): alone, even a mostly denied cup raises m(h) above the empty theory's 0
    r = search_ga(prepare_scene(weak), rng=0)
    assert r.chosen == (0,) and r.mass.h == pytest.approx(0.01) and r.accepted() == ()
    # maximising m(h) − m(h_n) leaves both unknown
    margin = search_ga(prepare_scene(weak, config=SceneTheoryConfig(fitness="margin")), rng=0)
    assert margin.chosen == () and margin.assignment == (-1, -1) and margin.fitness == 0.0
    with pytest.raises(InputError, match="too large"):
        search_brute_force(_random_scene(np.random.default_rng(0), 20, 10, 0), max_hypotheses=18)


def test_the_fitness_criterion_and_the_null_hypothesis_rival() -> None:
    # Module docstring: adding (c, d) to a theory (a, b) raises m(h) exactly when c (1 − b) > a d.
    base = [_hyp("table", (0,), (0.5, 0.0, True))]
    a = scene_mass([metric_mass(base[0])]).h
    for c, d in ((0.05, 0.9), (0.02, 0.5), (0.3, 0.1)):
        cup = _hyp("cup", (1,), (c, d, True))
        both = theory_mass(prepare_scene([*base, cup]), [0, 1]).mass.h
        assert (both > a) == (0.1 * c * (1 - 0) > a * 0.1 * d)
    # A null hypothesis (model "unknown") on the cup's segment: the stronger of the two wins it.
    for cup_h, chosen in ((0.2, (0, 2)), (0.6, (0, 1))):
        hyps = [*base, _hyp("cup", (1,), (cup_h, 0.05, True)), _hyp("unknown", (1,), (0.4, 0.3, True))]
        best = search_brute_force(prepare_scene(hyps))
        assert best.chosen == chosen
        assert search_ga(prepare_scene(hyps), rng=0).chosen == chosen


@settings(max_examples=40, deadline=None)
@given(
    st.floats(0.05, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.1, 3.0)
)
def test_absent_part_awareness_only_adds_evidence_against(q, frac, v1, v2, area) -> None:
    # §5: the system aware of occlusions has fewer false positives than the unaware one.  With
    # the unaware systems' missing parts vacuous, eq. 19 can only lower the object's belief.
    seat = PresentPart(
        part="seat", segment=1, q=q, s=q * frac, area_m2=area, model_area_m2=1.0, distance_m=1.5
    )
    absent = [AbsentPart(part="back", visibility=v1), AbsentPart(part="legs", visibility=v2)]
    for unaware, aware in (("none", "absent"), ("present", "full")):
        m = {
            v: metric_mass(
                ObjectHypothesis.from_evidence("chair", [seat], absent, config=PartMassConfig(variant=v))
            )
            for v in (unaware, aware)
        }
        assert m[aware].h <= m[unaware].h + 1e-12
        assert m[aware].not_h >= m[unaware].not_h - 1e-12


def test_across_views_an_occluded_part_changes_the_object_belief() -> None:
    seat = BinaryMass(0.5, 0.1, 0.4)
    view1 = accumulate_parts({}, {"seat": seat}, {"back": absent_part_mass(0.3)})  # back occluded
    present = accumulate_parts(view1, {"seat": seat, "back": BinaryMass(0.6, 0.1, 0.3)}, {})
    absent = accumulate_parts(view1, {"seat": seat}, {"back": absent_part_mass(1.0)})  # empty space
    m1, m_present, m_absent = (
        metric_mass(ObjectHypothesis.from_tracks("chair", t, segments=[0])) for t in (view1, present, absent)
    )
    assert m1.ignorance > m_present.ignorance and m_present.h > m1.h
    assert m_absent.not_h > m1.not_h and m_absent.h < m1.h
    assert m_absent.not_h > m_absent.h  # seen empty where the back should be: the chair is doubted


@pytest.mark.parametrize("segments", [[1.7], "12", [True], [None]])
def test_segment_ids_that_are_not_ints_raise_input_error_not_truncate(segments) -> None:
    # [1.7] became segment 1, "12" segments 1 and 2, [True] segment 1, all without a word.
    with pytest.raises(InputError, match=r"ObjectHypothesis\.segments must be int segment ids"):
        ObjectHypothesis(model="chair", segments=segments, parts=())


def test_integral_segment_ids_of_any_int_type_are_accepted() -> None:
    h = ObjectHypothesis(model="chair", segments=[np.int64(3), 4.0], parts=())
    assert h.segments == frozenset({3, 4})


@pytest.mark.parametrize("chosen", [[1.5], ["a"], [None]])
def test_theory_mass_of_non_integer_indices_raises_input_error(chosen) -> None:
    p = prepare_scene([_hyp("chair", (0,), (0.5, 0.1, True)), _hyp("table", (1,), (0.5, 0.1, True))])
    with pytest.raises(InputError, match="chosen hypothesis indices must be ints"):
        theory_mass(p, chosen)


def test_search_parameters_of_the_wrong_kind_raise_input_error() -> None:
    p = prepare_scene([_hyp("chair", (0,), (0.5, 0.1, True))])
    with pytest.raises(InputError, match="max_hypotheses must be an integer"):
        search_brute_force(p, max_hypotheses="a")
    with pytest.raises(InputError, match="hypotheses must be a sequence of ObjectHypothesis"):
        prepare_scene(5)


def test_config_counts_accept_numpy_integers() -> None:
    # A parameter sweep over np.arange gives np.int64; it was refused as "not an int".
    cfg = SceneTheoryConfig(population=np.int64(8), generations=np.int64(3))
    assert cfg.population == 8 and type(cfg.population) is int
    with pytest.raises(ConfigError, match="population must be an int ≥ 2; got 0"):
        SceneTheoryConfig(population=0)


def test_ga_with_a_seeded_generator_is_reproducible() -> None:
    p = _random_scene(np.random.default_rng(4), 14, 10, 12)
    a = search_ga(p, rng=np.random.default_rng(11))
    b = search_ga(p, rng=np.random.default_rng(11))
    assert a.chosen == b.chosen and a.fitness == b.fitness and a.evaluations == b.evaluations
