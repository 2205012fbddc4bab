"""The odometry HMM recogniser end to end on small simulated runs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mvrec.data import Frame, Recognizer
from mvrec.errors import ConfigError, InputError, NoDepthWarning
from mvrec.geometry import CameraIntrinsics, yaw_transform
from mvrec.perception.segmentation import NotFloorWarning, SegmentationConfig
from mvrec.pipelines.odometry_hmm import (
    OdometryHmmConfig,
    OdometryHmmRecognizer,
    OversizedClusterWarning,
    SingleViewVfhRecognizer,
    _pose_from_aspect,
)
from mvrec.pipelines.vfh_aspects import AspectDatabase, aspects_from_clouds, learn_aspects
from mvrec.sim import odometry_runs
from mvrec.sim.odometry_runs import floor_circle_run, odometry_models

W, H = 320, 240
K = CameraIntrinsics(fx=525 * W / 640, fy=525 * W / 640, cx=(W - 1) / 2, cy=(H - 1) / 2, width=W, height=H)
#: 320 × 240 frames, so every point is used (the default stride 2 is for 640 × 480).
SEG = SegmentationConfig(voxel_size=0.02, footprint=True)
CFG = OdometryHmmConfig(pixel_stride=1, segmentation=SEG)
NAMES = ("monitor_00", "chair_00", "robot_01")


@pytest.fixture(scope="module")
def models():
    return [m for m in odometry_models(0) if m.name in NAMES]


@pytest.fixture(scope="module")
def database(models):
    return learn_aspects(models, intrinsics=K, segmentation=CFG.segmentation, pixel_stride=1, rng=0)


@pytest.fixture(scope="module")
def chair_run(models):
    sc = floor_circle_run(
        models[1], n_frames=10, start_angle=0.5, speed=0.35, object_yaw=0.8, width=W, height=H, seed=1
    )
    return sc.simulate()


@pytest.fixture(scope="module")
def monitor_run(models):
    sc = floor_circle_run(
        models[0], n_frames=6, start_angle=0.5, speed=0.35, object_yaw=0.8, width=W, height=H, seed=1
    )
    return sc.simulate()


@pytest.fixture(scope="module")
def high_chair_run(models):
    """The chair_run's first two frames from a robot whose camera is 1.1 m up, not 0.6 m."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(odometry_runs, "CAMERA_HEIGHT", 1.1)
        sc = floor_circle_run(
            models[1], n_frames=2, start_angle=0.5, speed=0.35, object_yaw=0.8, width=W, height=H, seed=1
        )
        return sc.simulate()


def _as(frame, observer, t=None):
    return dataclasses.replace(frame, observer=observer, t=frame.t if t is None else t)


def _run(rec, seq):
    rec.reset()
    return [rec.step(frames) for _, frames in seq.steps()]


def test_database_layout(database):
    assert isinstance(database, AspectDatabase)
    assert database.names == NAMES and len(database) == 24
    assert database.descriptors.shape == (24, 308)
    assert np.allclose(database.angle_of[:8], 2 * np.pi * np.arange(8) / 8)
    assert np.allclose(database.descriptors.sum(axis=1), 500.0)
    # Each view's cluster centroid in its model's frame: above the floor, near the vertical axis.
    assert database.centroid_of.shape == (24, 3) and np.isfinite(database.centroid_of).all()
    assert (database.centroid_of[:, 2] > 0.0).all()
    assert np.abs(database.centroid_of[:, :2]).max() < 0.3


