"""HMM over (object, view): eq. 1 transitions, online Viterbi (eq. 3–4), brute force, hmmlearn."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.fusion.hmm import (
    hmm_extend,
    hmm_start,
    hmm_step,
    object_log_likelihoods,
    odometry_delta,
    state_posterior,
    transition_blocks,
    transition_matrix,
    viterbi,
    viterbi_current,
    viterbi_path,
)

N_OBJ, N_VIEW = 3, 8
OBJ = np.repeat(np.arange(N_OBJ), N_VIEW)
ANG = np.tile(np.arange(N_VIEW) * 2 * np.pi / N_VIEW, N_OBJ)


def test_eq1_delta():
    assert odometry_delta([1.0, 1.0], [2.0, 1.0], [1.0, 2.0]) == pytest.approx(math.pi / 2)
    # Wrapped to (−π, π]: from 170° to −170° is +20°.
    a, b = np.radians(170), np.radians(-170)
    assert odometry_delta([0, 0], [math.cos(a), math.sin(a)], [math.cos(b), math.sin(b)]) == pytest.approx(
        np.radians(20)
    )
    with pytest.raises(InputError, match="stands on the object"):
        odometry_delta([0, 0], [0, 0], [1, 0])


@pytest.mark.parametrize("delta", [0.0, 0.3, math.pi / 4, -2.0])
def test_transition_rows_sum_to_one_and_zero_across_objects(delta):
    A = transition_matrix(OBJ, ANG, delta)
    assert np.allclose(A.sum(axis=1), 1.0)
    assert np.all(A[OBJ[:, None] != OBJ[None, :]] == 0)
    # The most likely next view is the one δ further on.
    shift = round(delta / (2 * np.pi / N_VIEW))
    assert np.all(np.argmax(A[:N_VIEW, :N_VIEW], axis=1) == (np.arange(N_VIEW) + shift) % N_VIEW)
    B = transition_matrix(OBJ, ANG, delta, object_switch=0.01)
    assert np.allclose(B.sum(axis=1), 1.0)
    assert B[0, N_VIEW:].sum() == pytest.approx(0.01)


def _brute_force(log_pi, log_As, log_B):
    T, n = log_B.shape
    best, arg = -np.inf, None
    for path in itertools.product(range(n), repeat=T):
        s = log_pi[path[0]] + log_B[0, path[0]]
        for t in range(1, T):
            s += log_As[t - 1][path[t - 1], path[t]] + log_B[t, path[t]]
        if s > best:
            best, arg = s, path
    return np.array(arg), best


def test_online_viterbi_equals_brute_force_with_time_varying_transitions(rng):
    obj = np.array([0, 0, 0, 1, 1])
    ang = np.array([0.0, 2.1, 4.2, 0.0, 3.1])
    for _ in range(5):
        T = 5
        deltas = rng.uniform(-2, 2, T - 1)
        As = [transition_matrix(obj, ang, d, kappa=2.0) for d in deltas]
        B = rng.dirichlet(np.ones(5), size=T)
        log_B = np.log(B)
        log_pi = np.full(5, -np.log(5))
        with np.errstate(divide="ignore"):
            want, score = _brute_force(log_pi, [np.log(A) for A in As], log_B)
        st = hmm_start(obj, ang, log_B[0])
        for t in range(1, T):
            st = hmm_step(st, log_B[t], As[t - 1])
        assert np.array_equal(viterbi_path(st), want)
        assert viterbi_current(st) == want[-1]
        with np.errstate(divide="ignore"):
            path, s = viterbi(log_pi, np.log(np.stack(As)), log_B)
        assert np.array_equal(path, want) and s == pytest.approx(score)
        # The forward recursion's likelihood equals the sum over all paths.
        total = 0.0
        for p in itertools.product(range(5), repeat=T):
            pr = B[0, p[0]] / 5
            for t in range(1, T):
                pr *= As[t - 1][p[t - 1], p[t]] * B[t, p[t]]
            total += pr
        assert st.log_likelihood == pytest.approx(np.log(total))
        assert state_posterior(st).sum() == pytest.approx(1.0)


def test_against_hmmlearn_with_a_fixed_matrix(rng):
    hmm = pytest.importorskip("hmmlearn.hmm")
    n, m, T = 4, 6, 12
    A = rng.dirichlet(np.ones(n), size=n)
    B = rng.dirichlet(np.ones(m), size=n)
    pi = rng.dirichlet(np.ones(n))
    obs = rng.integers(0, m, T)
    model = hmm.CategoricalHMM(n_components=n, init_params="", params="")
    model.startprob_, model.transmat_, model.emissionprob_ = pi, A, B
    logprob, states = model.decode(obs.reshape(-1, 1), algorithm="viterbi")
    st = hmm_start(np.zeros(n), np.zeros(n), np.log(B[:, obs[0]]), log_prior=np.log(pi))
    for t in range(1, T):
        st = hmm_step(st, np.log(B[:, obs[t]]), A)
    assert np.array_equal(viterbi_path(st), states)
    _, score = viterbi(np.log(pi), np.log(A), np.log(B[:, obs].T))
    assert score == pytest.approx(logprob)
    assert st.log_likelihood == pytest.approx(model.score(obs.reshape(-1, 1)))


def test_odometry_resolves_a_symmetric_object():
    """Views 0 and 4 of object 0 look alike; the motion tells which one the robot started at."""
    n = N_OBJ * N_VIEW
    true_views = [0, 1, 2, 3]  # the robot turns 45° per step
    st = None
    for t, v in enumerate(true_views):
        e = np.full(n, 1e-3)
        e[v] = e[(v + 4) % N_VIEW] = 0.5  # ambiguous between v and v + 180°
        e[N_VIEW + v] = 0.45  # a look-alike object
        if t == 0:
            st = hmm_start(
                OBJ,
                ANG,
                np.log(e),
                log_prior=np.log(np.r_[np.full(N_VIEW, 2.0), np.ones(n - N_VIEW)] / (n + N_VIEW)),
            )
        else:
            st = hmm_step(st, np.log(e), transition_matrix(OBJ, ANG, np.pi / 4))
    assert st is not None
    assert viterbi_current(st) in (3, 7)  # still symmetric: both chains are consistent
    assert OBJ[viterbi_current(st, decode="per_object")] == 0
    ll = object_log_likelihoods(st)
    assert ll[0] > ll[1] > ll[2]


def test_extend_adds_states():
    st = hmm_start(OBJ, ANG, np.log(np.full(len(OBJ), 1 / len(OBJ))))
    st = hmm_step(st, np.zeros(len(OBJ)), transition_matrix(OBJ, ANG, 0.1))
    st2 = hmm_extend(st, [3], [0.0], log_floor=np.log(1e-3))
    assert st2.n_states == len(OBJ) + 1 and len(viterbi_path(st2)) == 2
    assert state_posterior(st2).sum() == pytest.approx(1.0)


def test_extend_keeps_log_likelihood_plus_log_forward_the_joint_probability(rng):
    # log_likelihood + log_forward[k] is log P(y_1..t, x_t = k).  hmm_extend renormalised
    # log_forward over the new states but left log_likelihood as it was, so every old state's
    # joint probability dropped by the new states' share (and log_likelihood was no longer
    # log P(y_1..t) of the extended chain).  Reference: a chain that had the new state from the
    # start, with prior × emission equal to the floor mass hmm_extend gives it.
    n = len(OBJ)
    log_e = [np.log(rng.uniform(0.05, 1.0, n + 1)) for _ in range(3)]
    fl = math.log(0.2)
    st = hmm_start(OBJ, ANG, log_e[0][:n])
    ext = hmm_extend(st, [3], [0.0], log_floor=fl)
    assert np.allclose((ext.log_likelihood + ext.log_forward)[:n], st.log_likelihood + st.log_forward)
    obj, ang = np.r_[OBJ, 3], np.r_[ANG, 0.0]
    first = np.r_[log_e[0][:n], np.max(log_e[0][:n]) + fl]  # the new state's floor mass
    ref = hmm_start(obj, ang, first, log_prior=np.full(n + 1, -math.log(n)))
    assert ext.log_likelihood == pytest.approx(ref.log_likelihood)
    for e in log_e[1:]:
        A = transition_matrix(obj, ang, 0.3)
        ext, ref = hmm_step(ext, e, A), hmm_step(ref, e, A)
        assert ext.log_likelihood == pytest.approx(ref.log_likelihood)
        assert np.allclose(ext.log_forward, ref.log_forward)
        assert np.allclose(ext.log_viterbi, ref.log_viterbi)


def test_bad_input():
    with pytest.raises(InputError, match="no states"):
        transition_matrix([], [], 0.0)
    st = hmm_start(OBJ, ANG, np.zeros(len(OBJ)))
    with pytest.raises(InputError, match="rows summing to 1"):
        hmm_step(st, np.zeros(len(OBJ)), np.ones((len(OBJ), len(OBJ))))
    with pytest.raises(InputError, match="fits no state"):
        hmm_step(st, np.full(len(OBJ), -np.inf), transition_matrix(OBJ, ANG, 0.0))
    with pytest.raises(InputError, match="decode must be"):
        viterbi_current(st, decode="best")


def test_block_transitions_equal_the_dense_matrix(rng):
    A = transition_matrix(OBJ, ANG, 0.4)
    B = transition_blocks(OBJ, ANG, 0.4)
    assert np.allclose(B.dense(), A)
    e = [np.log(rng.dirichlet(np.ones(len(OBJ)))) for _ in range(4)]
    s1 = s2 = hmm_start(OBJ, ANG, e[0])
    for t in range(1, 4):
        s1 = hmm_step(s1, e[t], A)
        s2 = hmm_step(s2, e[t], B)
    assert np.array_equal(viterbi_path(s1), viterbi_path(s2))
    assert np.allclose(s1.log_forward, s2.log_forward) and s1.log_likelihood == pytest.approx(
        s2.log_likelihood
    )


@pytest.mark.parametrize("kappa", [400.0, 2000.0, 1e5])
def test_transitions_stay_normalised_when_the_kernel_underflows(kappa):
    """A row whose every weight exp(κ(cos − 1)) underflows used to be 0/0 = NaN.

    A one-view object (open set) moved half a turn, or two views 180° apart moved a quarter
    turn: no state matches δ, every weight is below exp(−700), and the row must still be a
    distribution (the states that match δ best share it).
    """
    one = transition_blocks([0], [0.0], math.pi, kappa=kappa).blocks[0][1]
    assert one.tolist() == [[1.0]]
    two = transition_matrix([0, 0], [0.0, math.pi], math.pi / 2, kappa=kappa)
    assert np.allclose(two, 0.5)
    blocks = transition_blocks([0, 0], [0.0, math.pi], math.pi / 2, kappa=kappa)
    assert np.allclose(blocks.dense(), 0.5)
    # Far from δ only on some rows: each row still sums to 1 and peaks at the view δ on.
    A = transition_matrix(OBJ, ANG, np.pi / 4 + 0.2, kappa=kappa, object_switch=0.01)
    assert np.all(np.isfinite(A)) and np.allclose(A.sum(axis=1), 1.0)
    assert np.all(np.argmax(A[:N_VIEW, :N_VIEW], axis=1) == (np.arange(N_VIEW) + 1) % N_VIEW)
    st = hmm_start([0, 0], [0.0, math.pi], np.log([0.6, 0.4]))
    st = hmm_step(st, np.log([0.5, 0.5]), blocks)
    assert np.all(np.isfinite(st.log_viterbi)) and state_posterior(st).sum() == pytest.approx(1.0)


def test_block_transitions_must_partition_the_states_into_stochastic_blocks():
    """Blocks that miss a state used to leave np.empty garbage in that state's Viterbi score."""
    from mvrec.fusion.hmm import BlockTransitions

    half = np.full((2, 2), 0.5)
    with pytest.raises(
        InputError, match=r"blocks must cover every state 0\.\.3 once; states \[2, 3\] are in none"
    ):
        BlockTransitions(n_states=4, blocks=((np.array([0, 1]), half),))
    with pytest.raises(InputError, match=r"states \[1\] are in more than one"):
        BlockTransitions(n_states=3, blocks=((np.array([0, 1]), half), (np.array([1, 2]), half)))
    with pytest.raises(InputError, match=r"blocks\[0\] must be a \(2, 2\) matrix"):
        BlockTransitions(n_states=2, blocks=((np.array([0, 1]), np.ones((3, 3)) / 3),))
    with pytest.raises(InputError, match=r"blocks\[0\] must be non-negative with rows summing to 1"):
        BlockTransitions(n_states=2, blocks=((np.array([0, 1]), np.ones((2, 2))),))
    with pytest.raises(InputError, match=r"blocks\[0\] state indices must lie in 0\.\.1"):
        BlockTransitions(n_states=2, blocks=((np.array([0, 2]), half),))
    ok = BlockTransitions(n_states=4, blocks=((np.array([0, 1]), half), (np.array([2, 3]), half)))
    st = hmm_step(hmm_start([0, 0, 1, 1], [0, 1, 0, 1], np.log([0.25] * 4)), np.log([0.25] * 4), ok)
    assert np.allclose(st.log_viterbi, [0.0, 0.0, 0.0, 0.0])


