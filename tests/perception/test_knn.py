"""χ² kNN and the distance-to-probability normalisation of eq. 2."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.perception.knn import chi2_distances, emission_probabilities, knn_chi2


def test_chi2_matches_the_formula_and_sklearn_sign(rng):
    q = rng.uniform(0, 1, (3, 10))
    r = rng.uniform(0, 1, (4, 10))
    r[0, :3] = 0
    q[0, :3] = 0  # 0/0 bins are skipped
    d = chi2_distances(q, r)
    for i in range(3):
        for j in range(4):
            m = (q[i] + r[j]) > 0
            assert d[i, j] == pytest.approx(np.sum((q[i, m] - r[j, m]) ** 2 / (q[i, m] + r[j, m])))
    sk = pytest.importorskip("sklearn.metrics.pairwise")
    assert np.allclose(d, -sk.additive_chi2_kernel(q, r))


def test_eq2_on_a_hand_made_case():
    # k = 3 nearest have d = 1, 2, 3: S = 6, P = (6 − d)/(2·6) = 5/12, 4/12, 3/12.
    d = np.array([3.0, 50.0, 1.0, 2.0, 40.0])
    p = emission_probabilities(d, k=3, floor=0.0)
    assert p.tolist() == pytest.approx([3 / 12, 0.0, 5 / 12, 4 / 12, 0.0])
    # With a floor the two others get floor/(1 + 2·floor) and the k share the rest pro rata.
    f = 0.01
    p = emission_probabilities(d, k=3, floor=f)
    assert p.sum() == pytest.approx(1.0)
    assert p[1] == pytest.approx(f / (1 + 2 * f))
    assert p[2] / p[3] == pytest.approx(5 / 4)


def test_eq2_degenerate_cases_share_equally():
    assert emission_probabilities([0.0, 0.0, 5.0], k=2, floor=0.0).tolist() == [0.5, 0.5, 0.0]
    assert emission_probabilities([4.0, 1.0], k=1, floor=0.0).tolist() == [0.0, 1.0]


def test_knn_result(rng):
    refs = rng.uniform(0, 1, (20, 8))
    res = knn_chi2(refs[7] + 1e-3, refs, k=4)
    assert res.indices[0] == 7 and len(res.indices) == 4
    assert np.all(np.diff(res.distances) >= 0)
    assert res.probabilities.argmax() == 7


def test_bad_input():
    with pytest.raises(InputError, match="database has no views"):
        chi2_distances(np.ones(4), np.zeros((0, 4)))
    with pytest.raises(InputError, match="database has no views"):
        emission_probabilities([])
    with pytest.raises(InputError, match="share b bins"):
        chi2_distances(np.ones(4), np.ones((2, 5)))
    with pytest.raises(InputError, match="k must be an integer"):
        emission_probabilities([1.0, 2.0], k=0)
