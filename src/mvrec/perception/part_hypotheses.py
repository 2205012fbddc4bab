"""Object-part hypotheses from CAT histograms (ignorance DST paper, §4, eq. 11), and their training.

Each scene segment's normalised CAT histogram (:func:`mvrec.perception.cat_segmentation.cat_histogram`:
16 bins per feature over the 8-bit C, A and θ values, concatenated, summing to 1) is compared
with the histogram of every known model part by Pearson's correlation coefficient (eq. 11,
:func:`pearson`).  Where it reaches the part's own threshold ``corr_min`` a part hypothesis is
formed; a segment may get several, and every segment also gets the null hypothesis (an
unknown object, :data:`UNKNOWN`).  As in the paper's baseline, no hypothesis is formed for a
segment too large to be the part (area above ``max_area_factor`` times the part's largest
area in a training frame).  Optionally (``max_extent_factor``; not in the paper) none either for a
segment whose 3-D extent — its height along gravity or the longer side of its footprint
(:func:`segment_extent`) — exceeds ``max_extent_factor`` times the part's largest in a training
frame: a bottle twice a cup's height is not the cup, whatever its histogram.  Optionally
(``colour_bins``; not in the paper, which uses geometry only) none either for a segment whose
colour does not match the part's: the segment's rg-chromaticity histogram
(:func:`colour_histogram`) must correlate with the part's learned one by at least the part's
``colour_corr_min``, learned as ``corr_min`` is.  A known object is one object, with its own
colours; a lookalike drawn from the same shapes (a mug for the cup) usually has others.

Training (:func:`learn_part_library`), as the paper does with manually labelled scenes: the
labelled training frames of the simulator are segmented with the same algorithm
(:func:`mvrec.perception.cat_segmentation.segment_cat`); a segment whose pixels are at least
``min_purity`` one part (ground-truth part mask, labels ``instance_id * 1000 + part_index + 1``)
is a training segment of that (model, part).  Per part:

* the histogram is the pixel-weighted mean of its training segments' histograms (their summed
  counts, normalised);
* ``corr_min`` is the threshold on the correlation with that histogram that best separates its
  own training segments from all other training segments (other parts, unknown objects,
  background): the maximum of Youden's J = TPR − FPR over the observed correlations, clipped to
  [``corr_min_floor``, ``corr_min_ceiling``].  So a part whose features are unique gets a low
  threshold and one that resembles many others a high one (paper: "set individually for each
  part ..., depending on how unique the expected part features are");
* ``area_m2`` (A_M of eq. 14) is the median over the training frames of the part's area in
  the frame (its training segments there, summed: a part may be split into several segments),
  ``max_area_m2`` the largest;
* with ``colour_bins``, the colour histogram is the pixel-weighted mean of its training
  segments' :func:`colour_histogram`, and ``colour_corr_min`` the Youden threshold on the
  correlation with it (own training segments against all others), clipped to
  [−1, ``corr_min_ceiling``];
* ``max_height_m`` and ``max_length_m``: the largest height along gravity and footprint length
  (:func:`segment_extent`) of the part's training segments in one frame, taken together.

Measured (2026-12-12) on single simulated Kinect frames of :mod:`mvrec.sim.office` at 320×240,
a library learned from 14 training scenes, six test scenes each of seeds 1, 2 and 3: of the
segments that are ≥ 60 % one trained part, 35/62, 28/69 and 34/78 carry the right hypothesis,
next to 164, 163 and 220 wrong ones on 175, 133 and 195 segments (flat patches resemble many
parts, which the masses of eq. 13 and the scene search are there to sort out).  With 8 bins per
feature instead of 16: 29/62, 28/69, 31/78.

Pearson's correlation is computed for all pairs at once with numpy (checked against
``numpy.corrcoef`` in the tests); the Youden threshold is a few lines.

References
----------
``papers/ignorance_dempster_shafer_scene_understanding``, §4 (part hypotheses), eq. 11–14;
DESIGN §4.4.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, check_finite, check_positive, is_count, readonly
from mvrec._typing import FloatArray, Points3D
from mvrec.data.frame import Frame, FrameGroundTruth
from mvrec.data.model import ObjectModel
from mvrec.errors import ConfigError, InputError
from mvrec.geometry import plane_basis
from mvrec.perception.cat import gravity_from_pose
from mvrec.perception.cat_segmentation import (
    CatSegmentation,
    CatSegmentationConfig,
    Segment,
    segment_cat,
)

__all__ = [
    "UNKNOWN",
    "PartHypothesis",
    "PartLearningConfig",
    "PartLibrary",
    "PartModel",
    "SegmentHypotheses",
    "colour_histogram",
    "label_segments",
    "learn_part_library",
    "part_hypotheses",
    "pearson",
    "pearson_matrix",
    "segment_extent",
]

UNKNOWN = "unknown"
"""Model and part name of the null hypothesis (the segment belongs to an unknown object)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class PartLearningConfig:
    """Parameters of :func:`learn_part_library` and :func:`part_hypotheses`.

    Attributes
    ----------
    segmentation : CatSegmentationConfig, default CatSegmentationConfig()
        Used on the training frames (and must be the one used on the scenes).
    min_purity : float, default 0.6
        A segment is a training segment of a part when at least this fraction of its pixels
        belong to the part (unitless).
    min_training_segments : int, default 1
        Parts with fewer training segments are left out of the library (listed in
        :attr:`PartLibrary.untrained`).
    corr_min_floor, corr_min_ceiling : float, default 0.3, 0.95
        Bounds of the learned per-part threshold ``corr_min`` (eq. 12; not in the paper).
    max_area_factor : float, default 1.5
        No hypothesis for a segment larger than this times the part's largest training area
        (paper §5, system (1): "hypotheses are not formulated for segments whose size is too big
        to possibly correspond to a given object part").
    max_extent_factor : float or None, default None
        With a number (> 0): no hypothesis for a segment whose height along gravity or whose
        footprint length (:func:`segment_extent`) is larger than this times the part's largest
        in a training frame (:attr:`PartModel.max_height_m`, :attr:`PartModel.max_length_m`):
        the 3-D analogue of ``max_area_factor``, for the whole-object segments of
        :attr:`CatSegmentationConfig.support_segments` (a bottle or a can is taller than the
        cup, a bowl wider).  :func:`part_hypotheses` then needs ``gravity_cam``.  None: no such
        test.  Not in the paper; figures in ``docs/decisions/ignorance.md`` (2026-12-25, "a
        3-D size test").
    colour_bins : int or None, default None
        With a number (≥ 2): a colour test — no hypothesis for a segment whose
        :func:`colour_histogram` (``colour_bins`` × ``colour_bins`` rg-chromaticity bins)
        correlates with the part's by less than :attr:`PartModel.colour_corr_min`.  Training
        frames and scenes then need their colour image (``Frame.rgb``, registered to the depth
        image).  None: no colour test, the paper's system.  Not in the paper; figures in
        ``docs/decisions/ignorance.md`` (2026-12-25, "a colour test").
    colour_min_sum : float, default 30
        Pixels with R + G + B below this (of 765) have no defined chromaticity and are left out
        of the colour histograms (8-bit intensity units).
    """

    segmentation: CatSegmentationConfig = field(default_factory=CatSegmentationConfig)
    min_purity: float = 0.6
    min_training_segments: int = 1
    corr_min_floor: float = 0.3
    corr_min_ceiling: float = 0.95
    max_area_factor: float = 1.5
    max_extent_factor: float | None = None
    colour_bins: int | None = None
    colour_min_sum: float = 30.0

    def __post_init__(self) -> None:
        if not isinstance(self.segmentation, CatSegmentationConfig):
            raise ConfigError("PartLearningConfig.segmentation must be a CatSegmentationConfig")
        if not 0.0 < check_finite(self.min_purity, "min_purity") <= 1.0:
            raise ConfigError(f"min_purity must be in (0, 1]; got {self.min_purity}")
        floor = check_finite(self.corr_min_floor, "corr_min_floor")
        ceiling = check_finite(self.corr_min_ceiling, "corr_min_ceiling")
        if not -1.0 <= floor <= ceiling <= 1.0:
            raise ConfigError(
                "need −1 ≤ corr_min_floor ≤ corr_min_ceiling ≤ 1; "
                f"got {self.corr_min_floor}, {self.corr_min_ceiling}"
            )
        check_positive(self.max_area_factor, "max_area_factor")
        if self.max_extent_factor is not None:
            check_positive(self.max_extent_factor, "max_extent_factor")
        if self.colour_bins is not None and not is_count(self.colour_bins, 2):
            raise ConfigError(f"colour_bins must be None or an integer ≥ 2; got {self.colour_bins!r}")
        if not 0.0 <= check_finite(self.colour_min_sum, "colour_min_sum") < 765.0:
            raise ConfigError(f"colour_min_sum must be in [0, 765); got {self.colour_min_sum}")
        if not is_count(self.min_training_segments, 1):
            raise ConfigError(
                f"min_training_segments must be an integer ≥ 1; got {self.min_training_segments}"
            )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PartModel:
    """What the library knows about one part of one model.

    Attributes
    ----------
    model, part : str
        Model name and part name.
    histogram : ndarray, (3 · bins,), float64
        Normalised CAT histogram H_M (sums to 1).
    corr_min : float
        Correlation needed for a hypothesis (eq. 12).
    area_m2 : float
        A_M of eq. 14: median over the training frames of the part's segmented area, m².
    max_area_m2 : float
        The largest of those, m².
    area_px : float
        Median over the training frames of the part's segmented pixels (at the training
        distances).
    n_training : int
        Training segments it was learned from.
    max_height_m, max_length_m : float, default inf
        The largest height along gravity and footprint length (:func:`segment_extent`) of the
        part's training segments in one training frame (all of them there, together), metres;
        inf: not known (no extent test).
    colour_histogram : ndarray, (colour_bins²,), float64, or None, default None
        Normalised rg-chromaticity histogram (:func:`colour_histogram`); None without the colour
        test (:attr:`PartLearningConfig.colour_bins`).
    colour_corr_min : float, default −1
        Colour correlation needed for a hypothesis; −1: every colour passes.
    """

    model: str
    part: str
    histogram: FloatArray
    corr_min: float
    area_m2: float
    max_area_m2: float
    area_px: float
    n_training: int
    max_height_m: float = math.inf
    max_length_m: float = math.inf
    colour_histogram: FloatArray | None = None
    colour_corr_min: float = -1.0


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PartLibrary:
    """The trained part models of every known object.

    Attributes
    ----------
    parts : tuple of PartModel
    part_names : mapping of model name to tuple of part names
        Every part of every known model (including untrained ones), in mesh order.
    untrained : tuple of (model, part)
        Parts that had too few training segments to be recognised.
    config : PartLearningConfig
    """

    parts: tuple[PartModel, ...]
    part_names: Mapping[str, tuple[str, ...]]
    untrained: tuple[tuple[str, str], ...] = ()
    config: PartLearningConfig = field(default_factory=PartLearningConfig)

    @property
    def models(self) -> tuple[str, ...]:
        """Known model names (sorted)."""
        return tuple(sorted(self.part_names))

    @property
    def unrecognisable(self) -> tuple[str, ...]:
        """Known models none of whose parts was trained (sorted): they can never be recognised."""
        trained = {p.model for p in self.parts}
        return tuple(m for m in self.models if m not in trained)

    @property
    def histograms(self) -> FloatArray:
        """(n_parts, 3 · bins) stacked part histograms."""
        return np.stack([p.histogram for p in self.parts]) if self.parts else np.zeros((0, 0))

    def get(self, model: str, part: str) -> PartModel:
        """The part model of (model, part)."""
        for p in self.parts:
            if p.model == model and p.part == part:
                return p
        raise InputError(
            f"no trained part {part!r} of model {model!r}; trained: {[(p.model, p.part) for p in self.parts]}"
        )

    def for_model(self, model: str) -> tuple[PartModel, ...]:
        """Trained parts of one model, in mesh order."""
        return tuple(p for p in self.parts if p.model == model)


