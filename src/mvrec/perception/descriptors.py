"""Local descriptors of the temporal-integration front end: SHOT-352, FPFH-33 and SIFT-128.

The paper describes every keypoint by SIFT (on the RGB image) and SHOT (on the cloud)
(§III-A, §IV); FPFH is the geometric alternative Open3D ships.  Which library does what:

* **SIFT-128** — OpenCV (:func:`detect_sift`, ``cv2.SIFT``), detection and description in one
  pass.
* **FPFH-33** — Open3D (:func:`fpfh_descriptors`,
  ``open3d.pipelines.registration.compute_fpfh_feature`` with its ``indices`` argument).
* **SHOT-352** — written here by hand (:func:`shot_descriptors`), vectorised with numpy and
  SciPy's k-d tree: no maintained Python package computes SHOT (python-pcl, pclpy and pcl-py
  have been unmaintained since 2018–2021, Open3D and OpenCV have none; research/anchors.md
  §2).  It follows the published definition (Tombari, Salti, Di Stefano, "Unique signatures
  of histograms for local surface description", ECCV 2010) in PCL's ``SHOTEstimation``
  layout, not PCL's code.

SHOT, as implemented here
-------------------------
*Local reference frame* (Tombari et al. §4).  For a keypoint ``p`` and the surface points
``q_i`` within the support radius ``R`` (the point itself excluded), the weighted scatter
matrix is ``M = Σ w_i (q_i − p)(q_i − p)ᵀ / Σ w_i`` with ``w_i = R − ‖q_i − p‖``.  Its
eigenvectors give x (largest eigenvalue) and z (smallest); y = z × x.  Both signs differ
from PCL's majority votes (count the neighbours on each side of the axis), which are a coin
toss wherever the count is nearly tied — one neighbour entering the sphere at its border
flips the whole descriptor.  Here the sign of x makes the *weighted* sum
``Σ w_i (q_i − p) · x`` positive (continuous in the points: it flips only where that sum is
near zero; on a random 50,000-point surface, 0 of 2,000 frames flipped under a rigid motion,
against 21 with the count vote), and the sign of z is taken from the keypoint's
oriented normal (``z · n ≥ 0``), which is consistent whenever normals are (model outward,
scene towards the sensor; DESIGN §4.2).  Keypoints
with fewer than ``min_neighbors`` neighbours get no frame and an all-zero descriptor.

*Histogram* (PCL layout, 32 volumes × 11 cosine bins = 352).  The support sphere is split
into 8 azimuth sectors (45° each, sector ``s`` centred at ``−7π/8 + s·π/4`` around z from
x), 2 elevations (z > 0 is "upper") and 2 radial shells (split at ``R/2``).  Volume index
``4·s + 2·outer + upper``; descriptor entry ``11·volume + bin``.  Each neighbour votes with
the cosine ``cos θ = n_i · z`` between its normal and the frame's z axis, into 11 bins centred
at cos θ = −1, −0.8, …, 1.  As in SHOT, votes are interpolated linearly along each of the four
dimensions (cosine, radius, elevation, azimuth — azimuth circularly), every dimension
splitting a weight of 1 between the two nearest cells of that dimension (the others kept at
the nearest cell), so each neighbour adds 4 in total.  Finally the 352-vector is scaled to
unit Euclidean norm, as PCL does.

Because every quantity is a distance, a dot product or an angle in the local frame, the
descriptor is invariant to a rigid motion applied to points, normals and keypoints together
(``tests/perception/test_descriptors.py``).

Cost: one sparse radius search (``cKDTree.sparse_distance_matrix``) gives all
keypoint–neighbour pairs as flat arrays; frames come from one batched ``eigh``; the histogram
is one ``bincount``.  2,000 keypoints on a 50,000-point surface with a 4 cm support take
0.19–0.29 s on this project's shared 2-core VM; more figures in
:mod:`mvrec.perception.local_features`.

References
----------
Fäulhammer et al., ICRA 2015, §III-A, §IV; Tombari, Salti, Di Stefano, ECCV 2010 (SHOT);
Rusu, Blodow, Beetz, ICRA 2009 (FPFH); Lowe, IJCV 2004 (SIFT); research/anchors.md §2.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from mvrec._checks import check_array, check_count, check_image, check_positive
from mvrec._typing import FloatArray
from mvrec.errors import InputError

__all__ = [
    "FPFH_BINS",
    "SHOT_BINS",
    "SHOT_COS_BINS",
    "SHOT_VOLUMES",
    "SIFT_BINS",
    "detect_sift",
    "fpfh_descriptors",
    "shot_descriptors",
    "shot_frames",
]

SHOT_VOLUMES = 32
"""8 azimuth sectors × 2 elevations × 2 radial shells."""
SHOT_COS_BINS = 11
"""Cosine bins per volume (PCL: ``nr_shape_bins + 1``)."""
SHOT_BINS = SHOT_VOLUMES * SHOT_COS_BINS
"""352, PCL's SHOT352."""
FPFH_BINS = 33
"""3 × 11 bins (PCL, Open3D)."""
SIFT_BINS = 128
"""4 × 4 × 8 gradient bins (OpenCV)."""

