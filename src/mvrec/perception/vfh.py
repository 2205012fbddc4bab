"""Viewpoint Feature Histogram (VFH), 308 bins in PCL's layout (odometry HMM paper, §II-C.1).

Written by hand: no maintained Python package computes VFH (python-pcl, pclpy and pcl-py are
unmaintained since 2018–2021, PyPI ``vfh`` 0.1 is dead, Open3D has FPFH but no VFH;
research/anchors.md §2 and §4).  The layout and defaults follow PCL's ``VFHEstimation``
(Rusu et al., IROS 2010), implemented from the published definition, not from PCL's code:

* **extended FPFH, 4 × 45 bins.**  For every point ``p_i`` with normal ``n_i`` the pair
  features with the cluster's centroid ``c`` and mean normal ``n_c`` are computed in the
  Darboux frame of the pair (Rusu, FPFH, ICRA 2009): the *source* of the pair is the one whose
  normal makes the smaller angle with the line joining them; with ``d = p_t − p_s``,
  ``u = n_s``, ``v = (d × u)/‖d × u‖``, ``w = u × v``::

      f1 = atan2(w · n_t, u · n_t)    ∈ [−π, π]      bins 0–44
      f2 = v · n_t                    ∈ [−1, 1]      bins 45–89
      f3 = u · d / ‖d‖                ∈ [−1, 1]      bins 90–134
      f4 = ‖d‖                        (metres)       bins 135–179

  ``f4`` is binned as PCL does by default (``normalize_distances = false``): bin =
  round(100 · ‖d‖), i.e. centimetres from the centroid, clipped to 0..44; with
  ``normalize_distances=True`` it is scaled by the largest distance instead (scale invariant).
* **viewpoint component, 128 bins** (180–307): the cosine between each normal and the
  direction from the centroid to the viewpoint, ``(n_i · (v − c)/‖v − c‖ + 1)/2 · 128``.

With ``normalize_bins = true`` (PCL's default) each of the five sub-histograms sums to 100, so
a descriptor sums to 500 whatever the number of points.

Because every feature is a dot product or a distance between the cloud, its normals and the
viewpoint, the histogram does not change when one rigid motion is applied to all three — in
particular when the cloud turns about the camera's optical axis (the viewpoint is the camera
origin) — and it does not depend on the order of the points.  It does change when the object
turns about a vertical axis, which is what lets it tell aspects apart.

References
----------
Rusu, Bradski, Thibaux, Hsu, "Fast 3D recognition and pose using the Viewpoint Feature
Histogram", IROS 2010; PCL ``features/vfh.h`` defaults (research/anchors.md §2); odometry HMM
paper §II-C.1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array
from mvrec._typing import FloatArray
from mvrec.errors import InputError

__all__ = ["VFH_BINS", "VFH_LAYOUT", "vfh", "vfh_pair_features"]

VFH_LAYOUT = (45, 45, 45, 45, 128)
"""Bins of f1, f2, f3, f4 (distance) and the viewpoint component, in PCL's order."""
VFH_BINS = sum(VFH_LAYOUT)
"""308, the length of a VFH descriptor."""


def _source(value: ArrayLike, name: str, shape: tuple[int, ...]) -> FloatArray:
    """One source point (3,) for every pair, or one per target point, as an array of ``shape``."""
    a = check_array(value, name, finite=True)
    if a.shape != (3,) and a.shape != shape:
        raise InputError(
            f"{name} must have shape (3,) (one point for every pair) or {shape} like p_target; got {a.shape}"
        )
    return np.broadcast_to(a, shape)


def vfh_pair_features(
    p_source: ArrayLike, n_source: ArrayLike, p_target: ArrayLike, n_target: ArrayLike
) -> FloatArray:
    """Darboux-frame pair features (f1, f2, f3, f4) of point pairs (FPFH, Rusu 2009).

    Parameters
    ----------
    p_source, n_source : array-like, shape (3,) or (n, 3)
        First point(s) and unit normal(s).
    p_target, n_target : array-like, shape (n, 3)
        Second points and unit normals.

    Returns
    -------
    ndarray, shape (n, 4)
        ``f1`` (rad, [−π, π]), ``f2`` and ``f3`` (cosines, [−1, 1]), ``f4`` (metres).  Pairs of
        coincident points give zeros.

    Raises
    ------
    InputError
        If a source is neither one point nor one per target, or a value is NaN or infinite.
    """
    pt = check_array(p_target, "p_target", shape=(None, 3), finite=True)
    nt = check_array(n_target, "n_target", shape=pt.shape, finite=True)
    ps = _source(p_source, "p_source", pt.shape)
    ns = _source(n_source, "n_source", pt.shape)
    d = pt - ps
    f4 = np.linalg.norm(d, axis=1)
    ok = f4 > 1e-12
    dn = np.zeros_like(d)
    dn[ok] = d[ok] / f4[ok, None]
    a1 = np.einsum("ij,ij->i", ns, dn)
    a2 = np.einsum("ij,ij->i", nt, dn)
    # The source is the end whose normal is closer to the joining line: |cos| larger.
    swap = np.abs(a1) < np.abs(a2)
    u = np.where(swap[:, None], nt, ns)
    other = np.where(swap[:, None], ns, nt)
    dn = np.where(swap[:, None], -dn, dn)
    f3 = np.where(swap, -a2, a1)
    v = np.cross(dn, u)
    vn = np.linalg.norm(v, axis=1)
    okv = ok & (vn > 1e-12)
    v[okv] /= vn[okv, None]
    v[~okv] = 0.0
    w = np.cross(u, v)
    f2 = np.einsum("ij,ij->i", v, other)
    f1 = np.arctan2(np.einsum("ij,ij->i", w, other), np.einsum("ij,ij->i", u, other))
    out = np.stack([f1, f2, f3, f4], axis=1)
    out[~ok] = 0.0
    out[ok & ~okv, :2] = 0.0
    return np.asarray(out, dtype=np.float64)


