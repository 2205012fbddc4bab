"""Single-view local-feature recognition core: correspondences → hypotheses → verified objects.

The stages of the temporal-integration paper after matching (§III-E, §III-F), for any set of
correspondences — those of the current view (single view, T = 1) or those accumulated over views
by the correspondence memory (§III-D), already in the current camera frame:

1. geometric-consistency grouping per model (eq. 8–9, :mod:`mvrec.perception.geometric_consistency`);
2. RANSAC on each cluster and a Kabsch pose (:mod:`mvrec.perception.pose`);
3. ICP of the model's visible points onto the scene, 10 iterations (§IV-A); RANSAC poses under
   which fewer than ``min_prefit`` of the visible model points have a scene point within the
   ICP distance are dropped first, and at most ``icp_max_points`` model points are registered
   (two cost cuts of ours);
4. de-duplication: hypotheses of the same model whose poses agree (centroid within
   ``dedup_distance`` and rotation within ``dedup_angle_deg``; V4R merges clusters within 2 cm
   and 10°) are kept once, the one with the most RANSAC inliers;
5. verification against the current view and the global choice
   (:mod:`mvrec.perception.verification`).

:func:`hypotheses_from_correspondences` does 1–4, :func:`recognize` all five.
:func:`suppress_interpenetrating` is a last step for the callers that report objects (not in
the paper): of two accepted instances of one model at one place, only the higher-scored stays.

References
----------
Fäulhammer et al., ICRA 2015, §III-E, §III-F, §IV-A; research/anchors.md §1.2–1.3.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from mvrec._checks import as_rng, check_finite, check_positive, is_count
from mvrec._typing import FloatArray
from mvrec.errors import ConfigError, Failed, InputError
from mvrec.geometry import even_stride, rotation_error
from mvrec.perception.correspondences import Correspondences
from mvrec.perception.geometric_consistency import GroupingConfig, group_correspondences
from mvrec.perception.pose import IcpConfig, IcpResult, RansacConfig, RansacResult, icp_refine, ransac_pose
from mvrec.perception.verification import (
    Hypothesis,
    ModelCloud,
    VerificationConfig,
    VerificationScene,
    verify_hypotheses,
    visible_model_points,
)

__all__ = [
    "LocalRecognitionConfig",
    "RecognitionResult",
    "hypotheses_from_correspondences",
    "placed_centroid",
    "recognize",
    "suppress_interpenetrating",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class LocalRecognitionConfig:
    """Every parameter of single-view hypothesis generation and verification.

    The stage configs carry their own field docstrings (unit, default, source).
    """

    grouping: GroupingConfig = field(default_factory=GroupingConfig)
    """Geometric-consistency grouping: ε = 15 mm, ε_n = 0.2, ≥ 7 (paper §IV-A)."""
    ransac: RansacConfig = field(default_factory=RansacConfig)
    """RANSAC per cluster: 15 mm threshold (paper §III-E)."""
    icp: IcpConfig = field(default_factory=IcpConfig)
    """ICP refinement: 10 iterations (paper §IV-A), 20 mm, point-to-plane."""
    verification: VerificationConfig = field(default_factory=VerificationConfig)
    """Verification: 15 mm inliers at 5 mm resolution, σ_L = 0.6, σ_AB = 0.5 (paper §IV-A)."""
    icp_visible_only: bool = True
    """Register only the model points visible under the RANSAC pose (V4R's HV does ICP on the
    visible points); default True."""
    dedup_distance: float = 0.02
    """Hypotheses of one model with centroids closer than this are duplicates, metres;
    default 20 mm (V4R multi-view cluster merging, research/anchors.md §1.2)."""
    dedup_angle_deg: float = 10.0
    """… and rotations closer than this, degrees; default 10° (V4R)."""
    icp_max_points: int = 1000
    """At most this many model points (an even stride through the visible ones) are registered
    by ICP; default 1000 (a cost cap, not in the paper: 10 iterations on 1000 points fix a
    RANSAC pose as well as on all of them)."""
    min_prefit: float = 0.1
    """A RANSAC pose under which fewer than this fraction of the visible model points have a
    scene point within the ICP distance is dropped before ICP (it cannot reach verification's
    ``min_fitness``); default 0.1 (a cost cut, not in the paper)."""

    def __post_init__(self) -> None:
        for name, cls in (
            ("grouping", GroupingConfig),
            ("ransac", RansacConfig),
            ("icp", IcpConfig),
            ("verification", VerificationConfig),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(
                    f"{name} must be a {cls.__name__}; got {type(getattr(self, name)).__name__}"
                )
        check_positive(self.dedup_distance, "dedup_distance")
        check_positive(self.dedup_angle_deg, "dedup_angle_deg")
        if not is_count(self.icp_max_points, 3):
            raise ConfigError(f"icp_max_points must be an integer ≥ 3; got {self.icp_max_points!r}")
        if not 0.0 <= check_finite(self.min_prefit, "min_prefit") <= 1.0:
            raise ConfigError(f"min_prefit must lie in [0, 1]; got {self.min_prefit!r}")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class RecognitionResult:
    """Outcome of :func:`recognize` on one view.

    Attributes
    ----------
    hypotheses : tuple of Hypothesis
        Every generated hypothesis, verified (``verified`` True or False, ``reason`` for the
        rejected ones).
    notes : tuple of str
        What was switched off and why (e.g. no colour).
    """

    hypotheses: tuple[Hypothesis, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def accepted(self) -> tuple[Hypothesis, ...]:
        """The hypotheses chosen by verification, highest score first."""
        return tuple(sorted((h for h in self.hypotheses if h.verified), key=lambda h: -h.score))


def _check_inputs(
    correspondences: Sequence[Correspondences],
    model_clouds: Mapping[str, ModelCloud],
    scene: VerificationScene,
) -> list[Correspondences]:
    if isinstance(correspondences, Correspondences):
        correspondences = [correspondences]
    out = list(correspondences)
    for i, c in enumerate(out):
        if not isinstance(c, Correspondences):
            raise InputError(f"correspondences[{i}] must be a Correspondences; got {type(c).__name__}")
        if c.model not in model_clouds:
            raise InputError(
                f"correspondences[{i}] are of model {c.model!r}, which has no cloud in model_clouds "
                f"({sorted(model_clouds)}); pass a ModelCloud for every model"
            )
    for name, m in model_clouds.items():
        if not isinstance(m, ModelCloud):
            raise InputError(f"model_clouds[{name!r}] must be a ModelCloud; got {type(m).__name__}")
    if not isinstance(scene, VerificationScene):
        raise InputError(f"scene must be a VerificationScene; got {type(scene).__name__}")
    return out


def _prefit(moved: FloatArray, scene: VerificationScene, distance: float, fraction: float) -> bool:
    """Whether at least ``fraction`` of ``moved`` have a scene point within ``distance``.

    Every fourth point is looked up first; when its hits alone reach the fraction the rest is
    not searched (half the RANSAC poses of ten-view frames have 0.9 or more of their points
    near the scene).  Otherwise the rest is looked up and the decision is the one of the
    whole set: hits / n < fraction, the same float comparison as the mean over all points.
    On the 103 prefits of views 10–12 of bench seed 0's first static sequence (640 × 480) the
    lookups took about 6 ms of CPU less per frame (prefit with visibility 82 → 65 ms for the
    three frames, best of 3; 2026-12-25, 2 cores AMD EPYC, shared), with the same decisions.
    """
    n = len(moved)
    first = np.zeros(n, dtype=bool)
    first[::4] = True
    hits = int(np.count_nonzero(np.isfinite(scene.nearest(moved[first], distance)[0])))
    if hits / n >= fraction:
        return True
    hits += int(np.count_nonzero(np.isfinite(scene.nearest(moved[~first], distance)[0])))
    return hits / n >= fraction


def _refine(
    model: ModelCloud, T0: np.ndarray, scene: VerificationScene, cfg: LocalRecognitionConfig
) -> IcpResult | Failed | None:
    """ICP of the visible model points; None when the pose explains too little to try."""
    src = model.points
    vis = visible_model_points(model, T0, scene, config=cfg.verification)
    if cfg.icp_visible_only and int(vis.sum()) >= 3:
        src = model.points[vis]
    src = even_stride(src, cfg.icp_max_points)
    if cfg.min_prefit > 0:
        if not vis.any():
            return None
        moved = model.points[vis] @ T0[:3, :3].T + T0[:3, 3]
        if not _prefit(moved, scene, cfg.icp.max_correspondence_distance, cfg.min_prefit):
            return None
    centre = T0[:3, :3] @ model.centroid + T0[:3, 3]
    region = scene.crop(centre, model.radius + cfg.icp.max_correspondence_distance)
    if len(region) < 3:
        return None
    return icp_refine(src, scene.points[region], T0, target_normals=scene.normals[region], config=cfg.icp)


def _duplicate(a: Hypothesis, b: Hypothesis, centroid: np.ndarray, cfg: LocalRecognitionConfig) -> bool:
    ca = a.T_cam_obj[:3, :3] @ centroid + a.T_cam_obj[:3, 3]
    cb = b.T_cam_obj[:3, :3] @ centroid + b.T_cam_obj[:3, 3]
    return bool(
        np.linalg.norm(ca - cb) < cfg.dedup_distance
        and np.degrees(rotation_error(a.T_cam_obj, b.T_cam_obj)) < cfg.dedup_angle_deg
    )


def hypotheses_from_correspondences(
    correspondences: Sequence[Correspondences],
    model_clouds: Mapping[str, ModelCloud],
    scene: VerificationScene,
    *,
    config: LocalRecognitionConfig | None = None,
    rng: np.random.Generator | int | None = None,
) -> list[Hypothesis]:
    """Object hypotheses from model–scene correspondences: group → RANSAC → ICP → de-duplicate.

    Parameters
    ----------
    correspondences : sequence of Correspondences
        One set per model (several sets of one model are concatenated), scene side in the
        current camera frame.
    model_clouds : mapping of str to ModelCloud
        Every model's surface cloud (object frame, outward normals), for ICP and visibility.
    scene : VerificationScene
        The current view.
    config : LocalRecognitionConfig, optional
    rng : Generator, int or None
        RANSAC's randomness (STYLE §8).

    Returns
    -------
    list of Hypothesis
        Not yet verified (``verified`` None), ordered by model, then by cluster size.  Each carries
        its cluster's RANSAC-inlier correspondences.
    """
    cfg = config or LocalRecognitionConfig()
    gen = as_rng(rng)
    sets = _check_inputs(correspondences, model_clouds, scene)
    by_model: dict[str, list[Correspondences]] = {}
    for c in sets:
        by_model.setdefault(c.model, []).append(c)
    out: list[Hypothesis] = []
    for name, parts in by_model.items():
        corr = Correspondences.concatenate(parts) if len(parts) > 1 else parts[0]
        model = model_clouds[name]
        kept: list[Hypothesis] = []
        # largest clusters first: their duplicates (fewer inliers) then skip ICP below
        for cluster in sorted(group_correspondences(corr, config=cfg.grouping), key=len, reverse=True):
            sub = corr.subset(cluster)
            rs = ransac_pose(sub.model_points, sub.scene_points, config=cfg.ransac, rng=gen)
            if not isinstance(rs, RansacResult):
                continue
            T = rs.T_target_source
            # A RANSAC pose that already duplicates a kept hypothesis with at least as many
            # inliers would be dropped after ICP (ICP only draws it closer): skip its ICP.
            # With the clusters largest first: 115 → 89 ICP runs on three recorded ten-view frames.
            probe = Hypothesis(model=name, T_cam_obj=T, n_support=len(cluster), n_inliers=rs.n_inliers)
            if any(_duplicate(h, probe, model.centroid, cfg) and rs.n_inliers <= h.n_inliers for h in kept):
                continue
            icp = _refine(model, T, scene, cfg)
            if icp is None:
                continue  # explains too little of the scene to be verified
            fit = 0.0
            if isinstance(icp, IcpResult):
                T, fit = icp.T_target_source, icp.fitness
            hyp = Hypothesis(
                model=name,
                T_cam_obj=T,
                n_support=len(cluster),
                n_inliers=rs.n_inliers,
                fit=fit,
                correspondences=sub.subset(rs.inliers),
            )
            dup = next((k for k, h in enumerate(kept) if _duplicate(h, hyp, model.centroid, cfg)), None)
            if dup is None:
                kept.append(hyp)
            elif hyp.n_inliers > kept[dup].n_inliers:
                kept[dup] = hyp
        out.extend(kept)
    return out


def placed_centroid(hypothesis: Hypothesis, model: ModelCloud) -> FloatArray:
    """The centroid of ``model`` under the hypothesis' pose, in the camera frame (metres)."""
    T = hypothesis.T_cam_obj
    return np.asarray(T[:3, :3] @ model.centroid + T[:3, 3])


