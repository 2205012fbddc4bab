"""Dempster–Shafer mass functions: hand-computed cases, invariants, oracles (pyds, evidencelib), errors."""

from __future__ import annotations

import math

import evidencelib
import numpy as np
import pyds
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mvrec.errors import Failed, InputError
from mvrec.fusion.dempster_shafer import (
    BinaryCombination,
    BinaryMass,
    Combination,
    MassFunction,
    combine,
    combine_binary,
    combine_binary_arrays,
    combine_binary_many,
    combine_weighted,
)

FRAME = ("a", "b", "c")


# ---------------------------------------------------------------- strategies


@st.composite
def binary_masses(draw: st.DrawFn) -> BinaryMass:
    w = [draw(st.floats(0.0, 1.0)) for _ in range(3)]
    if sum(w) == 0:
        w = [0.0, 0.0, 1.0]
    s = sum(w)
    return BinaryMass.from_support(w[0] / s, w[1] / s)


@st.composite
def frame_masses(draw: st.DrawFn) -> MassFunction:
    """A random mass function on FRAME with 1–4 focal sets, always some mass on Θ (no total conflict)."""
    k = draw(st.integers(0, 3))
    masks = draw(st.lists(st.integers(1, 6), min_size=k, max_size=k, unique=True))
    w = [draw(st.floats(0.01, 1.0)) for _ in range(k + 1)]
    s = sum(w)
    return MassFunction(FRAME, {**{m: v / s for m, v in zip(masks, w[:k], strict=True)}, 7: w[k] / s})


def _close(m1: MassFunction, m2: MassFunction, tol: float = 1e-9) -> bool:
    keys = set(m1.masses) | set(m2.masses)
    return all(abs(m1.masses.get(k, 0.0) - m2.masses.get(k, 0.0)) < tol for k in keys)


def _bclose(a: BinaryMass, b: BinaryMass, tol: float = 1e-9) -> bool:
    return all(abs(x - y) < tol for x, y in zip(a.as_tuple(), b.as_tuple(), strict=True))


def _ok(r: object) -> BinaryCombination | Combination:
    if not isinstance(r, BinaryCombination | Combination):
        pytest.fail(f"expected a combination, got {r!r}")
    return r


# ---------------------------------------------------------------- hand-computed


def test_binary_combination_by_hand() -> None:
    # K = 0.6·0 + 0.2·0.5 = 0.1; m(h) = (0.3 + 0.3 + 0.1)/0.9; m(h_n) = (0 + 0.1 + 0)/0.9
    r = _ok(combine_binary(BinaryMass(0.6, 0.2, 0.2), BinaryMass(0.5, 0.0, 0.5)))
    assert r.conflict == pytest.approx(0.1)
    assert r.mass.h == pytest.approx(7 / 9)
    assert r.mass.not_h == pytest.approx(1 / 9)
    assert r.mass.ignorance == pytest.approx(1 / 9)


def test_general_combination_by_hand() -> None:
    m1 = MassFunction.from_sets(FRAME, {"a": 0.5, ("a", "b"): 0.3, FRAME: 0.2})
    m2 = MassFunction.from_sets(FRAME, {"b": 0.4, ("b", "c"): 0.4, FRAME: 0.2})
    r = _ok(combine(m1, m2))
    # conflict: {a}∩{b} 0.2, {a}∩{b,c} 0.2 → K = 0.4
    assert r.conflict == pytest.approx(0.4)
    # {a}: 0.5·0.2; {b}: 0.3·0.4 + 0.3·0.4 + 0.2·0.4; {a,b}: 0.3·0.2; {b,c}: 0.2·0.4; Θ: 0.2·0.2
    expected = {"a": 0.10, "b": 0.32, ("a", "b"): 0.06, ("b", "c"): 0.08, FRAME: 0.04}
    for s, v in expected.items():
        assert r.mass.mass(s) == pytest.approx(v / 0.6)
    assert sum(r.mass.masses.values()) == pytest.approx(1.0)


def test_belief_plausibility_ignorance_by_hand() -> None:
    m = MassFunction.from_sets(FRAME, {"a": 0.5, ("a", "b"): 0.3, FRAME: 0.2})
    assert m.belief(("a", "b")) == pytest.approx(0.8)  # eq. 3
    assert m.plausibility("b") == pytest.approx(0.5)  # eq. 4
    assert m.plausibility("c") == pytest.approx(0.2)
    assert m.ignorance("a") == pytest.approx(0.5)
    b = BinaryMass(0.3, 0.5, 0.2)
    assert (b.belief, b.disbelief, b.plausibility, b.uncertainty) == pytest.approx((0.3, 0.5, 0.5, 0.2))


