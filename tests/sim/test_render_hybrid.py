"""Hybrid renderer (numpy rasterisation + Embree at edges) against one Embree ray per pixel."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, TriangleMesh
from mvrec.sim import _raster
from mvrec.sim.render import Renderer, RenderInstance, RenderResult, _closed_orientation, _label_stats

K = CameraIntrinsics.default()
K_SMALL = CameraIntrinsics(fx=100.0, fy=100.0, cx=39.5, cy=29.5, width=80, height=60)


def _look_at(eye, target) -> np.ndarray:
    from mvrec.sim.bench import _look_at

    return _look_at(np.asarray(eye, float), np.asarray(target, float))


def assert_equivalent(a: RenderResult, b: RenderResult) -> None:
    """Same frame up to floating-point detail (the brief's equivalence criteria)."""
    n_px = a.depth.size
    hit_a, hit_b = a.depth > 0, b.depth > 0
    assert np.count_nonzero(hit_a != hit_b) <= max(2, n_px // 10_000)
    both = hit_a & hit_b
    # Embree's single-precision hits drift by ~1e-5 m at grazing incidence; the rasteriser's
    # double-precision depth is the exact one there.
    np.testing.assert_allclose(a.depth[both], b.depth[both], rtol=1e-5, atol=1e-5)
    assert np.count_nonzero(a.instance_mask != b.instance_mask) <= max(2, n_px // 10_000)
    assert np.count_nonzero(a.part_mask != b.part_mask) <= max(2, n_px // 10_000)
    d = np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max(axis=2)
    assert np.count_nonzero(d > 1) <= max(2, n_px // 10_000)  # texture lookups at texel edges
    assert d.mean() < 0.05
    assert a.visibility.keys() == b.visibility.keys()
    for iid, va in a.visibility.items():
        vb = b.visibility[iid]
        assert abs(va.px_count_visib - vb.px_count_visib) <= 2 + va.px_count_visib // 1000
        if va.px_count_all is None:
            assert vb.px_count_all is None
            continue
        assert vb.px_count_all is not None
        assert abs(va.px_count_all - vb.px_count_all) <= 2 + va.px_count_all // 1000
        assert va.visible_fraction == pytest.approx(vb.visible_fraction, abs=2e-3)
        for ba, bb in ((va.bbox_obj, vb.bbox_obj), (va.bbox_visib, vb.bbox_visib)):
            assert np.max(np.abs(np.subtract(ba, bb))) <= 1


@pytest.fixture(scope="module")
def library_scene() -> list[RenderInstance]:
    from mvrec.sim.bench import _library_scene

    meshes = _library_scene(np.random.default_rng(0))
    return [RenderInstance(i + 1, m, T) for i, (m, T) in enumerate(meshes)]


@pytest.mark.parametrize("angle", [0.0, 1.1, 2.4])
def test_hybrid_equals_raycast_on_the_bench_table_scene(library_scene, angle):
    eye = (1.3 * np.cos(angle), 1.3 * np.sin(angle), 1.25 + 0.1 * np.sin(3 * angle))
    T = _look_at(eye, (0.0, 0.0, 0.75))
    ids = [i.instance_id for i in library_scene[1:]]  # the floor (id 1) is background
    ray = Renderer(library_scene, nthreads=1, method="raycast").render(K, T, visibility=ids)
    hyb = Renderer(library_scene, nthreads=1).render(K, T, visibility=ids)
    assert_equivalent(ray, hyb)
    assert hyb.timings["cast"] >= 0 and "raster" in hyb.timings
    # Most pixels are decided without a ray: the timing split says so too.
    assert (hyb.instance_mask > 0).mean() > 0.3


def test_hybrid_equals_raycast_when_the_floor_fills_the_frame(library_scene):
    # ≥ 75 % of the pixels hit: per-pixel work runs over the whole frame, not the hits
    T = _look_at((0.9, 0.3, 1.6), (0.0, 0.0, 0.75))
    ids = [i.instance_id for i in library_scene[1:]]
    ray = Renderer(library_scene, nthreads=1, method="raycast").render(K, T, visibility=ids)
    hyb = Renderer(library_scene, nthreads=1).render(K, T, visibility=ids)
    assert (hyb.depth > 0).mean() > 0.75
    assert_equivalent(ray, hyb)


def test_label_stats_equal_a_per_label_scan(rng):
    labels = rng.integers(0, 5, (37, 53))
    labels[:, 20:30] = 2  # long runs as well as single pixels
    labels[5:9] = 4  # label 4 = n: ignored
    counts, boxes = _label_stats(labels, 4)
    ids = np.array([7, 3, 11, 5], dtype=np.int32)  # the same image as instance ids, 0 = none
    id_img = np.append(ids, 0)[labels].astype(np.int32)
    counts_id, boxes_id = _label_stats(id_img, 4, ids)
    for k in range(4):
        rows, cols = np.nonzero(labels == k)
        assert counts[k] == counts_id[k] == len(rows)
        expected = (cols.min(), rows.min(), cols.max() - cols.min() + 1, rows.max() - rows.min() + 1)
        assert boxes[k] == boxes_id[k] == expected
    empty, none = _label_stats(np.full((4, 6), 4), 4)
    assert list(empty) == [0] * 4 and none == [(-1, -1, -1, -1)] * 4


def _box(size=(0.2, 0.2, 0.2), center=(0.0, 0.0, 0.0)) -> TriangleMesh:
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_box(*size)
    m.translate(np.asarray(center) - np.asarray(size) / 2)
    return TriangleMesh(vertices=np.asarray(m.vertices), triangles=np.asarray(m.triangles))


def _quad(size: float) -> TriangleMesh:
    s = size / 2
    v = np.array([[-s, -s, 0], [s, -s, 0], [s, s, 0], [-s, s, 0]], dtype=float)
    return TriangleMesh(vertices=v, triangles=np.array([[0, 1, 2], [0, 2, 3]]))


@pytest.mark.parametrize(
    "eye, target",
    [
        ((0.0, -1.5, 0.6), (0.0, 0.0, 0.1)),  # ordinary view from outside
        ((0.0, -0.02, 0.05), (1.0, 0.2, 0.05)),  # camera inside the big box: no back-face culling
        ((0.05, -0.3, 0.02), (0.0, 2.0, 0.0)),  # floor almost edge-on, straddling the camera
    ],
)
def test_hybrid_equals_raycast_in_awkward_views(eye, target):
    T_floor = np.eye(4)
    insts = [
        RenderInstance(1, _quad(8.0), T_floor),  # floor plane through the world origin
        RenderInstance(2, _box((0.3, 0.2, 0.25), (0.1, 0.1, 0.125)), np.eye(4)),
        RenderInstance(3, _box((1.0, 1.0, 1.0), (0.0, 0.0, 0.3)), np.eye(4)),  # room-sized box
        RenderInstance(4, _box((0.05, 0.05, 0.05), (-0.2, -0.1, 0.1)), np.eye(4)),
    ]
    T = _look_at(eye, target)
    for K_ in (K_SMALL, CameraIntrinsics.default(160, 120)):
        a = Renderer(insts, method="raycast").render(K_, T)
        b = Renderer(insts).render(K_, T)
        assert_equivalent(a, b)


def test_closed_orientation_of_meshes():
    box = _box()
    assert _closed_orientation(box.vertices.astype(np.float32), box.triangles.astype(np.uint32)) == 1
    flipped = box.triangles[:, ::-1].astype(np.uint32)
    assert _closed_orientation(box.vertices.astype(np.float32), flipped) == -1
    quad = _quad(1.0)
    assert _closed_orientation(quad.vertices.astype(np.float32), quad.triangles.astype(np.uint32)) == 0
    # two boxes with opposite orientations: mixed, so no culling
    two = np.concatenate([box.triangles, box.triangles[:, ::-1] + 8]).astype(np.uint32)
    verts = np.concatenate([box.vertices, box.vertices + 1.0]).astype(np.float32)
    assert _closed_orientation(verts, two) == 0


def test_rasterize_square_depth_and_band():
    # A square facing the camera at z = 2 covering pixels whose centres are well inside.
    s = 0.25
    v = np.array([[-s, -s, 2.0], [s, -s, 2.0], [s, s, 2.0], [-s, s, 2.0]])
    tris = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.intp)
    fr = _raster.rasterize(v, tris, K)
    covered = fr.zbuf != _raster.NO_FRAGMENT
    depth = (fr.zbuf[covered] >> np.uint64(32)).astype(np.uint32).view(np.float32)
    np.testing.assert_allclose(depth, 2.0, rtol=1e-6)
    band = np.zeros(K.width * K.height, bool)
    band[fr.band_pixels] = True
    expected = 2 * int(np.floor(65.625 + 0.5))  # pixel centres within ±65.625 px of the centre
    rows = np.flatnonzero((covered | band).reshape(K.height, K.width).any(axis=1))
    assert len(rows) == expected
    # the shared diagonal passes through pixel centres: those are left to the ray caster
    assert 0 < band.sum() < 300
    assert fr.offsets[-1] == len(fr.pixels) and fr.band_offsets[-1] == len(fr.band_pixels)
    # skip removes a triangle entirely
    fr1 = _raster.rasterize(v, tris, K, skip=np.array([True, False]))
    assert fr1.offsets[1] == 0 and len(fr1.pixels) < len(fr.pixels)


def test_merge_of_sorted_pairs_equals_np_insert(rng):
    for _ in range(200):
        front = np.sort(rng.integers(0, 50, rng.integers(0, 40)))
        free = np.setdiff1d(np.arange(50), front)
        straddle = np.sort(rng.choice(free, size=int(rng.integers(0, min(20, len(free)) + 1)), replace=False))
        straddle = np.repeat(straddle, rng.integers(1, 4, len(straddle)))  # several rows each
        got = _raster._merge_sorted((front, front * 10), (straddle, straddle * 10))
        at = np.searchsorted(front, straddle, side="right")
        for g, a, b in zip(got, (front, front * 10), (straddle, straddle * 10), strict=True):
            np.testing.assert_array_equal(g, np.insert(a, at, b))


def test_method_is_validated_and_kept_by_with_poses():
    with pytest.raises(InputError, match="method must be"):
        Renderer([], method="zbuffer")
    r = Renderer([RenderInstance(1, _box(), np.eye(4))], method="raycast")
    assert r.with_poses({1: np.eye(4)}).method == "raycast"