def test_pose_from_aspect_puts_the_model_origin_where_the_view_centroid_says():
    # An object at p0 turned by 0.7 rad, whose view at aspect 1.2 rad has its cluster centroid
    # at c in the model frame; the camera 1.5 m from the origin at that azimuth.
    p0, yaw, aspect, c = np.array([1.0, -2.0, 0.0]), 0.7, 1.2, np.array([0.08, -0.05, 0.3])
    T_true = yaw_transform(yaw, p0)
    camera = p0 + 1.5 * np.array([math.cos(yaw + aspect), math.sin(yaw + aspect), 0.0]) + (0, 0, 0.6)
    T = _pose_from_aspect(T_true[:3, :3] @ c + p0, camera, aspect, c)
    assert np.allclose(T, T_true, atol=1e-4)
    # Without an offset the pose is the cluster centroid's (what the paper reports, §II-E).
    T0 = _pose_from_aspect(p0, camera, aspect, np.zeros(3))
    assert np.allclose(T0, T_true, atol=1e-12)


@pytest.mark.parametrize("cls", [OdometryHmmRecognizer, SingleViewVfhRecognizer])
def test_pose_translation_is_the_model_origin_not_the_cluster_centroid(database, monitor_run, cls):
    # The monitor's origin is at its base; its cluster centroid (the track) is ~0.3 m above.
    # The estimates are in the odometry frame, which drifts by centimetres from the world over
    # the run: the true origin is taken there too (through the camera, as the scorer does).
    rec = cls(database, config=CFG)
    out = _run(rec, monitor_run)
    for est, frame, gt in zip(out, monitor_run.frames, monitor_run.ground_truth, strict=True):
        mon = [o for o in est.objects if o.model == "monitor_00"]
        assert mon, "the monitor is recognised at every step"
        origin = (frame.T_odom_cam @ gt.objects[0].T_cam_obj)[:3, 3]
        for o in mon:
            assert np.linalg.norm(o.T_world_obj[:3, 3] - origin) < 0.03
            assert o.T_world_obj[2, 3] == pytest.approx(origin[2], abs=0.02)
    track = rec.track_positions()[mon[0].track_id]
    assert track[2] - origin[2] > 0.2  # the cluster centroid, which used to be reported


def test_both_recognisers_report_aspects_in_minus_180_to_180_degrees(database, monitor_run):
    hmm = _run(OdometryHmmRecognizer(database, config=CFG), monitor_run)
    single = _run(SingleViewVfhRecognizer(database, config=CFG), monitor_run)
    aspects = {
        name: [o.aspect_angle for e in out for o in e.objects]
        for name, out in (("hmm", hmm), ("single", single))
    }
    for name, values in aspects.items():
        assert values and all(-math.pi < a <= math.pi for a in values), name
    # Views past 180° (the database's 225° of the monitor) come out as −135°, not as 225°.
    assert min(aspects["hmm"]) < 0.0 and min(aspects["single"]) < 0.0
    # The first observation is the same for both: so are its aspect, pose and JSON aspect.
    first = [(e.objects[0], e.to_dict()["objects"][0]) for e in (hmm[0], single[0])]
    (a, da), (b, db) = first
    assert (a.model, a.aspect_index, a.aspect_angle) == (b.model, b.aspect_index, b.aspect_angle)
    assert np.allclose(a.T_world_obj, b.T_world_obj)
    assert da["aspect_angle_deg"] == db["aspect_angle_deg"] == pytest.approx(math.degrees(a.aspect_angle))


def test_hmm_recognises_the_chair_and_tracks_one_object(database, chair_run):
    rec = OdometryHmmRecognizer(database, config=CFG)
    assert isinstance(rec, Recognizer)
    out = _run(rec, chair_run)
    last = out[-1].best()
    assert last is not None and last.model == "chair_00"
    assert 0.0 <= last.confidence <= 1.0 and last.aspect_index in range(8)
    # A far chair leg can come out as a second, short-lived cluster.
    ids = [o.track_id for e in out for o in e.objects]
    assert max(set(ids), key=ids.count) == last.track_id and len(set(ids)) <= 2
    # The pose's position is the object's (odometry drift is centimetres).
    assert np.linalg.norm(last.T_world_obj[:2, 3]) < 0.3
    assert len(rec.timings) == len(out)
    # Same input, same output after reset.
    again = _run(rec, chair_run)
    assert [o.to_dict() for o in again] == [o.to_dict() for o in out]


