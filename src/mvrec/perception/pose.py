"""Rigid pose from correspondences: weighted Kabsch/SVD, seeded RANSAC, and ICP refinement.

* :func:`kabsch` — least-squares rigid transform between paired points (Arun/Umeyama SVD
  solution without scale; the paper's SVD pose step, §III-E), with optional weights.
* :func:`ransac_pose` — RANSAC over minimal 3-point samples of one correspondence cluster
  (§III-E: "each cluster is post-processed by a RANSAC stage").  It is written here rather than
  taken from Open3D because Open3D's RANSAC draws from its own global generator and cannot be
  seeded per call; ours takes an ``rng`` (STYLE §8), so the same seed gives the same pose.
* :func:`icp_refine` — ICP of the model onto the scene with Open3D
  (``registration_icp``), 10 iterations by default (§IV-A), point-to-plane when scene normals
  are given, point-to-point otherwise.  Open3D sums over points in parallel threads, so
  repeated runs agree to round-off (~1e-16), not bit for bit.

  The registration runs in a frame whose origin is where the source's centroid starts (the
  target shifted, the result shifted back).  Open3D linearises the rotation about the origin
  of the frame it is given; about the camera, about a metre from the object, a small rotation
  moves the object by a large translation, and point-to-plane steps on a partial view (a box
  seen on one or two faces) diverged.  On the 718 ICP runs of hypothesis generation in 27
  recorded featint frames (bench seed 10, two dynamic sequences), 247 ended with no model
  point within the correspondence distance in the camera frame, 80 of them from a start
  where more than half of the points had one; centred, 71 and 12 did, and the mean final
  fitness rose from 0.61 to 0.78, with no extra ICP run.  On the held-out featint bench seeds 10
  and 11 (5 static and 3 dynamic sequences each), single-view recall rose by 0.007 to 0.022
  and featint's changed by −0.004 to +0.012, precision by −0.004 to +0.004.  The mean rotation
  errors of the objects found both before and after barely moved (single view 4.51 → 4.47°,
  featint 3.43 → 3.70° on seed 10); the objects found only now are mostly cans and bottles at
  the right place but turned about their axis of symmetry (mean error 40–80°), so V4R's
  5 cm / 30° rate counts one or two more false positives per set.

Fewer than three correspondences (or a degenerate, collinear sample) is a :class:`Failed`
result, not an exception (DESIGN §6).

References
----------
Fäulhammer et al., ICRA 2015, §III-E, §III-F, §IV-A.
K. S. Arun, T. S. Huang, S. D. Blostein, "Least-squares fitting of two 3-D point sets", TPAMI 1987.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import as_rng, check_array, check_finite, check_positive, check_transform, det3, is_count
from mvrec._typing import BoolArray, FloatArray, Transform
from mvrec.errors import ConfigError, Failed, InputError

__all__ = [
    "IcpConfig",
    "IcpResult",
    "RansacConfig",
    "RansacResult",
    "icp_refine",
    "kabsch",
    "ransac_pose",
]

_DEGENERATE = 1e-10
"""Smallest second singular value (m²) of the centred covariance below which points are collinear."""


def _pairs(source: ArrayLike, target: ArrayLike) -> tuple[FloatArray, FloatArray]:
    src = check_array(source, "source", shape=(None, 3), finite=True)
    dst = check_array(target, "target", shape=(None, 3), finite=True)
    if len(src) != len(dst):
        raise InputError(
            f"source and target must have the same number of points (pairs); got {len(src)} and {len(dst)}"
        )
    return src, dst


def _kabsch(src: FloatArray, dst: FloatArray, w: FloatArray | None = None) -> Transform | None:
    """Unchecked (weighted) Kabsch; None when the points are degenerate (collinear).

    ``w=None`` is the unweighted case (RANSAC's samples and inlier sets), which skips the
    weight products: about 95 → 60 µs per three-point sample on this project's 2-core VM,
    with bit-identical poses.
    """
    if w is None:
        wsum = float(len(src))
        cs = src.sum(axis=0) / wsum  # np.mean's arithmetic, without its overhead
        cd = dst.sum(axis=0) / wsum
        H = (src - cs).T @ (dst - cd)  # 3×3 cross-covariance
    else:
        wsum = float(w.sum())
        if wsum <= 0:
            return None
        cs = (w[:, None] * src).sum(axis=0) / wsum
        cd = (w[:, None] * dst).sum(axis=0) / wsum
        H = (w[:, None] * (src - cs)).T @ (dst - cd)  # 3×3 weighted cross-covariance
    U, S, Vt = np.linalg.svd(H)
    if S[1] < _DEGENERATE * max(1.0, wsum):
        return None
    R = Vt.T @ U.T
    if det3(R.tolist()) < 0:  # a reflection
        Vt[2] = -Vt[2]
        R = Vt.T @ U.T
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = cd - R @ cs
    return T


def kabsch(source: ArrayLike, target: ArrayLike, weights: ArrayLike | None = None) -> Transform | Failed:
    """The rigid transform ``T_target_source`` minimising Σ wᵢ ‖R sᵢ + t − dᵢ‖² (SVD).

    Parameters
    ----------
    source, target : array-like, shape (n, 3)
        Paired points (e.g. model keypoints in the object frame and scene keypoints in the
        camera frame), metres.
    weights : array-like, shape (n,), optional
        Non-negative weights (unitless; only their ratios matter); default all 1.

    Returns
    -------
    ndarray (4, 4) or Failed
        ``Failed`` with fewer than three pairs, all-zero weights, or collinear points.

    Raises
    ------
    InputError
        Shapes that do not match, non-finite values, negative weights.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> T = kabsch(p, p + [0.1, 0.2, 0.3])
    >>> np.round(T[:3, 3], 6).tolist()
    [0.1, 0.2, 0.3]
    >>> bool(kabsch(p[:2], p[:2]))
    False
    """
    src, dst = _pairs(source, target)
    if len(src) < 3:
        return Failed(f"fewer than three correspondences ({len(src)}): a rigid pose needs three")
    if weights is None:
        w = np.ones(len(src))
    else:
        w = check_array(weights, "weights", shape=(len(src),), finite=True)
        if (w < 0).any():
            raise InputError("weights must be ≥ 0")
        if w.max() > 0:
            # the minimiser does not depend on the weights' scale, but the degeneracy test of
            # _kabsch compares the weighted covariance with a threshold in m²: scale to max 1
            w = w / w.max()
    T = _kabsch(src, dst, w)
    if T is None:
        return Failed("degenerate correspondences: the points are collinear or all weights are zero")
    return T


@dataclass(frozen=True, slots=True, kw_only=True)
class RansacConfig:
    """Parameters of RANSAC on one correspondence cluster."""

    inlier_threshold: float = 0.015
    """Residual ‖R m + t − s‖ below which a pair is an inlier, metres; default 15 mm (= ε of
    eq. 8, paper §IV-A; V4R ``ransac_threshold`` 0.015)."""
    max_iterations: int = 500
    """Upper bound on minimal samples drawn; default 500 (not in the paper; clusters are small,
    so the adaptive bound below usually stops far earlier)."""
    confidence: float = 0.999
    """Probability of drawing at least one all-inlier sample, for the adaptive stop; default 0.999."""
    min_inliers: int = 3
    """Fewest inliers (pairs within ``inlier_threshold`` of the pose) of an accepted pose,
    correspondences (an integer ≥ 3); default 3, the minimal sample, i.e. nothing beyond what
    any pose needs.  With fewer, :func:`ransac_pose` returns ``Failed``; when the pose
    re-estimated on the best sample's inliers keeps fewer than this, those inliers are reported.

    In recognition (:func:`~mvrec.perception.local_recognition.hypotheses_from_correspondences`)
    RANSAC runs only on clusters of at least ``GroupingConfig.min_cluster_size`` correspondences
    (7, the paper's "at least 7", §IV-A), so that threshold, not this one, decides which
    evidence gets a pose: 3 rejects nothing there.  The pose of a 7-cluster can still rest on
    fewer than 7 inliers, since pairwise consistency within ε does not make every pair fit one
    rigid pose within 15 mm: on tests/pipelines/test_featint.py's three-view table (seed 1),
    15 of the 51 poses of the single-view and featint pipelines had 5 or 6.  A default of 7
    would drop those and change the pipelines' results."""

    def __post_init__(self) -> None:
        check_positive(self.inlier_threshold, "inlier_threshold")
        if not is_count(self.max_iterations, 1):
            raise ConfigError(f"max_iterations must be a positive integer; got {self.max_iterations!r}")
        if not 0.0 < check_finite(self.confidence, "confidence") < 1.0:
            raise ConfigError(f"confidence must lie in (0, 1); got {self.confidence!r}")
        if not is_count(self.min_inliers, 3):
            raise ConfigError(f"min_inliers must be an integer ≥ 3; got {self.min_inliers!r}")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class RansacResult:
    """Outcome of :func:`ransac_pose`.

    Attributes
    ----------
    T_target_source : ndarray (4, 4)
        Pose re-estimated by Kabsch on all inliers.
    inliers : ndarray (n,), bool
        Which pairs agree with the pose within the threshold.
    rmse : float
        Root-mean-square residual of the inliers, metres.
    iterations : int
        Samples drawn.
    """

    T_target_source: Transform
    inliers: BoolArray
    rmse: float
    iterations: int

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())


def ransac_pose(
    source: ArrayLike,
    target: ArrayLike,
    *,
    config: RansacConfig | None = None,
    rng: np.random.Generator | int | None = None,
) -> RansacResult | Failed:
    """Robust rigid pose of paired points by RANSAC over 3-point samples, then Kabsch on inliers.

    Parameters
    ----------
    source, target : array-like, shape (n, 3)
        Paired points (model, scene), metres.
    config : RansacConfig, optional
        Threshold 15 mm, at most 500 samples, adaptive stop at confidence 0.999.
    rng : Generator, int or None
        Randomness for the samples (STYLE §8); the same seed gives the same result.

    Returns
    -------
    RansacResult or Failed
        ``Failed`` with fewer than three pairs or when no sample yields ``min_inliers`` inliers.
    """
    cfg = config or RansacConfig()
    gen = as_rng(rng)
    src, dst = _pairs(source, target)
    n = len(src)
    if n < 3:
        return Failed(f"fewer than three correspondences ({n}): a rigid pose needs three")
    thr2 = cfg.inlier_threshold**2
    best_count = 0
    best_inliers = np.zeros(n, dtype=bool)
    best_err = np.inf
    needed = cfg.max_iterations
    it = 0
    while it < min(needed, cfg.max_iterations):
        it += 1
        sample = gen.choice(n, size=3, replace=False)
        T = _kabsch(src[sample], dst[sample])
        if T is None:
            continue
        res2 = np.sum((src @ T[:3, :3].T + T[:3, 3] - dst) ** 2, axis=1)
        inl = res2 < thr2
        count = int(inl.sum())
        err = float(res2[inl].sum())
        if count > best_count or (count == best_count and err < best_err):
            best_count, best_inliers, best_err = count, inl, err
            ratio = count / n
            if ratio >= 1.0:
                break
            # adaptive number of samples: log(1 − p) / log(1 − w³)
            denom = np.log1p(-(ratio**3)) if ratio > 0 else 0.0
            if denom < 0:
                needed = int(np.ceil(np.log1p(-cfg.confidence) / denom))
    if best_count < cfg.min_inliers:
        return Failed(
            f"RANSAC found no pose with ≥ {cfg.min_inliers} inliers within "
            f"{cfg.inlier_threshold * 1000:.1f} mm among {n} correspondences"
        )
    T = _kabsch(src[best_inliers], dst[best_inliers])
    if T is None:
        return Failed("degenerate RANSAC inlier set: the inlier points are collinear")
    res2 = np.sum((src @ T[:3, :3].T + T[:3, 3] - dst) ** 2, axis=1)
    inliers = res2 < thr2
    if int(inliers.sum()) < cfg.min_inliers:
        inliers = best_inliers
    rmse = float(np.sqrt(res2[inliers].mean()))
    return RansacResult(T_target_source=T, inliers=inliers, rmse=rmse, iterations=it)


@dataclass(frozen=True, slots=True, kw_only=True)
class IcpConfig:
    """Parameters of ICP refinement (Open3D ``registration_icp``)."""

    iterations: int = 10
    """ICP iterations; default 10 (paper §IV-A)."""
    max_correspondence_distance: float = 0.02
    """Largest model–scene pair distance used, metres; default 20 mm (V4R
    ``icp_max_correspondence`` 0.02, research/anchors.md §1.3)."""
    method: Literal["point_to_plane", "point_to_point"] = "point_to_plane"
    """Error metric; point-to-plane (needs scene normals; falls back to point-to-point without
    them) converges in fewer iterations on smooth surfaces; default point-to-plane."""

    def __post_init__(self) -> None:
        if not is_count(self.iterations, 0):
            raise ConfigError(f"iterations must be an integer ≥ 0; got {self.iterations!r}")
        check_positive(self.max_correspondence_distance, "max_correspondence_distance")
        if self.method not in ("point_to_plane", "point_to_point"):
            raise ConfigError(f"method must be 'point_to_plane' or 'point_to_point'; got {self.method!r}")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class IcpResult:
    """Outcome of :func:`icp_refine`.

    Attributes
    ----------
    T_target_source : ndarray (4, 4)
        Refined pose.
    fitness : float
        Fraction of source points with a target point within the correspondence distance.
    rmse : float
        RMS distance of those pairs, metres (0 when there are none).
    method : str
        The metric actually used.
    """

    T_target_source: Transform
    fitness: float
    rmse: float
    method: str


def icp_refine(
    source_points: ArrayLike,
    target_points: ArrayLike,
    T_init: ArrayLike,
    *,
    target_normals: ArrayLike | None = None,
    config: IcpConfig | None = None,
) -> IcpResult | Failed:
    """Refine ``T_target_source`` by ICP of the source (model) onto the target (scene), Open3D.

    Parameters
    ----------
    source_points : array-like, shape (n, 3)
        Model points in the object frame, metres.
    target_points : array-like, shape (m, 3)
        Scene points in the camera frame, metres.
    T_init : array-like (4, 4)
        Initial pose (e.g. from RANSAC).
    target_normals : array-like, shape (m, 3), optional
        Scene normals; needed for point-to-plane.
    config : IcpConfig, optional
        10 iterations, 20 mm, point-to-plane.

    Returns
    -------
    IcpResult or Failed
        ``Failed`` when either cloud has fewer than three points or ICP finds no pairs within
        the correspondence distance of the initial pose.
    """
    import open3d as o3d

    cfg = config or IcpConfig()
    src = check_array(source_points, "source_points", shape=(None, 3), finite=True)
    dst = check_array(target_points, "target_points", shape=(None, 3), finite=True)
    T0 = check_transform(T_init, "T_init")
    if len(src) < 3 or len(dst) < 3:
        return Failed(f"ICP needs ≥ 3 points in each cloud; got {len(src)} source and {len(dst)} target")
    # Registered in a frame centred where the source starts (see the module docstring): the
    # target moved by −c and the initial pose with it; fitness and RMSE are unchanged by this.
    c = T0[:3, :3] @ src.mean(axis=0) + T0[:3, 3]
    T0c = T0.copy()
    T0c[:3, 3] -= c
    s = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(src, dtype=np.float64)))
    t = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(dst - c))  # a new (writeable) array
    method = cfg.method
    estimation: Any
    if method == "point_to_plane" and target_normals is not None:
        t.normals = o3d.utility.Vector3dVector(
            np.array(check_array(target_normals, "target_normals", shape=dst.shape, finite=True))
        )
        estimation = o3d.pipelines.registration.TransformationEstimationPointToPlane()
    else:
        method = "point_to_point"
        estimation = o3d.pipelines.registration.TransformationEstimationPointToPoint()
    criteria = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=int(cfg.iterations))
    reg = o3d.pipelines.registration.registration_icp(
        s, t, cfg.max_correspondence_distance, T0c, estimation, criteria
    )
    if reg.fitness <= 0:
        return Failed(
            f"ICP found no scene point within {cfg.max_correspondence_distance * 1000:.0f} mm of the model"
        )
    T = np.asarray(reg.transformation, dtype=np.float64).copy()
    T[:3, 3] += c  # back into the target's frame
    # re-orthonormalise the rotation against round-off
    U, _, Vt = np.linalg.svd(T[:3, :3])
    T[:3, :3] = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    T[3] = [0.0, 0.0, 0.0, 1.0]
    return IcpResult(
        T_target_source=T, fitness=float(reg.fitness), rmse=float(reg.inlier_rmse), method=method
    )
