"""Correspondence memory (§III-B, §III-D): redundancy eq. 5–7, window, verified clusters, regions."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import ConfigError, InputError
from mvrec.fusion.correspondence_memory import (
    MemoryConfig,
    SemanticRegion,
    choose_region,
    memory_add_view,
    memory_merge,
    memory_start,
    memory_update_verified,
    redundant_mask,
)
from mvrec.geometry import transform_from_rotvec
from mvrec.perception.correspondences import Correspondences


def _corr(scene, model=None, normals=None, view=0, name="box"):
    s = np.atleast_2d(np.asarray(scene, dtype=float))
    m = s.copy() if model is None else np.atleast_2d(np.asarray(model, dtype=float))
    n = (
        np.tile([0.0, 0.0, -1.0], (len(s), 1))
        if normals is None
        else np.atleast_2d(np.asarray(normals, float))
    )
    return Correspondences(
        model=name,
        model_points=m,
        model_normals=n,
        scene_points=s,
        scene_normals=n,
        distances=np.zeros(len(s)),
        views=np.full(len(s), view, dtype=np.int64),
    )


def test_redundancy_needs_all_three_conditions():
    acc = _corr([[0.0, 0.0, 1.0]], model=[[0.1, 0.0, 0.0]])
    cand = _corr(
        [
            [0.004, 0.0, 1.0],  # eq. 5 ✓, eq. 6 ✓, eq. 7 ✓ → redundant
            [0.006, 0.0, 1.0],  # scene 6 mm away: eq. 5 ✗
            [0.003, 0.0, 1.0],  # model 1 cm away: eq. 7 ✗
            [0.0, 0.003, 1.0],  # normal turned 90°: eq. 6 ✗
            [0.0, 0.0, 1.002],  # normal turned 30° (1 − cos 30° = 0.13 ≤ 0.2) → redundant
        ],
        model=[[0.102, 0, 0], [0.1, 0, 0], [0.11, 0, 0], [0.1, 0, 0], [0.1, 0.004, 0]],
        normals=[
            [0, 0, -1],
            [0, 0, -1],
            [0, 0, -1],
            [1, 0, 0],
            [0.5, 0, -np.sqrt(0.75)],
        ],
    )
    assert redundant_mask(acc, cand).tolist() == [True, False, False, False, True]


def test_redundancy_normal_threshold_boundary():
    acc = _corr([[0.0, 0.0, 1.0]])
    # 1 − cos 40° = 0.234 > 0.2: not aligned enough
    a = np.radians(40)
    cand = _corr([[0.0, 0.0, 1.0]], normals=[[np.sin(a), 0, -np.cos(a)]])
    assert not redundant_mask(acc, cand)[0]
    assert redundant_mask(acc, cand, MemoryConfig(normal_threshold=0.25))[0]


def test_redundancy_other_model_is_an_error():
    with pytest.raises(InputError, match="one model"):
        redundant_mask(_corr([[0, 0, 1]]), _corr([[0, 0, 1]], name="can"))


def test_merge_transfers_into_current_frame_and_drops_duplicates_newest_first():
    # A static point seen from two cameras: in the reference frame at (0, 0, 1).
    T_ref_c0 = np.eye(4)
    T_ref_c1 = transform_from_rotvec([0.0, 0.3, 0.0], [0.2, 0.0, 0.0])
    p_ref = np.array([[0.0, 0.0, 1.0], [0.05, 0.0, 1.0]])
    n_ref = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])
    model = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])

    def seen_from(T_ref_c, view, pts=p_ref, mdl=model):
        T_c_ref = np.linalg.inv(T_ref_c)
        c = Correspondences(
            model="box",
            model_points=mdl,
            model_normals=n_ref,
            scene_points=(T_c_ref[:3, :3] @ pts.T).T + T_c_ref[:3, 3],
            scene_normals=n_ref @ T_c_ref[:3, :3].T,
            distances=np.zeros(len(pts)),
            views=np.full(len(pts), view, dtype=np.int64),
        )
        return c

    st = memory_start()
    st = memory_add_view(st, 0, T_ref_c0, {"box": seen_from(T_ref_c0, 0)})
    # view 1 sees the first point again (1 mm off) and a new one
    pts1 = np.array([[0.001, 0.0, 1.0], [0.0, 0.1, 1.0]])
    st = memory_add_view(
        st, 1, T_ref_c1, {"box": seen_from(T_ref_c1, 1, pts1, np.array([[0, 0, 0], [0, 0.1, 0.0]]))}
    )
    merged = memory_merge(st, T_ref_c1)["box"]
    assert len(merged) == 3  # the duplicate of view 0 is dropped
    # newest first: both of view 1, then the one new point of view 0
    assert merged.views.tolist() == [1, 1, 0]
    # in the current camera frame: transfer back to ref gives the stored positions
    back = (T_ref_c1[:3, :3] @ merged.scene_points.T).T + T_ref_c1[:3, 3]
    np.testing.assert_allclose(back[2], p_ref[1], atol=1e-12)


def test_window_ageing():
    st = memory_start(MemoryConfig(window=3))
    for v in range(5):
        st = memory_add_view(st, v, np.eye(4), {"box": _corr([[0.1 * v, 0, 1]], view=v)})
    assert [s.view for s in st.views] == [2, 3, 4]
    assert sorted(memory_merge(st, np.eye(4))["box"].views.tolist()) == [2, 3, 4]
    single = memory_start(MemoryConfig(window=1))
    for v in range(3):
        single = memory_add_view(single, v, np.eye(4), {"box": _corr([[0.1 * v, 0, 1]], view=v)})
    assert memory_merge(single, np.eye(4))["box"].views.tolist() == [2]


def test_verified_cluster_kept_until_absent_for_window():
    W = 3
    st = memory_start(MemoryConfig(window=W))
    cluster = _corr([[0.0, 0.0, 1.0], [0.02, 0.0, 1.0]], view=0)
    st = memory_add_view(st, 0, np.eye(4), {"box": cluster})
    T_obj = np.eye(4)
    T_obj[:3, 3] = [0.0, 0.0, 1.0]
    st = memory_update_verified(st, 0, np.eye(4), [("box", T_obj, cluster)])
    # views 1..3 bring other correspondences, the hypothesis is not verified again
    for v in range(1, W + 1):
        st = memory_add_view(st, v, np.eye(4), {"box": _corr([[0.5, 0.1 * v, 1]], view=v)})
        views = set(memory_merge(st, np.eye(4))["box"].views.tolist())
        assert 0 in views, f"view {v}: the verified cluster must survive (absent {v - 1} < {W} views)"
    st = memory_add_view(st, W + 1, np.eye(4), {"box": _corr([[0.5, 0.9, 1]], view=W + 1)})
    assert 0 not in set(memory_merge(st, np.eye(4))["box"].views.tolist())
    assert not st.verified


def test_verified_refresh_keeps_record_alive():
    W = 2
    st = memory_start(MemoryConfig(window=W))
    T_obj = np.eye(4)
    T_obj[:3, 3] = [0.0, 0.0, 1.0]
    for v in range(6):
        c = _corr([[0.01 * v, 0.0, 1.0]], view=v)
        st = memory_add_view(st, v, np.eye(4), {"box": c})
        T = T_obj.copy()
        T[0, 3] += 0.002 * v  # the same hypothesis, a little jitter
        st = memory_update_verified(st, v, np.eye(4), [("box", T, c)])
    assert len(st.verified) == 1
    # every view's cluster point is still there, though the window is 2
    assert sorted(memory_merge(st, np.eye(4))["box"].views.tolist()) == list(range(6))


def test_single_view_config_ignores_verified():
    st = memory_start(MemoryConfig(window=1, keep_verified=False))
    c = _corr([[0, 0, 1.0]], view=0)
    st = memory_add_view(st, 0, np.eye(4), {"box": c})
    st = memory_update_verified(st, 0, np.eye(4), [("box", np.eye(4), c)])
    st = memory_add_view(st, 1, np.eye(4), {})
    assert memory_merge(st, np.eye(4)) == {}


def test_view_order_and_config_errors():
    st = memory_add_view(memory_start(), 3, np.eye(4), {})
    with pytest.raises(InputError, match="increase"):
        memory_add_view(st, 3, np.eye(4), {})
    with pytest.raises(ConfigError, match="window"):
        MemoryConfig(window=0)
    with pytest.raises(InputError, match="T_ref_cam"):
        memory_add_view(st, 4, np.zeros((4, 4)), {})


def test_region_choice():
    regions = [
        SemanticRegion(name="kitchenette", centre=(5.0, 0.0, 0.8)),
        SemanticRegion(name="conference_table", centre=(0.0, 3.0, 0.8)),
        SemanticRegion(name="master_table", centre=(0.0, 0.0, 0.8)),
    ]
    assert choose_region(regions, [0.5, 0.2, 1.2]) == "master_table"
    assert choose_region(regions, [4.0, 1.0, 1.2]) == "kitchenette"
    assert choose_region(regions, [0.0, 2.2, 1.2]) == "conference_table"
    with pytest.raises(InputError, match="regions"):
        choose_region([], [0, 0, 0])


def _unit(v):
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_redundancy_matches_brute_force_on_random_sets():
    rng = np.random.default_rng(7)
    for _ in range(5):
        na, nc = int(rng.integers(1, 60)), int(rng.integers(1, 60))

        def rand(n):
            s = rng.uniform(0, 0.02, (n, 3))
            return Correspondences(
                model="box",
                model_points=rng.uniform(0, 0.02, (n, 3)),
                model_normals=_unit(rng.normal(size=(n, 3))),
                scene_points=s,
                scene_normals=_unit(rng.normal(size=(n, 3)) + np.array([0.0, 0.0, -2.0])),
                distances=np.zeros(n),
                views=np.zeros(n, dtype=np.int64),
            )

        a, c = rand(na), rand(nc)
        brute = np.array(
            [
                any(
                    np.linalg.norm(c.scene_points[i] - a.scene_points[k]) <= 0.005
                    and 1 - c.scene_normals[i] @ a.scene_normals[k] <= 0.2
                    and np.linalg.norm(c.model_points[i] - a.model_points[k]) <= 0.005
                    for k in range(na)
                )
                for i in range(nc)
            ]
        )
        np.testing.assert_array_equal(redundant_mask(a, c), brute)


def _sequential_merge(parts, cfg):
    """Algorithm 1 as written: add the parts one by one, testing each against what was kept."""
    acc = parts[0]
    for c in parts[1:]:
        keep = ~redundant_mask(acc, c, cfg)
        if keep.any():
            acc = Correspondences.concatenate([acc, c.subset(keep)])
    return acc


@pytest.mark.parametrize("seed", range(5))
def test_one_tree_merge_equals_adding_views_one_by_one(seed):
    from mvrec.fusion.correspondence_memory import _merge_in_order

    rng = np.random.default_rng(seed)
    cfg = MemoryConfig()
    base = rng.uniform(-0.05, 0.05, (60, 3))  # keypoints seen again and again, a little moved
    parts = []
    for view in range(6):
        take = rng.choice(60, 40, replace=False)
        scene = base[take] + rng.normal(0.0, 0.003, (40, 3))
        model = base[take] + rng.normal(0.0, 0.003, (40, 3))
        normals = np.tile([0.0, 0.0, 1.0], (40, 1)) + rng.normal(0.0, 0.4, (40, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        parts.append(_corr(scene, model=model, normals=normals, view=view))
    want = _sequential_merge(parts, cfg)
    got = _merge_in_order(parts, cfg)
    assert 40 < len(want) < 240  # some pairs dropped, some kept: the comparison is not trivial
    for name in ("model_points", "scene_points", "scene_normals", "distances", "views"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"window": None}, "window must be an integer"),
        ({"window": "a"}, "window must be an integer"),
        ({"normal_threshold": "a"}, "normal_threshold must lie in"),
        ({"normal_threshold": float("nan")}, "normal_threshold must lie in"),
    ],
)
def test_memory_config_values_of_the_wrong_kind_raise_config_error(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        MemoryConfig(**kwargs)


@pytest.mark.parametrize("view", [2.7, True, "3"])
def test_update_verified_view_that_is_not_an_integer_raises_input_error(view):
    # 2.7 was truncated to view 2 and stored as last_seen.
    with pytest.raises(InputError, match="view must be an integer view index"):
        memory_update_verified(memory_start(), view, np.eye(4), [("box", np.eye(4), _corr([[0, 0, 1.0]]))])


def test_update_verified_view_older_than_the_stored_ones_raises_input_error():
    mem = memory_add_view(memory_start(), 5, np.eye(4), {"box": _corr([[0, 0, 1.0]], view=5)})
    with pytest.raises(InputError, match="the newest stored view is 5; got 3"):
        memory_update_verified(mem, 3, np.eye(4), [("box", np.eye(4), _corr([[0, 0, 1.0]]))])


@pytest.mark.parametrize(
    ("hyps", "match"),
    [
        ([("box", np.eye(4), None)], r"hypotheses\[0\] cluster must be a Correspondences"),
        ([("box", np.eye(4))], r"hypotheses\[0\] must be a \(model, T_cam_obj, cluster\) triple"),
    ],
)
def test_update_verified_malformed_hypotheses_raise_input_error(hyps, match):
    with pytest.raises(InputError, match=match):
        memory_update_verified(memory_start(), 0, np.eye(4), hyps)


def test_memory_functions_given_other_types_raise_input_error():
    mem = memory_start()
    with pytest.raises(InputError, match="state must be a MemoryState"):
        memory_merge(None, np.eye(4))
    with pytest.raises(InputError, match="state must be a MemoryState"):
        memory_add_view(MemoryConfig(), 0, np.eye(4), {})
    with pytest.raises(InputError, match="correspondences must be a mapping of model name"):
        memory_add_view(mem, 0, np.eye(4), [_corr([[0, 0, 1.0]])])
    with pytest.raises(InputError, match="accumulated and candidates must be Correspondences"):
        redundant_mask(None, _corr([[0, 0, 1.0]]))
