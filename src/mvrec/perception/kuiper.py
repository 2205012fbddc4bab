"""Two-sample, two-dimensional Kuiper test (cooperative recognition paper, §2.2, eq. 5–9).

Written by hand: no maintained library offers a 2-D Kuiper test (astropy's ``kuiper_two`` is
one-dimensional only; research/anchors.md §4).

The empirical distribution function of a point set ``b`` in [0, 1]² is the lower-left quadrant
count ``F(z) = #{i : b_i ≤ z componentwise} / n`` (eq. 5), and the statistic is::

    D = max_z (F_T(z) − F_R(z)) + max_z (F_R(z) − F_T(z))                 (eq. 6)

Two ways to take the maxima are offered:

* ``"grid"`` (default): both ECDFs on a fixed G × G grid of nodes ``z = ((a+1)/G, (b+1)/G)``,
  a, b = 0..G−1.  The reference ECDFs are computed once, so one target is compared with every
  aspect of every model with one vectorised subtraction (:class:`KuiperReferences`).
* ``"points"``: at every combination of a pooled sample's x with a pooled sample's y, where
  the step functions change, so the maxima are exact (in 1-D this reduces to the pooled
  sample points, which is what the test against astropy checks).  Cost O((n_T + n_R)³): for
  tests and small sets only.

Significance (eq. 7–9, read as in DESIGN §4.1): with ``m = n_T n_R / (n_T + n_R)`` and
``λ = (√m + 0.155 + 0.24/√m) D``, the paper's ``Q(λ) = Σ_{j=-∞}^{∞} (1 − 4j²λ²) e^{−2j²λ²}``
equals ``1 − Q_KP(λ)`` with ``Q_KP(λ) = 2 Σ_{j≥1} (4j²λ² − 1) e^{−2j²λ²}``, the usual Kuiper tail
probability, so the hypothesis value ``h = 1 − Q(λ) = Q_KP(λ)`` is the p-value: high when the
shapes agree.

References
----------
Cooperative object recognition with belief nets, §2.2, eq. 5–9; Press et al., Numerical
Recipes, §14.3 (the λ approximation of eq. 8).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, readonly
from mvrec._typing import FloatArray
from mvrec.errors import InputError

__all__ = [
    "KuiperReferences",
    "ecdf_grid",
    "kuiper_probability",
    "kuiper_statistic",
    "kuiper_test",
]

_N_TERMS = 100
"""Terms of the Q_KP series; for λ ≥ 0.4 it has converged to double precision long before."""


def _unit_square_points(points: ArrayLike, name: str) -> FloatArray:
    p = check_array(points, name, shape=(None, 2), finite=True)
    if len(p) == 0:
        raise InputError(f"{name} must hold at least one point; got none")
    if p.min() < 0.0 or p.max() > 1.0:
        raise InputError(
            f"{name} must lie in [0, 1]² (configuration-space coordinates); got {p.min():.3g}..{p.max():.3g}"
        )
    return p


def ecdf_grid(points: ArrayLike, *, grid_size: int = 32) -> FloatArray:
    """The 2-D ECDF (eq. 5) of (n, 2) points in [0, 1]² on a G × G grid.

    Parameters
    ----------
    points : array-like, shape (n, 2)
        Configuration-space points (eq. 4), dimensionless, in [0, 1]².
    grid_size : int, default 32
        G, nodes per axis (≥ 2); the pipeline's default (:class:`mvrec.pipelines.AppearanceFeatures`).

    Returns
    -------
    ndarray, shape (G, G)
        ``F[a, b] = #{i : x_i ≤ (a+1)/G and y_i ≤ (b+1)/G} / n``.
    """
    p = _unit_square_points(points, "points")
    g = int(grid_size)
    if g < 2:
        raise InputError(f"grid_size must be ≥ 2; got {grid_size}")
    # bin a holds x in ((a)/G, (a+1)/G]; x = 0 goes to bin 0
    ix = np.clip(np.ceil(p[:, 0] * g).astype(np.int64) - 1, 0, g - 1)
    iy = np.clip(np.ceil(p[:, 1] * g).astype(np.int64) - 1, 0, g - 1)
    hist = np.bincount(ix * g + iy, minlength=g * g).reshape(g, g).astype(np.float64)
    return np.asarray(hist.cumsum(axis=0).cumsum(axis=1) / len(p), dtype=np.float64)


def _ecdf_at(points: FloatArray, z: FloatArray) -> FloatArray:
    """F_points evaluated at each row of z (quadrant ≤ count / n)."""
    le = (points[None, :, 0] <= z[:, None, 0]) & (points[None, :, 1] <= z[:, None, 1])
    return np.asarray(le.mean(axis=1), dtype=np.float64)


def kuiper_statistic(
    target: ArrayLike, reference: ArrayLike, *, method: str = "points", grid_size: int = 32
) -> float:
    """Kuiper statistic D of eq. 6 between two (n, 2) point sets in [0, 1]².

    Parameters
    ----------
    target, reference : array-like, shapes (n_T, 2) and (n_R, 2)
    method : {"points", "grid"}, default "points"
        Where the maxima are taken (module docstring).
    grid_size : int, default 32
        G for ``method="grid"``.

    Returns
    -------
    float
        D in [0, 2].

    Examples
    --------
    >>> kuiper_statistic([[0.1, 0.1]], [[0.9, 0.9]])
    1.0
    """
    t = _unit_square_points(target, "target")
    r = _unit_square_points(reference, "reference")
    if method == "grid":
        diff = ecdf_grid(t, grid_size=grid_size) - ecdf_grid(r, grid_size=grid_size)
        return float(max(diff.max(), 0.0) + max((-diff).max(), 0.0))
    if method != "points":
        raise InputError(f"method must be 'points' or 'grid'; got {method!r}")
    z = np.concatenate([t, r])
    # the ECDFs only change at a pooled x or a pooled y, so every (x, y) pair covers all cases
    xs, ys = np.unique(z[:, 0]), np.unique(z[:, 1])
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    diff = _ecdf_at(t, grid) - _ecdf_at(r, grid)
    # F_T − F_R is 0 below every point, so both maxima are at least 0
    return float(max(diff.max(), 0.0) + max((-diff).max(), 0.0))


def kuiper_probability(D: ArrayLike, n_target: ArrayLike, n_reference: ArrayLike) -> FloatArray:
    """Significance ``h = Q_KP(λ)`` of a Kuiper statistic, eq. 7–9 (high = similar).

    Parameters
    ----------
    D : array-like
        Statistics in [0, 2].
    n_target, n_reference : array-like of int
        Sample sizes n_M^T and n_M^R (broadcast against D).

    Returns
    -------
    ndarray
        p-values in [0, 1], shape of the broadcast inputs.

    Examples
    --------
    >>> float(kuiper_probability(0.0, 100, 100))
    1.0
    """
    d = np.asarray(D, dtype=np.float64)
    nt = np.asarray(n_target, dtype=np.float64)
    nr = np.asarray(n_reference, dtype=np.float64)
    if np.any(~np.isfinite(d)) or np.any(d < 0) or np.any(d > 2):
        raise InputError("D must lie in [0, 2]")
    if np.any(nt < 1) or np.any(nr < 1):
        raise InputError("sample sizes must be ≥ 1")
    m = nt * nr / (nt + nr)  # eq. 9
    lam = (np.sqrt(m) + 0.155 + 0.24 / np.sqrt(m)) * d  # eq. 8
    lam, m = np.broadcast_arrays(lam, m)
    j = np.arange(1, _N_TERMS + 1, dtype=np.float64)
    l2 = (lam[..., None] ** 2) * j**2
    q = 2.0 * np.sum((4.0 * l2 - 1.0) * np.exp(-2.0 * l2), axis=-1)  # Q_KP(λ) = 1 − Q(λ), eq. 7
    # The alternating series is useless for small λ, where Q_KP → 1 (Numerical Recipes' cut).
    q = np.where(lam < 0.4, 1.0, q)
    return np.asarray(np.clip(q, 0.0, 1.0), dtype=np.float64)


def kuiper_test(
    target: ArrayLike, reference: ArrayLike, *, method: str = "points", grid_size: int = 32
) -> tuple[float, float]:
    """Statistic D (eq. 6) and significance h = Q_KP(λ) (eq. 7–9) of two point sets."""
    t = _unit_square_points(target, "target")
    r = _unit_square_points(reference, "reference")
    D = kuiper_statistic(t, r, method=method, grid_size=grid_size)
    return D, float(kuiper_probability(D, len(t), len(r)))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class KuiperReferences:
    """Precomputed grid ECDFs of every aspect of every model, for vectorised matching.

    Attributes
    ----------
    ecdfs : ndarray, shape (n_models, n_aspects, G, G)
    counts : ndarray, shape (n_models, n_aspects), int64
        Number of points behind each ECDF (n_M^R of eq. 9).
    """

    ecdfs: FloatArray
    counts: np.ndarray

    def __post_init__(self) -> None:
        e = check_array(self.ecdfs, "ecdfs", shape=(None, None, None, None), finite=True)
        if e.shape[2] != e.shape[3]:
            raise InputError(f"ecdfs must be (n_models, n_aspects, G, G); got {e.shape}")
        c = check_array(self.counts, "counts", shape=e.shape[:2], dtype=np.int64)
        if np.any(c < 1):
            raise InputError("every reference needs at least one point")
        object.__setattr__(self, "ecdfs", readonly(e))
        object.__setattr__(self, "counts", readonly(c))

    @property
    def grid_size(self) -> int:
        return int(self.ecdfs.shape[2])

    @classmethod
    def from_points(cls, points: Sequence[Sequence[ArrayLike]], *, grid_size: int = 32) -> KuiperReferences:
        """From ``points[model][aspect]`` = (n, 2) configuration-space points.

        Raises
        ------
        InputError
            If the models do not all have the same number of aspects.
        """
        n_aspects = {len(a) for a in points}
        if len(points) == 0 or len(n_aspects) != 1 or 0 in n_aspects:
            raise InputError(
                f"every model needs the same, non-zero number of aspects; got counts {[len(a) for a in points]}"
            )
        ecdfs = np.stack(
            [np.stack([ecdf_grid(p, grid_size=grid_size) for p in aspects]) for aspects in points]
        )
        counts = np.array([[len(np.asarray(p)) for p in aspects] for aspects in points], dtype=np.int64)
        return cls(ecdfs=ecdfs, counts=counts)

    def statistics(self, target: ArrayLike) -> FloatArray:
        """D of eq. 6 between the target and every reference: shape (n_models, n_aspects)."""
        t = ecdf_grid(target, grid_size=self.grid_size)
        diff = t[None, None] - self.ecdfs
        dmax = np.maximum(diff.max(axis=(2, 3)), 0.0)
        dmin = np.maximum((-diff).max(axis=(2, 3)), 0.0)
        return np.asarray(dmax + dmin, dtype=np.float64)

    def hypotheses(self, target: ArrayLike) -> FloatArray:
        """h = Q_KP(λ) against every reference, shape (n_models, n_aspects) (eq. 7–9)."""
        t = _unit_square_points(target, "target")
        return kuiper_probability(self.statistics(t), len(t), self.counts)
