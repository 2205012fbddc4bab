"""Low-level inference: Monte Carlo alignment of model clouds to groups of segments (ignorance DST paper, §4).

The paper's fourth stage "consists of iterative Monte Carlo matching of model point clouds ...
to the scene segments whose feature histograms correlate with the known object parts. In this
stage simple segments are combined into potential complex objects composed of multiple parts
(object hypotheses or metahypotheses) by spatial model alignment."  It gives no algorithm
beyond that; this module does, per model with at least one part hypothesis
(:func:`align_objects`):

1. **Seeds.**  ``trials_per_model`` trials, each seeded by a segment with a hypothesis
   (model, part p) drawn with probability ∝ q·√pixels (q of eq. 12); every third trial also
   takes a second such segment within the model's diameter (a table's leg and its top fix a
   pose that neither fixes alone).
2. **Upright initial pose.**  Indoor objects stand on their base (the paper's reason for using
   θ), so the model's z axis is "up" (−gravity) and only yaw and translation are searched
   (4 DoF).  Every other trial takes the yaw that aligns the horizontal principal axes of the
   seed segment and its part (one of the 2, or for a round footprint 4, symmetric choices),
   the others a random yaw; the translation puts the parts' centroids on the segments'.
3. **ICP.**  ``icp_iterations`` rounds of point-to-point ICP restricted to 4 DoF: each scene
   point is matched to the nearest model point *of the part it is hypothesised to be* whose
   normal faces the camera; pairs farther than a gate shrinking from ``gate_start`` to
   ``gate_end`` are dropped; yaw and translation are solved in closed form (2-D Procrustes
   about the up axis, then the mean offset).
4. **Grouping.**  Every segment with a hypothesis for a part p' of the same model of which at
   least ``min_segment_fit`` of the points lie within ``fit_distance`` of part p' of the posed
   model joins the trial's group (a segment is one part at a time: its best fitting one);
   the ICP is rerun on the group and kept if it raises the score.
5. **Score and Monte Carlo refinement.**  A pose scores ``Σ_segments q · pixels · fit`` over the
   segments that fit, times ``(1 − free-space violation)``: the violation is the fraction of
   the model's points that project *in front of* the measured surface by more than
   ``free_space_margin``, space the sensor saw to be empty (eq. 17's count, used here to rank
   poses).  The ``refine_trials`` best trials are then improved by random moves — each
   changes one of yaw, horizontal position or height, with σ shrinking by ``refine_decay``
   per round — kept when they raise the score, and a last ICP on the final group.
6. **Distinct hypotheses.**  Trials are ranked by score; one whose object centre lies within
   ``nms_fraction`` of the model's diameter of a better one is dropped; at most
   ``max_per_model`` remain per model, none scoring under ``min_score`` and none failing the
   caller's pose prior (``pose_ok``: the pipeline's altitude bounds), which is also applied
   before the refinement, so that inadmissible trials take no place.

Each :class:`ObjectHypothesis` lists the parts it explains — each a :class:`PartEvidence` with
the per-segment quantities that the present-part masses of eq. 12–16 need (correlation and
corr_min → q, eq. 12; the segment's other hypotheses → s, eq. 13; areas → u_area, eq. 14; mean
distance → u_dist, eq. 15) and the alignment fit — and the parts it misses (whose visibility
the pipeline then measures, eq. 17–19).

Nearest model points come from a per-part voxel field (each 1 cm voxel within ``reach`` of the
part holds its nearest point, SciPy's exact Euclidean distance transform), so every lookup
of every trial is one vectorised gather, and all trials of a model run at once (their poses
and points stacked, the closed-form ICP updates summed per trial with ``bincount``): an
earlier version looping over trials with SciPy KD-trees took 0.66 s wall on a 12-segment
scene without the refinement of step 5; this one takes 0.25 s of CPU with it.  The
camera-facing test of step 3 keeps the top of a slab from fitting its bottom.  Cost measured (2026-12-12, 2-core VM shared at a load
average of about 5): 0.36–0.62 s wall for 21–34 segments with 30–50 part hypotheses of 9
models at 320×240; building the clouds and fields of the 9 office models takes 1–1.4 s.

Quality measured on single simulated Kinect frames: a chair 1.8 m away (320×240, the test
of ``tests/perception/test_part_alignment.py``) is aligned within 1 cm and 1°.  On six
:mod:`mvrec.sim.office` scenes (31 visible known objects, 14 training scenes, 320×240) the
right model lies within 10 cm of the truth for 9 objects (13 when the segments carry their
true part as the only hypothesis): small objects rarely give a segment of ≥ 100 px, and a
table seen from a robot's height shows a thin top whose in-plane position is ill-defined.

Written by hand: the 4-DoF (gravity-aligned) ICP on part-labelled correspondences and the
segment grouping are specific to this method; nearest neighbours come from SciPy.

References
----------
``papers/ignorance_dempster_shafer_scene_understanding``, §4 (low-level inference), eq. 12–17;
DESIGN §4.4.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import as_rng, check_array, check_finite, check_positive, is_count, readonly
from mvrec._typing import FloatArray, IntArray, Points3D, Transform
from mvrec.data.model import ObjectModel
from mvrec.errors import ConfigError, InputError
from mvrec.geometry import CameraIntrinsics
from mvrec.perception.part_hypotheses import PartLibrary, SegmentHypotheses

__all__ = [
    "AlignmentConfig",
    "ModelCloud",
    "ObjectHypothesis",
    "PartEvidence",
    "SegmentEvidence",
    "align_objects",
    "model_cloud",
    "model_clouds",
]

RNGLike = np.random.Generator | int | None


@dataclass(frozen=True, slots=True, kw_only=True)
class AlignmentConfig:
    """Parameters of :func:`align_objects` (none are given in the paper).

    Attributes
    ----------
    trials_per_model : int, default 24
        Monte Carlo trials (seed segment and yaw) per model that has hypotheses.
    icp_iterations : int, default 8
        ICP rounds per alignment (step 3): on the seed, on the group, and after the refinement.
    max_points_per_segment : int, default 60
        Scene points drawn from each segment for the ICP and the fits.
    gate_start, gate_end : float, default 0.1, 0.03
        Correspondence gate of the ICP, shrinking linearly over the rounds, metres (beyond the
        clouds' ``reach`` nothing is found anyway).
    fit_distance : float, default 0.02
        A scene point within this of its part's model surface fits, metres (about twice the
        Kinect-like noise at 2.5 m).
    min_segment_fit : float, default 0.6
        Fraction of a segment's points that must fit for it to be in the group.
    free_space_margin : float, default 0.03
        ε of eq. 17 for the ranking (step 5): a model point this much in front of the measured
        surface is in seen-empty space, metres.
    nms_fraction : float, default 0.3
        Trials whose object centres are closer than this fraction of the model diameter are the
        same hypothesis (step 6).
    max_per_model : int, default 3
        Most hypotheses kept per model.
    min_score : float, default 1.0
        Hypotheses scoring less (in q-weighted fitting pixels) are dropped.
    free_space_points : int, default 200
        Model points projected for the free-space violation of step 5.
    refine_trials : int, default 6
        The best trials after step 4 that the Monte Carlo refinement (step 5) improves.
    refine_rounds, refine_samples : int, default 6, 6
        Refinement rounds, and random poses tried per trial and round.
    refine_yaw : float, default 0.35
        Initial σ of the yaw perturbations, radians (20°).
    refine_shift : float, default 0.15
        Initial σ of the horizontal shifts, as a fraction of the model diameter (vertical: a
        fifth of that).  Each random pose changes one of yaw, horizontal position or height.
    refine_decay : float, default 0.7
        Both σ shrink by this factor per round.
    """

    trials_per_model: int = 24
    icp_iterations: int = 8
    max_points_per_segment: int = 60
    gate_start: float = 0.1
    gate_end: float = 0.03
    fit_distance: float = 0.02
    min_segment_fit: float = 0.6
    free_space_margin: float = 0.03
    nms_fraction: float = 0.3
    max_per_model: int = 3
    min_score: float = 1.0
    free_space_points: int = 200
    refine_trials: int = 6
    refine_rounds: int = 6
    refine_samples: int = 6
    refine_yaw: float = 0.35
    refine_shift: float = 0.15
    refine_decay: float = 0.7

    def __post_init__(self) -> None:
        for name in (
            "trials_per_model",
            "icp_iterations",
            "max_points_per_segment",
            "max_per_model",
            "free_space_points",
            "refine_trials",
            "refine_samples",
        ):
            v = getattr(self, name)
            if not is_count(v, 1):
                raise ConfigError(f"AlignmentConfig.{name} must be a positive integer; got {v!r}")
        for name in ("gate_start", "gate_end", "fit_distance", "free_space_margin", "nms_fraction"):
            check_positive(getattr(self, name), name)
        check_positive(self.min_score, "min_score", strict=False)
        for name in ("refine_yaw", "refine_shift"):
            check_positive(getattr(self, name), name, strict=False)
        if not is_count(self.refine_rounds, 0):
            raise ConfigError(f"refine_rounds must be an integer ≥ 0; got {self.refine_rounds!r}")
        if not 0.0 < check_finite(self.refine_decay, "refine_decay") <= 1.0:
            raise ConfigError(f"refine_decay must be in (0, 1]; got {self.refine_decay}")
        if not 0.0 < check_finite(self.min_segment_fit, "min_segment_fit") <= 1.0:
            raise ConfigError(f"min_segment_fit must be in (0, 1]; got {self.min_segment_fit}")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ModelCloud:
    """Points sampled on a model's mesh, labelled by part (object frame).

    Attributes
    ----------
    model : str
    points : ndarray, (n, 3), float64
        Metres, object frame.
    normals : ndarray, (n, 3), float64
        Outward face normals.
    part_index : ndarray, (n,), int64
        Index into ``part_names``.
    part_names : tuple of str
    diameter : float
        Largest extent of the points (bounding-box diagonal), metres.
    voxel : float, default 0.01
        Cell of the nearest-point fields used by :meth:`nearest`, metres.
    reach : float, default 0.12
        The fields extend this far around each part, metres (at least the ICP's ``gate_start``).
    """

    model: str
    points: Points3D
    normals: FloatArray
    part_index: IntArray
    part_names: tuple[str, ...]
    diameter: float
    voxel: float = 0.01
    reach: float = 0.12
    _grids: tuple[tuple[FloatArray, np.ndarray] | None, ...] = field(default=(), repr=False)
    _part_points: tuple[FloatArray, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        from scipy.ndimage import distance_transform_edt

        grids: list[tuple[FloatArray, np.ndarray] | None] = []
        for i in range(len(self.part_names)):
            idx = np.flatnonzero(self.part_index == i)
            if len(idx) == 0:
                grids.append(None)
                continue
            # nearest-point field: each voxel within `reach` of the part holds the index of the
            # part point in the nearest occupied voxel (scipy's exact Euclidean distance transform)
            origin = self.points[idx].min(axis=0) - self.reach
            cells = np.floor((self.points[idx] - origin) / self.voxel).astype(np.int64)
            shape = tuple(int(s) for s in cells.max(axis=0) + int(np.ceil(self.reach / self.voxel)) + 1)
            owner = np.full(shape, -1, dtype=np.int64)
            owner[cells[:, 0], cells[:, 1], cells[:, 2]] = idx
            _, where = distance_transform_edt(owner < 0, return_indices=True)
            field_idx = owner[where[0], where[1], where[2]].astype(np.int32)
            grids.append((origin, field_idx))
        object.__setattr__(self, "_grids", tuple(grids))
        per_part = tuple(readonly(self.points[self.part_index == i]) for i in range(len(self.part_names)))
        object.__setattr__(self, "_part_points", per_part)

    def part_points(self, part: str | int) -> Points3D:
        """Points of one part (by name or index), object frame."""
        i = part if isinstance(part, int) else self.part_names.index(part)
        return self._part_points[i]

    def nearest(
        self,
        points: FloatArray,
        parts: IntArray,
        max_distance: float,
        viewpoints: FloatArray | None = None,
    ) -> tuple[FloatArray, IntArray]:
        """Distance to and index of a nearest point *of the given part*, for each point (object frame).

        Looked up in the part's nearest-point voxel field, so the point found is the nearest
        up to one voxel (``voxel``, metres).  Points without such a neighbour within
        ``max_distance`` (or farther than ``reach`` from the part) get distance ``inf``, index −1.
        With ``viewpoints`` ((n, 3), the camera centre in the object frame for each point), a
        neighbour whose normal faces away from the camera is no match either: a seen surface
        point cannot lie on a back face (so the top of a slab is never matched to its bottom).
        """
        n = len(points)
        dist = np.full(n, np.inf)
        index = np.full(n, -1, dtype=np.int64)
        parts = np.asarray(parts)
        for i in np.unique(parts):
            grid = self._grids[int(i)] if 0 <= int(i) < len(self._grids) else None
            if grid is None:
                continue
            origin, field_idx = grid
            sel = np.flatnonzero(parts == i)
            c = np.floor((points[sel] - origin) / self.voxel).astype(np.int64)
            inside = np.all((c >= 0) & (c < np.array(field_idx.shape)), axis=1)
            sel, c = sel[inside], c[inside]
            j = field_idx[c[:, 0], c[:, 1], c[:, 2]].astype(np.int64)
            d = np.linalg.norm(points[sel] - self.points[j], axis=1)
            ok = d <= max_distance
            if viewpoints is not None:
                nj, to_cam = self.normals[j], viewpoints[sel] - self.points[j]
                ok &= nj[:, 0] * to_cam[:, 0] + nj[:, 1] * to_cam[:, 1] + nj[:, 2] * to_cam[:, 2] > 0
            dist[sel[ok]] = d[ok]
            index[sel[ok]] = j[ok]
        return dist, index


@dataclass(frozen=True, slots=True, kw_only=True)
class SegmentEvidence:
    """One segment explained as a part of an aligned object: the inputs of eq. 12–16.

    Attributes
    ----------
    segment : int
        Segment label.
    correlation : float
        corr(H_S, H_M) of this segment with the part (eq. 11).
    corr_min : float
        The part's threshold (eq. 12).
    q : float
        eq. 12, ``2 corr / (1 + corr_min)`` truncated to [0, 1].
    s : float
        eq. 13 from all of this segment's part hypotheses.
    area_px : int
        Segment pixels.
    area_m2 : float
        Segment surface area, m² (A_S of eq. 14 when a part is one segment).
    distance : float
        Mean distance from the camera to the segment's points, metres (d of eq. 15).
    fit : float
        Fraction of the segment's sampled points within ``fit_distance`` of the part's surface
        in the aligned model, in [0, 1].
    touches_border : bool
        Whether the segment is cut by the image border.
    """

    segment: int
    correlation: float
    corr_min: float
    q: float
    s: float
    area_px: int
    area_m2: float
    distance: float
    fit: float
    touches_border: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class PartEvidence:
    """A model part explained by one or more segments of an aligned object.

    Attributes
    ----------
    part : str
    segments : tuple of SegmentEvidence
        The segments of this part (a part may be split by the segmentation).
    model_area_m2 : float
        A_M of eq. 14 (from the part library), m².
    """

    part: str
    segments: tuple[SegmentEvidence, ...]
    model_area_m2: float

    @property
    def segment_labels(self) -> tuple[int, ...]:
        return tuple(s.segment for s in self.segments)

    @property
    def area_px(self) -> int:
        """Pixels of all its segments."""
        return int(sum(s.area_px for s in self.segments))

    @property
    def area_m2(self) -> float:
        """A_S of eq. 14: area of all its segments, m²."""
        return float(sum(s.area_m2 for s in self.segments))

    @property
    def distance(self) -> float:
        """Pixel-weighted mean distance of its segments, metres (d of eq. 15)."""
        w = np.array([s.area_px for s in self.segments], dtype=np.float64)
        return float(np.average([s.distance for s in self.segments], weights=w))

    @property
    def correlation(self) -> float:
        """Pixel-weighted mean correlation of its segments."""
        w = np.array([s.area_px for s in self.segments], dtype=np.float64)
        return float(np.average([s.correlation for s in self.segments], weights=w))

    @property
    def q(self) -> float:
        """Pixel-weighted mean q (eq. 12) of its segments."""
        w = np.array([s.area_px for s in self.segments], dtype=np.float64)
        return float(np.average([s.q for s in self.segments], weights=w))

    @property
    def s(self) -> float:
        """Pixel-weighted mean s (eq. 13) of its segments."""
        w = np.array([s.area_px for s in self.segments], dtype=np.float64)
        return float(np.average([s.s for s in self.segments], weights=w))

    @property
    def fit(self) -> float:
        """Pixel-weighted mean alignment fit of its segments."""
        w = np.array([s.area_px for s in self.segments], dtype=np.float64)
        return float(np.average([s.fit for s in self.segments], weights=w))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ObjectHypothesis:
    """An aligned model explaining a group of segments (a "metahypothesis" of the paper).

    Attributes
    ----------
    model : str
    T_cam_obj : ndarray, (4, 4)
        Pose of the model in the camera frame (upright: its z axis along −gravity).
    parts : tuple of PartEvidence
        The parts it explains, in the model's part order.
    missing : tuple of str
        Trained parts of the model with no segment (their visibility decides eq. 17–19).
    untrained : tuple of str
        Parts the library cannot recognise (no training segments); never "found".
    score : float
        Step 5's ranking score.
    free_space_violation : float
        Fraction of the model's in-image points lying in seen-empty space (step 5), in [0, 1].
    """

    model: str
    T_cam_obj: Transform
    parts: tuple[PartEvidence, ...]
    missing: tuple[str, ...]
    untrained: tuple[str, ...]
    score: float
    free_space_violation: float

    @property
    def segments(self) -> tuple[int, ...]:
        """Labels of every segment it explains."""
        return tuple(lab for p in self.parts for lab in p.segment_labels)

    @property
    def part_names(self) -> tuple[str, ...]:
        """Names of the explained parts."""
        return tuple(p.part for p in self.parts)


def model_cloud(
    model: ObjectModel, *, spacing: float = 0.01, max_points_per_part: int = 6000, rng: RNGLike = 0
) -> ModelCloud:
    """Sample a model's mesh per part, about one point per ``spacing``² of surface.

    Parameters
    ----------
    model : ObjectModel
        With a mesh; a mesh without part labels is one part named after the model.
    spacing : float, default 0.01
        Mean point spacing, metres.
    max_points_per_part : int, default 6000
        Cap per part (at least 30 points per part are drawn).
    rng : Generator, int or None, default 0
        Sampling randomness (seeded by default, so a model's cloud is reproducible).
    """
    if not isinstance(model, ObjectModel) or model.mesh is None:
        raise InputError(f"model must be an ObjectModel with a mesh; got {model!r}")
    sp = check_positive(spacing, "spacing")
    gen = as_rng(rng)
    mesh = model.mesh
    names = mesh.part_names if mesh.part_names and mesh.triangle_parts is not None else (model.name,)
    pts, nrm, idx = [], [], []
    for i, name in enumerate(names):
        sub = mesh.part(name) if len(names) > 1 or mesh.part_names else mesh
        area = float(sub.triangle_areas().sum())
        if area <= 0:
            continue
        n = int(np.clip(area / sp**2, 30, max_points_per_part))
        p, nn = sub.sample_points(n, rng=gen)
        pts.append(p)
        nrm.append(nn)
        idx.append(np.full(n, i, dtype=np.int64))
    if not pts:
        raise InputError(f"model {model.name!r} has no surface area to sample")
    P = np.concatenate(pts)
    ext = P.max(axis=0) - P.min(axis=0)
    return ModelCloud(
        model=model.name,
        points=readonly(P),
        normals=readonly(np.concatenate(nrm)),
        part_index=readonly(np.concatenate(idx)),
        part_names=tuple(names),
        diameter=float(np.linalg.norm(ext)),
    )


def model_clouds(models: Iterable[ObjectModel], **kwargs: Any) -> dict[str, ModelCloud]:
    """:func:`model_cloud` of every model, by name."""
    return {m.name: model_cloud(m, **kwargs) for m in models}


# ----------------------------------------------------------------------------- internals
def _up_frame(gravity_cam: FloatArray) -> FloatArray:
    """Rotation R_cam_up whose third column is "up" (−gravity) in the camera frame."""
    up = -gravity_cam / np.linalg.norm(gravity_cam)
    ref = np.array([0.0, 0.0, 1.0]) if abs(up[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    a = ref - (ref @ up) * up
    a /= np.linalg.norm(a)
    b = np.cross(up, a)
    return np.stack([a, b, up], axis=1)


def _principal_angle(points: FloatArray) -> tuple[float, float]:
    """Direction (radians) of the major axis of the points' horizontal (x, y) spread, and the
    ratio of the major to the minor standard deviation (≥ 1)."""
    xy = points[:, :2] - points[:, :2].mean(axis=0)
    cov = xy.T @ xy / max(len(xy), 1)
    w, v = np.linalg.eigh(cov)
    ratio = float(np.sqrt(w[1] / w[0])) if w[0] > 1e-12 else np.inf
    return float(np.arctan2(v[1, 1], v[0, 1])), ratio


def _rot_z(yaw: float) -> FloatArray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(slots=True)
class _Candidate:
    """A segment with its (sub-sampled) points in the up frame and its hypotheses for one model."""

    label: int
    points_up: FloatArray
    parts: dict[int, tuple[float, float, float]]  # part index -> (corr, corr_min, q)
    weight: float  # pixels


def _cameras(trial: IntArray, yaw: FloatArray, t: FloatArray) -> FloatArray:
    """The camera centre (the up frame's origin) in the object frame of each point's trial."""
    return _to_local(np.zeros((len(trial), 3)), trial, yaw, t)


def _to_local(points_up: FloatArray, trial: IntArray, yaw: FloatArray, t: FloatArray) -> FloatArray:
    """Object-frame coordinates Rz(yaw)ᵀ (u − t) of up-frame points, each under its trial's pose."""
    d = points_up - t[trial]
    c, s = np.cos(yaw)[trial], np.sin(yaw)[trial]
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)


def _icp_batch(
    points_up: FloatArray,
    parts: IntArray,
    trial: IntArray,
    yaw: FloatArray,
    t: FloatArray,
    cloud: ModelCloud,
    cfg: AlignmentConfig,
) -> tuple[FloatArray, FloatArray]:
    """4-DoF ICP of every trial at once (step 3): model point m maps to Rz(yaw) m + t (up frame).

    ``trial`` says which trial each point belongs to; the closed-form update (2-D Procrustes about
    the up axis, then the mean offset) is summed per trial with ``bincount``.
    """
    n_trials = len(yaw)
    yaw, t = yaw.copy(), t.copy()
    for it in range(cfg.icp_iterations):
        gate = cfg.gate_start + (cfg.gate_end - cfg.gate_start) * it / max(cfg.icp_iterations - 1, 1)
        d, j = cloud.nearest(_to_local(points_up, trial, yaw, t), parts, gate, _cameras(trial, yaw, t))
        ok = np.isfinite(d)
        tr = trial[ok]
        m = cloud.points[j[ok]]
        u = points_up[ok]
        n = np.bincount(tr, minlength=n_trials).astype(np.float64)
        good = n >= 3
        if not np.any(good):
            break
        nn = np.maximum(n, 1.0)
        mc = (
            np.stack([np.bincount(tr, weights=m[:, k], minlength=n_trials) for k in range(3)], axis=1)
            / nn[:, None]
        )
        uc = (
            np.stack([np.bincount(tr, weights=u[:, k], minlength=n_trials) for k in range(3)], axis=1)
            / nn[:, None]
        )
        a = m[:, :2] - mc[tr, :2]
        b = u[:, :2] - uc[tr, :2]
        sin_sum = np.bincount(tr, weights=a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], minlength=n_trials)
        cos_sum = np.bincount(tr, weights=a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1], minlength=n_trials)
        new_yaw = np.where(good, np.arctan2(sin_sum, cos_sum), yaw)  # maximises Σ bᵀ Rz a
        c, s = np.cos(new_yaw), np.sin(new_yaw)
        rot_mc = np.stack([c * mc[:, 0] - s * mc[:, 1], s * mc[:, 0] + c * mc[:, 1], mc[:, 2]], axis=1)
        new_t = np.where(good[:, None], uc - rot_mc, t)
        converged = np.all(np.abs(new_yaw - yaw) < 1e-4) and np.all(np.abs(new_t - t) < 1e-4)
        yaw, t = new_yaw, new_t
        if converged:
            break
    return yaw, t


