"""A linear Kalman filter as pure functions over a frozen state (odometry HMM paper, §II-E).

The paper runs one Kalman filter per object on its position in the world frame.  This module is
the filter itself, written here (about 40 lines) rather than taken from filterpy: filterpy's
``KalmanFilter`` is a bag of mutable attributes, while mvrec threads state as frozen values
(STYLE §4); the equations are textbook.  The update uses the Joseph form
``P = (I − K H) P (I − K H)ᵀ + K R Kᵀ``, which keeps P symmetric positive semi-definite under
rounding.

References
----------
Odometry HMM paper §II-E; Bar-Shalom, Li, Kirubarajan, *Estimation with Applications to
Tracking and Navigation*, 2001, §5.2 (the filter) and eq. 5.2.3-18 (Joseph form).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, readonly
from mvrec._typing import FloatArray
from mvrec.errors import InputError

__all__ = ["KalmanState", "kalman_predict", "kalman_update", "mahalanobis_squared"]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class KalmanState:
    """Mean ``x`` (n,) and covariance ``P`` (n, n) of a Gaussian state estimate."""

    x: FloatArray
    P: FloatArray

    def __post_init__(self) -> None:
        x = check_array(self.x, "x", shape=(None,), finite=True)
        P = check_array(self.P, "P", shape=(len(x), len(x)), finite=True)
        if not np.allclose(P, P.T, atol=1e-9):
            raise InputError("P must be symmetric")
        object.__setattr__(self, "x", readonly(x))
        object.__setattr__(self, "P", readonly(P))


def kalman_predict(state: KalmanState, F: ArrayLike, Q: ArrayLike) -> KalmanState:
    """Prediction (Bar-Shalom et al. §5.2.3): ``x = F x``, ``P = F P Fᵀ + Q``.

    Parameters
    ----------
    state : KalmanState
        The estimate at the previous time.
    F : array-like, shape (n, n)
        State transition matrix (identity for the tracker's constant-position model).
    Q : array-like, shape (n, n)
        Process noise covariance over the time step, in the state's units squared (m² for
        the tracker: ``process_noise² · dt``).
    """
    n = len(state.x)
    F_ = check_array(F, "F", shape=(n, n), finite=True)
    Q_ = check_array(Q, "Q", shape=(n, n), finite=True)
    P = F_ @ state.P @ F_.T + Q_
    return KalmanState(x=F_ @ state.x, P=0.5 * (P + P.T))


def _innovation(state: KalmanState, z: ArrayLike, H: ArrayLike, R: ArrayLike) -> tuple[FloatArray, ...]:
    n = len(state.x)
    z_ = check_array(z, "z", shape=(None,), finite=True)
    m = len(z_)
    H_ = check_array(H, "H", shape=(m, n), finite=True)
    R_ = check_array(R, "R", shape=(m, m), finite=True)
    y = z_ - H_ @ state.x  # innovation
    S = H_ @ state.P @ H_.T + R_  # innovation covariance
    return y, S, H_, R_


def kalman_update(state: KalmanState, z: ArrayLike, H: ArrayLike, R: ArrayLike) -> KalmanState:
    """Measurement update with the Joseph-form covariance (Bar-Shalom et al. eq. 5.2.3-18).

    Parameters
    ----------
    state : KalmanState
        The predicted state.
    z : array-like, shape (m,)
        Measurement.
    H : array-like, shape (m, n)
        Measurement matrix.
    R : array-like, shape (m, m)
        Measurement noise covariance, in the measurement's units squared (m² for centroids).
    """
    y, S, H_, R_ = _innovation(state, z, H, R)
    K = np.linalg.solve(S.T, (state.P @ H_.T).T).T  # K = P Hᵀ S⁻¹
    I_KH = np.eye(len(state.x)) - K @ H_
    P = I_KH @ state.P @ I_KH.T + K @ R_ @ K.T  # Joseph form
    return KalmanState(x=state.x + K @ y, P=0.5 * (P + P.T))


def mahalanobis_squared(state: KalmanState, z: ArrayLike, H: ArrayLike, R: ArrayLike) -> float:
    """``yᵀ S⁻¹ y`` of the innovation, for gating (χ² with m degrees of freedom)."""
    y, S, _, _ = _innovation(state, z, H, R)
    return float(y @ np.linalg.solve(S, y))
