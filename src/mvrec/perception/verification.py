"""Hypothesis verification against the current view, and the global choice of hypotheses (§III-F).

Each hypothesis (a model and a pose ``T_cam_obj``) is checked against the scene seen from the
current camera only (the paper's point: verifying against one view keeps it right when objects
move).  For one hypothesis:

1. **Visible model points** (occlusion reasoning, V4R/GHV): the model, down-sampled at the
   verification resolution (5 mm, §IV-A), is moved into the camera frame; points whose outward
   normal faces away from the sensor are dropped, then those hidden by the model itself
   (a z-buffer of the model) and those behind the scene (a z-buffer of the scene: the depth map
   when there is one, otherwise the scene cloud's own projection; an unorganised cloud without
   intrinsics gets a virtual pinhole camera at its viewpoint).  Model points that project where
   the scene has no data are not counted (nothing can be said about them).
2. **Inliers**: a visible model point is explained by its nearest scene point within the inlier
   threshold (15 mm, §IV-A), with weight ``w = w_xyz · w_n · w_c``: ``w_xyz = exp(−d²/2σ²)``,
   ``w_n = max(0, n_mᵀ n_s)``, and the colour term ``w_c = exp(−ΔL²/2σ_L² − Δab²/2σ_AB²)`` in
   normalised CIELAB (L/100, a/128, b/128; σ_L = 0.6, σ_AB = 0.5, §IV-A).  The colour term is
   used only when both the model and the scene have colour; otherwise it is 1 and the result
   says so in its notes.
   A model whose colours are all one value (a painted cloud, e.g. PCL's blue milk model) is
   treated as colourless.  So is a mesh without colour of its own (no texture; no vertex
   colours, or one): the colours of its rendered training views are only the renderer's
   shading, and the model database gives its cloud none
   (:mod:`mvrec.pipelines.feature_database`, which has the measurements: kept, the grey
   shading compared with a scene's real colours cost true poses 19 % of their fitness).
3. **Smooth regions** (GHV/V4R ``check_smooth_clusters``): the scene is split into smooth
   regions (neighbours within 1 cm whose normals differ by < 5°); scene points of a region of
   ≥ 100 points that the hypothesis explains less than half of do not count for it, nor do the
   model points they explain.  This is what rejects a box face lying flat in the floor.
4. **Fitness** = Σ w / number of visible points, in [0, 1]: the hypothesis's confidence.
   Hypotheses with fewer than 20 visible points, a visible fraction below 0.15 or a fitness
   below 0.3 are rejected before the global choice.

The **global choice** (GHV, Aldoma et al. ECCV 2012, the paper's [17]) picks the subset S of
hypotheses maximising

    good(S) − λ_u · unexplained(S) − λ_d · duplicity(S)

where ``good`` sums, over scene points, the best weight any active hypothesis gives them (a
scene point is explained once), ``unexplained`` counts visible model points of active hypotheses
without a scene inlier, and ``duplicity`` counts scene points claimed by more than one active
hypothesis (each extra claim once).  The search is GHV's local search: starting from the empty
set, the best single move (add, remove, or replace one active hypothesis by an inactive one) is
applied while it improves the objective (replace moves only between hypotheses that claim
common scene points); ties are broken in a seeded random order.  GHV's
clutter term (unexplained scene points near a hypothesis) is not implemented.

The occlusion reasoning, the scoring and the local search are written here with numpy/SciPy:
no maintained Python library offers GHV-style verification (PCL's is C++ only,
research/anchors.md §2).

References
----------
Fäulhammer et al., ICRA 2015, §III-F, §IV-A.  A. Aldoma et al., "A global hypotheses
verification method for 3D object recognition", ECCV 2012.
"""

from __future__ import annotations

from collections.abc import Sequence
from copy import copy
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.ndimage import minimum_filter
from scipy.spatial import cKDTree

from mvrec._checks import (
    as_rng,
    check_array,
    check_finite,
    check_positive,
    check_transform,
    is_count,
    readonly,
)
from mvrec._typing import BoolArray, FloatArray, IntArray, Transform
from mvrec.errors import ConfigError, InputError
from mvrec.geometry import CameraIntrinsics, PointCloud, depth_from_points, voxel_downsample
from mvrec.perception.correspondences import Correspondences
from mvrec.perception.local_features import DenseCloud

__all__ = [
    "Hypothesis",
    "HypothesisEvaluation",
    "ModelCloud",
    "VerificationConfig",
    "VerificationScene",
    "evaluate_hypothesis",
    "one_colour",
    "select_hypotheses",
    "smooth_segments",
    "verify_hypotheses",
    "visible_model_points",
]


def one_colour(colors: ArrayLike | None) -> bool:
    """Whether ``colors`` (n × 3) are one value everywhere (or none at all): colours that say
    nothing about where a surface is, so the colour term is off for them (:class:`ModelCloud`)."""
    c = None if colors is None else np.asarray(colors)
    return c is None or len(c) == 0 or bool(np.all(c == c[0]))