def _fits_batch(
    pts: FloatArray,
    parts: IntArray,
    pair: IntArray,
    n_pairs: int,
    yaw: FloatArray,
    t: FloatArray,
    cloud: ModelCloud,
    dist: float,
    active: np.ndarray | None = None,
) -> FloatArray:
    """(n_trials, n_pairs): fraction of each (segment, part) pair's points within ``dist`` of the part.

    ``pair`` must be sorted (the points of each pair contiguous).  Only the (trial, pair)
    combinations where ``active`` (n_trials, n_pairs) is True are looked up; the others are 0.
    """
    n_trials = len(yaw)
    counts = np.bincount(pair, minlength=n_pairs)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    if active is None:
        active = np.ones((n_trials, n_pairs), dtype=bool)
    k_idx, q_idx = np.nonzero(active)
    out = np.zeros((n_trials, n_pairs))
    if len(k_idx) == 0:
        return out
    reps = counts[q_idx]
    combo = np.repeat(np.arange(len(k_idx)), reps)
    offset = np.arange(int(reps.sum())) - np.repeat(np.cumsum(reps) - reps, reps)
    point = starts[q_idx][combo] + offset
    trial = k_idx[combo]
    d, _ = cloud.nearest(_to_local(pts[point], trial, yaw, t), parts[point], dist, _cameras(trial, yaw, t))
    hits = np.bincount(combo, weights=np.isfinite(d).astype(np.float64), minlength=len(k_idx))
    out[k_idx, q_idx] = hits / np.maximum(reps, 1)
    return out


