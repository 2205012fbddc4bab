"""Keypoints of the featint front end: distance filter, organised normals, uniform/ISS, lifting."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, points_from_depth
from mvrec.perception.keypoints import (
    curvature,
    distance_filter,
    iss_keypoints,
    lift_pixels,
    organised_normals,
    uniform_keypoints,
)

K = CameraIntrinsics.default(80, 60)


def _plane_depth(z0: float, slope: float = 0.0) -> np.ndarray:
    """Depth of the plane z = z0 + slope * x seen by K (solved per pixel)."""
    u = np.arange(K.width)[None, :] * np.ones((K.height, 1))
    a = (u - K.cx) / K.fx  # x = a z
    return (z0 / (1.0 - slope * a)).astype(np.float32)


def test_distance_filter_cuts_along_the_optical_axis() -> None:
    pts = np.array([[0.0, 0.0, 1.0], [3.0, 0.0, 2.4], [0.0, 0.0, 2.6], [np.nan, 0, 0], [0.0, 0.0, -1.0]])
    out = distance_filter(pts, 2.5)
    keep = np.all(np.isfinite(out), axis=1)
    # the second point is 3.8 m away but only 2.4 m along z: kept (paper §III-C)
    assert keep.tolist() == [True, True, False, False, False]
    assert np.isnan(pts[3, 0]) and pts[2, 2] == 2.6  # input untouched


def test_distance_filter_keeps_an_organised_cloud_organised() -> None:
    depth = np.full((K.height, K.width), 3.0, dtype=np.float32)
    depth[:, :10] = 1.0
    out = distance_filter(points_from_depth(depth, K))
    assert out.shape == (K.height, K.width, 3)
    assert np.isfinite(out[:, :10]).all() and np.isnan(out[:, 10:]).all()


def test_distance_filter_rejects_bad_shapes() -> None:
    with pytest.raises(InputError, match="shape"):
        distance_filter(np.zeros((4, 2)))
    with pytest.raises(InputError, match="max_depth"):
        distance_filter(np.zeros((4, 3)), -1.0)


def test_normals_of_a_slanted_plane_face_the_sensor() -> None:
    slope = 0.5
    pts = points_from_depth(_plane_depth(1.0, slope), K)
    n = organised_normals(pts, window=5)
    ok = np.all(np.isfinite(n), axis=2)
    assert ok.mean() > 0.8
    true = np.array([slope, 0.0, -1.0]) / np.hypot(slope, 1.0)  # normal of z - slope x = 1, towards 0
    assert np.allclose(n[ok], true, atol=1e-6)
    assert np.all(np.einsum("ij,ij->i", n[ok], -pts[ok]) > 0)


def test_normals_do_not_smooth_across_a_depth_jump() -> None:
    depth = _plane_depth(1.0)
    depth[:, K.width // 2 :] = 1.5  # a step of 0.5 m, far above max_depth_change
    n = organised_normals(points_from_depth(depth, K), window=7, max_depth_change=0.02)
    ok = np.all(np.isfinite(n), axis=2)
    # both sides are fronto-parallel planes: even next to the step the normal is (0, 0, -1)
    assert ok[:, K.width // 2 - 2 : K.width // 2 + 2].any()
    assert np.allclose(n[ok], [0.0, 0.0, -1.0], atol=1e-9)


def test_normals_are_nan_without_depth() -> None:
    depth = _plane_depth(1.0)
    depth[20:30, 20:30] = 0.0
    n = organised_normals(points_from_depth(depth, K))
    assert np.isnan(n[20:30, 20:30]).all()
    with pytest.raises(InputError, match="odd"):
        organised_normals(points_from_depth(depth, K), window=4)


@pytest.mark.parametrize("bad", [2.0, -0.5, float("nan")])
def test_normals_refuse_a_support_fraction_outside_0_1(bad: float) -> None:
    """min_support = 2 (a count, not a fraction) gave a cloud without a single normal, silently."""
    pts = points_from_depth(_plane_depth(1.0), K)
    with pytest.raises(InputError, match="min_support"):
        organised_normals(pts, min_support=bad)
    assert np.isfinite(organised_normals(pts, min_support=1.0)[30, 40]).all()  # full support: fine
    with pytest.raises(InputError, match="organised"):
        organised_normals(np.zeros((10, 3)))


def _reference_normals(p: np.ndarray, w: int, dz_max: float, min_support: float) -> np.ndarray:
    """The rule of organised_normals pixel by pixel (slow, plain loops)."""
    H, W = p.shape[:2]
    valid = np.all(np.isfinite(p), axis=2)
    out = np.full((H, W, 3), np.nan)
    h = w // 2
    for y in range(H):
        for x in range(W):
            if not valid[y, x]:
                continue
            gu, gv, cu, cv = np.zeros(3), np.zeros(3), 0, 0
            for yy in range(max(y - h, 0), min(y + h + 1, H)):
                for xx in range(max(x - h, 0), min(x + h + 1, W)):
                    if 0 < xx < W - 1 and valid[yy, xx + 1] and valid[yy, xx - 1]:
                        d = p[yy, xx + 1] - p[yy, xx - 1]
                        if abs(d[2]) <= dz_max:
                            gu, cu = gu + d, cu + 1
                    if 0 < yy < H - 1 and valid[yy + 1, xx] and valid[yy - 1, xx]:
                        d = p[yy + 1, xx] - p[yy - 1, xx]
                        if abs(d[2]) <= dz_max:
                            gv, cv = gv + d, cv + 1
            n = np.cross(gu, gv)
            if min(cu, cv) < min_support * w * w or np.linalg.norm(n) <= 1e-12:
                continue
            n = n / np.linalg.norm(n)
            out[y, x] = -n if n @ p[y, x] > 0 else n
    return out


def test_normals_equal_the_pixel_by_pixel_rule(rng: np.random.Generator) -> None:
    k = CameraIntrinsics.default(24, 18)
    yy, xx = np.mgrid[0 : k.height, 0 : k.width]
    depth = (1.0 + 0.002 * xx + 0.05 * np.sin(yy / 3.0)).astype(np.float32)
    depth[:, 15:] += 0.3  # a jump
    depth[rng.random(depth.shape) < 0.08] = 0.0  # holes
    pts = points_from_depth(depth, k)
    got = organised_normals(pts, window=5)
    want = _reference_normals(pts, 5, 0.02, 0.25)
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    assert np.isfinite(want).mean() > 0.5
    np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], rtol=0, atol=1e-12)


def test_uniform_keypoints_pick_the_point_nearest_each_voxel_centroid() -> None:
    pts = np.array(
        [[0.001, 0.001, 0.001], [0.009, 0.009, 0.009], [0.004, 0.006, 0.005], [0.015, 0.001, 0.001]]
    )
    idx = uniform_keypoints(pts, 0.01)
    # voxel 0 holds points 0, 1, 2 (centroid ≈ (0.0047, 0.0053, 0.005)): point 2; voxel 1: point 3
    assert idx.tolist() == [2, 3]
    assert uniform_keypoints(np.zeros((0, 3)), 0.01).size == 0


def test_uniform_keypoints_one_per_occupied_voxel(rng: np.random.Generator) -> None:
    pts = rng.random((2000, 3)) * 0.1
    idx = uniform_keypoints(pts, 0.02)
    cells = {tuple(c) for c in np.floor(pts / 0.02).astype(int)}
    assert len(idx) == len(cells) and len(np.unique(idx)) == len(idx)


def test_uniform_keypoints_keep_voxels_apart_beyond_two_million_per_axis() -> None:
    # uniform_keypoints packed its voxel key as voxel_downsample did before f091439: with 2²²
    # voxels of 0.5 m per axis the key wrapped at ix = 2²⁰, the voxel 524 km along x shared
    # the origin's, and one of the two points was dropped as its voxel's second point.
    side = (2**22 - 1) * 0.5
    pts = np.array([[0.0, 0.0, 0.0], [2**20 * 0.5, 0.0, 0.0], [side, side, side]])
    assert uniform_keypoints(pts, 0.5).tolist() == [0, 1, 2]
    with pytest.raises(InputError, match=r"leaf 1e-18 m is too small for these points"):
        uniform_keypoints(np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]]), 1e-18)


def _cube_surface(rng: np.random.Generator, n: int = 6000, side: float = 0.1) -> np.ndarray:
    face = rng.integers(0, 6, n)
    uv = rng.random((n, 2)) * side
    p = np.zeros((n, 3))
    axis, sign = face % 3, face // 3
    for a in range(3):
        sel = axis == a
        others = [b for b in range(3) if b != a]
        p[sel, a] = sign[sel] * side
        p[np.ix_(sel, others)] = uv[sel]
    return p


def test_iss_finds_keypoints_of_the_cloud(rng: np.random.Generator) -> None:
    pts = _cube_surface(rng)
    pts.setflags(write=False)  # e.g. a DenseCloud's points
    idx = iss_keypoints(pts, salient_radius=0.02, non_max_radius=0.02)
    assert 0 < len(idx) < len(pts)
    assert np.all(np.diff(idx) > 0) and idx.max() < len(pts)
    assert iss_keypoints(np.zeros((0, 3))).size == 0


def test_lift_pixels_takes_the_point_of_the_pixel_and_drops_missing_depth() -> None:
    depth = _plane_depth(1.2)
    depth[10, 20] = 0.0
    pts = points_from_depth(depth, K)
    nrm = organised_normals(pts, window=3)
    uv = np.array([[5.2, 7.7], [20.0, 10.0], [-3.0, 4.0], [40.4, 30.6]])
    kept, p3, n3 = lift_pixels(uv, pts, nrm)
    assert kept.tolist() == [0, 3]  # no depth at (20, 10); (-3, 4) is outside the image
    assert np.array_equal(p3[0], pts[8, 5]) and np.array_equal(p3[1], pts[31, 40])
    assert np.allclose(p3[:, 2], depth[[8, 31], [5, 40]])
    assert np.isfinite(n3).all()
    with pytest.raises(InputError, match="normals_org"):
        lift_pixels(uv, pts, nrm[:, :5])


def test_curvature_is_zero_on_a_plane_and_large_at_a_corner(rng: np.random.Generator) -> None:
    plane = np.column_stack([rng.random((3000, 2)) * 0.2, np.full(3000, 1.0)])
    assert np.allclose(curvature(plane[:20], plane, 0.04), 0.0, atol=1e-12)
    cube = _cube_surface(rng, n=20000)
    corner, face = np.array([[0.0, 0.0, 0.0]]), np.array([[0.05, 0.05, 0.0]])
    c = curvature(np.vstack([corner, face]), cube, 0.04)
    assert c[0] > 0.1 and c[1] < 1e-6  # V4R's planar threshold 0.02 keeps the corner only
    assert curvature(np.array([[5.0, 5.0, 5.0]]), cube, 0.04).tolist() == [0.0]
