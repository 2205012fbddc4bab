import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import (
    estimate_normals,
    even_stride,
    plane_basis,
    plane_ransac,
    radius_search,
    voxel_downsample,
)


def test_normals_of_a_plane_point_to_the_viewpoint(rng):
    xy = rng.uniform(-1, 1, size=(2000, 2))
    pts = np.c_[xy, np.full(len(xy), 2.0)]  # plane z = 2 seen from the origin
    n = estimate_normals(pts, k=20)
    assert np.allclose(n, [0, 0, -1], atol=1e-6)
    n_up = estimate_normals(pts, k=20, viewpoint=[0, 0, 5])
    assert np.allclose(n_up, [0, 0, 1], atol=1e-6)


def test_voxel_downsample_centroids_and_mapping(rng):
    pts = rng.random((5000, 3))
    cent, col, idx = voxel_downsample(pts, 0.25, colors=pts)
    assert len(cent) == 64  # a 4×4×4 grid over the unit cube
    assert np.allclose(col, cent)
    for j in (0, 17, 63):
        assert np.allclose(cent[j], pts[idx == j].mean(axis=0))


def test_radius_search_matches_brute_force(rng):
    pts = rng.random((500, 3))
    q = rng.random((20, 3))
    got = radius_search(pts, q, 0.2)
    for qi, ix in zip(q, got, strict=True):
        want = np.flatnonzero(np.linalg.norm(pts - qi, axis=1) <= 0.2)
        assert np.array_equal(ix, want)


def test_bad_input():
    with pytest.raises(InputError, match="drop NaN points first"):
        voxel_downsample([[np.nan, 0, 0]], 0.1)
    with pytest.raises(InputError, match="voxel_size must be > 0"):
        voxel_downsample([[0, 0, 0]], 0.0)
    with pytest.raises(InputError, match="k must be an integer ≥ 3; got 2"):
        estimate_normals(np.zeros((10, 3)), k=2)


def test_read_only_arrays_reach_open3d(rng):
    # Our frozen values hold read-only arrays; Open3D's vectors refuse those unless copied.
    from mvrec.geometry import PointCloud, TriangleMesh

    pts = rng.normal(size=(60, 3))
    pts.setflags(write=False)
    n = estimate_normals(pts, k=10)
    assert n.shape == (60, 3)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    cloud = PointCloud(points=pts)
    assert len(cloud.to_open3d().points) == 60
    mesh = TriangleMesh(vertices=np.eye(3), triangles=np.array([[0, 1, 2]]))
    assert not mesh.vertices.flags.writeable
    assert len(mesh.to_open3d().triangles) == 1


def test_even_stride_keeps_at_most_the_count_evenly():
    rows = np.arange(3001)
    out = even_stride(rows, 1000)
    assert len(out) <= 1000 and out[0] == 0 and np.all(np.diff(out) == 4)  # ceil(3001 / 1000)
    assert np.array_equal(even_stride(rows, 5000), rows)  # fewer rows than the count: all
    with pytest.raises(InputError, match="at_most"):
        even_stride(rows, 0)


def test_plane_ransac_finds_the_largest_plane_and_repeats_itself(rng):
    # A floor (z = 0.1, 3,000 points, ±2 mm), a smaller wall (x = 1, 1,000 points) and
    # 1,000 uniform outliers: the floor wins, with its inliers and a least-squares normal.
    floor = np.column_stack([rng.uniform(-1, 1, (3000, 2)), 0.1 + rng.uniform(-0.002, 0.002, 3000)])
    wall = np.column_stack([np.ones(1000), rng.uniform(-1, 1, (1000, 2))])
    pts = np.vstack([floor, wall, rng.uniform(-1, 1, (1000, 3))])
    n, d, inl = plane_ransac(pts, 0.01, iterations=300, rng=7, up=(0.0, 0.0, 1.0))
    assert n @ [0.0, 0.0, 1.0] > 0.9999 and d == pytest.approx(-0.1, abs=1e-3)
    assert set(range(3000)) <= set(inl.tolist()) and len(inl) < 3000 + 40  # the outliers near it
    # Same seed, same result, call after call; the triples given are the candidates tried.
    for _ in range(5):
        again = plane_ransac(pts, 0.01, iterations=300, rng=7, up=(0.0, 0.0, 1.0))
        assert np.array_equal(again[0], n) and again[1] == d and np.array_equal(again[2], inl)
    on_wall = plane_ransac(pts, 0.01, triples=[[3000, 3001, 3002]])
    assert abs(on_wall[0][0]) > 0.9999 and set(range(3000, 4000)) <= set(on_wall[2].tolist())
    # Only candidates within max_angle of up: the wall is never one of them.
    assert plane_ransac(pts, 0.01, up=(0.0, 0.0, 1.0), max_angle=0.3, triples=[[3000, 3001, 3002]]) is None
    # Repeated or collinear triples are no candidates.
    line = np.column_stack([np.linspace(0, 1, 10), np.zeros(10), np.zeros(10)])
    assert plane_ransac(line, 0.01, iterations=50, rng=0) is None
    with pytest.raises(InputError, match="distance"):
        plane_ransac(pts, -1.0)
    with pytest.raises(
        InputError, match=r"triples must hold point indices 0\.\.4999; got \[5000\.0, -1\.0\]"
    ):
        plane_ransac(pts, 0.01, triples=[[0, 1, 5000], [0, 1, -1]])
    with pytest.raises(InputError, match="up must be a non-zero vector"):
        plane_ransac(pts, 0.01, up=(0.0, 0.0, 0.0))


