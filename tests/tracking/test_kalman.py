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


def test_covariances_must_be_positive_semi_definite():
    # A negative variance was kept as a state, and a negative Q or R turned a valid P into
    # one (P = −4 after predict with Q = −5), which the gating then divided by.
    with pytest.raises(InputError, match=r"P must be positive semi-definite; smallest eigenvalue -1"):
        KalmanState(x=[0.0], P=[[-1.0]])
    s = KalmanState(x=[0.0], P=[[1.0]])
    with pytest.raises(InputError, match=r"Q must be positive semi-definite; smallest eigenvalue -5"):
        kalman_predict(s, [[1.0]], [[-5.0]])
    with pytest.raises(InputError, match=r"R must be positive semi-definite; smallest eigenvalue -0\.5"):
        kalman_update(s, [1.0], [[1.0]], [[-0.5]])
    with pytest.raises(InputError, match="R must be symmetric"):
        mahalanobis_squared(
            KalmanState(x=[0.0, 0.0], P=np.eye(2)), [1.0, 1.0], np.eye(2), [[1.0, 0.5], [0.0, 1.0]]
        )
    # zero noise is legal (dt = 0, a perfect sensor)
    assert kalman_predict(s, [[1.0]], [[0.0]]).P[0, 0] == 1.0


def test_singular_innovation_covariance_is_an_input_error_not_linalgerror():
    # a known state (P = 0) measured by a perfect sensor (R = 0): S = H P Hᵀ + R = 0
    s = KalmanState(x=[0.0], P=[[0.0]])
    for f in (kalman_update, mahalanobis_squared):
        with pytest.raises(InputError, match=r"innovation covariance S = H P Hᵀ \+ R is singular"):
            f(s, [1.0], [[1.0]], [[0.0]])


def test_state_must_be_a_kalman_state():
    with pytest.raises(InputError, match="state must be a KalmanState; got NoneType"):
        kalman_predict(None, [[1.0]], [[1.0]])
    with pytest.raises(InputError, match="state must be a KalmanState; got dict"):
        kalman_update({"x": [0.0], "P": [[1.0]]}, [1.0], [[1.0]], [[1.0]])


def test_covariance_stays_symmetric_positive_definite_over_many_steps(rng):
    s = KalmanState(x=np.zeros(3), P=np.diag([0.01, 0.01, 0.09]))
    R = np.diag([0.15**2, 0.15**2, 0.3**2])
    for k in range(3000):
        s = kalman_predict(s, np.eye(3), np.eye(3) * 1e-4 * (k % 3) * 0.1)  # dt = 0 every third step
        s = kalman_update(s, rng.normal(scale=0.1, size=3), np.eye(3), R)
        assert np.array_equal(s.P, s.P.T)
    assert np.linalg.eigvalsh(s.P).min() > 0
