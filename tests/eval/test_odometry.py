"""``mvrec bench odometry --quick``: the JSON keys of issue 4 and the two plots; scoring helpers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mvrec.cli import main
from mvrec.data import ContinuousSymmetry, ObjectModel
from mvrec.data.frame import FrameGroundTruth, ObjectGroundTruth
from mvrec.eval.odometry import aspect_error, oriented_share, score_aspect_frame, true_aspect
from mvrec.geometry import yaw_transform


def test_true_aspect_and_symmetric_error():
    T_obj = yaw_transform(math.pi / 2, (1.0, 0.0, 0.0))
    T_cam = yaw_transform(0.0, (1.0, 2.0, 0.5))
    assert true_aspect(T_obj, T_cam) == pytest.approx(0.0)  # camera along the object's x axis
    assert aspect_error(0.1, 2 * math.pi - 0.1) == pytest.approx(0.2)
    half_turn = np.round(yaw_transform(math.pi), 12)
    box = ObjectModel(name="b", symmetries_discrete=(half_turn,))
    assert aspect_error(math.pi + 0.1, 0.0, box) == pytest.approx(0.1)
    can = ObjectModel(name="c", symmetries_continuous=(ContinuousSymmetry(axis=(0.0, 0.0, 1.0)),))
    assert aspect_error(2.0, 0.0, can) == 0.0


def test_score_aspect_frame_pairs_by_position_then_checks_model_and_aspect():
    # Camera frame; objects 2 m in front, 1 m apart, their x axes pointing back at the camera
    # plane, y along the camera's x; so the object at x = −1 m sees the camera at azimuth
    # atan2(1, 2) = 26.57°.  Estimates are paired by their model origin (translation).
    def at(x: float) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = [[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]  # object x → camera −z
        T[:3, 3] = (x, 0.0, 2.0)
        return T

    gt = FrameGroundTruth(
        objects=(
            ObjectGroundTruth(instance_id=1, model="a", T_cam_obj=at(-1.0)),
            ObjectGroundTruth(instance_id=2, model="b", T_cam_obj=at(0.0)),
            ObjectGroundTruth(instance_id=3, model="a", T_cam_obj=at(1.0), visible_fraction=0.02),
            ObjectGroundTruth(instance_id=4, model="d", T_cam_obj=at(3.0), in_database=False),
        )
    )
    models = {n: ObjectModel(name=n) for n in "abd"}
    assert true_aspect(at(0.0), np.eye(4)) == pytest.approx(0.0, abs=1e-12)
    dets = [
        ("a", at(-0.8), math.radians(30.0)),  # 0.2 m off: TP, aspect 30° − 26.57° off
        ("a", at(0.1), 0.0),  # at b: wrong model, so FP, and b is missed
        ("a", at(1.0), 0.0),  # at the 2 %-visible a: neither
        ("d", at(3.0), 0.0),  # at the distractor (not in the database): FP
        ("a", at(-1.3), None),  # a second estimate of a, 0.3 m off: the nearer one pairs; FP
    ]
    s = score_aspect_frame(dets, gt, models)
    assert (s.tp, s.fp, s.fn) == (1, 3, 1)
    assert s.found == {1} and s.counted == {1, 2}
    assert s.rot_err_deg == pytest.approx((30.0 - math.degrees(math.atan2(1.0, 2.0)),))
    assert s.trans_err_mm == pytest.approx((200.0,))
    # Of the 2 objects to find, 1 is found with its aspect 3.4° off: share 1/2; 40° off: 0.
    assert oriented_share(s) == pytest.approx(0.5)
    far = score_aspect_frame([("a", at(-0.8), math.radians(66.6))], gt, models)
    assert far.tp == 1 and far.rot_err_deg[0] == pytest.approx(40.0, abs=0.1) and oriented_share(far) == 0.0
    assert oriented_share(score_aspect_frame([("a", at(-0.8), None)], gt, models)) == 0.0  # no aspect
    assert oriented_share(score_aspect_frame([], FrameGroundTruth(), models)) is None
    # Beyond 0.5 m nothing pairs; no detections: every counted object is missed.
    s = score_aspect_frame([("a", at(-1.6), 0.0)], gt, models)
    assert (s.tp, s.fp, s.fn) == (0, 1, 2)
    assert score_aspect_frame([], gt, models).fn == 2
    assert score_aspect_frame([], FrameGroundTruth(), models).fn == 0


def test_score_aspect_frame_compares_model_origins_not_mesh_centroids():
    # A monitor (origin at its base, the mean of its mesh vertices 7 cm off it) 2 m in front of
    # the camera: an estimate at its origin is 0 mm off, one at the vertices' mean that far off.
    from mvrec.eval.featint import model_centroid
    from mvrec.sim.odometry_runs import odometry_models

    monitor = next(m for m in odometry_models(0) if m.name == "monitor_00")
    lift = float(np.linalg.norm(model_centroid(monitor)))
    assert lift > 0.05
    T_cam_obj = np.eye(4)
    T_cam_obj[:3, :3] = [[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]
    T_cam_obj[:3, 3] = (0.0, 0.5, 2.0)
    gt = FrameGroundTruth(
        objects=(ObjectGroundTruth(instance_id=1, model="monitor_00", T_cam_obj=T_cam_obj),)
    )
    models = {"monitor_00": monitor}
    at_origin = score_aspect_frame([("monitor_00", T_cam_obj, 0.0)], gt, models)
    assert at_origin.tp == 1 and at_origin.trans_err_mm == pytest.approx((0.0,))
    T_centroid = T_cam_obj.copy()
    T_centroid[:3, 3] = T_cam_obj[:3, :3] @ model_centroid(monitor) + T_cam_obj[:3, 3]
    at_centroid = score_aspect_frame([("monitor_00", T_centroid, 0.0)], gt, models)
    assert at_centroid.tp == 1 and at_centroid.trans_err_mm == pytest.approx((1e3 * lift,))


@pytest.mark.slow
def test_bench_odometry_quick_via_cli(tmp_path, capsys):
    out = tmp_path / "odometry.json"
    assert main(["bench", "odometry", "--quick", "--seed", "0", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    for key in ("single", "hmm"):
        assert set(r[key]) >= {"object", "orientation"} and len(r[key]["object"]) == 6
        assert all(0.0 <= v <= 1.0 for v in r[key]["object"] + r[key]["orientation"])
    assert set(r["full_circle"]) >= {"single_object", "single_orientation", "hmm_object", "hmm_orientation"}
    assert set(r["multi"]) == {"objects", "tracks", "id_switches", "recognised"}
    assert r["multi"]["objects"] == 5 and r["ms_per_frame_median"] > 0
    assert (tmp_path / "odometry_recognition_rate.png").stat().st_size > 1000
    assert (tmp_path / "odometry_multi_map.png").stat().st_size > 1000
    assert "wrote" in capsys.readouterr().out


def test_score_run_counts_the_right_model_without_an_aspect_as_object_correct():
    # The bench's per-run scorer: after each observation, the estimate of the track at the
    # object's place.  The right model without an aspect is object-correct (as
    # score_aspect_frame counts it), not orientation-correct; it used to be neither.
    from mvrec.data import CameraIntrinsics, Frame, ObjectEstimate, SceneEstimate, Sequence
    from mvrec.eval.odometry import _score_run

    K = CameraIntrinsics.default(8, 6)
    T_obj = yaw_transform(0.0, (0.0, 0.0, 0.0))
    T_cam = yaw_transform(0.0, (1.5, 0.0, 0.5))  # the camera on the object's +x: true aspect 0
    frames = tuple(
        Frame(t=float(t), observer="r", intrinsics=K, depth=np.ones((6, 8), np.float32), T_world_cam=T_cam)
        for t in range(3)
    )
    gts = [
        FrameGroundTruth(
            objects=(ObjectGroundTruth(instance_id=1, model="m", T_cam_obj=T_obj, T_world_obj=T_obj),)
        )
        for _ in range(3)
    ]
    seq = Sequence(frames=frames, ground_truth=gts)

    def est(model: str, aspect: float | None) -> SceneEstimate:
        near = yaw_transform(0.0, (0.1, 0.0, 0.0))
        return SceneEstimate(
            t=0.0,
            objects=(
                ObjectEstimate(
                    track_id=1, model=model, confidence=1.0, aspect_angle=aspect, T_world_obj=near
                ),
            ),
        )

    obj, ori, strict = _score_run([est("m", None), est("m", 0.1), est("x", None)], seq, ObjectModel(name="m"))
    assert obj == [True, True, False]
    assert ori == [False, True, False] and strict == [False, True, False]
