"""``mvrec.eval.run_sequence`` beyond the CLI: the VFH pipelines' levelling of the pose frame."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from mvrec.data import Frame, Sequence
from mvrec.eval.run_sequence import run_sequence
from mvrec.geometry import yaw_transform
from mvrec.sim.odometry_runs import odometry_models, scenario_floor_multi


@pytest.fixture(scope="module")
def floor_run():
    seq = scenario_floor_multi(frames=5, seed=1, width=320, height=240).simulate()
    return seq, [m for m in odometry_models(0) if m.name in seq.models]


def test_vfh_pipelines_level_a_pose_frame_whose_z_is_not_up(floor_run):
    # The same run with every pose given in a frame whose y points down (as Open3D's and
    # visual odometry's trajectories, which start at the first camera) and moved by 1 m: the odometry HMM
    # works in the levelled frame, so each step finds the same objects (same TP, FP, FN and
    # models), and reports them in the user's frame (the same poses, turned and moved).
    seq, models = floor_run
    M = np.eye(4)
    M[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]  # z up → y down
    M[:3, 3] = (1.0, -0.5, 2.0)

    def moved(f):
        return replace(f, T_odom_cam=M @ f.T_odom_cam, T_world_cam=M @ f.T_world_cam)

    turned = replace(seq, frames=tuple(moved(f) for f in seq.frames))
    assert isinstance(turned, Sequence)
    a = run_sequence(seq, models, pipelines=("odometry_hmm",))
    b = run_sequence(turned, models, pipelines=("odometry_hmm",))
    assert a["aspect_database"]["frame_tilt_deg"] < 0.5
    assert b["aspect_database"]["frame_tilt_deg"] == pytest.approx(90.0, abs=0.5)
    steps_a, steps_b = a["runs"]["odometry_hmm"]["steps"], b["runs"]["odometry_hmm"]["steps"]
    assert sum(st["tp"] for st in steps_a) > 0
    for sa, sb in zip(steps_a, steps_b, strict=True):
        assert (sa["tp"], sa["fp"], sa["fn"]) == (sb["tp"], sb["fp"], sb["fn"])
        assert [o["model"] for o in sa["objects"]] == [o["model"] for o in sb["objects"]]
        for oa, ob in zip(sa["objects"], sb["objects"], strict=True):
            assert np.allclose(M @ np.array(oa["pose"]), ob["pose"], atol=1e-3)
            assert oa["aspect_deg"] == pytest.approx(ob["aspect_deg"], abs=1e-6)


def test_vfh_pipelines_report_model_origins_in_one_aspect_convention(floor_run):
    # The objects stand on the floor (z = 0), their origins at their base: the poses' heights
    # are near 0, not the 0.2–0.4 m of the cluster centroids; the scorer measures origin to
    # origin.  Both pipelines give aspects in degrees in (−180, 180], the same on the first step.
    seq, models = floor_run
    r = run_sequence(seq, models, pipelines=("odometry_hmm", "single_view_vfh"))
    for name, run in r["runs"].items():
        objects = [o for st in run["steps"] for o in st["objects"]]
        assert objects, name
        assert all(-180.0 < o["aspect_deg"] <= 180.0 for o in objects), name
        heights = [np.array(o["pose"])[2, 3] for o in objects]
        assert abs(float(np.median(heights))) < 0.05, name
        assert run["score"]["tp"] > 0 and run["score"]["trans_err_mm_mean"] < 120.0, name
    first = [r["runs"][n]["steps"][0]["objects"] for n in ("odometry_hmm", "single_view_vfh")]
    assert [o["aspect_deg"] for o in first[0]] == [o["aspect_deg"] for o in first[1]]
    for a, b in zip(*first, strict=True):
        assert np.allclose(a["pose"], b["pose"])


def test_vfh_pipelines_need_every_pose_before_the_database_is_rendered(floor_run):
    from mvrec.errors import InputError

    seq, models = floor_run
    frames = list(seq.frames)
    frames[2] = replace(frames[2], T_odom_cam=None, T_world_cam=None)
    with pytest.raises(InputError, match=r"1 of 5 frames have no camera pose .* need the robot's pose"):
        run_sequence(replace(seq, frames=tuple(frames)), models, pipelines=("single_view_vfh",))


def test_ground_truth_is_counted_by_the_database_the_run_used(floor_run):
    # The score counts an object (found or missed) when its model is in the database given,
    # whatever the file's in_database flags say; with no model name in common it is not scored.
    from mvrec.eval.run_sequence import _truth_of_database

    seq, _ = floor_run
    names = sorted({g.model for gt in seq.ground_truth for g in gt.objects})
    keep = names[:1]
    truth = _truth_of_database(seq, keep)
    assert truth is not None and len(truth) == len(seq.frames)
    for gt in truth:
        assert all(g.in_database == (g.model in keep) for g in gt.objects)
    assert _truth_of_database(seq, ["obj_000001", "obj_000002"]) is None
    no_truth = replace(seq, ground_truth=None)
    assert _truth_of_database(no_truth, names) is None


def test_aspect_database_warns_when_the_floor_shows_below_the_plane_it_measured(table_frame):
    # A table top larger in view than the floor around it is the plane found: the views were
    # rendered from 0.7 m above the table, said to be "the first frame's floor", and nothing
    # warned.  The floor shows below it (some 8 % of the points, 1.02 m under the plane): that
    # warns, naming it, and the plane is kept (the table's, 0.7 m below the camera).
    from mvrec.eval.run_sequence import NotFloorWarning, aspect_database

    first, top = table_frame
    box = odometry_models(0)[2]
    with pytest.warns(
        NotFloorWarning, match=r"[1-9]\.[0-9] % of the depth points within 3 m more than 0\.2 m below"
    ) as w:
        _, plane = aspect_database([box], first)
    assert len(w) == 1 and f"a median {top:.2f} m below" in str(w[0].message)
    assert "most likely a table top, not the floor" in str(w[0].message)
    assert plane.camera_height == pytest.approx(0.7, abs=0.01)


def test_the_not_floor_warning_and_its_thresholds_are_the_segmentation_s_under_their_old_names():
    # They moved to mvrec.perception.segmentation so that the recogniser warns too (it may not
    # import mvrec.eval); code that catches mvrec.eval.run_sequence.NotFloorWarning still
    # catches the recogniser's, and the thresholds are one pair of values, not two copies.
    from mvrec.eval import run_sequence as rs
    from mvrec.perception import segmentation as seg

    assert rs.NotFloorWarning is seg.NotFloorWarning
    assert (rs.BELOW_FLOOR_DEPTH, rs.BELOW_FLOOR_SHARE) == (seg.BELOW_FLOOR_DEPTH, seg.BELOW_FLOOR_SHARE)
    assert {"NotFloorWarning", "BELOW_FLOOR_DEPTH", "BELOW_FLOOR_SHARE"} <= set(rs.__all__) & set(seg.__all__)


@pytest.mark.parametrize("scenario", ["floor", "floor_multi", "floor_circle"])
@pytest.mark.parametrize("seed", [0, 1])
def test_aspect_database_does_not_warn_on_the_floor_scenarios(scenario, seed):
    # The odometry HMM's own scenes: the plane measured on the first frame is the floor (the
    # camera's true height above z = 0), nothing lies below it, and nothing warns.
    import warnings

    from mvrec.eval.run_sequence import NotFloorWarning, aspect_database
    from mvrec.sim.sequence import SCENARIOS

    first = SCENARIOS[scenario](frames=2, seed=seed, width=320, height=240).simulate().frames[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error", NotFloorWarning)
        _, plane = aspect_database([odometry_models(0)[2]], first)
    assert plane.camera_height == pytest.approx(first.T_world_cam[2, 3], abs=0.01)


def test_read_sequence_takes_a_bop_dataset_s_models_from_elsewhere(tmp_path):
    # A BOP test split unpacked without its models/ (BOP ships them as an archive of their
    # own): models_dir reads them, and the plain scene's obj_id 5 names the box; other layouts
    # ship no models and refuse it.
    import shutil

    from mvrec.data import CameraIntrinsics, Frame, FrameGroundTruth, ObjectGroundTruth, write_bop_dataset
    from mvrec.errors import InputError
    from mvrec.eval.run_sequence import read_sequence
    from mvrec.sim.objects import make_object

    K = CameraIntrinsics(fx=50.0, fy=50.0, cx=15.5, cy=11.5, width=32, height=24)
    box = replace(make_object("box", name="box", rng=0, size=0.1), obj_id=5)
    T_cam_obj = np.eye(4)
    T_cam_obj[2, 3] = 0.5
    frame = Frame(
        t=0.0, observer="r", intrinsics=K, depth=np.ones((24, 32), np.float32), T_world_cam=np.eye(4)
    )
    gt = FrameGroundTruth(objects=(ObjectGroundTruth(instance_id=1, model="box", T_cam_obj=T_cam_obj),))
    root = write_bop_dataset(
        tmp_path / "ds", Sequence(frames=(frame,), ground_truth=(gt,), models=("box",)), [box]
    )
    (root / "dataset_info.json").unlink()
    (root / "test" / "000001" / "scene_mvrec.json").unlink()
    moved = shutil.move(root / "models", tmp_path / "models")
    with pytest.raises(InputError, match=r"models_info\.json: file not found.*as models_dir="):
        read_sequence(root)
    seq, models = read_sequence(root, models_dir=moved)
    assert [(m.name, m.obj_id) for m in models] == [("box", 5)]
    assert [o.model for o in seq.ground_truth[0].objects] == ["box"]
    with pytest.raises(InputError, match="models_dir is a BOP models folder, read for the BOP layout only"):
        read_sequence(root, layout="redwood", models_dir=moved)


def test_first_frames_keeps_the_first_frames_with_their_ground_truth_and_events(floor_run):
    # `mvrec run --max-frames`: a long recording cut to its first frames, the ground truth (and
    # so the score) and the events cut with them; n beyond the length keeps the sequence.
    from mvrec.data import SceneEvent
    from mvrec.errors import InputError
    from mvrec.eval.run_sequence import first_frames

    seq, _ = floor_run
    t = [f.t for f in seq.frames]
    events = (
        SceneEvent(t=t[1], kind="remove", instance_id=1),
        SceneEvent(t=t[3], kind="remove", instance_id=2),
    )
    seq = replace(seq, events=events)
    cut = first_frames(seq, 2)
    assert cut.frames == seq.frames[:2] and cut.ground_truth == seq.ground_truth[:2]
    assert cut.events == events[:1] and cut.models == seq.models
    assert len(list(cut.steps())) == 2
    assert first_frames(seq, len(seq)) is seq and first_frames(seq, 99) is seq
    for bad in (0, -1, 2.0, True, "2"):
        with pytest.raises(InputError, match=r"n must be an integer ≥ 1 \(frames to keep\)"):
            first_frames(seq, bad)


def _blank(frame):
    return replace(frame, depth=np.zeros_like(frame.depth))


def test_a_blank_first_frame_does_not_stop_the_vfh_pipelines(floor_run):
    # A dropped first depth frame: the floor is measured on the first frame with depth (it was
    # measured on frame 0 and failed), the blank step reports nothing, and the run goes on.
    from mvrec.errors import NoDepthWarning

    seq, models = floor_run
    frames = (_blank(seq.frames[0]), *seq.frames[1:])
    with pytest.warns(NoDepthWarning, match="frame 0"):
        r = run_sequence(replace(seq, frames=frames), models, pipelines=("odometry_hmm",))
    steps = r["runs"]["odometry_hmm"]["steps"]
    assert len(steps) == len(seq.frames) and steps[0]["objects"] == []
    assert sum(st["tp"] for st in steps[1:]) > 0


@pytest.mark.parametrize("pipeline", ["odometry_hmm", "featint"])
def test_a_sequence_without_any_depth_is_an_error_not_an_empty_result(floor_run, pipeline):
    # One blank frame is a dropout (a warning); every frame blank is a unit or scale mistake,
    # refused before any database is built (it returned empty steps, or blamed the floor).
    from mvrec.errors import InputError

    seq, models = floor_run
    blank = replace(seq, frames=tuple(_blank(f) for f in seq.frames))
    with pytest.raises(InputError, match=rf"{pipeline}: none of the 5 frames had a depth pixel.*scale"):
        run_sequence(blank, models, pipelines=(pipeline,))


def test_a_sequence_wholly_beyond_the_range_is_an_error_after_the_run(floor_run):
    # Depth everywhere, all of it beyond featint's 2.5 m: each frame is skipped with a warning,
    # and the run ends in the scale error naming the range's parameter.
    from mvrec.errors import InputError, NoDepthWarning

    seq, models = floor_run
    far = replace(seq, frames=tuple(replace(f, depth=np.full_like(f.depth, 9.0)) for f in seq.frames))
    with pytest.warns(NoDepthWarning), pytest.raises(InputError, match=r"none of the 5 frames.*max_depth"):
        run_sequence(far, models, pipelines=("featint",))


@pytest.mark.parametrize("name", ["max_dt", "max_gap", "depth_per_m"])
def test_read_sequence_refuses_a_tum_only_option_for_another_layout(tmp_path, name):
    from mvrec.errors import InputError
    from mvrec.eval.run_sequence import read_sequence

    with pytest.raises(InputError, match=rf"{name} is .*TUM.*; this is a redwood sequence") as e:
        read_sequence(tmp_path, layout="redwood", **{name: 1000.0})
    assert e.value.source == name


def test_each_observer_of_a_vfh_run_gets_its_own_floor():
    # run_sequence gave every observer the floor plane measured on the first frame's camera:
    # robot2 of the floor scenario stands 1.1 m high (robot1's camera 0.7 m), so its points all
    # lay under that plane, it cut no cluster and its frames changed nothing.
    from mvrec.sim.sequence import scenario_floor

    scenario = scenario_floor(frames=3, seed=0, width=320, height=240)
    both = scenario.simulate()
    keep = [i for i, f in enumerate(both.frames) if f.observer == "robot1"]
    alone = replace(
        both,
        frames=tuple(both.frames[i] for i in keep),
        ground_truth=tuple(both.ground_truth[i] for i in keep),
    )
    models = [m for m in scenario.world.models if m.name in scenario.world.database]

    def objects(seq):
        steps = run_sequence(seq, models, pipelines=("odometry_hmm",))["runs"]["odometry_hmm"]["steps"]
        return [(o["model"], o["track_id"], round(o["confidence"], 6)) for st in steps for o in st["objects"]]

    assert {f.observer for f in both.frames} == {"robot1", "robot2"}
    assert objects(both) != objects(alone)  # robot2's views are evidence


def test_a_vfh_aspect_is_scored_as_the_scoring_camera_sees_it():
    # A track last updated by robot2 reports robot2's aspect (its camera's azimuth in the
    # object's frame); a step is scored in robot1's camera, so that aspect was compared with
    # robot1's true one. It is now turned by the two cameras' bearings around the estimate.
    from mvrec.data import ObjectEstimate
    from mvrec.eval.odometry import true_aspect
    from mvrec.eval.run_sequence import _aspect_seen_from
    from mvrec.geometry import CameraIntrinsics
    from mvrec.sim.trajectory import look_at

    T_obj = yaw_transform(0.7, (1.0, 2.0, 0.0))
    K = CameraIntrinsics.default(32, 24)
    cams = {
        "robot1": look_at([3.0, 2.5, 0.7], [1.0, 2.0, 0.3]),
        "robot2": look_at([0.5, 4.0, 1.1], [1.0, 2.0, 0.3]),
    }
    frames = [
        Frame(t=0.0, observer=name, intrinsics=K, depth=np.ones((24, 32), np.float32), T_world_cam=T)
        for name, T in cams.items()
    ]
    a2 = true_aspect(T_obj, cams["robot2"])
    o = ObjectEstimate(
        model="m",
        track_id=1,
        confidence=1.0,
        T_world_obj=T_obj,
        aspect_angle=a2,
        observers=("robot1", "robot2"),
    )
    got = _aspect_seen_from(o, frames, frames[0])
    assert math.remainder(got - true_aspect(T_obj, cams["robot1"]), 2 * math.pi) == pytest.approx(
        0.0, abs=1e-9
    )
    # seen last by the scoring observer itself, or without an aspect: unchanged
    assert _aspect_seen_from(replace(o, observers=("robot2", "robot1")), frames, frames[0]) == pytest.approx(
        a2
    )
    assert _aspect_seen_from(replace(o, aspect_angle=None), frames, frames[0]) is None


class _Oracle:
    """A recogniser of one's own: it reports the true database objects that the frames of the
    given observers show (≥ 5 % visible), posed in the frames' pose frame."""

    def __init__(self, sequence, observers=None):
        self._truth = {id(f): gt for f, gt in zip(sequence.frames, sequence.ground_truth, strict=True)}
        self._observers = observers

    def reset(self):
        pass

    def step(self, frames):
        from mvrec.data import ObjectEstimate, SceneEstimate
        from mvrec.pipelines.featint import camera_pose_of

        found = {}
        for f in frames:
            if self._observers is not None and f.observer not in self._observers:
                continue
            for g in self._truth[id(f)].objects:
                if g.in_database and g.visible_fraction >= 0.05 and g.instance_id not in found:
                    found[g.instance_id] = ObjectEstimate(
                        model=g.model,
                        track_id=g.instance_id,
                        confidence=1.0,
                        T_world_obj=camera_pose_of(f) @ g.T_cam_obj,
                        observers=(f.observer,),
                    )
        return SceneEstimate(t=frames[0].t, objects=tuple(found.values()))