def test_single_view_baseline_runs(database, chair_run):
    out = _run(SingleViewVfhRecognizer(database, config=CFG), chair_run)
    assert all(len(e.objects) <= 2 for e in out) and any(e.objects for e in out)


def test_per_object_decoding(database, chair_run):
    cfg = OdometryHmmConfig(pixel_stride=1, segmentation=SEG, decode="per_object")
    assert _run(OdometryHmmRecognizer(database, config=cfg), chair_run)[-1].best().model == "chair_00"


def test_open_set_adds_an_unknown_object(models, chair_run):
    db = learn_aspects([models[0]], intrinsics=K, segmentation=CFG.segmentation, pixel_stride=1, rng=0)
    cfg = OdometryHmmConfig(pixel_stride=1, segmentation=SEG, open_set=True, open_set_distance=1.0)
    rec = OdometryHmmRecognizer(db, config=cfg)
    out = _run(rec, chair_run)
    assert out[-1].best().model.startswith("new_")
    assert rec.database.names[:2] == ("monitor_00", "new_01")
    rec.reset()
    assert rec.database.names == ("monitor_00",)


def test_config_round_trips_as_json():
    cfg = OdometryHmmConfig(k=4, decode="per_object")
    assert OdometryHmmConfig.from_json(cfg.to_json()) == cfg
    with pytest.raises(ConfigError, match="decode must be"):
        OdometryHmmConfig(decode="max")
    with pytest.raises(ConfigError, match="hmm_subdivision"):
        OdometryHmmConfig(hmm_subdivision=0)


def test_bad_input(database):
    with pytest.raises(InputError, match="no views"):
        AspectDatabase(
            names=("a",),
            descriptors=np.zeros((0, 308)),
            object_of=np.zeros(0, dtype=int),
            angle_of=np.zeros(0),
            view_of=np.zeros(0, dtype=int),
        )
    with pytest.raises(InputError, match="views is empty"):
        aspects_from_clouds([])
    with pytest.raises(InputError, match="models is empty"):
        learn_aspects([])
    rec = OdometryHmmRecognizer(database, config=CFG)
    with pytest.raises(InputError, match="no depth image"):
        rec.step([Frame(t=0.0, observer="r", intrinsics=K, T_world_cam=np.eye(4))])
    with pytest.raises(InputError, match=r"pass \[frame\]"):
        rec.step(Frame(t=0.0, observer="r", intrinsics=K, T_world_cam=np.eye(4)))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="database must be an AspectDatabase"):
        OdometryHmmRecognizer(object())  # type: ignore[arg-type]


def test_aspects_from_user_clouds(rng):
    pts = rng.normal(size=(200, 3)) * 0.1 + (0, 0, 1.5)
    nrm = np.tile([0.0, 0.0, -1.0], (200, 1))
    db = aspects_from_clouds([("mug", 0.0, pts, nrm), ("mug", math.pi, pts, nrm), ("box", 0.0, pts, nrm)])
    assert db.names == ("mug", "box") and db.view_of.tolist() == [0, 1, 0]


def test_a_model_too_small_to_segment_is_left_out_or_refused(models):
    # A 5 cm box from 1.5 m gives no cluster of SEG's 50 voxels of 2 cm: refused by default,
    # left out by name with skip_unlearnable (as mvrec run does), refused when nothing is left.
    from mvrec.sim.objects import box

    tiny = box(rng=0, size=0.05, name="tiny")
    kw = {"intrinsics": K, "segmentation": SEG, "pixel_stride": 1, "rng": 0}
    with pytest.raises(InputError, match=r"view 0 of model 'tiny' .* shows no cluster of 50 voxels"):
        learn_aspects([models[0], tiny], **kw)
    db = learn_aspects([models[0], tiny], skip_unlearnable=True, **kw)
    assert db.names == (models[0].name,)
    assert [name for name, _ in db.left_out] == ["tiny"] and "no cluster" in db.left_out[0][1]
    with pytest.raises(InputError, match="no model could be learnt: view 0 of model 'tiny'"):
        learn_aspects([tiny], skip_unlearnable=True, **kw)


