"""Multi-view pipelines on a user's recorded sequence: the logic of ``mvrec run``.

Reads a sequence in one of three layouts (:func:`read_sequence`): a BOP dataset (as ``mvrec
simulate`` and the BOP toolkit write it), Open3D's Redwood layout
(:func:`mvrec.data.read_redwood_sequence`) or the TUM RGB-D benchmark's
(:func:`mvrec.data.read_tum_sequence`).  Then it trains the model database once (cached by
content hash with ``cache_dir``) and runs pipelines step by step (:func:`run_sequence`),
reporting after each step the objects with their world poses:

* the RGB-D local-feature pipelines — ``featint`` (the paper's accumulated correspondences), ``single_view``,
  ``hypothesis_projection`` — for 6-DoF poses of textured objects;
* the VFH pipelines — ``odometry_hmm`` (VFH aspects, an HMM over the robot's odometry) and its
  baseline ``single_view_vfh`` — for objects standing on a floor.  Their aspect database is
  rendered at the camera height and tilt measured on the first frame's floor
  (:func:`aspect_database`), so the views are learnt as the user's robot sees the objects.
  A first-frame plane with depth points well below it is most likely a table top, not the
  floor: that warns (:class:`NotFloorWarning`).

A sequence with ground truth (a BOP dataset) is scored as the benchmarks score the
simulator's, so running a pipeline beside its baseline (:data:`BASELINES`) shows whether the
views help on the user's own data.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
import warnings
from collections.abc import Callable, Collection, Mapping
from collections.abc import Sequence as SequenceABC
from pathlib import Path
from typing import Any

import numpy as np

from mvrec._typing import FloatArray
from mvrec.data import CameraIntrinsics, Frame, FrameGroundTruth, ObjectGroundTruth, Sequence
from mvrec.data.recognizer import Recognizer, check_depth_seen
from mvrec.errors import InputError
from mvrec.eval.featint import V4R_ROT_DEG, camera_detections, model_centroid, score_frame, summarise
from mvrec.geometry import invert
from mvrec.perception.segmentation import (  # re-exported: their home was here
    BELOW_FLOOR_DEPTH,
    BELOW_FLOOR_SHARE,
    NotFloorWarning,
    not_floor_warning,
)

__all__ = [
    "BASELINES",
    "BELOW_FLOOR_DEPTH",
    "BELOW_FLOOR_SHARE",
    "LAYOUTS",
    "PIPELINES",
    "POSE_ROT_DEG",
    "SCORINGS",
    "Bop19Output",
    "NotFloorWarning",
    "aspect_database",
    "bop19_output",
    "detect_layout",
    "evaluate_recognizer",
    "first_frames",
    "levelling",
    "read_sequence",
    "run_sequence",
]

LAYOUTS = ("bop", "redwood", "tum")
"""Sequence layouts :func:`read_sequence` reads."""

FEATINT_PIPELINES = ("featint", "single_view", "hypothesis_projection")
"""The RGB-D local-feature pipelines (:mod:`mvrec.pipelines.featint`): keypoint correspondences, 6-DoF poses."""
VFH_PIPELINES = ("odometry_hmm", "single_view_vfh")
"""The VFH pipelines (:mod:`mvrec.pipelines.odometry_hmm`): object clusters on a floor, VFH aspects."""
PIPELINES = FEATINT_PIPELINES + VFH_PIPELINES
"""Every pipeline :func:`run_sequence` runs."""
BASELINES = {
    "featint": "single_view",
    "hypothesis_projection": "single_view",
    "odometry_hmm": "single_view_vfh",
}
"""The single-view baseline of each multi-view pipeline (its paper's)."""


def detect_layout(folder: str | os.PathLike[str]) -> str:
    """The layout of a sequence folder, from the files it holds (one of :data:`LAYOUTS`).

    Raises
    ------
    InputError
        If the folder does not exist or matches no layout.
    """
    base = Path(folder)
    if not base.is_dir():
        what = "is a file" if base.exists() else "does not exist"
        raise InputError(f"{what}; give the folder of a recorded sequence", source=str(base))
    if (base / "rgb.txt").is_file() and (base / "depth.txt").is_file():
        return "tum"
    if (base / "rgbd.match").is_file() or ((base / "color").is_dir() and (base / "depth").is_dir()):
        return "redwood"
    if (base / "models").is_dir() or (base / "test").is_dir():
        return "bop"
    raise InputError(
        "not a sequence folder of a known layout: expected a BOP dataset (models/, test/), Open3D's "
        "layout (color/, depth/ or rgbd.match) or TUM's (rgb.txt, depth.txt); or name the layout (--layout of mvrec run, layout= in Python)",
        source=str(base),
    )


def _truth_of_database(sequence: Sequence, models: Collection[str]) -> list[FrameGroundTruth] | None:
    """The sequence's ground truth, frame by frame, with ``in_database`` set by the database
    actually used (an object is counted, found or missed, when its model is one of ``models``);
    None without ground truth or when no object of it is one of ``models`` (names)."""
    if sequence.ground_truth is None:
        return None
    gts = [
        dataclasses.replace(
            gt, objects=tuple(dataclasses.replace(g, in_database=g.model in models) for g in gt.objects)
        )
        for gt in sequence.ground_truth
    ]
    return gts if any(g.in_database for gt in gts for g in gt.objects) else None


def read_sequence(
    folder: str | os.PathLike[str],
    *,
    layout: str = "auto",
    camera: str | os.PathLike[str] | CameraIntrinsics | None = None,
    odometry: str | os.PathLike[str] | None = None,
    max_dt: float | None = None,
    max_gap: float | None = None,
    depth_per_m: float | None = None,
    models_dir: str | os.PathLike[str] | None = None,
) -> tuple[Sequence, tuple[Any, ...]]:
    """Read a recorded sequence; returns it and the models it ships (a BOP dataset's; else none).

    A BOP dataset's models are its database models (``Sequence.models``), read from its
    ``models/`` or from ``models_dir``.

    Parameters
    ----------
    folder : path-like
        The sequence folder.
    layout : {"auto", "bop", "redwood", "tum"}, default "auto"
        "auto": :func:`detect_layout`.
    camera : path-like or CameraIntrinsics, optional
        Intrinsics (or their Open3D JSON): needed for TUM, optional for Redwood (default the
        folder's ``camera*.json``), not used for BOP (per frame in the dataset).
    odometry : path-like, optional
        TUM only: the trajectory file of the poses the robot believes (Redwood's is
        ``odometry.log`` in the folder, BOP's is in ``scene_mvrec.json``).
    max_dt, max_gap : float, optional
        TUM only, seconds: the colour–depth pairing tolerance and the largest gap poses are
        interpolated across (:func:`mvrec.data.read_tum_sequence`; default 0.02 and 0.1).
    depth_per_m : float, optional
        TUM only: depth PNG units per metre (default TUM's 5000; 1000 for millimetre PNGs).
    models_dir : path-like, optional
        BOP only: a BOP models folder (``models_info.json``, ``obj_OBJID.ply``) read instead of
        the dataset's ``models/``, for a test split unpacked apart from its models
        (:func:`mvrec.data.read_bop_dataset`).  Default: the dataset's ``models/``.

    Raises
    ------
    InputError
        On an unknown layout, a missing ``camera`` for TUM, an option the layout does not take,
        and whatever the layout's reader refuses.
    """
    kind = detect_layout(folder) if layout == "auto" else layout
    if kind not in LAYOUTS:
        raise InputError(f"layout must be 'auto' or one of {list(LAYOUTS)}; got {layout!r}", source="layout")
    if odometry is not None and kind != "tum":
        raise InputError(
            f"an odometry file is read for the TUM layout only; this is a {kind} sequence, whose poses "
            "are in its own files",
            source="odometry",
        )
    tum_only = {"max_dt": max_dt, "max_gap": max_gap, "depth_per_m": depth_per_m}
    for name, value in tum_only.items():
        if value is not None and kind != "tum":
            what, how = (
                ("TUM's depth scale", "whose files fix their depth units")
                if name == "depth_per_m"
                else ("a TUM timing tolerance", "whose frames are paired in its files")
            )
            raise InputError(f"{name} is {what}; this is a {kind} sequence, {how}", source=name)
    if models_dir is not None and kind != "bop":
        raise InputError(
            f"models_dir is a BOP models folder, read for the BOP layout only; this is a {kind} sequence, "
            "which ships no models (give them to run_sequence, e.g. from models_from_folder)",
            source="models_dir",
        )
    if kind == "bop":
        if camera is not None:
            raise InputError("a BOP dataset holds its own intrinsics; do not pass camera", source="camera")
        from mvrec.data import read_bop_dataset

        seq, models = read_bop_dataset(folder, models_dir=models_dir)
        return seq, tuple(m for m in models if not seq.models or m.name in seq.models)
    if kind == "redwood":
        from mvrec.data import read_redwood_sequence

        return read_redwood_sequence(folder, camera=camera), ()
    if camera is None:
        raise InputError(
            "the TUM layout holds no intrinsics; pass camera (a CameraIntrinsics or its Open3D JSON file)",
            source="camera",
        )
    from mvrec.data import read_tum_sequence

    given: dict[str, Any] = {k: v for k, v in tum_only.items() if v is not None}  # else the reader's defaults
    return read_tum_sequence(folder, camera=camera, odometry=odometry, **given), ()


def _aspect_seen_from(o: Any, frames: SequenceABC[Frame], scorer: Frame) -> float | None:
    """A VFH estimate's aspect as ``scorer``'s camera would see it (radians).

    The aspect (the camera's azimuth in the object's frame) is that of the last observer whose
    frame updated the track in the step (``o.observers[-1]``), which with several robots need
    not be the observer a step is scored in.  Turned by the difference of the two cameras'
    bearings around the estimated object position (levelled frame, ``x``–``y``), it is the
    estimate's aspect for ``scorer`` (eq. 1's δ between the two viewpoints): from the poses and
    the estimate only, no ground truth.
    """
    if o.aspect_angle is None or not o.observers or o.observers[-1] == scorer.observer:
        return None if o.aspect_angle is None else float(o.aspect_angle)
    from mvrec.pipelines.featint import camera_pose_of

    source = next((f for f in frames if f.observer == o.observers[-1]), None)
    if source is None:
        return float(o.aspect_angle)
    p = np.asarray(o.T_world_obj)[:2, 3]

    def bearing(f: Frame) -> float:
        c = np.asarray(camera_pose_of(f))[:2, 3] - p
        return math.atan2(float(c[1]), float(c[0]))

    return float(o.aspect_angle) + bearing(scorer) - bearing(source)


def aspect_database(
    models: SequenceABC[Any],
    first: Frame,
    *,
    config: Any = None,
    cache_dir: str | os.PathLike[str] | None = None,
    seed: int = 0,
) -> tuple[Any, Any]:
    """The VFH aspect database of the odometry HMM pipelines, learnt for the camera of ``first``.

    The database views are rendered as the robot will see the objects
    (:func:`mvrec.pipelines.vfh_aspects.learn_aspects`): from the height and tilt of the
    camera above the floor, which are measured on ``first`` (the floor plane, found by
    :func:`mvrec.perception.segmentation.estimate_support_plane`; the mount is fixed, §II-B), with its
    intrinsics, at learn_aspects' fixed 1.5 m from each object (the paper's, §III-A), whatever
    the distance of the objects in the sequence.  The models must stand on their ``z = 0``
    plane with ``z`` up, as the simulator's.

    The plane found is the largest one facing up; a table top that looks larger than the floor
    in view is taken for it.  Then some of the floor shows below it, which a floor never has:
    when at least :data:`~mvrec.perception.segmentation.BELOW_FLOOR_SHARE` of ``first``'s
    depth points within the segmentation's range lie more than
    :data:`~mvrec.perception.segmentation.BELOW_FLOOR_DEPTH` below the plane
    (:func:`~mvrec.perception.segmentation.floor_below`), this warns (where these were
    measured, and what they do not catch, is said there).  The plane is kept: the warning
    changes nothing else.

    Returns
    -------
    (AspectDatabase, SupportPlane)
        The database and the floor in ``first``'s camera, which the recognisers then reuse.

    Raises
    ------
    InputError
        If a model has no mesh (the views are rendered from it), or ``first`` shows no floor.

    Warns
    -----
    NotFloorWarning
        If the plane found on ``first`` has depth points well below it (most likely a table).
    """
    from mvrec.data import ModelDatabase
    from mvrec.errors import Failed
    from mvrec.perception.segmentation import estimate_support_plane, points_from_depth_pixels
    from mvrec.pipelines.odometry_hmm import OdometryHmmConfig
    from mvrec.pipelines.vfh_aspects import learn_aspects

    cfg = OdometryHmmConfig() if config is None else config
    no_mesh = [getattr(m, "name", "?") for m in models if getattr(m, "mesh", None) is None]
    if no_mesh:
        raise InputError(
            f"models without a mesh: {', '.join(no_mesh)}; the odometry HMM pipelines render their views "
            "from meshes (PLY or OBJ with faces); give meshes, or use the featint pipelines, which take clouds",
            source="models",
        )
    if first.depth is None:
        raise InputError(f"the first frame (t={first.t:g} s) has no depth image", source="sequence")
    pts = points_from_depth_pixels(np.asarray(first.depth), first.intrinsics, stride=cfg.pixel_stride)
    plane = estimate_support_plane(pts, up_hint=cfg.up_hint, config=cfg.segmentation, rng=seed)
    if isinstance(plane, Failed):
        raise InputError(
            f"the first frame (t={first.t:g} s) shows no floor ({plane.reason}); the odometry HMM "
            "pipelines measure the camera's height and tilt on it, to learn the views as the robot sees "
            "them: start the sequence with a frame that shows the floor",
            source="sequence",
        )
    _warn_if_not_floor(first, pts, plane, max_range=cfg.segmentation.max_range)
    db = learn_aspects(
        list(models),
        camera_height=plane.camera_height,
        camera_tilt=_camera_tilt(plane),
        intrinsics=first.intrinsics,
        segmentation=cfg.segmentation,
        pixel_stride=cfg.pixel_stride,
        database=ModelDatabase(models=tuple(models), cache_dir=None if cache_dir is None else str(cache_dir)),
        rng=seed,
        skip_unlearnable=True,  # listed in the output, as featint's models without keypoints
    )
    return db, plane


def _warn_if_not_floor(first: Frame, points: FloatArray, plane: Any, *, max_range: float) -> None:
    """:class:`NotFloorWarning` if ``first``'s ``points`` show a floor below ``plane`` (:func:`aspect_database`)."""
    warning = not_floor_warning(
        f"the plane taken for the floor on the first frame (t={first.t:g} s)",
        points,
        plane,
        max_range=max_range,
        then=". The odometry HMM pipelines are for objects standing on the floor, and their views are "
        "rendered from the camera's height above this plane; start the sequence with a frame in which the "
        "floor is the largest flat surface in view, or, for objects on a table, use the featint pipelines",
    )
    if warning is not None:
        warnings.warn(warning, stacklevel=3)


def _camera_tilt(plane: Any) -> float:
    """Radians the optical axis points down from level, given the floor in the camera frame."""
    return -math.asin(float(np.clip(plane.normal[2], -1.0, 1.0)))


def levelling(first: Frame, plane: Any) -> FloatArray:
    """The rotation (4 × 4) that turns the floor's up, in the pose frame, to that frame's ``+z``.

    The odometry HMM (its tracks, eq. 1's motion around an object, the objects' yaw) works in
    the horizontal plane of its pose frame, ``x``–``y``, ``z`` up: a robot's odometry frame.
    Recorded sequences often have other frames: Open3D's trajectories, and visual odometry's,
    start from the first camera, whose ``y`` points down; a motion-capture frame (TUM's ground
    truth) has its own.  The floor's normal measured in ``first``'s camera
    (``plane``), turned into the pose frame by ``first``'s pose, gives that frame's up; the
    smallest rotation taking it to ``+z`` (SciPy's ``Rotation.align_vectors``) levels every
    pose without changing the robot's path.  The identity, to rounding, for a level frame.
    """
    from scipy.spatial.transform import Rotation

    from mvrec.pipelines.featint import camera_pose_of

    up = np.asarray(camera_pose_of(first))[:3, :3] @ np.asarray(plane.normal, dtype=np.float64)
    rot, _ = Rotation.align_vectors([[0.0, 0.0, 1.0]], [up / np.linalg.norm(up)])
    T = np.eye(4)
    T[:3, :3] = rot.as_matrix()
    return T


def _levelled(frame: Frame, level: FloatArray) -> Frame:
    """``frame`` with its poses premultiplied by ``level``."""
    from dataclasses import replace

    return replace(
        frame,
        T_odom_cam=None if frame.T_odom_cam is None else level @ np.asarray(frame.T_odom_cam),
        T_world_cam=None if frame.T_world_cam is None else level @ np.asarray(frame.T_world_cam),
    )


def first_frames(sequence: Sequence, n: int) -> Sequence:
    """The first ``n`` frames of ``sequence`` (in time order), with their ground truth.

    For a quick run on a long recording: frames are counted over all observers, as
    :attr:`Sequence.frames` lists them, and the events kept are those up to the last frame
    kept.  A sequence of ``n`` frames or fewer is returned as it is.

    Raises
    ------
    InputError
        If ``n`` is not an integer ≥ 1.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise InputError(f"n must be an integer ≥ 1 (frames to keep); got {n!r}", source="n")
    if len(sequence) <= n:
        return sequence
    frames = sequence.frames[:n]
    last_t = frames[-1].t
    return dataclasses.replace(
        sequence,
        frames=frames,
        ground_truth=None if sequence.ground_truth is None else sequence.ground_truth[:n],
        events=tuple(e for e in sequence.events if e.t <= last_t),
    )


def _has_depth(frame: Frame) -> bool:
    """Whether the frame has a depth image with a pixel > 0."""
    return frame.depth is not None and bool(np.any(np.asarray(frame.depth) > 0))


SCORINGS = ("pose", "aspect")
"""How :func:`evaluate_recognizer` scores: ``"pose"`` as the featint pipelines (6-DoF poses),
``"aspect"`` as the VFH pipelines (model origins and aspects)."""
POSE_ROT_DEG = V4R_ROT_DEG
"""Largest rotation error of a true positive counted in ``pose_recall`` (degrees, modulo the
model's symmetries): V4R's recognition-rate threshold (:data:`mvrec.eval.featint.V4R_ROT_DEG`,
30°), defined from it so that the two cannot drift apart."""


def _pooled_truth(
    frames: SequenceABC[Frame], truth: SequenceABC[FrameGroundTruth], frame_index: dict[int, int]
) -> FrameGroundTruth:
    """The ground truth of one step, in its first frame's camera, over all its observers.

    A team of robots recognises what any of them sees: an object counts (to be found, or
    missed) when it is visible enough in *any* frame of the step, so each object's visible
    fraction is the largest the step's frames give it.  Poses stay the first frame's (the
    estimates are scored in that camera).  An object that only another frame's ground truth
    lists joins with its pose carried over by the true poses (its ``T_world_obj`` and the first
    frame's ``T_world_cam``); without those it cannot be placed and is left out.
    """
    first = truth[frame_index[id(frames[0])]]
    if len(frames) == 1:
        return first
    best: dict[int, ObjectGroundTruth] = {}
    for f in frames[1:]:
        for g in truth[frame_index[id(f)]].objects:
            if g.instance_id not in best or g.visible_fraction > best[g.instance_id].visible_fraction:
                best[g.instance_id] = g
    objects = [
        dataclasses.replace(g, visible_fraction=max(g.visible_fraction, best[g.instance_id].visible_fraction))
        if g.instance_id in best
        else g
        for g in first.objects
    ]
    listed = {g.instance_id for g in first.objects}
    T_world_cam = frames[0].T_world_cam
    for iid, g in best.items():
        if iid in listed or g.T_world_obj is None or T_world_cam is None:
            continue
        T_cam_obj = invert(np.asarray(T_world_cam)) @ np.asarray(g.T_world_obj)
        objects.append(dataclasses.replace(g, T_cam_obj=T_cam_obj, px_count_all=0, px_count_visib=0))
    return dataclasses.replace(first, objects=tuple(objects))


def _step_truths(
    steps: SequenceABC[tuple[float, tuple[Frame, ...]]],
    truth: SequenceABC[FrameGroundTruth] | None,
    frame_index: dict[int, int],
) -> list[FrameGroundTruth] | None:
    """Each step's ground truth over its observers (:func:`_pooled_truth`), once for every
    recogniser scored on the steps; None without ground truth."""
    return None if truth is None else [_pooled_truth(frames, truth, frame_index) for _, frames in steps]


def _pose_share(score: Any) -> float | None:
    """Of the objects to find in one step, the share found with a rotation error ≤ :data:`POSE_ROT_DEG`."""
    if not score.counted:
        return None
    return sum(1 for r in score.rot_err_deg if r <= POSE_ROT_DEG) / len(score.counted)


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Bop19Output:
    """Where :func:`run_sequence` writes pipelines' estimates as BOP19 results CSVs, and the ids
    BOP names them by (:func:`bop19_output` builds one for a BOP dataset).

    Attributes
    ----------
    paths : mapping of str to path-like
        Pipeline name → CSV file (BOP names it ``METHOD_DATASET-SPLIT.csv``); each pipeline
        named must be one the run runs, and may be only some of them.
    image_ids : sequence of (int, int)
        ``(scene_id, im_id)`` of each frame of the sequence, in the order of
        :attr:`Sequence.frames` (:func:`mvrec.data.bop.bop_image_ids`).
    obj_ids : mapping of str to int
        Model name → BOP obj_id, for every database model
        (:func:`mvrec.data.bop.read_bop_obj_ids`).
    """

    paths: Mapping[str, str | os.PathLike[str]]
    image_ids: SequenceABC[tuple[int, int]]
    obj_ids: Mapping[str, int]


def bop19_output(
    folder: str | os.PathLike[str],
    sequence: Sequence,
    paths: Mapping[str, str | os.PathLike[str]],
    *,
    split: str = "test",
    models_dir: str | os.PathLike[str] | None = None,
) -> Bop19Output:
    """The :class:`Bop19Output` of a sequence read from the BOP dataset ``folder``.

    Parameters
    ----------
    folder : path-like
        The BOP dataset (:func:`read_sequence` read ``sequence`` from it, split ``split``).
    sequence : Sequence
        Its frames, or the first of them (:func:`first_frames`): each frame's BOP ids are read
        from the dataset's files (:func:`mvrec.data.bop.bop_image_ids`), not from its position.
    paths : mapping of str to path-like
        Pipeline name → CSV file.
    split : str, default "test"
    models_dir : path-like, optional
        The dataset's BOP models folder, where its obj_ids are named
        (:func:`mvrec.data.bop.read_bop_obj_ids`); default ``folder/models``.

    Raises
    ------
    InputError
        As :func:`~mvrec.data.bop.bop_image_ids` and :func:`~mvrec.data.bop.read_bop_obj_ids`.
    """
    from mvrec.data.bop import bop_image_ids, read_bop_obj_ids

    mdir = Path(folder) / "models" if models_dir is None else Path(models_dir)
    return Bop19Output(
        paths=dict(paths),
        image_ids=bop_image_ids(folder, sequence.frames, split=split),
        obj_ids=read_bop_obj_ids(mdir),
    )


def _check_bop(
    bop: Bop19Output, names: SequenceABC[str], sequence: Sequence, models: Collection[str]
) -> None:
    """Refuse, before any work, a :class:`Bop19Output` the run could not write."""
    if not isinstance(bop, Bop19Output):
        raise InputError(
            f"must be a Bop19Output (bop19_output builds one); got {type(bop).__name__}", source="bop_csv"
        )
    unknown = sorted(set(bop.paths) - set(names))
    if unknown:
        raise InputError(
            f"names pipelines the run does not run ({', '.join(unknown)}); it runs {', '.join(names)}",
            source="bop_csv",
        )
    if len(bop.image_ids) != len(sequence.frames):
        raise InputError(
            f"has {len(bop.image_ids)} image ids for the {len(sequence.frames)} frames; give one (scene_id, "
            "im_id) per frame, in the sequence's order (bop19_output reads them)",
            source="bop_csv",
        )
    no_id = [m for m in models if m not in bop.obj_ids]
    if no_id:
        raise InputError(
            f"models {', '.join(no_id)} have no BOP obj_id (the dataset's models are "
            f"{', '.join(bop.obj_ids) or 'none'}); a BOP19 row names its object by the dataset's obj_id: "
            "name the models as the dataset's",
            source="bop_csv",
        )


def _bop_rows(
    frames: SequenceABC[Frame],
    listed: SequenceABC[dict[str, Any]],
    seconds: float,
    bop: Bop19Output,
    frame_index: dict[int, int],
) -> list[Any]:
    """BOP19 rows of one step: every estimate in each of its frames, in that frame's camera.

    ``listed`` holds the step's estimates as :func:`run_sequence` reports them (``pose`` in the
    sequence's pose frame), so ``T_cam_obj = inv(camera_pose_of(frame)) · pose`` in every frame
    of the step (each observer's image gets the whole step's estimates); score = confidence,
    time = the step's seconds, the same for each of its images.
    """
    from mvrec.data.bop import BopResult
    from mvrec.pipelines.featint import camera_pose_of

    rows = []
    for f in frames:
        scene_id, im_id = bop.image_ids[frame_index[id(f)]]
        T_cam_world = invert(np.asarray(camera_pose_of(f), dtype=np.float64))
        for o in listed:
            rows.append(
                BopResult(
                    scene_id=scene_id,
                    im_id=im_id,
                    obj_id=bop.obj_ids[o["model"]],
                    score=o["confidence"],
                    T_cam_obj=T_cam_world @ np.asarray(o["pose"], dtype=np.float64),
                    time=seconds,
                )
            )
    return rows


def _step_and_score(
    rec: Any,
    steps: SequenceABC[tuple[float, tuple[Frame, ...]]],
    seen_steps: SequenceABC[tuple[float, tuple[Frame, ...]]],
    *,
    scoring: str,
    truth: SequenceABC[FrameGroundTruth] | None,
    frame_index: dict[int, int],
    models: dict[str, Any],
    centroids: dict[str, FloatArray],
    pose_back: FloatArray | None = None,
    tick: Callable[[], None] | None = None,
    bop: tuple[Bop19Output, list[Any]] | None = None,
) -> dict[str, Any]:
    """Step ``rec`` over ``seen_steps`` (``steps`` as the recogniser sees them) and score each
    step against ``truth``, one pooled ground truth per step (:func:`_step_truths`,
    :func:`evaluate_recognizer`); ``pose_back`` takes the poses back
    from the frame the recogniser ran in (the VFH pipelines' levelled one).  ``bop``: the BOP
    ids and the list to which each step's BOP19 rows are added (:func:`_bop_rows`)."""
    from mvrec.eval.odometry import oriented_share, score_aspect_frame
    from mvrec.pipelines.featint import camera_pose_of

    aspect = scoring == "aspect"
    t1 = time.perf_counter()
    out_steps = []
    scores = []
    shares = []
    for k, ((t, frames), (_, seen)) in enumerate(zip(steps, seen_steps, strict=True)):
        t_step = time.perf_counter()
        est = rec.step(seen)
        step_seconds = time.perf_counter() - t_step
        objects = [o for o in est.objects if o.T_world_obj is not None]
        listed = []
        for o in objects:
            T_obj = np.asarray(o.T_world_obj, dtype=np.float64)
            row: dict[str, Any] = {
                "model": o.model,
                "track_id": int(o.track_id),
                "pose": (T_obj if pose_back is None else pose_back @ T_obj).tolist(),
                "confidence": float(o.confidence),
            }
            if aspect:
                row["aspect_deg"] = None if o.aspect_angle is None else math.degrees(o.aspect_angle)
            listed.append(row)
        out_steps.append({"t": float(t), "objects": listed, "notes": list(est.notes)})
        if bop is not None:
            bop[1].extend(_bop_rows(frames, listed, step_seconds, bop[0], frame_index))
        if truth is not None:  # in the first observer's camera, over every observer's view
            gt = truth[k]
            T = camera_pose_of(seen[0])
            if aspect:
                dets = [
                    (m, T_cam, _aspect_seen_from(o, seen, seen[0]))
                    for (m, T_cam, _), o in zip(camera_detections(est, T), objects, strict=True)
                ]
                s = score_aspect_frame(dets, gt, models)
                share = oriented_share(s)
            else:
                s = score_frame(
                    [(m, T_cam) for m, T_cam, _ in camera_detections(est, T)], gt, centroids, models=models
                )
                share = _pose_share(s)
            if share is not None:
                shares.append(share)
            scores.append(s)
            out_steps[-1].update(tp=s.tp, fp=s.fp, fn=s.fn)
        if tick is not None:
            tick()
    check_seen = getattr(rec, "check_depth_seen", None)
    if callable(check_seen):
        check_seen()  # a whole sequence without depth is a scale mistake, not dropouts
    score = summarise(scores) if scores else None
    if score is not None:
        score["orientation_recall" if aspect else "pose_recall"] = float(np.mean(shares)) if shares else None
    return {"steps": out_steps, "score": score, "seconds": time.perf_counter() - t1}


def evaluate_recognizer(
    recognizer: Recognizer,
    sequence: Sequence,
    models: SequenceABC[Any],
    *,
    scoring: str = "pose",
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Step any :class:`~mvrec.data.Recognizer` over a sequence and score it as ``mvrec run
    --compare`` scores mvrec's pipelines.

    For a recogniser of one's own, compared on the same sequence and with the same scorer as
    the built-in ones (:func:`run_sequence`, whose ``runs[name]`` this returns in the same
    format).  The recogniser is stepped from its current state: give a fresh one, or call its
    ``reset()``.  Its ``ObjectEstimate.T_world_obj`` must be in the frames' pose frame, the
    odometry's when frames carry ``T_odom_cam`` (:func:`mvrec.pipelines.featint.camera_pose_of`;
    docs/DESIGN.md §3): each step's estimates are taken into the first frame's camera with that
    pose, and scored there.

    Parameters
    ----------
    recognizer : Recognizer
        Anything with ``step(frames) -> SceneEstimate`` and ``reset()``.
    sequence : Sequence
        The frames (grouped into steps by time, :meth:`~mvrec.data.Sequence.steps`) and, for a
        score, their ground truth.
    models : sequence of ObjectModel
        The database models the recogniser names (their centroids place a pose, their
        symmetries take part in the rotation errors); ground-truth objects of other models
        are not counted.
    scoring : {"pose", "aspect"}, default "pose"
        ``"pose"``: a true positive is an estimate whose model centroid lies within 3 cm of an
        unpaired true object of its model (:func:`mvrec.eval.featint.score_frame`, the featint
        bench's); ``score["pose_recall"]`` is the mean per step of the share of the objects to
        find that were found with a rotation error ≤ :data:`POSE_ROT_DEG` (30°).  ``"aspect"``:
        model origins paired within 0.5 m, the right model (:func:`mvrec.eval.odometry.score_aspect_frame`,
        the VFH pipelines'); ``score["orientation_recall"]`` the share found with the aspect
        within 22.5° (:func:`mvrec.eval.odometry.oriented_share`).
    progress : callable(done, total), optional
        After each step.

    Returns
    -------
    dict
        ``{"steps": [{"t", "objects": [{"model", "track_id", "pose", "confidence"[, "aspect_deg"]}],
        "notes"[, "tp", "fp", "fn"]}], "score", "seconds"}``; ``score`` is None without ground truth
        naming a model of ``models``, else :func:`mvrec.eval.featint.summarise` of the steps
        (precision, recall, f-score: means over steps; totals) with ``pose_recall`` or
        ``orientation_recall``.  With several observers, a step is scored in its first frame's
        camera, and an object counts when it is visible enough in any of the step's frames.

    Raises
    ------
    InputError
        For a ``recognizer`` without ``step``/``reset``, an unknown ``scoring``, no models or
        an empty sequence.

    Examples
    --------
    >>> from mvrec.eval.run_sequence import evaluate_recognizer          # doctest: +SKIP
    >>> run = evaluate_recognizer(MyRecognizer(), sequence, models)      # doctest: +SKIP
    >>> run["score"]["f_score"], run["score"]["pose_recall"]             # doctest: +SKIP
    """
    if not isinstance(recognizer, Recognizer):
        raise InputError(
            f"must have step(frames) -> SceneEstimate and reset() (mvrec.data.Recognizer); got "
            f"{type(recognizer).__name__}",
            source="recognizer",
        )
    if scoring not in SCORINGS:
        raise InputError(f"must be one of {list(SCORINGS)}; got {scoring!r}", source="scoring")
    if not models:
        raise InputError("no models: give the models the recogniser names", source="models")
    if not len(sequence):
        raise InputError("the sequence has no frame", source="sequence")
    by_name = {m.name: m for m in models}
    steps = list(sequence.steps())
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, len(steps))

    frame_index = {id(f): i for i, f in enumerate(sequence.frames)}
    return _step_and_score(
        recognizer,
        steps,
        steps,
        scoring=scoring,
        truth=_step_truths(steps, _truth_of_database(sequence, by_name), frame_index),
        frame_index=frame_index,
        models=by_name,
        centroids={name: model_centroid(m) for name, m in by_name.items()},
        tick=tick,
    )


def run_sequence(
    sequence: Sequence,
    models: SequenceABC[Any],
    *,
    pipelines: SequenceABC[str] = ("featint",),
    cache_dir: str | os.PathLike[str] | None = None,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    bop_csv: Bop19Output | None = None,
) -> dict[str, Any]:
    """Run pipelines over a sequence, step by step, and score them if it has ground truth.

    Parameters
    ----------
    sequence : Sequence
        Frames with depth (and, for every pipeline but ``single_view``, a camera pose: the
        odometry's, else the true one).
    models : sequence of ObjectModel or CloudModel
        The database, metres.  The VFH pipelines need meshes standing on ``z = 0``, ``z`` up
        (:func:`aspect_database`).
    pipelines : sequence of :data:`PIPELINES`, default ("featint",)
        Run one after the other, each family's database trained once (so ``("featint",
        "single_view")`` compares the multi-view pipeline with its single-view baseline on the
        user's data, and ``("odometry_hmm", "single_view_vfh")`` the HMM with its baseline).
    cache_dir : path-like, optional
        Descriptor cache of the databases (trained once per model content and settings).
    seed : int, default 0
        RANSAC's seed.
    progress : callable(done, total), optional
        After each database and after each step of each pipeline.
    bop_csv : Bop19Output, optional
        Also write the estimates of the pipelines it names as BOP19 results CSVs
        (:func:`mvrec.data.bop.write_bop19_csv`; :func:`bop19_output` gives the ids of a BOP
        dataset's sequence): one row per image and estimate of the step, the pose in that
        image's camera (``inv(camera_pose_of(frame)) · pose``, so with several observers each
        image holds the whole step's estimates), score = confidence, time = the seconds of the
        pipeline's step (without the database and the scoring; the same for each image of a
        step).  Each file is written when its pipeline's run ends.  Checked before any work.

    Returns
    -------
    dict
        ``{"database": {"models", "no_keypoints"}, "aspect_database": {"models", "left_out", "views",
        "camera_height", "camera_tilt_deg", "frame_tilt_deg"}, "runs": {pipeline: {"steps": [{"t", "objects":
        [{"model", "track_id", "pose", "confidence", "aspect_deg"}], "notes"}], "score",
        "seconds"}}, "seconds_database"}`` (a database's key only when one of its pipelines ran;
        ``aspect_deg`` only for the VFH pipelines: the camera's azimuth in the object's frame,
        degrees in (−180, 180], for both).  ``pose`` is the 4 × 4 model-to-world transform,
        row-major, metres, in the sequence's own pose frame: its odometry's, else its true
        poses' (:func:`mvrec.pipelines.featint.camera_pose_of`; the camera's in a frame without
        either, which only ``single_view`` takes).  The VFH pipelines run in that frame levelled
        by the floor (:func:`levelling`) and their poses are given back in it, so ``pose`` is
        not their ``ObjectEstimate.T_world_obj``; their translation is the model origin
        inferred from the aspect's training-cluster centroid (:mod:`mvrec.pipelines.odometry_hmm`).
        ``score`` is None without ground truth, else:
        featint pipelines as the featint bench scores (:func:`mvrec.eval.featint.summarise` of
        :func:`~mvrec.eval.featint.score_frame` per step: a TP within 3 cm of a true object of its
        model, objects ≤ 95 % occluded count); VFH pipelines by
        :func:`mvrec.eval.odometry.score_aspect_frame` (model origins paired within 0.5 m, the
        right model),
        with ``orientation_recall``, the mean per step of
        :func:`mvrec.eval.odometry.oriented_share`; both with the per-step ``tp``, ``fp``, ``fn``.

        This is ``mvrec run --json``'s format, not :meth:`mvrec.data.SceneEstimate.to_dict`'s
        (``T_world_obj``, ``aspect_angle_deg``): :meth:`~mvrec.data.SceneEstimate.from_dict`
        does not read a step.  For :class:`~mvrec.data.SceneEstimate` s, step a recognizer
        instead: ``rec = make_recognizer(name, build_database(models))`` then
        ``[rec.step(frames) for _, frames in sequence.steps()]``
        (:mod:`mvrec.pipelines.featint`) gives the featint pipelines' estimates, whose
        ``T_world_obj`` are the poses here.
    """
    from mvrec.pipelines.featint import build_database, make_recognizer
    from mvrec.pipelines.odometry_hmm import OdometryHmmRecognizer, SingleViewVfhRecognizer

    names = list(pipelines)
    bad = [n for n in names if n not in PIPELINES]
    if bad or not names or len(set(names)) != len(names):
        raise InputError(
            f"pipelines must be distinct names among {list(PIPELINES)}; got {names!r}", source="pipelines"
        )
    if not models:
        raise InputError(
            "no models: give the database models (a folder of meshes or clouds)", source="models"
        )
    if not len(sequence):
        raise InputError("the sequence has no frame", source="sequence")
    if bop_csv is not None:
        _check_bop(bop_csv, names, sequence, [m.name for m in models])
    steps = list(sequence.steps())
    if sequence.frames and not any(_has_depth(f) for f in sequence.frames):  # before any database
        check_depth_seen(0, len(sequence.frames), pipeline=", ".join(names))
    families = [f for f in (FEATINT_PIPELINES, VFH_PIPELINES) if any(n in f for n in names)]
    total = len(families) + len(names) * len(steps)
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)

    t0 = time.perf_counter()
    out: dict[str, Any] = {}
    featint_db: Any = None
    aspects: Any = None
    plane: Any = None
    level = level_inv = np.eye(4)
    level_steps = steps
    if FEATINT_PIPELINES in families:
        featint_db = build_database(list(models), cache_dir=None if cache_dir is None else str(cache_dir))
        tick()
        if not featint_db.names:
            raise InputError(
                f"no model has keypoints ({', '.join(featint_db.summary.no_keypoints)}); they cannot be "
                "recognised",
                source="models",
            )
        out["database"] = {
            "models": list(featint_db.names),
            "no_keypoints": list(featint_db.summary.no_keypoints),
        }
    if VFH_PIPELINES in families:
        no_pose = [f for f in sequence.frames if f.T_odom_cam is None and f.T_world_cam is None]
        if no_pose:  # before the database is rendered; levelling needs the first frame's pose too
            raise InputError(
                f"{len(no_pose)} of {len(sequence)} frames have no camera pose (the first at "
                f"t={no_pose[0].t:g} s); the odometry HMM pipelines need the robot's pose in every frame",
                source="sequence",
            )
        # the floor is measured on the first frame with depth (a blank first frame is a dropout)
        floor_frame = next((f for f in sequence.frames if _has_depth(f)), sequence.frames[0])
        aspects, plane = aspect_database(models, floor_frame, cache_dir=cache_dir, seed=seed)
        tick()
        level = levelling(floor_frame, plane)
        out["aspect_database"] = {
            "models": list(aspects.names),
            "left_out": [name for name, _ in aspects.left_out],
            "views": len(aspects),
            "camera_height": plane.camera_height,
            "camera_tilt_deg": math.degrees(_camera_tilt(plane)),
            # level takes the frame's up to +z, so up · z is level[2, 2]
            "frame_tilt_deg": math.degrees(math.acos(float(np.clip(level[2, 2], -1.0, 1.0)))),
        }
        level_inv = invert(level)
        level_steps = [(t, tuple(_levelled(f, level) for f in frames)) for t, frames in steps]
    by_name = {m.name: m for m in models}
    truth = _truth_of_database(sequence, by_name)
    frame_index = {id(f): i for i, f in enumerate(sequence.frames)}
    if sequence.ground_truth is not None and truth is None:
        gt_names = sorted({g.model for gt in sequence.ground_truth for g in gt.objects})
        out["score_note"] = (
            f"not scored: the ground truth names {', '.join(gt_names) or 'no object'}, the database "
            f"{', '.join(sorted(by_name))}; no model name is in both (models are named by file stem)"
        )
    t_db = time.perf_counter() - t0
    runs: dict[str, Any] = {}
    step_truths = _step_truths(steps, truth, frame_index)
    centroids = {name: model_centroid(m) for name, m in by_name.items()}
    for name in names:
        vfh = name in VFH_PIPELINES
        rec: Any
        if vfh:
            cls = OdometryHmmRecognizer if name == "odometry_hmm" else SingleViewVfhRecognizer
            # the floor measured for the database is the floor frame's observer's; every other
            # observer measures its own on its first frame (§II-B: each robot has its own mount).
            # Given to all, it put robot2 of the floor scenario (1.1 m high, robot1 0.7 m) 0.4 m
            # under the floor it saw: no cluster, so robot2 added nothing.
            rec = cls(aspects, plane={floor_frame.observer: plane}, rng=seed)
        else:
            rec = make_recognizer(name, featint_db, rng=seed)
        rows: list[Any] = []
        csv_path = None if bop_csv is None else bop_csv.paths.get(name)
        runs[name] = _step_and_score(
            rec,
            steps,
            level_steps if vfh else steps,
            scoring="aspect" if vfh else "pose",
            truth=step_truths,
            frame_index=frame_index,
            models=by_name,
            centroids=centroids,
            pose_back=level_inv if vfh else None,
            tick=tick,
            bop=None if bop_csv is None or csv_path is None else (bop_csv, rows),
        )
        if csv_path is not None:
            from mvrec.data.bop import write_bop19_csv

            write_bop19_csv(csv_path, rows)
    return {**out, "runs": runs, "seconds_database": t_db}