class _Blind(_Oracle):
    def step(self, frames):
        from mvrec.data import SceneEstimate

        return SceneEstimate(t=frames[0].t)


def test_a_recognizer_of_one_s_own_is_scored_as_the_pipelines_are(floor_run):
    from mvrec.eval.run_sequence import evaluate_recognizer

    seq, models = floor_run
    steps = len(list(seq.steps()))
    calls = []
    run = evaluate_recognizer(_Oracle(seq), seq, models, progress=lambda d, n: calls.append((d, n)))
    s = run["score"]
    assert s["tp"] > 0 and s["fp"] == 0 and s["fn"] == 0
    assert s["precision"] == s["recall"] == s["pose_recall"] == 1.0
    assert len(run["steps"]) == steps and calls[-1] == (steps, steps)
    assert run["steps"][0]["objects"][0].keys() == {"model", "track_id", "pose", "confidence"}
    blind = evaluate_recognizer(_Blind(seq), seq, models)["score"]
    assert blind["tp"] == 0 and blind["fn"] == s["tp"] and blind["recall"] == 0.0
    aspect = evaluate_recognizer(_Oracle(seq), seq, models, scoring="aspect")["score"]
    assert aspect["tp"] == s["tp"] and aspect["fp"] == 0 and "orientation_recall" in aspect


