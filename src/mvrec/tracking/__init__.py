"""Tracking: one Kalman filter per object position in the world frame (DESIGN §2, §4.3)."""

from mvrec.tracking.kalman import KalmanState, kalman_predict, kalman_update, mahalanobis_squared
from mvrec.tracking.tracker import (
    Track,
    TrackerConfig,
    TrackerState,
    tracker_start,
    tracker_step,
    with_payload,
)

__all__ = [
    "KalmanState",
    "Track",
    "TrackerConfig",
    "TrackerState",
    "kalman_predict",
    "kalman_update",
    "mahalanobis_squared",
    "tracker_start",
    "tracker_step",
    "with_payload",
]
