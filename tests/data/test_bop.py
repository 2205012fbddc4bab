"""Tests of mvrec.data.bop: BOP models, scenes, datasets and BOP19 CSV; round trips and bad input."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from mvrec.data.bop import (
    BopResult,
    bop_obj_ids,
    read_bop19_csv,
    read_bop_dataset,
    read_bop_models,
    read_bop_scene,
    write_bop19_csv,
    write_bop_dataset,
    write_bop_models,
    write_bop_scene,
)
from mvrec.data.frame import Frame, FrameGroundTruth, ObjectGroundTruth, SceneEvent, Sequence
from mvrec.data.images import write_rgb
from mvrec.data.model import ContinuousSymmetry, ObjectModel
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, TriangleMesh, transform_from_rotvec

H, W = 48, 64
K = CameraIntrinsics(fx=60.0, fy=61.0, cx=31.5, cy=23.25, width=W, height=H)
SCALE = 0.1


def _box(size, parts=False):
    sx, sy, sz = (s / 2 for s in size)
    v = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
    f = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
            [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],
        ]
    )  # fmt: skip
    if not parts:
        return TriangleMesh(vertices=v, triangles=f)
    tp = np.array([0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1])
    return TriangleMesh(vertices=v, triangles=f, triangle_parts=tp, part_names=("end", "side"))


@pytest.fixture()
def models():
    mug = ObjectModel(
        name="mug",
        mesh=_box((0.08, 0.08, 0.1), parts=True),
        kind="mug",
        symmetries_continuous=(ContinuousSymmetry(axis=(0, 0, 1), offset=(0.0, 0.0, 0.01)),),
        aspects=np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]),
    )
    S = transform_from_rotvec([0, 0, np.pi], [0.0, 0.0, 0.002])
    box = ObjectModel(name="box", mesh=_box((0.2, 0.1, 0.05)), kind="box", symmetries_discrete=(S,), obj_id=7)
    clutter = ObjectModel(name="clutter", mesh=_box((0.05, 0.05, 0.05)), kind="distractor")
    return (mug, box, clutter)


def _frame_and_gt(rng, t, observer, index, T_world_cam):
    rgb = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)
    depth = (rng.integers(3000, 40000, size=(H, W)) * SCALE * 1e-3).astype(np.float32)
    depth[:3] = 0.0
    inst = np.zeros((H, W), dtype=np.int32)
    inst[10:20, 5:25] = 1
    inst[25:40, 30:60] = 4
    inst[0:5, 60:64] = 9
    part = np.zeros((H, W), dtype=np.int32)
    part[10:15, 5:25] = 1 * 1000 + 1
    part[15:20, 5:25] = 1 * 1000 + 2
    T_cam = [
        transform_from_rotvec([0.1 * index, 0.2, -0.3], [0.01, -0.02, 0.6 + 0.01 * index]),
        transform_from_rotvec([0.4, -0.1, 0.05], [-0.1, 0.05, 0.9]),
        transform_from_rotvec([0.0, 0.0, 1.0], [0.2, -0.15, 1.4]),
    ]
    objs = []
    for (iid, model, in_db, vf), T in zip(
        [(1, "mug", True, 0.75), (4, "box", True, 1.0), (9, "clutter", False, 0.1)], T_cam, strict=True
    ):
        objs.append(
            ObjectGroundTruth(
                instance_id=iid,
                model=model,
                T_cam_obj=T,
                T_world_obj=T_world_cam @ T,
                visible_fraction=vf,
                px_count_all=int(np.count_nonzero(inst == iid) / vf),
                px_count_visib=int(np.count_nonzero(inst == iid)),
                bbox_visib=(5, 10, 20, 10) if iid == 1 else (-1, -1, -1, -1),
                in_database=in_db,
            )
        )
    T_odom = transform_from_rotvec([0, 0, 0.01 * index], [0.001 * index, 0, 0]) @ T_world_cam
    frame = Frame(
        t=t,
        observer=observer,
        intrinsics=K,
        rgb=rgb,
        depth=depth,
        T_world_cam=T_world_cam,
        T_odom_cam=T_odom,
        rois=((1, 2, 3, 4),) if index == 1 else (),
        mask=inst * 3 if index == 2 else None,
        index=index,
    )
    gt = FrameGroundTruth(
        objects=tuple(objs), instance_mask=inst, part_mask=part, part_names={"mug": ("end", "side")}
    )
    return frame, gt


@pytest.fixture()
def sequence(rng):
    frames, gts = [], []
    for step in range(3):
        for k, obs in enumerate(("robot_a", "robot_b")):
            T_wc = transform_from_rotvec([0.05 * step, 0.3 * k, 0.1], [0.5 * k, 0.1 * step, 1.2])
            f, g = _frame_and_gt(rng, 0.5 * step, obs, step, T_wc)
            frames.append(f)
            gts.append(g)
    events = (
        SceneEvent(
            t=0.75,
            kind="move",
            instance_id=4,
            model="box",
            T_world_obj=transform_from_rotvec([0, 0, 1], [1, 2, 0]),
        ),
        SceneEvent(t=0.9, kind="remove", instance_id=9, model="clutter"),
    )
    return Sequence(
        frames=tuple(frames), ground_truth=tuple(gts), events=events, models=("mug", "box"), name="demo"
    )


def _assert_T(a, b):
    if a is None or b is None:
        assert a is None and b is None
    else:
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def _assert_sequences_equal(a: Sequence, b: Sequence):
    assert a.name == b.name and a.models == b.models and len(a) == len(b)
    for fa, fb in zip(a.frames, b.frames, strict=True):
        assert (fa.t, fa.observer, fa.index, fa.rois) == (fb.t, fb.observer, fb.index, fb.rois)
        assert fa.intrinsics == fb.intrinsics
        np.testing.assert_array_equal(fa.rgb, fb.rgb)
        assert fb.depth is not None and fb.depth.dtype == np.float32
        assert np.abs(fa.depth - fb.depth).max() <= SCALE / 2 * 1e-3 + 1e-7
        _assert_T(fa.T_world_cam, fb.T_world_cam)
        _assert_T(fa.T_odom_cam, fb.T_odom_cam)
        assert (fa.mask is None) == (fb.mask is None)
        if fa.mask is not None:
            np.testing.assert_array_equal(fa.mask, fb.mask)
    assert (a.ground_truth is None) == (b.ground_truth is None)
    for ga, gb in zip(a.ground_truth or (), b.ground_truth or (), strict=True):
        np.testing.assert_array_equal(ga.instance_mask, gb.instance_mask)
        np.testing.assert_array_equal(ga.part_mask, gb.part_mask)
        assert dict(ga.part_names) == dict(gb.part_names)
        for oa, ob in zip(ga.objects, gb.objects, strict=True):
            assert (oa.instance_id, oa.model, oa.in_database) == (ob.instance_id, ob.model, ob.in_database)
            assert (oa.visible_fraction, oa.px_count_all, oa.px_count_visib, oa.bbox_visib) == (
                ob.visible_fraction,
                ob.px_count_all,
                ob.px_count_visib,
                ob.bbox_visib,
            )
            _assert_T(oa.T_cam_obj, ob.T_cam_obj)
            _assert_T(oa.T_world_obj, ob.T_world_obj)
    assert len(a.events) == len(b.events)
    for ea, eb in zip(a.events, b.events, strict=True):
        assert (ea.t, ea.kind, ea.instance_id, ea.model) == (eb.t, eb.kind, eb.instance_id, eb.model)
        _assert_T(ea.T_world_obj, eb.T_world_obj)


# ------------------------------------------------------------------------------------- models
def test_obj_ids_keep_assigned_and_fill_gaps(models):
    assert bop_obj_ids(models) == {"mug": 1, "box": 7, "clutter": 2}
    with pytest.raises(InputError, match="share obj_id"):
        bop_obj_ids([ObjectModel(name="a", obj_id=3), ObjectModel(name="b", obj_id=3)])


def test_models_info_known_values(tmp_path, models):
    ids = write_bop_models(tmp_path, models)
    info = json.loads((tmp_path / "models_info.json").read_text())
    assert set(info) == {"1", "2", "7"}
    box = info["7"]
    assert box["min_x"] == pytest.approx(-100.0) and box["size_y"] == pytest.approx(100.0)
    assert box["diameter"] == pytest.approx(1000 * np.sqrt(0.2**2 + 0.1**2 + 0.05**2))
    S = np.array(box["symmetries_discrete"][0]).reshape(4, 4)
    np.testing.assert_allclose(S[:3, 3], [0, 0, 2.0], atol=1e-12)  # mm
    np.testing.assert_allclose(S[:3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-12)
    assert info["1"]["symmetries_continuous"] == [{"axis": [0.0, 0.0, 1.0], "offset": [0.0, 0.0, 10.0]}]
    assert "symmetries_discrete" not in info["1"]
    assert ids == {"mug": 1, "box": 7, "clutter": 2}
    assert (tmp_path / "obj_000007.ply").exists()


def test_models_info_with_a_byte_order_mark(tmp_path, models):
    # a models_info.json edited in a Windows editor starts with a BOM; json.loads refused it
    write_bop_models(tmp_path, models)
    info = tmp_path / "models_info.json"
    info.write_bytes(b"\xef\xbb\xbf" + info.read_bytes())
    assert [m.obj_id for m in read_bop_models(tmp_path)] == [1, 2, 7]


def test_models_round_trip(tmp_path, models):
    write_bop_models(tmp_path, models)
    back = {m.name: m for m in read_bop_models(tmp_path)}
    assert [m.obj_id for m in read_bop_models(tmp_path)] == [1, 2, 7]
    for m in models:
        b = back[m.name]
        assert b.kind == m.kind
        np.testing.assert_allclose(b.mesh.vertices, m.mesh.vertices, atol=1e-15)
        np.testing.assert_array_equal(b.mesh.triangles, m.mesh.triangles)
        assert b.part_names == m.part_names
        if m.mesh.triangle_parts is not None:
            np.testing.assert_array_equal(b.mesh.triangle_parts, m.mesh.triangle_parts)
        assert len(b.symmetries_discrete) == len(m.symmetries_discrete)
        for sa, sb in zip(m.symmetries_discrete, b.symmetries_discrete, strict=True):
            np.testing.assert_allclose(sa, sb, atol=1e-15)
        assert [s.offset for s in b.symmetries_continuous] == [s.offset for s in m.symmetries_continuous]
        if m.aspects is not None:
            np.testing.assert_array_equal(b.aspects, m.aspects)
        assert b.source_files and b.source_files[0].endswith(".ply")


def test_models_without_sidecar_get_bop_names(tmp_path, models):
    write_bop_models(tmp_path, models)
    (tmp_path / "models_mvrec.json").unlink()
    assert [m.name for m in read_bop_models(tmp_path)] == ["obj_000001", "obj_000002", "obj_000007"]


def test_model_without_mesh_is_refused(tmp_path):
    with pytest.raises(InputError, match="no mesh"):
        write_bop_models(tmp_path, [ObjectModel(name="cloud_only")])


def test_missing_ply_names_file(tmp_path, models):
    write_bop_models(tmp_path, models)
    (tmp_path / "obj_000002.ply").unlink()
    with pytest.raises(InputError, match=r"obj_000002\.ply"):
        read_bop_models(tmp_path)


# ------------------------------------------------------------------------------------- scenes
def test_scene_json_known_values(tmp_path, models):
    T_wc = transform_from_rotvec([0, 0, np.pi / 2], [1.0, 2.0, 0.5])
    T_co = transform_from_rotvec([0, 0, 0], [0.1, -0.2, 0.75])
    f = Frame(t=2.5, observer="cam", intrinsics=K, T_world_cam=T_wc, depth=np.full((H, W), 0.8, np.float32))
    g = FrameGroundTruth(
        objects=(ObjectGroundTruth(instance_id=3, model="box", T_cam_obj=T_co, visible_fraction=0.5),)
    )
    write_bop_scene(tmp_path, [f], [g], models=models)
    cam = json.loads((tmp_path / "scene_camera.json").read_text())["0"]
    assert cam["cam_K"] == [60.0, 0.0, 31.5, 0.0, 61.0, 23.25, 0.0, 0.0, 1.0]
    assert cam["depth_scale"] == 0.1
    np.testing.assert_allclose(np.reshape(cam["cam_R_w2c"], (3, 3)), T_wc[:3, :3].T, atol=1e-15)
    np.testing.assert_allclose(cam["cam_t_w2c"], [-2000.0, 1000.0, -500.0], atol=1e-9)  # -Rᵀt in mm
    gt = json.loads((tmp_path / "scene_gt.json").read_text())["0"][0]
    assert gt["obj_id"] == 7
    np.testing.assert_allclose(gt["cam_t_m2c"], [100.0, -200.0, 750.0], atol=1e-12)
    assert gt["cam_R_m2c"] == [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    info = json.loads((tmp_path / "scene_gt_info.json").read_text())["0"][0]
    assert info["visib_fract"] == 0.5 and info["px_count_valid"] == -1
    # bbox_obj: box corners ±0.1, ±0.05 at z ∈ 0.75 ± 0.025 projected with K
    u = 60.0 * np.array([0.0, 0.2]) / 0.725 + 31.5
    assert info["bbox_obj"][0] == int(np.floor(u[0]))
    import cv2

    raw = cv2.imread(str(tmp_path / "depth" / "000000.png"), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and np.all(raw == 8000)  # 0.8 m = 800 mm = 8000 × 0.1 mm


def test_scene_round_trip(tmp_path, sequence, models):
    frames = sequence.observer_frames("robot_a")
    gts = [sequence.ground_truth_of(f) for f in frames]
    write_bop_scene(
        tmp_path / "s",
        frames,
        gts,
        models=models,
        events=sequence.events,
        name="demo",
        database=("mug", "box"),
    )
    assert sorted(p.name for p in (tmp_path / "s" / "mask_visib").iterdir())[:3] == [
        "000000_000000.png",
        "000000_000001.png",
        "000000_000002.png",
    ]
    back = read_bop_scene(tmp_path / "s")
    expected = Sequence(
        frames=frames, ground_truth=gts, events=sequence.events, models=("mug", "box"), name="demo"
    )
    _assert_sequences_equal(expected, back)


def test_dataset_round_trip(tmp_path, sequence, models):
    root = write_bop_dataset(tmp_path / "ds", sequence, models)
    assert (root / "camera.json").exists() and (root / "models" / "models_info.json").exists()
    info = json.loads((root / "dataset_info.json").read_text())
    assert info["observers"] == {"robot_a": 1, "robot_b": 2}
    assert (root / "test" / "000002" / "rgb" / "000002.png").exists()
    back, back_models = read_bop_dataset(root)
    _assert_sequences_equal(sequence, back)
    assert [m.name for m in back_models] == ["mug", "clutter", "box"]


def test_plain_bop_scene_defaults(tmp_path, sequence, models):
    frames = sequence.observer_frames("robot_b")
    gts = [sequence.ground_truth_of(f) for f in frames]
    write_bop_scene(tmp_path / "000005", frames, gts, models=models)
    (tmp_path / "000005" / "scene_mvrec.json").unlink()
    back = read_bop_scene(tmp_path / "000005", models=models)
    assert [f.t for f in back.frames] == [0.0, 1.0, 2.0]
    assert {f.observer for f in back.frames} == {"000005"}
    assert back.frames[0].T_odom_cam is None
    _assert_T(back.frames[1].T_world_cam, frames[1].T_world_cam)
    g = back.ground_truth[0]
    assert [o.instance_id for o in g.objects] == [1, 7, 2]  # obj ids, unique per image
    assert [o.model for o in g.objects] == ["mug", "box", "clutter"]
    _assert_T(g.objects[1].T_world_obj, gts[0].objects[1].T_world_obj)
    assert g.part_mask is None
    np.testing.assert_array_equal(g.instance_mask > 0, gts[0].instance_mask > 0)
    unnamed = read_bop_scene(tmp_path / "000005")
    assert unnamed.ground_truth[0].objects[0].model == "obj_000001"


def test_scene_without_ground_truth(tmp_path, sequence):
    frames = sequence.observer_frames("robot_a")
    write_bop_scene(tmp_path, frames)
    assert not (tmp_path / "scene_gt.json").exists()
    assert read_bop_scene(tmp_path).ground_truth is None


def test_repeated_obj_id_gets_distinct_instance_ids(tmp_path):
    T = transform_from_rotvec([0, 0, 0], [0, 0, 1])
    objs = tuple(ObjectGroundTruth(instance_id=i, model="box", T_cam_obj=T) for i in (5, 6))
    write_bop_scene(
        tmp_path,
        [Frame(t=0, observer="c", intrinsics=K)],
        [FrameGroundTruth(objects=objs)],
        obj_ids={"box": 3},
    )
    (tmp_path / "scene_mvrec.json").unlink()
    back = read_bop_scene(tmp_path, image_size=(H, W))
    assert [o.instance_id for o in back.ground_truth[0].objects] == [3001, 3002]


def test_writer_refuses_unknown_model_and_stray_mask_ids(tmp_path, sequence):
    f = sequence.frames[0]
    g = sequence.ground_truth[0]
    with pytest.raises(InputError, match="no BOP obj_id"):
        write_bop_scene(tmp_path / "a", [f], [g], obj_ids={"mug": 1})
    bad = FrameGroundTruth(objects=g.objects[:1], instance_mask=g.instance_mask)
    with pytest.raises(InputError, match=r"instance ids \[4, 9\]"):
        write_bop_scene(tmp_path / "b", [f], [bad], obj_ids={"mug": 1})
    # ground truth given beside the frames (no Sequence checked it): a mask of another size
    small = FrameGroundTruth(objects=g.objects, instance_mask=g.instance_mask[:-2])
    with pytest.raises(InputError, match=r"ground_truth\[0\]\.instance_mask has shape .* but frames\[0\]"):
        write_bop_scene(tmp_path / "c", [f], [small], obj_ids={"mug": 1})


def test_writer_refuses_depth_beyond_range(tmp_path):
    f = Frame(t=0, observer="c", intrinsics=K, depth=np.full((H, W), 7.0, np.float32))
    with pytest.raises(InputError, match=r"000000\.png.*depth_scale_mm"):
        write_bop_scene(tmp_path, [f])
    write_bop_scene(tmp_path, [f], depth_scale_mm=1.0)
    assert read_bop_scene(tmp_path).frames[0].depth.max() == pytest.approx(7.0)


# ------------------------------------------------------------------------------------- bad input
@pytest.fixture()
def scene(tmp_path, sequence, models):
    frames = sequence.observer_frames("robot_a")
    gts = [sequence.ground_truth_of(f) for f in frames]
    return write_bop_scene(tmp_path / "scene", frames, gts, models=models)


def _edit_json(path, fn):
    data = json.loads(path.read_text())
    fn(data)
    path.write_text(json.dumps(data))


def test_missing_rgb_names_file(scene):
    (scene / "rgb" / "000001.png").unlink()
    with pytest.raises(InputError, match=r"rgb/000001\.png.*not found"):
        read_bop_scene(scene)


def test_missing_rgb_plain_bop(scene):
    (scene / "scene_mvrec.json").unlink()
    (scene / "rgb" / "000002.png").unlink()
    with pytest.raises(InputError, match=r"rgb/000002\.png.*scene_camera\.json"):
        read_bop_scene(scene)


def test_missing_scene_gt(scene):
    (scene / "scene_gt.json").unlink()
    with pytest.raises(InputError, match=r"scene_gt\.json.*not found.*with_ground_truth=False"):
        read_bop_scene(scene)
    assert read_bop_scene(scene, with_ground_truth=False).ground_truth is None


def test_missing_mask_names_file(scene):
    (scene / "mask_visib" / "000001_000002.png").unlink()
    with pytest.raises(InputError, match=r"000001_000002\.png"):
        read_bop_scene(scene)


def test_wrong_image_size(scene, rng):
    write_rgb(scene / "rgb" / "000001.png", rng.integers(0, 256, size=(40, 64, 3), dtype=np.uint8))
    with pytest.raises(InputError, match=r"000001\.png.*64×40.*64×48"):
        read_bop_scene(scene)


def test_truncated_depth(scene):
    p = scene / "depth" / "000000.png"
    p.write_bytes(p.read_bytes()[:100])
    with pytest.raises(InputError, match=r"depth/000000\.png.*truncated"):
        read_bop_scene(scene)


def test_nan_in_json(scene):
    p = scene / "scene_gt.json"
    p.write_text(p.read_text().replace('"cam_t_m2c": [', '"cam_t_m2c": [NaN, ', 1))
    with pytest.raises(InputError, match=r"scene_gt\.json.*NaN"):
        read_bop_scene(scene)


def test_an_image_listed_twice_in_a_json_file_is_refused(scene):
    # json.loads keeps the last of two equal keys, so the first image 0's poses were dropped
    p = scene / "scene_gt.json"
    items = list(json.loads(p.read_text()).items())
    p.write_text("{" + ", ".join(f"{json.dumps(k)}: {json.dumps(v)}" for k, v in [*items, items[0]]) + "}")
    with pytest.raises(InputError, match=rf"scene_gt\.json.*the key '{items[0][0]}' twice"):
        read_bop_scene(scene)


def test_malformed_json(scene):
    p = scene / "scene_camera.json"
    p.write_text(p.read_text()[:-10])
    with pytest.raises(InputError, match=r"scene_camera\.json.*malformed JSON at line"):
        read_bop_scene(scene)


@pytest.mark.parametrize(
    ("file", "key", "value", "match"),
    [
        ("scene_camera.json", "cam_K", [1.0] * 8, "image 1: cam_K must have 9 values; got 8"),
        ("scene_camera.json", "cam_t_w2c", [1.0, 2.0], "cam_t_w2c must have 3 values"),
        ("scene_camera.json", "cam_R_w2c", [2.0] * 9, "cam_R_w2c is not a rotation"),
        ("scene_gt.json", "cam_R_m2c", [1.0] * 10, "entry 0: cam_R_m2c must have 9 values"),
        ("scene_gt.json", "cam_t_m2c", "far", "cam_t_m2c must be a list of 3 numbers"),
        ("scene_gt.json", "obj_id", 1.5, "obj_id must be an integer"),
        ("scene_gt_info.json", "visib_fract", 1.5, r"visib_fract must lie in \[0, 1\]"),
    ],
)
def test_bad_values_name_file_and_image(scene, file, key, value, match):
    def edit(data):
        entry = data["1"]
        (entry[0] if isinstance(entry, list) else entry)[key] = value

    _edit_json(scene / file, edit)
    with pytest.raises(InputError, match=match) as info:
        read_bop_scene(scene)
    assert file in str(info.value)


def test_image_missing_from_scene_gt(scene):
    _edit_json(scene / "scene_gt.json", lambda d: d.pop("2"))
    with pytest.raises(InputError, match=r"scene_gt\.json: image 2: listed in scene_camera\.json"):
        read_bop_scene(scene)


def test_extension_out_of_step(scene):
    _edit_json(scene / "scene_camera.json", lambda d: d.pop("2"))
    with pytest.raises(InputError, match=r"scene_mvrec\.json.*missing here: \[\].*\[2\]"):
        read_bop_scene(scene)


def test_missing_scene_folder_and_split(tmp_path):
    with pytest.raises(InputError, match="scene folder not found"):
        read_bop_scene(tmp_path / "nothing")
    with pytest.raises(InputError, match="not a BOP dataset folder: it has neither models/ nor test/"):
        read_bop_dataset(tmp_path)
    with pytest.raises(InputError, match="nothing: does not exist; expected a BOP dataset folder"):
        read_bop_dataset(tmp_path / "nothing")
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(InputError, match="a_file: is a file; expected a BOP dataset folder"):
        read_bop_dataset(tmp_path / "a_file")
    (tmp_path / "test").mkdir()  # a split but no models: the models folder is named
    with pytest.raises(InputError, match=r"models_info\.json"):
        read_bop_dataset(tmp_path)


def test_dataset_with_its_models_elsewhere(tmp_path, sequence, models):
    # BOP ships a dataset's test split and its models as archives of their own
    # (ycbv_test_bop19.zip, ycbv_models.zip), which may be unpacked apart: models_dir names the
    # models folder of a dataset without models/, and the scenes read as with models/ in place.
    root = write_bop_dataset(tmp_path / "ds", sequence, models)
    moved = shutil.move(root / "models", tmp_path / "ds_models")
    with pytest.raises(
        InputError,
        match=r"ds/models/models_info\.json: file not found.*pass the BOP models folder.*as models_dir=",
    ):
        read_bop_dataset(root)
    back, back_models = read_bop_dataset(root, models_dir=moved)
    _assert_sequences_equal(sequence, back)
    assert [(m.name, m.obj_id) for m in back_models] == [("mug", 1), ("clutter", 2), ("box", 7)]
    with pytest.raises(InputError, match=r"nowhere/models_info\.json: file not found"):
        read_bop_dataset(root, models_dir=tmp_path / "nowhere")
    # Plain BOP scenes name their objects by obj_id only (mug 1, clutter 2, box 7): the models
    # read from models_dir name them, by obj_id and not by place.
    (root / "dataset_info.json").unlink()
    for ext in root.glob("test/*/scene_mvrec.json"):
        ext.unlink()
    plain, _ = read_bop_dataset(root, models_dir=moved)
    assert len(plain.frames) == 6 and set(plain.models) == {"mug", "box", "clutter"}
    for gt in plain.ground_truth:
        assert [o.model for o in gt.objects] == ["mug", "box", "clutter"]
    (moved / "models_mvrec.json").unlink()  # BOP's own models: named obj_000001 …
    bare, bare_models = read_bop_dataset(root, models_dir=moved)
    assert [m.name for m in bare_models] == ["obj_000001", "obj_000002", "obj_000007"]
    for gt in bare.ground_truth:
        assert [o.model for o in gt.objects] == ["obj_000001", "obj_000007", "obj_000002"]


def test_dataset_missing_listed_scene(tmp_path, sequence, models):
    root = write_bop_dataset(tmp_path / "ds", sequence, models)
    shutil.rmtree(root / "test" / "000002")
    with pytest.raises(InputError, match=r"000002.*not found"):
        read_bop_dataset(root)


# ------------------------------------------------------------------------------------- CSV
def _rows():
    T1 = transform_from_rotvec([0.1, 0.2, 0.3], [0.01, -0.02, 0.5])
    T2 = transform_from_rotvec([0.0, 0.0, -1.0], [0.1, 0.0, 1.0])
    return [
        BopResult(scene_id=1, im_id=0, obj_id=7, score=0.9, T_cam_obj=T1, time=0.25),
        BopResult(scene_id=1, im_id=0, obj_id=1, score=0.5, T_cam_obj=T2, time=0.25),
        BopResult(scene_id=2, im_id=3, obj_id=1, score=0.1, T_cam_obj=T2),
    ]


def test_bop19_csv_round_trip_and_format(tmp_path):
    p = tmp_path / "mvrec_demo-test.csv"
    write_bop19_csv(p, _rows())
    lines = p.read_text().splitlines()
    assert lines[0] == "scene_id,im_id,obj_id,score,R,t,time"
    cells = lines[2].split(",")
    assert cells[:4] == ["1", "0", "1", "0.5"] and cells[6] == "0.25"
    assert len(cells[4].split()) == 9
    assert [float(x) for x in cells[5].split()] == pytest.approx([100.0, 0.0, 1000.0])
    assert lines[3].endswith(",-1.0")
    back = read_bop19_csv(p)
    for a, b in zip(_rows(), back, strict=True):
        assert (a.scene_id, a.im_id, a.obj_id, a.score, a.time) == (
            b.scene_id,
            b.im_id,
            b.obj_id,
            b.score,
            b.time,
        )
        np.testing.assert_allclose(a.T_cam_obj, b.T_cam_obj, atol=1e-15)


def test_bop19_inconsistent_times(tmp_path):
    rows = _rows()
    rows[1] = BopResult(scene_id=1, im_id=0, obj_id=1, score=0.5, T_cam_obj=np.eye(4), time=0.3)
    with pytest.raises(InputError, match="one time per image"):
        write_bop19_csv(tmp_path / "x.csv", rows)


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("1,0,7,0.9,1 0 0 0 1 0 0 0 1,1 2 3", "expected 7 comma-separated columns; got 6"),
        ("1,0,7,0.9,1 0 0 0 1 0 0 0,1 2 3,-1", "R must have 9"),
        ("1,0,7,0.9,1 0 0 0 1 0 0 0 1,1 2,-1", "t must have 3"),
        ("1,0,7,high,1 0 0 0 1 0 0 0 1,1 2 3,-1", "not a number"),
        ("1,0,7,0.9,1 0 0 0 1 0 0 0 1,1 nan 3,-1", "finite"),
    ],
)
def test_bop19_bad_rows_name_file_and_line(tmp_path, line, match):
    p = tmp_path / "bad_results.csv"
    p.write_text("scene_id,im_id,obj_id,score,R,t,time\n1,0,1,0.5,1 0 0 0 1 0 0 0 1,0 0 0,-1\n" + line + "\n")
    with pytest.raises(InputError, match=rf"bad_results\.csv: line 3: .*{match}"):
        read_bop19_csv(p)


def test_bop19_result_in_millimetres_is_refused_as_ground_truth_is():
    # A ground-truth T_cam_obj beyond 100 m is refused as millimetres; a BopResult took one
    # (t in mm, as the file holds it, passed as metres), and write_bop19_csv multiplied it by
    # 1000 again: an estimate of a mug at 0.8 m went to the file as 800,000 mm.
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.0, 800.0)
    with pytest.raises(
        InputError,
        match=r"^T_cam_obj translation is 800 m from the camera, beyond the 100 m of any RGB-D sensor's range, "
        r"which looks like millimetres: divide its translation by 1000 \(T\[:3, 3\] /= 1000\)$",
    ):
        BopResult(scene_id=1, im_id=0, obj_id=7, score=0.9, T_cam_obj=T)
    T[2, 3] = 99.0  # farther than any RGB-D sensor sees, but still metres
    assert BopResult(scene_id=1, im_id=0, obj_id=7, score=0.9, T_cam_obj=T).T_cam_obj[2, 3] == 99.0


def test_bop19_row_too_far_is_refused_naming_file_line_and_t(tmp_path):
    p = tmp_path / "far_results.csv"
    p.write_text(
        "scene_id,im_id,obj_id,score,R,t,time\n1,0,1,0.5,1 0 0 0 1 0 0 0 1,0 0 800,-1\n"
        "1,0,2,0.5,1 0 0 0 1 0 0 0 1,0 0 800000,-1\n"
    )
    with pytest.raises(
        InputError,
        match=r"far_results\.csv: line 3: T_cam_obj translation is 800 m from the camera, beyond the 100 m .*"
        r"BOP19's t is in millimetres, and this row's is \[0\.0, 0\.0, 800000\.0\]",
    ):
        read_bop19_csv(p)


def test_bop19_bad_header(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("scene_id,im_id,obj_id,score,R,t\n")
    with pytest.raises(InputError, match=r"r\.csv: line 1 must be the header"):
        read_bop19_csv(p)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("aspects", ["x"], "aspects must be a list of 3-vectors"),
        ("aspects", [[1, 2], [3]], "aspects must be a list of 3-vectors"),
        ("triangle_parts", ["x"] * 12, "triangle_parts must be a list of whole numbers"),
        ("triangle_parts", [0.5] * 12, "triangle_parts must be a list of whole numbers"),
    ],
)
def test_bad_sidecar_values_name_the_file(tmp_path, models, field, value, match):
    # A malformed models_mvrec.json was a raw ValueError from NumPy naming no file, and
    # fractional part labels were truncated to whole ones without a word.
    write_bop_models(tmp_path, models)

    def edit(d):
        d["models"]["1"][field] = value

    _edit_json(tmp_path / "models_mvrec.json", edit)
    with pytest.raises(InputError, match=rf"models_mvrec\.json: obj_id 1: {match}"):
        read_bop_models(tmp_path)


def test_dataset_without_scenes_is_refused(tmp_path, models):
    # An empty split folder read as a sequence of no frames, so a run failed later on
    # something else; it is named at once.
    write_bop_models(tmp_path / "models", models)
    (tmp_path / "test").mkdir()
    (tmp_path / "test" / "not_a_scene").mkdir()
    with pytest.raises(InputError, match=r"test: no scene folder \(000001, …\) in the split"):
        read_bop_dataset(tmp_path)


def test_models_dir_without_models_info_says_why_it_is_needed(tmp_path, sequence, models):
    # A folder of meshes as models_dir: its files' names cannot be matched to the obj_ids.
    root = write_bop_dataset(tmp_path / "ds", sequence, models)
    shutil.move(root / "models", tmp_path / "meshes")
    (tmp_path / "meshes" / "models_info.json").unlink()
    with pytest.raises(
        InputError,
        match=r"meshes/models_info\.json: file not found, so models_dir is not a BOP models folder: "
        r"its files cannot be matched to the ground truth's obj_ids",
    ):
        read_bop_dataset(root, models_dir=tmp_path / "meshes")


@pytest.mark.parametrize("key", ["1_0", "-1", "+1", "1.0", "１", "x"])
def test_image_ids_must_be_digits(scene, key):
    """int() reads "1_0" as 10 and takes signs and full-width digits; a BOP image id is digits."""

    def edit(data):
        data[key] = data.pop("1")

    _edit_json(scene / "scene_camera.json", edit)
    with pytest.raises(
        InputError, match=r"scene_camera\.json.*keys must be integer image ids \(digits 0-9 only\)"
    ):
        read_bop_scene(scene)