def test_a_team_s_step_counts_what_any_observer_sees():
    # Two robots: a step is scored in robot1's camera, but an object only robot2 sees is an
    # object the team has to find.  Before, it counted only if robot1 saw it: robot2's finds
    # of it were neither true nor false, and missing it cost nothing.
    from mvrec.eval.run_sequence import evaluate_recognizer
    from mvrec.sim.sequence import scenario_floor

    scenario = scenario_floor(frames=4, seed=0, width=320, height=240)
    seq = scenario.simulate()
    models = [m for m in scenario.world.models if m.name in scenario.world.database]
    gts = dict(zip((id(f) for f in seq.frames), seq.ground_truth, strict=True))

    def visible(frames, observer):
        return {
            g.instance_id
            for f in frames
            if f.observer == observer
            for g in gts[id(f)].objects
            if g.in_database and g.visible_fraction >= 0.05
        }

    only_robot2 = sum(len(visible(fs, "robot2") - visible(fs, "robot1")) for _, fs in seq.steps())
    assert only_robot2 > 0  # the scene has what the test is about
    # scored as the VFH pipelines (origins within 0.5 m): robot1's odometry drifts by up to
    # 0.17 m here, and the step is scored through it
    s = evaluate_recognizer(_Oracle(seq, observers=("robot2",)), seq, models, scoring="aspect")["score"]
    assert s["fp"] == 0
    assert s["tp"] == sum(len(visible(fs, "robot2")) for _, fs in seq.steps())
    team = evaluate_recognizer(_Blind(seq), seq, models, scoring="aspect")["score"]
    assert team["fn"] == sum(len(visible(fs, "robot1") | visible(fs, "robot2")) for _, fs in seq.steps())


