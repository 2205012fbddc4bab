"""Odometry-based viewpoint recognition with an HMM and multi-object Kalman tracking (a Recognizer).

The system of ``papers/odometry_viewpoint_recognition_hmm`` (Fig. 1), end to end:

1. **Segmentation** (§II-B): the floor plane is estimated once per observer, from its first
   frame, and reused for that observer's later frames (the camera's height and tilt on a robot
   are fixed, but not the same on every robot); walls are removed; clusters above the floor
   within 3 m (:mod:`mvrec.perception.segmentation`).
2. **Description** (§II-C.1): the VFH of each cluster (:mod:`mvrec.perception.vfh`).
3. **Classification** (§II-D): χ² distances to every view of the aspect database
   (:mod:`mvrec.pipelines.vfh_aspects`), turned into emission probabilities by eq. 2 over the k
   nearest (:mod:`mvrec.perception.knn`).
4. **Tracking** (§II-E): the cluster centroids in the odometry frame update one Kalman filter
   per object (:mod:`mvrec.tracking`); each track owns its HMM.
5. **Multi-view recognition** (§II-F): for each track, the robot's motion around the object
   since the track's last observation gives δ (eq. 1) and the transitions; the online Viterbi
   step (eq. 3) and eq. 4 give the current object and view (:mod:`mvrec.fusion.hmm`).

The "world" frame of the estimates is the **odometry frame** (``Frame.T_odom_cam``; the true
pose ``T_world_cam`` is used only when a frame has no odometry): it is what the robot knows.
It coincides with the world at the first pose of a simulated run.

**Pose.**  ``ObjectEstimate.T_world_obj`` is model-to-world, as every recogniser's: its
rotation is the yaw that puts the camera at the recognised aspect θ (eq. 4's state), i.e.
``yaw = atan2(camera − origin) − θ`` in the horizontal plane (eq. 1's azimuth); its
translation is the **model origin**, ``t = p − R_z(yaw) c(θ)``, where ``p`` is the centroid
of the cluster observed now and ``c(θ)`` the centroid of the aspect's training cluster in the
model frame (:attr:`AspectDatabase.centroid_of`, interpolated between views like the
emissions): both are centroids of the surface seen from azimuth θ.  (Not the track's
position: the Kalman filter of §II-E averages centroids seen from every side the robot has
passed, which drift towards the object's axis, so the current view's offset would
over-correct it.)  The paper reports the cluster centroid itself (§II-E, Fig. 6); the
offset ``c(θ)`` is mvrec's, so that the pose means what the ``T_world_obj`` contract says.
It is an estimate of the origin from the training view's *visible-surface* centroid, not a
registration: it is off by the difference between the test cluster and the training one (a
partial occlusion, a view between database views) and, when the aspect is wrong, by up to
twice the view's offset (a person's visible surface is 0.3 m off its origin).  Views whose
centroid is unknown (a user's clouds) keep the cluster centroid as the translation.

**Aspect angle.**  ``ObjectEstimate.aspect_angle`` (and ``aspect_deg`` / ``aspect_angle_deg``
in JSON and printed output) is the camera's azimuth in the object's frame, counter-clockwise
from the object's +x, radians in (−π, π] (degrees in (−180, 180]), for the HMM and the
single-view baseline alike: the range of ``atan2``, of the HMM's states
(:func:`mvrec.fusion.hmm.refine_aspects`) and of the scorer's true aspect
(:func:`mvrec.eval.odometry.true_aspect`).  The database's view ``2πi / n`` of 225° is
reported as −135°.

Open set (§II-A, "when no matching is found … a new object can be added"): with
``open_set=True``, a new track whose first cluster is farther than ``open_set_distance`` (χ²)
from every database view becomes a new object ``new_<nn>`` with that one view, added to the
database; the HMMs of the existing tracks are extended with it.

**Clutter.**  One cluster is one object only if the footprints stand more than the
segmentation's ``footprint_merge`` (0.15 m) apart, as in the bench's floor_multi (0.25 m);
of two new clusters of one frame closer than ``TrackerConfig.new_track_distance`` (0.6 m)
only the first starts a track (the other is dropped as a split segment).  Closer objects
make one cluster, whose centroid and VFH move with the part of the group in view: its track
then changes model and position from step to step without any tracking fault.  ``mvrec simulate
--scenario floor`` keeps its footprints 0.25 m apart for that reason
(:data:`mvrec.sim.sequence.FLOOR_CLEARANCE`; when it placed them 2 cm apart, seed 0 with
``--frames 24`` gave 34 of 72 clusters under 80 % of their points from one object).

**When the HMM beats single view.**  Only on a long arc around each object: the paper's
Fig. 4 has single view slightly better with few observations, and so does mvrec.  After a
full circle of ``floor_circle`` (31 frames) the orientation is 100 % against 55 % (``mvrec
bench odometry``, docs/results.md); over the first 6 observations the two curves are level.
On ``mvrec simulate --scenario floor``, where robot1 sees each object 4–10 times while its
aspect turns by 90–160° and robot2 watches from a post, ``mvrec run --compare`` gave "aspect
within 22.5°", HMM against single view, seeds 0–7: 0.213 / 0.183 on average with
``--frames 10``, from 0.163 / 0.188 (seed 0) and 0.186 / 0.329 (seed 3) to 0.300 / 0.067
(seed 1); 0.213 / 0.175 with ``--frames 24``; the HMM behind on 3 of the 8 seeds in both
(recall 0.432 / 0.428 and 0.435 / 0.433).  A step is scored in robot1's camera and counts
every object either robot sees (:func:`mvrec.eval.run_sequence.evaluate_recognizer`).
(Earlier figures: scored against what robot1 sees, 0.271 / 0.232 and 0.278 / 0.220; with
robot1 alone, before robot2 measured its own floor and before each aspect was scored as the
scoring camera sees it, 0.245 / 0.235 and 0.281 / 0.213.)
``floor_circle`` with ``--frames 3``
covers 26° (the robot moves ≈ 13° per frame whatever the number of frames): too short for
the HMM.  Why, traced frame by frame:

* Eq. 2 is nearly flat over the k nearest views.  ``(S − d_y) / ((k − 1) S)`` with six χ²
  distances close to each other gave each 0.064–0.074, against 0.012 (the floor) for the
  views outside the six.  Within one object the emission then says which 6 of its 8 views
  are nearest, hardly which one is nearest (about 0.15 nats at most between the first and
  the sixth), while single view takes the nearest.  A smaller ``k`` sharpens it: ``k = 2``
  gave 0.304 / 0.235 and 0.303 / 0.213 on the seeds above with robot1 alone (10 and 24
  frames), but it was not
  checked on the bench, and the default stays PCL's 6 (§II-D).
* So the aspect is decided by the frames where a view near the truth drops out of the k
  nearest (log(0.067 / 0.012) ≈ 1.7 nats against the true path) and by views VFH cannot
  tell apart (a monitor's views at ±135° scored 0.164 and 0.163; a lamp's front and back).
  A gap of 1–3 nats built that way takes 10–20 frames of ≤ 0.1-nat preferences to undo:
  with seed 4, 24 frames, the lamp's decoded aspect stayed 100–180° off for 20 frames while
  single view was right on 9 of the last 10.
* ``confidence`` is the posterior mass of the *object*: six nearest views of one object are
  ≈ 1.7 nats per frame for it, so it reaches 1.00 in a few frames while the decoded aspect
  state itself holds 0.01–0.11 of the posterior.  It says nothing about the aspect.
* Not the odometry: eq. 1's δ matched the true change of the aspect within 1° (median; 2°
  at the 95th percentile) over 177 steps of seeds 0, 1, 3 and 4, and within 2° turning
  clockwise (``floor_circle``) or from one robot to the other (|δ| of 33–133°).  The model
  assumes objects that stay still (§II-F): an object turned while its track goes on (the
  floor scenario's mid-run move; seed 3, a box turned 95°) keeps the HMM's aspect from
  before the move.

**Not on a floor.**  The segmentation cuts what stands on the plane found on an observer's
first frame (§II-B: objects on the floor).  Two things show it is not the floor the
database's objects stand on, and both are said:

* the plane has depth points well below it (a table top, the floor under it): a
  :class:`~mvrec.perception.segmentation.NotFloorWarning`, once for each plane the recogniser
  estimates (:func:`~mvrec.perception.segmentation.floor_below`; a plane given as ``plane`` is
  the user's and is not checked);
* a cluster is far larger than any object of the aspect database: more than
  ``OdometryHmmConfig.max_extent_ratio`` (2) times its largest training cluster
  (:attr:`~mvrec.pipelines.vfh_aspects.AspectDatabase.largest_extent`; sizes are the largest
  bounding-box side, as ``SegmentationConfig.max_extent`` measures).  It is dropped before
  the tracker, with a note
  naming both sizes, and an :class:`OversizedClusterWarning` (once per recogniser): a
  closed-set kNN gives every cluster its nearest database view, so such a cluster became a
  confident "recognition" of some object.  ``mvrec run --pipeline odometry_hmm --compare`` on
  ``tabletop_static`` (seeds 0–7, 4–6 frames), where the floor is found and the table with
  its objects is one cluster: in every frame that one cluster, 0.70–1.01 m across, 2.9–4.5
  times the largest training cluster (box_00's, 0.23–0.24 m), was reported as box_02, can_01
  or box_00, with the HMM's confidence up to 0.98 (single view's up to 0.52); 5 of the HMM's
  42 estimates and 6 of single view's 42 happened to land within 0.5 m of an object of that
  model.  Now both report nothing, and say why.  On the floor scenes no cluster came near:
  at most 1.19 times (floor_multi seeds 0–19, 12 frames, 320 × 240, with the quick bench's
  three-object database, whose people and tables are not in it), 1.01 (the full 20-object
  database at 640 × 480: floor_circle of each object, 4 frames, and floor_multi seeds 0–3,
  10 frames) and 0.92 (``mvrec simulate --scenario floor``, seeds 0–3, 10 frames, both
  robots); their estimates are the same with the rule as without.  With ``open_set`` such a
  cluster is not learnt either.

:class:`SingleViewVfhRecognizer` is the single-view baseline of §III-B: the same front end and
tracker, but each estimate is the nearest database view of the current cluster alone.

References
----------
Odometry HMM paper §II–III, eq. 1–4; DESIGN §4.3.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from mvrec._checks import as_rng, check_array, check_finite, check_positive
from mvrec._config_json import config_from_json
from mvrec._typing import FloatArray, Transform
from mvrec.data import UNKNOWN, Frame, ObjectEstimate, SceneEstimate
from mvrec.data.recognizer import (
    DepthGate,
    one_frame_per_observer,
    one_pose_source,
    step_frames,
)
from mvrec.errors import ConfigError, Failed, InputError
from mvrec.fusion.hmm import (
    BlockTransitions,
    HmmState,
    hmm_extend,
    hmm_start,
    hmm_step,
    odometry_delta,
    refine_aspects,
    state_posterior,
    transition_blocks,
    transition_matrix,
    viterbi_current,
)
from mvrec.geometry import invert
from mvrec.perception.knn import chi2_distances, emission_probabilities
from mvrec.perception.segmentation import (
    Cluster,
    SegmentationConfig,
    SupportPlane,
    estimate_support_plane,
    not_floor_warning,
    points_from_depth_pixels,
    segment_clusters,
)
from mvrec.perception.vfh import vfh
from mvrec.pipelines.vfh_aspects import AspectDatabase
from mvrec.tracking import TrackerConfig, TrackerState, tracker_start, tracker_step

__all__ = [
    "OdometryHmmConfig",
    "OdometryHmmRecognizer",
    "OversizedClusterWarning",
    "SingleViewVfhRecognizer",
]


class OversizedClusterWarning(UserWarning):
    """A cluster far larger than every object of the aspect database was dropped, not matched.

    More than ``OdometryHmmConfig.max_extent_ratio`` times the database's largest training
    cluster (:attr:`~mvrec.pipelines.vfh_aspects.AspectDatabase.largest_extent`): most likely
    objects on a table, or a piece of furniture, forming one cluster with it.  The odometry HMM
    is for objects standing on the floor (§II-B); for objects on a table, use the featint
    pipelines.  Warned once per recogniser; each frame's note names the clusters dropped.
    """


@dataclass(frozen=True, slots=True, kw_only=True)
class OdometryHmmConfig:
    """Every parameter of the odometry HMM pipeline (units, defaults, sources).

    Attributes
    ----------
    segmentation : SegmentationConfig
        §II-B; default 2 cm voxels (``voxel_size=0.02``), 3 m range, clusters of footprints
        (``footprint=True``: objects on a floor do not stack, and a table's thin legs stay
        with its top) merged when less than 15 cm apart (``footprint_merge=0.15``: a person's
        two legs are one object; without it both people of the database were never
        recognised, their legs matching bins and bottles).  The aspect database must be learnt
        with the same segmentation.
    pixel_stride : int, default 2
        Every ``pixel_stride``-th row and column of the depth image is used (2: 320 × 240 of a
        640 × 480 frame, 4× fewer points, same clusters at 2 cm voxels).  Not in the paper;
        needed for the ≤ 20 ms budget.
    up_hint : (3,) tuple, default (0, −1, 0)
        World "up" in the camera frame, for the one-time floor estimate (a level OpenCV camera).
    k : int, default 6
        Neighbours sharing the emission mass by eq. 2 (PCL's VFH tutorial: 6; §II-D).
    emission_floor : float, default 3e-2
        Emission probability of views outside the k nearest, before renormalisation.  Not in
        the paper.  1e-2 gave 5 points more orientation than 1e-3 after a full circle
        (20 objects, one run each, 320 × 240), k = 12 was 20 points worse than k = 6.  With
        the 5° grid (bench runs of seeds 0 and 1, 640 × 480, replayed): 3e-2 vs 1e-2, full
        circle orientation 100 vs 95 % (seed 0) and 85 vs 85 % (seed 1), orientation over all
        observations +0.6 to +0.8 points; a high floor keeps one bad frame from pushing the
        chain off the right view.
    hmm_subdivision : int, default 9
        HMM states per gap between database views (:func:`mvrec.fusion.hmm.refine_aspects`):
        9 gives a 5° grid for the 8-view database.  1 is the paper's states (the views).  The
        grid must be fine against the robot's motion per frame (≈ 12° in floor_circle): on a
        15° grid (3) the Viterbi path rounds every 12° move up to one 15° step, because the
        alternative (staying, 12° off) costs κ(1 − cos 12°) ≈ 0.66 nats against 0.04, so the
        decoded view drifts 3° per frame — 90° after a full circle on objects whose views look
        alike (robot_01, fan_01 of seed 0).  Full-circle orientation, seeds 0 / 1: 75 / 70 %
        with 3, 85 % / – with 6, 95 / 85 % with 9 (κ = 100); 12 was no better and 3× slower.
    kappa : float, default 100
        Von Mises concentration of the transitions (1/rad², σ = 1/√κ ≈ 5.7°, about the 5°
        grid's step; eq. 1).  The odometry δ itself is far more precise: its error against the
        true motion around the object was 0.74° (s.d.; 95th percentile 1.5°) over the 1,800
        steps of the seed-0 bench, so the kernel's width is set by the grid and by views that
        fall between database views, not by the drift.  κ = 60, 100, 200 gave the same
        full-circle figures (95 / 85 %, seeds 0 / 1, 9 subdivisions); 30 drifted (90 %).
        With ``hmm_subdivision=1`` use :data:`mvrec.fusion.hmm.DEFAULT_KAPPA` (6.5, σ ≈ 22.5°).
    object_switch : float, default 0
        Transition probability between objects (the paper: 0).
    decode : {"joint", "per_object"}, default "joint"
        One joint HMM's best state, or one HMM per object and the most likely one (§II-F.1).
    tracker : TrackerConfig
        §II-E; default gate 0.6 m, new track beyond 0.6 m, deleted after 10 misses in view.
    open_set : bool, default False
        Add a cluster that matches nothing as a new object (§II-A).
    open_set_distance : float, default 120
        χ² distance to the nearest database view above which a new track's first cluster is a
        new object.  Measured on the simulated 20-object database: known objects seen between
        views are within 20–90, other objects mostly above 120.
    max_range : float, default 3.0
        Tracks farther than this from the camera are not expected in view (metres; §II-B).
    max_extent_ratio : float or None, default 2.0
        A cluster whose size (largest bounding-box side) exceeds this many times the largest
        training cluster of the aspect database
        (:attr:`~mvrec.pipelines.vfh_aspects.AspectDatabase.largest_extent`) is not an object
        and is dropped before the tracker, with a note and an :class:`OversizedClusterWarning`
        (a table with its objects: module docstring, **Not on a floor**).  ≥ 1; None keeps
        every cluster, as does a database whose views' sizes are unknown.  Not in the paper.
        Measured (module docstring): clusters of the floor scenes at most 1.19 times, tables
        with their objects 2.9–4.5 times.
    """

    segmentation: SegmentationConfig = field(
        default_factory=lambda: SegmentationConfig(voxel_size=0.02, footprint=True, footprint_merge=0.15)
    )
    pixel_stride: int = 2
    up_hint: tuple[float, float, float] = (0.0, -1.0, 0.0)
    k: int = 6
    emission_floor: float = 3e-2
    hmm_subdivision: int = 9
    kappa: float = 100.0
    object_switch: float = 0.0
    decode: str = "joint"
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    open_set: bool = False
    open_set_distance: float = 120.0
    max_range: float = 3.0
    max_extent_ratio: float | None = 2.0

    def __post_init__(self) -> None:
        if not isinstance(self.segmentation, SegmentationConfig):
            raise ConfigError("segmentation must be a SegmentationConfig")
        if not isinstance(self.tracker, TrackerConfig):
            raise ConfigError("tracker must be a TrackerConfig")
        for name in ("pixel_stride", "k", "hmm_subdivision"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ConfigError(f"{name} must be an integer ≥ 1; got {v!r}")
        if self.decode not in ("joint", "per_object"):
            raise ConfigError(f"decode must be 'joint' or 'per_object'; got {self.decode!r}")
        try:  # checked where the floor is first estimated, too late for a config read from a file
            up = check_array(self.up_hint, "up_hint", shape=(3,), finite=True)
        except InputError as exc:
            raise ConfigError(f"{exc.detail} (world up in the camera frame, e.g. (0, -1, 0))") from None
        if not np.any(up):
            raise ConfigError(
                "up_hint must be a non-zero vector (world up in the camera frame, e.g. (0, -1, 0))"
            )
        object.__setattr__(self, "up_hint", tuple(float(v) for v in up))
        check_positive(self.emission_floor, "emission_floor", strict=False)
        check_positive(self.kappa, "kappa", strict=False)
        check_positive(self.open_set_distance, "open_set_distance")
        check_positive(self.max_range, "max_range")
        if not 0.0 <= check_finite(self.object_switch, "object_switch") < 1.0:
            raise ConfigError(f"object_switch must lie in [0, 1); got {self.object_switch}")
        if (
            self.max_extent_ratio is not None
            and check_finite(self.max_extent_ratio, "max_extent_ratio") < 1.0
        ):
            raise ConfigError(
                f"max_extent_ratio must be ≥ 1 (a multiple of the largest database object's size), or None "
                f"to keep every cluster; got {self.max_extent_ratio}"
            )

    def to_json(self) -> str:
        """The configuration as JSON (nested configs as objects)."""
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> OdometryHmmConfig:
        """Inverse of :meth:`to_json`: ``OdometryHmmConfig.from_json(c.to_json()) == c``.

        A field left out takes its default (:func:`mvrec._config_json.config_from_json`).

        Raises
        ------
        ConfigError
            Invalid JSON, a key that names no field, a nested config that is not an object, or a
            value the configs' own checks refuse.
        """
        return config_from_json(cls, text)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class _Observation:
    cluster: Cluster
    descriptor: FloatArray
    distances: FloatArray
    emission: FloatArray


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class _TrackMemory:
    """What a track owns: its HMM and where the camera was at its last observation."""

    hmm: HmmState | None
    last_camera: FloatArray
    last_emission: FloatArray


def _pose_of(frame: Frame) -> Transform:
    T = frame.T_odom_cam if frame.T_odom_cam is not None else frame.T_world_cam
    if T is None:
        raise InputError(
            f"frame {frame.index} of {frame.observer!r} has neither T_odom_cam nor T_world_cam; "
            "the odometry HMM needs the robot's pose"
        )
    return np.asarray(T)


MAX_UP_TILT = math.radians(20.0)
"""Largest angle (radians, 20°) between the floor's up, turned into the pose frame by the
frame's pose, and that frame's +z.  Eq. 1's motion around an object, the tracks' horizontal
distances and the objects' yaw are taken in the pose frame's x–y plane, so the frame must be
z-up, as a robot's odometry frame is; the floor estimate and an odometry's pitch drift are off
by a few degrees, a camera-first frame (y down) by 90°."""


def _check_level(frame: Frame, T_odom_cam: Transform, plane: SupportPlane) -> None:
    """Raise InputError unless the pose frame of ``frame`` has +z along the floor's up."""
    up = np.asarray(T_odom_cam)[:3, :3] @ np.asarray(plane.normal, dtype=np.float64)
    tilt = math.acos(float(np.clip(up[2] / np.linalg.norm(up), -1.0, 1.0)))
    if tilt > MAX_UP_TILT:
        which = "T_odom_cam" if frame.T_odom_cam is not None else "T_world_cam"
        raise InputError(
            f"frame {frame.index} of {frame.observer!r}: the floor's up is {math.degrees(tilt):.0f}° from "
            f"the pose frame's +z (at most {math.degrees(MAX_UP_TILT):.0f}°); the odometry HMM works in "
            "the x–y plane of a z-up frame, a robot's odometry frame.  Level the poses first "
            "(mvrec.eval.run_sequence.levelling, as `mvrec run` does), or give the floor plane of "
            "this camera if the estimated one is wrong",
            source=which,
        )


def _warn_if_not_floor(frame: Frame, points: FloatArray, plane: SupportPlane, *, max_range: float) -> None:
    """:class:`NotFloorWarning` if ``frame``'s ``points`` show a floor below the ``plane`` estimated on it."""
    warning = not_floor_warning(
        f"frame {frame.index} of {frame.observer!r} (t={float(frame.t):g} s): the plane the odometry HMM "
        "took for this observer's floor",
        points,
        plane,
        max_range=max_range,
        then=", and what is segmented on it stands on the table.  The odometry HMM is for objects standing "
        "on the floor (§II-B); start the observer's frames with one in which the floor is the largest flat "
        "surface in view, give the floor plane (plane=), or, for objects on a table, use the featint pipelines",
    )
    if warning is not None:
        warnings.warn(warning, stacklevel=5)  # _warn_if_not_floor < _observe < _integrate < step < the caller


def _azimuth(angle: float) -> float:
    """``angle`` (radians) wrapped to (−π, π], the aspect convention of the estimates."""
    a = math.remainder(angle, 2 * math.pi)  # [−π, π]
    return a + 2 * math.pi if a <= -math.pi else a


def _pose_from_aspect(
    position: FloatArray, camera: FloatArray, aspect: float, centroid_obj: FloatArray
) -> Transform:
    """``T_world_obj`` of an object whose cluster centroid is at ``position``, seen at ``aspect``.

    The yaw puts the camera at azimuth ``aspect`` seen from the object's origin (the database's
    view convention; eq. 1's ``atan``), the translation puts the view's cluster centroid
    ``centroid_obj`` (model frame, metres) at ``position``: ``t = position − R_z(yaw)
    centroid_obj`` (mvrec's offset, see the module docstring).  The origin depends on the yaw
    and the yaw on the origin, so both are iterated from the cluster centroid: each round
    shrinks the origin's error by about |offset| / distance (0.1 m at 1.5 m: 7 mm, then
    0.5 mm, then 0.03 mm), so three rounds are plenty.
    """
    t = np.asarray(position, dtype=np.float64).copy()
    R = np.eye(3)
    for _ in range(3):
        d = camera[:2] - t[:2]
        yaw = math.atan2(d[1], d[0]) - aspect
        c, si = math.cos(yaw), math.sin(yaw)
        R = np.array([[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]])
        t = position - R @ centroid_obj
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


class OdometryHmmRecognizer(DepthGate):
    """The odometry HMM recogniser (§II): ``reset()``, ``step(frames) -> SceneEstimate``.

    Parameters
    ----------
    database : AspectDatabase
        Views of the known objects (:func:`mvrec.pipelines.vfh_aspects.learn_aspects`).
    config : OdometryHmmConfig, optional
    plane : SupportPlane or mapping of observer name to SupportPlane, optional
        The floor in the camera frame, if calibrated: one plane for every observer (cameras
        mounted alike), or one per observer (``Frame.observer``).  An observer without one gets
        its own plane, estimated from its first frame (the default for all).
    rng : Generator or int, default 0
        Seeds the RANSAC of the floor and wall estimates.

    Notes
    -----
    A step takes at most one frame per observer, in any list order: its frames are integrated
    in time order (equal ``t`` in list order).  All observers share one tracker, whose Kalman
    filter only moves forward in time, so no frame may be earlier than a frame of a step before
    (of any observer: stricter than the per-observer order of
    :func:`~mvrec.data.recognizer.time_ordered` that the pipelines with per-observer memory
    check); :meth:`reset` starts a new sequence.  A track seen by several observers in one step
    is updated by each frame in turn, and its estimate lists all of them in
    ``ObjectEstimate.observers``, in that order.

    All observers share one tracker, so their poses must be in one frame.  A frame's pose is
    its ``T_odom_cam`` if it has one, else its ``T_world_cam``; each robot's own odometry
    starts at that robot's first pose, so with several robots give every frame
    ``T_world_cam`` and no ``T_odom_cam``, or odometry already expressed in one shared frame
    (the simulator's are: each starts at its robot's true first pose in the world).

    A frame with no depth pixel within ``OdometryHmmConfig.segmentation.max_range`` (along the
    optical axis; a dropped frame is all zero) is skipped with a
    :class:`~mvrec.errors.NoDepthWarning` and a note
    (:func:`~mvrec.data.recognizer.frames_with_depth`): it is no evidence, so no track counts a
    miss for it.  :meth:`check_depth_seen` raises after a sequence none of whose frames had depth.
    """

    name = "odometry_hmm"
    use_hmm = True

    def __init__(
        self,
        database: AspectDatabase,
        *,
        config: OdometryHmmConfig | None = None,
        plane: SupportPlane | Mapping[str, SupportPlane] | None = None,
        rng: np.random.Generator | int | None = 0,
    ) -> None:
        if not isinstance(database, AspectDatabase):
            raise InputError(f"database must be an AspectDatabase; got {type(database).__name__}")
        self.config = OdometryHmmConfig() if config is None else config
        self._initial_database = database
        self._common_plane: SupportPlane | None = None
        self._initial_planes: dict[str, SupportPlane] = {}
        if isinstance(plane, SupportPlane):
            self._common_plane = plane
        elif isinstance(plane, Mapping):
            for name, pl in plane.items():
                if not isinstance(name, str) or not isinstance(pl, SupportPlane):
                    raise InputError(
                        f"plane must map observer names (str) to SupportPlanes; got {name!r}: "
                        f"{type(pl).__name__}",
                        source="plane",
                    )
            self._initial_planes = dict(plane)
        elif plane is not None:
            raise InputError(
                "plane must be a SupportPlane, a mapping of observer name to SupportPlane, or None "
                f"(estimate each observer's floor from its first frame); got {type(plane).__name__}",
                source="plane",
            )
        self._seed = int(as_rng(rng).integers(0, 2**31 - 1))
        self._warned_oversized = False  # OversizedClusterWarning: once per recogniser, not per reset
        self.timings: list[float] = []
        """Seconds of perception + fusion (no rendering) per step, appended by :meth:`step`."""
        self.reset()

    # ------------------------------------------------------------------ protocol
    def _set_database(self, database: AspectDatabase) -> None:
        self.database = database
        self._state_object, self._state_angle, self._interp = refine_aspects(
            database.object_of, database.angle_of, self.config.hmm_subdivision
        )
        # Each view's cluster centroid in its object's frame; unknown (NaN) is no offset.
        known = np.asarray(database.centroid_of, dtype=np.float64)
        self._view_centroid = np.nan_to_num(known, nan=0.0)
        self._state_centroid = self._interp @ self._view_centroid  # as the emissions
        # The largest training cluster (size, object name), against which a cluster is too large.
        largest = database.largest_extent
        self._largest: tuple[float, str] | None = None
        if largest is not None:
            view = int(np.nanargmax(np.asarray(database.extent_of)))
            self._largest = (largest, database.names[int(database.object_of[view])])

    def reset(self) -> None:
        """Forget tracks, HMMs, the floor planes estimated so far and any object learnt on the fly.

        Calibrated planes given as ``plane`` are kept.
        """
        self._set_database(self._initial_database)
        self.planes: dict[str, SupportPlane] = dict(self._initial_planes)
        """Floor plane (camera frame) of each observer seen so far, by ``Frame.observer``."""
        self.tracker: TrackerState = tracker_start()
        self._pose_source: str | None = None  # the kind of pose of the frames integrated
        self._last_frame: tuple[float, str, int] | None = None  # t, observer, index of the latest
        self._rng = np.random.default_rng(self._seed)
        self._n_new = 0
        self._reset_depth_counts()

    def _depth_range(self) -> dict[str, Any]:
        return {
            "max_depth": self.config.segmentation.max_range,
            "parameter": "OdometryHmmConfig.segmentation.max_range",
        }

    def step(self, frames: Sequence[Frame]) -> SceneEstimate:
        """Integrate the frames of one time step (each observer's) and return the estimate.

        Raises
        ------
        InputError
            No frame, a frame without depth or pose, two frames of one observer, a ``t``
            before that of a frame of an earlier step (any observer's: see Notes of the class),
            or a frame with another kind of pose (odometry, ground truth) than the frames before
            it (:func:`~mvrec.data.recognizer.one_pose_source`); checked before any frame
            changes the state.  A pose
            frame whose +z is more than :data:`MAX_UP_TILT` from the floor's up (checked when
            the frame's floor is known, before that frame changes the state).

        Warns
        -----
        NotFloorWarning
            When the plane estimated on an observer's first frame has depth points well below
            it (most likely a table top; once per plane estimated).
        OversizedClusterWarning
            When a cluster far larger than every database object is dropped (once per
            recogniser; each step's notes name the clusters dropped).
        NoDepthWarning
            For a frame without depth within range (skipped).
        """
        import time

        frames = step_frames(frames)
        self._check_frames(frames)
        # the tracks are in the pose frame of the first steps: odometry and ground truth are two
        self._pose_source = one_pose_source(frames, self._pose_source)
        t0 = time.perf_counter()
        usable, notes = self._usable_frames(frames, stride=self.config.pixel_stride)
        with_depth = {id(f) for f in usable}
        estimates: dict[int, ObjectEstimate] = {}
        # The one tracker moves forward in time: the frames in time order, whatever the list's.
        for frame in sorted(frames, key=lambda f: f.t):
            integrated = self._integrate(frame, notes) if id(frame) in with_depth else []
            self._last_frame = (float(frame.t), frame.observer, frame.index)
            for est in integrated:
                # A track seen by several observers: the last frame's estimate (it has integrated
                # them all), crediting every observer that contributed in this step.
                prev = estimates.get(est.track_id)
                if prev is not None:
                    seen = prev.observers + tuple(o for o in est.observers if o not in prev.observers)
                    est = replace(est, observers=seen)
                estimates[est.track_id] = est
        self.timings.append(time.perf_counter() - t0)
        return SceneEstimate(
            t=max(f.t for f in frames),
            objects=tuple(estimates[k] for k in sorted(estimates)),
            notes=tuple(notes),
        )

    # ------------------------------------------------------------------ internals
    def _check_frames(self, frames: list[Frame]) -> None:
        """Raise InputError for a bad frame of a step, before any of them changes the state."""
        one_frame_per_observer(frames)
        for i, frame in enumerate(frames):  # Frames: step_frames checked that
            if frame.depth is None:
                raise InputError(
                    f"frame {frame.index} of {frame.observer!r} has no depth image", source=f"frames[{i}]"
                )
            _pose_of(frame)  # raises for a frame without a pose
            if self._last_frame is not None and frame.t < self._last_frame[0]:
                t, observer, index = self._last_frame
                raise InputError(
                    f"frames[{i}] (frame {frame.index} of observer {frame.observer!r}) has t = "
                    f"{float(frame.t):g} s, earlier than t = {t:g} s of frame {index} of observer "
                    f"{observer!r}, already integrated; all observers share one tracker, whose "
                    "Kalman filter only moves forward in time, so every frame must be no earlier "
                    "than the frames of the steps before it.  A step's frames may come in any "
                    "order: put frames whose times interleave in the same step, or step through "
                    "Sequence.steps(), which orders every observer's frames by t; and call "
                    "reset() before a new sequence",
                    source=f"frames[{i}].t",
                )

    def _observe(self, frame: Frame, notes: list[str]) -> tuple[list[_Observation], Transform]:
        cfg = self.config
        T = _pose_of(frame)
        pts = points_from_depth_pixels(np.asarray(frame.depth), frame.intrinsics, stride=cfg.pixel_stride)
        plane = self.planes.get(frame.observer, self._common_plane)
        if plane is None:
            # §II-B: the floor is estimated once per observer, then reused (the camera's height
            # and tilt are fixed on its robot, not the same on every robot).
            found = estimate_support_plane(pts, up_hint=cfg.up_hint, config=cfg.segmentation, rng=self._rng)
            if isinstance(found, Failed):
                notes.append(f"{frame.observer}: no floor plane yet ({found.reason})")
                return [], T
            _check_level(frame, T, found)
            plane = self.planes[frame.observer] = found
            _warn_if_not_floor(frame, pts, found, max_range=cfg.segmentation.max_range)
        else:
            _check_level(frame, T, plane)
        clusters = segment_clusters(pts, plane, config=cfg.segmentation, T_world_cam=T, rng=self._rng)
        clusters = self._drop_oversized(clusters, frame, notes)
        obs = []
        refs = self.database.descriptors
        for c in clusters:
            h = vfh(c.points_cam, c.normals_cam)
            d = chi2_distances(h, refs)
            e = emission_probabilities(d, k=cfg.k, floor=cfg.emission_floor)  # eq. 2
            obs.append(_Observation(cluster=c, descriptor=h, distances=d, emission=e))
        return obs, T

    def _drop_oversized(
        self, clusters: tuple[Cluster, ...], frame: Frame, notes: list[str]
    ) -> tuple[Cluster, ...]:
        """``clusters`` without those far larger than every database object (a note, a warning)."""
        ratio = self.config.max_extent_ratio
        if ratio is None or self._largest is None or not clusters:
            return clusters
        largest, name = self._largest
        sizes = [float(c.extent.max()) for c in clusters]
        big = [x for x in sizes if x > ratio * largest]
        if not big:
            return clusters
        what = (
            f"a cluster {big[0]:.2f} m across was"
            if len(big) == 1
            else f"{len(big)} clusters {', '.join(f'{x:.2f}' for x in big)} m across were"
        )
        why = (
            f"more than {ratio:g} times the largest cluster the aspect database was learnt from ({name}, "
            f"{largest:.2f} m), most likely objects on a table or a piece of furniture forming one cluster with "
            "it; the odometry HMM is for objects standing on the floor (§II-B), the featint pipelines "
            "(mvrec run --pipeline featint) for objects on a table"
        )
        notes.append(f"{frame.observer}: {what} dropped, not an object: {why}")
        if not self._warned_oversized:
            self._warned_oversized = True
            warnings.warn(
                OversizedClusterWarning(
                    f"frame {frame.index} of {frame.observer!r}: {what} dropped, not matched against the "
                    f"object views: {why}.  Clusters like it are dropped from now on, each step's notes say so"
                ),
                stacklevel=5,  # _drop_oversized < _observe < _integrate < step < the caller
            )
        return tuple(c for c, x in zip(clusters, sizes, strict=True) if x <= ratio * largest)

    def _in_view(self, frame: Frame, T_odom_cam: Transform) -> np.ndarray:
        tracks = self.tracker.tracks
        if not tracks:
            return np.zeros(0, dtype=bool)
        P = np.array([tr.position for tr in tracks])
        T_cam = invert(T_odom_cam)
        pc = P @ T_cam[:3, :3].T + T_cam[:3, 3]
        K = frame.intrinsics
        with np.errstate(divide="ignore", invalid="ignore"):
            u = K.fx * pc[:, 0] / pc[:, 2] + K.cx
            v = K.fy * pc[:, 1] / pc[:, 2] + K.cy
        return (
            (pc[:, 2] > 0.3)
            & (np.linalg.norm(pc, axis=1) <= self.config.max_range)
            & (u >= 0)
            & (u < K.width)
            & (v >= 0)
            & (v < K.height)
        )

    def _add_new_object(self, ob: _Observation) -> None:
        self._n_new += 1
        name = f"new_{self._n_new:02d}"
        # The new object's frame is its first view's: the camera at azimuth 0, the origin at
        # that cluster's centroid.
        old_n = len(self._state_object)
        self._set_database(
            self.database.with_object(
                name, ob.descriptor[None], [0.0], np.zeros((1, 3)), [float(ob.cluster.extent.max())]
            )
        )
        k = len(self.database.names) - 1
        floor = math.log(max(self.config.emission_floor, 1e-12))
        tracks = []
        for tr in self.tracker.tracks:
            mem = tr.payload
            if isinstance(mem, _TrackMemory) and mem.hmm is not None and mem.hmm.n_states == old_n:
                mem = replace(mem, hmm=hmm_extend(mem.hmm, [k], [0.0], log_floor=floor))
                tr = replace(tr, payload=mem)
            tracks.append(tr)
        self.tracker = replace(self.tracker, tracks=tuple(tracks))

    def _integrate(self, frame: Frame, notes: list[str]) -> list[ObjectEstimate]:
        cfg = self.config
        obs, T = self._observe(frame, notes)
        camera = T[:3, 3].copy()
        centroids = np.array([o.cluster.centroid_world for o in obs]).reshape(len(obs), 3)
        in_view = self._in_view(frame, T)
        self.tracker, track_of = tracker_step(
            self.tracker, centroids, frame.t, config=cfg.tracker, in_view=in_view
        )
        by_id = {tr.track_id: tr for tr in self.tracker.tracks}
        out: list[ObjectEstimate] = []
        for ob, tid in zip(obs, track_of, strict=True):
            if tid < 0:
                continue
            tr = by_id[int(tid)]
            mem = tr.payload if isinstance(tr.payload, _TrackMemory) else None
            if mem is None and cfg.open_set and float(ob.distances.min()) > cfg.open_set_distance:
                self._add_new_object(ob)
                d = chi2_distances(ob.descriptor, self.database.descriptors)
                ob = replace(
                    ob, distances=d, emission=emission_probabilities(d, k=cfg.k, floor=cfg.emission_floor)
                )
                by_id = {t.track_id: t for t in self.tracker.tracks}
                tr = by_id[int(tid)]
            n = len(self.database)
            emission = ob.emission
            if len(emission) != n:  # the database grew since this observation
                d = chi2_distances(ob.descriptor, self.database.descriptors)
                emission = emission_probabilities(d, k=cfg.k, floor=cfg.emission_floor)
            with np.errstate(divide="ignore"):  # emission_floor = 0: −inf outside the k nearest
                log_e = np.log(self._interp @ emission)
            hmm: HmmState | Failed | None
            if not self.use_hmm:
                hmm = None
            elif mem is None or mem.hmm is None:
                hmm = hmm_start(self._state_object, self._state_angle, log_e)  # eq. 3
            else:
                delta = odometry_delta(tr.position, mem.last_camera, camera)  # eq. 1
                A: np.ndarray | BlockTransitions
                if cfg.object_switch > 0:
                    A = transition_matrix(
                        self._state_object,
                        self._state_angle,
                        delta,
                        kappa=cfg.kappa,
                        object_switch=cfg.object_switch,
                    )
                else:
                    A = transition_blocks(self._state_object, self._state_angle, delta, kappa=cfg.kappa)
                hmm = hmm_step(mem.hmm, log_e, A)  # eq. 3
                if isinstance(hmm, Failed):
                    # Zero mass (possible with emission_floor = 0): no state the chain allows
                    # explains this cluster.  Start the track's chain again from it.
                    notes.append(f"{frame.observer}: track {tr.track_id}: {hmm.reason}; its HMM restarted")
                    hmm = hmm_start(self._state_object, self._state_angle, log_e)  # eq. 3
            new_mem = _TrackMemory(hmm=hmm, last_camera=camera, last_emission=emission)
            self.tracker = replace(
                self.tracker,
                tracks=tuple(
                    replace(t, payload=new_mem) if t.track_id == tr.track_id else t
                    for t in self.tracker.tracks
                ),
            )
            seen = tr.position if ob.cluster.centroid_world is None else ob.cluster.centroid_world
            out.append(self._estimate(tr.track_id, seen, camera, new_mem, frame.observer))
        return out

    def _estimate(
        self, track_id: int, centroid: FloatArray, camera: FloatArray, mem: _TrackMemory, observer: str
    ) -> ObjectEstimate:
        db = self.database
        if mem.hmm is not None:
            s = viterbi_current(mem.hmm, decode=self.config.decode)  # eq. 4
            post = state_posterior(mem.hmm)
            o = int(self._state_object[s])
            aspect = _azimuth(float(self._state_angle[s]))
            centroid_obj = self._state_centroid[s]
            per_object = np.bincount(self._state_object, weights=post, minlength=len(db.names))
        else:
            s = int(np.argmax(mem.last_emission))
            o = int(db.object_of[s])
            aspect = _azimuth(float(db.angle_of[s]))
            centroid_obj = self._view_centroid[s]
            per_object = np.bincount(db.object_of, weights=mem.last_emission, minlength=len(db.names))
        confidence = float(np.clip(per_object[o], 0.0, 1.0))
        views = np.flatnonzero(db.object_of == o)
        gaps = np.abs(np.remainder(db.angle_of[views] - aspect + math.pi, 2 * math.pi) - math.pi)
        view_index = int(db.view_of[views[int(np.argmin(gaps))]])
        T = _pose_from_aspect(centroid, camera, aspect, centroid_obj)
        top = np.argsort(per_object)[::-1][:5]
        return ObjectEstimate(
            track_id=int(track_id),
            model=db.names[o] if db.names else UNKNOWN,
            confidence=confidence,
            aspect_index=view_index,
            aspect_angle=aspect,
            T_world_obj=T,
            distribution={db.names[int(i)]: float(per_object[int(i)]) for i in top},
            observers=(observer,),
        )

    def track_positions(self) -> dict[int, FloatArray]:
        """Current track positions (odometry frame, metres) by track id."""
        return {tr.track_id: np.array(tr.position) for tr in self.tracker.tracks}


class SingleViewVfhRecognizer(OdometryHmmRecognizer):
    """The single-view baseline (§III-B): the nearest database view of the current cluster only.

    Same segmentation, VFH, kNN and tracker (for track ids) as :class:`OdometryHmmRecognizer`;
    no HMM.  The estimate is the view with the highest eq. 2 probability, i.e. the nearest one.
    """

    name = "single_view_vfh"
    use_hmm = False