def test_each_observer_keeps_its_own_floor_plane(database, chair_run, high_chair_run):
    # Robot A's camera is 1.1 m up, robot B's 0.6 m.  B's frames after A's used to be segmented
    # with A's floor, 0.5 m too low: floor patches became objects (4–5 instead of 1).
    high = [_as(f, "A") for f in high_chair_run.frames]
    low = [_as(f, "B", t=f.t + 100.0) for f in chair_run.frames[:2]]
    rec = OdometryHmmRecognizer(database, config=CFG)
    for f in high:
        rec.step([f])
    after = [rec.step([f]) for f in low]
    fresh = OdometryHmmRecognizer(database, config=CFG)
    alone = [fresh.step([f]) for f in low]
    assert [len(e.objects) for e in after] == [len(e.objects) for e in alone] == [1, 1]
    assert set(rec.planes) == {"A", "B"}
    assert rec.planes["A"].offset == pytest.approx(1.1, abs=0.02)  # the camera's height
    assert rec.planes["B"].offset == pytest.approx(0.6, abs=0.02)
    plane_b = dataclasses.replace(
        rec.planes["B"], n_inliers=10**9
    )  # marked (no frame has so many points), to be told apart
    rec.reset()
    assert rec.planes == {}
    # Calibrated planes, one per observer: the others are estimated, reset() keeps the given ones.
    calibrated = OdometryHmmRecognizer(database, config=CFG, plane={"B": plane_b})
    calibrated.step([high[0]])
    calibrated.step([low[0]])
    assert calibrated.planes["B"] is plane_b
    assert calibrated.planes["A"].offset == pytest.approx(1.1, abs=0.02)
    calibrated.reset()
    assert calibrated.planes == {"B": plane_b}
    # One calibrated plane is every observer's.
    common = OdometryHmmRecognizer(database, config=CFG, plane=plane_b)
    assert len(common.step([low[0]]).objects) == 1 and common.planes == {}
    with pytest.raises(InputError, match="plane must be a SupportPlane, a mapping"):
        OdometryHmmRecognizer(database, config=CFG, plane=0.6)  # type: ignore[arg-type]


def test_the_same_observer_twice_in_one_step_is_refused(database, chair_run):
    # It used to count the frame's evidence twice (confidence 0.688 -> 0.918).
    f = chair_run.frames[0]
    rec = OdometryHmmRecognizer(database, config=CFG)
    with pytest.raises(InputError, match=r"frames\[1\]: observer 'robot1' has a second frame in one step"):
        rec.step([f, f])
    # Refused before anything was integrated: the next step is a first step.
    fresh = OdometryHmmRecognizer(database, config=CFG)
    assert rec.step([f]).to_dict() == fresh.step([f]).to_dict()


def test_a_switch_between_odometry_and_ground_truth_poses_is_refused(database, chair_run):
    # The tracks are in the pose frame of the frames so far; a frame with ground truth only
    # after odometry frames was tracked in the other frame (its object placed elsewhere).
    f0, f1 = chair_run.frames[0], chair_run.frames[1]
    assert f0.T_odom_cam is not None and f1.T_world_cam is not None
    truth_only = dataclasses.replace(f1, T_odom_cam=None)
    rec = OdometryHmmRecognizer(database, config=CFG)
    with pytest.raises(
        InputError, match=r"frames\[1\] .* pose from ground truth, the frames before it from odom"
    ):
        rec.step([f0, dataclasses.replace(truth_only, observer="other")])
    assert rec.tracker.t is None  # nothing was integrated
    rec.step([f0])
    with pytest.raises(InputError, match="two different reference frames"):
        rec.step([truth_only])
    rec.reset()  # a new sequence may use the other kind
    rec.step([truth_only])