def test_an_observation_no_reachable_state_explains_is_a_failure_not_nan():
    """Zero mass (DESIGN §6): the step used to return a state of NaN whose argmax was state 0."""
    from mvrec.errors import Failed

    obj, ang = [0, 0, 1, 1], [0.0, math.pi, 0.0, math.pi]
    with np.errstate(divide="ignore"):
        st = hmm_start(obj, ang, np.log([0.5, 0.5, 0.0, 0.0]))  # object 0 only
        # Object 1 only, and no transitions between objects: no path has any probability.
        out = hmm_step(st, np.log([0.0, 0.0, 0.5, 0.5]), transition_matrix(obj, ang, 0.0))
        blocks = hmm_step(st, np.log([0.0, 0.0, 0.5, 0.5]), transition_blocks(obj, ang, 0.0))
    for r in (out, blocks):
        assert isinstance(r, Failed) and not r
        assert "zero probability" in r.reason
    # With a leak between objects the same observation is explained (object 1 from object 0).
    with np.errstate(divide="ignore"):
        ok = hmm_step(st, np.log([0.0, 0.0, 0.5, 0.5]), transition_matrix(obj, ang, 0.0, object_switch=0.1))
    assert not isinstance(ok, Failed) and np.all(~np.isnan(ok.log_viterbi))
    assert viterbi_current(ok) in (2, 3) and state_posterior(ok)[2:].sum() == pytest.approx(1.0)


