"""Correspondence grouping by geometric consistency (temporal-integration paper §III-E, eq. 8–9).

A set of model–scene correspondences of one model may hold several instances and many outliers,
so plain RANSAC is not enough (§III-E).  Under a rigid motion, distances between points are
preserved; two correspondences ``(m_j, s_i)`` and ``(m_l, s_k)`` are *consistent* when

* ``| ‖m_j − m_l‖ − ‖s_i − s_k‖ | < ε``                       (eq. 8, ε = 15 mm), and
* ``| n_m,jᵀ n_m,l − n_s,iᵀ n_s,k | < ε_n``                    (eq. 9, ε_n = 0.2),

the second comparing the angle between the two model normals with that between the two scene
normals (it needs consistently oriented normals: model outward, scene towards the sensor;
DESIGN §4.2).  A cluster is a set of mutually consistent correspondences.

Algorithm (the paper's "extended version" of Chen & Bhanu / PCL's ``GeometricConsistencyGrouping``):
correspondences are visited by ascending descriptor distance; each unused one seeds a cluster,
which grows greedily.  PCL adds candidates in descriptor order; here, among the candidates still
consistent with every member, the one consistent with the most other such candidates is added
next (a greedy maximum-clique step, close in spirit to V4R's graph-based grouping), which keeps a
lucky outlier from blocking a large inlier set.  A cluster is kept when it has at least
``min_cluster_size`` correspondences (the paper's "at least 7"; Willow 5); its members are then
taken.  The pairwise checks are vectorised over the candidate pairs (scene points closer than
the model's extent + ε, found with SciPy's k-d tree) into one (N, N) boolean matrix, so a few
thousand correspondences are cheap.  No maintained Python library offers this grouping (PCL's Python
bindings are dead, research/anchors.md §2), so it is written here with numpy.

References
----------
Fäulhammer et al., ICRA 2015, §III-E, eq. 8–9 and §IV-A (ε = 15 mm, ε_n = 0.2, ≥ 7).
H. Chen and B. Bhanu, "3D free-form object recognition in range images using local surface
patches", Pattern Recognition Letters 2007 (the paper's [22]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from mvrec._checks import check_positive
from mvrec._typing import BoolArray, IntArray
from mvrec.errors import ConfigError
from mvrec.perception.correspondences import Correspondences

__all__ = ["GroupingConfig", "consistency_matrix", "group_correspondences"]


@dataclass(frozen=True, slots=True, kw_only=True)
class GroupingConfig:
    """Parameters of geometric-consistency grouping."""

    consensus_distance: float = 0.015
    """ε of eq. 8, metres; default 15 mm (paper §IV-A)."""
    normal_tolerance: float = 0.2
    """ε_n of eq. 9 (difference of normal dot products, unitless); default 0.2 (paper §IV-A)."""
    check_normals: bool = True
    """Apply eq. 9 (the paper's optional angle check); default True (paper §III-E, V4R
    ``check_normals_orientation``)."""
    min_cluster_size: int = 7
    """Smallest accepted cluster, correspondences; default 7 (paper §IV-A; Willow: 5)."""
    max_clusters: int = 200
    """Stop after this many clusters per model (a cap on work, not in the paper); default 200."""
    max_correspondences: int = 8000
    """Only the this many correspondences with the smallest descriptor distances are grouped
    (the pairwise matrix takes N² bytes); default 8000 (a cap on memory, not in the paper)."""

    def __post_init__(self) -> None:
        check_positive(self.consensus_distance, "consensus_distance")
        check_positive(self.normal_tolerance, "normal_tolerance")
        if int(self.min_cluster_size) != self.min_cluster_size or self.min_cluster_size < 3:
            raise ConfigError(
                f"min_cluster_size must be an integer ≥ 3 (a pose needs three correspondences); "
                f"got {self.min_cluster_size!r}"
            )
        for name in ("max_clusters", "max_correspondences"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ConfigError(f"{name} must be a positive integer; got {v!r}")


def consistency_matrix(
    correspondences: Correspondences,
    *,
    consensus_distance: float = 0.015,
    normal_tolerance: float | None = 0.2,
) -> BoolArray:
    """Pairwise geometric consistency of correspondences (eq. 8, and eq. 9 unless switched off).

    Parameters
    ----------
    correspondences : Correspondences
        N pairs of one model.
    consensus_distance : float, default 0.015
        ε of eq. 8, metres.
    normal_tolerance : float or None, default 0.2
        ε_n of eq. 9; ``None`` skips the normal check.

    Returns
    -------
    ndarray, shape (N, N), bool
        ``C[a, b]`` is True when pairs ``a`` and ``b`` are consistent; the diagonal is False.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.0, 0.1, 0]])
    >>> n = np.tile([0.0, 0, 1], (3, 1))
    >>> c = Correspondences(model="m", model_points=p, model_normals=n, scene_points=p + 1,
    ...                     scene_normals=n, distances=np.zeros(3), views=np.zeros(3, dtype=int))
    >>> consistency_matrix(c).sum()
    np.int64(6)
    """
    eps = check_positive(consensus_distance, "consensus_distance")
    eps_n = None if normal_tolerance is None else check_positive(normal_tolerance, "normal_tolerance")
    mp = correspondences.model_points
    sp = correspondences.scene_points
    n = len(mp)
    ok = np.zeros((n, n), dtype=bool)
    if n < 2:
        return ok
    # Eq. 8 needs ‖s_i − s_k‖ < ‖m_j − m_l‖ + ε ≤ (model extent) + ε, so only scene pairs that
    # close can be consistent: a k-d tree finds them, and the checks run on those pairs only.
    extent = float(np.linalg.norm(mp.max(axis=0) - mp.min(axis=0)))
    pairs = cKDTree(sp).query_pairs(extent + eps, output_type="ndarray")
    if len(pairs) == 0:
        return ok
    i, k = pairs[:, 0], pairs[:, 1]
    m32 = (mp - mp.mean(axis=0)).astype(np.float32)  # float32 halves the memory traffic;
    s32 = (sp - sp.mean(axis=0)).astype(np.float32)  # centred, it is exact to ~0.1 µm here
    d = m32[i] - m32[k]
    dm = np.sqrt(np.einsum("ij,ij->i", d, d))
    d = s32[i] - s32[k]
    ds = np.sqrt(np.einsum("ij,ij->i", d, d))
    good = np.abs(dm - ds) < eps  # eq. 8
    if eps_n is not None:
        nm = correspondences.model_normals
        ns = correspondences.scene_normals
        gi, gk = i[good], k[good]
        dn = np.einsum("ij,ij->i", nm[gi], nm[gk]) - np.einsum("ij,ij->i", ns[gi], ns[gk])
        good[np.flatnonzero(good)] = np.abs(dn) < eps_n  # eq. 9
    ok[i[good], k[good]] = True
    ok[k[good], i[good]] = True
    np.fill_diagonal(ok, False)
    return ok


def group_correspondences(
    correspondences: Correspondences, *, config: GroupingConfig | None = None
) -> list[IntArray]:
    """Clusters of mutually consistent correspondences (eq. 8–9), largest-support first.

    Parameters
    ----------
    correspondences : Correspondences
        Pairs of one model (fresh or accumulated over views).
    config : GroupingConfig, optional
        Defaults: ε = 15 mm, ε_n = 0.2, ≥ 7 correspondences.

    Returns
    -------
    list of ndarray of int64
        Indices into ``correspondences``, one array per accepted cluster, in the order found
        (seeds by ascending descriptor distance).  Clusters are disjoint.  An empty list when
        no cluster reaches ``min_cluster_size`` (a legal outcome, not an error).  Above
        ``max_correspondences`` pairs, only the best by descriptor distance are grouped.
    """
    cfg = config or GroupingConfig()
    n = len(correspondences)
    if n < cfg.min_cluster_size:
        return []
    order = np.argsort(correspondences.distances, kind="stable")
    if n > cfg.max_correspondences:
        keep = np.sort(order[: cfg.max_correspondences])
        return [keep[c] for c in group_correspondences(correspondences.subset(keep), config=cfg)]
    C = consistency_matrix(
        correspondences,
        consensus_distance=cfg.consensus_distance,
        normal_tolerance=cfg.normal_tolerance if cfg.check_normals else None,
    )
    taken = np.zeros(n, dtype=bool)
    clusters: list[IntArray] = []
    for seed in order:
        if taken[seed]:
            continue
        members = [int(seed)]
        candidates = C[seed] & ~taken
        if int(candidates.sum()) + 1 < cfg.min_cluster_size:
            continue  # the cluster can never be large enough
        while candidates.any():
            idx = np.flatnonzero(candidates)
            # greedy maximum-clique step: the candidate consistent with most other candidates
            degree = C[np.ix_(idx, idx)].sum(axis=1)
            best = int(idx[int(np.argmax(degree))])
            members.append(best)
            candidates &= C[best]
            candidates[best] = False
        if len(members) >= cfg.min_cluster_size:
            cluster = np.array(members, dtype=np.int64)
            taken[cluster] = True
            clusters.append(cluster)
            if len(clusters) >= cfg.max_clusters:
                break
    return clusters
