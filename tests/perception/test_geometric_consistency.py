"""Geometric-consistency grouping (eq. 8–9) on constructed correspondences."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mvrec.errors import ConfigError
from mvrec.perception.correspondences import Correspondences
from mvrec.perception.geometric_consistency import GroupingConfig, consistency_matrix, group_correspondences


def _instance(rng: np.random.Generator, n: int, T: np.ndarray) -> tuple[np.ndarray, ...]:
    """n model points on a 10 cm object with outward normals, and their images under T."""
    m = rng.uniform(-0.05, 0.05, (n, 3))
    nm = m / np.linalg.norm(m, axis=1, keepdims=True)
    s = m @ T[:3, :3].T + T[:3, 3]
    ns = nm @ T[:3, :3].T
    return m, nm, s, ns


def _pose(rng: np.random.Generator, t: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T[:3, 3] = t
    return T


def _corr(parts: list[tuple[np.ndarray, ...]], distances: np.ndarray | None = None) -> Correspondences:
    m, nm, s, ns = (np.concatenate([p[i] for p in parts]) for i in range(4))
    n = len(m)
    return Correspondences(
        model="obj",
        model_points=m,
        model_normals=nm,
        scene_points=s,
        scene_normals=ns,
        distances=np.arange(n, dtype=float) if distances is None else distances,
        views=np.zeros(n, dtype=np.int64),
    )


def test_inliers_kept_outliers_dropped() -> None:
    rng = np.random.default_rng(0)
    inl = _instance(rng, 20, _pose(rng, (0.1, 0.0, 1.0)))
    # outliers: random model points paired with random scene points in a 2 m room
    m = rng.uniform(-0.05, 0.05, (60, 3))
    s = rng.uniform(-1.0, 1.0, (60, 3)) + np.array([0.0, 0.0, 1.5])
    n = rng.normal(size=(60, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    c = _corr([inl, (m, n, s, n[::-1])], distances=rng.uniform(0, 1, 80))
    clusters = group_correspondences(c)
    assert len(clusters) >= 1
    best = max(clusters, key=len)
    assert set(range(20)) <= set(best.tolist())
    assert len(set(best.tolist()) - set(range(20))) <= 1  # at most a stray lucky outlier


def test_two_instances_give_two_disjoint_clusters() -> None:
    rng = np.random.default_rng(1)
    a = _instance(rng, 12, _pose(rng, (0.3, 0.0, 1.0)))
    b = _instance(rng, 12, _pose(rng, (-0.3, 0.0, 1.0)))
    clusters = group_correspondences(_corr([a, b]))
    sets = sorted((set(c.tolist()) for c in clusters), key=min)
    assert sets == [set(range(12)), set(range(12, 24))]


def test_normal_check_eq9_rejects_mirrored_normals() -> None:
    rng = np.random.default_rng(2)
    m, nm, s, ns = _instance(rng, 10, _pose(rng, (0.0, 0.0, 1.0)))
    ns_bad = ns.copy()
    ns_bad[5:] = rng.normal(size=(5, 3))
    ns_bad[5:] /= np.linalg.norm(ns_bad[5:], axis=1, keepdims=True)
    c = _corr([(m, nm, s, ns_bad)])
    with_normals = consistency_matrix(c)
    without = consistency_matrix(c, normal_tolerance=None)
    assert without[:5, 5:].all()  # distances alone agree (eq. 8) ...
    assert not with_normals[:5, 5:].all()  # ... the angle check (eq. 9) does not
    assert with_normals[:5, :5].sum() == 20  # consistent pairs stay consistent


def test_eq8_threshold_is_strict_and_matrix_symmetric() -> None:
    p = np.array([[0.0, 0, 0], [0.1, 0, 0]])
    n = np.tile([0.0, 0.0, 1.0], (2, 1))
    for stretch, expect in ((0.014, True), (0.016, False)):
        s = p.copy()
        s[1, 0] += stretch
        c = Correspondences(
            model="m",
            model_points=p,
            model_normals=n,
            scene_points=s,
            scene_normals=n,
            distances=np.zeros(2),
            views=np.zeros(2, dtype=np.int64),
        )
        C = consistency_matrix(c, consensus_distance=0.015)
        assert bool(C[0, 1]) is expect and bool(C[1, 0]) is expect
        assert not C.diagonal().any()


def test_too_few_correspondences_is_no_cluster() -> None:
    rng = np.random.default_rng(3)
    c = _corr([_instance(rng, 6, _pose(rng, (0.0, 0.0, 1.0)))])
    assert group_correspondences(c) == []
    assert len(group_correspondences(c, config=GroupingConfig(min_cluster_size=5))) == 1
    assert group_correspondences(Correspondences.empty("obj")) == []


def test_cap_keeps_best_descriptor_distances() -> None:
    rng = np.random.default_rng(4)
    a = _instance(rng, 10, _pose(rng, (0.0, 0.0, 1.0)))
    b = _instance(rng, 10, _pose(rng, (0.5, 0.0, 1.0)))
    d = np.r_[np.zeros(10), np.ones(10)]  # instance a has the better descriptor distances
    clusters = group_correspondences(_corr([a, b], d), config=GroupingConfig(max_correspondences=12))
    assert [sorted(c.tolist()) for c in clusters] == [list(range(10))]


def test_config_validation() -> None:
    with pytest.raises(ConfigError, match="min_cluster_size"):
        GroupingConfig(min_cluster_size=2)
    with pytest.raises(ConfigError, match="max_clusters"):
        GroupingConfig(max_clusters=0)


def _reference_matrix(c: Correspondences, eps: float, eps_n: float) -> np.ndarray:
    """Eq. 8–9 pair by pair, the plain way."""
    n = len(c)
    ok = np.zeros((n, n), dtype=bool)
    for a in range(n):
        for b in range(n):
            if a == b:
                continue
            dm = np.linalg.norm(c.model_points[a] - c.model_points[b])
            ds = np.linalg.norm(c.scene_points[a] - c.scene_points[b])
            dn = c.model_normals[a] @ c.model_normals[b] - c.scene_normals[a] @ c.scene_normals[b]
            ok[a, b] = abs(dm - ds) < eps and abs(dn) < eps_n
    return ok


def _reference_grouping(C: np.ndarray, distances: np.ndarray, need: int, seed_order: str) -> list[list[int]]:
    """The greedy rule of the module docstring, recounting every degree at every step."""
    taken = np.zeros(len(C), dtype=bool)
    out = []
    seeds = sorted(range(len(C)), key=lambda i: distances[i])  # stable: ties by index
    if seed_order == "degree":
        seeds = sorted(seeds, key=lambda i: -int(C[i].sum()))  # stable: ties by descriptor order
    for seed in seeds:
        if taken[seed]:
            continue
        members = [int(seed)]
        cand = C[seed] & ~taken
        while cand.any():
            idx = np.flatnonzero(cand)
            best = int(idx[int(np.argmax(C[np.ix_(idx, idx)].sum(axis=1)))])
            members.append(best)
            cand &= C[best]
            cand[best] = False
        if len(members) >= need:
            taken[members] = True
            out.append(members)
    return out


def _cluttered(seed: int) -> Correspondences:
    """Two instances plus outliers scattered over the same region (many chance consistencies)."""
    rng = np.random.default_rng(seed)
    parts = [_instance(rng, 12, _pose(rng, (0.0, 0.0, 1.0))), _instance(rng, 9, _pose(rng, (0.2, 0.0, 1.0)))]
    k = 60
    m = rng.uniform(-0.05, 0.05, (k, 3))
    s = rng.uniform(-0.06, 0.26, (k, 3)) + np.array([0.0, 0.0, 1.0])
    nm = rng.normal(size=(k, 3))
    ns = rng.normal(size=(k, 3))
    parts.append(
        (m, nm / np.linalg.norm(nm, axis=1, keepdims=True), s, ns / np.linalg.norm(ns, axis=1, keepdims=True))
    )
    c = _corr(parts)
    return c.subset(rng.permutation(len(c)))


@pytest.mark.parametrize("seed_order", ["degree", "descriptor"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matrix_and_clusters_equal_the_plain_reference(seed: int, seed_order: str) -> None:
    c = _cluttered(seed)
    C = consistency_matrix(c)
    np.testing.assert_array_equal(C, _reference_matrix(c, 0.015, 0.2))
    got = group_correspondences(c, config=GroupingConfig(min_cluster_size=5, seed_order=seed_order))
    want = _reference_grouping(C, c.distances, 5, seed_order)
    assert [g.tolist() for g in got] == want
    assert len(want) >= 2  # both instances found: the comparison is not between empty lists


def test_block_size_does_not_change_the_matrix(monkeypatch: pytest.MonkeyPatch) -> None:
    import mvrec.perception.geometric_consistency as gc

    c = _cluttered(3)
    whole = consistency_matrix(c)
    monkeypatch.setattr(gc, "_BLOCK_ROWS", 7)  # blocks of 7 rows, the last one short
    assert len(c) % 7
    np.testing.assert_array_equal(consistency_matrix(c), whole)


def test_degree_order_keeps_an_object_together_that_descriptor_order_scatters(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The case of the module docstring on a constructed consistency graph: inliers A ∪ B (20,
    mutually consistent, large descriptor distances) and decoys D (7, the best descriptor
    distances) consistent with each other and with A only.  Seeded by descriptor distance, a
    decoy takes A and B is left alone; seeded by degree, A ∪ B is one cluster and D another."""
    import mvrec.perception.geometric_consistency as gc

    A, B, D = np.arange(0, 10), np.arange(10, 20), np.arange(20, 27)
    C = np.zeros((27, 27), dtype=bool)
    for u, v in ((A, A), (A, B), (B, B), (A, D), (D, D)):
        C[np.ix_(u, v)] = True
        C[np.ix_(v, u)] = True
    np.fill_diagonal(C, False)
    monkeypatch.setattr(gc, "consistency_matrix", lambda c, **kw: C)
    distances = np.concatenate([np.full(20, 1.0), np.full(7, 0.1)])
    c = _corr([(np.zeros((27, 3)),) * 4], distances=distances)
    scattered = gc.group_correspondences(c, config=GroupingConfig(seed_order="descriptor"))
    assert [sorted(x.tolist()) for x in scattered] == [[*A, *D], [*B]]
    kept = gc.group_correspondences(c, config=GroupingConfig(seed_order="degree"))
    assert [sorted(x.tolist()) for x in kept] == [[*A, *B], [*D]]
    with pytest.raises(ConfigError, match="seed_order"):
        GroupingConfig(seed_order="random")
