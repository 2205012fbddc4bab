"""Point-cloud helpers: normals, voxel down-sampling, even strides, radius search, plane RANSAC,
an orthonormal basis of a plane.

Each helper uses whichever library was faster when measured on this project's 2-core machine
(200,000 uniform random points in a unit cube, median of 3, 2026-12-12):

==========================  =====================================  ===================================
task                        Open3D 0.20                            numpy / scipy 1.17
==========================  =====================================  ===================================
normals, 30 neighbours      1.03 s (``estimate_normals``) — used   2.36 s (cKDTree + batched ``eigh``)
voxel grid, 2 cm            59 ms (``voxel_down_sample``)          29 ms (bincount centroids) — used
radius 2 cm, 2,000 queries  140 ms incl. tree                      104 ms incl. tree — used
==========================  =====================================  ===================================

So normals come from Open3D and the other two are numpy/scipy.

:func:`plane_ransac` is written here although Open3D has ``segment_plane``: seeded with
``o3d.utility.random.seed``, that gave two different floors in 60 calls on one simulated
320 × 240 frame (2026-12-22; isl-org/Open3D#7475 reports the same), so a pipeline using it
could not repeat its own results.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from mvrec._checks import as_rng, check_array, check_count, check_positive
from mvrec._typing import FloatArray, IntArray, Points3D
from mvrec.errors import InputError

__all__ = [
    "bounding_diagonal",
    "estimate_normals",
    "even_stride",
    "orient_normals_towards",
    "plane_basis",
    "plane_ransac",
    "radius_search",
    "voxel_downsample",
    "voxel_groups",
]


def _finite_points(points: ArrayLike, name: str = "points") -> Points3D:
    p = check_array(points, name, shape=(None, 3))
    if not np.all(np.isfinite(p)):
        raise InputError(
            f"{name} must be finite; drop NaN points first (e.g. PointCloud.finite()); "
            f"{int(np.count_nonzero(~np.all(np.isfinite(p), axis=1)))} of {len(p)} are not"
        )
    return p


def bounding_diagonal(points: ArrayLike) -> float:
    """Length of the diagonal of the axis-aligned bounding box of finite ``points`` (n, 3), in
    their unit: the size check of model and scene files (a millimetre file read as metres)."""
    p = _finite_points(points)
    return float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) if len(p) else 0.0


def estimate_normals(
    points: ArrayLike,
    *,
    k: int = 30,
    radius: float | None = None,
    viewpoint: ArrayLike | None = (0.0, 0.0, 0.0),
) -> FloatArray:
    """Unit normals by PCA of each point's neighbourhood (Open3D), oriented towards a viewpoint.

    Parameters
    ----------
    points : array-like, shape (n, 3)
        Finite points, metres.
    k : int, default 30
        Number of neighbours, ≥ 3 to fit a plane (at most ``k`` within ``radius`` when a radius
        is given).
    radius : float, optional
        Neighbourhood radius in metres (hybrid search); ``None`` = pure k-nearest.
    viewpoint : array-like (3,) or None, default origin
        Normals are flipped to face this point (the sensor, for a cloud in the camera frame:
        DESIGN §4.2 — consistent orientation is what makes local descriptors repeatable).
        ``None`` leaves Open3D's arbitrary signs.

    Returns
    -------
    ndarray, shape (n, 3)
    """
    import open3d as o3d

    p = _finite_points(points)
    k = check_count(k, "k", minimum=3)  # neighbours to fit a plane to
    # Open3D refuses read-only arrays (our frozen values hold read-only arrays): pass a copy.
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(p, dtype=np.float64)))
    param: object
    if radius is None:
        param = o3d.geometry.KDTreeSearchParamKNN(k)
    else:
        param = o3d.geometry.KDTreeSearchParamHybrid(check_positive(radius, "radius"), k)
    pc.estimate_normals(param)
    n = np.asarray(pc.normals, dtype=np.float64)
    if viewpoint is not None:
        n = orient_normals_towards(p, n, viewpoint)
    return n


def orient_normals_towards(points: ArrayLike, normals: ArrayLike, viewpoint: ArrayLike) -> FloatArray:
    """Flip each normal so that it points towards ``viewpoint`` (n · (v − p) ≥ 0)."""
    p = check_array(points, "points", shape=(None, 3))
    n = check_array(normals, "normals", shape=p.shape)
    v = check_array(viewpoint, "viewpoint", shape=(3,), finite=True)
    flip = np.einsum("ij,ij->i", n, v - p) < 0
    out = n.copy()
    out[flip] *= -1.0
    return out


def voxel_downsample(
    points: ArrayLike, voxel_size: float, *, colors: ArrayLike | None = None
) -> tuple[Points3D, FloatArray | None, np.ndarray]:
    """Replace the points in each cubic voxel by their centroid.

    Parameters
    ----------
    points : array-like, shape (n, 3)
        Finite points, metres.
    voxel_size : float
        Voxel edge length, metres.
    colors : array-like, shape (n, c), optional
        Any per-point attribute to average alongside (colours, normals).

    Returns
    -------
    centroids : ndarray, shape (m, 3)
    averaged : ndarray, shape (m, c) or None
    voxel_of_point : ndarray, shape (n,), int64
        Index of the output point each input point went into.

    The voxels are ``floor(points / voxel_size)``, a grid anchored at the origin, and the
    output is in order of their (x, y, z) index.

    Raises
    ------
    InputError
        If a point is more than 2⁶² voxels from the origin (a voxel_size far too small for the
        points' coordinates), or ``colors`` does not match ``points``.

    Examples
    --------
    >>> import numpy as np
    >>> c, _, idx = voxel_downsample(np.array([[0.0, 0, 0], [0.01, 0, 0], [0.5, 0, 0]]), 0.1)
    >>> c.round(3).tolist(), idx.tolist()
    ([[0.005, 0.0, 0.0], [0.5, 0.0, 0.0]], [0, 0, 1])
    """
    p = _finite_points(points)
    size = check_positive(voxel_size, "voxel_size")
    if len(p) == 0:
        return p.copy(), None, np.zeros(0, dtype=np.int64)
    inverse, counts = voxel_groups(p, size)
    m = len(counts)
    cent = np.stack([np.bincount(inverse, p[:, i], m) for i in range(3)], axis=1) / counts[:, None]
    avg = None
    if colors is not None:
        c = check_array(colors, "colors")
        if c.shape[0] != len(p) or c.ndim != 2:
            raise InputError(f"colors must have shape ({len(p)}, c) to match points; got {c.shape}")
        avg = (
            np.stack([np.bincount(inverse, c[:, i], m) for i in range(c.shape[1])], axis=1) / counts[:, None]
        )
    return cent, avg, inverse.astype(np.int64)


#: Largest voxel count of the grid (the bounding box's, in voxels) whose flat index
#: ``(ix · ny + iy) · nz + iz`` fits in an int64; beyond it the indices are grouped as triples.
_MAX_PACKED_VOXELS = 2**63 - 1
#: Largest |coordinate| / voxel size, in voxels from the origin, held as an int64 voxel index.
_MAX_VOXEL_INDEX = 2.0**62


def voxel_groups(p: Points3D, size: float, name: str = "voxel_size") -> tuple[IntArray, IntArray]:
    """The voxel of each point (as an index into the sorted occupied voxels) and their counts.

    The voxels are ``floor(p / size)`` (a grid anchored at the origin), sorted by (x, y, z)
    index.  One int64 per point, the flat index in the cloud's bounding box of voxels, is the
    fast key; it overflows when the box holds more than 2⁶³ voxels (about 2 million along
    each axis: a 2 km cloud in 1 mm voxels), where two voxels could share a key and be merged.
    There the (x, y, z) triples are grouped themselves (``np.unique(axis=0)``, same order).
    ``name`` is the size's argument name, for the error when no integer index can hold the
    points' voxels.
    """
    scaled = np.floor(p / size)
    reach = float(np.abs(scaled).max())
    if not reach < _MAX_VOXEL_INDEX:
        lo, hi = p.min(axis=0), p.max(axis=0)
        raise InputError(
            f"{name} {size:g} m is too small for these points: they reach {reach:.3g} voxels "
            f"from the origin (x {lo[0]:g}..{hi[0]:g}, y {lo[1]:g}..{hi[1]:g}, z {lo[2]:g}..{hi[2]:g} m), "
            f"beyond the 2⁶² an integer voxel index holds. Use a larger {name}, or move the "
            "points near the origin first"
        )
    key = scaled.astype(np.int64)
    key -= key.min(axis=0)
    dims = key.max(axis=0) + 1
    if int(dims[0]) * int(dims[1]) * int(dims[2]) <= _MAX_PACKED_VOXELS:
        lin = (key[:, 0] * dims[1] + key[:, 1]) * dims[2] + key[:, 2]
        _, inverse, counts = np.unique(lin, return_inverse=True, return_counts=True)
    else:
        _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return inverse.reshape(-1), counts


def even_stride(rows: np.ndarray, at_most: int) -> np.ndarray:
    """Every k-th row, k the smallest stride that leaves at most ``at_most`` rows (all if fewer).

    A regular subsample that draws no randomness (a view onto ``rows``, not a copy).

    Examples
    --------
    >>> even_stride(np.arange(10), 4).tolist()
    [0, 3, 6, 9]
    >>> even_stride(np.arange(3), 4).tolist()
    [0, 1, 2]
    """
    n = check_count(at_most, "at_most", minimum=1)
    return rows[:: max(1, -(-len(rows) // n))]


def plane_basis(normal: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors ``(e1, e2)`` spanning the plane orthogonal to ``normal``.

    ``(e1, e2, n)`` is a right-handed orthonormal frame (``e1 × e2 = n``), so ``(p · e1, p · e2)``
    are the coordinates of ``p`` in the plane (a bird's-eye view when ``n`` is up).  ``e1`` is
    ``n × x̂``, or ``n × ŷ`` when ``n`` is within about 26° of the x axis (``|n_x| ≥ 0.9``), so
    the cross product never nears zero; ``e2 = n × e1``.

    Parameters
    ----------
    normal : array-like, shape (3,)
        The plane's normal: finite and non-zero.  A unit normal (length within 1e-9 of 1) is
        used as given, bit for bit; any other length is divided by its length first.

    Returns
    -------
    (ndarray, ndarray)
        ``e1`` and ``e2``, each shape (3,), float64.

    Raises
    ------
    InputError
        If ``normal`` is not a 3-vector, has NaN or inf, or is zero.

    Examples
    --------
    >>> e1, e2 = plane_basis([0.0, 0.0, 1.0])
    >>> e1.tolist(), e2.tolist()
    ([0.0, 1.0, 0.0], [-1.0, 0.0, 0.0])
    """
    n = check_array(normal, "normal", shape=(3,), finite=True)
    length = float(np.linalg.norm(n))
    if length < 1e-12:
        raise InputError(f"normal must be a non-zero vector (the plane's normal); got {n.tolist()}")
    if abs(length - 1.0) > 1e-9:  # a unit normal is used as given, bit for bit
        n = n / length
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def plane_ransac(
    points: ArrayLike,
    distance: float,
    *,
    iterations: int = 500,
    rng: np.random.Generator | int | None = None,
    up: ArrayLike | None = None,
    max_angle: float = float(np.pi / 2),
    score_points: int = 2000,
    triples: ArrayLike | None = None,
) -> tuple[FloatArray, float, IntArray] | None:
    """The plane with the most points within ``distance`` of it, by seeded RANSAC.

    Each candidate is the plane through three points; the candidates are scored together on
    an even subsample of about ``score_points`` points (:func:`even_stride`, no randomness),
    and only the winner's inliers are counted on all points.  They are refitted by SVD (least
    squares).  One (score_points × candidates) product replaces a pass over every point per
    candidate.

    Parameters
    ----------
    points : array-like, shape (n, 3)
        Finite points (metres).
    distance : float
        Inlier distance to the plane (metres).
    iterations : int, default 500
        Candidates drawn (``rng.integers``; a triple with a repeated or collinear point is
        dropped).
    rng : Generator or int, optional
        Seed of the draws.
    up : array-like, shape (3,), optional
        Keep only candidates whose normal is within ``max_angle`` of ``±up``, and turn the
        result's normal to ``up``'s side.
    max_angle : float, default π/2
        Radians; used with ``up``.
    score_points : int, default 2000
        Points the candidates are scored on.
    triples : array-like of int, shape (k, 3), optional
        The candidates' point indices, instead of drawing ``iterations`` of them.

    Returns
    -------
    (normal, offset, inliers) or None
        Unit normal ``n`` and offset ``d`` of ``n · p + d = 0`` after the refit, and the indices
        of the winner's inliers; None when no candidate is left, or it has fewer than 3 inliers.
        Of equally good candidates, the first drawn wins.
    """
    q = _finite_points(points)
    eps = check_positive(distance, "distance")
    n_score = check_count(score_points, "score_points", minimum=1)
    if len(q) < 3:
        return None
    if triples is None:
        k = check_count(iterations, "iterations", minimum=1)
        draws = as_rng(rng).integers(0, len(q), size=(k, 3))
    else:
        draws = check_array(triples, "triples", shape=(None, 3))
        good = (draws >= 0) & (draws < len(q)) & (draws == np.round(draws))
        if not np.all(good):
            raise InputError(
                f"triples must hold point indices 0..{len(q) - 1}; got {draws[~good][:5].tolist()} "
                f"among {int(np.count_nonzero(~good))} bad entries"
            )
        draws = draws.astype(np.int64)
    a, b, c = q[draws[:, 0]], q[draws[:, 1]], q[draws[:, 2]]
    n = np.cross(b - a, c - a)
    ln = np.linalg.norm(n, axis=1)
    ok = ln >= 1e-9
    n[ok] /= ln[ok, None]
    u = None
    if up is not None:
        u = check_array(up, "up", shape=(3,), finite=True)
        length = float(np.linalg.norm(u))
        if length < 1e-12:
            raise InputError("up must be a non-zero vector")
        if abs(length - 1.0) > 1e-9:  # a unit up is used as given, bit for bit
            u = u / length
        ok &= np.abs(n @ u) >= np.cos(max_angle)
    cand = np.flatnonzero(ok)
    if not len(cand):
        return None
    sub = even_stride(q, n_score)
    offsets = np.einsum("ij,ij->i", a[cand], n[cand])
    counts = (np.abs(sub @ n[cand].T - offsets) <= eps).sum(axis=0)
    j = int(cand[int(np.argmax(counts))])
    best = np.flatnonzero(np.abs((q - a[j]) @ n[j]) <= eps)
    if len(best) < 3:
        return None
    p = q[best]
    centre = p.mean(axis=0)
    normal = np.linalg.svd(p - centre, full_matrices=False)[2][2]
    if u is not None and normal @ u < 0:
        normal = -normal
    return normal, float(-normal @ centre), best


def radius_search(points: ArrayLike, queries: ArrayLike, radius: float) -> list[np.ndarray]:
    """Indices of ``points`` within ``radius`` (metres) of each query, via scipy's cKDTree.

    Returns
    -------
    list of ndarray
        One sorted int64 index array per query.
    """
    p = _finite_points(points)
    q = _finite_points(queries, "queries")
    r = check_positive(radius, "radius")
    tree = cKDTree(p)
    return [np.sort(np.asarray(ix, dtype=np.int64)) for ix in tree.query_ball_point(q, r)]