@dataclass(frozen=True, slots=True, kw_only=True)
class PartHypothesis:
    """Segment ``segment`` is part ``part`` of ``model`` (or, with :data:`UNKNOWN`, of an unknown object).

    Attributes
    ----------
    segment : int
        Segment label.
    model, part : str
        :data:`UNKNOWN` for the null hypothesis.
    correlation : float
        Pearson's correlation of the histograms, corr(H_S, H_M) (eq. 11); 0 for the null one.
    corr_min : float
        The part's threshold; 0 for the null hypothesis.
    """

    segment: int
    model: str
    part: str
    correlation: float
    corr_min: float

    @property
    def is_null(self) -> bool:
        """Whether this is the null hypothesis (unknown object)."""
        return self.model == UNKNOWN

    @property
    def q(self) -> float:
        """q of eq. 12, ``2 corr / (1 + corr_min)`` truncated to [0, 1]; 0 for the null hypothesis."""
        if self.is_null:
            return 0.0
        return float(np.clip(2.0 * self.correlation / (1.0 + self.corr_min), 0.0, 1.0))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SegmentHypotheses:
    """Every hypothesis about one segment.

    Attributes
    ----------
    segment : Segment
    parts : tuple of PartHypothesis
        Known-part hypotheses, highest correlation first (may be empty).
    null : PartHypothesis
        The null hypothesis (unknown object), always present.
    """

    segment: Segment
    parts: tuple[PartHypothesis, ...]
    null: PartHypothesis

    @property
    def label(self) -> int:
        return self.segment.label

    @property
    def all(self) -> tuple[PartHypothesis, ...]:
        """Known-part hypotheses followed by the null hypothesis."""
        return (*self.parts, self.null)

    def q_sum(self) -> float:
        """Σ_i q_i over the known-part hypotheses (eq. 13's denominator)."""
        return float(sum(h.q for h in self.parts))

    def s(self, model: str, part: str) -> float:
        """s_j of eq. 13 for the hypothesis (model, part) of this segment: ``q_j (Σq − q_j) / Σq``."""
        for h in self.parts:
            if h.model == model and h.part == part:
                total = self.q_sum()
                return 0.0 if total <= 0 else float(h.q * (total - h.q) / total)
        raise InputError(
            f"segment {self.label} has no hypothesis ({model!r}, {part!r}); "
            f"it has {[(h.model, h.part) for h in self.parts]}"
        )


