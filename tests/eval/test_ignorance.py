"""The §5 counting (correct, incorrect, E1, E2) on hand cases, and the quick bench."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mvrec.data import (
    UNKNOWN,
    FrameGroundTruth,
    ObjectEstimate,
    ObjectGroundTruth,
    ObjectModel,
    SceneEstimate,
)
from mvrec.errors import Failed, InputError
from mvrec.eval.ignorance import (
    VARIANTS,
    SceneCount,
    bench_ignorance,
    count_scene,
    count_scene_by_class,
    e1,
    e2,
    error_rates,
    match_distance,
)
from mvrec.geometry import TriangleMesh


def _box_model(name: str, size: float) -> ObjectModel:
    v = np.array([[x, y, z] for x in (-size / 2, size / 2) for y in (-size / 2, size / 2) for z in (0, size)])
    tri = np.array([[0, 1, 2], [1, 3, 2], [4, 6, 5], [5, 6, 7], [0, 4, 1], [1, 4, 5]])
    return ObjectModel(name=name, mesh=TriangleMesh(vertices=v, triangles=tri))


def _at(x: float, y: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, 3] = (x, y)
    return T


def _gt(iid: int, model: str, x: float, y: float, vis: float = 1.0, px: int = 500) -> ObjectGroundTruth:
    return ObjectGroundTruth(
        instance_id=iid,
        model=model,
        T_cam_obj=np.eye(4),
        T_world_obj=_at(x, y),
        visible_fraction=vis,
        px_count_visib=px,
        in_database=not model.startswith("unknown"),
    )


def _est(tid: int, model: str, x: float, y: float) -> ObjectEstimate:
    return ObjectEstimate(track_id=tid, model=model, confidence=0.5, T_world_obj=_at(x, y))


MODELS = {
    "cup": _box_model("cup", 0.1),
    "table": _box_model("table", 1.4),
    "monitor": _box_model("monitor", 0.5),
}


def test_e1_e2_are_the_papers_formulas():
    assert e1(2, 1, 10) == pytest.approx(0.3)  # (FN + FP) / NO, eq. 21
    assert e2(2, 1, 10) == pytest.approx(0.14)  # (0.2 FN + FP) / NO, eq. 22
    assert isinstance(e1(0, 1, 0), Failed) and not e2(1, 0, 0)
    r = error_rates(SceneCount(tp=3, fp=2, fn=1, no=4))
    assert r == pytest.approx({"correct": 0.75, "incorrect": 0.5, "E1": 0.75, "E2": 0.55})
    assert isinstance(error_rates(SceneCount(0, 1, 0, 0)), Failed)


def test_match_distance_scales_with_the_model():
    assert match_distance(MODELS["cup"]) == pytest.approx(0.15)
    assert match_distance(MODELS["table"]) == pytest.approx(0.7)


def test_count_scene_hand_case():
    gt = FrameGroundTruth(
        objects=(
            _gt(1, "table", 0.0, 0.0),
            _gt(2, "cup", 0.3, 0.1),
            _gt(3, "monitor", -0.3, 0.0),
            _gt(4, "cup", 0.5, 0.5, vis=0.05),  # hardly visible: not in NO
            _gt(5, "unknown_box", 0.6, -0.2),
        )
    )
    est = SceneEstimate(
        t=0.0,
        objects=(
            _est(1, "table", 0.2, 0.1),  # correct (within 0.7 m)
            _est(2, "cup", 0.32, 0.12),  # correct
            _est(3, "cup", 0.31, 0.1),  # a second cup on the same object: FP
            _est(4, "monitor", 0.6, -0.2),  # the unknown box called a monitor: FP
            _est(5, "cup", 0.5, 0.52),  # right about the hidden cup: not counted
            _est(6, UNKNOWN, -0.3, 0.0),  # the monitor left unknown: not a claim, so FN
        ),
    )
    c = count_scene(est, [gt], MODELS)
    assert c == SceneCount(tp=2, fp=2, fn=1, no=3)
    # With the first view too, the hidden cup was visible there: now it is in NO and correct.
    gt0 = FrameGroundTruth(objects=(_gt(4, "cup", 0.5, 0.5, vis=0.8),))
    c2 = count_scene(est, [gt0, gt], MODELS)
    assert c2 == SceneCount(tp=3, fp=2, fn=1, no=4)


def test_count_scene_excuses_one_estimate_per_hidden_object():
    # Three cups claimed on one cup that is 2 % visible: the nearest is excused (the object is
    # there, just not in NO), the other two are second estimates of one object, as on a visible one.
    gt = FrameGroundTruth(objects=(_gt(1, "cup", 0.5, 0.5, vis=0.02), _gt(2, "cup", 1.0, 0.0)))
    est = SceneEstimate(
        t=0.0,
        objects=(
            _est(1, "cup", 0.52, 0.5),
            _est(2, "cup", 0.5, 0.49),
            _est(3, "cup", 0.55, 0.55),
            _est(4, "cup", 1.0, 0.01),  # the visible cup
        ),
    )
    assert count_scene(est, [gt], MODELS) == SceneCount(tp=1, fp=2, fn=0, no=1)


def test_count_scene_by_class_attributes_each_outcome_and_adds_up():
    gt = FrameGroundTruth(
        objects=(
            _gt(1, "table", 0.0, 0.0),
            _gt(2, "cup", 0.3, 0.1),
            _gt(3, "monitor", -0.3, 0.0),
            _gt(4, "cup", -0.5, 0.4),
        )
    )
    est = SceneEstimate(
        t=0.0,
        objects=(
            _est(1, "table", 0.2, 0.1),  # table: TP
            _est(2, "monitor", 0.3, 0.1),  # the cup called a monitor: monitor FP, cup FN
            _est(3, "cup", -0.5, 0.42),  # cup: TP
            _est(4, "lamp", 2.0, 2.0),  # a class outside the database: FP under its name
        ),
    )
    by = count_scene_by_class(est, [gt], MODELS)
    assert by == {
        "cup": SceneCount(tp=1, fp=0, fn=1, no=2),
        "table": SceneCount(tp=1, fp=0, fn=0, no=1),
        "monitor": SceneCount(tp=0, fp=1, fn=1, no=1),
        "lamp": SceneCount(tp=0, fp=1, fn=0, no=0),
    }
    total = SceneCount(0, 0, 0, 0)
    for c in by.values():
        total = total + c
    assert total == count_scene(est, [gt], MODELS) == SceneCount(tp=2, fp=2, fn=2, no=4)


def test_count_scene_wrong_class_is_false_positive_and_miss():
    gt = FrameGroundTruth(objects=(_gt(1, "monitor", 0.0, 0.0),))
    est = SceneEstimate(t=0.0, objects=(_est(1, "cup", 0.0, 0.0),))
    assert count_scene(est, [gt], MODELS) == SceneCount(tp=0, fp=1, fn=1, no=1)


def test_count_scene_bad_input():
    with pytest.raises(InputError, match="ground_truth is empty"):
        count_scene(SceneEstimate(t=0.0), [], MODELS)
    with pytest.raises(InputError, match="SceneEstimate"):
        count_scene("nothing", [FrameGroundTruth()], MODELS)  # type: ignore[arg-type]


@pytest.mark.slow
def test_bench_quick_writes_every_key_and_the_plots(tmp_path):
    path = tmp_path / "ignorance.json"
    report = bench_ignorance(quick=True, seed=0, json_path=str(path))
    data = json.loads(path.read_text())
    for name in ("easy", "hard", "combined"):
        for v in VARIANTS:
            assert set(data[name][v]) == {"correct", "incorrect", "E1", "E2"}
    assert set(data["reduction_full_vs_none"]) == {"E1", "E2"}
    mv = data["multiview"]
    for key in ("E1", "E2"):
        for kind in ("", "single_", "single_own_"):
            assert len(mv[f"{kind}{key}_by_views"]) == 5
        # after one view, accumulating, the last view alone and its own objects are one count
        assert (
            mv[f"{key}_by_views"][0] == mv[f"single_{key}_by_views"][0] == mv[f"single_own_{key}_by_views"][0]
        )
    assert data["s_per_scene_median"] > 0
    assert data["settings"]["front_end"] == "the paper's front end"  # no config: IgnoranceConfig()
    for v in VARIANTS:  # per class, adding up to the combined counts
        by = data["by_class"][v]
        for key in ("TP", "FP", "FN", "NO"):
            assert sum(c[key] for c in by.values()) == data["counts"]["combined"][v][key]
    assert set(data["training"]) == {"untrained_parts", "unrecognisable_models"}
    for model, part in data["training"]["untrained_parts"]:
        assert model in data["by_class"]["full"] and isinstance(part, str)
    for model in data["training"]["unrecognisable_models"]:  # no trained part: never found
        assert all(data["by_class"][v][model]["TP"] == 0 for v in VARIANTS)
    for p in report["plots"]:
        assert (tmp_path / p.split("/")[-1]).stat().st_size > 1000
    assert {p.split("/")[-1] for p in report["plots"]} == {"ignorance_fig5.png", "ignorance_multiview.png"}


@pytest.mark.slow
def test_bench_quick_runs_the_rgbd_front_end_and_says_so(tmp_path):
    """config=IgnoranceConfig.rgbd(): trained and run with the colour images (no InputError for a
    frame without colour), the settings name it, and every class is counted."""
    from mvrec.pipelines.ignorance import IgnoranceConfig

    report = bench_ignorance(
        quick=True, seed=0, json_path=str(tmp_path / "i.json"), config=IgnoranceConfig.rgbd()
    )
    assert report["settings"]["front_end"] == "RGB-D front end (IgnoranceConfig.rgbd())"
    cfg = IgnoranceConfig.from_json(report["settings"]["config"])
    assert cfg.learning.colour_bins == 8 and cfg.segmentation.support_segments and cfg.pixel_stride == 1
    c = report["counts"]["combined"]["full"]
    assert c["TP"] + c["FN"] == c["NO"] > 0