def _packed_voxel_downsample(points, size):
    """voxel_downsample as it was before the overflow fix (one packed int64 key per point):
    the reference its output on ordinary clouds must equal, point for point."""
    key = np.floor(points / size).astype(np.int64)
    key -= key.min(axis=0)
    dims = key.max(axis=0) + 1
    lin = (key[:, 0] * dims[1] + key[:, 1]) * dims[2] + key[:, 2]
    _, inverse, counts = np.unique(lin, return_inverse=True, return_counts=True)
    m = len(counts)
    cent = np.stack([np.bincount(inverse, points[:, i], m) for i in range(3)], axis=1) / counts[:, None]
    return cent, inverse.astype(np.int64)


def _ordinary_clouds(rng):
    """A depth frame back-projected (640 × 480, 0.5–4 m), a room of 5 m with its walls, and a
    tabletop cloud far from the origin (a map frame), each with the voxel sizes used on it."""
    from mvrec.geometry import CameraIntrinsics, points_from_depth

    depth = rng.uniform(0.5, 4.0, (480, 640)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.1] = 0.0
    frame = points_from_depth(depth, CameraIntrinsics.default()).reshape(-1, 3)
    frame = frame[np.all(np.isfinite(frame), axis=1)]
    room = np.concatenate(
        [
            rng.uniform([-2.5, -2.5, 0.0], [2.5, 2.5, 2.6], (40_000, 3)),
            np.c_[
                rng.uniform(-2.5, 2.5, (5000, 1)), np.full((5000, 1), -2.5), rng.uniform(0, 2.6, (5000, 1))
            ],
        ]
    )
    far = rng.normal([512_345.6, -4_321_987.0, 12.0], 0.3, (20_000, 3))
    return [(frame, (0.005, 0.01, 0.02)), (room, (0.002, 0.02, 0.1)), (far, (0.003, 0.01))]


def test_voxel_downsample_equals_the_packed_key_on_ordinary_clouds(rng, monkeypatch):
    import mvrec.geometry.pointcloud as pc

    for points, sizes in _ordinary_clouds(rng):
        for size in sizes:
            want_c, want_i = _packed_voxel_downsample(points, size)
            cent, _, idx = voxel_downsample(points, size)
            assert np.array_equal(idx, want_i) and np.array_equal(cent, want_c), size
            # the (x, y, z)-triple grouping, used where the packed key would overflow, gives
            # the same points in the same order
            monkeypatch.setattr(pc, "_MAX_PACKED_VOXELS", 0)
            cent, _, idx = voxel_downsample(points, size)
            monkeypatch.undo()
            assert np.array_equal(idx, want_i) and np.array_equal(cent, want_c), size


def test_voxel_downsample_keeps_voxels_apart_beyond_two_million_per_axis():
    # 2²² voxels of 0.5 m along each axis (a 2,100 km box): the packed key (ix·2⁴⁴ + iy·2²² + iz)
    # wraps at ix = 2²⁰, so the voxel 524 km along x shared the origin's key and the two points
    # were averaged into one 262 km from either.
    side = (2**22 - 1) * 0.5
    pts = np.array([[0.0, 0.0, 0.0], [2**20 * 0.5, 0.0, 0.0], [side, side, side]])
    cent, _, idx = voxel_downsample(pts, 0.5)
    assert idx.tolist() == [0, 1, 2]
    assert np.array_equal(cent, pts)


def test_voxel_downsample_refuses_a_voxel_too_small_for_an_index():
    with pytest.raises(
        InputError, match=r"voxel_size 1e-18 m is too small for these points: they reach 5e\+18 voxels"
    ):
        voxel_downsample([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]], 1e-18)