def _free_space_violations(
    cloud_points: FloatArray,
    T_cam_obj: FloatArray,
    depth: np.ndarray,
    intrinsics: CameraIntrinsics,
    margin: float,
) -> FloatArray:
    """Per pose (n, 4, 4): fraction of in-image model points in front of the measured surface by > margin.

    The count is eq. 17's N_VMP, ``T(k − d − ε)``, over the points that project onto measured depth.
    """
    p = T_cam_obj[:, :3, :3] @ cloud_points.T + T_cam_obj[:, :3, 3:4]  # (n, 3, m)
    z = p[:, 2]
    zs = np.where(z > 1e-6, z, 1.0)
    u = np.rint(intrinsics.fx * p[:, 0] / zs + intrinsics.cx).astype(np.int64)
    v = np.rint(intrinsics.fy * p[:, 1] / zs + intrinsics.cy).astype(np.int64)
    inside = (z > 1e-6) & (u >= 0) & (u < intrinsics.width) & (v >= 0) & (v < intrinsics.height)
    k = np.where(
        inside, depth[np.clip(v, 0, intrinsics.height - 1), np.clip(u, 0, intrinsics.width - 1)], 0.0
    )
    measured = inside & (k > 0)
    viol = measured & (k - z - margin > 0)  # T(k − d − ε) of eq. 17
    n = measured.sum(axis=1)
    return np.asarray(np.where(n > 0, viol.sum(axis=1) / np.maximum(n, 1), 0.0), dtype=np.float64)


