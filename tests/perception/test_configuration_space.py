import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mvrec.errors import InputError
from mvrec.perception.configuration_space import configuration_space, subsample_points


def test_hand_computed_rank_transform():
    # x: 0, 1, 2 -> beyond-counts 2, 1, 0 over n-1 = 2;  y: 0, 2, 1 -> 2, 0, 1
    b = configuration_space([[0, 0], [1, 2], [2, 1]])
    assert b.tolist() == [[1.0, 1.0], [0.5, 0.0], [0.0, 0.5]]


def test_epsilon_tolerance_and_ties():
    # with ε = 0.5, x = 0 and x = 0.4 do not count as "less than" each other
    b = configuration_space([[0, 0], [0.4, 0], [2, 0]], epsilon=(0.5, 0.0))
    assert b[:, 0].tolist() == [0.5, 0.5, 0.0]
    # ties never count (strict <), so equal coordinates give equal b
    assert configuration_space([[1, 1], [1, 1]]).tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_matches_the_definition_by_brute_force(rng):
    c = rng.integers(0, 20, size=(60, 2)).astype(float)
    eps = (1.5, 0.0)
    want = np.array(
        [[np.sum(c[i, a] < c[:, a] - eps[a]) / (len(c) - 1) for a in range(2)] for i in range(len(c))]
    )
    assert np.allclose(configuration_space(c, epsilon=eps), want)


@given(
    arrays(np.float64, (40, 2), elements=st.floats(-100, 100)),
    st.floats(0.1, 50),
    st.floats(-100, 100),
    st.floats(-100, 100),
)
@settings(max_examples=50, deadline=None)
def test_invariant_to_translation_and_scale(points, scale, dx, dy):
    b = configuration_space(points)
    moved = points * scale + np.array([dx, dy])
    # keep only examples where float rounding cannot reorder or merge coordinates
    for a in range(2):
        s = np.sort(points[:, a])
        gaps = np.diff(s)
        if np.any((gaps > 0) & (gaps < 1e-6 * (1 + np.abs(s[1:])))):
            return
    assert np.array_equal(configuration_space(moved), b)


def test_bad_input():
    with pytest.raises(InputError, match="at least 2 feature points"):
        configuration_space([[0, 0]])
    with pytest.raises(InputError, match="epsilon must be ≥ 0"):
        configuration_space([[0, 0], [1, 1]], epsilon=(-1, 0))
    with pytest.raises(InputError, match=r"points must have shape \(n, 2\)"):
        configuration_space(np.zeros((3, 3)))


def test_subsample(rng):
    p = rng.random((500, 2))
    s = subsample_points(p, 100, rng=1)
    assert s.shape == (100, 2) and len(np.unique(s, axis=0)) == 100
    assert np.array_equal(s, subsample_points(p, 100, rng=1))
    assert subsample_points(p[:50], 100).shape == (50, 2)