# ============================================================================ config
@dataclass(frozen=True, slots=True, kw_only=True)
class VerificationConfig:
    """Parameters of hypothesis verification (§III-F, §IV-A; GHV defaults where the paper is silent)."""

    resolution: float = 0.005
    """Voxel size of the model and scene clouds used for verification, metres; default 5 mm
    (paper §IV-A; V4R ``resolution_mm`` 5)."""
    inlier_threshold: float = 0.015
    """Largest model–scene distance of an explained point, metres; default 15 mm (paper §IV-A)."""
    sigma_xyz: float = 0.01
    """σ of the distance weight exp(−d²/2σ²), metres; default 10 mm (V4R ``sigma_xyz`` code default)."""
    sigma_l: float = 0.6
    """σ_L of the colour weight on normalised L (L/100); default 0.6 (paper §IV-A; Willow 0.1)."""
    sigma_ab: float = 0.5
    """σ_AB of the colour weight on normalised a, b (/128); default 0.5 (paper §IV-A; Willow 0.1)."""
    use_color: bool = True
    """Use the colour term when both model and scene have colour; default True (paper §III-F)."""
    occlusion_threshold: float = 0.01
    """A model point deeper than the scene z-buffer by more than this is occluded, metres;
    default 10 mm (V4R ``occlusion_thres`` 0.01)."""
    min_normal_view_dot: float = 0.1
    """A model point is seen only if its outward normal makes a dot product above this with the
    direction to the sensor; default 0.1 (V4R ``min_dotproduct_model_normal_to_viewray`` 0.2,
    loosened for noisy model normals)."""
    zbuffer_pixel_factor: float = 1.5
    """Z-buffer pixel footprint at the median scene depth, in units of ``resolution``, when the
    z-buffer is built from points; default 1.5 (so a cloud sampled at the resolution has no
    holes; not in the paper)."""
    min_visible_points: int = 20
    """Fewer visible model points than this reject a hypothesis; default 20 (not in the paper)."""
    min_visible_fraction: float = 0.15
    """Visible fraction of the model below this rejects a hypothesis; default 0.15 (V4R code
    default ``min_visible_ratio``; its ReadMe says 0.05)."""
    smooth_check: bool = True
    """GHV/V4R smooth-region check: scene points of a large smooth region that a hypothesis
    explains only in part (a box face lying in the floor) do not count for it; default True
    (V4R ``check_smooth_clusters``)."""
    smooth_angle_deg: float = 5.0
    """Largest normal angle between neighbours of one smooth region, degrees; default 5° (V4R
    ``eps_angle_threshold_deg``)."""
    smooth_cluster_tolerance: float = 0.01
    """Neighbour distance within a smooth region, metres; default 10 mm (V4R ``cluster_tolerance``)."""
    smooth_min_points: int = 100
    """Regions smaller than this are not checked, points; default 100 (V4R ``min_points``)."""
    smooth_min_ratio: float = 0.5
    """A region explained below this fraction by a hypothesis does not count for it; default 0.5
    (V4R ``min_ratio_cluster_explained``)."""
    min_fitness: float = 0.3
    """Fitness below this rejects a hypothesis before the global choice; default 0.3 (V4R ReadMe
    ``min_fitness``)."""
    unexplained_weight: float = 1.0
    """λ_u: cost of one visible but unexplained model point against one explained scene point;
    default 1 (GHV's regulariser)."""
    duplicity_weight: float = 1.0
    """λ_d: cost of each extra claim on a scene point; default 1 (GHV)."""
    max_moves: int = 1000
    """Cap on local-search moves; default 1000 (GHV ``max_iterations`` is 5000 for its annealing)."""

    def __post_init__(self) -> None:
        for name in (
            "resolution",
            "inlier_threshold",
            "sigma_xyz",
            "sigma_l",
            "sigma_ab",
            "occlusion_threshold",
            "zbuffer_pixel_factor",
        ):
            check_positive(getattr(self, name), name)
        check_positive(self.smooth_angle_deg, "smooth_angle_deg")
        check_positive(self.smooth_cluster_tolerance, "smooth_cluster_tolerance")
        for name in ("min_visible_fraction", "min_fitness", "smooth_min_ratio"):
            v = check_finite(getattr(self, name), name)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"{name} must lie in [0, 1]; got {v}")
        if not -1.0 <= check_finite(self.min_normal_view_dot, "min_normal_view_dot") < 1.0:
            raise ConfigError(f"min_normal_view_dot must lie in [-1, 1); got {self.min_normal_view_dot}")
        for name in ("unexplained_weight", "duplicity_weight"):
            check_positive(getattr(self, name), name, strict=False)
        for name in ("min_visible_points", "max_moves", "smooth_min_points"):
            v = getattr(self, name)
            if not is_count(v, 0):
                raise ConfigError(f"{name} must be an integer ≥ 0; got {v!r}")


# ============================================================================ values
def _lab(colors: np.ndarray) -> FloatArray:
    """Normalised CIELAB (L/100, a/128, b/128) of uint8 RGB colours (OpenCV)."""
    import cv2

    if len(colors) == 0:
        return np.zeros((0, 3))
    rgb = (np.asarray(colors, dtype=np.float32) / 255.0).reshape(-1, 1, 3)
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab).reshape(-1, 3).astype(np.float64)
    return lab / np.array([100.0, 128.0, 128.0])


def _unit(n: FloatArray) -> FloatArray:
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(norm > 0, n / np.where(norm > 0, norm, 1.0), 0.0)