_PI = np.pi


def _pairs(keypoints: FloatArray, surface: FloatArray, radius: float) -> tuple[np.ndarray, ...]:
    """All (keypoint, surface point, distance) pairs with 0 < distance ≤ radius, as flat arrays."""
    tk = cKDTree(keypoints)
    ts = cKDTree(surface)
    sdm = tk.sparse_distance_matrix(ts, radius, output_type="ndarray")
    k = np.asarray(sdm["i"], dtype=np.int64)
    j = np.asarray(sdm["j"], dtype=np.int64)
    d = np.asarray(sdm["v"], dtype=np.float64)
    # sparse_distance_matrix drops exact zeros (the keypoint itself), as SHOT wants
    keep = d > 0
    return k[keep], j[keep], d[keep]


def _check_cloud(
    points: ArrayLike, normals: ArrayLike, pname: str, nname: str
) -> tuple[FloatArray, FloatArray]:
    p = check_array(points, pname, shape=(None, 3), finite=True)
    n = check_array(normals, nname, shape=(len(p), 3), finite=True)
    return p, n


def _frames(
    k: np.ndarray,
    delta: np.ndarray,
    w: np.ndarray,
    keypoint_normals: FloatArray,
    min_neighbors: int,
) -> tuple[FloatArray, np.ndarray]:
    """Frames from flat pairs: keypoint index ``k``, offsets ``delta = q − p``, weights ``R − d``."""
    K = len(keypoint_normals)
    wsum = np.bincount(k, w, K)
    count = np.bincount(k, minlength=K)
    ok = (count >= min_neighbors) & (wsum > 0)
    cov = np.zeros((K, 3, 3))
    for a in range(3):
        wa = w * delta[:, a]
        for b in range(a, 3):
            c = np.bincount(k, wa * delta[:, b], K)
            cov[:, a, b] = c
            cov[:, b, a] = c
    cov[ok] /= wsum[ok, None, None]
    cov[~ok] = np.eye(3)
    _, vec = np.linalg.eigh(cov)  # ascending eigenvalues; columns are eigenvectors
    x = vec[:, :, 2].copy()
    z = vec[:, :, 0].copy()
    # sign of x: the weighted neighbours lie mostly on its positive side (module docstring)
    vote = np.bincount(k, w * np.einsum("ij,ij->i", delta, x[k].astype(delta.dtype)), K)
    x[vote < 0] *= -1.0
    # sign of z: the oriented normal at the keypoint (our choice; module docstring)
    z[np.einsum("ij,ij->i", z, keypoint_normals) < 0] *= -1.0
    y = np.cross(z, x)
    frames = np.stack([x, y, z], axis=1)
    frames[~ok] = 0.0
    return frames, ok


