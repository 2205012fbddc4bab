"""Segmentation of a depth image by its CAT features (ignorance DST paper, §4).

The paper's pipeline, step by step (:func:`segment_cat`):

1. CAT features per pixel (:func:`mvrec.perception.cat.cat_features`).
2. The three features as 8-bit "colours" on the depth image (:func:`cat_feature_map`):
   convexity C linearly from [−``convexity_range``, +``convexity_range``] m⁻¹ to 0..255 (0 m⁻¹
   at 127.5), anisotropy A from [0, ``anisotropy_range``] rad, inclination θ from [0, π] rad;
   values outside are clipped.  The paper gives no ranges; these cover the simulated office
   objects (a cup of radius 4 cm has C ≈ 25 m⁻¹, a chair leg's A reaches 1.5 rad).
3. A 5×5 median filter (``median_size``; not in the paper, see there), then OpenCV
   ``pyrMeanShiftFiltering`` with spatial window 10 px and colour window 20 (paper).
4. Canny on the filtered 3-channel map (OpenCV takes the largest gradient over the channels;
   thresholds ``canny_low``/``canny_high``, not given in the paper), plus every pixel without
   features (no depth, depth discontinuities) as an edge; Canny's own edges within 2 px of
   such pixels are ignored (they only mark the step to "no features", and would erode a part
   a few pixels wide).  Pixels on either side of a depth step are edges too (``depth_jump``;
   not in the paper, whose CAT maps came from fused clouds: see there).
5. Morphological closing of the edges with a 3×3 square (paper).
6. Segments = 4-connected components of the non-edge pixels (OpenCV
   ``connectedComponentsWithStats``); those under 100 px are dropped (paper).
7. Optional, off by default (``support_segments``; not in the paper): compact clusters of
   points standing on horizontal supports (:func:`support_clusters`) become segments of their
   own and take their pixels from those of step 6.

Each :class:`Segment` carries its pixels, 3-D points, mean distance, physical area, whether it
touches the image border (so a cut part is known), and its normalised CAT histogram
(:func:`cat_histogram`: ``histogram_bins`` bins per feature over the 8-bit values of step 2,
the three marginals concatenated and the whole normalised to sum 1), which
:mod:`mvrec.perception.part_hypotheses` compares with the model parts' (eq. 11).

Cost (wall time of :func:`segment_cat` with the CAT features, simulated office frames, a
2-core VM shared with other jobs at a load average of 5–7, 2026-12-12): 0.34–0.39 s at
320×240, 1.3–1.5 s at 640×480, of which OpenCV's mean shift with the paper's 10 px window is
most of it (0.59 s of 0.71 s under cProfile, features given, at 640×480).

What it achieves on single simulated Kinect frames (five office scenes of
:mod:`mvrec.sim.office`, seed 1, 2026-12-12): at 320×240, 153 segments (104 of background),
58 % of the known objects' pixels in segments, and on average 23 % of a part's pixels (parts
≥ 150 px) in segments that are ≥ 60 % that part; at 640×480, 249 segments (83 of background),
69 % and 31 %.  The rest are thin structures (legs are mostly lost), depth-edge bands and
parts under 100 px (a mouse or pencil case 2–3 m away covers 30–280 px at 320×240).  The
paper does not give its image size (Kinect, so presumably 640×480); on images sub-sampled
by s, ``min_pixels = 100/s²`` keeps the same physical size.

On real Kinect frames (the six organised mOSD table tops in ``../shared/data/osd_mosd_subset``,
31 boxes, cylinders and household objects 0.5–1.7 m away, gravity from the table's normal,
defaults, 2026-12-22; ``tests/perception/test_cat_segmentation.py``): at 320×240, 29 of the 31
objects have a segment that is ≥ 60 % that object, and such segments hold on average 30 % of an
object's pixels (at 640×480: 31 of 31, 43 %).  Small objects fare worst, as the small office
objects do in the simulator: of the 7 under 1300 px at 320×240, 4 have at most 10 % of their
pixels in such segments.  The table has median C within ±0.11 m⁻¹ and median θ of 2–4° in
every scene.  A real mug is split as the simulated cups are (PCL's
``table_scene_mug_stereo_textured.pcd``, 0.73 m away, f = 482 px at 320×240, no ground truth, by
eye): three segments of 142–244 px on it, the rest edges or pieces under 100 px.

References
----------
``papers/ignorance_dempster_shafer_scene_understanding``, §4 (segmentation paragraph);
DESIGN §4.4.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, check_positive, is_count, readonly
from mvrec._typing import BoolArray, FloatArray, IntArray, Points3D, UInt8Array
from mvrec.errors import ConfigError, InputError
from mvrec.geometry import CameraIntrinsics, plane_basis
from mvrec.perception.cat import CatConfig, CatFeatures, cat_features
from mvrec.perception.segmentation import SegmentationConfig, SupportPlane, _refit, segment_clusters

__all__ = [
    "CatSegmentation",
    "CatSegmentationConfig",
    "Segment",
    "cat_feature_map",
    "cat_histogram",
    "segment_cat",
    "segments_from_labels",
    "support_clusters",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class CatSegmentationConfig:
    """Parameters of :func:`segment_cat`.

    Attributes
    ----------
    cat : CatConfig, default CatConfig()
        CAT feature parameters (radius R, directions, normals).
    convexity_range : float, default 40.0
        C in [−range, +range] m⁻¹ maps to 0..255 (step 2; not in the paper).
    anisotropy_range : float, default 1.5
        A in [0, range] rad maps to 0..255 (step 2; not in the paper).
    spatial_radius : float, default 10
        Mean-shift spatial window radius, pixels (paper §4).
    color_radius : float, default 20
        Mean-shift colour window radius, 8-bit levels (paper §4).
    median_size : int, default 5
        Side of a median filter applied to the 8-bit map before the mean shift, pixels; 0 or 1
        switches it off.  Not in the paper, which segmented KinectFusion clouds: on single
        simulated Kinect frames the anisotropy of thin parts is noisy at the pixel level (a
        chair leg 2.3 m away kept 0 % of its pixels in segments of ≥ 100 px without it, 22 %
        with it; the chair seat 48 % → 63 %).
    depth_jump, depth_jump_rel : float, default 0.02, 0.02
        Two 4-neighbours whose depths differ by more than ``depth_jump + depth_jump_rel · z``
        (metres) are both edges (not in the paper: a table top and the floor behind it have the
        same CAT features, and without this one segment covered both).
    canny_low, canny_high : float, default 40, 80
        Canny hysteresis thresholds on the filtered map, in its 8-bit levels (not in the paper; after mean shift the
        regions are flat; 20/40 split more on noise and covered parts a little less).
    closing_size : int, default 3
        Side of the square structuring element of the closing, pixels (paper §4).
    min_pixels : int, default 100
        Segments smaller than this are dropped, pixels (paper §4: "area threshold of 100 pixels").
    histogram_bins : int, default 16
        Bins per feature of the CAT histogram (so 48 values; not in the paper).
    border_margin : int, default 5
        A segment with a pixel within this many pixels of the image border touches it (the
        CAT features need neighbours, so the outermost ``normal_step`` pixels have none).
    support_segments : bool, default False
        Add segments from geometry (step 7, :func:`support_clusters`; not in the paper): each
        compact cluster of points standing on a horizontal support (a desk top) becomes one
        segment and takes its pixels from the CAT segments.  For small objects (cups, mice)
        that the CAT edges cut into pieces under ``min_pixels``: with it, seed 1's training
        scenes give cups 7 and mice 4 training segments (none without), and every class is
        trained.  Off by default: on the held-out seeds 1 and 2 of ``mvrec bench ignorance``
        the full system finds more small objects but calls lookalikes (mugs, bottles, boxes)
        cups, so its E2 rises (0.177 → 0.239, 0.232 → 0.259; E1 0.691 → 0.675, 0.756 →
        0.756); figures in ``docs/decisions/ignorance.md`` (2026-12-25).  The ``support_*``
        and ``object_*`` parameters below act only with it; their defaults were set before
        measuring (from the office objects' sizes), not tuned.
    support_angle : float, default 0.17
        A pixel is on a horizontal surface when its normal is within this angle of up (−gravity),
        radians (10°).
    support_distance : float, default 0.015
        Half-thickness of a support plane, metres: its inliers lie within this distance of it,
        and objects start above it (as :attr:`SegmentationConfig.plane_distance`).
    support_min_pixels : int, default 500
        Fewest inlier pixels of a support plane (and of each connected piece of it), pixels.
    support_cell : float, default 0.05
        Cell side of the bird's-eye grid on which a support's extent is drawn (its inliers'
        cells, closed with 3 × 3 cells, each connected piece filled to its convex hull: the
        objects on it hide the support behind them), metres.
    object_height : float, default 0.4
        Highest point of an object above its support, metres (the points above that are left
        out: a monitor's top, a lamp's shade).
    object_extent : float, default 0.3
        Largest side of a cluster to be a segment, metres: the sides of the smallest rectangle
        around its footprint on the support, and its height.  The office's single-part desk
        objects measure at most 0.28 m (a clock), laptops 0.32–0.4 m.
    object_voxel : float, default 0.02
        Voxel side of the Euclidean clustering, metres (26-connected occupied voxels,
        :func:`mvrec.perception.segmentation.segment_clusters`).
    object_min_pixels : int, default 25
        Fewest pixels (with CAT features) of a cluster's segment (the paper's 100 px at the
        ignorance pipeline's ``pixel_stride`` 2).
    object_share : float, default 0.5
        A CAT segment with at least this share of its pixels in clusters' segments is dropped;
        one with less keeps its other pixels if they are still ``min_pixels`` (segments do not
        overlap: each is one gene of a scene theory).
    """

    cat: CatConfig = field(default_factory=CatConfig)
    convexity_range: float = 40.0
    anisotropy_range: float = 1.5
    spatial_radius: float = 10.0
    color_radius: float = 20.0
    median_size: int = 5
    depth_jump: float = 0.02
    depth_jump_rel: float = 0.02
    canny_low: float = 40.0
    canny_high: float = 80.0
    closing_size: int = 3
    min_pixels: int = 100
    histogram_bins: int = 16
    border_margin: int = 5
    support_segments: bool = False
    support_angle: float = 0.17
    support_distance: float = 0.015
    support_min_pixels: int = 500
    support_cell: float = 0.05
    object_height: float = 0.4
    object_extent: float = 0.3
    object_voxel: float = 0.02
    object_min_pixels: int = 25
    object_share: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.cat, CatConfig):
            raise ConfigError(f"CatSegmentationConfig.cat must be a CatConfig; got {type(self.cat).__name__}")
        for name in ("convexity_range", "anisotropy_range", "spatial_radius", "color_radius", "canny_high"):
            check_positive(getattr(self, name), name)
        check_positive(self.depth_jump, "depth_jump")
        check_positive(self.depth_jump_rel, "depth_jump_rel", strict=False)
        check_positive(self.canny_low, "canny_low", strict=False)
        for name in ("closing_size", "min_pixels", "histogram_bins"):
            v = getattr(self, name)
            if not is_count(v, 1):
                raise ConfigError(f"CatSegmentationConfig.{name} must be a positive integer; got {v!r}")
        if self.median_size not in (0, 1, 3, 5):
            raise ConfigError(
                f"median_size must be 0, 1, 3 or 5 (OpenCV 8-bit median); got {self.median_size!r}"
            )
        if not is_count(self.border_margin, 0):
            raise ConfigError(f"border_margin must be an integer ≥ 0 (pixels); got {self.border_margin!r}")
        if 256 % int(self.histogram_bins):
            raise ConfigError(f"histogram_bins must divide 256 (8-bit values); got {self.histogram_bins}")
        if not isinstance(self.support_segments, bool | np.bool_):
            raise ConfigError(f"support_segments must be True or False; got {self.support_segments!r}")
        for name in ("support_distance", "support_cell", "object_height", "object_extent", "object_voxel"):
            check_positive(getattr(self, name), name)
        if not 0.0 < check_positive(self.support_angle, "support_angle") < np.pi / 2:
            raise ConfigError(f"support_angle must be in (0, π/2) radians; got {self.support_angle!r}")
        for name in ("support_min_pixels", "object_min_pixels"):
            v = getattr(self, name)
            if not is_count(v, 1):
                raise ConfigError(f"CatSegmentationConfig.{name} must be a positive integer; got {v!r}")
        if not 0.0 < check_positive(self.object_share, "object_share") <= 1.0:
            raise ConfigError(f"object_share must be in (0, 1]; got {self.object_share!r}")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Segment:
    """One segment of a CAT segmentation (arrays read-only).

    Attributes
    ----------
    label : int
        Its value in :attr:`CatSegmentation.labels` (≥ 1).
    pixels : ndarray, (n,), int64
        Flat pixel indices ``row * W + column``.
    image_shape : (int, int)
        (H, W) of the image.
    points_cam : ndarray, (n, 3), float64
        The pixels' 3-D points in the camera frame, metres (every segment pixel has depth),
        from the filtered depth (:attr:`CatFeatures.smoothed_points`: the sensor's disparity
        layers, ±1.4 cm at 3 m, would otherwise dominate the alignment fits).
    normals_cam : ndarray, (n, 3), float64
        Their unit normals, towards the camera.
    mean_distance : float
        Mean distance from the camera centre to the points, metres (d of eq. 15).
    area_m2 : float
        Surface area the pixels cover, m² (each pixel ``(z/fx)(z/fy) / cos α``, α the angle
        between the normal and the viewing ray, cos α ≥ 0.2).
    touches_border : bool
        Whether it reaches within ``border_margin`` px of the image border (a cut part).
    histogram : ndarray, (3 · bins,), float64
        Normalised CAT histogram (sums to 1), see :func:`cat_histogram`.
    """

    label: int
    pixels: IntArray
    image_shape: tuple[int, int]
    points_cam: Points3D
    normals_cam: FloatArray
    mean_distance: float
    area_m2: float
    touches_border: bool
    histogram: FloatArray

    @property
    def n_pixels(self) -> int:
        """Pixel count (the segment's area in pixels)."""
        return len(self.pixels)

    @property
    def rows(self) -> IntArray:
        return np.asarray(self.pixels // self.image_shape[1], dtype=np.int64)

    @property
    def cols(self) -> IntArray:
        return np.asarray(self.pixels % self.image_shape[1], dtype=np.int64)

    @property
    def centroid_cam(self) -> FloatArray:
        """Mean of the points, metres (camera frame)."""
        return np.asarray(self.points_cam.mean(axis=0), dtype=np.float64)

    def mask(self) -> BoolArray:
        """(H, W) boolean mask of the segment's pixels."""
        m = np.zeros(self.image_shape[0] * self.image_shape[1], dtype=bool)
        m[self.pixels] = True
        return m.reshape(self.image_shape)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class CatSegmentation:
    """Result of :func:`segment_cat`.

    Attributes
    ----------
    labels : ndarray, (H, W), int32
        Segment label per pixel, 0 = no segment (edge, no features, or a dropped small one).
    segments : tuple of Segment
        Kept segments, ordered by label.
    feature_map : ndarray, (H, W, 3), uint8
        The 8-bit CAT map (C, A, θ) before filtering; 0 where there are no features.
    filtered_map : ndarray, (H, W, 3), uint8
        After mean-shift filtering.
    features : CatFeatures
    n_dropped : int
        Components dropped for being under ``min_pixels``.
    """

    labels: np.ndarray
    segments: tuple[Segment, ...]
    feature_map: UInt8Array
    filtered_map: UInt8Array
    features: CatFeatures
    n_dropped: int = 0

    def __len__(self) -> int:
        return len(self.segments)

    def by_label(self, label: int) -> Segment:
        """The segment with ``label``."""
        for s in self.segments:
            if s.label == label:
                return s
        raise InputError(f"no segment with label {label}; labels are {[s.label for s in self.segments]}")


def cat_feature_map(features: CatFeatures, config: CatSegmentationConfig | None = None) -> UInt8Array:
    """The CAT features as an 8-bit 3-channel map (C, A, θ) on the depth image (step 2).

    Pixels without features are 0 in all channels.
    """
    cfg = config or CatSegmentationConfig()
    c = 127.5 + 127.5 * features.convexity / cfg.convexity_range
    a = 255.0 * features.anisotropy / cfg.anisotropy_range
    t = 255.0 * features.inclination / np.pi
    out: UInt8Array = np.clip(np.rint(np.stack([c, a, t], axis=-1)), 0, 255).astype(np.uint8)
    out[~features.valid] = 0
    return out


def cat_histogram(values: ArrayLike, bins: int = 16) -> FloatArray:
    """Normalised CAT histogram of (n, 3) 8-bit (C, A, θ) values.

    ``bins`` equal bins per feature over 0..255, the three marginal histograms concatenated
    (C first) and normalised to sum 1.  An empty input gives all zeros (a legal, empty
    histogram; Pearson's correlation with it is reported as 0).

    Examples
    --------
    >>> h = cat_histogram([[0, 128, 255]], bins=4)
    >>> h.reshape(3, 4).round(3).tolist()
    [[0.333, 0.0, 0.0, 0.0], [0.0, 0.0, 0.333, 0.0], [0.0, 0.0, 0.0, 0.333]]
    """
    v = check_array(values, "values", shape=(None, 3), dtype=np.int64)
    b = int(bins)
    if b < 1 or 256 % b:
        raise InputError(f"bins must be a positive divisor of 256; got {bins!r}")
    if v.size and (v.min() < 0 or v.max() > 255):
        raise InputError(f"values must be 8-bit (0..255); got {v.min()}..{v.max()}")
    width = 256 // b
    idx = (v // width) + np.arange(3) * b
    h = np.bincount(idx.ravel(), minlength=3 * b).astype(np.float64)
    total = h.sum()
    return h / total if total > 0 else h


def segments_from_labels(
    labels: ArrayLike,
    features: CatFeatures,
    feature_map: UInt8Array,
    intrinsics: CameraIntrinsics,
    *,
    config: CatSegmentationConfig | None = None,
    min_pixels: int | None = None,
) -> tuple[Segment, ...]:
    """Build :class:`Segment` values for every label ≥ 1 of a label image.

    Used by :func:`segment_cat`, and to describe ground-truth regions (e.g. a part mask) with
    the same quantities.  Only pixels with CAT features count; labels with fewer than
    ``min_pixels`` of them (default 1) are skipped.
    """
    cfg = config or CatSegmentationConfig()
    lab = np.asarray(labels)
    H, W = features.shape
    if lab.shape != (H, W):
        raise InputError(f"labels must have the image shape {(H, W)}; got {lab.shape}")
    keep_min = 1 if min_pixels is None else int(min_pixels)
    flat = lab.reshape(-1).astype(np.int64)
    ok = (flat > 0) & features.valid.reshape(-1)
    idx = np.nonzero(ok)[0]
    if len(idx) == 0:
        return ()
    order = np.argsort(flat[idx], kind="stable")
    idx = idx[order]
    values, starts, counts = np.unique(flat[idx], return_index=True, return_counts=True)
    pts_all = features.smoothed_points.reshape(-1, 3)
    nrm_all = features.normals.reshape(-1, 3)
    fmap = feature_map.reshape(-1, 3)
    # per-pixel surface area: footprint (z/fx)(z/fy) over cos of the incidence angle
    z = np.nan_to_num(pts_all[idx, 2])
    p = np.nan_to_num(pts_all[idx])
    ray = p / np.maximum(np.linalg.norm(p, axis=1, keepdims=True), 1e-12)
    cos_a = np.maximum(np.abs(np.sum(ray * nrm_all[idx], axis=1)), 0.2)
    px_area = (z / intrinsics.fx) * (z / intrinsics.fy) / cos_a
    rows, cols = idx // W, idx % W
    m = cfg.border_margin
    at_border = (rows < m) | (rows >= H - m) | (cols < m) | (cols >= W - m)
    dist = np.linalg.norm(p, axis=1)
    segs = []
    for value, s0, n in zip(values, starts, counts, strict=True):
        if n < keep_min:
            continue
        sl = slice(int(s0), int(s0 + n))
        pix = idx[sl]
        segs.append(
            Segment(
                label=int(value),
                pixels=readonly(pix.astype(np.int64)),
                image_shape=(H, W),
                points_cam=readonly(pts_all[pix].astype(np.float64)),
                normals_cam=readonly(nrm_all[pix].astype(np.float64)),
                mean_distance=float(dist[sl].mean()),
                area_m2=float(px_area[sl].sum()),
                touches_border=bool(at_border[sl].any()),
                histogram=readonly(cat_histogram(fmap[pix], cfg.histogram_bins)),
            )
        )
    return tuple(segs)


def _depth_edges(features: CatFeatures, cfg: CatSegmentationConfig) -> np.ndarray:
    """Pixels next to a depth step larger than ``depth_jump + depth_jump_rel · z`` (4-neighbours)."""
    z = np.nan_to_num(features.points[..., 2])
    out = np.zeros(z.shape, dtype=bool)
    for axis in (0, 1):
        a = z[1:] if axis == 0 else z[:, 1:]
        b = z[:-1] if axis == 0 else z[:, :-1]
        jump = np.abs(a - b) > cfg.depth_jump + cfg.depth_jump_rel * np.minimum(a, b)
        if axis == 0:
            out[1:] |= jump
            out[:-1] |= jump
        else:
            out[:, 1:] |= jump
            out[:, :-1] |= jump
    return out


#: Support planes looked for per frame (:func:`support_clusters`): a floor, a chair seat, a
#: desk top and one more; the office frames show at most three (floor, seat, desk).
MAX_SUPPORTS = 4


def _support_planes(
    points: Points3D, normals: FloatArray, valid: BoolArray, up: FloatArray, cfg: CatSegmentationConfig
) -> list[tuple[SupportPlane, BoolArray]]:
    """Horizontal planes below the camera, largest first: (plane, its inlier pixels), flat (n,) masks.

    Gravity is known, so a plane is a peak of the heights of the pixels whose normal is within
    ``support_angle`` of up (bins of ``support_distance``); its pixels within
    ``support_distance`` of that height are refitted by least squares (the normal kept up if the
    fit tilts beyond ``support_angle``), and the inliers of the refitted plane leave the search.
    """
    horizontal = valid & (normals @ up >= np.cos(cfg.support_angle))
    finite = np.nan_to_num(points)  # once: every plane's heights are taken from it
    h = np.where(valid, finite @ up, np.nan)
    left = horizontal.copy()
    d = cfg.support_distance
    out: list[tuple[SupportPlane, BoolArray]] = []
    for _ in range(MAX_SUPPORTS):
        hh = h[left]
        if len(hh) < cfg.support_min_pixels:
            break
        lo = float(hh.min())
        counts = np.bincount(((hh - lo) // d).astype(np.int64))
        pairs = counts[:-1] + counts[1:] if len(counts) > 1 else counts
        k = int(np.argmax(pairs))
        centre = lo + (k + 1) * d if len(counts) > 1 else lo + 0.5 * d
        near = left & (np.abs(h - centre) <= d)
        if np.count_nonzero(near) < cfg.support_min_pixels:
            break
        q = points[near]
        n, offset = _refit(q, up)
        if n @ up < np.cos(cfg.support_angle):
            n, offset = up, float(-up @ q.mean(axis=0))
        heights = np.where(valid, finite @ n + offset, np.nan)
        inliers = horizontal & (np.abs(heights) <= d)
        left &= ~(inliers | near)
        if offset > 0:  # below the camera (a horizontal surface facing the camera always is)
            normal = (float(n[0]), float(n[1]), float(n[2]))
            plane = SupportPlane(normal=normal, offset=offset, n_inliers=int(np.count_nonzero(inliers)))
            out.append((plane, inliers))
    return out


def _support_extent(
    points: Points3D, inliers: BoolArray, basis: FloatArray, cfg: CatSegmentationConfig
) -> tuple[UInt8Array, FloatArray]:
    """The support's extent on a bird's-eye grid: (grid mask, the grid's origin in plane coordinates).

    The inliers' cells, closed with 3 × 3 cells; each connected piece of at least
    ``support_min_pixels`` inliers filled to its convex hull.
    """
    import cv2

    uv = points[inliers] @ basis.T
    origin = uv.min(axis=0) - 2 * cfg.support_cell
    cell = np.floor((uv - origin) / cfg.support_cell).astype(np.int64)
    shape = tuple(int(x) for x in cell.max(axis=0) + 3)
    occupied = np.zeros(shape, dtype=np.uint8)
    occupied[cell[:, 0], cell[:, 1]] = 1
    closed = cv2.morphologyEx(occupied, cv2.MORPH_CLOSE, np.ones((3, 3), dtype=np.uint8))
    n, comp = cv2.connectedComponents(closed, connectivity=8)
    per_piece = np.bincount(comp[cell[:, 0], cell[:, 1]], minlength=n)
    extent = np.zeros(shape, dtype=np.uint8)
    for piece in np.flatnonzero(per_piece >= cfg.support_min_pixels):
        if piece == 0:
            continue
        rc = np.argwhere(comp == piece)
        (_, _), sides, _ = cv2.minAreaRect(rc.astype(np.float32))
        if (max(sides) + 1) * cfg.support_cell <= cfg.object_extent:
            continue  # no larger than an object: the top of one (a box), not its support
        hull = cv2.convexHull(rc[:, ::-1].astype(np.int32))  # OpenCV points are (x, y) = (col, row)
        cv2.fillConvexPoly(extent, hull, 1)
    return extent, origin


def support_clusters(
    features: CatFeatures, gravity_cam: ArrayLike, config: CatSegmentationConfig | None = None
) -> np.ndarray:
    """Compact clusters of points standing on horizontal supports, as an (H, W) label image (step 7).

    Not in the paper; for the objects that the CAT edges cut into pieces too small to keep
    (``CatSegmentationConfig.support_segments``).  Gravity gives up, so the frame's horizontal
    planes below the camera are found from the heights of the pixels facing up
    (:func:`_support_planes`; desk tops, chair seats, the floor).  Above each, the points
    higher than ``support_distance`` and at most ``object_height`` over the plane's extent (its
    inliers' bird's-eye cells, closed and filled to their convex hull, so that the support
    hidden behind an object counts) are clustered as
    :func:`mvrec.perception.segmentation.segment_clusters` does (26-connected voxels of
    ``object_voxel``).  A cluster whose footprint's smallest enclosing rectangle and height
    are at most ``object_extent`` is kept.  A pixel belongs to at most one cluster (the planes
    are taken largest first, and a plane's inliers are never a cluster's).

    Parameters
    ----------
    features : CatFeatures
        Of the depth image (:func:`mvrec.perception.cat.cat_features`); its raw ``points`` are
        clustered (every pixel with depth, with CAT features or not).
    gravity_cam : (3,) array
        Gravity direction in the camera frame.
    config : CatSegmentationConfig, optional

    Returns
    -------
    ndarray, (H, W), int32
        0 = no cluster; the clusters 1..k, in the order of the planes and, on a plane, nearest
        the camera first.
    """
    import cv2

    cfg = config or CatSegmentationConfig()
    g = check_array(gravity_cam, "gravity_cam", shape=(3,), finite=True)
    if np.linalg.norm(g) < 1e-12:
        raise InputError("gravity_cam must be a non-zero vector (gravity in the camera frame)")
    up = -g / np.linalg.norm(g)
    H, W = features.shape
    points = features.points.reshape(-1, 3)
    has_depth = np.all(np.isfinite(points), axis=1)
    planes = _support_planes(points, features.normals.reshape(-1, 3), features.valid.reshape(-1), up, cfg)
    supports = []
    for plane, inliers in planes:
        basis = np.stack(plane_basis(plane.normal))  # (2, 3): the plane's in-plane axes
        extent, origin = _support_extent(points, inliers, basis, cfg)
        if extent.any():
            supports.append((plane, inliers, basis, extent, origin))
    labels = np.zeros(H * W, dtype=np.int32)
    taken = np.zeros(H * W, dtype=bool)
    for _, inliers, _, _, _ in supports:
        taken |= inliers
    seg_cfg = SegmentationConfig(
        voxel_size=cfg.object_voxel,
        plane_distance=cfg.support_distance,
        max_range=1e3,  # the depth image's own range
        max_height=cfg.object_height,
        min_points=1,
        max_points=H * W,
        min_extent=cfg.object_voxel,
        max_extent=1e3,  # object_extent is tested on the footprint below
        max_walls=0,
    )
    k = 0
    for plane, _, basis, extent, origin in supports:
        heights = np.full(H * W, np.nan)
        heights[has_depth] = plane.heights(points[has_depth])
        cand = has_depth & ~taken & (heights > cfg.support_distance) & (heights <= cfg.object_height)
        idx = np.flatnonzero(cand)
        cell = np.floor((points[idx] @ basis.T - origin) / cfg.support_cell).astype(np.int64)
        inside = np.all((cell >= 0) & (cell < extent.shape), axis=1)
        inside[inside] = extent[cell[inside, 0], cell[inside, 1]] > 0
        idx = idx[inside]
        if len(idx) == 0:
            continue
        for cl in segment_clusters(points[idx], plane, config=seg_cfg):
            pix = idx[cl.source_indices]
            uv = (points[pix] @ basis.T).astype(np.float32)
            (_, _), (w, h_), _ = cv2.minAreaRect(uv)
            if max(w, h_, float(heights[pix].max())) > cfg.object_extent:
                continue
            k += 1
            labels[pix] = k
            taken[pix] = True
    return labels.reshape(H, W)


def segment_cat(
    depth: ArrayLike,
    intrinsics: CameraIntrinsics,
    gravity_cam: ArrayLike,
    *,
    config: CatSegmentationConfig | None = None,
    features: CatFeatures | None = None,
) -> CatSegmentation:
    """Segment a depth image by its CAT features (paper §4, steps in the module docstring).

    Parameters
    ----------
    depth : (H, W) float32 array
        Depth along the optical axis, metres, 0 = no data.
    intrinsics : CameraIntrinsics
    gravity_cam : (3,) array
        Gravity direction in the camera frame (for θ).
    config : CatSegmentationConfig, optional
    features : CatFeatures, optional
        Precomputed features of this depth image (skips step 1).

    Returns
    -------
    CatSegmentation

    Raises
    ------
    InputError
        On a depth image of the wrong size, type or values, or a zero gravity vector.
    """
    import cv2

    cfg = config or CatSegmentationConfig()
    if features is None:
        features = cat_features(depth, intrinsics, gravity_cam, config=cfg.cat)
    elif features.shape != intrinsics.shape:
        raise InputError(
            f"features are for an image of {features.shape}; the intrinsics say {intrinsics.shape}"
        )
    fmap = cat_feature_map(features, cfg)  # step 2
    smoothed = cv2.medianBlur(fmap, cfg.median_size) if cfg.median_size > 1 else fmap.copy()
    smoothed[~features.valid] = 0
    filtered = cv2.pyrMeanShiftFiltering(smoothed, cfg.spatial_radius, cfg.color_radius)  # step 3
    edges = cv2.Canny(filtered, cfg.canny_low, cfg.canny_high) > 0  # step 4
    # Canny also fires on the step from "no features" (0) to the features; those pixels are
    # bounded by the invalid pixels already, so such edges would only erode thin parts
    invalid = (~features.valid).astype(np.uint8)
    near_invalid = cv2.dilate(invalid, np.ones((5, 5), dtype=np.uint8)) > 0
    edges = (edges & ~near_invalid) | ~features.valid | _depth_edges(features, cfg)
    k = np.ones((cfg.closing_size, cfg.closing_size), dtype=np.uint8)
    closed = cv2.morphologyEx(edges.astype(np.uint8), cv2.MORPH_CLOSE, k) > 0  # step 5
    inside = (~closed & features.valid).astype(np.uint8)
    n, comp, stats, _ = cv2.connectedComponentsWithStats(inside, connectivity=4)  # step 6
    areas = stats[:, cv2.CC_STAT_AREA]
    keep = np.zeros(n, dtype=bool)
    keep[1:] = areas[1:] >= cfg.min_pixels
    n_dropped = int(np.count_nonzero(~keep[1:]))
    new_label = np.zeros(n, dtype=np.int32)
    new_label[keep] = np.arange(1, int(keep.sum()) + 1, dtype=np.int32)
    labels = new_label[np.asarray(comp, dtype=np.intp)]
    if cfg.support_segments:  # step 7
        labels = _with_support_segments(labels, features, gravity_cam, cfg)
    segs = segments_from_labels(labels, features, fmap, intrinsics, config=cfg)
    return CatSegmentation(
        labels=readonly(labels),
        segments=segs,
        feature_map=readonly(fmap),
        filtered_map=readonly(filtered),
        features=features,
        n_dropped=n_dropped,
    )


def _with_support_segments(
    labels: np.ndarray,
    features: CatFeatures,
    gravity_cam: ArrayLike,
    cfg: CatSegmentationConfig,
) -> np.ndarray:
    """Step 7: the clusters of :func:`support_clusters` as segments, taking their pixels.

    A cluster counts its pixels with CAT features; those of at least ``object_min_pixels``
    become segments.  A CAT segment with at least ``object_share`` of its pixels in them is
    dropped; another one loses those pixels and is kept if ``min_pixels`` remain.  The kept
    CAT segments are relabelled 1..m in their order, the clusters' segments follow.
    """
    clusters = support_clusters(features, gravity_cam, cfg).reshape(-1)
    clusters = np.where(features.valid.reshape(-1), clusters, 0)
    sizes = np.bincount(clusters, minlength=1)
    big = sizes >= cfg.object_min_pixels
    big[0] = False
    clusters = np.where(big[clusters], clusters, 0)
    flat = labels.reshape(-1)
    n_cat = int(flat.max()) if flat.size else 0
    total = np.bincount(flat, minlength=n_cat + 1)
    covered = np.bincount(flat[clusters > 0], minlength=n_cat + 1)
    rest = total - covered
    keep = (covered < cfg.object_share * total) & (rest >= cfg.min_pixels)
    keep[0] = False
    new_label = np.zeros(n_cat + 1, dtype=np.int32)
    new_label[keep] = np.arange(1, int(keep.sum()) + 1, dtype=np.int32)
    out = np.where(clusters > 0, 0, new_label[flat])
    cluster_label = np.zeros(len(sizes), dtype=np.int32)
    cluster_label[big] = np.arange(1, int(big.sum()) + 1, dtype=np.int32) + int(keep.sum())
    out = np.where(clusters > 0, cluster_label[clusters], out)
    return np.asarray(out.reshape(labels.shape), dtype=np.int32)
