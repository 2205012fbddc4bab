"""Kalman filter: a hand-computed step, Joseph form, gating distance."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.tracking import KalmanState, kalman_predict, kalman_update, mahalanobis_squared


def test_hand_computed_step():
    # x = 0, P = 1; predict with Q = 0.5 → P = 1.5; z = 2, R = 1 → K = 0.6, x = 1.2,
    # P = (1 − 0.6)² · 1.5 + 0.6² · 1 = 0.6.
    s = kalman_predict(KalmanState(x=[0.0], P=[[1.0]]), [[1.0]], [[0.5]])
    assert s.P[0, 0] == pytest.approx(1.5)
    assert mahalanobis_squared(s, [2.0], [[1.0]], [[1.0]]) == pytest.approx(4 / 2.5)
    u = kalman_update(s, [2.0], [[1.0]], [[1.0]])
    assert u.x[0] == pytest.approx(1.2)
    assert u.P[0, 0] == pytest.approx(0.6)


def test_joseph_form_equals_the_simple_form_with_the_optimal_gain(rng):
    A = rng.normal(size=(3, 3))
    P = A @ A.T + np.eye(3)
    H = rng.normal(size=(2, 3))
    R = np.diag([0.2, 0.3])
    s = KalmanState(x=np.zeros(3), P=P)
    u = kalman_update(s, [1.0, -1.0], H, R)
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    assert np.allclose(u.P, (np.eye(3) - K @ H) @ P)
    assert np.allclose(u.x, K @ [1.0, -1.0])


def test_bad_input():
    with pytest.raises(InputError, match="P must have shape"):
        KalmanState(x=[0.0, 0.0], P=[[1.0]])
    with pytest.raises(InputError, match="symmetric"):
        KalmanState(x=[0.0, 0.0], P=[[1.0, 0.5], [0.0, 1.0]])