def suppress_interpenetrating(
    hypotheses: Sequence[Hypothesis], model_clouds: Mapping[str, ModelCloud], fraction: float
) -> list[Hypothesis]:
    """The hypotheses without those that would interpenetrate a higher-scored one of their model.

    Two instances of one model whose centroids, under their poses, are closer than ``fraction``
    × the model's radius (centroid to its farthest point, :attr:`ModelCloud.radius`) cannot both
    be there: only the one with the higher verification ``score`` is kept (non-maximum
    suppression; not in the paper, whose global choice keeps both when they explain different
    scene points).  Different models never suppress each other.

    Parameters
    ----------
    hypotheses : sequence of Hypothesis
        Usually the accepted ones.
    model_clouds : mapping of str to ModelCloud
        Every model named by a hypothesis.
    fraction : float
        Unitless, > 0; featint and ``mvrec recognize`` use 0.5.

    Returns
    -------
    list of Hypothesis
        The survivors, highest score first.
    """
    check_positive(fraction, "fraction")
    kept: list[tuple[Hypothesis, FloatArray]] = []
    for h in sorted(hypotheses, key=lambda h: -h.score):
        model = model_clouds.get(h.model)
        if model is None:
            raise InputError(f"no model cloud for hypothesis model {h.model!r}; have {sorted(model_clouds)}")
        centre = placed_centroid(h, model)
        limit = fraction * model.radius
        if not any(k.model == h.model and np.linalg.norm(c - centre) < limit for k, c in kept):
            kept.append((h, centre))
    return [h for h, _ in kept]


def recognize(
    correspondences: Sequence[Correspondences],
    model_clouds: Mapping[str, ModelCloud],
    scene: VerificationScene,
    *,
    config: LocalRecognitionConfig | None = None,
    rng: np.random.Generator | int | None = None,
) -> RecognitionResult:
    """Recognise objects in the current view from correspondences (§III-E–F).

    Parameters are those of :func:`hypotheses_from_correspondences`.

    Returns
    -------
    RecognitionResult
        All hypotheses with what verification decided; ``.accepted`` are the chosen ones.
    """
    cfg = config or LocalRecognitionConfig()
    gen = as_rng(rng)
    hyps = hypotheses_from_correspondences(correspondences, model_clouds, scene, config=cfg, rng=gen)
    if not hyps:
        return RecognitionResult(hypotheses=(), notes=("no cluster of consistent correspondences",))
    verified, notes = verify_hypotheses(hyps, dict(model_clouds), scene, config=cfg.verification, rng=gen)
    return RecognitionResult(hypotheses=tuple(verified), notes=notes)