def test_evaluate_recognizer_refuses_what_is_not_a_recognizer(floor_run):
    from mvrec.errors import InputError
    from mvrec.eval.run_sequence import evaluate_recognizer

    seq, models = floor_run
    with pytest.raises(
        InputError, match=r"^recognizer: must have step\(frames\) -> SceneEstimate and reset\(\)"
    ):
        evaluate_recognizer(object(), seq, models)
    with pytest.raises(InputError, match=r"^scoring: must be one of \['pose', 'aspect'\]; got 'iou'"):
        evaluate_recognizer(_Oracle(seq), seq, models, scoring="iou")
    with pytest.raises(InputError, match=r"^models: no models"):
        evaluate_recognizer(_Oracle(seq), seq, [])


@pytest.fixture(scope="module")
def two_robot_bop(tmp_path_factory):
    """A BOP folder of two observers (scenario floor: robot1, robot2), 2 frames each, 320×240."""
    from mvrec.sim.sequence import run_simulate

    root = tmp_path_factory.mktemp("bop_ids") / "floor"
    return run_simulate("floor", frames=2, seed=0, out=root, width=320, height=240)


def test_bop_image_ids_are_the_files_each_frame_was_read_from(two_robot_bop):
    # read_bop_dataset merges the scenes in time order and keeps no BOP ids; bop_image_ids finds
    # each frame's (scene_id, im_id) from the files, whatever the frames' order: each frame's
    # depth is that of the PNG the ids name.
    from mvrec.data import read_bop_dataset
    from mvrec.data.bop import bop_image_ids, read_depth_png
    from mvrec.errors import InputError
    from mvrec.eval.run_sequence import first_frames

    seq, _ = read_bop_dataset(two_robot_bop)
    assert seq.observers == ("robot1", "robot2")
    ids = bop_image_ids(two_robot_bop, seq.frames)
    assert sorted(ids) == [(1, 0), (1, 1), (2, 0), (2, 1)]
    for f, (scene, im) in zip(seq.frames, ids, strict=True):
        folder = two_robot_bop / "test" / f"{scene:06d}"
        scale = json.loads((folder / "scene_camera.json").read_text())[str(im)]["depth_scale"]
        np.testing.assert_array_equal(
            read_depth_png(folder / "depth" / f"{im:06d}.png", depth_scale_mm=scale), f.depth
        )
    assert bop_image_ids(two_robot_bop, first_frames(seq, 3).frames) == ids[:3]
    assert bop_image_ids(two_robot_bop, seq.frames[::-1]) == ids[::-1]
    stranger = replace(seq.frames[0], t=99.0)
    with pytest.raises(
        InputError, match=r"frames\[0\] \(observer 'robot1', t=99 s, index 0\) is no image of the split"
    ):
        bop_image_ids(two_robot_bop, [stranger])


