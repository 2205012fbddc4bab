"""Segmentation of an RGB-D cloud into object clusters above a support plane (odometry HMM paper, §II-B).

The paper follows Caron et al.: the floor plane is estimated *once* (the camera's height and
tilt on the robot are fixed, so the plane is constant in the camera frame) and reused for every
frame; planes orthogonal to it are removed as walls; what remains above the floor and within
3 m of the camera is split into Euclidean clusters with size limits.

* :func:`estimate_support_plane` — RANSAC (:func:`mvrec.geometry.plane_ransac`, seeded, not
  Open3D's ``segment_plane``, which does not repeat its results) on a voxel-down-sampled
  cloud, keeping the largest plane below the camera whose normal, on the camera's side, is
  within ``max_tilt`` of an "up" hint (so neither a wall seen head-on nor a ceiling is taken
  for the floor), then a least-squares refit on its inliers.
* :func:`estimate_table_plane` — the *highest* large plane facing up, searched again above
  each plane found: the table top with the floor in view (the temporal-integration pipelines'
  support plane, :mod:`mvrec.pipelines.featint`).
* :func:`segment_clusters` — removes the plane's points, everything beyond ``max_range`` and
  everything higher than ``max_height`` above the plane; clusters the rest by connected
  components of an occupancy grid; removes walls — planes orthogonal to the support whose
  inliers span more than ``wall_min_extent`` — from the components large enough to hold one
  (RANSAC on those only, so a frame without big structures pays nothing) and re-clusters what
  is left of them; applies the size limits; estimates normals (Open3D) oriented towards the
  camera.

Clustering: measured on the eight real mOSD scenes (the voxels above the table, 700–5,700 at
1 cm, 2026-12-12, 2 shared cores): connected components of the voxel grid (scipy.ndimage.label
on the bounding grid) took 1.1–14 ms per scene; Open3D ``cluster_dbscan`` (eps = 1.75 voxels,
min_points = 1, the same single-linkage Euclidean clusters) took 1.8–27 ms, slower on 7 of 8.
The grid is used.  With 6-neighbourhood (face-sharing voxels, tolerance 1 voxel) touching
objects are merged less often than with 26 (corner-sharing, √3 voxels): mean per-object IoU on
mOSD 0.61 versus 0.48 at 1 cm, 0.65 for both at 5 mm (``tests/perception/test_segmentation.py``).
Objects that touch (stacked boxes) stay one cluster: that is Euclidean clustering.  The
default stays 26: with 6, a surface oblique to the grid and sampled little more densely than
the voxels falls apart into many clusters (a 4 mm-sampled wall gave 23 pieces at 1 cm).

Table top or floor.  :func:`segment_clusters` works above either plane, but
:func:`estimate_support_plane` keeps the *largest* plane facing up, and that is the floor
whenever much of the floor is in view: on the simulator's tabletop scenes it is the floor, not
the table (every first frame of tabletop_static and tabletop_dynamic, seeds 0–5; see
:data:`BELOW_FLOOR_SHARE`).  It gives the table only when the table fills the view (the mOSD
scenes).  For a table top with the floor in view use :func:`estimate_table_plane`, the highest
large plane facing up; :func:`floor_below` tells whether a plane has the floor below it.

References
----------
An Odometry-Based Approach for Indoor Object Viewpoint Recognition,
``papers/odometry_viewpoint_recognition_hmm``, §II-B and Fig. 3 (3 m threshold); DESIGN §4.3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import (
    as_rng,
    check_array,
    check_count,
    check_finite,
    check_positive,
    check_transform,
    is_count,
    readonly,
)
from mvrec._typing import FloatArray, IntArray, Points3D
from mvrec.errors import Failed, InputError
from mvrec.geometry import (
    CameraIntrinsics,
    estimate_normals,
    plane_basis,
    plane_ransac,
    transform_points,
    voxel_downsample,
)

__all__ = [
    "BELOW_FLOOR_DEPTH",
    "BELOW_FLOOR_SHARE",
    "Cluster",
    "NotFloorWarning",
    "SegmentationConfig",
    "SupportPlane",
    "estimate_support_plane",
    "estimate_table_plane",
    "floor_below",
    "not_floor_warning",
    "points_from_depth_pixels",
    "segment_clusters",
]

BELOW_FLOOR_DEPTH = 0.2
"""Metres below a plane taken for the floor from which a depth point shows it is not the floor.

Twice the deepest point measured below a real floor (0.094 m, Open3D's TUM frame, within
3 m; see :data:`BELOW_FLOOR_SHARE`), and below the lowest table top measured (the
simulator's coffee tables: 0.34 m).
"""

BELOW_FLOOR_SHARE = 0.01
"""Share of a frame's depth points (within the segmentation's 3 m) more than
:data:`BELOW_FLOOR_DEPTH` below the plane taken for the floor from which that plane is most
likely not the floor (:func:`floor_below`, :class:`NotFloorWarning`): 1 %, some 770 points of
a 640 × 480 frame at the odometry HMM's pixel stride 2.

