import numpy as np
import pytest
from astropy.stats import kuiper_two

from mvrec.errors import InputError
from mvrec.perception.kuiper import (
    KuiperReferences,
    ecdf_grid,
    kuiper_probability,
    kuiper_statistic,
    kuiper_test,
)


def test_hand_computed_statistic():
    # T = {(0.2, 0.2)}, R = {(0.6, 0.6), (0.1, 0.9)}:
    # at z = (0.2, 0.2): F_T = 1, F_R = 0 -> max(F_T - F_R) = 1
    # at z = (0.1, 0.9): F_T = 0, F_R = 1/2 -> max(F_R - F_T) = 1/2; D = 1.5
    assert kuiper_statistic([[0.2, 0.2]], [[0.6, 0.6], [0.1, 0.9]]) == pytest.approx(1.5)
    assert kuiper_statistic([[0.3, 0.4]], [[0.3, 0.4]]) == 0.0


def test_grid_ecdf_known_values():
    F = ecdf_grid([[0.0, 0.0], [0.5, 1.0], [1.0, 0.25]], grid_size=4)
    # nodes at 0.25, 0.5, 0.75, 1.0 on each axis
    assert F[0, 0] == pytest.approx(1 / 3)  # only (0, 0)
    assert F[1, 3] == pytest.approx(2 / 3)  # (0, 0) and (0.5, 1)
    assert F[3, 0] == pytest.approx(2 / 3)  # (0, 0) and (1, 0.25)
    assert F[3, 3] == 1.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reduces_to_astropy_in_one_dimension(seed):
    rng = np.random.default_rng(seed)
    a = rng.beta(2, 5, size=150)
    b = rng.beta(2.5, 5, size=120)
    D_ref, p_ref = kuiper_two(a, b)
    # one-dimensional data: the y coordinate is constant, so F(z) is the 1-D ECDF of x
    D, p = kuiper_test(np.c_[a, np.zeros_like(a)], np.c_[b, np.zeros_like(b)])
    assert pytest.approx(D_ref, abs=1e-12) == D
    # astropy uses Stephens' asymptotic series, we use eq. 8's λ (Numerical Recipes): both
    # approximate the same tail; they agree to a few hundredths at these sample sizes.
    assert p == pytest.approx(p_ref, abs=0.03)


def test_probability_is_monotone_and_bounded():
    D = np.linspace(0, 2, 201)
    h = kuiper_probability(D, 100, 80)
    assert h[0] == 1.0 and h[-1] == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(h) <= 1e-12) and np.all((h >= 0) & (h <= 1))
    # more samples -> the same D is more significant (smaller p)
    assert kuiper_probability(0.3, 400, 400) < kuiper_probability(0.3, 40, 40)


def test_vectorised_references_match_pairwise_grid(rng):
    refs = [[rng.random((int(rng.integers(30, 80)), 2)) for _ in range(4)] for _ in range(3)]
    db = KuiperReferences.from_points(refs, grid_size=16)
    target = rng.random((50, 2))
    D = db.statistics(target)
    assert D.shape == (3, 4)
    for m in range(3):
        for a in range(4):
            assert D[m, a] == pytest.approx(kuiper_statistic(target, refs[m][a], method="grid", grid_size=16))
    h = db.hypotheses(target)
    assert np.allclose(h, kuiper_probability(D, 50, db.counts))


def test_similar_shapes_score_higher(rng):
    base = rng.normal([0.5, 0.5], [0.1, 0.2], size=(200, 2)).clip(0, 1)
    same = rng.normal([0.5, 0.5], [0.1, 0.2], size=(200, 2)).clip(0, 1)
    other = rng.normal([0.5, 0.5], [0.25, 0.05], size=(200, 2)).clip(0, 1)
    assert kuiper_test(base, same)[1] > 0.1 > kuiper_test(base, other)[1]


def test_bad_input():
    with pytest.raises(InputError, match=r"must lie in \[0, 1\]"):
        kuiper_statistic([[1.5, 0]], [[0, 0]])
    with pytest.raises(InputError, match="at least one point"):
        kuiper_statistic(np.zeros((0, 2)), [[0, 0]])
    with pytest.raises(InputError, match="same, non-zero number of aspects"):
        KuiperReferences.from_points([[np.zeros((3, 2))], [np.zeros((3, 2)), np.zeros((3, 2))]])
    with pytest.raises(InputError, match="method must be"):
        kuiper_statistic([[0, 0]], [[0, 0]], method="exact")