def test_vacuous_is_neutral() -> None:
    m = BinaryMass(0.3, 0.4, 0.3)
    r = _ok(combine_binary(m, BinaryMass.vacuous()))
    assert _bclose(r.mass, m) and r.conflict == 0.0
    g = MassFunction.from_sets(FRAME, {"a": 0.7, FRAME: 0.3})
    assert _close(_ok(combine(g, MassFunction.vacuous(FRAME))).mass, g)


# ---------------------------------------------------------------- invariants


@settings(max_examples=60, deadline=None)
@given(binary_masses(), binary_masses(), binary_masses())
def test_binary_rule_commutative_and_associative(m1: BinaryMass, m2: BinaryMass, m3: BinaryMass) -> None:
    r12, r21 = combine_binary(m1, m2), combine_binary(m2, m1)
    if not r12:
        assert not r21
        return
    assert _bclose(_ok(r12).mass, _ok(r21).mass)
    left = combine_binary(_ok(r12).mass, m3)
    r23 = combine_binary(m2, m3)
    right = combine_binary(m1, _ok(r23).mass) if r23 else r23
    if left and right:
        assert _bclose(_ok(left).mass, _ok(right).mass, 1e-8)


@settings(max_examples=60, deadline=None)
@given(frame_masses(), frame_masses(), frame_masses())
def test_general_rule_commutative_and_associative(
    m1: MassFunction, m2: MassFunction, m3: MassFunction
) -> None:
    a = _ok(combine(m1, m2))
    b = _ok(combine(m2, m1))
    assert _close(a.mass, b.mass) and a.conflict == pytest.approx(b.conflict)
    left = _ok(combine(a.mass, m3)).mass
    right = _ok(combine(m1, _ok(combine(m2, m3)).mass)).mass
    assert _close(left, right, 1e-8)


@settings(max_examples=80, deadline=None)
@given(binary_masses(), binary_masses())
def test_eq6_equals_eq5_on_the_binary_frame(m1: BinaryMass, m2: BinaryMass) -> None:
    r6 = combine_binary(m1, m2)
    r5 = combine(m1.to_mass_function(), m2.to_mass_function())
    assert bool(r6) == bool(r5)
    if r6:
        g = _ok(r5)
        assert _ok(r6).conflict == pytest.approx(g.conflict, abs=1e-12)
        got = _ok(r6).mass
        assert got.h == pytest.approx(g.mass.mass("h"), abs=1e-12)
        assert got.not_h == pytest.approx(g.mass.mass("not_h"), abs=1e-12)
        assert got.ignorance == pytest.approx(g.mass.mass(("h", "not_h")), abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(binary_masses(), min_size=1, max_size=6))
def test_closed_form_many_equals_folding_eq6(ms: list[BinaryMass]) -> None:
    folded: BinaryCombination | Failed = BinaryCombination(BinaryMass.vacuous(), 0.0)
    keep = 1.0
    for m in ms:
        if not folded:
            break
        folded = combine_binary(_ok(folded).mass, m)
        if folded:
            keep *= 1.0 - _ok(folded).conflict
    many = combine_binary_many(ms)
    if not folded:
        assert not many
    elif not many:  # each step renormalised, but the n-fold conflict leaves nothing
        assert keep <= 1e-12
    else:
        assert _bclose(_ok(many).mass, _ok(folded).mass, 1e-8)
        assert _ok(many).conflict == pytest.approx(1.0 - keep, abs=1e-9)


def test_vectorised_rule_with_where() -> None:
    h = np.array([[0.6, 0.5, 0.9], [0.2, 0.1, 0.0]])
    n = np.array([[0.2, 0.0, 0.1], [0.7, 0.0, 1.0]])
    where = np.array([[True, True, False], [True, True, True]])
    ch, cn, cu, k = combine_binary_arrays(h, n, where=where)
    ref = _ok(combine_binary(BinaryMass.from_support(0.6, 0.2), BinaryMass.from_support(0.5, 0.0)))
    assert (ch[0], cn[0], cu[0], k[0]) == pytest.approx((*ref.mass.as_tuple(), ref.conflict))
    ref2 = _ok(combine_binary_many([BinaryMass.from_support(a, b) for a, b in zip(h[1], n[1], strict=True)]))
    assert (ch[1], cn[1], cu[1]) == pytest.approx(ref2.mass.as_tuple())
    assert not np.any(np.isnan(np.concatenate([ch, cn, cu, k])))


# ---------------------------------------------------------------- eq. 20


@settings(max_examples=60, deadline=None)
@given(binary_masses())
def test_eq20_weight_one_leaves_masses_unchanged(m: BinaryMass) -> None:
    assert _bclose(m.weighted(1.0), m, 1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(binary_masses(), min_size=1, max_size=5))