def test_bop_obj_ids_and_database_are_the_readers(two_robot_bop):
    from mvrec.data import read_bop_dataset
    from mvrec.data.bop import read_bop_database, read_bop_models, read_bop_obj_ids

    assert read_bop_obj_ids(two_robot_bop / "models") == {
        m.name: m.obj_id for m in read_bop_models(two_robot_bop / "models")
    }
    seq, _ = read_bop_dataset(two_robot_bop)
    assert read_bop_database(two_robot_bop) == seq.models and seq.models


class _Fixed:
    """Reports, at every step, one database object at its true pose in the step's first camera."""

    def __init__(self, seq):
        self.truth = dict(zip((id(f) for f in seq.frames), seq.ground_truth, strict=True))
        self.reported = []

    def reset(self):
        pass

    def step(self, frames):
        from mvrec.data import ObjectEstimate, SceneEstimate
        from mvrec.pipelines.featint import camera_pose_of

        first = frames[0]
        g = next(g for g in self.truth[id(first)].objects if g.in_database)
        T_world_obj = camera_pose_of(first) @ g.T_cam_obj
        self.reported.append((first, g))
        o = ObjectEstimate(track_id=1, model=g.model, confidence=0.7, T_world_obj=T_world_obj)
        return SceneEstimate(t=first.t, objects=(o,))