def _downsample(
    points: FloatArray, normals: FloatArray, colors: np.ndarray | None, resolution: float
) -> tuple[FloatArray, FloatArray, np.ndarray | None]:
    attrs = normals if colors is None else np.hstack([normals, np.asarray(colors, dtype=np.float64)])
    cent, avg, _ = voxel_downsample(points, resolution, colors=attrs)
    if avg is None:  # only for an empty cloud
        return cent, np.zeros((0, 3)), None if colors is None else np.zeros((0, 3), np.uint8)
    nrm = _unit(avg[:, :3])
    col = None if colors is None else np.clip(np.rint(avg[:, 3:6]), 0, 255).astype(np.uint8)
    return cent, nrm, col


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ModelCloud:
    """A model's surface points for verification, in the object frame.

    Attributes
    ----------
    name : str
        Model name.
    points : (n, 3) float64
        Surface points, metres (down-sampled to the verification resolution by
        :meth:`from_points`).
    normals : (n, 3) float64
        Outward unit normals (DESIGN §4.2).
    colors : (n, 3) uint8 or None
        RGB colours, if the model has them.  :meth:`from_points` drops colours that are one
        uniform value (a painted cloud, like PCL's blue milk model): they say nothing.  (A mesh
        without colour of its own comes without: its rendered colours are only shading.)
    notes : tuple of str
        What was switched off for this model and why.
    """

    name: str
    points: FloatArray
    normals: FloatArray
    colors: np.ndarray | None = None
    notes: tuple[str, ...] = ()
    _centroid: FloatArray = field(init=False, repr=False)
    _radius: float = field(init=False, repr=False)
    _lab: FloatArray | None = field(init=False, repr=False)
    """The colours in normalised LAB, once (verification compares them with every hypothesis)."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"name must be a non-empty model name; got {self.name!r}")
        p = check_array(self.points, "points", shape=(None, 3), finite=True)
        n = _unit(check_array(self.normals, "normals", shape=p.shape, finite=True))
        object.__setattr__(self, "points", readonly(p))
        object.__setattr__(self, "normals", readonly(n))
        if self.colors is not None:
            c = np.asarray(self.colors)
            if c.shape != p.shape or c.dtype != np.uint8:
                raise InputError(f"colors must be uint8 with shape {p.shape}; got {c.dtype} {c.shape}")
            object.__setattr__(self, "colors", readonly(c))
        object.__setattr__(self, "_lab", None if self.colors is None else readonly(_lab(self.colors)))
        object.__setattr__(self, "notes", tuple(self.notes))
        c = p.mean(axis=0) if len(p) else np.zeros(3)
        object.__setattr__(self, "_centroid", readonly(c))
        object.__setattr__(self, "_radius", float(np.max(np.linalg.norm(p - c, axis=1))) if len(p) else 0.0)

    @classmethod
    def from_points(
        cls,
        name: str,
        points: ArrayLike,
        normals: ArrayLike,
        colors: ArrayLike | None = None,
        *,
        resolution: float = 0.005,
    ) -> ModelCloud:
        """Down-sample a model cloud to ``resolution`` (voxel centroids; normals averaged)."""
        p = check_array(points, "points", shape=(None, 3), finite=True)
        n = check_array(normals, "normals", shape=p.shape, finite=True)
        c = None if colors is None else np.asarray(colors)
        if c is not None and (c.shape != p.shape or c.dtype != np.uint8):
            raise InputError(f"colors must be uint8 with shape {p.shape}; got {c.dtype} {c.shape}")
        if len(p) == 0:
            raise InputError(f"model {name!r} has no points; give it a surface cloud or a mesh")
        notes: tuple[str, ...] = ()
        if c is not None and len(c) and one_colour(c):
            c = None
            notes = (f"model {name!r} has one uniform colour: colour term off for it",)
        p, n, c = _downsample(p, n, c, check_positive(resolution, "resolution"))
        return cls(name=name, points=p, normals=n, colors=c, notes=notes)

    @classmethod
    def from_dense_cloud(cls, name: str, cloud: DenseCloud, *, resolution: float = 0.005) -> ModelCloud:
        """From the front end's :class:`~mvrec.perception.local_features.DenseCloud` of a model
        (object frame, outward normals)."""
        if not isinstance(cloud, DenseCloud):
            raise InputError(f"cloud must be a DenseCloud; got {type(cloud).__name__}")
        return cls.from_points(name, cloud.points, cloud.normals, cloud.colors, resolution=resolution)

    @classmethod
    def from_point_cloud(cls, name: str, cloud: PointCloud, *, resolution: float = 0.005) -> ModelCloud:
        """From a :class:`~mvrec.geometry.PointCloud` with outward normals."""
        if cloud.normals is None:
            raise InputError(
                f"model {name!r}: the cloud has no normals; estimate them and orient them outward first"
            )
        f = cloud.finite()
        return cls.from_points(name, f.points, np.asarray(f.normals), f.colors, resolution=resolution)

    def __len__(self) -> int:
        return len(self.points)

    @property
    def centroid(self) -> FloatArray:
        """Mean of the points, object frame (metres)."""
        return self._centroid

    @property
    def radius(self) -> float:
        """Largest distance of a point from the centroid (metres)."""
        return self._radius


def _look_at(viewpoint: FloatArray, target: FloatArray) -> Transform:
    """``T_virt_scene``: a camera at ``viewpoint`` whose z axis points at ``target``."""
    z = target - viewpoint
    nz = np.linalg.norm(z)
    z = z / nz if nz > 0 else np.array([0.0, 0.0, 1.0])
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])  # rows: virtual axes in scene coordinates
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = -R @ viewpoint
    return T


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class VerificationScene:
    """The current view, as verification sees it (camera frame, metres).

    Build it with :meth:`from_points`, which down-samples to the verification resolution.

    Attributes
    ----------
    points : (n, 3) float64
        Scene points in the camera frame.
    normals : (n, 3) float64
        Unit normals oriented towards the sensor.
    colors : (n, 3) uint8 or None
        RGB colours (None for laser scans: the colour term is then off).
    viewpoint : (3,) float64
        Sensor position in this frame, metres; default the origin (a camera; must be the
        origin when ``depth`` is given).
    intrinsics : CameraIntrinsics or None
        The camera, if the scene came from a pinhole sensor.
    depth : (H, W) float32 or None
        The full-resolution depth map (metres, 0 = no data); used for occlusion when given.
    """

    points: FloatArray
    normals: FloatArray
    colors: np.ndarray | None = None
    viewpoint: FloatArray = field(default_factory=lambda: np.zeros(3))
    intrinsics: CameraIntrinsics | None = None
    depth: np.ndarray | None = None
    zbuffer_pixel: float = 0.0075
    """Z-buffer pixel footprint at the median depth when built from points, metres."""
    segments: IntArray | None = None
    """Smooth-region label of each point (:func:`smooth_segments`), or None (check off)."""
    _tree: cKDTree = field(init=False, repr=False)
    _T_z_scene: Transform = field(init=False, repr=False)
    _z_is_camera: bool = field(init=False, repr=False)
    """Whether ``_T_z_scene`` is the identity (the z-buffer is in the camera frame)."""
    _zK: CameraIntrinsics = field(init=False, repr=False)
    _zbuf: np.ndarray = field(init=False, repr=False)
    _lab: FloatArray | None = field(init=False, repr=False)
    _segment_sizes: IntArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p = check_array(self.points, "points", shape=(None, 3), finite=True)
        if len(p) == 0:
            raise InputError("the scene has no points; check the distance filter and the depth data")
        n = _unit(check_array(self.normals, "normals", shape=p.shape, finite=True))
        object.__setattr__(self, "points", readonly(p))
        object.__setattr__(self, "normals", readonly(n))
        vp = check_array(self.viewpoint, "viewpoint", shape=(3,), finite=True)
        object.__setattr__(self, "viewpoint", readonly(vp))
        lab = None
        if self.colors is not None:
            c = np.asarray(self.colors)
            if c.shape != p.shape or c.dtype != np.uint8:
                raise InputError(f"colors must be uint8 with shape {p.shape}; got {c.dtype} {c.shape}")
            object.__setattr__(self, "colors", readonly(c))
            lab = _lab(c)
        object.__setattr__(self, "_lab", lab)
        object.__setattr__(self, "_tree", cKDTree(p))
        check_positive(self.zbuffer_pixel, "zbuffer_pixel")
        K = self.intrinsics
        if self.depth is not None:
            if K is None:
                raise InputError("depth needs intrinsics: pass the camera the depth map was taken with")
            d = np.asarray(self.depth, dtype=np.float32)
            if d.shape != K.shape:
                raise InputError(f"depth must have shape {K.shape} to match the intrinsics; got {d.shape}")
            if not np.allclose(vp, 0.0):
                # the depth map's z-buffer is the camera at the origin; a viewpoint elsewhere
                # would face-test model points from one place and occlude them from another
                raise InputError(
                    f"a scene with a depth map is in its camera frame, so its viewpoint is the origin; "
                    f"got viewpoint {vp.tolist()}: express the points in the camera frame, or drop depth"
                )
            d = np.where(np.isfinite(d) & (d > 0), d, np.float32(0.0))  # a new array: no copy
            d.setflags(write=False)
            object.__setattr__(self, "depth", d)
            T = np.eye(4)
            zK, zbuf = K, d
        else:
            if K is not None and np.allclose(vp, 0.0):
                T = np.eye(4)
                base = K
            else:  # virtual pinhole at the viewpoint, looking at the centroid
                T = _look_at(vp, p.mean(axis=0))
                base = None
            q = p @ T[:3, :3].T + T[:3, 3]
            front = q[:, 2] > 1e-6
            if not front.any():
                raise InputError("no scene point lies in front of the viewpoint; check viewpoint")
            zmed = float(np.median(q[front, 2]))
            f_needed = zmed / self.zbuffer_pixel
            if base is not None:
                zK = base.scaled(min(1.0, f_needed / base.fx))
            else:
                uv = q[front, :2] / q[front, 2:3] * f_needed
                lo, hi = uv.min(axis=0) - 2, uv.max(axis=0) + 2
                w, h = (np.ceil(hi - lo).astype(int) + 1).clip(1, 4000)
                zK = CameraIntrinsics(
                    fx=f_needed, fy=f_needed, cx=-lo[0], cy=-lo[1], width=int(w), height=int(h)
                )
            zbuf = depth_from_points(q, zK)
            # fill one-pixel holes left by the sampling with the nearest surface around them
            filled = minimum_filter(np.where(zbuf > 0, zbuf, np.inf), size=3)
            zbuf = np.where(zbuf > 0, zbuf, np.where(np.isfinite(filled), filled, 0.0)).astype(np.float32)
        self._set_segments(self.segments)
        object.__setattr__(self, "_T_z_scene", T)
        object.__setattr__(self, "_z_is_camera", bool(np.array_equal(T, np.eye(4))))
        object.__setattr__(self, "_zK", zK)
        object.__setattr__(self, "_zbuf", zbuf)

    def _set_segments(self, segments: ArrayLike | None) -> None:
        """Check and keep the smooth-region labels (None: the check is off)."""
        if segments is not None:
            seg = np.asarray(segments, dtype=np.int64)
            if seg.shape != (len(self.points),):
                raise InputError(
                    f"segments must have shape ({len(self.points)},), one label per point; got {seg.shape}"
                )
            object.__setattr__(self, "segments", readonly(seg))
            object.__setattr__(self, "_segment_sizes", np.bincount(seg[seg >= 0], minlength=1))
        else:
            object.__setattr__(self, "_segment_sizes", np.zeros(0, dtype=np.int64))

    @classmethod
    def from_points(
        cls,
        points: ArrayLike,
        normals: ArrayLike,
        colors: ArrayLike | None = None,
        *,
        intrinsics: CameraIntrinsics | None = None,
        depth: ArrayLike | None = None,
        viewpoint: ArrayLike = (0.0, 0.0, 0.0),
        config: VerificationConfig | None = None,
    ) -> VerificationScene:
        """Down-sample a scene cloud (finite points, normals towards the sensor) for verification.

        Parameters
        ----------
        points, normals : array-like (n, 3)
            Scene points in the camera frame and their normals (metres).
        colors : array-like (n, 3) uint8, optional
            RGB colours.
        intrinsics : CameraIntrinsics, optional
            The camera; without it (laser scans) a virtual pinhole at ``viewpoint`` is used.
        depth : array-like (H, W), optional
            The depth map, for occlusion reasoning at full resolution.
        viewpoint : array-like (3,), default origin
            Sensor position in the scene frame.
        config : VerificationConfig, optional
            Its ``resolution`` and ``zbuffer_pixel_factor`` are used.
        """
        cfg = config or VerificationConfig()
        p = check_array(points, "points", shape=(None, 3), finite=True)
        n = check_array(normals, "normals", shape=p.shape, finite=True)
        c = None if colors is None else np.asarray(colors)
        if c is not None and (c.shape != p.shape or c.dtype != np.uint8):
            raise InputError(f"colors must be uint8 with shape {p.shape}; got {c.dtype} {c.shape}")
        if len(p) == 0:
            raise InputError("the scene has no points; check the distance filter and the depth data")
        p, n, c = _downsample(p, n, c, cfg.resolution)
        scene = cls(
            points=p,
            normals=n,
            colors=c,
            viewpoint=np.asarray(viewpoint, dtype=np.float64),
            intrinsics=intrinsics,
            depth=None if depth is None else np.asarray(depth),
            zbuffer_pixel=cfg.resolution * cfg.zbuffer_pixel_factor,
        )
        if cfg.smooth_check:  # on the scene's k-d tree of the same points, not a second one (2.5 ms)
            cos_max = np.cos(np.radians(check_positive(cfg.smooth_angle_deg, "angle_deg")))
            tol = check_positive(cfg.smooth_cluster_tolerance, "tolerance")
            scene._set_segments(_smooth_labels(scene._tree, n, tol, cos_max))
        return scene

    @classmethod
    def from_dense_cloud(
        cls,
        cloud: DenseCloud,
        *,
        intrinsics: CameraIntrinsics | None = None,
        depth: ArrayLike | None = None,
        viewpoint: ArrayLike = (0.0, 0.0, 0.0),
        config: VerificationConfig | None = None,
    ) -> VerificationScene:
        """From the front end's :class:`~mvrec.perception.local_features.DenseCloud` of a view
        (camera frame, normals towards the sensor); see :meth:`from_points`."""
        if not isinstance(cloud, DenseCloud):
            raise InputError(f"cloud must be a DenseCloud; got {type(cloud).__name__}")
        return cls.from_points(
            cloud.points,
            cloud.normals,
            cloud.colors,
            intrinsics=intrinsics,
            depth=depth,
            viewpoint=viewpoint,
            config=config,
        )

    def __len__(self) -> int:
        return len(self.points)

    def nearest(self, points: FloatArray, max_distance: float) -> tuple[FloatArray, IntArray]:
        """Distance to and index of the nearest scene point (inf / n where none within range)."""
        d, i = self._tree.query(points, distance_upper_bound=max_distance)
        return np.asarray(d, dtype=np.float64), np.asarray(i, dtype=np.int64)

    def crop(self, center: FloatArray, radius: float) -> IntArray:
        """Indices of scene points within ``radius`` of ``center``."""
        # a numpy sort of the index list, not Python's (0.21 → 0.12 ms for ~1000 points)
        return np.sort(np.asarray(self._tree.query_ball_point(center, radius), dtype=np.int64))


def smooth_segments(
    points: ArrayLike, normals: ArrayLike, *, tolerance: float = 0.01, angle_deg: float = 5.0
) -> IntArray:
    """Smooth regions of a cloud: connected components of neighbours with nearly parallel normals.

    Two points are linked when they are closer than ``tolerance`` (metres) and their normals
    differ by less than ``angle_deg``; regions are the connected components of that graph
    (SciPy), the region growing of GHV's smooth-cluster check.

    Returns
    -------
    ndarray (n,), int64
        A region label per point.
    """
    p = check_array(points, "points", shape=(None, 3), finite=True)
    n = check_array(normals, "normals", shape=p.shape, finite=True)
    tol = check_positive(tolerance, "tolerance")
    cos_max = np.cos(np.radians(check_positive(angle_deg, "angle_deg")))
    if len(p) == 0:
        return np.zeros(0, dtype=np.int64)
    return _smooth_labels(cKDTree(p), n, tol, cos_max)


def _smooth_labels(tree: cKDTree, normals: FloatArray, tolerance: float, cos_max: float) -> IntArray:
    """:func:`smooth_segments` of the points of ``tree``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(normals)
    pairs = tree.query_pairs(tolerance, output_type="ndarray")
    keep = np.einsum("ij,ij->i", normals[pairs[:, 0]], normals[pairs[:, 1]]) > cos_max
    graph = coo_matrix(
        (np.ones(int(keep.sum()), dtype=np.int8), (pairs[keep, 0], pairs[keep, 1])), shape=(n, n)
    )
    _, labels = connected_components(graph, directed=False)
    return np.asarray(labels, dtype=np.int64)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Hypothesis:
    """An object hypothesis: a model placed in the current camera frame, and its verification.

    Attributes
    ----------
    model : str
        Model name.
    T_cam_obj : (4, 4) float64
        Model-to-camera pose, metres.
    n_support : int
        Correspondences in the geometric-consistency cluster it came from.
    n_inliers : int
        RANSAC inliers among them.
    fit : float
        ICP fitness (fraction of model points with a scene point within the ICP distance);
        0 if ICP was not run.
    score : float
        Verification fitness in [0, 1] (the confidence); 0 before verification.
    visible_fraction : float
        Fraction of the model's points visible under the current camera.
    verified : bool or None
        What verification decided: True = chosen by the global choice, False = rejected,
        None = not verified yet.
    reason : str
        Why it was rejected (empty when accepted or not verified).
    correspondences : Correspondences or None
        The cluster's inlier correspondences (for the correspondence memory of §III-F).
    """

    model: str
    T_cam_obj: Transform
    n_support: int = 0
    n_inliers: int = 0
    fit: float = 0.0
    score: float = 0.0
    visible_fraction: float = 0.0
    verified: bool | None = None
    reason: str = ""
    correspondences: Correspondences | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_cam_obj", readonly(check_transform(self.T_cam_obj, "T_cam_obj")))
        s = float(self.score)
        if not 0.0 <= s <= 1.0:
            raise InputError(f"score must lie in [0, 1]; got {s}")
        object.__setattr__(self, "score", s)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class HypothesisEvaluation:
    """What verification measured for one hypothesis.

    Attributes
    ----------
    n_model : int
        Model points (at the verification resolution).
    n_visible : int
        Of them, visible under the current camera.
    n_explained : int
        Visible points with a scene point within the inlier threshold.
    fitness : float
        Σ w over visible points / n_visible, in [0, 1].
    scene_indices : (k,) int64
        Scene points explained by the hypothesis (claimed).
    scene_weights : (k,) float64
        Their weights (the best over the model points near them).
    color_used : bool
        Whether the colour term was applied.
    """

    n_model: int
    n_visible: int
    n_explained: int
    fitness: float
    scene_indices: IntArray
    scene_weights: FloatArray
    color_used: bool

    @property
    def n_unexplained(self) -> int:
        return self.n_visible - self.n_explained

    @property
    def visible_fraction(self) -> float:
        return self.n_visible / self.n_model if self.n_model else 0.0


