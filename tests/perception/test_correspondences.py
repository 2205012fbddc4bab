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
