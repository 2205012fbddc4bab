"""Segmentation above a support plane: synthetic scenes and the real mOSD table tops."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import Failed, InputError
from mvrec.geometry import transform_points
from mvrec.perception.segmentation import (
    SegmentationConfig,
    SupportPlane,
    estimate_support_plane,
    points_from_depth_pixels,
    segment_clusters,
)

#: Measured with the ``osd_config`` fixture (tests/conftest.py; 2026-12-12): mean per-object IoU 0.635 over the 54 objects, 0.655 as
#: the mean of the scene means (test0 0.977, test16 0.330, test24 0.849, test31 0.654, test43 0.517,
#: test50 0.562, test55 0.744, test58 0.608).  Asserted with a margin of about 0.05.
OSD_MIN_MEAN_IOU = 0.58
OSD_MIN_MEAN_SCENE_IOU = 0.60


def _box_points(rng, centre, size, n=30000):
    """Points on the surface of an axis-aligned box (world frame, z up)."""
    pts = rng.uniform(-0.5, 0.5, (n, 3)) * size
    axis = rng.integers(0, 3, n)
    side = rng.choice([-0.5, 0.5], n)
    pts[np.arange(n), axis] = side * np.asarray(size)[axis]
    return pts + centre


def _scene(rng, *, wall=True):
    """World z-up scene: a floor, two boxes 0.5 m apart, optionally a 2 × 1.6 m wall; camera 1 m high."""
    floor = np.column_stack([rng.uniform(-1, 3, 40000), rng.uniform(-2, 2, 40000), np.zeros(40000)])
    a = _box_points(rng, (1.5, -0.4, 0.15), (0.3, 0.3, 0.3))
    b = _box_points(rng, (1.5, 0.4, 0.2), (0.2, 0.3, 0.4))
    parts = [floor, a, b]
    if wall:
        yy, zz = np.meshgrid(np.arange(-1.0, 1.0, 0.004), np.arange(0.0, 1.6, 0.004))
        parts.append(np.column_stack([np.full(yy.size, 2.5), yy.ravel(), zz.ravel()]))
    world = np.concatenate(parts)
    labels = np.concatenate([np.zeros(len(floor)), np.ones(len(a)), np.full(len(b), 2)])
    if wall:
        labels = np.concatenate([labels, np.full(len(parts[-1]), 3)])
    # Camera at (0, 0, 1) looking along +x, tilted 20° down (OpenCV axes).
    t = np.radians(20.0)
    R_world_cam = np.array([[0.0, -np.sin(t), np.cos(t)], [-1.0, 0.0, 0.0], [0.0, -np.cos(t), -np.sin(t)]])
    T_world_cam = np.eye(4)
    T_world_cam[:3, :3], T_world_cam[:3, 3] = R_world_cam, (0.0, 0.0, 1.0)
    points_cam = transform_points(np.linalg.inv(T_world_cam), world)
    return points_cam, labels, T_world_cam


def test_plane_then_two_clusters_wall_removed(rng):
    pts, labels, T = _scene(rng)
    plane = estimate_support_plane(pts, rng=0)
    assert isinstance(plane, SupportPlane)
    assert plane.camera_height == pytest.approx(1.0, abs=0.01)
    up_cam = np.linalg.inv(T)[:3, :3] @ [0, 0, 1]
    assert np.dot(plane.normal, up_cam) == pytest.approx(1.0, abs=1e-3)
    clusters = segment_clusters(pts, plane, T_world_cam=T, rng=0)
    assert len(clusters) == 2
    for cl, want in zip(sorted(clusters, key=lambda c: c.centroid_world[1]), (1, 2), strict=True):
        assert np.mean(labels[cl.source_indices] == want) > 0.99
        assert np.all(np.abs(np.linalg.norm(cl.normals_cam, axis=1) - 1) < 1e-6)
        # Normals face the camera (origin of the camera frame).
        assert np.all(np.einsum("ij,ij->i", cl.normals_cam, -cl.points_cam) >= -1e-9)
    assert clusters[0].centroid_world[0] == pytest.approx(1.5, abs=0.1)


def test_same_seed_same_plane_and_clusters(rng):
    # Open3D's segment_plane, used here before, gave two different floors in 60 calls on this
    # simulated frame (52 and 8), its seed fixed; the numpy RANSAC repeats itself exactly.
    from mvrec.pipelines.odometry_hmm import OdometryHmmConfig
    from mvrec.sim.odometry_runs import scenario_floor_multi

    frame = scenario_floor_multi(frames=1, seed=1, width=320, height=240).simulate().frames[0]
    cfg = OdometryHmmConfig()
    pts = points_from_depth_pixels(frame.depth, frame.intrinsics, stride=cfg.pixel_stride)
    first = estimate_support_plane(pts, config=cfg.segmentation, rng=0)
    assert first.camera_height == pytest.approx(0.6, abs=0.005)
    for _ in range(30):
        again = estimate_support_plane(pts, config=cfg.segmentation, rng=0)
        assert (again.normal, again.offset, again.n_inliers) == (first.normal, first.offset, first.n_inliers)
    pts, _, T = _scene(rng)
    plane = estimate_support_plane(pts, rng=3)
    clusters = segment_clusters(pts, plane, T_world_cam=T, rng=3)
    for _ in range(5):
        other = segment_clusters(pts, plane, T_world_cam=T, rng=3)
        assert [c.source_indices.tolist() for c in other] == [c.source_indices.tolist() for c in clusters]


@pytest.mark.data
def test_floor_of_three_real_kinect_frames_agrees(data_dir):
    # PCL's grabber sequence: a static Kinect looking down at a laptop and a box on the floor,
    # three frames 0.26 s apart (no ground truth).  The floor the odometry HMM's segmentation
    # measures (its settings) must be the same plane in all three, to sensor noise: a RANSAC
    # that took the box's top, a wall or the far floor in one of them would differ by
    # decimetres or degrees.
    from mvrec.data import read_pcd
    from mvrec.pipelines.odometry_hmm import OdometryHmmConfig

    cfg = OdometryHmmConfig()
    root = data_dir / "pcl_kinect_frames" / "grabber_sequence" / "pcd"
    planes = []
    for path in sorted(root.glob("frame_*.pcd")):
        cloud = read_pcd(path)
        planes.append(
            estimate_support_plane(cloud.points, up_hint=cfg.up_hint, config=cfg.segmentation, rng=0)
        )
    assert len(planes) == 3 and all(isinstance(p, SupportPlane) for p in planes)
    heights = [p.camera_height for p in planes]
    assert max(heights) - min(heights) <= 0.01, heights
    for p in planes[1:]:
        assert np.degrees(np.arccos(min(1.0, float(np.dot(p.normal, planes[0].normal))))) <= 1.0


def test_share_below_counts_the_points_under_the_plane_within_range(rng):
    # The synthetic scene's floor, 1 m below the camera, with a patch of floor 0.5 m lower
    # (a step down): 1,000 of the points within 3 m lie 0.5 m below it; NaNs are not counted.
    pts, _, T = _scene(rng, wall=False)
    plane = estimate_support_plane(pts, rng=0)
    assert isinstance(plane, SupportPlane)
    assert plane.share_below(pts, 0.05) == 0.0
    low = transform_points(
        np.linalg.inv(T),
        np.column_stack([np.full(1000, 1.0), rng.uniform(-0.5, 0.5, 1000), np.full(1000, -0.5)]),
    )
    both = np.concatenate([pts, low, np.full((7, 3), np.nan)])
    near = np.linalg.norm(pts, axis=1) <= 3.0
    assert plane.share_below(both, 0.2, max_range=3.0) == pytest.approx(1000 / (near.sum() + 1000))
    assert plane.share_below(both, 0.2) == pytest.approx(1000 / (len(pts) + 1000))
    assert plane.share_below(both, 0.6) == 0.0
    assert plane.share_below(np.full((3, 3), np.nan), 0.2) == 0.0
    with pytest.raises(InputError, match="depth must be > 0"):
        plane.share_below(pts, 0.0)
    with pytest.raises(InputError, match="max_range must be > 0"):
        plane.share_below(pts, 0.2, max_range=-1.0)


def test_floor_below_says_how_much_of_the_frame_lies_under_the_plane_and_how_far(rng):
    # The check both the CLI's aspect database and the recogniser make on a first frame's plane
    # (it lived in mvrec.eval.run_sequence, out of the recogniser's reach): the synthetic
    # floor 1 m below the camera shows nothing under it; a lower floor patch 0.5 m under it,
    # of 1,000 points, is named by its share and its median depth once it is 1 % of the
    # points within range, and not below that share.
    from mvrec.perception.segmentation import BELOW_FLOOR_SHARE, floor_below

    pts, _, T = _scene(rng, wall=False)
    plane = estimate_support_plane(pts, rng=0)
    assert isinstance(plane, SupportPlane)
    assert floor_below(pts, plane, max_range=3.0) is None
    near = int((np.linalg.norm(pts, axis=1) <= 3.0).sum())

    def lower(n):
        patch = np.column_stack([np.full(n, 1.0), rng.uniform(-0.5, 0.5, n), np.full(n, -0.5)])
        return transform_points(np.linalg.inv(T), patch)

    found = floor_below(np.concatenate([pts, lower(1000)]), plane, max_range=3.0)
    assert found is not None
    share, depth = found
    assert share == pytest.approx(1000 / (near + 1000)) and share >= BELOW_FLOOR_SHARE
    assert depth == pytest.approx(0.5, abs=0.01)
    few = int(0.5 * BELOW_FLOOR_SHARE * near)
    assert floor_below(np.concatenate([pts, lower(few)]), plane, max_range=3.0) is None
    # Only the points within max_range count: none lies within 0.5 m of the camera, 1 m up.
    assert floor_below(np.concatenate([pts, lower(1000)]), plane, max_range=0.5) is None


def test_floor_below_reads_the_cloud_once(rng, monkeypatch):
    # floor_below took the share from share_below, which flattened, filtered and measured the
    # cloud, then did it all again for the median depth: the heights are now computed once and
    # feed both, with the same answer as share_below and an independent count.
    import importlib

    from mvrec.perception.segmentation import BELOW_FLOOR_DEPTH, floor_below

    seg = importlib.import_module("mvrec.perception.segmentation")
    pts, _, T = _scene(rng, wall=False)
    plane = estimate_support_plane(pts, rng=0)
    assert isinstance(plane, SupportPlane)
    patch = np.column_stack([np.full(1000, 1.0), rng.uniform(-0.5, 0.5, 1000), np.full(1000, -0.5)])
    cloud = np.concatenate([pts, transform_points(np.linalg.inv(T), patch), np.full((5, 3), np.nan)])
    calls = []
    real = seg._flat_points
    monkeypatch.setattr(seg, "_flat_points", lambda p: calls.append(1) or real(p))
    found = floor_below(cloud, plane, max_range=3.0)
    assert len(calls) == 1
    assert found is not None
    p = cloud[np.all(np.isfinite(cloud), axis=1)]
    h = plane.heights(p[np.linalg.norm(p, axis=1) <= 3.0])
    assert found == (float(np.mean(h < -BELOW_FLOOR_DEPTH)), float(np.median(-h[h < -BELOW_FLOOR_DEPTH])))
    assert found[0] == plane.share_below(cloud, BELOW_FLOOR_DEPTH, max_range=3.0)
    # max_range is a number here (it was a TypeError from `None ** 2`); None is share_below's "every point"
    with pytest.raises(InputError, match="max_range must be a number; got None"):
        floor_below(cloud, plane, max_range=None)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="max_range must be > 0"):
        floor_below(cloud, plane, max_range=0.0)


@pytest.mark.data
def test_nothing_lies_below_a_real_floor(data_dir):
    # Real Kinect floors (PCL's grabber frame: a laptop and a box on the floor; two pairwise
    # room views), at the odometry HMM's settings: no point within 3 m lies 0.1 m below the
    # plane found (what mvrec.perception.segmentation.BELOW_FLOOR_DEPTH was set from).
    from mvrec.data import read_pcd
    from mvrec.pipelines.odometry_hmm import OdometryHmmConfig

    cfg = OdometryHmmConfig()
    root = data_dir / "pcl_kinect_frames"
    for name in (
        "grabber_sequence/pcd/frame_20121214T142255.814212.pcd",
        "pairwise_room/capture0001.pcd",
        "pairwise_room/capture0005.pcd",
    ):
        pts = read_pcd(root / name).points[:: cfg.pixel_stride, :: cfg.pixel_stride]
        plane = estimate_support_plane(pts, up_hint=cfg.up_hint, config=cfg.segmentation, rng=0)
        assert isinstance(plane, SupportPlane), name
        assert plane.share_below(pts, 0.1, max_range=cfg.segmentation.max_range) == 0.0, name


def test_wall_kept_as_cluster_when_wall_removal_is_off(rng):
    pts, _, T = _scene(rng)
    plane = estimate_support_plane(pts, rng=0)
    cfg = SegmentationConfig(max_walls=0, max_extent=5.0, max_points=10**6)
    assert len(segment_clusters(pts, plane, config=cfg, T_world_cam=T, rng=0)) == 3


def test_range_limit_drops_far_objects(rng):
    pts, _, _ = _scene(rng, wall=False)
    plane = estimate_support_plane(pts, rng=0)
    assert segment_clusters(pts, plane, config=SegmentationConfig(max_range=1.0), rng=0) == ()


def test_no_plane_is_a_failure_not_an_error(rng):
    pts = rng.uniform(-1, 1, size=(30, 3)) + np.array([0.0, 0.0, 2.0])  # fewer voxels than min_points
    assert isinstance(estimate_support_plane(pts, rng=0), Failed)


def test_bad_input():
    with pytest.raises(InputError, match="plane must be a SupportPlane"):
        segment_clusters(np.zeros((10, 3)), object(), rng=0)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"points_cam must have shape \(n, 3\)"):
        estimate_support_plane(np.zeros((10, 2)))
    with pytest.raises(InputError, match="connectivity must be 6 or 26"):
        SegmentationConfig(connectivity=8)


def _osd_ious(points, labels, plane, config):
    p = points.reshape(-1, 3)
    gt = labels.reshape(-1)  # 0 no point, 1 the table, ≥ 2 one object each
    clusters = segment_clusters(p, plane, config=config, rng=0)
    pred = np.full(len(p), -1)
    for i, c in enumerate(clusters):
        pred[c.source_indices] = i
    ious = []
    for g in np.unique(gt[gt >= 2]):
        G = gt == g
        best = 0.0
        for i in np.unique(pred[G]):
            if i >= 0:
                P = pred == i
                best = max(best, float((G & P).sum() / (G | P).sum()))
        ious.append(best)
    return ious


@pytest.mark.data
def test_osd_mean_object_iou(osd_table_tops, osd_config):
    per_scene = {
        name: _osd_ious(points, labels, plane, osd_config) for name, points, labels, plane in osd_table_tops
    }
    all_ious = [v for ious in per_scene.values() for v in ious]
    # Separate boxes (test0) are found almost exactly; stacked boxes (test16) merge: Euclidean.
    assert np.mean(per_scene["test0"]) > 0.95
    assert len(all_ious) == 2 + 3 + 2 + 3 + 7 + 7 + 14 + 16
    assert np.mean(all_ious) >= OSD_MIN_MEAN_IOU, per_scene
    assert np.mean([np.mean(v) for v in per_scene.values()]) >= OSD_MIN_MEAN_SCENE_IOU, per_scene


def test_footprint_clusters_merge_legs(rng):
    """Two 'legs' 10 cm apart: two Euclidean clusters, one with footprint_merge = 0.15 m."""
    pts, _, T = _scene(rng, wall=False)
    legs = np.concatenate([_box_points(rng, (1.2, y, 0.25), (0.08, 0.08, 0.5), 20000) for y in (-0.09, 0.09)])
    pts = np.concatenate([pts, transform_points(np.linalg.inv(T), legs)])
    plane = estimate_support_plane(pts, rng=0)
    base = dict(max_range=1.4)  # only the legs (1.2 m away), not the two boxes
    assert len(segment_clusters(pts, plane, config=SegmentationConfig(**base), rng=0)) == 2
    cfg = SegmentationConfig(footprint=True, footprint_merge=0.15, **base)
    (one,) = segment_clusters(pts, plane, config=cfg, rng=0)
    assert one.extent.max() > 0.2


def test_footprint_merge_is_the_largest_joined_gap(rng):
    """Footprints join when their gap is below ``footprint_merge``, not below twice it."""
    pts, _, T = _scene(rng, wall=False)
    plane = estimate_support_plane(pts, rng=0)
    cfg = SegmentationConfig(footprint=True, footprint_merge=0.15, max_range=1.4)
    for gap, n in ((0.10, 1), (0.22, 2)):
        y = (gap + 0.08) / 2
        legs = np.concatenate(
            [_box_points(rng, (1.2, s * y, 0.25), (0.08, 0.08, 0.5), 20000) for s in (-1, 1)]
        )
        scene = np.concatenate([pts, transform_points(np.linalg.inv(T), legs)])
        assert len(segment_clusters(scene, plane, config=cfg, rng=0)) == n, gap


def _patch(origin, u, v, step=0.01):
    """Points on a grid of ``step`` spacing spanning the parallelogram ``origin + [0, 1]·u + [0, 1]·v``."""
    o, u, v = (np.asarray(a, dtype=np.float64) for a in (origin, u, v))
    a, b = np.meshgrid(
        np.arange(step / 2, 1.0, step / np.linalg.norm(u)), np.arange(step / 2, 1.0, step / np.linalg.norm(v))
    )
    return o + a.reshape(-1, 1) * u + b.reshape(-1, 1) * v


def test_a_larger_ceiling_above_the_camera_is_not_the_floor():
    # A level camera (OpenCV: up is −y), the floor 0.7 m below it (1.5 × 1.5 m in view) and a
    # larger ceiling 2 m above it (2.4 × 1.2 m, the underside of a shelf or a table top seen
    # from below would do the same).  The ceiling's normal is parallel to up, but the side
    # facing the camera points down: it was taken for the floor, 2 m "below" the camera, and
    # everything under it counted as standing on it.
    floor = _patch((-0.75, 0.7, 0.8), (1.5, 0.0, 0.0), (0.0, 0.0, 1.5))
    ceiling = _patch((-1.2, -2.0, 0.3), (2.4, 0.0, 0.0), (0.0, 0.0, 1.2))
    assert len(ceiling) > len(floor)
    plane = estimate_support_plane(np.concatenate([floor, ceiling]), rng=0)
    assert isinstance(plane, SupportPlane)
    assert plane.camera_height == pytest.approx(0.7, abs=1e-6)
    assert np.dot(plane.normal, (0.0, -1.0, 0.0)) == pytest.approx(1.0, abs=1e-6)
    # With only the ceiling in view there is no floor: a failure, not the ceiling.
    assert isinstance(estimate_support_plane(ceiling, rng=0), Failed)


def test_a_wall_whose_camera_side_faces_down_the_hint_is_not_the_floor():
    # The camera pitched 32° down, the up hint a level camera's (0, −1, 0): a wall 2.2 m ahead,
    # larger than the floor in view, has its camera-facing normal 122° from the hint, which
    # abs(n · up) ≥ cos(60°) took for 58° (PCL's stereo mug scene: the wall behind the table was
    # chosen, 122° from up).  The floor, 32° from the hint, is the support plane.
    t = np.radians(32.0)
    R_world_cam = np.array([[0.0, -np.sin(t), np.cos(t)], [-1.0, 0.0, 0.0], [0.0, -np.cos(t), -np.sin(t)]])
    T_world_cam = np.eye(4)
    T_world_cam[:3, :3], T_world_cam[:3, 3] = R_world_cam, (0.0, 0.0, 0.7)
    floor = _patch((0.8, -0.6, 0.0), (1.2, 0.0, 0.0), (0.0, 1.2, 0.0))
    wall = _patch((2.2, -1.5, 0.0), (0.0, 3.0, 0.0), (0.0, 0.0, 1.5))
    assert len(wall) > len(floor)
    pts = transform_points(np.linalg.inv(T_world_cam), np.concatenate([floor, wall]))
    plane = estimate_support_plane(pts, rng=0)
    assert isinstance(plane, SupportPlane)
    assert plane.camera_height == pytest.approx(0.7, abs=1e-6)
    up_cam = R_world_cam.T @ [0.0, 0.0, 1.0]
    assert np.dot(plane.normal, up_cam) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.data
def test_the_real_stereo_mug_scene_gives_the_table_not_the_wall_behind_it(data_dir):
    # PCL's stereo mug scene (a camera looking down at a mug on a table), at the odometry HMM's
    # settings: the largest plane is the wall behind the table, its camera side 122° from the
    # level camera's up hint (0, −1, 0), which abs(n · up) took for the support, 1.93 m "below"
    # the camera.  The table, 33° from the hint, 0.53 m below the camera, is the support.
    from mvrec.data import read_pcd
    from mvrec.pipelines.odometry_hmm import OdometryHmmConfig

    cfg = OdometryHmmConfig()
    path = data_dir / "pcl_kinect_frames" / "table_scene_mug" / "table_scene_mug_stereo_textured.pcd"
    pts = read_pcd(path).points[:: cfg.pixel_stride, :: cfg.pixel_stride]
    plane = estimate_support_plane(pts, up_hint=cfg.up_hint, config=cfg.segmentation, rng=0)
    assert isinstance(plane, SupportPlane)
    angle = np.degrees(np.arccos(np.dot(plane.normal, cfg.up_hint)))
    assert angle == pytest.approx(33.0, abs=2.0)
    assert plane.camera_height == pytest.approx(0.53, abs=0.02)


def test_max_tilt_beyond_a_right_angle_is_refused():
    # Beyond π/2 the camera-side normal may point down: planes above the camera would be taken.
    assert SegmentationConfig(max_tilt=np.pi / 2).max_tilt == np.pi / 2
    with pytest.raises(InputError, match=r"max_tilt must be ≤ π/2 .* got 2\.0 rad \(114\.6°\)"):
        SegmentationConfig(max_tilt=2.0)


def _table_and_wall(rng):
    """2 cm voxels of a table top (z = 0.75, 1.2 × 0.8 m), a wall behind it and clutter on it."""
    g = np.arange(-0.6, 0.6, 0.02)
    tx, ty = np.meshgrid(g, np.arange(-0.4, 0.4, 0.02))
    table = np.c_[tx.ravel(), ty.ravel(), np.full(tx.size, 0.75) + rng.normal(0.0, 0.002, tx.size)]
    wx, wz = np.meshgrid(g, np.arange(0.0, 2.0, 0.02))
    wall = np.c_[wx.ravel(), np.full(wx.size, 0.5), wz.ravel()]  # larger than the table, vertical
    clutter = rng.uniform([-0.3, -0.2, 0.76], [0.3, 0.2, 0.95], (400, 3))
    return np.vstack([wall, clutter, table]), len(wall) + len(clutter)


def test_table_ransac_finds_the_table_not_the_larger_wall():
    from mvrec.perception.segmentation import _table_ransac

    rng = np.random.default_rng(5)
    q, first_table = _table_and_wall(rng)
    up = np.array([0.0, 0.0, 1.0])
    found = _table_ransac(q, up, 0.01, 200, np.random.default_rng(0), score_points=500)
    assert found is not None
    n, d, inliers = found
    assert n @ up > 0.999 and abs(d + 0.75) < 0.003  # n·p + d = 0 on the table top
    table = np.arange(first_table, len(q))
    assert np.isin(table, inliers).mean() > 0.99  # counted on all points, not the subsample
    assert np.all(np.abs(q[inliers, 2] - 0.75) < 0.02)  # nothing off the table plane (the wall meets it)
    again = _table_ransac(q, up, 0.01, 200, np.random.default_rng(0), score_points=500)
    assert again is not None and np.array_equal(again[2], inliers)  # seeded: reproducible
    assert _table_ransac(q[:2], up, 0.01, 200, np.random.default_rng(0)) is None


def _world_height(plane, T_world_cam):
    """World z of the plane's point nearest the camera (the plane's height when it is level)."""
    p_cam = -plane.offset * np.asarray(plane.normal)
    return float(transform_points(T_world_cam, p_cam[None])[0, 2])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_on_a_tabletop_the_largest_plane_is_the_floor_and_the_highest_the_table(seed):
    # The module docstring said the same functions serve a table top and a floor with only the
    # hint and limits changed; estimate_support_plane keeps the largest plane, which on the
    # simulator's tabletop scenes is the floor.  estimate_table_plane (featint's plane) is the top.
    from mvrec.geometry import points_from_depth
    from mvrec.perception.segmentation import estimate_table_plane
    from mvrec.sim.featint_scenes import featint_models, featint_tabletop_run

    run = featint_tabletop_run(
        list(featint_models(0))[:3], frames=2, seed=seed, dynamic=False, width=320, height=240
    )
    frame = run.simulate().frames[0]
    top = run.world.surface(1).height
    T = np.asarray(frame.T_world_cam)
    pts = points_from_depth(frame.depth, frame.intrinsics)
    pts = pts[np.all(np.isfinite(pts), axis=2)]
    up = T[2, :3]  # world z in the camera frame
    floor = estimate_support_plane(pts, up_hint=up, rng=0)
    table = estimate_table_plane(pts, up_hint=up, min_voxels=100, rng=0)
    assert isinstance(floor, SupportPlane) and isinstance(table, SupportPlane)
    assert top > 0.3
    assert _world_height(floor, T) == pytest.approx(0.0, abs=0.02)
    assert _world_height(table, T) == pytest.approx(top, abs=0.02)
    assert np.asarray(table.normal) @ up > np.cos(np.radians(5.0))


def test_table_plane_is_the_highest_large_plane_and_repeats_itself(rng):
    from mvrec.perception.segmentation import estimate_table_plane

    # points at the centres of 2 cm voxels
    g = np.arange(-1.0, 1.0, 0.02) + 0.01
    x, z = np.meshgrid(g, g + 2.0)
    floor = np.c_[x.ravel(), np.full(x.size, 1.0), z.ravel()]  # 1 m below a level camera (y down)
    x, z = np.meshgrid(np.arange(-0.5, 0.5, 0.02) + 0.01, np.arange(1.7, 2.3, 0.02) + 0.01)
    table = np.c_[x.ravel(), np.full(x.size, 0.55), z.ravel()]  # 1500 voxels, 0.45 m above the floor
    x, z = np.meshgrid(np.arange(-0.1, 0.1, 0.02) + 0.01, np.arange(1.9, 2.1, 0.02) + 0.01)
    lid = np.c_[x.ravel(), np.full(x.size, 0.4), z.ravel()]  # a box's lid on it: 100 voxels, too small
    pts = np.vstack([floor, table, lid]) + rng.normal(0.0, 0.001, (len(floor) + len(table) + len(lid), 3))
    plane = estimate_table_plane(pts, rng=0)
    assert isinstance(plane, SupportPlane)
    assert plane.camera_height == pytest.approx(0.55, abs=0.005)
    assert plane.normal[1] < -0.999  # turned to the hint's side: up is −y
    assert plane.n_inliers == pytest.approx(len(table), rel=0.05)
    assert estimate_table_plane(pts, rng=0) == plane  # seeded
    organised = np.full((10, len(pts) // 10 + 1, 3), np.nan).reshape(-1, 3)
    organised[: len(pts)] = pts
    assert estimate_table_plane(organised.reshape(10, -1, 3), rng=0) == plane  # NaN left out
    lower = estimate_table_plane(pts, min_voxels=2000, rng=0)  # the table is too small now
    assert isinstance(lower, SupportPlane) and lower.camera_height == pytest.approx(1.0, abs=0.005)
    assert estimate_table_plane(lid, rng=0) == Failed("no plane facing up")
    wall = pts[:, [1, 0, 2]]  # the same planes turned vertical: none faces up
    assert isinstance(estimate_table_plane(wall, rng=0), Failed)


def test_table_plane_refuses_bad_parameters():
    from mvrec.perception.segmentation import estimate_table_plane

    pts = np.zeros((10, 3))
    with pytest.raises(InputError, match=r"^up_hint must be a non-zero vector$"):
        estimate_table_plane(pts, up_hint=(0.0, 0.0, 0.0))
    with pytest.raises(InputError, match="plane_distance"):
        estimate_table_plane(pts, plane_distance=0.0)
    with pytest.raises(InputError, match=r"min_voxels must be an integer ≥ 3; got 2"):
        estimate_table_plane(pts, min_voxels=2)
    with pytest.raises(InputError, match=r"score_points must be an integer ≥ 3; got 2.5"):
        estimate_table_plane(pts, score_points=2.5)
    with pytest.raises(InputError, match="points_cam"):
        estimate_table_plane(np.zeros((10, 2)))


def test_a_support_plane_needs_a_unit_normal_and_finite_numbers():
    """Its heights are normal · p + offset: a normal that is not a unit vector scales them."""
    ok = SupportPlane(normal=(0.0, -0.6, 0.8), offset=1.0, n_inliers=3)
    assert ok.heights([[0.0, 0.0, 0.0]])[0] == 1.0
    with pytest.raises(InputError, match=r"SupportPlane\.normal must be a unit vector.*length 2: divide"):
        SupportPlane(normal=(0.0, -2.0, 0.0), offset=1.0)
    with pytest.raises(InputError, match=r"SupportPlane\.normal"):
        SupportPlane(normal=(0.0, float("nan"), 1.0), offset=1.0)
    with pytest.raises(InputError, match=r"SupportPlane\.normal"):
        SupportPlane(normal=(0.0, 1.0), offset=1.0)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"SupportPlane\.offset"):
        SupportPlane(normal=(0.0, -1.0, 0.0), offset=float("inf"))
    with pytest.raises(InputError, match=r"SupportPlane\.n_inliers"):
        SupportPlane(normal=(0.0, -1.0, 0.0), offset=1.0, n_inliers=-1)