# ============================================================================ visibility
def visible_model_points(
    model: ModelCloud,
    T_cam_obj: ArrayLike,
    scene: VerificationScene,
    *,
    config: VerificationConfig | None = None,
) -> BoolArray:
    """Which model points the current camera should see (occlusion reasoning, §III-F).

    A point is visible when its outward normal faces the sensor, no other model point hides it
    (model z-buffer) and the scene does not hide it (scene z-buffer, ``occlusion_threshold``);
    points that project outside the image or onto pixels without scene data are not visible.

    Returns
    -------
    ndarray (n,), bool
        One flag per ``model.points``.
    """
    cfg = config or VerificationConfig()
    return _visible(model, check_transform(T_cam_obj, "T_cam_obj"), scene, cfg)


def _visible(model: ModelCloud, T: Transform, scene: VerificationScene, cfg: VerificationConfig) -> BoolArray:
    """:func:`visible_model_points` of a checked pose."""
    if len(model) == 0:
        return np.zeros(0, dtype=bool)
    p = model.points @ T[:3, :3].T + T[:3, 3]
    n = model.normals @ T[:3, :3].T
    view = scene.viewpoint - p
    dist = np.linalg.norm(view, axis=1)
    facing = np.einsum("ij,ij->i", n, view) > cfg.min_normal_view_dot * np.maximum(dist, 1e-12)
    # project only the facing points in front of the z-buffer camera (the others cannot be
    # visible); a camera-frame z-buffer (the depth map) needs no second transform
    q = p if scene._z_is_camera else p @ scene._T_z_scene[:3, :3].T + scene._T_z_scene[:3, 3]
    K = scene._zK
    ci = np.flatnonzero(facing & (q[:, 2] > 1e-6))
    qc = q[ci]
    z = qc[:, 2]
    u = np.rint(K.fx * qc[:, 0] / z + K.cx).astype(np.int64)
    v = np.rint(K.fy * qc[:, 1] / z + K.cy).astype(np.int64)
    inside = (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)
    out = np.zeros(len(p), dtype=bool)
    if not inside.any():
        return out
    ci, u, v, zc = ci[inside], u[inside], v[inside], z[inside]
    # self-occlusion: z-buffer of the model's own facing points on a grid of the same kind
    # (coarse enough for the model sampling: ~1.5 × resolution per pixel)
    scale = min(1.0, float(np.median(zc)) / (cfg.zbuffer_pixel_factor * cfg.resolution) / K.fx)
    su = np.floor(u * scale).astype(np.int64)
    sv = np.floor(v * scale).astype(np.int64)
    key = sv * (int(K.width * scale) + 2) + su
    # the nearest depth of each cell by one sort and a reduction over its runs (was a sort, a
    # np.unique and a search: 0.31 → 0.09 ms for 1500 points)
    order = np.argsort(key)
    ks = key[order]
    first = np.empty(len(ks), dtype=bool)
    first[0] = True
    np.not_equal(ks[1:], ks[:-1], out=first[1:])
    zmin = np.empty_like(zc)
    zmin[order] = np.minimum.reduceat(zc[order], np.flatnonzero(first))[np.cumsum(first) - 1]
    self_ok = zc <= zmin + cfg.occlusion_threshold
    # scene occlusion
    zs = scene._zbuf[v, u]
    scene_ok = (zs > 0) & (zc <= zs + cfg.occlusion_threshold)
    out[ci] = self_ok & scene_ok
    return out


