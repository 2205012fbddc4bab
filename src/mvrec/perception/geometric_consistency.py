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
correspondences are visited in a seed order; each unused one seeds a cluster, which grows
greedily.  PCL adds candidates in descriptor order; here, among the candidates still consistent
with every member, the one consistent with the most other such candidates is added next (a
greedy maximum-clique step, close in spirit to V4R's graph-based grouping), which keeps a lucky
outlier from blocking a large inlier set.  A cluster is kept when it has at least
``min_cluster_size`` correspondences (the paper's "at least 7"; Willow 5); its members are then
taken.

PCL's seed order is ascending descriptor distance (``seed_order="descriptor"``).  The default,
``seed_order="degree"``, visits first the correspondences consistent with the most others (ties
by descriptor distance): a cheap stand-in for V4R's graph grouping, which enumerates the maximal
cliques of the consistency graph (Tomita's algorithm) and takes them largest first.  With the
correspondences of ten views, outliers with small descriptor distances otherwise seed the first
clusters and scatter an object's correct correspondences over several small clusters: a mug's
35 correct correspondences among 527 (bench seed 0, dynamic sequence 52, view 8) ended in
clusters of 11, 11 and 8 holding 7, 5 and 4 of them in descriptor order, and in one cluster of
22 holding 18 of them in degree order.  On the held-out bench seeds (featint pipelines, 5
static and 3 dynamic sequences each), descriptor → degree order:

* featint recall, static / dynamic: seed 10 0.911 → 0.926 / 0.897 → 0.901, seed 11 0.889 →
  0.895 / 0.932 → 0.925; precision 0.983 → 0.989 / 0.996 → 0.996 and 1.000 → 1.000 / 0.982 →
  0.975;
* featint V4R recognition rate (5 cm / 30°, precision / recall) up in all four: seed 10 static
  0.910 / 0.847 → 0.931 / 0.874, dynamic 0.981 / 0.872 → 0.990 / 0.885; seed 11 static
  0.961 / 0.854 → 0.983 / 0.881, dynamic 0.958 / 0.908 → 0.961 / 0.912;
* single-view recall: seed 10 0.674 → 0.674 / 0.640 → 0.651, seed 11 0.719 → 0.714 / 0.730 →
  0.739;
* the grouping itself took about 10 % more CPU on ten-view frames.

With scan ``bun000`` as the model (``tests/eval/test_recognize.py``), 6, 4, 4, 4 and 4 of 9
scans passed for the five motion seeds, against 4, 6, 4, 4 and 4 in descriptor order.

The pairwise checks are vectorised into one (N, N) boolean matrix, computed densely in
blocks of 64 rows (SciPy's ``cdist`` for eq. 8; eq. 9 as one 6-D matrix product,
``[n_m, −n_s] · [n_m, n_s]ᵀ``).  Blocks that small stay below OpenBLAS's threading threshold:
on this shared 2-core machine a 512-row block ran the product on two threads 35× slower than
64-row blocks on one, and the whole matrix of 1,000 correspondences took 15 ms instead of
58 ms when eq. 9 was evaluated pair by pair on the pairs passing eq. 8 (identical matrices).
The greedy growth runs on the rows of that matrix packed into Python integers used as bit
sets (AND and ``int.bit_count`` on a seed's few candidates instead of numpy calls).  On the 156 groupings of an 11-view featint run (up to
1,000 correspondences each) this gave the identical clusters in 40 % of the CPU time of the
previous numpy loop (k-d tree pair list, then an ``np.ix_`` degree recount at every step).
Degrees are recounted only when more than two candidates leave a growing cluster at once: when
only the joining one leaves (51 % of the recounting after a seed's first count was in such
steps), every remaining degree drops by one, kept as an offset; one or two leavers' matrix rows,
read as bytes, are subtracted.  On the 620 groupings recorded from a featint run over two
dynamic bench sequences (seed 10, 14 and 13 views, up to 1,000 correspondences each; 2026-12-22,
2-core shared VM, CPU time, best of 5) this gave the identical clusters in 2.12 s instead of
2.89 s (median call 1.20 ms instead of 1.92 ms; the unchanged matrix took about 0.8 s of it),
and on 481 groupings of two more sequences (one static) 1.77 s instead of 2.33 s; in featint
runs over the first two (27 frames; two pairs of runs, old and new alternating) the grouping
took 2.5 and 2.6 s of CPU instead of 4.0 and 4.0 s, and the same objects were recognised at
poses equal to 5e-12 (ICP's run-to-run round-off).  Relabelling each seed's candidates 0…k−1
(smaller integers; an ``np.ix_`` gather per seed) was slower in an earlier form of this loop:
2.48 s instead of 2.34 s (best of 3).  No
maintained Python library offers this grouping (PCL's Python bindings are dead,
research/anchors.md §2), so it is written here with numpy and the standard library.

References
----------
Fäulhammer et al., ICRA 2015, §III-E, eq. 8–9 and §IV-A (ε = 15 mm, ε_n = 0.2, ≥ 7).
H. Chen and B. Bhanu, "3D free-form object recognition in range images using local surface
patches", Pattern Recognition Letters 2007 (the paper's [22]).
V4R's ``GraphGeometricConsistencyGrouping`` (research/anchors.md §1.3, "Graph GC"): maximal
cliques of the consistency graph, taken largest first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from mvrec._checks import check_positive, is_count
from mvrec._typing import BoolArray, IntArray
from mvrec.errors import ConfigError
from mvrec.perception.correspondences import Correspondences

__all__ = ["SEED_ORDERS", "GroupingConfig", "consistency_matrix", "group_correspondences"]

SEED_ORDERS = ("descriptor", "degree")
"""The orders in which :func:`group_correspondences` may visit seeds (:attr:`GroupingConfig.seed_order`)."""

_BLOCK_ROWS = 64
"""Rows of :func:`consistency_matrix` computed at once: small enough that OpenBLAS keeps the
eq. 9 product on one thread (see the module docstring), and the temporaries small (64 × N)."""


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
    seed_order: str = "degree"
    """Order in which correspondences seed clusters: ``"degree"`` (most consistent partners
    first, ties by descriptor distance; close to V4R's largest-clique-first graph grouping) or
    ``"descriptor"`` (ascending descriptor distance, PCL); default "degree".  See the module
    docstring."""

    def __post_init__(self) -> None:
        check_positive(self.consensus_distance, "consensus_distance")
        check_positive(self.normal_tolerance, "normal_tolerance")
        if self.seed_order not in SEED_ORDERS:
            raise ConfigError(f"seed_order must be one of {SEED_ORDERS}; got {self.seed_order!r}")
        if not is_count(self.min_cluster_size, 3):
            raise ConfigError(
                f"min_cluster_size must be an integer ≥ 3 (a pose needs three correspondences); "
                f"got {self.min_cluster_size!r}"
            )
        for name in ("max_clusters", "max_correspondences"):
            v = getattr(self, name)
            if not is_count(v, 1):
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
    >>> int(consistency_matrix(c).sum())
    6
    """
    eps = check_positive(consensus_distance, "consensus_distance")
    eps_n = None if normal_tolerance is None else check_positive(normal_tolerance, "normal_tolerance")
    mp = np.asarray(correspondences.model_points, dtype=np.float64)
    sp = np.asarray(correspondences.scene_points, dtype=np.float64)
    nm = np.asarray(correspondences.model_normals, dtype=np.float64)
    ns = np.asarray(correspondences.scene_normals, dtype=np.float64)
    n = len(mp)
    if n < 2:
        return np.zeros((n, n), dtype=bool)
    # Dense in blocks of rows against the columns from the block on (the upper triangle; the
    # matrix is symmetric), with SciPy's cdist: for the sizes the pipelines group (≤ a few
    # thousand) this is faster than listing the close scene pairs with a k-d tree first (most
    # pairs of a model's correspondences are within its extent + ε of each other anyway), and
    # no temporary exceeds _BLOCK_ROWS × N floats whatever N.
    ok = np.zeros((n, n), dtype=bool)
    m6 = np.hstack([nm, -ns])  # eq. 9 as one product: n_m,j·n_m,l − n_s,i·n_s,k
    n6 = np.hstack([nm, ns])
    for a in range(0, n, _BLOCK_ROWS):
        b = min(n, a + _BLOCK_ROWS)
        diff = cdist(mp[a:b], mp[a:])
        diff -= cdist(sp[a:b], sp[a:])
        good = np.abs(diff, out=diff) < eps  # eq. 8
        if eps_n is not None:  # eq. 9
            good &= np.abs(m6[a:b] @ n6[a:].T) < eps_n
        ok[a:b, a:] = good
    ok |= ok.T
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
        (the seed order of ``config``).  Clusters are disjoint.  An empty list when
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
    # Rows of C as Python integers used as bit sets: the greedy step below touches only a
    # seed's few candidates, and int AND / bit_count on them costs far less than numpy calls.
    packed = np.packbits(C, axis=1, bitorder="little")
    rows = [int.from_bytes(r.tobytes(), "little") for r in packed]
    flat = C.data.cast("B")  # C[a, b] as flat[a * n + b], read without a numpy call
    need = int(cfg.min_cluster_size)
    if cfg.seed_order == "degree":  # most consistent partners first, ties by descriptor distance
        rank = np.empty(n, dtype=np.int64)
        rank[order] = np.arange(n)
        order = np.lexsort((rank, -C.sum(axis=1)))
    free = (1 << n) - 1  # bit set of correspondences not yet in a cluster
    untaken = bytearray(b"\x01") * n  # the same, as bytes
    untaken_arr = np.frombuffer(untaken, dtype=bool)  # and as an array (a view)
    clusters: list[IntArray] = []
    for seed in order.tolist():
        if not untaken[seed]:
            continue
        cand = rows[seed] & free
        if cand.bit_count() + 1 < need:
            continue  # the cluster can never be large enough
        members = _grow(seed, np.flatnonzero(C[seed] & untaken_arr).tolist(), cand, rows, flat, need)
        if members is None:
            continue
        for m in members:
            free &= ~(1 << m)
            untaken[m] = 0
        clusters.append(np.array(members, dtype=np.int64))
        if len(clusters) >= cfg.max_clusters:
            break
    return clusters


_FEW_LEFT = 2
"""When at most this many candidates besides the one that joins leave a cluster, :func:`_grow`
updates the others' degrees from the leavers' matrix rows instead of recounting them all."""


def _grow(
    seed: int, idx: list[int], cand: int, rows: list[int], flat: memoryview, need: int
) -> list[int] | None:
    """Greedy maximum-clique growth of one seed's cluster (bit sets of correspondence indices).

    ``cand`` holds the candidates (consistent with the seed, not yet in a cluster) as a bit set
    and ``idx`` the same in ascending order; ``rows[j]`` the correspondences consistent with
    ``j``, and ``flat[j * N + k]`` is ``C[j, k]``.  At each step the candidate consistent with
    the most other candidates joins (the lowest index on ties) and the candidates not
    consistent with it leave.  Returns the members, seed first, in the order they joined, or
    None when the cluster cannot reach ``need``.

    Two shortcuts that leave the result unchanged: when the remaining candidates are all
    mutually consistent they join at once, in ascending order (what the step-by-step rule
    does: equal degrees, lowest index first); a cluster that can no longer reach ``need``
    (members + the best candidate + its consistent candidates) is abandoned early — it would
    be rejected anyway and leaves nothing behind.

    The degrees are recounted (AND, ``int.bit_count``) only when many candidates leave at once.
    When none leaves but the one that joins, every remaining candidate (all consistent with
    it) loses exactly one: ``shift`` records that instead of rewriting the list; when one or
    two leave, the degrees drop by their rows of the matrix, read as bytes.
    """
    stride = len(rows)
    members = [seed]
    count = len(idx)
    degs = [(rows[j] & cand).bit_count() for j in idx]
    shift = 0  # idx[i] is consistent with degs[i] - shift candidates
    while True:
        top = max(degs) - shift
        if top == count - 1 and min(degs) - shift == top:  # the rest is a clique: all join, ascending
            members.extend(idx)
            break
        if len(members) + 1 + top < need:
            return None
        pos = degs.index(top + shift)  # the first (lowest index) of the largest degree
        best = idx[pos]
        members.append(best)
        left = cand & rows[best]
        n_left = left.bit_count()
        if len(members) + n_left < need:
            return None
        if not left:
            break
        if count - 1 - n_left <= _FEW_LEFT:
            del idx[pos], degs[pos]
            shift += 1  # best has left
            gone = cand ^ left ^ (1 << best)
            while gone:
                r = gone.bit_length() - 1
                gone ^= 1 << r
                k = idx.index(r)
                del idx[k], degs[k]
                row = flat[r * stride : (r + 1) * stride]
                degs = [d - row[j] for d, j in zip(degs, idx, strict=True)]
        else:
            row = flat[best * stride : (best + 1) * stride]
            idx = [j for j in idx if row[j]]
            degs = [(rows[j] & left).bit_count() for j in idx]
            shift = 0
        cand, count = left, n_left
    return members if len(members) >= need else None