def _bin(values: FloatArray, lo: float, hi: float, n: int) -> np.ndarray:
    b = np.floor((values - lo) / (hi - lo) * n).astype(np.int64)
    return np.clip(b, 0, n - 1)


def vfh(
    points: ArrayLike,
    normals: ArrayLike | None,
    *,
    viewpoint: ArrayLike = (0.0, 0.0, 0.0),
    normalize_distances: bool = False,
    normalize_bins: bool = True,
) -> FloatArray:
    """The 308-bin VFH of one cluster.

    Parameters
    ----------
    points : array-like, shape (n, 3)
        The cluster's points (metres), in the frame of ``viewpoint`` (camera frame: origin).
    normals : array-like, shape (n, 3)
        Unit normals of the points (e.g. :func:`mvrec.geometry.estimate_normals`).  Required:
        VFH is a histogram of normal angles.
    viewpoint : array-like, shape (3,), default origin
        The sensor position (PCL's default (0, 0, 0)).
    normalize_distances : bool, default False
        PCL's default: the distance component bins centimetres from the centroid (clipped at
        44 cm).  True scales by the largest distance (scale-invariant, loses size).
    normalize_bins : bool, default True
        PCL's default: each sub-histogram sums to 100.  False: raw counts.

    Returns
    -------
    ndarray, shape (308,)

    Raises
    ------
    InputError
        If there are no normals, no points, or shapes or values are bad.

    Examples
    --------
    >>> import numpy as np
    >>> pts = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [0.0, 0.1, 1.0]])
    >>> h = vfh(pts, np.tile([0.0, 0.0, -1.0], (3, 1)))
    >>> h.shape, round(float(h.sum()), 6)
    ((308,), 500.0)
    """
    if normals is None:
        raise InputError(
            "normals are required for VFH (a histogram of normal angles); "
            "estimate them with mvrec.geometry.estimate_normals(points)",
            source="normals",
        )
    p = check_array(points, "points", shape=(None, 3), finite=True)
    if len(p) == 0:
        raise InputError("the cluster is empty: VFH needs at least one point", source="points")
    n = check_array(normals, "normals", finite=True)
    if n.shape != p.shape:
        raise InputError(f"normals must have the points' shape {p.shape}; got {n.shape}", source="normals")
    norms = np.linalg.norm(n, axis=1)
    if np.any(norms < 1e-9):
        raise InputError(
            f"normals must be non-zero; {int(np.count_nonzero(norms < 1e-9))} are zero", source="normals"
        )
    n = n / norms[:, None]
    vp = check_array(viewpoint, "viewpoint", shape=(3,), finite=True)
    c = p.mean(axis=0)
    nc = n.mean(axis=0)
    ncn = float(np.linalg.norm(nc))
    nc = nc / ncn if ncn > 1e-12 else n[0]
    f = vfh_pair_features(c, nc, p, n)
    hist = np.zeros(VFH_BINS)
    o = 0
    b1, b2, b3, b4, bv = VFH_LAYOUT
    hist[o : o + b1] = np.bincount(_bin(f[:, 0], -np.pi, np.pi, b1), minlength=b1)
    o += b1
    hist[o : o + b2] = np.bincount(_bin(f[:, 1], -1.0, 1.0, b2), minlength=b2)
    o += b2
    hist[o : o + b3] = np.bincount(_bin(f[:, 2], -1.0, 1.0, b3), minlength=b3)
    o += b3
    if normalize_distances:
        dmax = float(f[:, 3].max())
        d_bins = _bin(f[:, 3], 0.0, dmax if dmax > 0 else 1.0, b4)
    else:
        d_bins = np.clip(np.rint(100.0 * f[:, 3]).astype(np.int64), 0, b4 - 1)
    hist[o : o + b4] = np.bincount(d_bins, minlength=b4)
    o += b4
    to_vp = vp - c
    tn = float(np.linalg.norm(to_vp))
    if tn < 1e-12:
        raise InputError("the viewpoint coincides with the cluster's centroid", source="viewpoint")
    cos_v = n @ (to_vp / tn)
    hist[o : o + bv] = np.bincount(_bin(cos_v, -1.0, 1.0, bv), minlength=bv)
    if normalize_bins:
        hist *= 100.0 / len(p)
    return hist
