"""Featint evaluation (§IV-A): scoring, V4R recognition rate from .anno files, the quick bench."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mvrec.data.frame import FrameGroundTruth, ObjectGroundTruth
from mvrec.data.v4r import AnnoEntry, write_anno
from mvrec.eval.featint import (
    multiview_recall_bound,
    recall_by_views_at_place,
    recognition_rate_v4r,
    score_frame,
    summarise,
    views_at_place,
)
from mvrec.geometry import transform_from_rotvec


def _T(x, y=0.0, z=1.0, rot=(0.0, 0.0, 0.0)):
    return transform_from_rotvec(rot, [x, y, z])


def _gt(*objs):
    return FrameGroundTruth(
        objects=tuple(
            ObjectGroundTruth(instance_id=i + 1, model=m, T_cam_obj=T, visible_fraction=v, in_database=db)
            for i, (m, T, v, db) in enumerate(objs)
        )
    )


C = {"box": np.zeros(3), "can": np.array([0.0, 0.0, 0.05])}


def test_tp_within_3cm_same_model_only():
    gt = _gt(("box", _T(0.0), 1.0, True), ("can", _T(0.3), 1.0, True))
    s = score_frame([("box", _T(0.02)), ("can", _T(0.0)), ("box", _T(0.021))], gt, C)
    # box at 2 cm: TP; the second box on the same object: FP; can at the box's place: FP; can missed
    assert (s.tp, s.fp, s.fn) == (1, 2, 1)
    assert s.trans_err_mm == pytest.approx((20.0,))
    s2 = score_frame([("box", _T(0.031))], gt, C)
    assert (s2.tp, s2.fp, s2.fn) == (0, 1, 2)


def test_heavily_occluded_objects_do_not_count():
    gt = _gt(("box", _T(0.0), 0.04, True), ("can", _T(0.3), 0.05, True))
    s = score_frame([("box", _T(0.0))], gt, C)
    assert (s.tp, s.fp, s.fn) == (0, 0, 1)  # box: neither; can (exactly 5 % visible) missed
    assert s.precision is None and s.recall == 0.0


def test_distractor_detection_is_fp_and_rotation_error():
    gt = _gt(("box", _T(0.0), 1.0, True), ("distractor_can", _T(0.2), 1.0, False))
    s = score_frame([("box", _T(0.0, rot=(0.0, 0.0, np.radians(10))))], gt, C)
    assert s.rot_err_deg == pytest.approx((10.0,))
    assert (s.tp, s.fp, s.fn) == (1, 0, 0)


def test_summary_averages_intermediate_results():
    gt = _gt(("box", _T(0.0), 1.0, True), ("can", _T(0.3), 1.0, True))
    a = score_frame([("box", _T(0.0))], gt, C)  # P 1, R 0.5
    b = score_frame([("box", _T(0.0)), ("can", _T(0.3)), ("can", _T(0.6))], gt, C)  # P 2/3, R 1
    c = score_frame([], gt, C)  # no precision, R 0
    s = summarise([a, b, c])
    assert s["precision"] == pytest.approx((1 + 2 / 3) / 2)
    assert s["recall"] == pytest.approx(0.5)
    P, R = s["precision"], s["recall"]
    assert s["f_score"] == pytest.approx(2 * P * R / (P + R))
    assert s["tp"] == 3 and s["fp"] == 1 and s["fn"] == 3
    assert summarise([])["rot_err_deg_mean"] is None


def _world_gt(*objs):
    """Ground truth with world poses: (instance id, model, x of the world pose, visible fraction)."""
    return FrameGroundTruth(
        objects=tuple(
            ObjectGroundTruth(instance_id=i, model=m, T_cam_obj=_T(x), T_world_obj=_T(x), visible_fraction=v)
            for i, m, x, v in objs
        )
    )


def test_views_at_place_restarts_when_an_object_moves():
    frames = [
        _world_gt((1, "box", 0.0, 1.0), (2, "can", 0.3, 1.0), (3, "mug", 0.6, 0.01)),
        _world_gt((1, "box", 0.0, 1.0), (2, "can", 0.3, 1.0), (3, "mug", 0.6, 0.5)),
        _world_gt((1, "box", 0.0, 0.02), (2, "can", 0.5, 1.0), (3, "mug", 0.6, 0.5)),  # can moved
        _world_gt((1, "box", 0.0, 1.0), (2, "can", 0.5, 1.0), (3, "mug", 0.6, 0.5)),
    ]
    # a view counts only where the object is visible (≥ 5 %); a move starts the count again
    assert views_at_place(frames) == [
        {1: 1, 2: 1, 3: 0},
        {1: 2, 2: 2, 3: 1},
        {1: 2, 2: 1, 3: 2},
        {1: 3, 2: 2, 3: 3},
    ]
    assert views_at_place([_gt(("box", _T(0.0), 1.0, True))]) is None  # no world poses


def test_recall_by_place_and_the_multiview_bound():
    gt = _world_gt((1, "box", 0.0, 1.0), (2, "can", 0.3, 1.0))
    first = score_frame([("box", _T(0.0))], gt, C)  # box found, can missed
    second = score_frame([], gt, C)  # both missed
    places = [{1: 1, 2: 1}, {1: 2, 2: 3}]
    by = recall_by_views_at_place([([first, second], places)])
    assert by["1"] == {"recall": 0.5, "n": 2}
    assert by["2"] == {"recall": 0.0, "n": 1} and by["3+"] == {"recall": 0.0, "n": 1}
    # first view: only what was found counts (nothing knew the can there); second view: both
    # objects had been seen at their place, so a multi-view method could find both
    assert multiview_recall_bound([([first, second], places)]) == pytest.approx((0.5 + 1.0) / 2)
    assert multiview_recall_bound([]) is None


def _anno_dirs(tmp_path: Path) -> tuple[Path, Path]:
    """Ground-truth and result folders of one sequence ``s0``."""
    gt, res = tmp_path / "gt", tmp_path / "res"
    (gt / "s0").mkdir(parents=True)
    (res / "s0").mkdir(parents=True)
    return gt, res


def test_v4r_recognition_rate_from_anno(tmp_path: Path):
    gt, res = _anno_dirs(tmp_path)
    write_anno(
        gt / "s0" / "v0.anno",
        [
            AnnoEntry(name="box", value=0.9, T_cam_obj=_T(0.0)),
            AnnoEntry(name="can", value=0.02, T_cam_obj=_T(0.3)),
        ],
    )
    # box 4 cm off (V4R TP: ≤ 5 cm), can (98 % occluded) found 10 cm off: only an FP
    write_anno(
        res / "s0" / "v0.anno",
        [
            AnnoEntry(name="box", value=0.5, T_cam_obj=_T(0.04)),
            AnnoEntry(name="can", value=0.5, T_cam_obj=_T(0.4)),
        ],
    )
    write_anno(gt / "s0" / "v1.anno", [AnnoEntry(name="box", value=0.9, T_cam_obj=_T(0.0))])
    # rotated 40° about x: the z axis turns 40° > 30° → FN + FP
    write_anno(
        res / "s0" / "v1.anno",
        [AnnoEntry(name="box", value=0.5, T_cam_obj=_T(0.0, rot=(np.radians(40), 0, 0)))],
    )
    r = recognition_rate_v4r(res, gt, C)
    assert (r["tp"], r["fp"], r["fn"], r["views"]) == (1, 2, 1, 2)
    assert r["precision"] == pytest.approx(1 / 3)
    assert r["recall"] == pytest.approx(0.5)
    (res / "s0" / "v1.anno").unlink()
    from mvrec.errors import InputError

    with pytest.raises(InputError, match="no result file"):
        recognition_rate_v4r(res, gt, C)
    # a ground-truth value of −1 ("unknown") was an occlusion of 2: its misses never counted
    write_anno(res / "s0" / "v1.anno", [])
    write_anno(gt / "s0" / "v1.anno", [AnnoEntry(name="box", value=-1.0, T_cam_obj=_T(0.0))])
    with pytest.raises(InputError, match=r"ground-truth value of 'box' is -1; .* visible fraction"):
        recognition_rate_v4r(res, gt, C)


def test_quick_bench_writes_every_key_and_the_plots(tmp_path: Path):
    from mvrec.eval.featint import PIPELINES, bench_featint

    out = tmp_path / "featint.json"
    calls = []
    report = bench_featint(
        quick=True, seed=0, models_dir=None, json_path=str(out), progress=lambda i, n: calls.append((i, n))
    )
    assert calls[-1] == (2, 2)
    data = json.loads(out.read_text())
    keys = {"precision", "recall", "f_score", "rot_err_deg_mean", "trans_err_mm_mean"}
    for p in PIPELINES:
        for s in ("static", "dynamic"):
            assert set(data[p][s]) == keys
            for k in ("precision", "recall", "f_score"):
                v = data[p][s][k]
                assert v is None or 0.0 <= v <= 1.0
    ms = data["featint"]["ms_per_frame_by_views"]
    assert list(ms) == [str(k) for k in range(1, 11)]
    assert all(ms[str(k)] > 0 for k in range(1, 4)) and ms["4"] is None  # quick runs have 3 views
    assert data["featint"]["static"]["recall"] is not None
    for p in PIPELINES:
        for s in ("static", "dynamic"):
            r = data["v4r_recognition_rate"][p][s]
            assert r["views"] == 3 and r["tp"] + r["fn"] > 0
    for p in PIPELINES:
        for s in ("static", "dynamic"):
            by = data["recall_by_views_at_place"][p][s]
            assert list(by) == ["1", "2", "3+"] and sum(b["n"] for b in by.values()) > 0
    for s in ("static", "dynamic"):
        bound = data["multiview_recall_bound"][s]
        assert data["single_view"][s]["recall"] <= bound["recall"] <= 1.0
        assert bound["gain_over_single_view"] == pytest.approx(
            bound["recall"] - data["single_view"][s]["recall"]
        )
    assert len(report["plots"]) == 3
    for png in report["plots"]:
        assert Path(png).is_file() and Path(png).parent == tmp_path
    assert (tmp_path / "featint_anno" / "ground_truth").is_dir()


def test_bench_rejects_bad_seed_and_models_folder(tmp_path: Path):
    from mvrec.errors import InputError
    from mvrec.eval.featint import bench_featint

    with pytest.raises(InputError, match="seed"):
        bench_featint(quick=True, seed=-1, models_dir=None, json_path=str(tmp_path / "x.json"))
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "readme.txt").write_text("no models here")
    with pytest.raises(InputError):
        bench_featint(
            quick=True, seed=0, models_dir=str(tmp_path / "models"), json_path=str(tmp_path / "x.json")
        )


def test_v4r_pairs_a_wrong_result_with_a_hidden_object_rather_than_a_visible_one(tmp_path: Path):
    # V4R keeps the assignment with the best F-score.  The second box result is 40° off: paired
    # with the visible box 1 cm away it is FN + FP; paired with the 98 %-occluded box 2 cm away
    # it counts neither way (translation within 5 cm), and the visible box is an FN.  Best F:
    # tp 1, fp 0, fn 1 (F 2/3), not tp 1, fp 1, fn 1 (F 1/2).
    gt, res = _anno_dirs(tmp_path)
    write_anno(
        gt / "s0" / "v0.anno",
        [
            AnnoEntry(name="box", value=0.9, T_cam_obj=_T(0.0)),
            AnnoEntry(name="box", value=0.9, T_cam_obj=_T(0.3)),
            AnnoEntry(name="box", value=0.02, T_cam_obj=_T(0.33)),
        ],
    )
    write_anno(
        res / "s0" / "v0.anno",
        [
            AnnoEntry(name="box", value=0.5, T_cam_obj=_T(0.0)),
            AnnoEntry(name="box", value=0.5, T_cam_obj=_T(0.31, rot=(np.radians(40), 0, 0))),
        ],
    )
    r = recognition_rate_v4r(res, gt, C)
    assert (r["tp"], r["fp"], r["fn"]) == (1, 0, 1)
    assert r["f_score"] == pytest.approx(2 / 3)


def test_summary_leaves_out_the_rotation_error_of_a_tp_without_an_aspect():
    # score_aspect_frame (mvrec run's VFH scorer) gives a TP without an aspect a NaN rotation
    # error; the mean over TPs was NaN (and the JSON's "NaN").  It is the mean of the known ones.
    from mvrec.eval.featint import FrameScore

    a = FrameScore.of(2, 0, {1, 2}, {1, 2}, [10.0, float("nan")], [20.0, 40.0])
    b = FrameScore.of(1, 0, {1}, {1}, [30.0], [60.0])
    s = summarise([a, b])
    assert s["rot_err_deg_mean"] == pytest.approx(20.0)
    assert s["trans_err_mm_mean"] == pytest.approx(40.0)
    only_nan = summarise([FrameScore.of(1, 0, {1}, {1}, [float("nan")], [5.0])])
    assert only_nan["rot_err_deg_mean"] is None and only_nan["trans_err_mm_mean"] == pytest.approx(5.0)


def test_rotation_error_of_a_tp_is_taken_modulo_the_models_symmetries():
    # A can turned about its axis, or a box given a half-turn, is the same pose (BOP's
    # symmetry lists, read by mvrec.data.bop): the TP's rotation error must not be 90° / 180°.
    from mvrec.data import ContinuousSymmetry, ObjectModel

    half_turn = np.round(transform_from_rotvec((0.0, 0.0, np.pi), (0.0, 0.0, 0.0)), 12)
    models = {
        "can": ObjectModel(name="can", symmetries_continuous=(ContinuousSymmetry(axis=(0.0, 0.0, 1.0)),)),
        "box": ObjectModel(name="box", symmetries_discrete=(half_turn,)),
    }
    gt = _gt(("can", _T(0.0), 1.0, True), ("box", _T(0.5), 1.0, True))
    turned = [("can", _T(0.0, rot=(0.0, 0.0, np.pi / 2))), ("box", _T(0.5, rot=(0.0, 0.0, np.radians(170))))]
    plain = score_frame(turned, gt, C)
    assert sorted(plain.rot_err_deg) == pytest.approx([90.0, 170.0])  # no models: plain angle
    s = score_frame(turned, gt, C, models=models)
    assert (s.tp, s.fp, s.fn) == (2, 0, 0)
    assert sorted(s.rot_err_deg) == pytest.approx([0.0, 10.0], abs=1e-6)
    T_tilted = _T(0.0, rot=(np.radians(20), 0.0, 0.0)) @ transform_from_rotvec(
        (0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    )
    tilted = score_frame([("can", T_tilted)], gt, C, models=models)  # turned 1 rad, tilted 20°
    assert tilted.rot_err_deg == pytest.approx((20.0,))  # the tilt of the axis still counts