def pearson_matrix(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Pearson's correlation (eq. 11) of every row of ``a`` (n, B) with every row of ``b`` (m, B).

    A constant row has no defined correlation; it is reported as 0 (no evidence), never NaN.
    """
    A = check_array(a, "a", shape=(None, None), finite=True)
    Bm = check_array(b, "b", shape=(None, None), finite=True)
    if A.shape[1] != Bm.shape[1]:
        raise InputError(f"histograms must have the same number of bins; got {A.shape[1]} and {Bm.shape[1]}")
    Ac = A - A.mean(axis=1, keepdims=True)
    Bc = Bm - Bm.mean(axis=1, keepdims=True)
    na = np.linalg.norm(Ac, axis=1)
    nb = np.linalg.norm(Bc, axis=1)
    den = np.outer(na, nb)
    num = Ac @ Bc.T
    ok = den > 1e-15
    out = np.zeros_like(num)
    np.divide(num, den, out=out, where=ok)
    return np.clip(out, -1.0, 1.0)


def pearson(x: ArrayLike, y: ArrayLike) -> float:
    """Pearson's correlation coefficient cov(X, Y) / (σ_X σ_Y) of two histograms (eq. 11).

    Returns 0 when either is constant (undefined correlation: no evidence).

    Examples
    --------
    >>> round(pearson([0.1, 0.5, 0.4], [0.1, 0.5, 0.4]), 12)
    1.0
    >>> round(pearson([0.1, 0.5, 0.4], [0.4, 0.5, 0.1]), 3)
    -0.038
    """
    xa = check_array(x, "x", shape=(None,), finite=True)
    ya = check_array(y, "y", shape=(None,), finite=True)
    if xa.shape != ya.shape:
        raise InputError(f"x and y must have the same length; got {len(xa)} and {len(ya)}")
    return float(pearson_matrix(xa[None], ya[None])[0, 0])


def colour_histogram(
    rgb: ArrayLike, pixels: ArrayLike, *, bins: int = 8, min_sum: float = 30.0
) -> FloatArray:
    """Normalised rg-chromaticity histogram of some pixels of a colour image.

    r = R / (R + G + B) and g = G / (R + G + B), each in [0, 1], binned ``bins`` × ``bins``
    (row-major over r, then g); the chromaticity does not change with the brightness of the
    light, only with its colour.  Pixels with R + G + B < ``min_sum`` (too dark to have a
    defined colour) are left out; with none left the histogram is all zero (and correlates 0
    with anything, :func:`pearson_matrix`).

    Parameters
    ----------
    rgb : (H, W, 3) uint8 array
    pixels : (n,) int array
        Flat pixel indices ``row * W + column`` (:attr:`Segment.pixels`).
    bins : int, default 8
    min_sum : float, default 30
        In 8-bit intensity units (of 765).

    Returns
    -------
    ndarray, (bins²,), float64
        Sums to 1, or all zero.
    """
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3:
        raise InputError(f"rgb must be an (H, W, 3) colour image; got shape {img.shape}")
    idx = np.asarray(pixels, dtype=np.int64).reshape(-1)
    if idx.size and (idx.min() < 0 or idx.max() >= img.shape[0] * img.shape[1]):
        raise InputError(
            f"pixels must be flat indices into the {img.shape[0]} × {img.shape[1]} image; "
            f"got {idx.min()}..{idx.max()} (is rgb registered to the segmented depth image?)"
        )
    c = img.reshape(-1, 3)[idx].astype(np.float64)
    total = c.sum(axis=1)
    keep = total >= min_sum
    r = c[keep, 0] / total[keep]
    g = c[keep, 1] / total[keep]
    h2, _, _ = np.histogram2d(r, g, bins=bins, range=[[0.0, 1.0], [0.0, 1.0]])
    h: FloatArray = h2.ravel()
    n = h.sum()
    return h / n if n > 0 else h


def segment_extent(points_cam: ArrayLike, gravity_cam: ArrayLike) -> tuple[float, float]:
    """Height along gravity and footprint length of a set of points, metres.

    The height is the range of the points' heights along −gravity; the footprint length is the
    longer side of the smallest rectangle around the points projected on the horizontal plane
    (OpenCV's ``minAreaRect``).  Both are in the points' units and independent of the camera's
    pose about gravity.

    Parameters
    ----------
    points_cam : (n, 3) array
        Points in the camera frame, metres (n ≥ 1; a segment's :attr:`Segment.points_cam`).
    gravity_cam : (3,) array
        Gravity direction in the camera frame (any non-zero length).

    Returns
    -------
    (float, float)
        (height, length), metres.

    Raises
    ------
    InputError
        On points of the wrong shape or not finite, none at all, or a zero gravity vector.

    Examples
    --------
    >>> pts = [[0, 0, 2], [0.1, 0, 2], [0, 0, 2.05], [0.1, -0.3, 2.05]]  # y is down in the camera
    >>> h, l = segment_extent(pts, [0, 1, 0])
    >>> round(h, 3), round(l, 3)
    (0.3, 0.1)
    """
    import cv2

    P = check_array(points_cam, "points_cam", shape=(None, 3), finite=True)
    if len(P) == 0:
        raise InputError("points_cam has no points; give the (n ≥ 1, 3) points of a segment")
    g = check_array(gravity_cam, "gravity_cam", shape=(3,), finite=True)
    norm = float(np.linalg.norm(g))
    if norm < 1e-12:
        raise InputError("gravity_cam must be a non-zero vector (gravity in the camera frame)")
    up = -g / norm
    h = P @ up
    e1, e2 = plane_basis(up)
    uv = np.stack([P @ e1, P @ e2], axis=1).astype(np.float32)
    (_, _), sides, _ = cv2.minAreaRect(uv)
    return float(h.max() - h.min()), float(max(sides))


def part_hypotheses(
    segments: CatSegmentation | Sequence[Segment],
    library: PartLibrary,
    *,
    gravity_cam: ArrayLike | None = None,
    rgb: ArrayLike | None = None,
) -> tuple[SegmentHypotheses, ...]:
    """Part hypotheses and the null hypothesis for every segment (paper §4, eq. 11).

    Parameters
    ----------
    segments : CatSegmentation or sequence of Segment
    library : PartLibrary
        From :func:`learn_part_library`.
    gravity_cam : (3,) array, optional
        Gravity in the segments' camera frame; needed (and used) only for the extent test of
        :attr:`PartLearningConfig.max_extent_factor`.
    rgb : (H, W, 3) uint8 array, optional
        The colour image registered to the segmented depth image; needed (and used) only for
        the colour test of :attr:`PartLearningConfig.colour_bins`.

    Returns
    -------
    tuple of SegmentHypotheses
        One per segment, in the segments' order.

    Raises
    ------
    InputError
        If ``library`` is not a PartLibrary, the histograms' bins differ from the library's, or
        the library's config has ``max_extent_factor`` and ``gravity_cam`` is not given, or
        ``colour_bins`` and ``rgb`` is not given.
    """
    segs = segments.segments if isinstance(segments, CatSegmentation) else tuple(segments)
    if not isinstance(library, PartLibrary):
        raise InputError(f"library must be a PartLibrary; got {type(library).__name__}")
    factor = library.config.max_extent_factor
    if factor is not None and gravity_cam is None:
        raise InputError(
            f"the library's max_extent_factor is {factor}: part_hypotheses needs gravity_cam (gravity "
            "in the camera frame, e.g. gravity_from_pose(T_world_cam)) for the extent test"
        )
    cbins = library.config.colour_bins
    if cbins is not None and rgb is None:
        raise InputError(
            f"the library's colour_bins is {cbins}: part_hypotheses needs rgb (the colour image "
            "registered to the depth image) for the colour test; or train without colour_bins"
        )
    if not segs:
        return ()
    if library.parts:
        H_S = np.stack([s.histogram for s in segs])
        if H_S.shape[1] != library.histograms.shape[1]:
            raise InputError(
                f"segment histograms have {H_S.shape[1]} bins but the library's have "
                f"{library.histograms.shape[1]}; segment with the library's segmentation config"
            )
        corr = pearson_matrix(H_S, library.histograms)  # eq. 11
        corr_min = np.array([p.corr_min for p in library.parts])
        max_area = np.array([p.max_area_m2 for p in library.parts]) * library.config.max_area_factor
        areas = np.array([s.area_m2 for s in segs])
        ok = (corr >= corr_min[None, :]) & (areas[:, None] <= max_area[None, :])
        if factor is not None and gravity_cam is not None:
            ext = np.array([segment_extent(s.points_cam, gravity_cam) for s in segs])
            max_h = np.array([p.max_height_m for p in library.parts]) * factor
            max_l = np.array([p.max_length_m for p in library.parts]) * factor
            ok &= (ext[:, 0:1] <= max_h[None, :]) & (ext[:, 1:2] <= max_l[None, :])
        if cbins is not None and rgb is not None:
            cfg = library.config
            shape = np.shape(rgb)[:2]
            if tuple(shape) != tuple(segs[0].image_shape):
                raise InputError(
                    f"rgb is {shape[0]} × {shape[1]} pixels but the segments are of a "
                    f"{segs[0].image_shape[0]} × {segs[0].image_shape[1]} image; give the colour image "
                    "registered to (and strided like) the segmented depth image"
                )
            C_S = np.stack(
                [colour_histogram(rgb, s.pixels, bins=cbins, min_sum=cfg.colour_min_sum) for s in segs]
            )
            C_M = np.stack([_colour_of(p, cbins) for p in library.parts])
            colour_min = np.array([p.colour_corr_min for p in library.parts])
            ok &= pearson_matrix(C_S, C_M) >= colour_min[None, :]
    else:
        corr = np.zeros((len(segs), 0))
        ok = np.zeros((len(segs), 0), dtype=bool)
    out = []
    for i, s in enumerate(segs):
        js = np.nonzero(ok[i])[0]
        js = js[np.argsort(-corr[i, js], kind="stable")]
        hyps = tuple(
            PartHypothesis(
                segment=s.label,
                model=library.parts[j].model,
                part=library.parts[j].part,
                correlation=float(corr[i, j]),
                corr_min=float(library.parts[j].corr_min),
            )
            for j in js
        )
        null = PartHypothesis(segment=s.label, model=UNKNOWN, part=UNKNOWN, correlation=0.0, corr_min=0.0)
        out.append(SegmentHypotheses(segment=s, parts=hyps, null=null))
    return tuple(out)


def _colour_of(part: PartModel, bins: int) -> FloatArray:
    """The part's colour histogram, which a library trained with ``colour_bins`` must have."""
    if part.colour_histogram is None or part.colour_histogram.shape != (bins * bins,):
        raise InputError(
            f"part {part.model}/{part.part} has no {bins}×{bins} colour histogram but the library's "
            "colour_bins asks for one; learn the library with that config"
        )
    return part.colour_histogram


def label_segments(
    segmentation: CatSegmentation,
    ground_truth: FrameGroundTruth,
    *,
    min_purity: float = 0.6,
) -> dict[int, tuple[str, str]]:
    """Ground-truth (model, part) of each segment whose pixels are mostly one part.

    Parameters
    ----------
    segmentation : CatSegmentation
    ground_truth : FrameGroundTruth
        Needs ``part_mask`` (labels ``instance_id * 1000 + part_index + 1``) and ``part_names``.
    min_purity : float, default 0.6
        Fraction of the segment's pixels that must be the part.

    Returns
    -------
    dict of segment label to (model, part)
        Segments of the background, of objects without parts, or mixed, are left out.
    """
    if ground_truth.part_mask is None:
        raise InputError("ground_truth.part_mask is None; render the training frames with part masks")
    pm = np.asarray(ground_truth.part_mask).reshape(-1)
    if pm.size != segmentation.labels.size:
        raise InputError(
            f"part_mask has {pm.size} pixels but the segmentation {segmentation.labels.size}; same frame?"
        )
    models = {o.instance_id: o.model for o in ground_truth.objects}
    out: dict[int, tuple[str, str]] = {}
    for s in segmentation.segments:
        vals, counts = np.unique(pm[s.pixels], return_counts=True)
        j = int(np.argmax(counts))
        v = int(vals[j])
        if v <= 0 or counts[j] < min_purity * s.n_pixels:
            continue
        iid, pidx = divmod(v, 1000)
        model = models.get(iid)
        if model is None:
            continue
        names = ground_truth.part_names.get(model, ())
        if not 1 <= pidx <= len(names):
            continue
        out[s.label] = (model, names[pidx - 1])
    return out


def _youden_threshold(pos: FloatArray, neg: FloatArray) -> float:
    """Threshold t maximising TPR − FPR for the rule ``corr ≥ t`` (ties: the highest t)."""
    cand = np.unique(pos)
    if len(neg) == 0:
        return float(cand.min())
    tpr = (pos[None, :] >= cand[:, None]).mean(axis=1)
    fpr = (neg[None, :] >= cand[:, None]).mean(axis=1)
    j = tpr - fpr
    best = np.flatnonzero(j >= j.max() - 1e-12)
    return float(cand[best[-1]])


def learn_part_library(
    frames: Iterable[Frame],
    ground_truths: Iterable[FrameGroundTruth],
    models: Iterable[ObjectModel],
    *,
    config: PartLearningConfig | None = None,
    gravity_world: ArrayLike = (0.0, 0.0, -1.0),
) -> PartLibrary:
    """Learn each model part's CAT histogram, ``corr_min`` and area from labelled frames.

    Parameters
    ----------
    frames : iterable of Frame
        Training frames with depth and ``T_world_cam`` (for gravity).
    ground_truths : iterable of FrameGroundTruth
        The frames' ground truth, with part masks (the simulator renders them).
    models : iterable of ObjectModel
        The known models; objects of other models in the frames (distractors) are negatives.
    config : PartLearningConfig, optional
    gravity_world : (3,) array, default (0, 0, −1)
        Gravity in the world frame.

    Returns
    -------
    PartLibrary

    Raises
    ------
    InputError
        If the frames and ground truths differ in number, a frame lacks depth or pose, a ground
        truth lacks a part mask, no model is given, or a model has no labelled parts.
    """
    cfg = config or PartLearningConfig()
    frames = list(frames)
    gts = list(ground_truths)
    if len(frames) != len(gts):
        raise InputError(f"frames and ground_truths must pair up; got {len(frames)} frames and {len(gts)}")
    known: dict[str, tuple[str, ...]] = {}
    for m in models:
        if not isinstance(m, ObjectModel):
            raise InputError(f"models must be ObjectModel values; got {type(m).__name__}")
        if not m.part_names:  # it was left out of the library without a word: never recognised
            raise InputError(
                f"model {m.name!r} has no labelled parts (mesh.part_names is empty), so no part of it "
                "can be learnt: label its mesh's triangles (TriangleMesh.triangle_parts and "
                "part_names, e.g. one part 'body' for a one-piece object), or leave it out of the "
                "known models (its objects in the frames are then negatives)",
                source="models",
            )
        known[m.name] = m.part_names
    if not known:
        raise InputError("models is empty; pass the known models, whose meshes carry part names")
    samples_h: list[FloatArray] = []
    samples_n: list[int] = []
    samples_area: list[float] = []
    samples_label: list[tuple[str, str] | None] = []
    samples_frame: list[int] = []
    samples_points: list[Points3D] = []
    samples_colour: list[FloatArray] = []
    frame_gravity: list[FloatArray] = []
    cbins = cfg.colour_bins
    for i, (f, gt) in enumerate(zip(frames, gts, strict=True)):
        if f.depth is None or f.T_world_cam is None:
            raise InputError(f"training frame {i} needs depth and T_world_cam (for gravity)")
        if cbins is not None and f.rgb is None:
            raise InputError(
                f"training frame {i} has no colour image (rgb), which colour_bins={cbins} needs; "
                "give colour training frames or set colour_bins=None"
            )
        gravity = gravity_from_pose(f.T_world_cam, gravity_world)
        frame_gravity.append(gravity)
        seg = segment_cat(f.depth, f.intrinsics, gravity, config=cfg.segmentation)
        labels = label_segments(seg, gt, min_purity=cfg.min_purity)
        for s in seg.segments:
            lab = labels.get(s.label)
            samples_h.append(s.histogram * s.n_pixels)
            samples_n.append(s.n_pixels)
            samples_area.append(s.area_m2)
            samples_label.append(lab if lab is not None and lab[0] in known else None)
            samples_frame.append(i)
            samples_points.append(s.points_cam)
            if cbins is not None and f.rgb is not None:
                hc = colour_histogram(f.rgb, s.pixels, bins=cbins, min_sum=cfg.colour_min_sum)
                samples_colour.append(hc * s.n_pixels)
    H = np.stack(samples_h) if samples_h else np.zeros((0, 3 * cfg.segmentation.histogram_bins))
    px = np.asarray(samples_n, dtype=np.float64)
    area = np.asarray(samples_area, dtype=np.float64)
    frame_of = np.asarray(samples_frame, dtype=np.int64)
    hist_norm = H / np.maximum(H.sum(axis=1, keepdims=True), 1e-12)
    if cbins is not None:
        Hc = np.stack(samples_colour) if samples_colour else np.zeros((0, cbins * cbins))
        colour_norm = Hc / np.maximum(Hc.sum(axis=1, keepdims=True), 1e-12)
    parts: list[PartModel] = []
    untrained: list[tuple[str, str]] = []
    for model, names in known.items():
        for part in names:
            own = np.array([lab == (model, part) for lab in samples_label], dtype=bool)
            if own.sum() < cfg.min_training_segments:
                untrained.append((model, part))
                continue
            h = H[own].sum(axis=0)
            h = h / h.sum()
            corr = pearson_matrix(hist_norm, h[None])[:, 0]
            t = _youden_threshold(corr[own], corr[~own])
            t = float(np.clip(t, cfg.corr_min_floor, cfg.corr_min_ceiling))
            colour_h: FloatArray | None = None
            t_colour = -1.0
            if cbins is not None:
                hc = Hc[own].sum(axis=0)
                colour_h = hc / hc.sum() if hc.sum() > 0 else hc
                corr_c = pearson_matrix(colour_norm, colour_h[None])[:, 0]
                t_colour = float(
                    np.clip(_youden_threshold(corr_c[own], corr_c[~own]), -1.0, cfg.corr_min_ceiling)
                )
            # the part's area in one frame: its training segments there, summed
            fr = frame_of[own]
            per_frame_area = np.bincount(fr, weights=area[own])[np.unique(fr)]
            per_frame_px = np.bincount(fr, weights=px[own])[np.unique(fr)]
            # its extent in one frame: the points of its training segments there, together
            own_idx = np.flatnonzero(own)
            extents = np.array(
                [
                    segment_extent(
                        np.concatenate([samples_points[k] for k in own_idx[fr == j]]), frame_gravity[j]
                    )
                    for j in np.unique(fr)
                ]
            )
            parts.append(
                PartModel(
                    model=model,
                    part=part,
                    histogram=readonly(h),
                    corr_min=t,
                    area_m2=float(np.median(per_frame_area)),
                    max_area_m2=float(per_frame_area.max()),
                    area_px=float(np.median(per_frame_px)),
                    n_training=int(own.sum()),
                    max_height_m=float(extents[:, 0].max()),
                    max_length_m=float(extents[:, 1].max()),
                    colour_histogram=None if colour_h is None else readonly(colour_h),
                    colour_corr_min=t_colour,
                )
            )
    return PartLibrary(parts=tuple(parts), part_names=dict(known), untrained=tuple(untrained), config=cfg)