def shot_frames(
    keypoints: ArrayLike,
    keypoint_normals: ArrayLike,
    surface: ArrayLike,
    radius: float,
    *,
    min_neighbors: int = 5,
) -> tuple[FloatArray, np.ndarray]:
    """SHOT local reference frames (Tombari et al. 2010, §4; signs as in the module docstring).

    Parameters
    ----------
    keypoints : (K, 3) array-like
        Metres.
    keypoint_normals : (K, 3) array-like
        Oriented unit normals at the keypoints; they fix the sign of z.
    surface : (M, 3) array-like
        Support points, metres.
    radius : float
        Support radius, metres.
    min_neighbors : int, default 5
        Fewer neighbours: no frame (PCL requires 5).

    Returns
    -------
    frames : (K, 3, 3) float64
        Rows are the x, y, z axes (zeros where there is no frame).
    ok : (K,) bool
        Which keypoints have a frame.
    """
    kp, kn = _check_cloud(keypoints, keypoint_normals, "keypoints", "keypoint_normals")
    sp = check_array(surface, "surface", shape=(None, 3), finite=True)
    R = check_positive(radius, "radius")
    k, j, d = _pairs(kp, sp, R)
    return _frames(k, sp[j] - kp[k], R - d, kn, int(min_neighbors))


def shot_descriptors(
    keypoints: ArrayLike,
    keypoint_normals: ArrayLike,
    surface: ArrayLike,
    surface_normals: ArrayLike,
    *,
    radius: float = 0.04,
    min_neighbors: int = 5,
) -> np.ndarray:
    """SHOT-352 descriptors in PCL's layout (hand-written; see the module docstring).

    Parameters
    ----------
    keypoints : array-like, shape (K, 3)
        Keypoint positions, metres.
    keypoint_normals : array-like, shape (K, 3)
        Oriented unit normals at the keypoints (fix the sign of the frame's z axis).
    surface : array-like, shape (M, 3)
        The cloud the support is taken from (usually the down-sampled view), metres.
    surface_normals : array-like, shape (M, 3)
        Unit normals of ``surface`` (oriented consistently with ``keypoint_normals``).
    radius : float, default 0.04
        Support radius in metres (V4R ``keypoint_support_radii`` {0.04, 0.08}; the frame's
        radius equals it, PCL's default).
    min_neighbors : int, default 5
        Keypoints with fewer neighbours get an all-zero row (PCL writes NaN there; a
        :class:`~mvrec.perception.correspondences.FeatureSet` holds finite values and
        matching skips all-zero rows).

    Returns
    -------
    ndarray, shape (K, 352), float32
        Unit-norm descriptors (all-zero rows where undefined).

    Notes
    -----
    The work is linear in the number of keypoint–neighbour pairs: frames, local coordinates
    and votes are computed on flat pair arrays (float32 after the frames), and the histogram
    is one ``bincount`` of five votes per pair (the main cell collects the four "stay" shares,
    each dimension's neighbour cell its "move" share).  Measured times are in the module
    docstring of :mod:`mvrec.perception.local_features`.

    References
    ----------
    Tombari, Salti, Di Stefano, ECCV 2010; PCL ``SHOTEstimation`` layout (research/anchors.md §2).
    """
    kp, kn = _check_cloud(keypoints, keypoint_normals, "keypoints", "keypoint_normals")
    sp, sn = _check_cloud(surface, surface_normals, "surface", "surface_normals")
    R = check_positive(radius, "radius")
    K = len(kp)
    out = np.zeros((K, SHOT_BINS), dtype=np.float32)
    if K == 0 or len(sp) == 0:
        return out
    k, j, d = _pairs(kp, sp, R)
    delta = sp[j] - kp[k]
    frames, ok = _frames(k, delta, R - d, kn, int(min_neighbors))
    sel = ok[k]
    if not sel.all():
        k, j, d, delta = k[sel], j[sel], d[sel], delta[sel]
    if len(k) == 0:
        return out
    f32 = np.float32
    F = frames.astype(f32)[k]  # (P, 3, 3), rows x, y, z of each pair's keypoint frame
    loc = np.einsum("pij,pj->pi", F, delta.astype(f32))  # local coordinates (2× faster than matmul)
    xl, yl, zl = loc[:, 0], loc[:, 1], loc[:, 2]
    d32 = d.astype(f32)
    cos = np.einsum("ij,ij->i", sn.astype(f32)[j], F[:, 2])
    np.clip(cos, -1.0, 1.0, out=cos)
    half = f32(0.5)

    # cosine: 11 bins centred at cos θ = -1, -0.8, ..., 1
    t = (cos + f32(1.0)) * f32(0.5 * (SHOT_COS_BINS - 1))
    c_lo = np.minimum(t.astype(np.int32), SHOT_COS_BINS - 2)  # t ≥ 0: truncation is floor
    c_f = t - c_lo
    c_up = c_f >= half
    c_main = c_lo + c_up
    c_other = c_lo + ~c_up
    w_cos = np.minimum(c_f, f32(1.0) - c_f)  # share moved to the other bin
    # radius: shells centred at R/4 and 3R/4, split at R/2
    outer = d32 > f32(0.5 * R)
    r_t = np.clip(d32 / f32(0.5 * R) - half, 0.0, 1.0)  # 0 = inner centre, 1 = outer centre
    w_rad = np.where(outer, f32(1.0) - r_t, r_t)
    # elevation: upper (z > 0) centred at 45°, lower at 135°
    upper = zl > 0
    incl = np.arccos(np.clip(zl / d32, -1.0, 1.0))
    e_t = np.clip((incl - f32(0.25 * _PI)) / f32(0.5 * _PI), 0.0, 1.0)  # 0 = upper centre
    w_ele = np.where(upper, e_t, f32(1.0) - e_t)
    # azimuth: 8 sectors, sector s centred at -7π/8 + s·π/4, circular
    a_t = (np.arctan2(yl, xl) + f32(7.0 * _PI / 8.0)) / f32(0.25 * _PI) + f32(1.0)  # ≥ 0.5
    a_lo = a_t.astype(np.int32)
    a_f = a_t - a_lo
    a_up = a_f >= half
    a_main = (a_lo - 1 + a_up) % 8
    a_other = (a_lo - 1 + ~a_up) % 8
    w_az = np.minimum(a_f, f32(1.0) - a_f)

    vol = 4 * a_main + 2 * outer + upper  # PCL layout: 4·sector + 2·outer + upper
    base = k.astype(np.int32) * SHOT_BINS
    main = base + vol * SHOT_COS_BINS
    idx = np.concatenate(
        [
            main + c_main,
            main + c_other,  # cosine neighbour
            base + (vol + np.where(outer, -2, 2)) * SHOT_COS_BINS + c_main,  # other shell
            base + (vol + np.where(upper, -1, 1)) * SHOT_COS_BINS + c_main,  # other elevation
            base + (vol + 4 * (a_other - a_main)) * SHOT_COS_BINS + c_main,  # neighbouring sector
        ]
    )
    wts = np.concatenate([f32(4.0) - w_cos - w_rad - w_ele - w_az, w_cos, w_rad, w_ele, w_az])
    hist = np.bincount(idx, wts, K * SHOT_BINS).reshape(K, SHOT_BINS)
    norm = np.linalg.norm(hist, axis=1)
    good = norm > 0
    out[good] = hist[good] / norm[good, None]
    return out