@pytest.mark.data
def test_voxel_downsample_equals_the_packed_key_on_real_scenes(data_dir):
    # Two Kinect table-top scenes of the mOSD subset (one organised, one not) at the voxel
    # sizes the segmentation and the feature pipelines use.
    from mvrec.data import read_pcd

    for name in ("test0", "test43"):
        points = read_pcd(data_dir / "osd_mosd_subset" / "test" / f"{name}.pcd").finite().points
        for size in (0.003, 0.005, 0.02):
            want_c, want_i = _packed_voxel_downsample(points, size)
            cent, _, idx = voxel_downsample(points, size)
            assert np.array_equal(idx, want_i) and np.array_equal(cent, want_c), (name, size)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        # each raised NumPy's or Python's own error, or was cut to an integer silently
        (lambda p: estimate_normals(p, k="10"), "k must be an integer ≥ 3; got '10'"),
        (lambda p: estimate_normals(p, k=None), "k must be an integer ≥ 3; got None"),
        (lambda p: estimate_normals(p, k=10.7), r"k must be an integer ≥ 3; got 10\.7"),
        (lambda p: even_stride(p, "4"), "at_most must be an integer ≥ 1; got '4'"),
        (lambda p: even_stride(p, 2.5), r"at_most must be an integer ≥ 1; got 2\.5"),
        (lambda p: plane_ransac(p, 0.01, iterations=None), "iterations must be an integer ≥ 1; got None"),
        (
            lambda p: plane_ransac(p, 0.01, iterations=9.5, rng=0),
            r"iterations must be an integer ≥ 1; got 9\.5",
        ),
        (
            lambda p: plane_ransac(p, 0.01, score_points=0, rng=0),
            "score_points must be an integer ≥ 1; got 0",
        ),
        (lambda p: plane_ransac(p, 0.01, score_points="all", rng=0), "score_points must be an integer ≥ 1"),
    ],
)
def test_counts_are_checked(rng, call, match):
    with pytest.raises(InputError, match=match):
        call(rng.random((50, 3)))


def test_whole_float_counts_still_work(rng):
    pts = rng.random((50, 3))
    assert np.array_equal(estimate_normals(pts, k=10.0), estimate_normals(pts, k=10))
    assert np.array_equal(even_stride(pts, 4.0), even_stride(pts, 4))


def _unit(v):
    """``v`` (3,) or each row of ``v`` (n, 3) divided by its length."""
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


#: The axes, both sides of the |n_x| = 0.9 switch, and normals a hair off an axis.
NEAR_AXIS = [
    *np.eye(3),
    *-np.eye(3),
    _unit([0.9, np.sqrt(1 - 0.81), 0.0]),
    _unit([np.nextafter(0.9, 0.0), np.sqrt(1 - 0.81), 0.0]),
    _unit([-0.9, 0.0, np.sqrt(1 - 0.81)]),
    _unit([1.0, 1e-12, 0.0]),
    _unit([1e-12, 1.0, 1e-12]),
    _unit([1e-15, 1e-15, -1.0]),
]


def _check_frame(n, e1, e2):
    frame = np.stack([e1, e2, n])
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-12)  # orthonormal
    np.testing.assert_allclose(np.cross(e1, e2), n, atol=1e-12)  # right-handed: e1 × e2 = n
    assert e1.dtype == e2.dtype == np.float64 and e1.shape == e2.shape == (3,)


def test_plane_basis_is_a_right_handed_orthonormal_frame(rng):
    for n in [*_unit(rng.normal(size=(200, 3))), *NEAR_AXIS]:
        _check_frame(n, *plane_basis(n))


def test_plane_basis_near_an_axis():
    for n in NEAR_AXIS:
        e1, e2 = plane_basis(n)
        _check_frame(n, e1, e2)
        assert np.all(np.isfinite(e1)) and np.all(np.isfinite(e2))
    # which axis the first vector is crossed with switches at |n_x| = 0.9
    assert plane_basis([0.0, 0.0, 1.0])[0].tolist() == [0.0, 1.0, 0.0]  # n × x̂
    assert plane_basis([1.0, 0.0, 0.0])[0].tolist() == [0.0, 0.0, 1.0]  # n × ŷ


def test_plane_basis_uses_a_unit_normal_bit_for_bit(rng):
    """The construction the segmentation, CAT segmentation and part hypotheses each wrote out."""
    for n in [*_unit(rng.normal(size=(50, 3))), *NEAR_AXIS]:
        want1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        want1 /= np.linalg.norm(want1)
        e1, e2 = plane_basis(n)
        np.testing.assert_array_equal(e1, want1)
        np.testing.assert_array_equal(e2, np.cross(n, want1))


def test_plane_basis_normalises_a_normal_of_another_length(rng):
    for n in _unit(rng.normal(size=(20, 3))):
        for scale in (1e-6, 3.0, 1 + 1e-6):
            for got, want in zip(plane_basis(scale * n), plane_basis(n), strict=True):
                np.testing.assert_allclose(got, want, atol=1e-12)
    _check_frame(_unit([0, 0, 2]), *plane_basis([0, 0, 2]))  # a list of ints


@pytest.mark.parametrize(
    ("normal", "match"),
    [
        (
            [0.0, 0.0, 0.0],
            r"normal must be a non-zero vector \(the plane's normal\); got \[0\.0, 0\.0, 0\.0\]",
        ),
        ([1e-13, 0.0, 0.0], "normal must be a non-zero vector"),
        ([0.0, np.nan, 1.0], "normal must be finite; 1 of 3 values are NaN or inf"),
        ([np.inf, 0.0, 0.0], "normal must be finite"),
        ([0.0, 1.0], r"normal must have shape \(3\); got \(2,\)"),
        ([[0.0, 0.0, 1.0]], r"normal must have shape \(3\); got \(1, 3\)"),
        ("up", "normal must be convertible to a float64 array"),
    ],
)
def test_plane_basis_bad_normal(normal, match):
    with pytest.raises(InputError, match=match):
        plane_basis(normal)
