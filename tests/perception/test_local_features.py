"""The featint front end on simulated RGB-D frames and clouds: rows, notes, dense cloud, errors."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.data.frame import Frame
from mvrec.errors import ConfigError, InputError
from mvrec.geometry import CameraIntrinsics
from mvrec.perception.correspondences import FeatureSet
from mvrec.perception.local_features import (
    DenseCloud,
    FrontEndConfig,
    analyse_cloud,
    analyse_frame,
    cloud_features,
    frame_features,
)


@pytest.fixture(scope="module")
def frame() -> Frame:
    from mvrec.sim.objects import make_object
    from mvrec.sim.render import Renderer, RenderInstance
    from mvrec.sim.trajectory import look_at

    model = make_object("box", rng=3, size=0.25)
    assert model.mesh is not None
    K = CameraIntrinsics.default().scaled(0.5)
    T = look_at([0.3, -0.5, 0.4], [0.0, 0.0, 0.08])
    r = Renderer([RenderInstance(1, model.mesh, np.eye(4))]).render(K, T, visibility=False)
    return Frame(t=0.0, observer="cam", intrinsics=K, rgb=r.rgb, depth=r.depth)


def test_frame_gives_sift_rows_then_shot_rows(frame: Frame) -> None:
    view = analyse_frame(frame)
    f = view.features
    sift, shot = f.descriptors["sift"], f.descriptors["shot"]
    has_sift, has_shot = np.any(sift != 0, axis=1), np.any(shot != 0, axis=1)
    assert has_sift.sum() > 10 and has_shot.sum() > 10
    assert not np.any(has_sift & has_shot)  # V4R's separate SIFT and SHOT pipelines
    assert np.all(has_sift | has_shot)
    n_sift = int(has_sift.sum())
    assert has_sift[:n_sift].all()  # SIFT first
    assert f.notes[-1] == f"{n_sift} SIFT keypoints, {len(f) - n_sift} uniform 3-D keypoints"
    assert np.all(np.einsum("ij,ij->i", f.normals, -f.points) > 0)  # towards the sensor
    assert set(view.timings) >= {"normals", "cloud", "sift", "keypoints", "shot"}
    assert np.array_equal(frame_features(frame).points, f.points)


def test_given_points_are_the_ones_it_would_back_project(frame: Frame) -> None:
    """``points=`` (featint passes the cloud it already has) gives the same view, bit for bit."""
    from mvrec.geometry.camera import points_from_depth
    from mvrec.perception.keypoints import distance_filter

    view = analyse_frame(frame)
    pts = distance_filter(points_from_depth(frame.depth, frame.intrinsics), 2.5)
    given = analyse_frame(frame, points=pts)
    assert np.array_equal(given.features.points, view.features.points)
    for k, d in view.features.descriptors.items():
        assert np.array_equal(given.features.descriptors[k], d)
    assert np.array_equal(given.cloud.points, view.cloud.points)
    with pytest.raises(InputError, match="points"):
        analyse_frame(frame, points=pts[1:])


def test_iss_keypoints_carry_shot_and_fpfh(frame: Frame) -> None:
    cfg = FrontEndConfig(descriptors=("shot", "fpfh"), keypoints="iss")
    f = frame_features(frame, config=cfg)
    assert len(f) > 5 and set(f.descriptors) == {"shot", "fpfh"}
    assert "iss 3-D keypoints" in f.notes[-1]
    cloud = analyse_frame(frame, config=cfg).cloud
    # ISS keypoints are points of the dense cloud
    d = np.min(np.linalg.norm(f.points[:, None, :] - cloud.points[None, :, :], axis=2), axis=1)
    assert np.all(d < 1e-12)


def test_sift_border_keeps_keypoints_away_from_missing_depth(frame: Frame) -> None:
    from scipy.ndimage import distance_transform_edt

    assert frame.depth is not None
    near = analyse_frame(frame, config=FrontEndConfig(descriptors=("sift",))).features
    far = analyse_frame(frame, config=FrontEndConfig(descriptors=("sift",), sift_border_px=4)).features
    K = frame.intrinsics

    def gap(f: FeatureSet) -> np.ndarray:
        p = f.points
        u = np.rint(K.fx * p[:, 0] / p[:, 2] + K.cx).astype(int)
        v = np.rint(K.fy * p[:, 1] / p[:, 2] + K.cy).astype(int)
        return np.asarray(distance_transform_edt(frame.depth > 0)[v, u])

    assert 0 < len(far) < len(near)
    assert gap(far).min() > 4 and gap(near).min() <= 4


def test_dense_cloud_has_resolution_normals_and_colours(frame: Frame) -> None:
    cloud = analyse_frame(frame).cloud
    assert isinstance(cloud, DenseCloud) and len(cloud) > 100
    assert cloud.colors is not None and cloud.colors.dtype == np.uint8
    assert np.allclose(np.linalg.norm(cloud.normals, axis=1), 1.0)
    key = np.floor(cloud.points / cloud.resolution).astype(int)
    assert len(np.unique(key, axis=0)) == len(cloud)  # one point per 5 mm voxel
    moved = cloud.transformed(np.diag([1.0, -1.0, -1.0, 1.0]))
    assert np.allclose(moved.points[:, 1], -cloud.points[:, 1])


def test_without_rgb_sift_and_colour_switch_off(frame: Frame) -> None:
    grey = Frame(t=0.0, observer="cam", intrinsics=frame.intrinsics, depth=frame.depth)
    view = analyse_frame(grey)
    assert "sift" not in view.features.descriptors and "shot" in view.features.descriptors
    assert any("no colour image" in n for n in view.features.notes)
    assert view.cloud.colors is None


def test_distance_filter_and_empty_frames(frame: Frame) -> None:
    assert frame.depth is not None
    far = Frame(t=0.0, observer="cam", intrinsics=frame.intrinsics, depth=frame.depth + np.float32(3.0))
    view = analyse_frame(far)
    assert len(view.features) == 0 and len(view.cloud) == 0
    assert any("no valid depth" in n for n in view.features.notes)
    with pytest.raises(InputError, match="no depth image"):
        analyse_frame(Frame(t=0.0, observer="cam", intrinsics=frame.intrinsics, rgb=frame.rgb))
    with pytest.raises(InputError, match="Frame"):
        analyse_frame("frame")  # type: ignore[arg-type]


def test_cloud_features_are_geometric_and_face_the_viewpoint(rng: np.random.Generator) -> None:
    xy = rng.random((5000, 2)) * 0.3
    pts = np.column_stack([xy, 1.0 + 0.05 * np.sin(20 * xy[:, 0])])
    cfg = FrontEndConfig(descriptors=("sift", "shot", "fpfh"), planar_threshold=0.0)
    view = analyse_cloud(pts, viewpoint=(0.0, 0.0, 0.0), config=cfg)
    f = view.features
    assert set(f.descriptors) == {"shot", "fpfh"} and len(f) > 20
    assert any("SIFT off" in n for n in f.notes) and any("no distance filter" in n for n in f.notes)
    assert np.all(f.normals[:, 2] < 0)  # towards the origin
    up = cloud_features(pts, viewpoint=(0.0, 0.0, 5.0), config=cfg)
    assert np.all(up.normals[:, 2] > 0)


def test_cloud_features_keep_given_normals_with_no_viewpoint(rng: np.random.Generator) -> None:
    pts = np.column_stack([rng.random((3000, 2)) * 0.2, np.zeros(3000)])
    nrm = np.tile([0.0, 0.0, 1.0], (3000, 1))
    f = cloud_features(pts, nrm, viewpoint=None, config=FrontEndConfig(planar_threshold=0.0))
    assert len(f) > 0 and np.allclose(f.normals, [0.0, 0.0, 1.0])
    # V4R's planar filter (on by default) leaves no keypoint on a plane
    planar = cloud_features(pts, nrm, viewpoint=None)
    assert len(planar) == 0
    with pytest.raises(InputError, match="normals are required"):
        cloud_features(pts, viewpoint=None)
    grid = np.stack(np.meshgrid(np.linspace(0, 0.2, 40), np.linspace(0, 0.2, 40)), axis=2)
    organised = np.concatenate([grid, np.full((40, 40, 1), -0.05)], axis=2)  # a scanner frame: z < 0
    organised[:, 20:, 2] = 3.0  # beyond the 2.5 m filter
    kept = analyse_cloud(organised, viewpoint=(0.0, 0.0, 1.0)).cloud
    assert len(kept) > 0 and np.allclose(kept.points[:, 2], -0.05)


def test_config_checks_and_round_trip() -> None:
    cfg = FrontEndConfig(descriptors=("shot", "fpfh"), keypoints="iss")
    assert FrontEndConfig.from_json(cfg.to_json()) == cfg
    with pytest.raises(ConfigError, match="descriptors"):
        FrontEndConfig(descriptors=("orb",))
    with pytest.raises(ConfigError, match="keypoints"):
        FrontEndConfig(keypoints="harris")
    with pytest.raises(ConfigError, match="sift_border_px"):
        FrontEndConfig(sift_border_px=-1)
    with pytest.raises(ConfigError, match="planar_threshold"):
        FrontEndConfig(planar_threshold=0.5)
    with pytest.raises(ConfigError, match="normal_window"):
        FrontEndConfig(normal_window=4)
    with pytest.raises(InputError, match="support_radius"):
        FrontEndConfig(support_radius=0.0)


def test_organised_cloud_back_to_a_frame(frame: Frame) -> None:
    from mvrec.errors import Failed
    from mvrec.geometry import points_from_depth
    from mvrec.perception.local_features import frame_from_organised_cloud

    assert frame.depth is not None and frame.rgb is not None
    pts = points_from_depth(frame.depth, frame.intrinsics)
    back = frame_from_organised_cloud(pts, frame.rgb)
    assert isinstance(back, Frame) and back.depth is not None
    K, K0 = back.intrinsics, frame.intrinsics
    assert np.allclose([K.fx, K.fy, K.cx, K.cy], [K0.fx, K0.fy, K0.cx, K0.cy], atol=1e-6)
    assert np.allclose(back.depth, frame.depth, atol=1e-6)
    scrambled = pts.copy()
    scrambled[frame.depth > 0] = np.random.default_rng(0).permutation(pts[frame.depth > 0])
    bad = frame_from_organised_cloud(scrambled)
    assert isinstance(bad, Failed) and "pinhole" in bad.reason
    assert not frame_from_organised_cloud(np.full((4, 4, 3), np.nan))


@pytest.mark.parametrize(
    ("T", "match"),
    [
        (np.diag([1000.0, 1000.0, 1000.0, 1.0]), r"max \|R Rᵀ − I\| = 1e\+06"),  # metres → mm
        (np.diag([1.0, 1.0, -1.0, 1.0]), r"det = -1\.000000"),  # a mirror: normals point inwards
        (np.array([[1, 0.3, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), "orthonormal"),  # shear
        (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0.1, 1]]), r"last row \[0, 0, 0, 1\]"),
    ],
)
def test_dense_cloud_transformed_takes_a_rigid_pose_only(T: np.ndarray, match: str) -> None:
    # DenseCloud.transformed moves the cloud by a pose, as TriangleMesh and PointCloud do
    # (e51a35e); a scaled or sheared matrix left the normals non-unit, a mirror turned them inwards.
    cloud = DenseCloud(points=np.eye(3), normals=np.eye(3), resolution=0.005)
    with pytest.raises(InputError, match=r"T_new_old .*" + match):
        cloud.transformed(T)
    c, s = np.cos(0.3), np.sin(0.3)
    T_ok = np.array([[c, -s, 0, 1.0], [s, c, 0, 2.0], [0, 0, 1, 3.0], [0, 0, 0, 1]])
    moved = cloud.transformed(T_ok)
    assert np.allclose(moved.points, np.eye(3) @ T_ok[:3, :3].T + T_ok[:3, 3])
    assert np.allclose(moved.normals, T_ok[:3, :3].T) and moved.resolution == 0.005