def _stub_featint(monkeypatch, seq, models):
    """build_database and make_recognizer of the featint family replaced by :class:`_Fixed`."""
    from types import SimpleNamespace

    import mvrec.pipelines.featint as featint

    made = []
    db = SimpleNamespace(names=tuple(m.name for m in models), summary=SimpleNamespace(no_keypoints=()))
    monkeypatch.setattr(featint, "build_database", lambda *_, **__: db)

    def make(name, database, **_):
        made.append(_Fixed(seq))
        return made[-1]

    monkeypatch.setattr(featint, "make_recognizer", make)
    return made


def test_run_sequence_writes_each_observer_s_image_its_step_s_estimates(two_robot_bop, tmp_path, monkeypatch):
    # A step of two observers: each image gets the step's estimates in its own camera (the
    # first observer's, where the estimate is the true pose, holds that pose), with the step's
    # time; only the pipelines named get a file.
    from mvrec.data.bop import read_bop19_csv
    from mvrec.eval.run_sequence import bop19_output, read_sequence
    from mvrec.pipelines.featint import camera_pose_of

    seq, models = read_sequence(two_robot_bop)
    made = _stub_featint(monkeypatch, seq, models)
    out = tmp_path / "featint_floor-test.csv"
    bop = bop19_output(two_robot_bop, seq, {"featint": out})
    result = run_sequence(seq, models, pipelines=("featint", "single_view"), bop_csv=bop)
    assert list(tmp_path.iterdir()) == [out]
    rows = read_bop19_csv(out)
    ids = dict(zip((id(f) for f in seq.frames), bop.image_ids, strict=True))
    steps = list(seq.steps())
    assert len(rows) == len(seq.frames) == 2 * len(steps)
    for k, (_, frames) in enumerate(steps):
        first, g = made[0].reported[k]
        assert first is frames[0]
        pose = np.array(result["runs"]["featint"]["steps"][k]["objects"][0]["pose"])
        mine = rows[2 * k : 2 * k + 2]
        assert [(r.scene_id, r.im_id) for r in mine] == [ids[id(f)] for f in frames]
        assert {r.obj_id for r in mine} == {bop.obj_ids[g.model]} and {r.score for r in mine} == {0.7}
        assert mine[0].time == mine[1].time > 0
        np.testing.assert_allclose(mine[0].T_cam_obj, g.T_cam_obj, atol=1e-9)
        np.testing.assert_allclose(
            mine[1].T_cam_obj, np.linalg.inv(camera_pose_of(frames[1])) @ pose, atol=1e-9
        )
    assert not np.allclose(rows[0].T_cam_obj, rows[1].T_cam_obj)  # two cameras


