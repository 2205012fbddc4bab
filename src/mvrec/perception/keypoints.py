"""Keypoints of the local-feature front end (temporal-integration paper, §III-C).

The single-view front end of Fäulhammer et al. pre-processes every RGB-D view with a distance
filter (2.5 m along the optical axis), estimates surface normals on the organised cloud and
extracts keypoints in two ways, as V4R's local pipelines do (research/anchors.md §1.3):

* **3-D keypoints** for the geometric descriptors (SHOT, FPFH): uniform sampling (V4R's
  ``UniformSamplingExtractor(0.02)``, the shipped SHOT configuration) or ISS (Open3D's
  :func:`open3d.geometry.keypoint.compute_iss_keypoints`).  Both pick points *of* the cloud,
  so a keypoint has the normal of the cloud point it sits on.
* **SIFT keypoints** detected on the RGB image (OpenCV, :func:`mvrec.perception.descriptors.detect_sift`)
  and lifted to 3-D through the depth of the pixel they fall in; keypoints without valid depth
  (or with depth beyond the distance filter, or without a normal) are dropped.

Normals on the organised cloud (:func:`organised_normals`) follow the "average 3-D gradient"
mode of PCL's integral-image normal estimation, which V4R runs on every view: the horizontal
and vertical differences of neighbouring pixels are averaged over a square window (box
filters, i.e. integral images, through OpenCV) and the normal is their cross product.
Differences across a depth jump larger than ``max_depth_change`` are left out, so normals do
not smooth across object borders.  The window averaging and the depth-change rule are
written here by hand on top of OpenCV's box filter: neither Open3D nor OpenCV estimates
normals of an organised depth image (Open3D's ``estimate_normals`` searches neighbours in 3-D,
five to ten times slower on a 640×480 view).

Unorganised clouds (laser scans, PCD scenes) get normals from Open3D
(:func:`mvrec.geometry.estimate_normals`) in :mod:`mvrec.perception.local_features`.

References
----------
Fäulhammer, Zillich, Vincze, "Temporal integration of feature correspondences for enhanced
recognition in cluttered and dynamic environments", ICRA 2015, §III-C (distance filter) and
§IV (keypoints: DoG/SIFT and SHOT); Holzer et al., "Adaptive neighborhood selection for
real-time surface normal estimation from organized point cloud data using integral images",
IROS 2012 (PCL's integral-image normals); Zhong, "Intrinsic shape signatures", ICCV-W 2009
(ISS).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from mvrec._checks import check_array, check_finite, check_positive
from mvrec._typing import FloatArray, IntArray, Points3D
from mvrec.errors import InputError
from mvrec.geometry import voxel_groups

__all__ = [
    "curvature",
    "distance_filter",
    "iss_keypoints",
    "lift_pixels",
    "organised_normals",
    "uniform_keypoints",
]


def distance_filter(points_org: ArrayLike, max_depth: float = 2.5) -> Points3D:
    """Drop points farther than ``max_depth`` along the optical axis (paper §III-C).

    Parameters
    ----------
    points_org : array-like, shape (H, W, 3) or (n, 3)
        Camera-frame points (metres, z forward); NaN marks missing points.
    max_depth : float, default 2.5
        Threshold on z in metres (paper §III-C: "a distance filter with a threshold of 2.5 m
        along the optical axis"; V4R's ``chop_z``).

    Returns
    -------
    ndarray, same shape
        A copy in which points with ``z > max_depth`` or ``z ≤ 0`` are NaN (an organised cloud
        stays organised).
    """
    p = np.array(points_org, dtype=np.float64)
    if p.ndim not in (2, 3) or p.shape[-1] != 3:
        raise InputError(f"points_org must have shape (H, W, 3) or (n, 3); got {p.shape}")
    zmax = check_positive(max_depth, "max_depth")
    z = p[..., 2]
    with np.errstate(invalid="ignore"):
        far = ~((z > 0) & (z <= zmax))
    p[far] = np.nan
    return p


def organised_normals(
    points_org: ArrayLike,
    *,
    window: int = 7,
    max_depth_change: float = 0.02,
    min_support: float = 0.25,
) -> FloatArray:
    """Unit normals of an organised cloud by averaged 3-D gradients, facing the sensor.

    For every pixel, the differences ``P(u+1, v) − P(u−1, v)`` and ``P(u, v+1) − P(u, v−1)``
    of valid neighbours whose depths differ by at most ``max_depth_change`` are summed over a
    ``window × window`` square (box filters); the normal is the cross product of the two sums,
    flipped to face the camera origin (``n · (0 − p) ≥ 0``, DESIGN §4.2).

    Parameters
    ----------
    points_org : array-like, shape (H, W, 3)
        Camera-frame organised cloud, metres; NaN = no data.
    window : int, default 7
        Side of the averaging window in pixels (odd, ≥ 3).  PCL's integral-image estimator
        as V4R configures it uses a smoothing size of 10 (research/anchors.md §1.4); 7 px
        keeps a 1 cm patch at 1 m with the 525 px Kinect focal length.
    max_depth_change : float, default 0.02
        Metres; differences across larger depth jumps are ignored (V4R's
        ``max_depth_change_factor`` 0.02).
    min_support : float, default 0.25
        Minimal fraction (in [0, 1]) of the window's differences that must be valid, in each
        direction; pixels with less support get no normal (our choice, not in the paper).

    Returns
    -------
    ndarray, shape (H, W, 3)
        Unit normals, NaN where the point is missing or the support too small.
    """
    import cv2

    p = check_array(points_org, "points_org")
    if p.ndim != 3 or p.shape[2] != 3:
        raise InputError(f"points_org must be an organised (H, W, 3) cloud; got shape {p.shape}")
    w = int(window)
    if w != window or w < 3 or w % 2 == 0:
        raise InputError(f"window must be an odd integer ≥ 3 pixels; got {window!r}")
    dz_max = check_positive(max_depth_change, "max_depth_change")
    support = check_finite(min_support, "min_support")
    if not 0.0 <= support <= 1.0:
        raise InputError(
            f"min_support must be a fraction in [0, 1] of the window's differences; got {min_support!r} "
            "(above 1 no pixel gets a normal)"
        )
    H, W = p.shape[:2]
    valid = np.isfinite(p[..., 0]) & np.isfinite(p[..., 1]) & np.isfinite(p[..., 2])
    q = np.where(valid[..., None], p, 0.0)
    ksize = (w, w)

    def _diffs(axis: int) -> tuple[FloatArray, FloatArray]:
        d = np.zeros_like(q)
        ok = np.zeros((H, W), dtype=bool)
        if axis == 1:
            np.subtract(q[:, 2:], q[:, :-2], out=d[:, 1:-1])
            np.logical_and(valid[:, 2:], valid[:, :-2], out=ok[:, 1:-1])
        else:
            np.subtract(q[2:], q[:-2], out=d[1:-1])
            np.logical_and(valid[2:], valid[:-2], out=ok[1:-1])
        ok &= np.abs(d[..., 2]) <= dz_max
        d *= ok[..., None]  # zero the differences across jumps and holes (all finite here)
        s = cv2.boxFilter(d, -1, ksize, normalize=False, borderType=cv2.BORDER_CONSTANT)
        # the counts are small integers: exact in float32
        c = cv2.boxFilter(ok.astype(np.float32), -1, ksize, normalize=False, borderType=cv2.BORDER_CONSTANT)
        return np.asarray(s, dtype=np.float64), np.asarray(c)

    gu, cu = _diffs(1)
    gv, cv_ = _diffs(0)
    # cross product, norm and orientation component-wise on the whole image: boolean gathers
    # and scatters of (H, W, 3) arrays cost more than the arithmetic they would save
    u0, u1, u2 = gu[..., 0], gu[..., 1], gu[..., 2]
    v0, v1, v2 = gv[..., 0], gv[..., 1], gv[..., 2]
    n = np.empty((H, W, 3))
    n[..., 0] = u1 * v2 - u2 * v1
    n[..., 1] = u2 * v0 - u0 * v2
    n[..., 2] = u0 * v1 - u1 * v0
    norm = np.sqrt(n[..., 0] * n[..., 0] + n[..., 1] * n[..., 1] + n[..., 2] * n[..., 2])
    need = support * w * w
    good = valid & (cu >= need) & (cv_ >= need) & (norm > 1e-12)
    # towards the origin: n · (0 − p) ≥ 0, i.e. flip where n · q > 0 (q = p where valid)
    side = n[..., 0] * q[..., 0] + n[..., 1] * q[..., 1] + n[..., 2] * q[..., 2]
    n /= np.where(good, norm, np.nan)[..., None]  # NaN where there is no normal
    n *= np.where(side > 0, -1.0, 1.0)[..., None]
    return n


def uniform_keypoints(points: ArrayLike, leaf: float = 0.02) -> IntArray:
    """Uniform sampling: per cubic voxel of side ``leaf``, the point nearest its centroid.

    PCL's ``UniformSampling`` as V4R uses it for SHOT keypoints (leaf 0.02 m,
    research/anchors.md §1.3), with one difference: PCL keeps the point nearest the voxel's
    *centre*, this the point nearest the centroid of the voxel's points (not measured against
    PCL's rule; the benchmarks were tuned with this one).  The result is a subset of the input
    points, one per occupied voxel either way.

    Parameters
    ----------
    points : array-like, shape (n, 3)
        Finite points, metres.
    leaf : float, default 0.02
        Voxel side in metres.

    Returns
    -------
    ndarray of int64
        Sorted indices into ``points``, one per occupied voxel.
    """
    p = check_array(points, "points", shape=(None, 3), finite=True)
    size = check_positive(leaf, "leaf")
    if len(p) == 0:
        return np.zeros(0, dtype=np.int64)
    # the voxel of each point, as voxel_downsample groups them (a packed key would overflow
    # beyond about 2 million voxels per axis and merge voxels far apart)
    inv, counts = voxel_groups(p, size, "leaf")
    m = len(counts)
    cent = np.stack([np.bincount(inv, p[:, i], m) for i in range(3)], axis=1) / counts[:, None]
    d2 = np.sum((p - cent[inv]) ** 2, axis=1)
    order = np.lexsort((d2, inv))  # by voxel, then distance to the voxel's centroid
    first = np.ones(len(order), dtype=bool)
    first[1:] = inv[order][1:] != inv[order][:-1]
    return np.sort(order[first]).astype(np.int64)


def curvature(points: ArrayLike, surface: ArrayLike, radius: float = 0.04) -> FloatArray:
    """Surface variation ``λ0 / (λ0 + λ1 + λ2)`` of the support of each point (Pauly et al. 2002).

    ``λ0 ≤ λ1 ≤ λ2`` are the eigenvalues of the covariance of the ``surface`` points within
    ``radius`` of the point (PCL's "curvature").  0 on a plane, at most 1/3.  V4R drops SHOT
    keypoints whose value is below 0.02 in a 4 cm support (``filter_planar``, its SHOT
    configuration; research/anchors.md §1.3): a plane has no distinctive shape.

    Parameters
    ----------
    points : array-like, shape (K, 3)
        Query points (keypoints), metres.
    surface : array-like, shape (M, 3)
        The cloud, metres.
    radius : float, default 0.04
        Support radius, metres.

    Returns
    -------
    ndarray, shape (K,)
        Surface variation; 0 where fewer than 3 neighbours exist.
    """
    q = check_array(points, "points", shape=(None, 3), finite=True)
    sp = check_array(surface, "surface", shape=(None, 3), finite=True)
    r = check_positive(radius, "radius")
    K = len(q)
    if K == 0 or len(sp) == 0:
        return np.zeros(K)
    sdm = cKDTree(q).sparse_distance_matrix(cKDTree(sp), r, output_type="ndarray")
    k = np.asarray(sdm["i"], dtype=np.int64)
    d = sp[np.asarray(sdm["j"], dtype=np.int64)] - q[k]  # offsets: no cancellation at 1 m
    n = np.bincount(k, minlength=K).astype(np.float64)  # the point itself (distance 0) is left out
    sums: FloatArray = np.stack([np.bincount(k, d[:, a], K) for a in range(3)], axis=1).astype(np.float64)
    cov = np.zeros((K, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            c = np.bincount(k, d[:, a] * d[:, b], K)
            cov[:, a, b] = c
            cov[:, b, a] = c
    ok = n >= 3
    nn = np.where(ok, n, 1.0)
    mean = sums / nn[:, None]
    cov = cov / nn[:, None, None] - mean[:, :, None] * mean[:, None, :]
    lam = np.linalg.eigvalsh(cov)
    tot = lam.sum(axis=1)
    out = np.where(ok & (tot > 0), np.clip(lam[:, 0], 0.0, None) / np.where(tot > 0, tot, 1.0), 0.0)
    return np.asarray(out, dtype=np.float64)


def iss_keypoints(
    points: ArrayLike,
    *,
    salient_radius: float = 0.02,
    non_max_radius: float = 0.02,
    gamma_21: float = 0.975,
    gamma_32: float = 0.975,
    min_neighbors: int = 5,
) -> IntArray:
    """Intrinsic Shape Signature keypoints (Zhong 2009) through Open3D.

    Parameters
    ----------
    points : array-like, shape (n, 3)
        Finite points, metres.
    salient_radius : float, default 0.02
        Metres; neighbourhood of the scatter matrix (Open3D's default estimates it from the
        cloud resolution; 2 cm matches the uniform-sampling leaf used otherwise).
    non_max_radius : float, default 0.02
        Metres; radius of the non-maximum suppression.
    gamma_21, gamma_32 : float, default 0.975
        Upper bounds on the eigenvalue ratios λ2/λ1 and λ3/λ2 (Open3D's defaults).
    min_neighbors : int, default 5
        Minimal neighbours within ``salient_radius`` (Open3D's default).

    Returns
    -------
    ndarray of int64
        Sorted indices into ``points`` of the keypoints.
    """
    import open3d as o3d

    p = check_array(points, "points", shape=(None, 3), finite=True)
    if len(p) == 0:
        return np.zeros(0, dtype=np.int64)
    writable = np.array(p, dtype=np.float64)  # Open3D refuses read-only arrays
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(writable))
    kp = o3d.geometry.keypoint.compute_iss_keypoints(
        pc,
        salient_radius=check_positive(salient_radius, "salient_radius"),
        non_max_radius=check_positive(non_max_radius, "non_max_radius"),
        gamma_21=float(gamma_21),
        gamma_32=float(gamma_32),
        min_neighbors=int(min_neighbors),
    )
    kpts = np.asarray(kp.points, dtype=np.float64)
    if len(kpts) == 0:
        return np.zeros(0, dtype=np.int64)
    _, idx = cKDTree(p).query(kpts, k=1)  # Open3D returns copies of input points
    return np.unique(np.asarray(idx, dtype=np.int64))


def lift_pixels(
    uv: ArrayLike, points_org: ArrayLike, normals_org: ArrayLike
) -> tuple[IntArray, Points3D, FloatArray]:
    """Lift image keypoints to 3-D through the organised cloud (paper §III-C, SIFT keypoints).

    Each keypoint takes the point and normal of the pixel it falls in (``round(u), round(v)``);
    keypoints outside the image, without depth (NaN point) or without a normal are dropped.

    Parameters
    ----------
    uv : array-like, shape (n, 2)
        Sub-pixel keypoint positions (u = column, v = row), OpenCV convention (pixel centres at
        integers).
    points_org, normals_org : array-like, shape (H, W, 3)
        Organised camera-frame cloud (after the distance filter) and its normals.

    Returns
    -------
    kept : ndarray of int64
        Indices into ``uv`` of the keypoints that were lifted.
    points : ndarray, shape (m, 3)
        Their 3-D positions (metres, camera frame) — exactly the cloud point of the pixel.
    normals : ndarray, shape (m, 3)
    """
    q = check_array(uv, "uv", shape=(None, 2), finite=True)
    p = check_array(points_org, "points_org")
    nrm = check_array(normals_org, "normals_org")
    if p.ndim != 3 or p.shape[2] != 3 or nrm.shape != p.shape:
        raise InputError(f"points_org and normals_org must both be (H, W, 3); got {p.shape} and {nrm.shape}")
    H, W = p.shape[:2]
    col = np.rint(q[:, 0]).astype(np.int64)
    row = np.rint(q[:, 1]).astype(np.int64)
    inside = (col >= 0) & (col < W) & (row >= 0) & (row < H)
    kept = np.flatnonzero(inside)
    pts = p[row[kept], col[kept]]
    nn = nrm[row[kept], col[kept]]
    ok = np.all(np.isfinite(pts), axis=1) & np.all(np.isfinite(nn), axis=1)
    return kept[ok].astype(np.int64), pts[ok], nn[ok]
