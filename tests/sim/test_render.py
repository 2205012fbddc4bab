"""Renderer: depth geometry, masks, visibility, texture, shading, and input errors."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, TriangleMesh, points_from_depth
from mvrec.sim.render import Renderer, RenderInstance, render_instances

K = CameraIntrinsics.default()
K_SMALL = CameraIntrinsics(fx=100.0, fy=100.0, cx=39.5, cy=29.5, width=80, height=60)


def quad(size: float = 2.0, *, texture: np.ndarray | None = None, color=None) -> TriangleMesh:
    """Square in the z = 0 plane of its frame, normal +z, UVs covering [0, 1]²."""
    s = size / 2
    v = np.array([[-s, -s, 0], [s, -s, 0], [s, s, 0], [-s, s, 0]], dtype=float)
    t = np.array([[0, 1, 2], [0, 2, 3]])
    uv = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], dtype=float)
    return TriangleMesh(
        vertices=v,
        triangles=t,
        triangle_uvs=uv if texture is not None else None,
        texture=texture,
        vertex_colors=None if color is None else np.tile(color, (4, 1)),
    )


def box_with_parts(size=(0.2, 0.2, 0.2)) -> TriangleMesh:
    """Open3D box centred at the origin; part 0 = the two faces normal to ±z, part 1 = the rest."""
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_box(*size)
    m.translate(-np.asarray(size) / 2)
    mesh = TriangleMesh(vertices=np.asarray(m.vertices), triangles=np.asarray(m.triangles))
    n = mesh.triangle_normals()
    parts = np.where(np.abs(n[:, 2]) > 0.9, 0, 1)
    return TriangleMesh(
        vertices=mesh.vertices, triangles=mesh.triangles, triangle_parts=parts, part_names=("caps", "sides")
    )


def pose(R=None, t=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = t
    return T


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


# Camera at the world origin looking along world +z (camera frame = world frame).
CAM = np.eye(4)


def test_depth_of_tilted_plane_back_projects_onto_the_plane():
    R = rot_x(0.5) @ rot_y(-0.3)
    T_world_obj = pose(R, (0.1, -0.05, 1.5))
    res = Renderer([RenderInstance(1, quad(6.0), T_world_obj)]).render(K, CAM)
    assert res.depth.dtype == np.float32 and res.depth.shape == (480, 640)
    pts = points_from_depth(res.depth, K).reshape(-1, 3)
    pts = pts[np.isfinite(pts[:, 0])]
    assert len(pts) == 640 * 480  # the plane fills the view
    n, p0 = R[:, 2], T_world_obj[:3, 3]
    assert np.max(np.abs((pts - p0) @ n)) < 1e-4


def test_depth_is_z_not_ray_length_and_miss_is_zero():
    res = Renderer([RenderInstance(1, quad(0.5), pose(t=(0.0, 0.0, 2.0)))]).render(K, CAM)
    assert res.depth[0, 0] == 0.0 and res.instance_mask[0, 0] == 0
    hit = res.depth > 0
    np.testing.assert_allclose(res.depth[hit], 2.0, atol=1e-5)
    # edge of the square: half-size 0.25 at z = 2 projects to 525·0.125 = 65.6 px from the centre
    u = np.flatnonzero(hit[240])
    assert u.min() == int(np.ceil(K.cx - 65.625)) and u.max() == int(np.floor(K.cx + 65.625))


def test_box_depth_with_camera_pose_and_points_on_the_surface():
    box = box_with_parts()
    T_world_obj = pose(rot_y(0.4) @ rot_x(0.3), (0.3, 0.2, 0.0))
    eye = np.array([0.3, 0.2, -1.0])
    T_world_cam = pose(np.eye(3), eye)
    res = Renderer([RenderInstance(3, box, T_world_obj)]).render(K, T_world_cam)
    pts_cam = points_from_depth(res.depth, K).reshape(-1, 3)
    pts_cam = pts_cam[np.isfinite(pts_cam[:, 0])]
    assert len(pts_cam) > 1000
    pts_obj = (pts_cam + eye - T_world_obj[:3, 3]) @ T_world_obj[:3, :3]
    # each point lies on the box surface: max |coordinate| equals the half-size 0.1
    np.testing.assert_allclose(np.max(np.abs(pts_obj), axis=1), 0.1, atol=1e-4)


def test_instance_and_part_masks_at_known_pixels():
    box = box_with_parts()
    res = Renderer([RenderInstance(7, box, pose(t=(0.0, 0.0, 1.0)))]).render(K, CAM)
    c = (240, 320)
    assert res.instance_mask[c] == 7
    assert res.part_mask[c] == 7 * 1000 + 0 + 1  # the -z cap faces the camera
    assert res.instance_mask[0, 0] == 0 and res.part_mask[0, 0] == 0
    assert res.instance_mask.dtype == np.int32 and res.part_mask.dtype == np.int32
    # tilt the box: the side part becomes visible too
    res2 = Renderer([RenderInstance(7, box, pose(rot_y(0.6), (0.0, 0.0, 1.0)))]).render(K, CAM)
    labels = set(np.unique(res2.part_mask).tolist())
    assert labels == {0, 7001, 7002}
    # no parts: part mask is 0 everywhere
    res3 = Renderer([RenderInstance(2, quad(0.5), pose(t=(0, 0, 1)))]).render(K, CAM)
    assert not res3.part_mask.any() and (res3.instance_mask == 2).sum() > 0


def test_visible_fraction_of_half_hidden_and_lone_objects():
    back = RenderInstance(1, quad(0.4), pose(t=(0.0, 0.0, 2.0)))
    # front square covers the right half of the back one (in the image), nearer the camera
    front = RenderInstance(2, quad(0.4), pose(t=(0.2, 0.0, 1.0)))
    res = Renderer([back, front]).render(K, CAM)
    v1, v2 = res.visibility[1], res.visibility[2]
    assert v1.visible_fraction == pytest.approx(0.5, abs=0.02)
    assert v2.visible_fraction == 1.0
    # px_count_all equals the pixels of the object rendered alone
    alone = Renderer([back]).render(K, CAM)
    assert v1.px_count_all == int((alone.instance_mask == 1).sum())
    assert v1.px_count_visib == int((res.instance_mask == 1).sum())
    assert v1.bbox_obj == alone.visibility[1].bbox_visib
    x, y, w, h = v1.bbox_visib
    assert (x, y, h) == (v1.bbox_obj[0], v1.bbox_obj[1], v1.bbox_obj[3])
    assert w == pytest.approx(v1.bbox_obj[2] / 2, abs=1)
    assert alone.visibility[1].visible_fraction == 1.0


def test_visibility_for_object_outside_view_and_flag_off():
    inside = RenderInstance(1, quad(0.2), pose(t=(0, 0, 1)))
    behind = RenderInstance(2, quad(0.2), pose(t=(0, 0, -1)))
    res = Renderer([inside, behind]).render(K, CAM)
    assert res.visibility[2].px_count_all == 0 and res.visibility[2].visible_fraction == 0.0
    assert res.visibility[2].bbox_visib == (-1, -1, -1, -1)
    res_off = Renderer([inside, behind]).render(K, CAM, visibility=False)
    assert res_off.visibility[1].px_count_all is None and res_off.visibility[1].visible_fraction is None
    assert res_off.visibility[1].px_count_visib == res.visibility[1].px_count_visib
    res_some = Renderer([inside, behind]).render(K, CAM, visibility=[2])
    assert res_some.visibility[1].px_count_all is None and res_some.visibility[2].px_count_all == 0
    with pytest.raises(InputError, match="unknown instance ids"):
        Renderer([inside]).render(K, CAM, visibility=[5])


def test_visibility_when_object_straddles_the_camera_plane():
    # a big floor-like plane that extends behind the camera, partly hidden by a square
    floor = RenderInstance(1, quad(8.0), pose(rot_x(np.pi / 2), (0.0, 0.5, 0.0)))
    occluder = RenderInstance(2, quad(0.3), pose(t=(0.0, 0.4, 1.0)))
    res = Renderer([floor, occluder]).render(K_SMALL, CAM)
    alone = Renderer([floor]).render(K_SMALL, CAM)
    v = res.visibility[1]
    assert v.px_count_all == int((alone.instance_mask == 1).sum())
    assert 0.0 < v.visible_fraction < 1.0
    assert v.bbox_obj == alone.visibility[1].bbox_visib


def test_texture_quadrants_land_where_expected():
    tex = np.zeros((64, 64, 3), np.uint8)
    tex[:32, :32], tex[:32, 32:], tex[32:, :32], tex[32:, 32:] = (
        (255, 0, 0),
        (0, 255, 0),
        (0, 0, 255),
        (255, 255, 0),
    )
    # camera above the plane looking down world -z: image up = world +y = texture v up
    T_world_cam = pose(np.diag([1.0, -1.0, -1.0]), (0.0, 0.0, 1.0))
    for filt in ("nearest", "bilinear"):
        r = Renderer([RenderInstance(1, quad(2.0, texture=tex), np.eye(4))], ambient=1.0, texture_filter=filt)
        rgb = r.render(K, T_world_cam).rgb
        assert tuple(rgb[100, 100]) == (255, 0, 0)  # top-left: u = 0, v = 1 → texture row 0, col 0
        assert tuple(rgb[100, 540]) == (0, 255, 0)
        assert tuple(rgb[380, 100]) == (0, 0, 255)
        assert tuple(rgb[380, 540]) == (255, 255, 0)
    # bilinear blends the four colours at the centre of the texture
    centre = r.render(K, T_world_cam).rgb[239:241, 319:321].astype(int)
    assert np.all((centre > 0) & (centre < 255))


def test_vertex_colours_and_background():
    r = Renderer(
        [RenderInstance(1, quad(0.5, color=(0.2, 0.4, 0.6)), pose(t=(0, 0, 1)))],
        ambient=1.0,
        background=(10, 20, 30),
    )
    rgb = r.render(K, CAM).rgb
    assert tuple(rgb[240, 320]) == (51, 102, 153)
    assert tuple(rgb[0, 0]) == (10, 20, 30)
    grad = Renderer([], background=((0, 0, 0), (255, 255, 255))).render(K_SMALL, CAM).rgb
    assert tuple(grad[0, 0]) == (0, 0, 0) and tuple(grad[-1, 0]) == (255, 255, 255)


def test_face_towards_the_light_is_brighter_lambertian():
    grey = (0.5, 0.5, 0.5)
    light = (0.0, 0.0, -1.0)  # towards the camera, i.e. the light comes from behind the camera
    facing = RenderInstance(1, quad(0.3, color=grey), pose(rot_x(np.pi), (-0.3, 0.0, 1.5)))
    tilted = RenderInstance(2, quad(0.3, color=grey), pose(rot_y(np.pi + 1.0), (0.3, 0.0, 1.5)))
    res = Renderer([facing, tilted], ambient=0.3, light_dir_world=light, smooth_shading=False).render(K, CAM)
    a = res.rgb[res.instance_mask == 1].astype(float).mean(axis=0)
    b = res.rgb[res.instance_mask == 2].astype(float).mean(axis=0)
    assert a[0] > b[0]
    np.testing.assert_allclose(a, 127.5, atol=1.0)  # 255·0.5·(0.3 + 0.7·1)
    np.testing.assert_allclose(b, 255 * 0.5 * (0.3 + 0.7 * np.cos(1.0)), atol=1.0)
    # two-sided: the back of the facing quad (normal away from the camera) is lit the same
    back = RenderInstance(1, quad(0.3, color=grey), pose(t=(-0.3, 0.0, 1.5)))
    res_b = Renderer([back], ambient=0.3, light_dir_world=light).render(K, CAM)
    np.testing.assert_allclose(res_b.rgb[res_b.instance_mask == 1].mean(axis=0), 127.5, atol=1.0)


def test_smooth_shading_runs_and_matches_flat_on_a_plane():
    inst = RenderInstance(1, quad(0.5, color=(0.5, 0.5, 0.5)), pose(rot_x(np.pi + 0.3), (0, 0, 1)))
    flat = Renderer([inst]).render(K_SMALL, CAM).rgb
    smooth = Renderer([inst], smooth_shading=True).render(K_SMALL, CAM).rgb
    assert np.max(np.abs(flat.astype(int) - smooth.astype(int))) <= 1


def test_with_poses_equals_a_fresh_renderer():
    a = RenderInstance(1, box_with_parts(), pose(t=(0, 0, 1)))
    b = RenderInstance(2, quad(1.0, color=(0.1, 0.9, 0.1)), pose(rot_x(np.pi), (0, 0, 2)))
    r = Renderer([a, b])
    new_pose = pose(rot_y(0.5), (0.1, 0.0, 1.2))
    moved = r.with_poses({1: new_pose})
    fresh = Renderer([RenderInstance(1, a.mesh, new_pose), b])
    x, y = moved.render(K_SMALL, CAM), fresh.render(K_SMALL, CAM)
    np.testing.assert_array_equal(x.depth, y.depth)
    np.testing.assert_array_equal(x.rgb, y.rgb)
    assert x.visibility == y.visibility
    assert moved.build_seconds >= 0.0
    # the original is unchanged
    np.testing.assert_array_equal(r.render(K_SMALL, CAM).depth, Renderer([a, b]).render(K_SMALL, CAM).depth)
    with pytest.raises(InputError, match="unknown instance ids"):
        r.with_poses({9: new_pose})


def test_results_are_read_only_and_convenience_function():
    res = render_instances([RenderInstance(1, quad(0.5), pose(t=(0, 0, 1)))], K_SMALL, CAM, nthreads=1)
    with pytest.raises(ValueError, match="read-only"):
        res.depth[0, 0] = 1.0


@pytest.mark.parametrize("bad_id", [0, -3, 1.5, True])
def test_bad_instance_id(bad_id):
    with pytest.raises(InputError, match="instance_id"):
        RenderInstance(bad_id, quad(), np.eye(4))


def test_duplicate_instance_ids():
    with pytest.raises(InputError, match=r"unique; ids \[4\]"):
        Renderer([RenderInstance(4, quad(), np.eye(4)), RenderInstance(4, quad(), np.eye(4))])


def test_non_rigid_transforms():
    scaled = np.diag([2.0, 1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="orthonormal"):
        RenderInstance(1, quad(), scaled)
    r = Renderer([RenderInstance(1, quad(), np.eye(4))])
    with pytest.raises(InputError, match="T_world_cam"):
        r.render(K, scaled)
    with pytest.raises(InputError, match="shape"):
        r.render(K, np.eye(3))


def test_wrong_types():
    r = Renderer([RenderInstance(1, quad(), np.eye(4))])
    with pytest.raises(InputError, match="CameraIntrinsics"):
        r.render(K.K, CAM)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="TriangleMesh"):
        RenderInstance(1, "mesh", np.eye(4))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="RenderInstance"):
        Renderer([(1, quad(), np.eye(4))])  # type: ignore[list-item]
    with pytest.raises(InputError, match="ambient"):
        Renderer([], ambient=1.5)
    with pytest.raises(InputError, match="texture_filter"):
        Renderer([], texture_filter="cubic")
    with pytest.raises(InputError, match="background"):
        Renderer([], background=(1, 2))
    with pytest.raises(InputError, match="nthreads"):
        Renderer([], nthreads=-1)


def test_empty_mesh_is_legal_and_never_visible():
    empty = TriangleMesh(vertices=np.zeros((0, 3)), triangles=np.zeros((0, 3), dtype=np.int64))
    res = Renderer(
        [RenderInstance(1, empty, np.eye(4)), RenderInstance(2, quad(0.5), pose(t=(0, 0, 1)))]
    ).render(K_SMALL, CAM)
    assert res.visibility[1].px_count_all == 0 and res.visibility[1].visible_fraction == 0.0
    assert set(np.unique(res.instance_mask).tolist()) == {0, 2}


def test_bench_render_quick_smoke():
    from mvrec.sim.bench import bench_render

    calls = []
    out = bench_render(quick=True, rng=1, progress=lambda i, n: calls.append((i, n)))
    assert out["frames"] == 5 and out["objects"] == 10 and out["nthreads"] == 1
    assert out["ms_per_frame_median"] > 0 and out["ms_cast_median"] > 0
    assert calls[-1] == (5, 5)
    with pytest.raises(InputError, match="scene must be"):
        bench_render(scene="kitchen")


@pytest.mark.parametrize("ambient", ["bright", None])
def test_ambient_that_is_not_a_number_is_named(ambient):
    # "bright" and None raised float()'s ValueError / TypeError, without the argument's name.
    with pytest.raises(InputError, match=r"^ambient must be a number; got"):
        Renderer([], ambient=ambient)


@pytest.mark.parametrize(
    ("visibility", "message"),
    [
        (5, r"visibility must be True, False or a collection of instance ids; got int 5"),  # was TypeError
        (["a"], r"visibility\[0\] must be an instance id \(an integer ≥ 1\); got 'a'"),  # was ValueError
        ([1.5], r"visibility\[0\] must be an instance id \(an integer ≥ 1\); got 1.5"),  # was cut to 1
        ("1", r"visibility must be True, False or a collection of instance ids; got str '1'"),
    ],
)
def test_visibility_of_the_wrong_kind_is_named(visibility, message):
    r = Renderer([RenderInstance(1, quad(0.5), pose(t=(0, 0, 1)))], nthreads=1)
    with pytest.raises(InputError, match=message):
        r.render(K_SMALL, CAM, visibility=visibility)
    # ids as numpy integers (from an array of instance ids) are fine
    assert r.render(K_SMALL, CAM, visibility=np.array([1])).visibility[1].px_count_all is not None


def test_with_poses_needs_a_mapping():
    # A list raised IndexError: list index out of range.
    r = Renderer([RenderInstance(1, quad(0.5), pose(t=(0, 0, 1)))], nthreads=1)
    with pytest.raises(
        InputError, match=r"poses must be a mapping of instance id to a \(4, 4\) T_world_obj; got list"
    ):
        r.with_poses([pose(t=(0, 0, 2))])  # type: ignore[arg-type]