# ============================================================================ scoring
def evaluate_hypothesis(
    model: ModelCloud,
    T_cam_obj: ArrayLike,
    scene: VerificationScene,
    *,
    config: VerificationConfig | None = None,
) -> HypothesisEvaluation:
    """Visible points, inliers, weights and fitness of one hypothesis (§III-F).

    Parameters
    ----------
    model : ModelCloud
        The model's points (object frame, at the verification resolution).
    T_cam_obj : array-like (4, 4)
        The hypothesis pose.
    scene : VerificationScene
        The current view.
    config : VerificationConfig, optional

    Returns
    -------
    HypothesisEvaluation
    """
    cfg = config or VerificationConfig()
    return _evaluate(model, check_transform(T_cam_obj, "T_cam_obj"), scene, cfg)


def _evaluate(
    model: ModelCloud, T: Transform, scene: VerificationScene, cfg: VerificationConfig
) -> HypothesisEvaluation:
    """:func:`evaluate_hypothesis` of a checked pose."""
    vis = _visible(model, T, scene, cfg)
    color_used = bool(cfg.use_color and model.colors is not None and scene._lab is not None)
    n_vis = int(vis.sum())
    empty = np.zeros(0, dtype=np.int64)
    if n_vis == 0:
        return HypothesisEvaluation(
            n_model=len(model),
            n_visible=0,
            n_explained=0,
            fitness=0.0,
            scene_indices=empty,
            scene_weights=np.zeros(0),
            color_used=color_used,
        )
    p = model.points[vis] @ T[:3, :3].T + T[:3, 3]
    n = model.normals[vis] @ T[:3, :3].T
    d, idx = scene._tree.query(p, distance_upper_bound=cfg.inlier_threshold)
    hit = np.isfinite(d) & (d <= cfg.inlier_threshold)
    w = np.zeros(n_vis)
    hi = idx[hit]
    w_hit = np.exp(-(d[hit] ** 2) / (2 * cfg.sigma_xyz**2))
    w_hit *= np.clip(np.einsum("ij,ij->i", n[hit], scene.normals[hi]), 0.0, 1.0)
    lab_vis = None
    if color_used and model._lab is not None and scene._lab is not None:
        lab_vis = model._lab[vis]
        lab_m = lab_vis[hit]
        lab_s = scene._lab[hi]
        dl = lab_m[:, 0] - lab_s[:, 0]
        dab2 = np.sum((lab_m[:, 1:] - lab_s[:, 1:]) ** 2, axis=1)
        w_hit *= np.exp(-(dl**2) / (2 * cfg.sigma_l**2) - dab2 / (2 * cfg.sigma_ab**2))
    w[hit] = w_hit
    partial = np.zeros(len(scene._segment_sizes), dtype=bool)
    # scene points claimed: each scene point within the inlier threshold of a visible model point,
    # weighted by the best model point near it
    centre = T[:3, :3] @ model.centroid + T[:3, 3]
    region = scene.crop(centre, model.radius + cfg.inlier_threshold)
    if len(region):
        mt = cKDTree(p)
        ds, im = mt.query(scene.points[region], distance_upper_bound=cfg.inlier_threshold)
        ok = np.isfinite(ds) & (ds <= cfg.inlier_threshold)
        sidx = region[ok]
        im = im[ok]
        ws = np.exp(-(ds[ok] ** 2) / (2 * cfg.sigma_xyz**2))
        ws *= np.clip(np.einsum("ij,ij->i", n[im], scene.normals[sidx]), 0.0, 1.0)
        if lab_vis is not None and scene._lab is not None:
            lab_m = lab_vis[im]
            lab_s = scene._lab[sidx]
            ws *= np.exp(
                -((lab_m[:, 0] - lab_s[:, 0]) ** 2) / (2 * cfg.sigma_l**2)
                - np.sum((lab_m[:, 1:] - lab_s[:, 1:]) ** 2, axis=1) / (2 * cfg.sigma_ab**2)
            )
    else:
        sidx, ws = empty, np.zeros(0)
    if cfg.smooth_check and scene.segments is not None and len(sidx):
        # smooth-region check: large regions this hypothesis explains only in part do not count
        lab = scene.segments[sidx]
        claimed = np.bincount(lab, minlength=len(partial))
        sizes = scene._segment_sizes
        partial = (sizes >= cfg.smooth_min_points) & (claimed > 0) & (claimed < cfg.smooth_min_ratio * sizes)
        ws = np.where(partial[lab], 0.0, ws)
        bad = partial[scene.segments[hi]]
        w[np.flatnonzero(hit)[bad]] = 0.0
        hit[np.flatnonzero(hit)[bad]] = False
    fitness = float(w.sum() / n_vis)
    return HypothesisEvaluation(
        n_model=len(model),
        n_visible=n_vis,
        n_explained=int(hit.sum()),
        fitness=min(1.0, max(0.0, fitness)),
        scene_indices=np.asarray(sidx, dtype=np.int64),
        scene_weights=np.asarray(ws, dtype=np.float64),
        color_used=color_used,
    )


