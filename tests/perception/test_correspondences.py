"""Correspondences: subsets skip re-validation but stay what the constructor would build."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.perception.correspondences import Correspondences


def _pairs(n: int, seed: int = 0) -> Correspondences:
    rng = np.random.default_rng(seed)
    return Correspondences(
        model="mug",
        model_points=rng.normal(size=(n, 3)),
        model_normals=rng.normal(size=(n, 3)),
        scene_points=rng.normal(size=(n, 3)),
        scene_normals=rng.normal(size=(n, 3)),
        distances=rng.random(n),
        views=rng.integers(0, 5, n),
    )


@pytest.mark.parametrize("kind", ["indices", "mask", "empty"])
def test_a_subset_equals_the_correspondences_built_from_the_selected_rows(kind: str) -> None:
    c = _pairs(40)
    index = {
        "indices": np.array([5, 0, 39, 5]),
        "mask": np.arange(40) % 3 == 0,
        "empty": np.zeros(0, dtype=np.int64),
    }[kind]
    sub = c.subset(index)
    built = Correspondences(
        model=c.model,
        model_points=c.model_points[index],
        model_normals=c.model_normals[index],
        scene_points=c.scene_points[index],
        scene_normals=c.scene_normals[index],
        distances=c.distances[index],
        views=c.views[index],
    )
    assert sub.model == "mug" and len(sub) == len(built)
    for name in ("model_points", "model_normals", "scene_points", "scene_normals", "distances", "views"):
        a, b = getattr(sub, name), getattr(built, name)
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a, b)
        assert not a.flags.writeable, name
    assert len(sub.subset(np.arange(len(sub)))) == len(sub)


def test_a_subset_with_a_bad_index_raises() -> None:
    with pytest.raises(IndexError):
        _pairs(10).subset(np.array([10]))


def test_transferred_and_concatenated_sets_equal_those_built_and_checked() -> None:
    from scipy.spatial.transform import Rotation

    c = _pairs(30)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0.3, -0.2, 0.9]).as_matrix()
    T[:3, 3] = [0.1, -0.4, 1.2]
    moved = c.transformed(T)
    np.testing.assert_array_equal(moved.scene_points, c.scene_points @ T[:3, :3].T + T[:3, 3])
    np.testing.assert_array_equal(moved.scene_normals, c.scene_normals @ T[:3, :3].T)
    np.testing.assert_array_equal(moved.model_points, c.model_points)
    both = Correspondences.concatenate([c, moved])
    assert len(both) == 60 and both.model == "mug"
    np.testing.assert_array_equal(both.scene_points[30:], moved.scene_points)
    np.testing.assert_array_equal(both.views, np.r_[c.views, c.views])
    for x in (moved, both):
        assert all(not getattr(x, k).flags.writeable for k in ("scene_points", "views", "distances"))


def test_a_transfer_by_a_non_rigid_transform_or_a_mixed_concatenation_raises() -> None:
    from mvrec.errors import InputError

    c = _pairs(5)
    with pytest.raises(InputError, match="T_new_old rotation part must be orthonormal"):
        c.transformed(np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(InputError, match="T_new_old must be finite"):
        c.transformed(np.full((4, 4), np.nan))
    other = Correspondences.empty("bowl")
    with pytest.raises(InputError, match="different models"):
        Correspondences.concatenate([c, other])
    with pytest.raises(InputError, match=r"parts\[1\] must be a Correspondences"):
        Correspondences.concatenate([c, "mug"])  # type: ignore[list-item]