def test_a_track_seen_by_two_observers_lists_both(database, chair_run, high_chair_run):
    # Two robots see the chair at the same time: the estimate is the track's, after both frames.
    a, b = _as(chair_run.frames[0], "A"), _as(high_chair_run.frames[0], "B")
    est = OdometryHmmRecognizer(database, config=CFG).step([a, b])
    assert len(est.objects) == 1
    assert est.objects[0].observers == ("A", "B")
    # One observer alone is credited alone.
    assert OdometryHmmRecognizer(database, config=CFG).step([a]).objects[0].observers == ("A",)


def test_time_going_backwards_names_the_frame_and_the_fix(database, chair_run):
    f0, f1 = chair_run.frames[:2]
    rec = OdometryHmmRecognizer(database, config=CFG)
    rec.step([f1])
    with pytest.raises(
        InputError,
        match=rf"frames\[0\]\.t: frames\[0\] \(frame 0 of observer 'robot1'\) has t = 0 s, earlier "
        rf"than t = {f1.t:g} s of frame 1 of observer 'robot1', already integrated; .*call reset\(\) "
        "before a new sequence",
    ):
        rec.step([f0])
    assert rec.tracker.t == f1.t  # refused before anything was integrated
    rec.reset()
    rec.step([f0])
    rec.step([f1])  # forwards is fine, and so is the same t from another observer
    rec.step([_as(f1, "B")])


def test_a_steps_frames_are_integrated_in_time_order_whatever_their_list_order(database, chair_run):
    # The order of the observers in a step's list means nothing (the other pipelines take any);
    # the shared tracker needs the frames in time order, so the step sorts them.  It used to
    # refuse [A at t1, B at t0] as time going backwards.
    f0, f1, f2 = chair_run.frames[:3]
    rec = OdometryHmmRecognizer(database, config=CFG)
    shuffled = rec.step([_as(f1, "A"), _as(f0, "B")])
    after = rec.step([_as(f2, "A")])
    ordered = OdometryHmmRecognizer(database, config=CFG)
    assert shuffled.to_dict() == ordered.step([_as(f0, "B"), _as(f1, "A")]).to_dict()
    assert after.to_dict() == ordered.step([_as(f2, "A")]).to_dict()
    assert rec.tracker.t == f2.t and shuffled.t == f1.t
    assert shuffled.objects[0].observers == ("B", "A")  # in the order they were integrated


def test_observers_whose_times_interleave_across_steps_are_refused_with_the_fix(database, chair_run):
    # One tracker serves every observer, and its Kalman filter only moves forward in time: a
    # frame of B older than a frame of A integrated in an earlier step cannot be integrated
    # (the per-observer order the other pipelines check is not enough here).
    f0, f1, f2 = chair_run.frames[:3]
    rec = OdometryHmmRecognizer(database, config=CFG)
    rec.step([_as(f0, "A")])
    rec.step([_as(f2, "A")])
    with pytest.raises(
        InputError,
        match=rf"frames\[1\]\.t: frames\[1\] \(frame 1 of observer 'B'\) has t = {f1.t:g} s, earlier "
        rf"than t = {f2.t:g} s of frame 2 of observer 'A', already integrated; all observers share "
        r"one tracker.*same step.*Sequence\.steps\(\).*reset\(\)",
    ):
        rec.step([_as(f2, "C", t=f2.t + 0.1), _as(f1, "B")])
    assert rec.tracker.t == f2.t and "C" not in rec.planes  # nothing of the step was integrated


def test_zero_emission_floor_restarts_a_chain_instead_of_nan(database, chair_run):
    # emission_floor = 0 is the paper's eq. 2 as written (only the k nearest views get mass).
    # A frame whose k nearest are all of other objects than the chain allows has zero
    # probability: the pipeline used to fail on "confidence must be finite; got nan".
    cfg = OdometryHmmConfig(pixel_stride=1, segmentation=SEG, emission_floor=0.0)
    out = _run(OdometryHmmRecognizer(database, config=cfg), chair_run)
    estimates = [o for e in out for o in e.objects]
    assert estimates and all(0.0 <= o.confidence <= 1.0 for o in estimates)
    notes = [n for e in out for n in e.notes]
    assert any("zero probability" in n and "restarted" in n for n in notes)