def align_objects(
    hypotheses: Sequence[SegmentHypotheses],
    library: PartLibrary,
    clouds: Mapping[str, ModelCloud],
    depth: ArrayLike,
    intrinsics: CameraIntrinsics,
    gravity_cam: ArrayLike,
    *,
    config: AlignmentConfig | None = None,
    rng: RNGLike = None,
    pose_ok: Callable[[str, Transform], bool] | None = None,
) -> tuple[ObjectHypothesis, ...]:
    """Object hypotheses by Monte Carlo alignment of model clouds to groups of segments.

    Parameters
    ----------
    hypotheses : sequence of SegmentHypotheses
        From :func:`mvrec.perception.part_hypotheses.part_hypotheses`.
    library : PartLibrary
        Gives each part's A_M and the models' part lists.
    clouds : mapping of model name to ModelCloud
        From :func:`model_clouds`; models without a cloud are skipped.
    depth : (H, W) float32 array
        The measured depth (metres, 0 = none), for the free-space check of step 5.
    intrinsics : CameraIntrinsics
    gravity_cam : (3,) array
        Gravity in the camera frame.
    config : AlignmentConfig, optional
    rng : Generator, int or None
        Randomness of the trials; the same seed gives the same hypotheses.
    pose_ok : callable(model, T_cam_obj) -> bool, optional
        Prior knowledge of where a model can stand (the paper's altitude bounds, §4): a trial
        whose pose fails it is not refined (step 5) nor kept (step 6), so it cannot take the
        place of an admissible hypothesis among the ``max_per_model`` best.  Without it, the
        floor — flat and horizontal like a table top, and larger — won every table's three
        places, and the pipeline's altitude test then dropped all three (held-out seed 1: no
        table hypothesis at all in 8 of 23 scenes with a visible table).  Default: every pose
        is admissible.

    Returns
    -------
    tuple of ObjectHypothesis
        Best score first.  Empty when no segment has a part hypothesis (a legal result).

    Raises
    ------
    InputError
        On a depth image of the wrong size or a zero gravity vector.
    """
    cfg = config or AlignmentConfig()
    gen = as_rng(rng)
    d = np.asarray(depth, dtype=np.float32)
    if d.shape != intrinsics.shape:
        raise InputError(f"depth must have the intrinsics' shape {intrinsics.shape}; got {d.shape}")
    g = check_array(gravity_cam, "gravity_cam", shape=(3,), finite=True)
    if np.linalg.norm(g) < 1e-12:
        raise InputError("gravity_cam must be a non-zero 3-vector (gravity in the camera frame)")
    R_up = _up_frame(g)
    seg_by_label = {h.label: h for h in hypotheses}
    out: list[ObjectHypothesis] = []
    for model in sorted({p.model for h in hypotheses for p in h.parts}):
        cloud = clouds.get(model)
        if cloud is None:
            continue
        cands: list[_Candidate] = []
        for h in hypotheses:
            parts = {
                cloud.part_names.index(p.part): (p.correlation, p.corr_min, p.q)
                for p in h.parts
                if p.model == model and p.part in cloud.part_names
            }
            if not parts:
                continue
            pts = h.segment.points_cam
            if len(pts) > cfg.max_points_per_segment:
                pts = pts[gen.choice(len(pts), cfg.max_points_per_segment, replace=False)]
            cands.append(_Candidate(h.label, pts @ R_up, parts, float(h.segment.n_pixels)))
        if not cands:
            continue
        admissible = None if pose_ok is None else (lambda T, m=model: pose_ok(m, T))
        trials = _trials(cands, cloud, d, intrinsics, R_up, cfg, gen, admissible)
        kept: list[tuple[float, float, FloatArray, dict[int, tuple[int, float]]]] = []
        for score, viol, T, members in sorted(trials, key=lambda x: -x[0]):
            if score < cfg.min_score or len(kept) >= cfg.max_per_model:
                break
            if admissible is not None and not admissible(T):
                continue
            if any(np.linalg.norm(T[:3, 3] - k[2][:3, 3]) < cfg.nms_fraction * cloud.diameter for k in kept):
                continue
            kept.append((score, viol, T, members))
        for score, viol, T, members in kept:
            out.append(_hypothesis(model, cloud, library, seg_by_label, score, viol, T, members, cands))
    out.sort(key=lambda o: -o.score)
    return tuple(out)