# ============================================================================ global choice
def _objective(best: FloatArray, unexplained: int, duplicity: int, cfg: VerificationConfig) -> float:
    """The objective of a set of hypotheses: ``best`` is the best weight of each scene point."""
    return float(best.sum() - cfg.unexplained_weight * unexplained - cfg.duplicity_weight * duplicity)


def select_hypotheses(
    evals: Sequence[HypothesisEvaluation],
    n_scene: int,
    *,
    candidates: BoolArray | None = None,
    config: VerificationConfig | None = None,
    rng: np.random.Generator | int | None = None,
) -> BoolArray:
    """The consistent subset of hypotheses: GHV-style local search (see the module docstring).

    Parameters
    ----------
    evals : sequence of HypothesisEvaluation
        One per hypothesis.
    n_scene : int
        Number of scene points (indices in ``scene_indices`` are below it).
    candidates : (h,) bool, optional
        Hypotheses allowed in the solution (those that passed the individual checks); default all.
    config : VerificationConfig, optional
    rng : Generator, int or None
        Order in which equally good moves are tried (STYLE §8).

    Returns
    -------
    ndarray (h,), bool
        The chosen hypotheses.
    """
    cfg = config or VerificationConfig()
    gen = as_rng(rng)
    h = len(evals)
    allowed = np.ones(h, dtype=bool) if candidates is None else np.asarray(candidates, dtype=bool)
    if allowed.shape != (h,):
        raise InputError(f"candidates must have shape ({h},); got {allowed.shape}")
    # Dense rows over the scene of each allowed hypothesis (its weights, 0 where it claims
    # nothing, and its claims), so that a move's objective is a few array operations on rows
    # instead of a scatter of every active hypothesis; the best-weight array and its sum are the
    # same as scattering, so are the objectives (19 → 7 ms per frame at ~25 hypotheses).
    cand = np.flatnonzero(allowed)
    row = np.full(h, -1, dtype=np.int64)
    row[cand] = np.arange(len(cand))
    weight = np.zeros((len(cand), n_scene))
    claim = np.zeros((len(cand), n_scene), dtype=bool)
    for r, k in enumerate(cand):
        e = evals[int(k)]
        np.maximum.at(weight[r], e.scene_indices, e.scene_weights)
        claim[r, e.scene_indices] = True
    claimed = [np.flatnonzero(c) for c in claim]
    unexpl = [e.n_unexplained for e in evals]
    # replace moves only between hypotheses that compete for scene points (GHV); counting common
    # claims with a product of the claim rows (exact: small integers)
    claim_f = claim.astype(np.float64)
    overlap = (claim_f @ claim_f.T) > 0
    active = np.zeros(h, dtype=bool)
    current = 0.0
    order = gen.permutation(h)
    for _ in range(int(cfg.max_moves)):
        best_gain, best_move = 1e-9, None
        on = [int(k) for k in order if active[k]]
        off = [int(k) for k in order if allowed[k] and not active[k]]
        best = weight[row[on]].max(axis=0, initial=0.0)
        claims = claim[row[on]].sum(axis=0)
        unexplained = sum(unexpl[k] for k in on)
        duplicity = int(np.maximum(claims - 1, 0).sum())
        # best weights without each active hypothesis
        without = {i: weight[row[[k for k in on if k != i]]].max(axis=0, initial=0.0) for i in on}
        moves: list[tuple[int, int]] = [(-1, k) for k in off] + [(k, -1) for k in on]  # add / remove
        # replace an active hypothesis by an inactive rival
        moves += [(i, j) for i in on for j in off if overlap[row[i], row[j]]]
        for i, j in moves:  # (removed, added), -1 for none
            b, u, dup = best, unexplained, duplicity
            if i >= 0:  # its claims on points claimed more than once were extra ones
                b, u = without[i], u - unexpl[i]
                dup -= int(np.count_nonzero(claims[claimed[row[i]]] >= 2))
            if j >= 0:  # its claims on points already claimed are extra ones
                c = claims[claimed[row[j]]]
                if i >= 0:
                    c = c - claim[row[i], claimed[row[j]]]
                b, u = np.maximum(b, weight[row[j]]), u + unexpl[j]
                dup += int(np.count_nonzero(c))
            gain = _objective(b, u, dup, cfg) - current
            if gain > best_gain:
                best_gain, best_move = gain, (i, j)
        if best_move is None:
            break
        for m, flag in zip(best_move, (False, True), strict=True):
            if m >= 0:
                active[m] = flag
        current += best_gain
    return active