def test_a_pose_frame_whose_z_is_not_up_is_refused(database, chair_run):
    # Eq. 1 and the objects' yaw are taken in the x–y plane of the pose frame.  Poses in a
    # frame with y up (the first camera's, as Open3D and visual odometry give) used to be
    # taken as they came: the chair run ended as robot_01, exit 0.
    from mvrec.geometry import transform_from_rotvec

    L = transform_from_rotvec((math.pi / 2, 0.0, 0.0))
    tilted = [
        dataclasses.replace(f, T_odom_cam=L @ f.T_odom_cam, T_world_cam=L @ f.T_world_cam)
        for f in chair_run.frames[:2]
    ]
    rec = OdometryHmmRecognizer(database, config=CFG)
    with pytest.raises(
        InputError, match=r"T_odom_cam: frame 0 of 'robot1': the floor's up is 90° from .* \+z.*levelling"
    ):
        rec.step([tilted[0]])
    assert rec.planes == {} and rec.tracker.t is None  # refused before anything was kept
    # A calibrated plane is checked the same way.
    plane = OdometryHmmRecognizer(database, config=CFG)
    plane.step([chair_run.frames[0]])
    calibrated = OdometryHmmRecognizer(database, config=CFG, plane=plane.planes["robot1"])
    with pytest.raises(InputError, match="the floor's up is 90° from"):
        calibrated.step([tilted[1]])
    # Level poses (the drifting odometry of the run, a few degrees at most) are accepted.
    assert len(OdometryHmmRecognizer(database, config=CFG).step([chair_run.frames[1]]).objects) == 1


@pytest.mark.parametrize("cls", [OdometryHmmRecognizer, SingleViewVfhRecognizer])
def test_a_blank_depth_frame_is_no_evidence_and_is_warned_about(database, chair_run, cls):
    # A dropped (all-zero) depth frame went through silently: no floor, no cluster, and every
    # track in view counted a miss, as if the objects had gone.  Now it is skipped with a
    # warning, and the frames after it give what they give without it.
    f0, f1, f2, f3 = chair_run.frames[:4]
    blank = dataclasses.replace(f1, depth=np.zeros_like(f1.depth))
    ref = cls(database, config=CFG)
    expected = [ref.step([f]).to_dict() for f in (f0, f2, f3)]
    rec = cls(database, config=CFG)
    got = [rec.step([f0]).to_dict()]
    tracks = [(tr.track_id, tr.hits, tr.misses, tr.last_t) for tr in rec.tracker.tracks]
    with pytest.warns(NoDepthWarning) as caught:
        est = rec.step([blank])
    msg = str(caught[0].message)
    assert len(caught) == 1 and msg.startswith(f"{cls.name}: frame {f1.index} of observer 'robot1' at t=")
    assert "within 3 m (OdometryHmmConfig.segmentation.max_range); every pixel is 0" in msg
    assert est.objects == () and est.t == f1.t and any("skipped" in n for n in est.notes)
    assert [(tr.track_id, tr.hits, tr.misses, tr.last_t) for tr in rec.tracker.tracks] == tracks  # no miss
    got += [rec.step([f]).to_dict() for f in (f2, f3)]
    assert got == expected
    rec.check_depth_seen()


def test_a_sequence_without_depth_ends_in_an_error_naming_the_scale(database, chair_run):
    rec = OdometryHmmRecognizer(database, config=CFG)
    for f in chair_run.frames[:2]:
        far = dataclasses.replace(f, depth=np.where(f.depth > 0, f.depth + 5.0, 0.0).astype(np.float32))
        with pytest.warns(NoDepthWarning, match=r"farther \(the nearest at 5\.\d+ m\)"):
            rec.step([far])
    assert rec.planes == {} and rec.tracker.tracks == ()
    with pytest.raises(
        InputError, match=r"none of the 2 frames had a depth pixel within 3 m .*unit or scale"
    ):
        rec.check_depth_seen()


