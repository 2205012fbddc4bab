"""Tests of mvrec.data.v4r: model database, .anno and .times files, test sequences."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.data.pcd import write_pcd
from mvrec.data.v4r import (
    AnnoEntry,
    V4RView,
    read_anno,
    read_times,
    read_v4r_model_cloud,
    read_v4r_models,
    read_v4r_sequence,
    read_v4r_views,
    write_anno,
    write_times,
    write_v4r_model,
)
from mvrec.errors import InputError
from mvrec.geometry import (
    CameraIntrinsics,
    PointCloud,
    points_from_depth,
    quaternion_from_transform,
    transform_from_rotvec,
)

H, W = 12, 16
K = CameraIntrinsics.default(width=W, height=H)


def _view_cloud(rng, T_world_cam=None):
    depth = rng.uniform(0.5, 2.0, size=(H, W)).astype(np.float32)
    depth[0, :4] = 0.0
    pts = points_from_depth(depth, K)
    colors = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)
    vp = np.array([0, 0, 0, 1, 0, 0, 0], dtype=np.float64)
    if T_world_cam is not None:
        vp = np.concatenate([T_world_cam[:3, 3], quaternion_from_transform(T_world_cam)])
    return PointCloud(points=pts, colors=colors, viewpoint=vp), depth


# ------------------------------------------------------------------------------------- model db
def test_model_database_round_trip(tmp_path, rng):
    full = PointCloud(points=rng.uniform(-0.1, 0.1, size=(50, 3)))
    views = []
    for k in range(3):
        cloud, _ = _view_cloud(rng)
        idx = np.sort(rng.choice(H * W, size=20, replace=False))
        views.append(
            V4RView(
                cloud=cloud, object_indices=idx, T_obj_cam=transform_from_rotvec([0, 0.3 * k, 0], [0, 0, 1.0])
            )
        )
    d = write_v4r_model(tmp_path, "mug_01", full, views)
    assert sorted(p.name for p in (d / "views").iterdir()) == [
        "cloud_000000.pcd", "cloud_000001.pcd", "cloud_000002.pcd",
        "object_indices_000000.txt", "object_indices_000001.txt", "object_indices_000002.txt",
        "pose_000000.txt", "pose_000001.txt", "pose_000002.txt",
    ]  # fmt: skip
    write_v4r_model(tmp_path, "box", full)
    (tmp_path / "not_a_model").mkdir()

    models = read_v4r_models(tmp_path)
    assert [m.name for m in models] == ["box", "mug_01"]
    assert models[1].mesh is None and models[1].kind == "v4r"
    assert len(models[1].source_files) == 1 + 3 * 3
    assert len(models[0].content_hash()) == 64

    back_full = read_v4r_model_cloud(tmp_path, "mug_01")
    np.testing.assert_allclose(back_full.points, full.points, atol=1e-7)
    back = read_v4r_views(tmp_path, "mug_01")
    assert len(back) == 3
    for a, b in zip(views, back, strict=True):
        assert b.cloud.is_organized and b.cloud.shape == (H, W)
        np.testing.assert_allclose(b.cloud.points, a.cloud.points, atol=1e-6, equal_nan=True)
        np.testing.assert_array_equal(b.cloud.colors, a.cloud.colors)
        np.testing.assert_array_equal(b.object_indices, a.object_indices)
        np.testing.assert_array_equal(b.T_obj_cam, a.T_obj_cam)
        assert b.object_mask.shape == (H, W) and b.object_mask.sum() == 20
    assert read_v4r_views(tmp_path, "box") == []


def test_pose_file_is_four_rows(tmp_path, rng):
    cloud, _ = _view_cloud(rng)
    T = transform_from_rotvec([0, 0, 0], [0.5, -0.25, 1.0])
    d = write_v4r_model(
        tmp_path,
        "m",
        PointCloud(points=np.zeros((1, 3))),
        [V4RView(cloud=cloud, object_indices=[0], T_obj_cam=T)],
    )
    assert (d / "views" / "pose_000000.txt").read_text().splitlines() == [
        "1 0 0 0.5",
        "0 1 0 -0.25",
        "0 0 1 1",
        "0 0 0 1",
    ]


def test_custom_prefixes(tmp_path, rng):
    cloud, _ = _view_cloud(rng)
    v = V4RView(cloud=cloud, object_indices=[1, 2], T_obj_cam=np.eye(4))
    d = write_v4r_model(
        tmp_path,
        "m",
        PointCloud(points=np.zeros((1, 3))),
        [v],
        cloud_prefix="view_",
        indices_prefix="idx_",
        pose_prefix="T_",
    )
    assert (d / "views" / "view_000000.pcd").exists() and (d / "views" / "T_000000.txt").exists()
    assert read_v4r_views(tmp_path, "m") == []  # default prefixes find nothing
    back = read_v4r_views(tmp_path, "m", cloud_prefix="view_", indices_prefix="idx_", pose_prefix="T_")
    assert back[0].object_indices.tolist() == [1, 2]


@pytest.fixture()
def model_db(tmp_path, rng):
    cloud, _ = _view_cloud(rng)
    v = V4RView(cloud=cloud, object_indices=[3, 4, 5], T_obj_cam=np.eye(4))
    write_v4r_model(tmp_path, "m", PointCloud(points=np.zeros((1, 3))), [v])
    return tmp_path


def test_missing_pose_file(model_db):
    (model_db / "m" / "views" / "pose_000000.txt").unlink()
    with pytest.raises(InputError, match=r"pose_000000\.txt.*no pose file"):
        read_v4r_views(model_db, "m")
    with pytest.raises(InputError, match=r"pose_000000\.txt"):
        read_v4r_models(model_db)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("1 0 0 0\n0 1 0 0\n0 0 1 0\n", "16 numbers.*got 12"),
        ("a b c", "16 numbers"),
        ("2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1", "not a rigid"),
    ],
)
def test_bad_pose_file(model_db, text, match):
    (model_db / "m" / "views" / "pose_000000.txt").write_text(text)
    with pytest.raises(InputError, match=rf"pose_000000\.txt.*{match}"):
        read_v4r_views(model_db, "m")


def test_bad_indices(model_db):
    p = model_db / "m" / "views" / "object_indices_000000.txt"
    p.write_text("3\n4\nfive\n")
    with pytest.raises(InputError, match=r"object_indices_000000\.txt: line 3: 'five'"):
        read_v4r_views(model_db, "m")
    p.write_text(f"3\n{H * W}\n")
    with pytest.raises(InputError, match=r"object_indices_000000\.txt.*0\.\.191"):
        read_v4r_views(model_db, "m")


def test_missing_model_and_empty_db(tmp_path):
    with pytest.raises(InputError, match="no V4R model folder 'ghost'"):
        read_v4r_model_cloud(tmp_path, "ghost")
    with pytest.raises(InputError, match="no V4R models here"):
        read_v4r_models(tmp_path)
    with pytest.raises(InputError, match="without spaces"):
        write_v4r_model(tmp_path, "my mug", PointCloud(points=np.zeros((1, 3))))


# ------------------------------------------------------------------------------------- .anno
def test_anno_known_line_and_round_trip(tmp_path):
    T = transform_from_rotvec([0, 0, 0], [0.1, -0.2, 0.75])
    T2 = transform_from_rotvec([0.3, -0.2, 1.1], [0.01, 0.02, 1.5])
    entries = [
        AnnoEntry(name="object_08", value=0.251965, T_cam_obj=T),
        AnnoEntry(name="object_10", value=-1, T_cam_obj=T2),
    ]
    p = tmp_path / "cloud_00000.anno"
    write_anno(p, entries)
    first = p.read_text().splitlines()[0]
    assert first == "object_08 (0.251965): 1 0 0 0.1 0 1 0 -0.2 0 0 1 0.75 0 0 0 1"
    assert p.read_text().splitlines()[1].startswith("object_10 (-1): ")
    back = read_anno(p)
    assert [(e.name, e.value) for e in back] == [("object_08", 0.251965), ("object_10", -1.0)]
    np.testing.assert_array_equal(back[1].T_cam_obj, T2)


@pytest.mark.parametrize(("digits", "tol"), [(6, 1e-6), (4, 1e-12)])
def test_anno_reads_v4r_printed_precision(tmp_path, digits, tol):
    # 6 digits stay as printed (orthonormal to 1e-6); fewer are projected onto a rotation
    T = transform_from_rotvec([0.3, -0.2, 1.1], [0.01, 0.02, 1.5])
    line = "object_03 (0.9): " + " ".join(f"{x:.{digits}g}" for x in T.ravel())
    p = tmp_path / "v.anno"
    p.write_text(line + "\n\n")
    (e,) = read_anno(p)
    np.testing.assert_allclose(e.T_cam_obj, T, atol=10.0 ** (1 - digits))
    R = e.T_cam_obj[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=tol)


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("object_08 0.25: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1", "expected 'name \\(value\\)"),
        ("object_08 (0.25): 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0", "expected 16 pose values.*got 15"),
        ("object_08 (0.25): 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 5", "expected 16 pose values.*got 17"),
        ("object_08 (high): 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1", "not a number"),
        ("object_08 (1.5): 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1", r"value must lie in \[0, 1\]"),
        ("object_08 (0.5): 1 0 0 0 0 1 0 0 0 0 1 0 1 1 1 1", "0 0 0 1"),
    ],
)
def test_malformed_anno_line_names_file_and_line(tmp_path, line, match):
    p = tmp_path / "bad_view.anno"
    p.write_text("object_01 (0.5): 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n" + line + "\n")
    with pytest.raises(InputError, match=rf"bad_view\.anno: line 2: .*{match}"):
        read_anno(p)


# ------------------------------------------------------------------------------------- .times
def test_times_round_trip(tmp_path):
    times = [
        (12.0, "Computing normals"),
        (153.5, "Generation of object hypotheses"),
        (7, "Verification of object hypotheses"),
    ]
    p = tmp_path / "v.times"
    write_times(p, times)
    assert p.read_text().splitlines()[0] == "12 Computing normals"
    assert read_times(p) == [
        (12.0, "Computing normals"),
        (153.5, "Generation of object hypotheses"),
        (7.0, "Verification of object hypotheses"),
    ]


def test_bad_times(tmp_path):
    p = tmp_path / "bad.times"
    p.write_text("12 Computing normals\nfast Verification\n")
    with pytest.raises(InputError, match=r"bad\.times: line 2"):
        read_times(p)
    with pytest.raises(InputError, match="≥ 0"):
        write_times(p, [(-1.0, "x")])
    with pytest.raises(InputError, match="one line"):
        write_times(p, [(1.0, "a\nb")])


# ------------------------------------------------------------------------------------- sequences
def test_read_sequence_with_pose_depth_and_ground_truth(tmp_path, rng):
    seq_dir = tmp_path / "set_00001"
    gt_dir = tmp_path / "annotations"
    seq_dir.mkdir()
    gt_dir.mkdir()
    poses, depths, colors = [], [], []
    for i in range(3):
        T_wc = transform_from_rotvec([0.0, 0.2 * i, 0.0], [0.1 * i, 0.0, 0.0])
        cloud, depth = _view_cloud(rng, T_wc)
        write_pcd(seq_dir / f"cloud_{i:010d}.pcd", cloud)
        poses.append(T_wc)
        depths.append(depth)
        colors.append(cloud.colors)
        T_co = transform_from_rotvec([0, 0, 0.1], [0.0, 0.0, 1.0])
        write_anno(
            gt_dir / f"cloud_{i:010d}.anno",
            [
                AnnoEntry(name="object_08", value=0.5, T_cam_obj=T_co),
                AnnoEntry(name="object_02", value=1.0, T_cam_obj=T_co),
            ],
        )
    seq = read_v4r_sequence(seq_dir, frame_period_s=0.5, annotations=gt_dir)
    assert seq.name == "set_00001" and len(seq) == 3
    assert [f.t for f in seq.frames] == [0.0, 0.5, 1.0]
    for f, T, d, c in zip(seq.frames, poses, depths, colors, strict=True):
        assert f.intrinsics == K and f.observer == "camera"
        np.testing.assert_allclose(f.T_world_cam, T, atol=1e-12)
        np.testing.assert_allclose(f.depth, d, atol=1e-6)
        assert np.all(f.depth[0, :4] == 0)
        np.testing.assert_array_equal(f.rgb, c)
    g = seq.ground_truth[2]
    assert [(o.model, o.instance_id, o.visible_fraction) for o in g.objects] == [
        ("object_08", 1, 0.5),
        ("object_02", 2, 1.0),
    ]
    np.testing.assert_allclose(g.objects[0].T_world_obj, poses[2] @ g.objects[0].T_cam_obj, atol=1e-12)
    assert seq.models == ("object_08", "object_02")


def test_sequence_errors(tmp_path, rng):
    with pytest.raises(InputError, match=r"no \.pcd views"):
        read_v4r_sequence(tmp_path)
    cloud, _ = _view_cloud(rng)
    write_pcd(tmp_path / "a.pcd", cloud)
    with pytest.raises(InputError, match=r"a\.pcd.*16×12.*640×480"):
        read_v4r_sequence(tmp_path, intrinsics=CameraIntrinsics.default())
    with pytest.raises(InputError, match=r"a\.anno.*not found"):
        read_v4r_sequence(tmp_path, annotations=tmp_path)
    write_pcd(tmp_path / "b.pcd", PointCloud(points=rng.uniform(size=(10, 3))))
    with pytest.raises(InputError, match=r"b\.pcd.*not organised"):
        read_v4r_sequence(tmp_path)