def test_weighted_rule_with_unit_weights_is_dempsters_rule(ms: list[BinaryMass]) -> None:
    a, b = combine_weighted(ms, [1.0] * len(ms)), combine_binary_many(ms)
    assert bool(a) == bool(b)
    if a:
        assert _bclose(_ok(a).mass, _ok(b).mass, 1e-12)


def test_weighted_rule_by_hand() -> None:
    # m1 weighted by 2: (0.8/1.4, 0, 0.6/1.4); K = (4/7)·0.5; m(h) = (4/7)(0.5)/(1 − K) = 0.4
    r = _ok(combine_weighted([BinaryMass(0.4, 0.0, 0.6), BinaryMass(0.0, 0.5, 0.5)], [2.0, 1.0]))
    assert (r.mass.h, r.mass.not_h, r.conflict) == pytest.approx((0.4, 0.3, 2 / 7))
    with pytest.raises(InputError, match="one entry per mass"):
        combine_weighted([BinaryMass.vacuous()], [1.0, 2.0])


def test_eq20_by_hand_and_limits() -> None:
    m = BinaryMass(0.2, 0.3, 0.5)
    w = m.weighted(2.0)  # 0.4 / (0.4 + 0.6 + 0.5), 0.6 / 1.5
    assert (w.h, w.not_h) == pytest.approx((0.4 / 1.5, 0.6 / 1.5))
    assert w.ignorance < m.ignorance
    assert m.weighted(0.5).ignorance > m.ignorance
    assert m.weighted(0.0).is_vacuous
    no_ignorance = BinaryMass(0.7, 0.3, 0.0)
    assert _bclose(no_ignorance.weighted(5.0), no_ignorance)
    with pytest.raises(InputError, match=r"weight w of eq\. 20 must be ≥ 0"):
        m.weighted(-1.0)


# ---------------------------------------------------------------- total conflict


def test_total_conflict_is_a_flagged_failure_not_nan() -> None:
    r = combine_binary(BinaryMass(1.0, 0.0, 0.0), BinaryMass(0.0, 1.0, 0.0))
    assert isinstance(r, Failed) and not r and "total conflict" in r.reason
    g = combine(MassFunction.from_sets(FRAME, {"a": 1.0}), MassFunction.from_sets(FRAME, {("b", "c"): 1.0}))
    assert isinstance(g, Failed) and "total conflict" in g.reason
    many = combine_binary_many(
        [BinaryMass(0.5, 0.0, 0.5), BinaryMass(1.0, 0.0, 0.0), BinaryMass(0.0, 1.0, 0.0)]
    )
    assert isinstance(many, Failed)
    _, _, _, k = combine_binary_arrays([1.0, 0.0], [0.0, 1.0])
    assert float(k) == 1.0


def test_near_total_conflict_is_finite() -> None:
    r = _ok(combine_binary(BinaryMass(0.999, 0.0, 0.001), BinaryMass(0.0, 0.999, 0.001)))
    assert r.conflict == pytest.approx(0.999 * 0.999)
    assert all(math.isfinite(x) for x in r.mass.as_tuple())
    assert sum(r.mass.as_tuple()) == pytest.approx(1.0)


# ---------------------------------------------------------------- oracles


def _to_pyds(m: MassFunction) -> pyds.MassFunction:
    return pyds.MassFunction(
        {frozenset(s): v for s, v in zip(m.focal_sets(), m.masses.values(), strict=True)}
    )


def _to_evidencelib(m: MassFunction, frame: evidencelib.Frame) -> evidencelib.MassFunction:
    return evidencelib.MassFunction(
        frame, {"|".join(s): v for s, v in zip(m.focal_sets(), m.masses.values(), strict=True)}
    )