@pytest.mark.parametrize("bad", ["0.1", True, False], ids=["'0.1'", "True", "False"])
def test_object_switch_refuses_text_and_truth_values(bad):
    # "0.1" raised Python's TypeError from the range comparison; False passed as 0.
    with pytest.raises(InputError, match=r"^object_switch must be a number; got .*\(a (str|bool)\)"):
        OdometryHmmConfig(object_switch=bad)


def test_a_table_top_taken_for_an_observer_s_floor_is_warned_about_once_per_plane(
    database, chair_run, table_frame
):
    # Only mvrec.eval.run_sequence.aspect_database (mvrec run) warned of a table top taken for
    # the floor; a Python user stepping the recogniser got nothing, the table's plane kept as
    # the observer's floor.  The recogniser now checks each plane it estimates, with the same
    # thresholds (the floor showing below the plane), once per plane.
    import warnings

    frame, top = table_frame
    rec = OdometryHmmRecognizer(database, config=CFG)
    with pytest.warns(NotFloorWarning) as caught:
        rec.step([frame])
    msg = str(caught[0].message)
    assert len(caught) == 1 and msg.startswith("frame 0 of 'robot' (t=0 s): the plane the odometry HMM took")
    assert f"a median {top:.2f} m below" in msg and "most likely a table top, not the floor" in msg
    assert "give the floor plane (plane=)" in msg and "featint pipelines" in msg
    assert rec.planes["robot"].camera_height == pytest.approx(0.7, abs=0.01)  # kept: the run goes on
    with warnings.catch_warnings():
        warnings.simplefilter("error", NotFloorWarning)
        rec.step([dataclasses.replace(frame, t=1.0, index=1)])  # the same plane: said once
        given = OdometryHmmRecognizer(database, config=CFG, plane={"robot": rec.planes["robot"]})
        given.step([frame])  # a plane the user gives is the user's
        OdometryHmmRecognizer(database, config=CFG).step([chair_run.frames[0]])  # the floor
    with pytest.warns(NotFloorWarning, match="frame 0 of 'other'"):
        rec.step([_as(frame, "other", t=2.0)])  # another observer, its own plane
    rec.reset()
    with pytest.warns(NotFloorWarning, match="frame 0 of 'robot'"):
        rec.step([frame])  # estimated again after reset()


@pytest.fixture(scope="module")
def tabletop():
    """Two 320 × 240 frames of tabletop_static (seed 0) and a database of its objects' views."""
    from mvrec.sim import scenario_tabletop_static
    from mvrec.sim.featint_scenes import featint_models

    seq = scenario_tabletop_static(frames=2, seed=0, width=W, height=H).simulate()
    models = [m for m in featint_models(0) if m.name in seq.models]
    db = learn_aspects(models, intrinsics=K, segmentation=SEG, pixel_stride=1, rng=0, skip_unlearnable=True)
    return seq, db