def verify_hypotheses(
    hypotheses: Sequence[Hypothesis],
    models: dict[str, ModelCloud],
    scene: VerificationScene,
    *,
    config: VerificationConfig | None = None,
    rng: np.random.Generator | int | None = None,
) -> tuple[list[Hypothesis], tuple[str, ...]]:
    """Verify hypotheses against the current view and choose the consistent subset (§III-F).

    Parameters
    ----------
    hypotheses : sequence of Hypothesis
        Candidates in the current camera frame.
    models : dict of str to ModelCloud
        Each hypothesis's model, by name.
    scene : VerificationScene
        The current view.
    config : VerificationConfig, optional
    rng : Generator, int or None
        For the global choice's tie-breaking.

    Returns
    -------
    hypotheses : list of Hypothesis
        The same hypotheses, in order, with ``score``, ``visible_fraction``, ``verified`` and
        ``reason`` filled in.
    notes : tuple of str
        What was switched off (e.g. the colour term without colour).

    Raises
    ------
    InputError
        A hypothesis names a model that is not in ``models``.
    """
    cfg = config or VerificationConfig()
    evals = []
    for i, hyp in enumerate(hypotheses):
        if hyp.model not in models:
            raise InputError(
                f"hypotheses[{i}] is of model {hyp.model!r}, which is not among the models given "
                f"({sorted(models)}); pass its ModelCloud"
            )
        # a Hypothesis's pose was checked when it was made (0.15 ms a check)
        evals.append(_evaluate(models[hyp.model], hyp.T_cam_obj, scene, cfg))
    reasons = []
    for e in evals:
        if e.n_visible < cfg.min_visible_points:
            reasons.append(f"only {e.n_visible} model points visible (< {cfg.min_visible_points})")
        elif e.visible_fraction < cfg.min_visible_fraction:
            reasons.append(f"visible fraction {e.visible_fraction:.2f} < {cfg.min_visible_fraction}")
        elif e.fitness < cfg.min_fitness:
            reasons.append(f"fitness {e.fitness:.2f} < {cfg.min_fitness}")
        else:
            reasons.append("")
    allowed = np.array([r == "" for r in reasons], dtype=bool)
    chosen = (
        select_hypotheses(evals, len(scene), candidates=allowed, config=cfg, rng=rng)
        if len(evals)
        else np.zeros(0, dtype=bool)
    )
    out = []
    for hyp, e, r, c in zip(hypotheses, evals, reasons, chosen, strict=True):
        reason = r or (
            "" if c else "not in the best consistent subset (explains too little or duplicates another)"
        )
        # a copy with the verification filled in, without checking its pose again as
        # dataclasses.replace would (the score is a fitness, in [0, 1])
        v = copy(hyp)
        for name, value in (
            ("score", e.fitness),
            ("visible_fraction", e.visible_fraction),
            ("verified", bool(c)),
            ("reason", reason),
        ):
            object.__setattr__(v, name, value)
        out.append(v)
    notes: list[str] = []
    if not cfg.use_color:
        notes.append("colour term of verification switched off by the configuration")
    elif scene.colors is None:
        notes.append("scene has no colour: colour term of verification off")
    else:
        for name in sorted({h.model for h in hypotheses}):
            m = models[name]
            notes.extend(m.notes)
            if m.colors is None and not m.notes:
                notes.append(f"model {name!r} has no colour: colour term off for it")
    return out, tuple(notes)