def fpfh_descriptors(
    surface: ArrayLike,
    surface_normals: ArrayLike,
    indices: ArrayLike,
    *,
    radius: float = 0.04,
    max_nn: int = 100,
) -> np.ndarray:
    """FPFH-33 descriptors at surface points ``indices`` (Open3D).

    Parameters
    ----------
    surface : array-like, shape (M, 3)
        Cloud, metres.
    surface_normals : array-like, shape (M, 3)
        Consistently oriented unit normals (FPFH's pair features depend on their signs).
    indices : array-like of int, shape (K,)
        Keypoints as indices into ``surface``.
    radius : float, default 0.04
        Feature radius in metres (the SHOT support radius, V4R ``keypoint_support_radii``).
    max_nn : int, default 100
        Neighbours at most, ≥ 1 (Open3D's hybrid search; its tutorials use 100).

    Returns
    -------
    ndarray, shape (K, 33), float32
        Open3D's histograms (each of the three 11-bin parts sums to 200: the point's own SPFH,
        normalised to 100, plus its neighbours' weighted SPFHs, normalised to 100; all-zero rows where a
        keypoint has no neighbour).
    """
    import open3d as o3d

    sp, sn = _check_cloud(surface, surface_normals, "surface", "surface_normals")
    raw = np.asarray(indices)
    if raw.size and raw.dtype.kind not in "iu":
        raise InputError(
            f"indices must be integers (positions in surface); got {raw.dtype}: for a boolean mask pass "
            "np.flatnonzero(mask), and cast whole-number floats with .astype(int)"
        )
    idx = check_array(raw, "indices", shape=(None,), dtype=np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= len(sp)):
        raise InputError(
            f"indices must lie in 0..{len(sp) - 1} (points of surface); got {idx.min()}..{idx.max()}"
        )
    R = check_positive(radius, "radius")
    # Open3D's hybrid search crashes the interpreter (segmentation fault) with max_nn ≤ 0
    nn = check_count(max_nn, "max_nn", minimum=1)
    if len(idx) == 0:
        return np.zeros((0, FPFH_BINS), dtype=np.float32)
    # FPFH at a keypoint needs the SPFH of its neighbours, i.e. points within 2R: crop to them
    near, _ = cKDTree(sp[idx]).query(sp, k=1, distance_upper_bound=2.0 * R)
    keep = np.flatnonzero(np.isfinite(near))
    remap = np.full(len(sp), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    idx = remap[idx]
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sp[keep]))
    pc.normals = o3d.utility.Vector3dVector(sn[keep])
    feat = o3d.pipelines.registration.compute_fpfh_feature(
        pc, o3d.geometry.KDTreeSearchParamHybrid(radius=R, max_nn=nn), idx.tolist()
    )
    data = np.array(feat.data, dtype=np.float64).T
    data[~np.isfinite(data)] = 0.0
    return data.astype(np.float32)


