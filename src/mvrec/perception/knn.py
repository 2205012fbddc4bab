"""k-nearest-neighbour classification of histograms with the χ² distance, and eq. 2.

The paper (§II-D, after Aldoma et al.) classifies a cluster's VFH by its k nearest database
views under the χ² distance ``d(x, y) = Σ_i (x_i − y_i)² / (x_i + y_i)`` (bins where both are 0
are skipped), the distance PCL's VFH tutorial uses through FLANN's ``ChiSquareDistance`` with a
brute-force index and k = 6 (research/anchors.md §2).  It is the negative of scikit-learn's
``additive_chi2_kernel``; the numpy version here avoids the dependency and is as fast for a
database of a few hundred views.

Eq. 2 turns the distances of the k nearest views into probabilities::

    P(y | x) = (Σ_a d_a − d_y) / Σ_b (Σ_a d_a − d_b) = (S − d_y) / ((k − 1) S),   S = Σ_a d_a

over the k nearest a, b, y only; the other views get a small floor (``floor``) so that one
frame can never rule a state out for good, then the whole vector is renormalised.  Degenerate
cases are reported by the result, not hidden: k = 1, or all k distances 0 (an exact match),
give equal probability to the k nearest.

References
----------
Odometry HMM paper §II-D and eq. 2; Aldoma et al., "Tutorial: Point Cloud Library —
Three-dimensional object recognition and 6 DoF pose estimation", IEEE RAM 2012.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, check_positive, is_count, readonly
from mvrec._typing import FloatArray, IntArray
from mvrec.errors import InputError

__all__ = ["KnnResult", "chi2_distances", "emission_probabilities", "knn_chi2"]


def chi2_distances(queries: ArrayLike, references: ArrayLike) -> FloatArray:
    """χ² distances between every query and every reference histogram.

    Parameters
    ----------
    queries : array-like, shape (m, b) or (b,)
    references : array-like, shape (n, b)
        Non-negative histograms.

    Returns
    -------
    ndarray, shape (m, n) (or (n,) for one query)
        ``Σ_i (q_i − r_i)² / (q_i + r_i)``, terms with ``q_i + r_i = 0`` omitted.

    Examples
    --------
    >>> chi2_distances([1.0, 0.0, 1.0], [[1.0, 0.0, 1.0], [0.0, 2.0, 1.0]]).tolist()
    [0.0, 3.0]
    """
    q = check_array(queries, "queries", finite=True)
    one = q.ndim == 1
    q = np.atleast_2d(q)
    r = check_array(references, "references", finite=True)
    if r.ndim != 2 or q.ndim != 2 or q.shape[1] != r.shape[1]:
        raise InputError(
            f"queries (m, b) and references (n, b) must share b bins; got {q.shape} and {r.shape}"
        )
    if r.shape[0] == 0:
        raise InputError("references is empty: the database has no views", source="references")
    if np.any(q < 0) or np.any(r < 0):
        raise InputError("histograms must be non-negative for the χ² distance")
    num = (q[:, None, :] - r[None, :, :]) ** 2
    den = q[:, None, :] + r[None, :, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0).sum(axis=2)
    return d[0] if one else d


def emission_probabilities(distances: ArrayLike, *, k: int = 6, floor: float = 1e-3) -> FloatArray:
    """Eq. 2: probabilities of every database view from its χ² distance to the observation.

    Parameters
    ----------
    distances : array-like, shape (n,)
        χ² distance of the observation to each of the n database views (≥ 0).
    k : int, default 6
        Neighbours that share the mass by eq. 2 (PCL's VFH tutorial uses k = 6; the paper does
        not say).  Clipped to n.
    floor : float, default 1e-3
        Probability given to each view outside the k nearest, before renormalisation (> 0, so
        one bad frame cannot rule a state out for ever).

    Returns
    -------
    ndarray, shape (n,)
        Sums to 1.  The k nearest get ``(1 − (n − k)·floor') · (S − d_y)/((k − 1) S)`` where
        ``floor'`` is the renormalised floor.

    Examples
    --------
    >>> emission_probabilities([1.0, 2.0, 3.0, 10.0], k=3, floor=0.0).round(4).tolist()
    [0.4167, 0.3333, 0.25, 0.0]
    """
    d = check_array(distances, "distances", shape=(None,), finite=True)
    n = len(d)
    if n == 0:
        raise InputError("distances is empty: the database has no views", source="distances")
    if np.any(d < 0):
        raise InputError("χ² distances must be ≥ 0")
    if not is_count(k, 1):
        raise InputError(f"k must be an integer ≥ 1; got {k!r}", source="k")
    fl = check_positive(floor, "floor", strict=False)
    kk = min(int(k), n)
    nearest = np.argsort(d, kind="stable")[:kk]
    dk = d[nearest]
    S = float(dk.sum())
    # eq. 2; when it is 0/0 (k = 1 or all k distances 0) the k nearest share equally.
    pk = np.full(kk, 1.0 / kk) if kk == 1 or S <= 0.0 else (S - dk) / ((kk - 1) * S)
    p = np.full(n, fl)
    p[nearest] = pk
    return np.asarray(p / p.sum(), dtype=np.float64)


@dataclass(frozen=True, slots=True, kw_only=True)
class KnnResult:
    """The k nearest views of one observation.

    Attributes
    ----------
    indices : ndarray, shape (k,)
        Database view indices, nearest first.
    distances : ndarray, shape (k,)
        Their χ² distances.
    probabilities : ndarray, shape (n_views,)
        Eq. 2 over all views (floor outside the k nearest).
    """

    indices: IntArray
    distances: FloatArray
    probabilities: FloatArray


def knn_chi2(query: ArrayLike, references: ArrayLike, *, k: int = 6, floor: float = 1e-3) -> KnnResult:
    """Brute-force χ² k-NN of one histogram over the database views, with eq. 2.

    Parameters
    ----------
    query : array-like, shape (b,)
    references : array-like, shape (n, b)
    k, floor
        As in :func:`emission_probabilities`.
    """
    d = chi2_distances(query, references)
    kk = min(int(k), len(d))
    idx = np.argsort(d, kind="stable")[:kk]
    return KnnResult(
        indices=readonly(idx.astype(np.int64)),
        distances=readonly(d[idx]),
        probabilities=readonly(emission_probabilities(d, k=k, floor=floor)),
    )