def _trials(
    cands: list[_Candidate],
    cloud: ModelCloud,
    depth: np.ndarray,
    intrinsics: CameraIntrinsics,
    R_up: FloatArray,
    cfg: AlignmentConfig,
    gen: np.random.Generator,
    admissible: Callable[[Transform], bool] | None = None,
) -> list[tuple[float, float, FloatArray, dict[int, tuple[int, float]]]]:
    """Steps 1–5 for one model, all trials at once; each gives (score, violation, T_cam_obj, members).

    Trials whose pose after step 4 fails ``admissible`` are not refined.
    """
    seeds = [(ci, p) for ci, c in enumerate(cands) for p in c.parts if len(cloud.part_points(p))]
    if not seeds:
        return []
    w = np.array([np.sqrt(cands[ci].weight) * cands[ci].parts[p][2] for ci, p in seeds])
    w = w / w.sum() if w.sum() > 0 else np.full(len(seeds), 1.0 / len(seeds))
    n_trials = cfg.trials_per_model
    pick = gen.choice(len(seeds), size=n_trials, p=w)  # step 1
    seed_c = np.array([seeds[k][0] for k in pick])
    seed_p = np.array([seeds[k][1] for k in pick])
    # step 2 (yaw): every other trial aligns the horizontal principal axes of the seed segment and
    # its part (one of the 2 or, for a round footprint, 4 symmetric choices); the rest are random
    yaw = gen.uniform(0.0, 2.0 * np.pi, size=n_trials)
    axis_of_part = {p: _principal_angle(cloud.part_points(int(p))) for p in set(seed_p.tolist())}
    for k in range(0, n_trials, 2):
        a_seg, ratio = _principal_angle(cands[int(seed_c[k])].points_up)
        a_part, ratio_part = axis_of_part[int(seed_p[k])]
        n_sym = 4 if min(ratio, ratio_part) < 1.5 else 2
        yaw[k] = a_seg - a_part + 2.0 * np.pi * int(gen.integers(n_sym)) / n_sym
    # every third trial is seeded by two segments (another segment with a hypothesis of this model
    # within the model's diameter): a table's leg and its top fix the pose that neither fixes alone
    second: dict[int, tuple[int, int]] = {}
    seg_mean = [c.points_up.mean(axis=0) for c in cands]
    for k in range(2, n_trials, 3):
        ci = int(seed_c[k])
        near_seeds = [
            j
            for j, (cj, _) in enumerate(seeds)
            if cj != ci and np.linalg.norm(seg_mean[cj] - seg_mean[ci]) < cloud.diameter
        ]
        if near_seeds:
            wj = w[near_seeds] / w[near_seeds].sum()
            second[k] = seeds[near_seeds[int(gen.choice(len(near_seeds), p=wj))]]
    centroids = np.stack([cloud.part_points(int(p)).mean(axis=0) for p in seed_p])
    seg_centres = np.stack([seg_mean[ci] for ci in seed_c])
    for k, (cj, pj) in second.items():
        centroids[k] = 0.5 * (centroids[k] + cloud.part_points(int(pj)).mean(axis=0))
        seg_centres[k] = 0.5 * (seg_centres[k] + seg_mean[cj])
    c, s = np.cos(yaw), np.sin(yaw)
    rot_centroids = np.stack(
        [
            c * centroids[:, 0] - s * centroids[:, 1],
            s * centroids[:, 0] + c * centroids[:, 1],
            centroids[:, 2],
        ],
        axis=1,
    )
    t = seg_centres - rot_centroids  # step 2
    members0 = [
        [(int(ci), int(p))] + ([second[k]] if k in second else [])
        for k, (ci, p) in enumerate(zip(seed_c, seed_p, strict=True))
    ]
    pts = np.concatenate([cands[ci].points_up for mem in members0 for ci, _ in mem])
    trial = np.concatenate(
        [np.full(len(cands[ci].points_up), k) for k, mem in enumerate(members0) for ci, _ in mem]
    )
    part = np.concatenate([np.full(len(cands[ci].points_up), p) for mem in members0 for ci, p in mem])
    yaw, t = _icp_batch(pts, part, trial, yaw, t, cloud, cfg)  # step 3

    # every (segment, hypothesised part) pair, with its points stacked for one batched query
    pairs = [(cj, pp) for cj, cand in enumerate(cands) for pp in cand.parts]  # grouped by segment
    all_pts = np.concatenate([cands[cj].points_up for cj, _ in pairs])
    all_parts = np.concatenate([np.full(len(cands[cj].points_up), pp) for cj, pp in pairs])
    all_pair = np.concatenate([np.full(len(cands[cj].points_up), k) for k, (cj, _) in enumerate(pairs)])
    pair_weight = np.array([cands[cj].weight * cands[cj].parts[pp][2] for cj, pp in pairs])
    pair_cand = np.array([cj for cj, _ in pairs])
    starts = np.flatnonzero(np.r_[True, pair_cand[1:] != pair_cand[:-1]])
    sub = cloud.points[
        gen.choice(len(cloud.points), min(len(cloud.points), cfg.free_space_points), replace=False)
    ]

    def poses(yaw: FloatArray, t: FloatArray) -> FloatArray:
        c, s = np.cos(yaw), np.sin(yaw)
        Rz = np.zeros((len(yaw), 3, 3))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
        T = np.tile(np.eye(4), (len(yaw), 1, 1))
        T[:, :3, :3] = R_up @ Rz
        T[:, :3, 3] = t @ R_up.T
        return T

    pair_centre = np.stack([cands[cj].points_up.mean(axis=0) for cj, _ in pairs])
    model_centre = 0.5 * (cloud.points.min(axis=0) + cloud.points.max(axis=0))
    near = 0.5 * cloud.diameter + 2.0 * cfg.gate_start

    def evaluate(yaw: FloatArray, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Step 5's score of each pose, with the pair fits and the free-space violations."""
        c, s = np.cos(yaw), np.sin(yaw)
        centre = t + np.stack(
            [
                c * model_centre[0] - s * model_centre[1],
                s * model_centre[0] + c * model_centre[1],
                np.full(len(yaw), model_centre[2]),
            ],
            axis=1,
        )
        # only segments near the posed model can fit it
        active = np.linalg.norm(pair_centre[None, :, :] - centre[:, None, :], axis=2) < near
        fit = _fits_batch(all_pts, all_parts, all_pair, len(pairs), yaw, t, cloud, cfg.fit_distance, active)
        val = np.where(fit >= cfg.min_segment_fit, fit * pair_weight[None, :], 0.0)
        per_segment = np.maximum.reduceat(val, starts, axis=1)  # a segment is one part at a time
        viol = _free_space_violations(sub, poses(yaw, t), depth, intrinsics, cfg.free_space_margin)
        return per_segment.sum(axis=1) * (1.0 - viol), fit, viol

    def group(fit_row: FloatArray) -> dict[int, tuple[int, float]]:
        members: dict[int, tuple[int, float]] = {}
        for q, (cj, pp) in enumerate(pairs):
            f = float(fit_row[q])
            if f >= cfg.min_segment_fit and (cj not in members or f > members[cj][1]):
                members[cj] = (pp, f)
        return members

    def icp_on_groups(
        yaw: FloatArray, t: FloatArray, groups: list[dict[int, tuple[int, float]]]
    ) -> tuple[FloatArray, FloatArray]:
        pts_g, part_g, trial_g = [], [], []
        for k, members in enumerate(groups):
            for cj, (pp, _) in members.items():
                n = len(cands[cj].points_up)
                pts_g.append(cands[cj].points_up)
                part_g.append(np.full(n, pp))
                trial_g.append(np.full(n, k))
        if not pts_g:
            return yaw, t
        return _icp_batch(
            np.concatenate(pts_g), np.concatenate(part_g), np.concatenate(trial_g), yaw, t, cloud, cfg
        )

    # step 4: the segments that fit the seed's alignment join; ICP on the group; keep what is better
    score, fit, _ = evaluate(yaw, t)
    groups = [group(fit[k]) for k in range(n_trials)]
    yaw2, t2 = icp_on_groups(yaw, t, groups)
    score2, _, _ = evaluate(yaw2, t2)
    better = score2 > score
    yaw, t, score = np.where(better, yaw2, yaw), np.where(better[:, None], t2, t), np.maximum(score, score2)

    if admissible is not None:  # prior knowledge of the pose (align_objects' pose_ok)
        T4 = poses(yaw, t)
        score = np.where([admissible(T4[k]) for k in range(n_trials)], score, 0.0)
    # step 5: Monte Carlo refinement of the best trials: random yaw / horizontal shifts, kept if better
    order = np.argsort(-score, kind="stable")[: cfg.refine_trials]
    order = order[score[order] > 0]
    if len(order) == 0:
        return []
    by, bt, bs = yaw[order], t[order], score[order]
    n, m = len(order), cfg.refine_samples
    sy, st = cfg.refine_yaw, cfg.refine_shift * cloud.diameter
    for _ in range(cfg.refine_rounds):
        # each sample moves one of yaw, horizontal position, height (coordinate-wise moves
        # keep a good yaw while the height is corrected, and the other way round)
        kind = gen.integers(3, size=(n, m))
        cy = (by[:, None] + (kind == 0) * gen.normal(0.0, sy, (n, m))).ravel()
        shift = np.concatenate(
            [
                (kind == 1)[..., None] * gen.normal(0.0, st, (n, m, 2)),
                (kind == 2)[..., None] * gen.normal(0.0, 0.2 * st, (n, m, 1)),
            ],
            axis=2,
        )
        ct = (bt[:, None, :] + shift).reshape(-1, 3)
        cs = evaluate(cy, ct)[0].reshape(n, m)
        j = np.argmax(cs, axis=1)
        improve = cs[np.arange(n), j] > bs
        by = np.where(improve, cy.reshape(n, m)[np.arange(n), j], by)
        bt = np.where(improve[:, None], ct.reshape(n, m, 3)[np.arange(n), j], bt)
        bs = np.maximum(bs, cs[np.arange(n), j])
        sy *= cfg.refine_decay
        st *= cfg.refine_decay
    # a last ICP on the final groups polishes the fit, if it does not lower the score
    bs, fit, viol = evaluate(by, bt)
    groups = [group(fit[k]) for k in range(n)]
    y3, t3 = icp_on_groups(by, bt, groups)
    s3, fit3, viol3 = evaluate(y3, t3)
    use = s3 >= bs
    by, bt = np.where(use, y3, by), np.where(use[:, None], t3, bt)
    bs, fit, viol = np.where(use, s3, bs), np.where(use[:, None], fit3, fit), np.where(use, viol3, viol)
    T = poses(by, bt)
    results = []
    for k in range(n):
        members = group(fit[k])
        if members:
            results.append((float(bs[k]), float(viol[k]), T[k], members))
    return results


def _hypothesis(
    model: str,
    cloud: ModelCloud,
    library: PartLibrary,
    seg_by_label: Mapping[int, SegmentHypotheses],
    score: float,
    viol: float,
    T: FloatArray,
    members: dict[int, tuple[int, float]],
    cands: list[_Candidate],
) -> ObjectHypothesis:
    by_part: dict[int, list[SegmentEvidence]] = {}
    for cj, (pp, f) in members.items():
        c = cands[cj]
        h = seg_by_label[c.label]
        corr, corr_min, q = c.parts[pp]
        part = cloud.part_names[pp]
        by_part.setdefault(pp, []).append(
            SegmentEvidence(
                segment=c.label,
                correlation=corr,
                corr_min=corr_min,
                q=q,
                s=h.s(model, part),
                area_px=h.segment.n_pixels,
                area_m2=h.segment.area_m2,
                distance=h.segment.mean_distance,
                fit=f,
                touches_border=h.segment.touches_border,
            )
        )
    trained = {p.part: p for p in library.for_model(model)}
    parts = tuple(
        PartEvidence(
            part=cloud.part_names[pp],
            segments=tuple(sorted(by_part[pp], key=lambda s: s.segment)),
            model_area_m2=trained[cloud.part_names[pp]].area_m2 if cloud.part_names[pp] in trained else 0.0,
        )
        for pp in sorted(by_part)
    )
    names = library.part_names.get(model, cloud.part_names)
    found = {p.part for p in parts}
    missing = tuple(n for n in names if n not in found and n in trained)
    untrained = tuple(n for n in names if n not in found and n not in trained)
    return ObjectHypothesis(
        model=model,
        T_cam_obj=readonly(T),
        parts=parts,
        missing=missing,
        untrained=untrained,
        score=score,
        free_space_violation=viol,
    )
