import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import estimate_normals, even_stride, radius_search, voxel_downsample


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
    with pytest.raises(InputError, match="k must be ≥ 3"):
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