@pytest.mark.parametrize("cls", [OdometryHmmRecognizer, SingleViewVfhRecognizer])
def test_a_table_with_its_objects_is_not_reported_as_one_of_them(tabletop, cls):
    # `mvrec run --pipeline odometry_hmm` on a tabletop: the floor is found, and the table with
    # the objects on it is one cluster, 0.68 m across against the 0.24 m of the largest training
    # cluster (box_00's).  It was matched against the views and reported as box_02 (0.51 with
    # the HMM), with nothing said.  Now it is dropped with a note naming both sizes, what it
    # most likely is and what to use instead, and one warning for the recogniser.
    seq, db = tabletop
    assert db.largest_extent == pytest.approx(0.24, abs=0.01)
    off = cls(db, config=dataclasses.replace(CFG, max_extent_ratio=None))
    first = seq.frames[0]
    assert [o.model for o in off.step([first]).objects] == ["box_02"]  # what users got
    rec = cls(db, config=CFG)
    with pytest.warns(OversizedClusterWarning) as caught:
        out = _run(rec, seq)
    msg = str(caught[0].message)
    assert len(caught) == 1, [str(w.message) for w in caught]
    assert msg.startswith("frame 0 of 'robot1': a cluster 0.68 m across was dropped, not matched")
    assert out[0].objects == ()
    note = out[0].notes[0]
    assert note.startswith("robot1: a cluster 0.68 m across was dropped, not an object: more than 2 times")
    assert "the largest cluster the aspect database was learnt from (box_00, 0.24 m)" in note
    assert "objects on a table or a piece of furniture" in note and "featint" in note
    assert len(out) == 2 and any("dropped" in n for n in out[1].notes)  # each step says so
    rec.reset()
    rec.step([first])  # once per recogniser: not again after reset() (warnings are errors)


def test_no_cluster_of_a_floor_scene_comes_near_the_size_limit(database):
    # floor_multi seed 2: two people (1.4–1.8 m) and a table among five objects, none of them
    # in the three-object database, whose largest training cluster is the chair's (1.04 m).
    # Seen from the robot's low camera, no cluster reaches 1.5 times that: the rule (2 times)
    # drops nothing, and the estimates are those without it.
    from mvrec.perception.segmentation import points_from_depth_pixels, segment_clusters
    from mvrec.sim.odometry_runs import scenario_floor_multi

    seq = scenario_floor_multi(frames=4, seed=2, width=W, height=H).simulate()
    assert {"person_00", "person_01", "table_00"} <= set(seq.models) and not set(seq.models) & set(NAMES)
    rec = OdometryHmmRecognizer(database, config=CFG)
    on = _run(rec, seq)
    off = _run(OdometryHmmRecognizer(database, config=dataclasses.replace(CFG, max_extent_ratio=None)), seq)
    assert [e.to_dict() for e in on] == [e.to_dict() for e in off]
    assert sum(len(e.objects) for e in on) >= 8
    sizes = [
        float(c.extent.max())
        for f in seq.frames
        for c in segment_clusters(
            points_from_depth_pixels(f.depth, K), rec.planes["robot1"], config=SEG, rng=0
        )
    ]
    assert database.largest_extent is not None and max(sizes) < 1.5 * database.largest_extent


def test_an_object_learnt_on_the_fly_keeps_its_cluster_s_size(models, chair_run):
    # Open set: the new object's one view is its first cluster, whose size joins the database's,
    # so that a cluster is measured against every object the recogniser knows.
    db = learn_aspects([models[0]], intrinsics=K, segmentation=CFG.segmentation, pixel_stride=1, rng=0)
    cfg = OdometryHmmConfig(pixel_stride=1, segmentation=SEG, open_set=True, open_set_distance=1.0)
    rec = OdometryHmmRecognizer(db, config=cfg)
    rec.step([chair_run.frames[0]])
    assert rec.database.names == ("monitor_00", "new_01")
    assert 0.3 < rec.database.extent_of[-1] < 1.2 and np.isfinite(rec.database.extent_of).all()


def test_max_extent_ratio_is_a_multiple_of_at_least_one_or_none():
    for ok in (None, 1.0, 3.5):
        cfg = OdometryHmmConfig(max_extent_ratio=ok)
        assert OdometryHmmConfig.from_json(cfg.to_json()) == cfg
    with pytest.raises(
        ConfigError, match=r"max_extent_ratio must be ≥ 1 .* or None to keep every cluster; got 0\.5"
    ):
        OdometryHmmConfig(max_extent_ratio=0.5)
    with pytest.raises(InputError, match="max_extent_ratio must be a number"):
        OdometryHmmConfig(max_extent_ratio="2")  # type: ignore[arg-type]