Measured 2026-12-25 on the first frame with depth, at the odometry HMM's settings
(:class:`~mvrec.pipelines.odometry_hmm.OdometryHmmConfig`, the plane of
:func:`estimate_support_plane`), as :meth:`SupportPlane.share_below`:

* the floors: the simulator's floor (both robots), floor_multi and floor_circle, and its
  tabletop_static, tabletop_dynamic, office_easy, office_hard and cooperative, seeds 0–5,
  every observer's first frame (54 frames; in all of them the plane found is the floor, at
  z = 0.000 ± 0.004 m in the world): no point more than 0.027 m below it.  Real floors
  (PCL's grabber frames and three pairwise room views, Open3D's TUM, SUN and NYU frames,
  three frames of its Redwood living room): no point more than 0.094 m below; 0 % beyond
  0.1 m in every one of these 64 frames;
* table tops taken for the floor: a simulated 1.6 m table (top 1.02 m high) seen from
  0.45–0.7 m above it, five 320 × 240 views: 0, 0.3, 1.7, 4.0 and 7.7 % (the floor, 1.02 m
  under it); the simulator's coffee tables (0.34–0.53 m high), had the plane been theirs:
  48–82 % (tabletop_static seeds 0–15); PCL's stereo mug scene, whose plane is a far surface
  whose normal is 122° from up: 2.1 %.

