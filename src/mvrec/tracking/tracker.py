"""Multi-object tracking of object positions in the world frame (odometry HMM paper, §II-E).

"The proposed multi-tracker runs a Kalman filter for each object where each new observation
either updates the nearest existing filter or creates a new one if the closest distance to all
the filters' states is bigger than a threshold."  mvrec adds what a user expects of such a
tracker:

* a constant-position model (objects stand still; ``process_noise`` lets a track follow one that
  is moved slowly) on the 3-D centroid in the world (odometry) frame;
* gating: a measurement may update a track only if it is within ``gate_distance`` of the
  prediction in the horizontal plane *and* its squared Mahalanobis distance is below
  ``gate_chi2`` (χ², 3 d.o.f.); the vertical coordinate has its own, larger noise;
* one-to-one assignment of the gated pairs with ``scipy.optimize.linear_sum_assignment`` on the
  Euclidean distances (the paper's "nearest filter", without two clusters updating one filter);
* a new track for a measurement farther than ``new_track_distance`` from every track; a
  measurement inside that distance that lost the assignment is dropped (a split segment);
* deletion of a track missed ``max_misses`` times in a row *while it was in view* (the caller
  says which tracks it expected to see, so objects behind the robot are kept).

Each :class:`Track` carries an opaque ``payload`` — the pipeline keeps the track's HMM state
there, so each track owns its HMM.

References
----------
Odometry HMM paper §II-E and Fig. 6; DESIGN §4.3.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linear_sum_assignment

from mvrec._checks import check_array, check_count, check_finite, check_positive
from mvrec._typing import FloatArray, IntArray
from mvrec.errors import ConfigError, InputError
from mvrec.tracking.kalman import KalmanState, kalman_predict, kalman_update, mahalanobis_squared

__all__ = ["Track", "TrackerConfig", "TrackerState", "tracker_start", "tracker_step", "with_payload"]

_H = np.eye(3)


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackerConfig:
    """Parameters of the multi-object tracker.

    Attributes
    ----------
    measurement_sigma : float, default 0.15
        Horizontal standard deviation of a cluster centroid (metres): the centroid of a
        partial view moves with the viewpoint by a fraction of the object's size (up to
        ~0.3 m for a 0.8 m chair).  With ``gate_chi2`` it makes a Mahalanobis gate about as
        wide as ``gate_distance``; a tighter one starves a track whose centroid jumps.
    vertical_sigma : float, default 0.3
        Vertical standard deviation of a centroid (metres, world z): a tall object cut by the
        image's top edge changes its centroid's height a lot as the robot moves.
    process_noise : float, default 0.01
        Random-walk standard deviation of the position per √second (m/√s).
    initial_sigma : float, default 0.1
        Standard deviation of a new track's position (metres).
    gate_distance : float, default 0.6
        Largest horizontal distance between a prediction and a measurement that may update it
        (metres).  The centroid of a partial view of a 0.8 m robot or chair moves by up to
        ~0.3 m as the robot circles it; measured on floor_multi (3 seeds, 320 × 240):
        identity switches 11.7 / 6 / 3 per run for 0.4 / 0.5 / 0.6 m.
    gate_chi2 : float, default 16.27
        Largest squared Mahalanobis distance (χ² 3 d.o.f., 99.9 %).
    new_track_distance : float, default 0.6
        A measurement farther than this (horizontally) from every track starts a new one
        (metres; §II-E).  Two objects whose centres are closer than this share one track, as
        the paper's person and fan (Fig. 7).
    max_misses : int, default 10
        A track not seen this many consecutive times while in view is deleted; high enough to
        keep an object hidden behind another for a few frames.
    """

    measurement_sigma: float = 0.15
    vertical_sigma: float = 0.3
    process_noise: float = 0.01
    initial_sigma: float = 0.1
    gate_distance: float = 0.6
    gate_chi2: float = 16.27
    new_track_distance: float = 0.6
    max_misses: int = 10

    def __post_init__(self) -> None:
        try:
            for name in (
                "measurement_sigma",
                "vertical_sigma",
                "initial_sigma",
                "gate_distance",
                "gate_chi2",
                "new_track_distance",
            ):
                object.__setattr__(self, name, check_positive(getattr(self, name), name))
            object.__setattr__(
                self, "process_noise", check_positive(self.process_noise, "process_noise", strict=False)
            )
            object.__setattr__(self, "max_misses", check_count(self.max_misses, "max_misses", minimum=1))
        except InputError as exc:
            raise ConfigError(f"TrackerConfig.{exc}") from None


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Track:
    """One tracked object.

    Attributes
    ----------
    track_id : int
    kalman : KalmanState
        Position (x, y, z) in the world frame and its covariance.
    hits : int
        Measurements integrated.
    misses : int
        Consecutive in-view steps without a measurement.
    last_t : float
        Time of the last update (s).
    payload : Any
        What the pipeline attaches (its HMM state).
    """

    track_id: int
    kalman: KalmanState
    hits: int = 1
    misses: int = 0
    last_t: float = 0.0
    payload: Any = None

    @property
    def position(self) -> FloatArray:
        return self.kalman.x


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TrackerState:
    """All tracks at time ``t`` and the next free id."""

    tracks: tuple[Track, ...] = ()
    next_id: int = 1
    t: float | None = None
    deleted: tuple[int, ...] = field(default=())


def tracker_start() -> TrackerState:
    """An empty tracker."""
    return TrackerState()


def tracker_step(
    state: TrackerState,
    measurements: ArrayLike,
    t: float,
    *,
    config: TrackerConfig | None = None,
    in_view: ArrayLike | None = None,
) -> tuple[TrackerState, IntArray]:
    """Predict every track to ``t``, assign the measurements, update, create and delete tracks.

    Parameters
    ----------
    state : TrackerState
    measurements : array-like, shape (m, 3)
        Cluster centroids in the world (odometry) frame (metres).
    t : float
        Time of the measurements (s), not before the previous step.
    config : TrackerConfig, optional
    in_view : array-like of bool, shape (len(state.tracks),), optional
        Which existing tracks the sensor could see now; only those count a miss.  Default all.

    Returns
    -------
    state : TrackerState
        ``deleted`` lists the ids removed at this step.
    track_of_measurement : ndarray, shape (m,), int64
        Track id each measurement went to (new or existing), −1 if it was dropped.
    """
    cfg = TrackerConfig() if config is None else config
    if not isinstance(cfg, TrackerConfig):
        raise ConfigError(f"config must be a TrackerConfig; got {type(cfg).__name__}")
    if not isinstance(state, TrackerState):
        raise InputError(f"state must be a TrackerState; got {type(state).__name__}")
    z = check_array(measurements, "measurements", finite=True)
    if z.shape == (0,):  # [] : no measurements this frame
        z = z.reshape(0, 3)
    if z.ndim != 2 or z.shape[1] != 3:
        raise InputError(f"measurements must have shape (m, 3); got {z.shape}")
    tt = check_finite(t, "t")
    dt = 0.0 if state.t is None else tt - state.t
    if dt < 0:
        raise InputError(f"t must not go backwards: {tt} < previous {state.t}")
    n = len(state.tracks)
    view = np.ones(n, dtype=bool) if in_view is None else _flags(in_view, n)
    R = np.diag([cfg.measurement_sigma**2, cfg.measurement_sigma**2, cfg.vertical_sigma**2])
    Q = np.eye(3) * cfg.process_noise**2 * dt
    predicted = [replace(tr, kalman=kalman_predict(tr.kalman, np.eye(3), Q)) for tr in state.tracks]
    pos = np.array([tr.kalman.x for tr in predicted]).reshape(n, 3)
    # Distances in the horizontal plane (world x, y): what the paper's map (Fig. 6) shows.
    dist = np.linalg.norm(z[:, None, :2] - pos[None, :, :2], axis=2) if n else np.zeros((len(z), 0))
    assigned = np.full(len(z), -1, dtype=np.int64)
    if n and len(z):
        ok = dist <= cfg.gate_distance
        for i, j in zip(*np.nonzero(ok), strict=True):
            ok[i, j] = mahalanobis_squared(predicted[j].kalman, z[i], _H, R) <= cfg.gate_chi2
        big = 1e6
        rows, cols = linear_sum_assignment(np.where(ok, dist, big))
        for i, j in zip(rows, cols, strict=True):
            if ok[i, j]:
                assigned[i] = j
    new_tracks: list[Track] = []
    updated = set(int(j) for j in assigned if j >= 0)
    deleted: list[int] = []
    for j, tr in enumerate(predicted):
        if j in updated:
            i = int(np.flatnonzero(assigned == j)[0])
            new_tracks.append(
                replace(
                    tr, kalman=kalman_update(tr.kalman, z[i], _H, R), hits=tr.hits + 1, misses=0, last_t=tt
                )
            )
        else:
            misses = tr.misses + (1 if view[j] else 0)
            if misses >= cfg.max_misses:
                deleted.append(tr.track_id)  # dropped from the kept tracks below
            new_tracks.append(replace(tr, misses=misses))
    track_of = np.full(len(z), -1, dtype=np.int64)
    for i, j in enumerate(assigned):
        if j >= 0:
            track_of[i] = predicted[j].track_id
    next_id = state.next_id
    born: list[Track] = []
    for i in np.flatnonzero(assigned < 0):
        near = np.concatenate([dist[i], [np.linalg.norm(z[i, :2] - b.kalman.x[:2]) for b in born]])
        if near.size and float(near.min()) <= cfg.new_track_distance:
            # Close to a track: one that took another measurement (a split segment), or one whose
            # gate this measurement failed (a jumpy centroid); either way no second track there,
            # and a track that keeps failing its gate dies after max_misses and is born anew.
            continue
        born.append(
            Track(
                track_id=next_id,
                kalman=KalmanState(x=z[i], P=np.diag([cfg.initial_sigma**2] * 2 + [cfg.vertical_sigma**2])),
                last_t=tt,
            )
        )
        track_of[i] = next_id
        next_id += 1
    kept = tuple(tr for tr in new_tracks if tr.track_id not in deleted) + tuple(born)
    return TrackerState(tracks=kept, next_id=next_id, t=tt, deleted=tuple(deleted)), track_of


def _flags(in_view: ArrayLike, n: int) -> np.ndarray:
    """``in_view`` as n booleans: True/False or 0/1 only (0.5 or a distance is a caller's mistake)."""
    raw = np.asarray(in_view)
    if raw.shape != (n,):
        raise InputError(f"in_view must have shape ({n},), one flag per track; got {raw.shape}")
    if raw.dtype != bool and not (raw.size == 0 or np.isin(raw, (0, 1)).all()):
        raise InputError(
            f"in_view must be one True/False per track (or 0/1); got values {np.unique(raw)[:5].tolist()}"
        )
    return raw.astype(bool)


def with_payload(state: TrackerState, track_id: int, payload: Any) -> TrackerState:
    """A copy of ``state`` where track ``track_id`` carries ``payload``."""
    tracks = tuple(replace(tr, payload=payload) if tr.track_id == track_id else tr for tr in state.tracks)
    if not any(tr.track_id == track_id for tr in state.tracks):
        raise InputError(f"no track {track_id}; tracks are {[tr.track_id for tr in state.tracks]}")
    return replace(state, tracks=tracks)