def detect_sift(
    rgb: ArrayLike,
    *,
    n_features: int = 0,
    contrast_threshold: float = 0.04,
    edge_threshold: float = 10.0,
    mask: ArrayLike | None = None,
) -> tuple[FloatArray, np.ndarray]:
    """SIFT keypoints (DoG) and their 128-bin descriptors on an RGB image (OpenCV).

    Parameters
    ----------
    rgb : array-like, shape (H, W, 3), uint8
        Colour image.
    n_features : int, default 0
        Keep the best ``n_features`` keypoints (ranked by local contrast); 0 = all (OpenCV's
        default: ``SIFT::detectAndCompute`` keeps the best only when ``nfeatures > 0``, so a
        negative value would silently mean all too, and is refused).
    contrast_threshold : float, default 0.04
        OpenCV's DoG contrast threshold (Lowe's 0.03 on a [0, 1] scale per octave layer).
    edge_threshold : float, default 10
        OpenCV's edge-response threshold (Lowe's r = 10).
    mask : array-like, shape (H, W), bool or uint8, optional
        Detect only where the mask is non-zero (e.g. pixels with valid depth).

    Returns
    -------
    uv : ndarray, shape (n, 2), float64
        Keypoint positions (u = column, v = row), pixel centres at integers.
    descriptors : ndarray, shape (n, 128), float32

    Raises
    ------
    InputError
        If ``rgb`` or ``mask`` has the wrong shape or type, ``n_features`` is not a whole
        number ≥ 0, ``contrast_threshold`` is not a number ≥ 0 or ``edge_threshold`` not > 0.
    """
    import cv2

    n_keep = check_count(n_features, "n_features", minimum=0)
    contrast = check_positive(contrast_threshold, "contrast_threshold", strict=False)
    edge = check_positive(edge_threshold, "edge_threshold")
    img = check_image(rgb, "rgb", channels=3, dtype=np.uint8)
    gray = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2GRAY)
    m = None
    if mask is not None:
        mm = np.asarray(mask)
        if mm.shape != gray.shape:
            raise InputError(f"mask must have shape {gray.shape} (H, W) like rgb; got {mm.shape}")
        m = (mm != 0).astype(np.uint8) * 255
    sift = cv2.SIFT_create(  # type: ignore[attr-defined]
        nfeatures=n_keep,
        contrastThreshold=contrast,
        edgeThreshold=edge,
    )
    kps, desc = sift.detectAndCompute(gray, m)
    if not kps or desc is None:
        return np.zeros((0, 2)), np.zeros((0, SIFT_BINS), dtype=np.float32)
    uv = np.array([kp.pt for kp in kps], dtype=np.float64)
    return uv, np.asarray(desc, dtype=np.float32)