def test_start_refuses_a_prior_that_rules_out_the_first_observation():
    with pytest.raises(InputError, match="log_prior must not contain NaN or \\+inf"):
        hmm_start([0, 0], [0.0, 1.0], np.zeros(2), log_prior=[np.nan, 0.0])
    with pytest.raises(InputError, match="log_prior \\+ log_emission is −inf everywhere"):
        hmm_start([0, 0], [0.0, 1.0], [0.0, -np.inf], log_prior=[-np.inf, 0.0])


def test_refine_aspects_refuses_two_views_of_one_object_at_the_same_azimuth():
    """They used to make a whole extra turn of states: at 180° the emission of the 90° views."""
    from mvrec.fusion.hmm import refine_aspects

    with pytest.raises(InputError, match=r"angle_of: object 0 has views 1 and 2 at the same azimuth \(90°\)"):
        refine_aspects([0, 0, 0, 1], [0.0, math.pi / 2, math.pi / 2, 0.0], 4)
    with pytest.raises(InputError, match=r"views 0 and 1 at the same azimuth \(0°\)"):
        refine_aspects([0, 0], [0.0, 2 * math.pi], 2)  # the same direction
    # The paper's states (no subdivision) are the views themselves: duplicates are legal there.
    o, a, M = refine_aspects([0, 0, 0], [0.0, math.pi / 2, math.pi / 2], 1)
    assert o.tolist() == [0, 0, 0] and np.allclose(M, np.eye(3))
    # Distinct azimuths: every state lies between its two views, once round.
    o, a, M = refine_aspects([0, 0, 0], [0.0, math.pi / 2, math.pi], 2)
    assert np.degrees(a).round().tolist() == [0.0, 45.0, 90.0, 135.0, 180.0, -90.0]


@pytest.mark.parametrize(
    ("p_object", "p0", "p1", "bad"),
    [
        ([0.5], [1.0, 0.0], [0.0, 1.0], "p_object"),
        ([0, 0], [1.0], [0.0, 1.0], "p0"),
        ([0, 0], [1, 0], 3.0, "p1"),
    ],
)
def test_eq1_delta_refuses_positions_that_are_not_2d_or_3d(p_object, p0, p1, bad):
    # A 1-element position used to broadcast against the others (δ = π, exit 0).
    with pytest.raises(InputError, match=rf"{bad} must have shape \(2,\) or \(3,\)"):
        odometry_delta(p_object, p0, p1)


def test_eq1_delta_of_a_half_turn_is_plus_pi_as_documented():
    # (−π, π]: from 90° to −90° is −π by atan2 differences; math.remainder kept it at −π.
    assert odometry_delta([0, 0], [0, 1], [0, -1]) == pytest.approx(math.pi)
    assert odometry_delta([0, 0], [1, 0], [-1, 0]) == pytest.approx(math.pi)