So the share separates where the floor is in view: 0 on every floor, ≥ 1.7 % on three of the
four table views that show some floor (0.3 % on the fourth, not caught).  A table that fills
the view is not told from a floor (mOSD's eight real table tops: 0 %; a table hiding the
floor looks like one in a single frame).  Not used, for they
overlap: the plane's area in view (5 cm cells; floors 0.80–4.78 m², tables 0.30–1.11 m²),
its share of the frame's points (floors 0.10–1.00, tables 0.41–1.00), the camera's height
above it (floors 0.44–1.73 m, tables 0.45–0.70 m), and its height in the pose frame (0 in
the simulator's z-up world, but a recording's frame has an origin of its own: Redwood's
puts this floor at −0.29 m, its z 88° from up).
"""


class NotFloorWarning(UserWarning):
    """The plane taken for the floor on a first frame has depth points well below it.

    Nothing lies below a floor; a table top has the floor below it.  The plane is most likely
    a table top (or a shelf) (:func:`floor_below`, :data:`BELOW_FLOOR_SHARE`).  Warned by
    :func:`mvrec.eval.run_sequence.aspect_database` (the views would be rendered from the
    camera's height above that plane) and by
    :class:`~mvrec.pipelines.odometry_hmm.OdometryHmmRecognizer`, once for each floor plane it
    estimates (what it segments then stands on the table).  The run goes on with that plane:
    a robot on a platform or at a step down sees a lower floor too.
    ``warnings.simplefilter("error", NotFloorWarning)`` makes such a first frame stop the run.
    """


@dataclass(frozen=True, slots=True, kw_only=True)
class SegmentationConfig:
    """Parameters of :func:`segment_clusters` (and of :func:`estimate_support_plane`).

    Attributes
    ----------
    voxel_size : float, default 0.01
        Edge of the voxels the cloud is down-sampled to and clustered on (metres).  The paper
        does not give one; 1 cm keeps a 0.3 m object at ~1,000 points.
    plane_distance : float, default 0.015
        Points closer than this to the support plane belong to it (metres); also the RANSAC
        inlier threshold.  About three times the Kinect depth noise at 1.5 m (DESIGN §5).
    max_range : float, default 3.0
        Points farther than this from the camera are ignored (metres; paper Fig. 3: "the
        ignored white ones exceed the three metres threshold").
    max_height : float, default 2.0
        Points higher than this above the plane are ignored (metres); nothing in the database
        is taller.
    min_points, max_points : int, default 50, 20000
        Size limits of a cluster, in voxels (down-sampled points).
    min_extent, max_extent : float, default 0.03, 2.0
        Limits of a cluster's largest bounding-box side (metres).
    wall_min_extent : float, default 1.5
        A plane orthogonal to the support (normal within ``wall_angle`` of horizontal) whose
        inliers span more than this (metres) is a wall and is removed (§II-B).  Larger than any
        database object, so the flat back of a monitor is not taken for a wall.
    wall_angle : float, default 0.17
        Tolerance on orthogonality to the support plane (radians, 10°).
    max_walls : int, default 4
        At most this many wall planes are removed per frame.
    ransac_iterations : int, default 500
        Candidate planes per RANSAC (:func:`mvrec.geometry.plane_ransac`; Open3D's default: 100).
    max_tilt : float, default 1.05
        The support plane's normal, on the side facing the camera, must be within this angle
        of the up hint (radians, 60°; at most π/2, beyond which planes above the camera would
        pass): the plane lies below the camera and faces up.  A ceiling, the underside of a
        table or shelf, or a wall the camera looks down at faces the camera from above,
        however parallel to up its normal is.
    connectivity : {26, 6}, default 26
        Voxels are neighbours when they share a corner (26: Euclidean clustering with a
        tolerance of √3 voxels) or a face (6: 1 voxel).
    footprint : bool, default False
        Cluster the voxels' *footprints* on the support plane (connected components of the
        bird's-eye occupancy grid) instead of the voxels themselves, so that the parts of one
        object stacked above each other (a table top and its thin legs, a person's head and
        body when the neck is lost to noise) stay one cluster.  For objects standing on a
        floor, which do not stack; not in the paper, which clusters in 3-D.
    footprint_merge : float, default 0
        With ``footprint``, footprints closer than this are one cluster (metres): the grid is
        dilated by a disc of *half* this radius before labelling, so two footprints join when
        their gap is below ``footprint_merge`` (a disc of the full radius joined gaps of up to
        twice it: with 0.15, three robots and a bin 0.32–0.5 m apart in floor_multi became
        one cluster and one track).  0.15 keeps a person's two legs (all a robot's low camera
        sees of a standing person at 1.5 m) together.
    """

    voxel_size: float = 0.01
    plane_distance: float = 0.015
    max_range: float = 3.0
    max_height: float = 2.0
    min_points: int = 50
    max_points: int = 20000
    min_extent: float = 0.03
    max_extent: float = 2.0
    wall_min_extent: float = 1.5
    wall_angle: float = 0.17
    max_walls: int = 4
    ransac_iterations: int = 500
    max_tilt: float = 1.05
    connectivity: int = 26
    footprint: bool = False
    footprint_merge: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "voxel_size",
            "plane_distance",
            "max_range",
            "max_height",
            "min_extent",
            "max_extent",
            "wall_min_extent",
            "wall_angle",
            "max_tilt",
        ):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        object.__setattr__(
            self, "footprint_merge", check_positive(self.footprint_merge, "footprint_merge", strict=False)
        )
        for name in ("min_points", "max_points", "ransac_iterations"):
            v = getattr(self, name)
            if not is_count(v, 1):
                raise InputError(f"{name} must be an integer ≥ 1; got {v!r}")
        if self.max_points < self.min_points:
            raise InputError(f"max_points ({self.max_points}) must be ≥ min_points ({self.min_points})")
        if self.max_tilt > np.pi / 2:
            raise InputError(
                f"max_tilt must be ≤ π/2 ({np.pi / 2:.6f} rad, 90°): a support plane lies below the camera, "
                f"its camera-side normal within max_tilt of up; got {self.max_tilt!r} rad "
                f"({np.degrees(self.max_tilt):.1f}°), which would take planes above the camera"
            )
        if self.connectivity not in (6, 26):
            raise InputError(f"connectivity must be 6 or 26 (voxel neighbours); got {self.connectivity!r}")
        if not is_count(self.max_walls, 0):
            raise InputError(f"max_walls must be an integer ≥ 0; got {self.max_walls!r}")


@dataclass(frozen=True, slots=True, kw_only=True)
class SupportPlane:
    """A plane ``normal · p + offset = 0`` in the camera frame, ``normal`` pointing up (unit).

    The signed height of a point above the plane is ``normal · p + offset`` (metres).
    """

    normal: tuple[float, float, float]
    offset: float
    n_inliers: int = 0

    def __post_init__(self) -> None:
        n = check_array(self.normal, "SupportPlane.normal", shape=(3,), finite=True)
        length = float(np.linalg.norm(n))
        if abs(length - 1.0) > 1e-6:
            raise InputError(
                f"SupportPlane.normal must be a unit vector (the plane's upward normal); got "
                f"{n.tolist()}, of length {length:.6g}: divide it by its length"
            )
        check_finite(self.offset, "SupportPlane.offset")
        if not is_count(self.n_inliers, 0):
            raise InputError(f"SupportPlane.n_inliers must be an integer ≥ 0; got {self.n_inliers!r}")

    def heights(self, points_cam: ArrayLike) -> FloatArray:
        """Signed heights (metres) of (n, 3) camera-frame points above the plane."""
        p = np.asarray(points_cam, dtype=np.float64)
        return np.asarray(p @ np.asarray(self.normal) + self.offset, dtype=np.float64)

    @property
    def camera_height(self) -> float:
        """Height of the camera centre above the plane (metres)."""
        return float(self.offset)

    def share_below(self, points_cam: ArrayLike, depth: float, *, max_range: float | None = None) -> float:
        """Share of the points lying more than ``depth`` metres below the plane, in [0, 1].

        Nothing stands below a floor, while a table top has the floor (and its legs) below
        it: :func:`floor_below` uses this to tell them apart.

        Parameters
        ----------
        points_cam : array-like, shape (n, 3) or (H, W, 3)
            Camera-frame points (metres); non-finite points are not counted.
        depth : float
            Metres below the plane (> 0).
        max_range : float, optional
            Count only the points within this distance of the camera (metres), as the
            segmentation does (:attr:`SegmentationConfig.max_range`).  Default: every point.

        Returns
        -------
        float
            0.0 when no point is counted.

        Examples
        --------
        >>> floor = SupportPlane(normal=(0.0, -1.0, 0.0), offset=1.0)  # 1 m below a level camera
        >>> floor.share_below([[0, 0.5, 2], [0, 1.0, 2], [0, 1.5, 2], [0, 1.5, 9]], 0.2)
        0.5
        >>> floor.share_below([[0, 0.5, 2], [0, 1.0, 2], [0, 1.5, 2], [0, 1.5, 9]], 0.2, max_range=3.0)
        0.3333333333333333
        """
        d = check_positive(depth, "depth")
        return _share_under(_heights_in_range(self, points_cam, max_range), d)


def _heights_in_range(plane: SupportPlane, points_cam: ArrayLike, max_range: float | None) -> FloatArray:
    """Heights above ``plane`` of the finite points within ``max_range`` of the camera (all if None):
    the points :meth:`SupportPlane.share_below` and :func:`floor_below` count."""
    p, ok = _flat_points(points_cam)
    p = p[ok]
    if max_range is not None:
        r = check_positive(max_range, "max_range")
        p = p[np.einsum("ij,ij->i", p, p) <= r * r]
    return plane.heights(p)


def _share_under(h: FloatArray, depth: float) -> float:
    """Share of the heights ``h`` below ``-depth``; 0.0 when there are none."""
    return float(np.mean(h < -depth)) if len(h) else 0.0


def not_floor_warning(
    subject: str, points_cam: ArrayLike, plane: SupportPlane, *, max_range: float, then: str
) -> NotFloorWarning | None:
    """The :class:`NotFloorWarning` to give when :func:`floor_below` finds a floor below
    ``plane``, else None: "``subject``, 0.70 m below the camera, has 7.7 % of the depth points …
    below it …: it is most likely a table top, not the floor``then``" (``then``: what follows
    from it for the caller, and what to do).  The caller warns with its own stack level."""
    below = floor_below(points_cam, plane, max_range=max_range)
    if below is None:
        return None
    share, under = below
    return NotFloorWarning(
        f"{subject}, {plane.camera_height:.2f} m below the camera, has {100 * share:.1f} % of the depth "
        f"points within {max_range:g} m more than {BELOW_FLOOR_DEPTH:g} m below it (a median {under:.2f} m "
        f"below, as a floor under a table): it is most likely a table top, not the floor{then}"
    )


def floor_below(
    points_cam: ArrayLike, plane: SupportPlane, *, max_range: float
) -> tuple[float, float] | None:
    """Whether ``points_cam`` show a floor below ``plane``: ``(share, median depth)``, or None.

    A frame's plane, taken for the floor, is most likely a table top when at least
    :data:`BELOW_FLOOR_SHARE` of its depth points within ``max_range`` of the camera lie more
    than :data:`BELOW_FLOOR_DEPTH` below it (where these were measured, and what they do not
    catch, is said there).

    Parameters
    ----------
    points_cam : array-like, shape (n, 3) or (H, W, 3)
        The frame's camera-frame points (metres); non-finite points are not counted.
    plane : SupportPlane
        The plane taken for the floor, in the same camera frame.
    max_range : float
        Count only the points within this distance of the camera (metres; the segmentation's
        :attr:`SegmentationConfig.max_range`).

    Returns
    -------
    (float, float) or None
        The share of the points counted lying more than :data:`BELOW_FLOOR_DEPTH` below the
        plane, and the median depth below it of those points (metres); None when the share
        is under :data:`BELOW_FLOOR_SHARE` (the plane may be the floor).

    Examples
    --------
    >>> top = SupportPlane(normal=(0.0, -1.0, 0.0), offset=0.5)  # a table top 0.5 m below
    >>> floor_below([[0, 0.5, 1], [0, 0.5, 1.5], [0, 1.2, 2]], top, max_range=3.0)
    (0.3333333333333333, 0.7)
    >>> floor_below([[0, 0.5, 1], [0, 0.5, 1.5]], top, max_range=3.0) is None
    True
    """
    r = check_positive(max_range, "max_range")  # a number here: None (every point) is share_below's
    h = _heights_in_range(plane, points_cam, r)  # once, for the share and the median
    share = _share_under(h, BELOW_FLOOR_DEPTH)
    if share < BELOW_FLOOR_SHARE:
        return None
    return share, float(np.median(-h[h < -BELOW_FLOOR_DEPTH]))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Cluster:
    """One object candidate.

    Attributes
    ----------
    points_cam : ndarray, shape (n, 3)
        Down-sampled points (voxel centroids) in the camera frame (metres).
    normals_cam : ndarray, shape (n, 3)
        Unit normals, oriented towards the camera.
    centroid_cam : ndarray, shape (3,)
        Mean of ``points_cam``.
    centroid_world : ndarray, shape (3,) or None
        The centroid in the world (or odometry) frame, when a camera pose was given.
    source_indices : ndarray, shape (m,), int64
        Indices into the flattened input cloud of every full-resolution point in the cluster.
    """

    points_cam: Points3D
    normals_cam: FloatArray
    centroid_cam: FloatArray
    centroid_world: FloatArray | None
    source_indices: IntArray

    @property
    def extent(self) -> FloatArray:
        """(3,) bounding-box sides in the camera frame (metres)."""
        return np.asarray(self.points_cam.max(axis=0) - self.points_cam.min(axis=0), dtype=np.float64)


def points_from_depth_pixels(depth: ArrayLike, intrinsics: CameraIntrinsics, *, stride: int = 1) -> Points3D:
    """(n, 3) camera-frame points of the valid pixels (depth > 0) of every ``stride``-th row and column.

    Faster than :func:`mvrec.geometry.points_from_depth` followed by dropping NaNs (no
    organised array), which matters in a 20 ms budget.

    Examples
    --------
    >>> import numpy as np
    >>> K = CameraIntrinsics(fx=2, fy=2, cx=0.5, cy=0.5, width=2, height=2)
    >>> points_from_depth_pixels(np.array([[1.0, 0.0], [2.0, 2.0]], dtype=np.float32), K).tolist()
    [[-0.25, -0.25, 1.0], [-0.5, 0.5, 2.0], [0.5, 0.5, 2.0]]
    """
    d = np.asarray(depth)
    if d.shape != intrinsics.shape:
        raise InputError(f"depth must have shape {intrinsics.shape} to match the intrinsics; got {d.shape}")
    if not is_count(stride, 1):
        raise InputError(f"stride must be an integer ≥ 1; got {stride!r}")
    s = int(stride)
    sub = d[::s, ::s]
    v, u = np.nonzero((sub > 0) & np.isfinite(sub))
    z = sub[v, u].astype(np.float64)
    x = (u * s - intrinsics.cx) / intrinsics.fx * z
    y = (v * s - intrinsics.cy) / intrinsics.fy * z
    return np.stack([x, y, z], axis=1)


def _flat_points(points_cam: ArrayLike) -> tuple[Points3D, np.ndarray]:
    p = np.asarray(points_cam, dtype=np.float64)
    if p.ndim == 3 and p.shape[2] == 3:
        p = p.reshape(-1, 3)
    p = check_array(p, "points_cam", shape=(None, 3))
    ok = np.all(np.isfinite(p), axis=1)
    return p, ok


def _refit(points: Points3D, up: FloatArray) -> tuple[FloatArray, float]:
    """Least-squares plane through ``points``: (unit normal on the side of ``up``, offset)."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    n = vt[2]
    if n @ up < 0:
        n = -n
    return n, float(-n @ c)


def estimate_support_plane(
    points_cam: ArrayLike,
    *,
    up_hint: ArrayLike = (0.0, -1.0, 0.0),
    config: SegmentationConfig | None = None,
    rng: np.random.Generator | int | None = None,
    max_planes: int = 4,
) -> SupportPlane | Failed:
    """The floor (or table) plane of a cloud: the largest RANSAC plane below the camera facing ``up_hint``.

    A plane is a candidate when its normal on the camera's side is within ``config.max_tilt``
    of ``up_hint`` (with its sign): the plane lies below the camera and faces up, as a floor or
    a table top seen from above.  A ceiling, the underside of a table or shelf, or a wall the
    camera looks down at (PCL's stereo mug scene: the wall behind the table, its camera side
    122° from the hint) faces the camera from above and is passed over, however large.

    Parameters
    ----------
    points_cam : array-like, shape (n, 3) or (H, W, 3)
        Camera-frame points (metres); NaN points are ignored.
    up_hint : array-like, shape (3,), default (0, −1, 0)
        Approximate world "up" in the camera frame.  The OpenCV camera's −y for a level camera;
        a tilted camera's plane is still found within ``config.max_tilt`` (60°).  Its sign
        matters: a camera mounted upside down needs (0, 1, 0).
    config : SegmentationConfig, optional
        ``voxel_size``, ``plane_distance``, ``ransac_iterations``, ``max_range``, ``max_tilt``.
    rng : Generator or int, optional
        Seeds the plane RANSAC (STYLE §8): the same generator state gives the same plane.
    max_planes : int, default 4
        Planes tried, largest first, before giving up (those passed over count).

    Returns
    -------
    SupportPlane, or Failed
        ``Failed`` (falsy) when no plane of at least ``min_points`` voxels lies below the camera
        facing up.
    """
    cfg = SegmentationConfig() if config is None else config
    gen = as_rng(rng)
    up = check_array(up_hint, "up_hint", shape=(3,), finite=True)
    if np.linalg.norm(up) < 1e-9:
        raise InputError("up_hint must be a non-zero vector")
    up = up / np.linalg.norm(up)
    p, ok = _flat_points(points_cam)
    p = p[ok]
    p = p[np.linalg.norm(p, axis=1) <= cfg.max_range]
    if len(p) < 3:
        return Failed(f"no plane: only {len(p)} valid points within {cfg.max_range} m")
    q, _, _ = voxel_downsample(p, cfg.voxel_size)
    for _ in range(int(max_planes)):
        if len(q) < max(3, cfg.min_points):
            break
        found = plane_ransac(q, cfg.plane_distance, iterations=cfg.ransac_iterations, rng=gen)
        if found is None:
            break
        n, d, inl = found
        # The side of the plane facing the camera (the origin): n · 0 + d > 0.  A floor lies below
        # the camera, so that side faces up; a ceiling or a table top seen from below faces
        # down, and a wall the camera looks down at faces partly down: neither is a support,
        # however parallel to up (abs(n · up) took them).
        n_cam = n if d >= 0 else -n
        if len(inl) >= cfg.min_points and float(n_cam @ up) >= np.cos(cfg.max_tilt):
            normal, offset = _refit(q[inl], up)
            if offset < 0:  # a guard: the same inliers' refit, so the camera stays on the up side
                normal, offset = -normal, -offset
            return SupportPlane(normal=tuple(float(x) for x in normal), offset=offset, n_inliers=len(inl))  # type: ignore[arg-type]
        q = np.delete(q, inl, axis=0)
    return Failed("no plane facing up_hint found (is the floor or table in view?)")


def _table_ransac(
    q: FloatArray,
    up: FloatArray,
    distance: float,
    iterations: int,
    rng: np.random.Generator,
    score_points: int = 2000,
) -> tuple[FloatArray, float, IntArray] | None:
    """The largest plane facing ``up`` (within 30°): unit normal n (n · up > 0), offset d, inliers.

    :func:`mvrec.geometry.plane_ransac` (seeded; Open3D's ``segment_plane`` is not
    reproducible across runs, research/anchors.md §4) on candidates drawn one per iteration
    with ``rng.choice`` — the draws the featint pipelines have always made, so their random
    stream and results stay as they were.  Scoring on about ``score_points`` points took the
    plane from 60–120 ms to 6–30 ms on four simulated 640 × 480 table views (≈ 6,500 voxels;
    same plane to 5e-6 in the normal).
    """
    if len(q) < 3:
        return None
    draws = np.array([rng.choice(len(q), 3, replace=False) for _ in range(iterations)])
    return plane_ransac(
        q, distance, up=up, max_angle=float(np.radians(30.0)), score_points=score_points, triples=draws
    )


def estimate_table_plane(
    points_cam: ArrayLike,
    *,
    up_hint: ArrayLike = (0.0, -1.0, 0.0),
    plane_distance: float = 0.01,
    min_voxels: int = 300,
    score_points: int = 2000,
    rng: np.random.Generator | int | None = None,
) -> SupportPlane | Failed:
    """The table top of a cloud: the highest large plane facing ``up_hint``.

    :func:`estimate_support_plane` keeps the largest plane facing up, which is the floor
    whenever much of it is in view (module docstring).  Here planes are searched up to three
    times on 2 cm voxels, each time among the voxels more than 5 cm above the last plane found,
    and the last one found is returned, so a table is found above the floor it stands on.  A
    plane counts when its normal is within 30° of ``±up_hint`` (200 RANSAC candidates) and at
    least ``min_voxels`` voxels lie within ``plane_distance`` of it; its normal is turned to
    ``up_hint``'s side and not refitted.  This is the support plane the temporal-integration
    pipelines remove (:attr:`mvrec.pipelines.featint.FeatIntConfig.remove_support_plane`, whose
    ``plane_*`` fields are the parameters here; V4R's ``remove_planes_``).

    Unlike :func:`estimate_support_plane`, nothing checks that the plane lies below the camera:
    with a ceiling or a shelf's underside in view, facing up within 30° and large enough, the
    highest plane may be that.  Points are not limited in range (the featint front end's 2.5 m
    distance filter comes first there).

    Parameters
    ----------
    points_cam : array-like, shape (n, 3) or (H, W, 3)
        Camera-frame points (metres); non-finite points are ignored.
    up_hint : array-like, shape (3,), default (0, −1, 0)
        World "up" in the camera frame (a level OpenCV camera's −y; the featint pipelines pass
        the world z axis of the camera's pose).  Need not be unit length.
    plane_distance : float, default 0.01
        RANSAC inlier distance (metres; ``FeatIntConfig.plane_distance``).
    min_voxels : int, default 300
        2 cm voxels a plane needs to count (``FeatIntConfig.plane_min_voxels``; ≥ 3).
    score_points : int, default 2000
        The RANSAC candidates are scored on a regular subsample of about this many voxels and
        the winner's inliers counted on all (``FeatIntConfig.plane_score_points``; ≥ 3).
    rng : Generator or int, optional
        Seeds the RANSAC (STYLE §8); a Generator is drawn from (advanced), as the pipelines do.

    Returns
    -------
    SupportPlane, or Failed
        ``n_inliers`` counts voxels.  ``Failed("no plane facing up")`` (falsy) when no plane
        of ``min_voxels`` faces up.

    Raises
    ------
    InputError
        On points not of shape (n, 3) or (H, W, 3), a zero or non-finite ``up_hint``, a
        ``plane_distance`` ≤ 0, or ``min_voxels`` or ``score_points`` not an integer ≥ 3.

    Examples
    --------
    A floor (2 × 2 m, 1 m below the camera) and a table top 0.45 m above it (1 × 0.6 m):

    >>> g = np.arange(-1.0, 1.0, 0.02)
    >>> x, z = np.meshgrid(g, g + 2.0)
    >>> floor = np.c_[x.ravel(), np.full(x.size, 1.0), z.ravel()]
    >>> x, z = np.meshgrid(np.arange(-0.5, 0.5, 0.02), np.arange(1.7, 2.3, 0.02))
    >>> table = np.c_[x.ravel(), np.full(x.size, 0.55), z.ravel()]
    >>> pts = np.vstack([floor, table])
    >>> round(estimate_support_plane(pts, rng=0).camera_height, 3)  # the largest: the floor
    1.0
    >>> round(estimate_table_plane(pts, rng=0).camera_height, 3)  # the highest: the table
    0.55
    """
    p, ok = _flat_points(points_cam)
    hint = check_array(up_hint, "up_hint", shape=(3,), finite=True)
    if np.linalg.norm(hint) < 1e-9:
        raise InputError("up_hint must be a non-zero vector", source="up_hint")
    eps = check_positive(plane_distance, "plane_distance")
    need = check_count(min_voxels, "min_voxels", minimum=3, source="min_voxels")
    n_score = check_count(score_points, "score_points", minimum=3, source="score_points")
    gen = as_rng(rng)
    up = hint / max(float(np.linalg.norm(hint)), 1e-12)
    q = voxel_downsample(p[ok], 0.02)[0]  # 2 cm voxels
    best: SupportPlane | Failed = Failed("no plane facing up")
    for _ in range(3):
        if len(q) < need:
            break
        found = _table_ransac(q, up, eps, 200, gen, n_score)
        if found is None or len(found[2]) < need:
            break
        n, d, _ = found
        best = SupportPlane(normal=(float(n[0]), float(n[1]), float(n[2])), offset=d, n_inliers=len(found[2]))
        q = q[q @ n + d > 0.05]
    return best


def _remove_walls(
    q: Points3D, plane: SupportPlane, cfg: SegmentationConfig, gen: np.random.Generator
) -> np.ndarray:
    """Mask of the voxels that are not on a wall (a large plane orthogonal to the support)."""
    keep = np.ones(len(q), dtype=bool)
    up = np.asarray(plane.normal)
    if cfg.max_walls == 0:
        return keep
    for _ in range(int(cfg.max_walls)):
        idx = np.flatnonzero(keep)
        if len(idx) < 3 * cfg.min_points:
            break
        found = plane_ransac(q[idx], cfg.plane_distance, iterations=cfg.ransac_iterations, rng=gen)
        if found is None:
            break
        n, _, inl = found
        if abs(float(n @ up)) > np.sin(cfg.wall_angle) or len(inl) < cfg.min_points:
            break  # the largest remaining plane is not vertical: no more walls
        w = q[idx[inl]]
        # Extent within the wall plane: along the horizontal direction in it and along up.
        h = np.cross(up, n)
        span = max(float(np.ptp(w @ h)), float(np.ptp(w @ up)))
        if span < cfg.wall_min_extent:
            break
        keep[idx[inl]] = False
    return keep


def _on_plane(q: Points3D, plane: SupportPlane) -> Points3D:
    """Coordinates of ``q`` in the support plane (third coordinate 0): the bird's-eye view."""
    e1, e2 = plane_basis(plane.normal)
    out = np.zeros_like(q)
    out[:, 0], out[:, 1] = q @ e1, q @ e2
    return out


def _grid_components(
    q: Points3D, voxel: float, connectivity: int = 26, *, dilate: float = 0.0
) -> tuple[IntArray, int]:
    """Connected components of the occupied voxels of ``q`` (6- or 26-neighbourhood): labels 0..k−1.

    ``dilate`` > 0 (metres) first grows the occupied set by a ball of that radius, so cells
    closer than it join; the labels are still read at the occupied cells.
    """
    from scipy import ndimage

    r = int(np.ceil(dilate / voxel)) if dilate > 0 else 0
    key = np.floor(q / voxel).astype(np.int64)
    key -= key.min(axis=0)
    flat = key.max(axis=0) == 0  # e.g. the third axis of footprints
    pad = np.where(flat, 0, r)
    key += pad
    dims = key.max(axis=0) + 1 + pad
    grid = np.zeros(tuple(int(d) for d in dims), dtype=bool)
    grid[key[:, 0], key[:, 1], key[:, 2]] = True
    if r > 0:
        ax = np.arange(-r, r + 1)
        ball = (ax[:, None, None] ** 2 + ax[None, :, None] ** 2 + ax[None, None, :] ** 2) <= (
            dilate / voxel
        ) ** 2
        ball = ball[tuple(slice(r, r + 1) if f else slice(None) for f in flat)]
        if int(flat.sum()) == 1:
            # A footprint (one flat axis): OpenCV's 2-D dilation, the same cells as SciPy's
            # binary_dilation (the grid is padded by r) in ~1/40 of the time (2 → 0.05 ms).
            import cv2

            axis = int(np.flatnonzero(flat)[0])
            flat_grid = cv2.dilate(
                np.squeeze(grid, axis).astype(np.uint8), np.squeeze(ball, axis).astype(np.uint8)
            )
            grid = np.expand_dims(flat_grid > 0, axis)
        else:
            grid = ndimage.binary_dilation(grid, structure=ball)
    structure = ndimage.generate_binary_structure(3, 1 if connectivity == 6 else 3)
    lab, k = ndimage.label(grid, structure=structure)
    return np.asarray(lab[key[:, 0], key[:, 1], key[:, 2]] - 1, dtype=np.int64), int(k)


def segment_clusters(
    points_cam: ArrayLike,
    plane: SupportPlane,
    *,
    config: SegmentationConfig | None = None,
    T_world_cam: ArrayLike | None = None,
    rng: np.random.Generator | int | None = None,
) -> tuple[Cluster, ...]:
    """Euclidean clusters above ``plane`` within ``max_range``, walls removed (§II-B).

    Parameters
    ----------
    points_cam : array-like, shape (n, 3) or (H, W, 3)
        Camera-frame points (metres), e.g. :func:`mvrec.geometry.points_from_depth`; NaN points
        are ignored.  ``Cluster.source_indices`` index the flattened array.
    plane : SupportPlane
        From :func:`estimate_support_plane`, estimated once and reused (§II-B).
    config : SegmentationConfig, optional
    T_world_cam : (4, 4) array, optional
        Camera pose (true or odometry); gives ``Cluster.centroid_world``.
    rng : Generator or int, optional
        Seeds the RANSAC of the wall removal.

    Returns
    -------
    tuple of Cluster
        Sorted by distance of the centroid from the camera, nearest first.  Empty when nothing
        stands on the plane.
    """
    cfg = SegmentationConfig() if config is None else config
    if not isinstance(plane, SupportPlane):
        raise InputError(
            f"plane must be a SupportPlane (from estimate_support_plane); got {type(plane).__name__}"
        )
    T = None if T_world_cam is None else check_transform(T_world_cam, "T_world_cam")
    gen = as_rng(rng)
    p, ok = _flat_points(points_cam)
    h = np.full(len(p), -np.inf)
    h[ok] = plane.heights(p[ok])
    r2 = np.full(len(p), np.inf)
    r2[ok] = np.einsum("ij,ij->i", p[ok], p[ok])
    sel = np.flatnonzero((h > cfg.plane_distance) & (h < cfg.max_height) & (r2 <= cfg.max_range**2))
    if len(sel) == 0:
        return ()
    q, _, vox_of = voxel_downsample(p[sel], cfg.voxel_size)
    if cfg.footprint:
        label_of_voxel, k = _grid_components(
            _on_plane(q, plane), cfg.voxel_size, cfg.connectivity, dilate=cfg.footprint_merge / 2
        )
    else:
        label_of_voxel, k = _grid_components(q, cfg.voxel_size, cfg.connectivity)
    if cfg.max_walls > 0:
        # A wall spans ≥ wall_min_extent, so it lies in a component at least that large: only
        # those are searched for walls (RANSAC), and what is left of them is re-clustered.
        lo = np.full((k, 3), np.inf)
        hi = np.full((k, 3), -np.inf)
        np.minimum.at(lo, label_of_voxel, q)
        np.maximum.at(hi, label_of_voxel, q)
        for g in np.flatnonzero(np.max(hi - lo, axis=1) >= cfg.wall_min_extent):
            members = np.flatnonzero(label_of_voxel == g)
            keep = _remove_walls(q[members], plane, cfg, gen)
            if keep.all():
                continue
            label_of_voxel[members[~keep]] = -1
            rest = members[keep]
            if len(rest):
                sub, ks = _grid_components(q[rest], cfg.voxel_size, cfg.connectivity)
                label_of_voxel[rest] = np.where(sub == 0, g, k + sub - 1)
                k += ks - 1
    counts = np.bincount(label_of_voxel[label_of_voxel >= 0], minlength=k)
    good = np.flatnonzero((counts >= cfg.min_points) & (counts <= cfg.max_points))
    if len(good) == 0:
        return ()
    # Normals on the voxels of the kept clusters, in one call.
    in_good = np.isin(label_of_voxel, good)
    cand = np.flatnonzero(in_good)
    normals = np.zeros((len(q), 3))
    normals[cand] = estimate_normals(q[cand], k=20, radius=3.0 * cfg.voxel_size, viewpoint=(0.0, 0.0, 0.0))
    point_label = label_of_voxel[vox_of]
    order = np.argsort(point_label, kind="stable")
    sorted_lab = point_label[order]
    out: list[Cluster] = []
    for g in good:
        members = np.flatnonzero(label_of_voxel == g)
        pts = q[members]
        ext = float(np.max(pts.max(axis=0) - pts.min(axis=0)))
        if not cfg.min_extent <= ext <= cfg.max_extent:
            continue
        lo, hi = np.searchsorted(sorted_lab, [g, g + 1])
        src = np.sort(sel[order[lo:hi]])
        c = pts.mean(axis=0)
        cw = None if T is None else readonly(transform_points(T, c[None])[0])
        out.append(
            Cluster(
                points_cam=readonly(pts),
                normals_cam=readonly(normals[members]),
                centroid_cam=readonly(c),
                centroid_world=cw,
                source_indices=readonly(src.astype(np.int64)),
            )
        )
    out.sort(key=lambda cl: float(np.linalg.norm(cl.centroid_cam)))
    return tuple(out)
