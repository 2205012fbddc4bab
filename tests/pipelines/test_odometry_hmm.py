"""The odometry HMM recogniser end to end on small simulated runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mvrec.data import Frame, Recognizer
from mvrec.errors import ConfigError, InputError
from mvrec.geometry import CameraIntrinsics
from mvrec.perception.segmentation import SegmentationConfig
from mvrec.pipelines.odometry_hmm import OdometryHmmConfig, OdometryHmmRecognizer, SingleViewVfhRecognizer
from mvrec.pipelines.vfh_aspects import AspectDatabase, aspects_from_clouds, learn_aspects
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


def _run(rec, seq):
    rec.reset()
    return [rec.step(frames) for _, frames in seq.steps()]


def test_database_layout(database):
    assert isinstance(database, AspectDatabase)
    assert database.names == NAMES and len(database) == 24
    assert database.descriptors.shape == (24, 308)
    assert np.allclose(database.angle_of[:8], 2 * np.pi * np.arange(8) / 8)
    assert np.allclose(database.descriptors.sum(axis=1), 500.0)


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
    with pytest.raises(InputError, match="database must be an AspectDatabase"):
        OdometryHmmRecognizer(object())  # type: ignore[arg-type]


def test_aspects_from_user_clouds(rng):
    pts = rng.normal(size=(200, 3)) * 0.1 + (0, 0, 1.5)
    nrm = np.tile([0.0, 0.0, -1.0], (200, 1))
    db = aspects_from_clouds([("mug", 0.0, pts, nrm), ("mug", math.pi, pts, nrm), ("box", 0.0, pts, nrm)])
    assert db.names == ("mug", "box") and db.view_of.tolist() == [0, 1, 0]