@settings(max_examples=40, deadline=None)
@given(frame_masses(), frame_masses())
def test_against_pyds(m1: MassFunction, m2: MassFunction) -> None:
    ours = _ok(combine(m1, m2))
    p1, p2 = _to_pyds(m1), _to_pyds(m2)
    theirs = p1.combine_conjunctive(p2)
    unnormalised = p1.combine_conjunctive(p2, normalization=False)
    assert ours.conflict == pytest.approx(unnormalised[frozenset()], abs=1e-12)
    for s in ours.mass.focal_sets():
        assert ours.mass.mass(s) == pytest.approx(theirs[frozenset(s)], abs=1e-9)
    for subset in [("a",), ("b", "c"), ("a", "c")]:
        assert m1.belief(subset) == pytest.approx(p1.bel(frozenset(subset)), abs=1e-12)
        assert m1.plausibility(subset) == pytest.approx(p1.pl(frozenset(subset)), abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(frame_masses(), frame_masses())
def test_against_evidencelib_exclusive_frame(m1: MassFunction, m2: MassFunction) -> None:
    frame = evidencelib.Frame(list(FRAME), exclusive=True)
    e1, e2 = _to_evidencelib(m1, frame), _to_evidencelib(m2, frame)
    ours = _ok(combine(m1, m2))
    theirs = e1.dempster(e2)
    assert ours.conflict == pytest.approx(e1.conjunctive(e2).conflict, abs=1e-12)
    for s in ours.mass.focal_sets():
        assert ours.mass.mass(s) == pytest.approx(theirs.mass("|".join(s)), abs=1e-9)
    assert m1.belief(("a", "b")) == pytest.approx(e1.belief("a|b"), abs=1e-12)
    assert m1.plausibility("c") == pytest.approx(e1.plausibility("c"), abs=1e-12)


def test_evidencelib_agrees_on_total_conflict() -> None:
    frame = evidencelib.Frame(list(FRAME), exclusive=True)
    with pytest.raises(evidencelib.exceptions.TotalConflictError):
        evidencelib.MassFunction(frame, {"a": 1.0}).dempster(evidencelib.MassFunction(frame, {"b": 1.0}))
    assert not combine(MassFunction.from_sets(FRAME, {"a": 1.0}), MassFunction.from_sets(FRAME, {"b": 1.0}))


# ---------------------------------------------------------------- bad input


def test_bad_binary_masses() -> None:
    with pytest.raises(InputError, match="must sum to 1"):
        BinaryMass(0.5, 0.4, 0.3)
    with pytest.raises(InputError, match=r"m\(h_n\) must be a mass in \[0, 1\]"):
        BinaryMass(0.6, -0.1, 0.5)
    with pytest.raises(InputError, match="must be finite"):
        BinaryMass(float("nan"), 0.0, 1.0)
    with pytest.raises(InputError, match="at most 1"):
        BinaryMass.from_support(0.7, 0.6)


def test_bad_general_masses() -> None:
    with pytest.raises(InputError, match="must sum to 1"):
        MassFunction(FRAME, {1: 0.5, 7: 0.3})
    with pytest.raises(InputError, match="must be non-negative"):
        MassFunction(FRAME, {1: -0.2, 7: 1.2})
    with pytest.raises(InputError, match="unknown focal set"):
        MassFunction(FRAME, {8: 0.5, 7: 0.5})
    with pytest.raises(InputError, match="unknown focal set"):
        MassFunction(FRAME, {0: 0.5, 7: 0.5})
    with pytest.raises(InputError, match="unknown singleton 'd'"):
        MassFunction.from_sets(FRAME, {"d": 1.0})
    with pytest.raises(InputError, match="unique"):
        MassFunction(("a", "a"), {1: 1.0})
    with pytest.raises(InputError, match=r"1\.\.16 singleton"):
        MassFunction(tuple(f"s{i}" for i in range(17)), {1: 1.0})
    m = MassFunction.vacuous(FRAME)
    with pytest.raises(InputError, match="same frame"):
        combine(m, MassFunction.vacuous(("a", "b")))
    with pytest.raises(InputError, match="unknown set"):
        m.belief(16)


def test_mass_function_masses_as_a_list_raise_input_error_with_the_mapping_form():
    # A vector over all 2**n subsets (the evidencelib layout) raised a raw TypeError from dict().
    with pytest.raises(InputError, match=r"masses must be a mapping.*dict\(enumerate"):
        MassFunction(("a", "b"), [0.0, 0.5, 0.2, 0.3])


def test_mass_function_frame_given_as_one_string_is_refused_not_split_into_letters():
    with pytest.raises(InputError, match="frame must be a sequence of singleton names"):
        MassFunction("abc", {7: 1.0})
    with pytest.raises(InputError, match="frame must be a sequence of singleton names"):
        MassFunction.vacuous("ab")


@pytest.mark.parametrize(
    ("masses", "match"),
    [
        ([("a", 1.0)], "masses must be a mapping"),
        ({"a": "x"}, r"m\(\{a\}\) must be a number"),
        ({3: 1.0}, "focal sets of from_sets are names"),
    ],
)
def test_from_sets_bad_masses_raise_input_error(masses, match):
    with pytest.raises(InputError, match=match):
        MassFunction.from_sets(("a", "b"), masses)


def test_combine_weighted_with_a_scalar_weight_raises_input_error():
    with pytest.raises(InputError, match="weights must be a sequence"):
        combine_weighted([BinaryMass(0.5, 0.0, 0.5)], 0.5)
    with pytest.raises(InputError, match=r"weights\[0\] must be finite"):
        combine_weighted([BinaryMass(0.5, 0.0, 0.5)], [float("nan")])


def test_masses_summing_to_one_minus_rounding_are_accepted():
    m = MassFunction(("a", "b"), {1: 0.5, 3: 0.5 - 1e-12})
    assert m.belief("a") == 0.5
    assert BinaryMass(0.5, 0.2, 0.3 - 1e-12).ignorance == pytest.approx(0.3)
