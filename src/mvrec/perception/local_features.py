"""The single-view local-feature front end of the temporal-integration pipeline (§III-C).

One call turns a view into what the rest of the pipeline needs:

* :func:`analyse_frame` — an RGB-D :class:`~mvrec.data.Frame`: distance filter (2.5 m along
  the optical axis), normals on the organised cloud facing the sensor, a dense cloud at 5 mm
  resolution, 3-D keypoints (uniform sampling or ISS) with SHOT (and/or FPFH) descriptors, and
  SIFT keypoints on the RGB image lifted to 3-D through the depth, as in the paper (SIFT +
  SHOT).  Without ``rgb`` the SIFT kind and the colours switch off and ``notes`` says so.
* :func:`analyse_cloud` — an unorganised or organised cloud with no image (a laser scan, a PCD
  scene, a model scan): geometric descriptors only, normals towards ``viewpoint``.
* :func:`frame_from_organised_cloud` — an organised RGB-D cloud as recorded by PCL/V4R
  (H × W points with colours) turned back into a :class:`~mvrec.data.Frame` (pinhole
  intrinsics fitted to the points), so that SIFT can run on it through :func:`analyse_frame`.

Both return a :class:`LocalView` holding the :class:`~mvrec.perception.correspondences.FeatureSet`
(keypoints, normals, descriptors, notes) and the :class:`DenseCloud` (points, normals, optional
colours at ``config.cloud_resolution``) that hypothesis verification scores against and the
correspondence memory registers views with.  :func:`frame_features` and
:func:`cloud_features` return the feature set alone.

Descriptor rows and kinds: a :class:`FeatureSet` has one row per keypoint for every kind.
SIFT keypoints carry only a SIFT descriptor and 3-D keypoints only SHOT/FPFH, as in V4R's
separate SIFT and SHOT pipelines (research/anchors.md §1.2); the row of a kind a keypoint does
not have is all zeros, which no real SIFT, SHOT or FPFH descriptor is (they are normalised),
and :func:`mvrec.perception.matching.match_features` skips all-zero rows on both sides.
Keypoints come first SIFT, then 3-D; ``notes`` records the counts.

Cost, measured on this project's 2-core VM shared with other jobs (median of 3 runs, three
repetitions, wall ≈ CPU seconds, 2026-12-12): a simulated 640 × 480 table-top frame (8 objects
on a table, 177 k valid pixels → 46 k points at 5 mm; 772 SIFT keypoints, 3,848 uniform
keypoints of which 1,018 survive the planar filter) takes 0.51–0.54 s with SIFT + SHOT:
normals 0.10–0.14, dense cloud 0.05–0.07, SIFT 0.10–0.14, uniform sampling and planar filter
0.07–0.09, SHOT 0.12–0.14 s.  SHOT alone for 2,000 keypoints on a 50 k-point surface (4 cm
support): 0.19–0.29 s.  FPFH (Open3D) costs 1.5–3 s more on that frame: not a default.
Since then the normals are computed component-wise on the whole image instead of
through boolean gathers: 52 ms CPU against 95–108 ms before on a 640 × 480 frame, the same
normals bit for bit.

References
----------
Fäulhammer et al., ICRA 2015, §III-C, §IV; V4R defaults in research/anchors.md §1.3.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, check_finite, check_positive, check_transform, is_count, readonly
from mvrec._config_json import config_from_json
from mvrec._typing import FloatArray
from mvrec.data.frame import Frame
from mvrec.errors import ConfigError, Failed, InputError
from mvrec.geometry import (
    CameraIntrinsics,
    estimate_normals,
    orient_normals_towards,
    points_from_depth,
    voxel_downsample,
)
from mvrec.perception.correspondences import FeatureSet
from mvrec.perception.descriptors import (
    FPFH_BINS,
    SHOT_BINS,
    SIFT_BINS,
    detect_sift,
    fpfh_descriptors,
    shot_descriptors,
)
from mvrec.perception.keypoints import (
    curvature,
    distance_filter,
    iss_keypoints,
    lift_pixels,
    organised_normals,
    uniform_keypoints,
)

__all__ = [
    "DESCRIPTOR_SIZES",
    "DenseCloud",
    "FrontEndConfig",
    "LocalView",
    "analyse_cloud",
    "analyse_frame",
    "cloud_features",
    "frame_features",
    "frame_from_organised_cloud",
]

DESCRIPTOR_SIZES = {"sift": SIFT_BINS, "shot": SHOT_BINS, "fpfh": FPFH_BINS}
"""Length of each descriptor kind."""
_GEOMETRIC = ("shot", "fpfh")


@dataclass(frozen=True, slots=True, kw_only=True)
class FrontEndConfig:
    """Parameters of the local-feature front end (units, defaults, sources).

    Attributes
    ----------
    descriptors : tuple of str, default ("sift", "shot")
        Descriptor kinds, any of ``"sift"``, ``"shot"``, ``"fpfh"``.  The paper uses SIFT and
        SHOT (§III-A, §IV); FPFH is Open3D's alternative.
    keypoints : {"uniform", "iss"}, default "uniform"
        Detector of the 3-D keypoints that carry the geometric descriptors.  V4R's shipped SHOT
        configuration uses uniform sampling (``shot_keypoint_extractor_method_`` 1) and the
        multi-view app ``UniformSamplingExtractor(0.02)`` (research/anchors.md §1.3).
    uniform_leaf : float, default 0.02
        Metres; voxel side of uniform sampling (V4R multi-view app).
    support_radius : float, default 0.04
        Metres; SHOT support (and frame) radius and FPFH radius (V4R
        ``keypoint_support_radii`` {0.04, 0.08}, the smaller one).
    max_depth : float, default 2.5
        Metres along the optical axis; the distance filter of §III-C.
    cloud_resolution : float, default 0.005
        Metres; voxel side of the dense cloud that descriptors are computed on and that
        verification uses (the paper's verification resolution, 5 mm, §IV).
    normal_window : int, default 7
        Pixels; averaging window of the organised-cloud normals
        (:func:`mvrec.perception.keypoints.organised_normals`).
    max_depth_change : float, default 0.02
        Metres; depth jumps not smoothed across by the organised normals (V4R 0.02).
    normal_radius : float, default 0.015
        Metres; neighbourhood of the Open3D normals of unorganised clouds (3 × the dense
        resolution: about 28 neighbours on a 5 mm grid).
    normal_k : int, default 30
        At most this many neighbours for those normals.
    iss_salient_radius, iss_non_max_radius : float, default 0.02
        Metres; ISS radii (with ``keypoints="iss"``).
    sift_features : int, default 0
        Best SIFT keypoints kept per image; 0 = all (OpenCV default).
    sift_contrast_threshold : float, default 0.04
        OpenCV's SIFT contrast threshold (its default).
    sift_border_px : int, default 0
        SIFT keypoints closer than this (pixels) to a pixel without depth are not detected
        (V4R's ``filter_border_pts`` / ``boundary_width``, anchors §1.3).  0 for scenes; the
        model database uses 4 on its rendered views, whose background is empty, so that model
        descriptors do not describe the background (:class:`~mvrec.pipelines.feature_database.TrainingConfig`).
    planar_threshold : float, default 0.02
        3-D keypoints whose support (``support_radius``) has a surface variation
        ``λ0/(λ0+λ1+λ2)`` below this are dropped as planar (V4R's SHOT configuration:
        ``filter_planar`` 1, threshold 0.02, support 0.04 m; research/anchors.md §1.3).  0 keeps
        them all.  Without it a table top gives thousands of SHOT keypoints that match any flat
        face of any model (measured: 2,955 SHOT matches to a box model on a simulated table
        view, 8 of them correct).
    min_neighbors : int, default 5
        SHOT keypoints with fewer support points get no descriptor (PCL: 5).
    fpfh_max_nn : int, default 100
        Neighbours at most for FPFH (Open3D's tutorials).
    """

    descriptors: tuple[str, ...] = ("sift", "shot")
    keypoints: str = "uniform"
    uniform_leaf: float = 0.02
    support_radius: float = 0.04
    max_depth: float = 2.5
    cloud_resolution: float = 0.005
    normal_window: int = 7
    max_depth_change: float = 0.02
    normal_radius: float = 0.015
    normal_k: int = 30
    iss_salient_radius: float = 0.02
    iss_non_max_radius: float = 0.02
    sift_features: int = 0
    sift_contrast_threshold: float = 0.04
    sift_border_px: int = 0
    planar_threshold: float = 0.02
    min_neighbors: int = 5
    fpfh_max_nn: int = 100

    def __post_init__(self) -> None:
        kinds = tuple(str(k) for k in self.descriptors)
        bad = [k for k in kinds if k not in DESCRIPTOR_SIZES]
        if bad or not kinds or len(set(kinds)) != len(kinds):
            raise ConfigError(
                f"descriptors must be distinct kinds among {sorted(DESCRIPTOR_SIZES)}; got {self.descriptors!r}"
            )
        object.__setattr__(self, "descriptors", kinds)
        if self.keypoints not in ("uniform", "iss"):
            raise ConfigError(f"keypoints must be 'uniform' or 'iss'; got {self.keypoints!r}")
        for name in (
            "uniform_leaf",
            "support_radius",
            "max_depth",
            "cloud_resolution",
            "max_depth_change",
            "normal_radius",
            "iss_salient_radius",
            "iss_non_max_radius",
            "sift_contrast_threshold",
        ):
            check_positive(getattr(self, name), name)
        for name in ("normal_k", "min_neighbors", "fpfh_max_nn"):
            v = getattr(self, name)
            if not is_count(v, 3):
                raise ConfigError(f"{name} must be an integer ≥ 3; got {v!r}")
        w = self.normal_window
        if not is_count(w, 3) or w % 2 == 0:
            raise ConfigError(f"normal_window must be an odd integer ≥ 3 pixels; got {w!r}")
        if not 0.0 <= check_finite(self.planar_threshold, "planar_threshold") < 1.0 / 3.0:
            raise ConfigError(f"planar_threshold must lie in [0, 1/3); got {self.planar_threshold!r}")
        for name in ("sift_features", "sift_border_px"):
            v = getattr(self, name)
            if not is_count(v, 0):
                raise ConfigError(f"{name} must be an integer ≥ 0; got {v!r}")

    def to_json(self) -> str:
        """The configuration as JSON."""
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> FrontEndConfig:
        """Inverse of :meth:`to_json`; a field left out takes its default
        (:func:`mvrec._config_json.config_from_json`; ConfigError on a bad key or value)."""
        return config_from_json(cls, text)

    def params(self) -> dict[str, object]:
        """Every parameter as a plain dict (for cache keys)."""
        return asdict(self)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DenseCloud:
    """A view's (or a model's) surface at a fixed resolution, for verification and registration.

    Attributes
    ----------
    points : (M, 3) float64
        Metres, in the camera frame (scene) or the object frame (model).
    normals : (M, 3) float64
        Unit normals: towards the sensor for a scene, outward for a model.
    colors : (M, 3) uint8, optional
        RGB; ``None`` when the source had no colour (the colour terms of verification are then
        off).
    resolution : float
        Voxel side the cloud was down-sampled at (metres).
    """

    points: FloatArray
    normals: FloatArray
    colors: np.ndarray | None = None
    resolution: float = 0.005

    def __post_init__(self) -> None:
        p = np.asarray(check_array(self.points, "points", shape=(None, 3), finite=True))
        n = np.asarray(check_array(self.normals, "normals", shape=(len(p), 3), finite=True))
        object.__setattr__(self, "points", readonly(p))
        object.__setattr__(self, "normals", readonly(n))
        if self.colors is not None:
            c = np.asarray(self.colors)
            if c.shape != (len(p), 3) or c.dtype != np.uint8:
                raise InputError(f"colors must be ({len(p)}, 3) uint8; got {c.shape} {c.dtype}")
            object.__setattr__(self, "colors", readonly(c))
        object.__setattr__(self, "resolution", check_positive(self.resolution, "resolution"))

    def __len__(self) -> int:
        return len(self.points)

    def transformed(self, T_new_old: ArrayLike) -> DenseCloud:
        """The cloud moved into another frame by the rigid transform ``T_new_old`` (a pose;
        normals rotated).

        Raises
        ------
        InputError
            If ``T_new_old`` is not rigid (:func:`mvrec._checks.check_transform`): its rotation
            part is what turns the normals, which a scaled or sheared matrix would leave
            non-unit and a mirror would turn inwards.  For a change of units, scale the points
            themselves.
        """
        T = check_transform(T_new_old, "T_new_old")
        return DenseCloud(
            points=self.points @ T[:3, :3].T + T[:3, 3],
            normals=self.normals @ T[:3, :3].T,
            colors=self.colors,
            resolution=self.resolution,
        )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class LocalView:
    """What the front end extracts from one view: keypoint features and the dense cloud.

    Attributes
    ----------
    features : FeatureSet
        Keypoints (SIFT first, then 3-D), normals and descriptors; ``features.notes`` says
        what was switched off.
    cloud : DenseCloud
        The filtered surface at ``config.cloud_resolution``.
    timings : dict of str to float
        Seconds per stage (``normals``, ``cloud``, ``keypoints``, ``shot``, ``fpfh``, ``sift``).
    """

    features: FeatureSet
    cloud: DenseCloud
    timings: dict[str, float]


def _config(config: FrontEndConfig | None) -> FrontEndConfig:
    if config is None:
        return FrontEndConfig()
    if not isinstance(config, FrontEndConfig):
        raise InputError(f"config must be a FrontEndConfig; got {type(config).__name__}")
    return config


def _dense(
    points: FloatArray, normals: FloatArray | None, colors: np.ndarray | None, resolution: float
) -> tuple[FloatArray, FloatArray | None, np.ndarray | None]:
    """Voxel-average points, normals (renormalised) and colours."""
    extra = []
    if normals is not None:
        extra.append(normals)
    if colors is not None:
        extra.append(colors.astype(np.float64))
    cent, avg, _ = voxel_downsample(points, resolution, colors=np.hstack(extra) if extra else None)
    nrm = col = None
    if normals is not None and avg is not None:
        nrm = avg[:, :3]
        ln = np.linalg.norm(nrm, axis=1)
        ok = ln > 1e-9
        cent, nrm, avg = cent[ok], nrm[ok] / ln[ok, None], avg[ok]
    if colors is not None and avg is not None:
        col = np.clip(np.rint(avg[:, -3:]), 0, 255).astype(np.uint8)
    return cent, nrm, col


def _sift_mask(valid: np.ndarray, cfg: FrontEndConfig) -> np.ndarray:
    """Pixels where SIFT may detect: valid depth, at least ``sift_border_px`` from invalid pixels."""
    if cfg.sift_border_px <= 0:
        return valid
    import cv2

    size = 2 * int(cfg.sift_border_px) + 1
    kernel = np.ones((size, size), np.uint8)
    eroded = cv2.erode(valid.astype(np.uint8), kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return np.asarray(eroded, dtype=bool)


def _geometric(
    cloud: DenseCloud, cfg: FrontEndConfig, timings: dict[str, float]
) -> tuple[FloatArray, FloatArray, dict[str, np.ndarray]]:
    """3-D keypoints on the dense cloud and their geometric descriptors."""
    import time

    kinds = [k for k in cfg.descriptors if k in _GEOMETRIC]
    if not kinds or len(cloud) == 0:
        return (
            np.zeros((0, 3)),
            np.zeros((0, 3)),
            {k: np.zeros((0, DESCRIPTOR_SIZES[k]), np.float32) for k in kinds},
        )
    t0 = time.perf_counter()
    if cfg.keypoints == "uniform":
        idx = uniform_keypoints(cloud.points, cfg.uniform_leaf)
    else:
        idx = iss_keypoints(
            cloud.points, salient_radius=cfg.iss_salient_radius, non_max_radius=cfg.iss_non_max_radius
        )
    if cfg.planar_threshold > 0 and len(idx):
        # support at twice the cloud's resolution: 4× cheaper, nearly the same keypoints
        # (1,018 against 993 kept of 3,848 on the simulated table view of the module docstring)
        coarse, _, _ = voxel_downsample(cloud.points, 2.0 * cfg.cloud_resolution)
        curv = curvature(cloud.points[idx], coarse, cfg.support_radius)
        idx = idx[curv >= cfg.planar_threshold]  # V4R filter_planar
    timings["keypoints"] = time.perf_counter() - t0
    kp, kn = cloud.points[idx], cloud.normals[idx]
    desc: dict[str, np.ndarray] = {}
    if "shot" in kinds:
        t0 = time.perf_counter()
        desc["shot"] = shot_descriptors(
            kp, kn, cloud.points, cloud.normals, radius=cfg.support_radius, min_neighbors=cfg.min_neighbors
        )
        timings["shot"] = time.perf_counter() - t0
    if "fpfh" in kinds:
        t0 = time.perf_counter()
        desc["fpfh"] = fpfh_descriptors(
            cloud.points, cloud.normals, idx, radius=cfg.support_radius, max_nn=cfg.fpfh_max_nn
        )
        timings["fpfh"] = time.perf_counter() - t0
    # keep keypoints that got at least one descriptor
    has = np.zeros(len(idx), dtype=bool)
    for d in desc.values():
        has |= np.any(d != 0, axis=1)
    return kp[has], kn[has], {k: d[has] for k, d in desc.items()}


def _assemble(
    cfg: FrontEndConfig,
    sift: tuple[FloatArray, FloatArray, np.ndarray] | None,
    geo: tuple[FloatArray, FloatArray, dict[str, np.ndarray]],
    notes: list[str],
) -> FeatureSet:
    """One FeatureSet: SIFT keypoints first, then 3-D keypoints; absent kinds are zero rows."""
    sp, sn, sd = sift if sift is not None else (np.zeros((0, 3)), np.zeros((0, 3)), None)
    gp, gn, gd = geo
    ns, ng = len(sp), len(gp)
    descs: dict[str, np.ndarray] = {}
    for kind in cfg.descriptors:
        size = DESCRIPTOR_SIZES[kind]
        if kind == "sift" and sd is None:
            continue
        arr = np.zeros((ns + ng, size), dtype=np.float32)
        if kind == "sift" and sd is not None:
            arr[:ns] = sd
        elif kind in gd:
            arr[ns:] = gd[kind]
        descs[kind] = arr
    notes.append(f"{ns} SIFT keypoints, {ng} {cfg.keypoints} 3-D keypoints")
    return FeatureSet(
        points=np.concatenate([sp, gp]),
        normals=np.concatenate([sn, gn]),
        descriptors=descs,
        notes=tuple(notes),
    )


def analyse_frame(
    frame: Frame, *, config: FrontEndConfig | None = None, points: ArrayLike | None = None
) -> LocalView:
    """Front end of one RGB-D frame: keypoint features and dense cloud, camera frame.

    Parameters
    ----------
    frame : Frame
        Needs ``depth``; ``rgb`` is optional (without it SIFT and colours are off).
    config : FrontEndConfig, optional
        Default :class:`FrontEndConfig` (SIFT + SHOT, uniform 2 cm keypoints, 4 cm support,
        2.5 m distance filter).
    points : array-like, shape (H, W, 3), optional
        The organised camera-frame cloud to analyse instead of the back-projection of
        ``frame.depth`` (metres, NaN where there is no point), for a caller that has it already:
        ``distance_filter(points_from_depth(frame.depth, frame.intrinsics), config.max_depth)``,
        possibly with points removed (featint passes it without the support plane).  By default
        computed here.

    Returns
    -------
    LocalView
        Features and cloud in the camera frame (metres); normals face the sensor.  A frame
        with no valid depth within range gives empty ones and a note, not an error.

    Raises
    ------
    InputError
        If ``frame`` is not a :class:`Frame` or has no depth image, or ``points`` does not have
        the depth image's shape.
    """
    import time

    cfg = _config(config)
    if not isinstance(frame, Frame):
        raise InputError(f"frame must be a mvrec.data.Frame; got {type(frame).__name__}")
    if frame.depth is None:
        raise InputError(
            "frame has no depth image; the local-feature front end needs RGB-D frames "
            "(use analyse_cloud for a point cloud)"
        )
    timings: dict[str, float] = {}
    notes: list[str] = []
    t0 = time.perf_counter()
    if points is None:
        pts = distance_filter(points_from_depth(frame.depth, frame.intrinsics), cfg.max_depth)  # §III-C
    else:
        pts = check_array(points, "points", shape=(*frame.depth.shape, 3))
    nrm = organised_normals(pts, window=cfg.normal_window, max_depth_change=cfg.max_depth_change)
    timings["normals"] = time.perf_counter() - t0
    valid = np.all(np.isfinite(nrm), axis=2)
    t0 = time.perf_counter()
    rgb = frame.rgb
    if rgb is None:
        notes.append("no colour image: SIFT and colour terms off (geometric descriptors only)")
    cp, cn, cc = _dense(pts[valid], nrm[valid], None if rgb is None else rgb[valid], cfg.cloud_resolution)
    cloud = DenseCloud(
        points=cp,
        normals=cn if cn is not None else np.zeros((0, 3)),
        colors=cc,
        resolution=cfg.cloud_resolution,
    )
    timings["cloud"] = time.perf_counter() - t0
    if not valid.any():
        notes.append(f"no valid depth with a normal within {cfg.max_depth} m")
    sift = None
    if "sift" in cfg.descriptors and rgb is not None:
        t0 = time.perf_counter()
        uv, desc = detect_sift(
            rgb,
            n_features=cfg.sift_features,
            contrast_threshold=cfg.sift_contrast_threshold,
            mask=_sift_mask(valid, cfg),
        )
        kept, sp, sn = lift_pixels(uv, pts, nrm)
        sift = (sp, sn, desc[kept])
        timings["sift"] = time.perf_counter() - t0
    geo = _geometric(cloud, cfg, timings)
    return LocalView(features=_assemble(cfg, sift, geo, notes), cloud=cloud, timings=timings)


def analyse_cloud(
    points: ArrayLike,
    normals: ArrayLike | None = None,
    colors: ArrayLike | None = None,
    *,
    viewpoint: ArrayLike | None = (0.0, 0.0, 0.0),
    config: FrontEndConfig | None = None,
) -> LocalView:
    """Front end of a point cloud without an image (laser scan, PCD scene, model scan).

    Parameters
    ----------
    points : array-like, shape (n, 3) or (H, W, 3)
        Metres; NaN points are dropped.  An organised (H, W, 3) cloud is taken to be in a
        camera frame and gets the distance filter along z (§III-C: points with
        ``z > max_depth`` are dropped; z ≤ 0 is kept, as a range grid in a scanner's frame has
        it); an unorganised one has no optical axis and is used as it is (a note says so).
    normals : array-like, same shape, optional
        Unit normals; estimated with Open3D (radius ``config.normal_radius``) if omitted.
    colors : array-like, same leading shape, 3, uint8, optional
        RGB, kept in the dense cloud for the colour terms of verification.
    viewpoint : array-like (3,) or None, default origin
        Normals (given or estimated) are flipped towards it: the sensor for a scene, the
        scanner for a single model scan.  ``None`` keeps the given normals as they are (e.g.
        outward normals of a model sampled from a mesh) and then needs ``normals``.
    config : FrontEndConfig, optional

    Returns
    -------
    LocalView
        Geometric descriptors only (SIFT needs an image; ``notes`` says so), in the cloud's
        frame.

    Raises
    ------
    InputError
        On bad shapes, or ``viewpoint=None`` without ``normals``.
    """
    import time

    cfg = _config(config)
    p = np.asarray(points, dtype=np.float64)
    if p.ndim not in (2, 3) or p.shape[-1] != 3:
        raise InputError(f"points must have shape (n, 3) or (H, W, 3); got {p.shape}")
    lead = p.shape[:-1]
    n_in = None if normals is None else check_array(normals, "normals", shape=p.shape)
    c_in = None
    if colors is not None:
        c_in = np.asarray(colors)
        if c_in.shape != (*lead, 3) or c_in.dtype != np.uint8:
            raise InputError(
                f"colors must be uint8 with shape {(*lead, 3)} like points; got {c_in.dtype} {c_in.shape}"
            )
    if viewpoint is None and n_in is None:
        raise InputError(
            "viewpoint=None keeps given normals as they are, so normals are required; "
            "pass normals or the sensor viewpoint"
        )
    vp = None if viewpoint is None else check_array(viewpoint, "viewpoint", shape=(3,), finite=True)
    notes: list[str] = []
    timings: dict[str, float] = {}
    if p.ndim == 3:
        # §III-C along z; only the far cut: a range grid in a scanner frame may have z ≤ 0
        p = p.copy()
        with np.errstate(invalid="ignore"):
            p[p[..., 2] > cfg.max_depth] = np.nan
    else:
        notes.append("unorganised cloud: no distance filter (no optical axis)")
    ok = np.all(np.isfinite(p), axis=-1)
    if n_in is not None:
        ok &= np.all(np.isfinite(n_in), axis=-1)
    pf = p[ok]
    nf = None if n_in is None else n_in[ok]
    cf = None if c_in is None else c_in[ok]
    if "sift" in cfg.descriptors:
        notes.append("no image: SIFT off (geometric descriptors only)")
    if cf is None:
        notes.append("no colour: colour terms off")
    t0 = time.perf_counter()
    cp: FloatArray
    cn: FloatArray | None
    cc: np.ndarray | None
    if len(pf) == 0:
        cp, cn, cc = np.zeros((0, 3)), np.zeros((0, 3)), None
        notes.append("no valid points")
    else:
        cp, cn, cc = _dense(pf, nf, cf, cfg.cloud_resolution)
    timings["cloud"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if cn is None and len(cp) < 3:
        cp, cn, cc = np.zeros((0, 3)), np.zeros((0, 3)), None
        notes.append("fewer than 3 points: no normals")
    elif cn is None:
        cn = estimate_normals(cp, k=cfg.normal_k, radius=cfg.normal_radius, viewpoint=vp)
    elif vp is not None and len(cp):
        cn = orient_normals_towards(cp, cn, vp)
    timings["normals"] = time.perf_counter() - t0
    cloud = DenseCloud(points=cp, normals=cn, colors=cc, resolution=cfg.cloud_resolution)
    geo = _geometric(cloud, cfg, timings)
    return LocalView(features=_assemble(cfg, None, geo, notes), cloud=cloud, timings=timings)


def frame_from_organised_cloud(
    points: ArrayLike,
    colors: ArrayLike | None = None,
    *,
    mask: ArrayLike | None = None,
    max_residual_px: float = 0.5,
) -> Frame | Failed:
    """An organised camera-frame cloud (PCL/V4R layout) as an RGB-D :class:`~mvrec.data.Frame`.

    The pinhole intrinsics are fitted by least squares to ``u = fx·x/z + cx`` and
    ``v = fy·y/z + cy`` over the valid pixels (u = column, v = row); the depth image is the
    points' z (0 where a point is missing or outside ``mask``).

    Parameters
    ----------
    points : array-like, shape (H, W, 3)
        Camera-frame points in metres, NaN = missing.
    colors : array-like, shape (H, W, 3), uint8, optional
        The RGB image.
    mask : array-like, shape (H, W), bool, optional
        Pixels to keep (e.g. a training view's object indices); others get no depth.
    max_residual_px : float, default 0.5
        Largest RMS reprojection residual (pixels) accepted for the fitted camera.

    Returns
    -------
    Frame or Failed
        ``Failed`` (falsy) when fewer than 10 valid points exist or the cloud is not a pinhole
        projection within ``max_residual_px`` (e.g. a laser range grid).
    """
    p = check_array(points, "points")
    if p.ndim != 3 or p.shape[2] != 3:
        raise InputError(f"points must be an organised (H, W, 3) cloud; got shape {p.shape}")
    H, W = p.shape[:2]
    with np.errstate(invalid="ignore"):
        valid = np.all(np.isfinite(p), axis=2) & (p[..., 2] > 0)
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != (H, W):
            raise InputError(f"mask must have shape {(H, W)} like points; got {m.shape}")
        valid &= m
    rgb = None
    if colors is not None:
        c = np.asarray(colors)
        if c.shape != (H, W, 3) or c.dtype != np.uint8:
            raise InputError(f"colors must be ({H}, {W}, 3) uint8; got {c.shape} {c.dtype}")
        rgb = c
    if valid.sum() < 10:
        return Failed(f"only {int(valid.sum())} valid points: cannot fit a camera")
    v_idx, u_idx = np.nonzero(valid)
    q = p[valid]
    fit = []
    for coord, pix in ((q[:, 0] / q[:, 2], u_idx), (q[:, 1] / q[:, 2], v_idx)):
        A = np.column_stack([coord, np.ones(len(coord))])
        sol, *_ = np.linalg.lstsq(A, pix.astype(np.float64), rcond=None)
        rms = float(np.sqrt(np.mean((A @ sol - pix) ** 2)))
        if not (sol[0] > 0 and rms <= max_residual_px):
            return Failed(f"not a pinhole projection (RMS residual {rms:.2f} px, focal {sol[0]:.1f})")
        fit.append(sol)
    K = CameraIntrinsics(fx=fit[0][0], fy=fit[1][0], cx=fit[0][1], cy=fit[1][1], width=W, height=H)
    depth = np.where(valid, np.nan_to_num(p[..., 2]), 0.0).astype(np.float32)
    return Frame(t=0.0, observer="cloud", intrinsics=K, rgb=rgb, depth=depth)


def frame_features(frame: Frame, *, config: FrontEndConfig | None = None) -> FeatureSet:
    """Keypoint features of an RGB-D frame (camera frame); see :func:`analyse_frame`."""
    return analyse_frame(frame, config=config).features


def cloud_features(
    points: ArrayLike,
    normals: ArrayLike | None = None,
    colors: ArrayLike | None = None,
    *,
    viewpoint: ArrayLike | None = (0.0, 0.0, 0.0),
    config: FrontEndConfig | None = None,
) -> FeatureSet:
    """Keypoint features of a point cloud without an image; see :func:`analyse_cloud`."""
    return analyse_cloud(points, normals, colors, viewpoint=viewpoint, config=config).features
