"""Configuration space of edge features (cooperative recognition paper, §2.1, eq. 3–4).

Each feature location ``c_i = (c_x,i, c_y,i)`` is replaced by its relative location among all
features::

    b_x,i = 1/(n − 1) · #{ j : c_x,i < c_x,j − ε_x }          (eq. 3–4, same for y)

so the representation is invariant to translation and (positive) scale of the image.  This is a
rank transform; it is computed by sorting in O(n log n), never with the n × n matrix of eq. 3
(DESIGN §4.1).

References
----------
Cooperative object recognition with belief nets, ``papers/cooperative_recognition_belief_nets``,
§2.1, eq. 1–4.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import as_rng, check_array
from mvrec._typing import FloatArray
from mvrec.errors import InputError

__all__ = ["configuration_space", "subsample_points"]


def configuration_space(points: ArrayLike, *, epsilon: tuple[float, float] = (0.0, 0.0)) -> FloatArray:
    """Map (n, 2) feature locations into the configuration space κ, eq. 3–4.

    Parameters
    ----------
    points : array-like, shape (n, 2)
        Feature locations ``(c_x, c_y)``, any unit (pixels); n ≥ 2.
    epsilon : (float, float), default (0, 0)
        Overlap tolerance ``(ε_x, ε_y)`` of eq. 3, in the unit of ``points``; ≥ 0.  With
        ``ε > 0`` the transform is invariant to translation but changes under scaling unless
        ε is scaled too.

    Returns
    -------
    ndarray, shape (n, 2)
        ``b_i = (b_x,i, b_y,i)`` in [0, 1]: the fraction of the other features lying more than
        ε beyond feature i along each axis.

    Raises
    ------
    InputError
        Fewer than two points (eq. 4 needs n_M > 1), non-finite points, negative ε.

    Examples
    --------
    >>> configuration_space([[0, 0], [1, 2], [2, 1]]).tolist()
    [[1.0, 1.0], [0.5, 0.0], [0.0, 0.5]]
    """
    c = check_array(points, "points", shape=(None, 2), finite=True)
    n = len(c)
    if n < 2:
        raise InputError(f"the configuration space needs at least 2 feature points (eq. 4: n_M > 1); got {n}")
    eps = check_array(epsilon, "epsilon", shape=(2,), finite=True)
    if np.any(eps < 0):
        raise InputError(f"epsilon must be ≥ 0 on both axes; got {eps.tolist()}")
    out = np.empty_like(c)
    for axis in range(2):
        s = np.sort(c[:, axis])
        # number of j with c_j > c_i + ε  ⇔  c_i < c_j − ε   (eq. 3); j = i never counts for ε ≥ 0
        greater = n - np.searchsorted(s, c[:, axis] + eps[axis], side="right")
        out[:, axis] = greater / (n - 1)  # eq. 4
    return out


def subsample_points(
    points: ArrayLike, n: int, *, rng: np.random.Generator | int | None = None
) -> FloatArray:
    """Draw ``n`` of the (m, 2) points without replacement (all of them if m ≤ n).

    The Kuiper significance of eq. 7–9 collapses to 0 for every pair once the samples hold
    thousands of points (m enters λ as √m), so edge points are subsampled to a fixed count
    before the test (DESIGN §4.1).

    Parameters
    ----------
    points : array-like, shape (m, 2)
        Feature locations, any unit (pixels).
    n : int
        Points to keep, ≥ 2 (no default; the pipeline's is 1000 for targets, 3000 for references).
    rng : Generator, int or None, default None
        Randomness of the draw.
    """
    p = check_array(points, "points", shape=(None, 2))
    if int(n) < 2:
        raise InputError(f"n must be ≥ 2 points; got {n}")
    if len(p) <= n:
        return p.copy()
    rng = as_rng(rng)
    return np.asarray(p[rng.choice(len(p), size=int(n), replace=False)], dtype=np.float64)
