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
        P = _check_covariance(self.P, "P", len(x))
        object.__setattr__(self, "x", readonly(x))
        object.__setattr__(self, "P", readonly(P))


def _check_covariance(value: ArrayLike, name: str, n: int) -> FloatArray:
    """A finite, symmetric, positive semi-definite (n, n) covariance.

    The eigenvalue test allows rounding: λ_min ≥ −1e-9 · max(1, |λ_max|, |λ_min|).
    """
    C = check_array(value, name, shape=(n, n), finite=True)
    asym = np.abs(C - C.T)
    if np.any(asym > 1e-9 + 1e-5 * np.abs(C.T)):  # np.allclose(C, Cᵀ, atol=1e-9), 10× cheaper
        raise InputError(f"{name} must be symmetric; max |{name} − {name}ᵀ| = {asym.max():.3g}")
    if n:
        low, high = _eigenvalue_range(C)
        if low < -1e-9 * max(1.0, abs(high), abs(low)):
            raise InputError(
                f"{name} must be positive semi-definite; smallest eigenvalue {low:.6g}. A covariance "
                "holds variances (standard deviations squared), which cannot be negative."
            )
    return C


def _eigenvalue_range(C: FloatArray) -> tuple[float, float]:
    """Smallest and largest eigenvalue of a symmetric matrix; read off the diagonal of a
    diagonal one (the tracker's Q, R and P are), which saves an ``eigvalsh`` per call."""
    d = np.diagonal(C)
    if not np.any(C - np.diag(d)):
        return float(d.min()), float(d.max())
    eig = np.linalg.eigvalsh(0.5 * (C + C.T))
    return float(eig[0]), float(eig[-1])


def _derived(x: FloatArray, P: FloatArray) -> KalmanState:
    """The state that predict / update computed from checked inputs.

    Symmetric by construction and PSD by the Joseph form, so only finiteness (overflow) is
    checked again; the full check added half again to the tracker's time per step (six
    tracks, 1.0 → 1.6 ms).
    """
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
        raise InputError(
            "the Kalman step overflowed (non-finite mean or covariance); check the units of F, Q, R"
        )
    out = object.__new__(KalmanState)
    object.__setattr__(out, "x", readonly(x))
    object.__setattr__(out, "P", readonly(P))
    return out


def _check_state(state: object) -> KalmanState:
    if not isinstance(state, KalmanState):
        raise InputError(f"state must be a KalmanState; got {type(state).__name__}")
    return state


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
        the tracker: ``process_noise² · dt``); symmetric positive semi-definite.
    """
    n = len(_check_state(state).x)
    F_ = check_array(F, "F", shape=(n, n), finite=True)
    Q_ = _check_covariance(Q, "Q", n)
    P = F_ @ state.P @ F_.T + Q_
    return _derived(F_ @ state.x, 0.5 * (P + P.T))


def _innovation(state: KalmanState, z: ArrayLike, H: ArrayLike, R: ArrayLike) -> tuple[FloatArray, ...]:
    n = len(_check_state(state).x)
    z_ = check_array(z, "z", shape=(None,), finite=True)
    m = len(z_)
    H_ = check_array(H, "H", shape=(m, n), finite=True)
    R_ = _check_covariance(R, "R", m)
    y = z_ - H_ @ state.x  # innovation
    S = H_ @ state.P @ H_.T + R_  # innovation covariance
    # S is PSD (P and R are); the gain and the gate also need it invertible, which a solve
    # reports only for exact zeros (a raw LinAlgError) and otherwise answers with noise.
    if m:
        low, high = _eigenvalue_range(S)
        if high <= 0 or low <= 1e-14 * high:
            raise InputError(
                f"innovation covariance S = H P Hᵀ + R is singular (eigenvalues {low:.3g} … "
                f"{high:.3g}): the state is certain along H and the measurement noise R is zero "
                "there. Give R a positive variance on every measured axis."
            )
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

    Raises
    ------
    InputError
        If a covariance is not symmetric positive semi-definite, or ``H P Hᵀ + R`` is singular.
    """
    y, S, H_, R_ = _innovation(state, z, H, R)
    K = np.linalg.solve(S.T, (state.P @ H_.T).T).T  # K = P Hᵀ S⁻¹
    I_KH = np.eye(len(state.x)) - K @ H_
    P = I_KH @ state.P @ I_KH.T + K @ R_ @ K.T  # Joseph form
    return _derived(state.x + K @ y, 0.5 * (P + P.T))


def mahalanobis_squared(state: KalmanState, z: ArrayLike, H: ArrayLike, R: ArrayLike) -> float:
    """``yᵀ S⁻¹ y`` of the innovation, for gating (χ² with m degrees of freedom)."""
    y, S, _, _ = _innovation(state, z, H, R)
    return float(y @ np.linalg.solve(S, y))
