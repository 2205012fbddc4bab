"""L1 nearest-neighbour matching of descriptors: FLANN vs exact, direction, zero rows, per model."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.perception.correspondences import FeatureSet
from mvrec.perception.matching import DISTANCE_SCALE, build_index, match_database, match_features


def _fs(rng: np.random.Generator, n: int, kinds: dict[str, np.ndarray] | None = None) -> FeatureSet:
    p = rng.random((n, 3))
    nrm = rng.normal(size=(n, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return FeatureSet(points=p, normals=nrm, descriptors=kinds or {})


def test_flann_and_exact_agree_on_small_sets(rng: np.random.Generator) -> None:
    model_d = rng.random((300, 33)).astype(np.float32)
    scene_d = (model_d[rng.choice(300, 120)] + 0.01 * rng.random((120, 33))).astype(np.float32)
    model = _fs(rng, 300, {"fpfh": model_d})
    scene = _fs(rng, 120, {"fpfh": scene_d})
    a = match_features("m", model, scene, method="exact")
    b = match_features("m", model, scene, method="flann")
    assert len(a) == len(b) == 120
    assert np.array_equal(a.model_points, b.model_points)
    assert np.allclose(a.distances, b.distances, rtol=1e-5)


def test_the_metric_is_l1_not_l2(rng: np.random.Generator) -> None:
    # query 0; candidate A = (3, 0): L1 3, L2 3; candidate B = (1.6, 1.6): L1 3.2, L2 2.26
    model_d = np.array([[3.0, 0.0], [1.6, 1.6]], dtype=np.float32)
    model = FeatureSet(
        points=[[1.0, 0, 0], [0, 1.0, 0]], normals=np.eye(3)[:2], descriptors={"shot": model_d}
    )
    scene = FeatureSet(
        points=[[0, 0, 1.0]], normals=[[0, 0, 1.0]], descriptors={"shot": np.zeros((1, 2)) + 1e-9}
    )
    for method in ("exact", "flann"):
        c = match_features("m", model, scene, method=method)
        assert c.model_points.tolist() == [[1.0, 0.0, 0.0]]  # A: nearer in L1
        assert c.distances[0] == pytest.approx(3.0, abs=1e-5)


def test_each_scene_keypoint_gets_its_k_nearest_model_keypoints(rng: np.random.Generator) -> None:
    model_d = np.arange(10, dtype=np.float32)[:, None] * np.ones((1, 4), np.float32)
    model = _fs(rng, 10, {"sift": model_d})
    scene = _fs(rng, 2, {"sift": np.array([[2.1] * 4, [7.1] * 4], dtype=np.float32)})
    c = match_features("m", model, scene, k=3, view=4, method="exact")
    assert len(c) == 6
    # scene keypoint 0 → model rows 2, 3, 1 (L1 0.4, 3.6, 4.4), scaled by SIFT's 512
    assert np.allclose(c.model_points[:3], model.points[[2, 3, 1]])
    assert np.allclose(c.scene_points[:3], scene.points[0])
    assert np.allclose(c.distances[:3], np.array([0.4, 3.6, 4.4]) / DISTANCE_SCALE["sift"], atol=1e-5)
    assert c.views.tolist() == [4] * 6
    assert np.allclose(c.model_normals, model.normals[[2, 3, 1, 7, 8, 6]])


def test_all_zero_rows_are_skipped_on_both_sides(rng: np.random.Generator) -> None:
    md = rng.random((6, 8)).astype(np.float32)
    md[[1, 4]] = 0.0
    sd = md.copy()
    sd[2] = 0.0
    c = match_features(
        "m",
        _fs(rng, 6, {"shot": md}),
        FeatureSet(points=rng.random((6, 3)), normals=np.tile([0.0, 0, 1], (6, 1)), descriptors={"shot": sd}),
    )
    assert len(c) == 3  # scene rows 0, 3, 5
    assert np.all(c.distances < 1e-6)


def test_kinds_match_separately_and_max_distance_filters(rng: np.random.Generator) -> None:
    sift = rng.random((5, 128)).astype(np.float32) * 100
    shot = rng.random((5, 352)).astype(np.float32)
    sift[3:] = 0
    shot[:3] = 0
    model = _fs(rng, 5, {"sift": sift, "shot": shot})
    c = match_features("m", model, model)
    assert len(c) == 5 and np.allclose(c.model_points, c.scene_points)
    only = match_features("m", model, model, kinds=["shot"])
    assert len(only) == 2
    far = _fs(rng, 5, {"sift": sift + 50, "shot": shot})
    assert len(match_features("m", model, far, max_distance={"sift": 1.0})) == 2


@pytest.mark.parametrize(
    ("limit", "message"),
    [
        ({"shot": -1.0}, r"max_distance\['shot'\] must be > 0"),
        ({"shot": float("nan")}, "max_distance"),
        ({"shif": 0.1}, r"not matched here"),
    ],
)
def test_a_bad_max_distance_raises_instead_of_dropping_or_keeping_every_pair(
    rng: np.random.Generator, limit: dict[str, float], message: str
) -> None:
    """A negative or NaN limit of a kind dropped all its pairs and a misspelt kind filtered
    nothing, with no message."""
    model = _fs(rng, 5, {"shot": rng.random((5, 8)).astype(np.float32)})
    with pytest.raises(InputError, match=message):
        match_features("m", model, model, max_distance=limit)


def test_match_database_keeps_the_nearest_over_all_models(rng: np.random.Generator) -> None:
    a = rng.random((20, 16)).astype(np.float32)
    b = rng.random((30, 16)).astype(np.float32)
    models = {"a": _fs(rng, 20, {"shot": a}), "b": _fs(rng, 30, {"shot": b}), "c": _fs(rng, 3)}
    index = build_index(models)
    scene = _fs(rng, 8, {"shot": np.concatenate([a[:5], b[:3]])})
    res = match_database(index, scene)
    assert set(res) == {"a", "b", "c"} and len(res["c"]) == 0
    assert len(res["a"]) == 5 and len(res["b"]) == 3
    assert np.allclose(res["a"].model_points, models["a"].points[:5])
    # the same index serves match_features for a single model
    solo = build_index({"a": models["a"]})
    assert np.array_equal(match_features("a", solo, scene).scene_points[:5], scene.points[:5])
    with pytest.raises(InputError, match="one model"):
        match_features("a", index, scene)


def test_match_database_takes_k_per_descriptor_kind(rng: np.random.Generator) -> None:
    sift = rng.random((10, 128)).astype(np.float32)
    shot = rng.random((10, 32)).astype(np.float32)
    index = build_index({"a": _fs(rng, 10, {"sift": sift, "shot": shot})})
    scene = _fs(rng, 4, {"sift": sift[:4], "shot": shot[:4]})
    # V4R's multi-view app: 3 SIFT neighbours, 1 SHOT neighbour per scene keypoint
    res = match_database(index, scene, k={"sift": 3, "shot": 1})["a"]
    assert len(res) == 4 * 3 + 4
    # kinds the mapping leaves out get one neighbour
    assert len(match_database(index, scene, k={"sift": 2})["a"]) == 4 * 2 + 4
    assert len(match_database(index, scene, k=2)["a"]) == 4 * 2 * 2
    with pytest.raises(InputError, match=r"k\['shot'\] must be an integer ≥ 1"):
        match_database(index, scene, k={"sift": 3, "shot": 0})


def test_empty_and_bad_inputs(rng: np.random.Generator) -> None:
    model = _fs(rng, 4, {"shot": rng.random((4, 8)).astype(np.float32)})
    empty = FeatureSet(
        points=np.zeros((0, 3)), normals=np.zeros((0, 3)), descriptors={"shot": np.zeros((0, 8))}
    )
    assert len(match_features("m", model, empty)) == 0
    assert len(match_features("m", empty, model)) == 0
    with pytest.raises(InputError, match="method"):
        match_features("m", model, model, method="brute")
    with pytest.raises(InputError, match="checks"):
        build_index({"m": model}, checks=0)
    with pytest.raises(InputError, match="k must"):
        match_features("m", model, model, k=0)
    with pytest.raises(InputError, match="FeatureSet"):
        match_features("m", model, "scene")  # type: ignore[arg-type]
    other = _fs(rng, 4, {"shot": rng.random((4, 9)).astype(np.float32)})
    with pytest.raises(InputError, match="length"):
        match_features("m", model, other)


def test_flann_builds_are_reproducible_within_a_process(rng: np.random.Generator) -> None:
    """OpenCV's randomised k-d trees draw from OpenCV's RNG of the building thread: without a
    fixed seed, the second index built on the same data in one process found other neighbours
    (here 3 % of the first one's at 16 checks), so a second database or a second run gave
    other correspondences."""
    import cv2

    model = _fs(rng, 4000, {"shot": rng.random((4000, 64)).astype(np.float32)})
    scene = _fs(rng, 300, {"shot": rng.random((300, 64)).astype(np.float32)})
    runs = []
    for _ in range(3):
        index = build_index({"m": model}, method="flann", checks=16)
        runs.append(match_database(index, scene)["m"].model_points)
    assert all(np.array_equal(runs[0], r) for r in runs[1:])
    # and building one does not touch the caller's OpenCV RNG (global state, STYLE §8)
    a, b = np.zeros(4, np.float32), np.zeros(4, np.float32)
    cv2.setRNGSeed(5)
    cv2.randu(a, 0.0, 1.0)
    cv2.setRNGSeed(5)
    build_index({"m": model}, method="flann")
    cv2.randu(b, 0.0, 1.0)
    assert np.array_equal(a, b)


def test_build_index_takes_a_mapping_of_names_to_feature_sets_only(rng: np.random.Generator) -> None:
    # A list raised Python's "list indices must be integers or slices, not str" (an empty one
    # gave an empty index), a string "string indices must be integers", None "'NoneType' object
    # is not iterable", and a non-str key a KeyError.
    model = _fs(rng, 4, {"shot": rng.random((4, 8)).astype(np.float32)})
    with pytest.raises(
        InputError, match=r"models must be a mapping of model name to FeatureSet; got list: name each"
    ):
        build_index([model])  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"models must be a mapping .*; got list"):
        build_index([])  # type: ignore[arg-type]
    for bad in (None, "ab", model):
        with pytest.raises(InputError, match=rf"models must be a mapping .*; got {type(bad).__name__}$"):
            build_index(bad)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"keyed by model name \(str\); got the key 1 \(int\)"):
        build_index({1: model})  # type: ignore[dict-item]
    with pytest.raises(
        InputError, match=r"kinds must be a tuple or list of str; got 'shot': pass \['shot'\]"
    ):
        build_index({"m": model}, kinds="shot")
    assert build_index({"m": model}, kinds=["shot"]).kinds == ("shot",)