def test_run_sequence_checks_its_bop_output_before_any_work(two_robot_bop, tmp_path, monkeypatch):
    import mvrec.pipelines.featint as featint
    from mvrec.errors import InputError
    from mvrec.eval.run_sequence import Bop19Output, bop19_output, read_sequence

    seq, models = read_sequence(two_robot_bop)

    def no_work(*_, **__):
        raise AssertionError("the database was built before the BOP output was checked")

    monkeypatch.setattr(featint, "build_database", no_work)
    good = bop19_output(two_robot_bop, seq, {"featint": tmp_path / "a.csv"})
    cases = [
        (
            replace(good, paths={"odometry_hmm": tmp_path / "a.csv"}),
            r"names pipelines the run does not run \(odometry_hmm\)",
        ),
        (replace(good, image_ids=good.image_ids[:1]), r"has 1 image ids for the 4 frames"),
        (replace(good, obj_ids={}), r"models .* have no BOP obj_id"),
    ]
    for bop, message in cases:
        assert isinstance(bop, Bop19Output)
        with pytest.raises(InputError, match=r"^bop_csv: " + message):
            run_sequence(seq, models, bop_csv=bop)
    assert not list(tmp_path.iterdir())


def test_pose_recall_threshold_is_v4r_s():
    # POSE_ROT_DEG restated V4R_ROT_DEG (30.0 written twice), free to drift from the threshold
    # its docstring names; it is now that very constant, so a change to one is a change to both.
    import importlib

    from mvrec.eval.featint import V4R_ROT_DEG

    rs = importlib.import_module("mvrec.eval.run_sequence")

    assert rs.POSE_ROT_DEG == 30.0
    assert rs.POSE_ROT_DEG is V4R_ROT_DEG
