import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import PointCloud, TriangleMesh, yaw_transform


def _tetra(parts=False):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    kw = {"triangle_parts": [0, 0, 1, 1], "part_names": ("a", "b")} if parts else {}
    return TriangleMesh(vertices=v, triangles=f, **kw)


def test_derived_values():
    m = _tetra()
    assert m.n_vertices == 4 and m.n_triangles == 4
    assert np.allclose(m.extent, [1, 1, 1])
    assert np.isclose(m.diameter, np.sqrt(2))
    assert np.isclose(m.triangle_areas().sum(), 1.5 + np.sqrt(3) / 2)
    # outward normals: every face normal points away from the centroid
    cent = m.vertices.mean(axis=0)
    face_centres = m.vertices[m.triangles].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", m.triangle_normals(), face_centres - cent) > 0)


def test_arrays_are_read_only_and_caller_array_untouched():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    m = TriangleMesh(vertices=v, triangles=[[0, 1, 2]])
    with pytest.raises(ValueError, match="read-only"):
        m.vertices[0, 0] = 5.0
    v[0, 0] = 7.0  # the caller's array stays writable and the mesh keeps its own copy
    assert m.vertices[0, 0] == 0.0


def test_parts_concatenate_and_hash():
    m = _tetra(parts=True)
    assert m.part("b").n_triangles == 2
    both = TriangleMesh.concatenate([m, m.transformed(yaw_transform(0.5, [2, 0, 0]))])
    assert both.n_triangles == 8 and both.part_names == ("a", "b")
    assert m.content_hash() == _tetra(parts=True).content_hash()
    assert m.content_hash() != m.transformed(yaw_transform(0.1)).content_hash()


def test_sample_points_lie_on_the_surface():
    m = _tetra()
    pts, nrm = m.sample_points(500, rng=3)
    # each sample lies on one of the 4 face planes
    d = np.abs(np.stack([pts[:, 2], pts[:, 1], pts[:, 0], pts.sum(axis=1) - 1]))
    assert np.all(d.min(axis=0) < 1e-9)
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1.0)
    assert np.array_equal(pts, m.sample_points(500, rng=3)[0])


def test_bad_meshes():
    with pytest.raises(InputError, match=r"triangles index vertices 0\.\.3"):
        TriangleMesh(vertices=np.zeros((4, 3)), triangles=[[0, 1, 4]])
    with pytest.raises(InputError, match="texture needs triangle_uvs"):
        TriangleMesh(vertices=np.zeros((3, 3)), triangles=[[0, 1, 2]], texture=np.zeros((2, 2, 3), np.uint8))
    with pytest.raises(InputError, match="part 'c' not in this mesh"):
        _tetra(parts=True).part("c")


def test_point_cloud_organised_and_finite():
    pts = np.zeros((2, 3, 3))
    pts[0, 1] = np.nan
    pc = PointCloud(points=pts, fields={"label": np.arange(6).reshape(2, 3)})
    assert pc.is_organized and pc.shape == (2, 3) and len(pc) == 6
    f = pc.finite()
    assert len(f) == 5 and f.fields["label"].tolist() == [0, 2, 3, 4, 5]
    with pytest.raises(InputError, match="leading shape"):
        PointCloud(points=pts, fields={"label": np.arange(6)})


@pytest.mark.parametrize(
    ("T", "match"),
    [
        (np.diag([1000.0, 1000.0, 1000.0, 1.0]), r"max \|R Rᵀ − I\| = 1e\+06"),  # metres → mm
        (np.diag([1.0, 1.0, -1.0, 1.0]), r"det = -1\.000000"),  # a mirror turns the mesh inside out
        (np.array([[1, 0.3, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), "orthonormal"),  # shear
        (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0.1, 1]]), r"last row \[0, 0, 0, 1\]"),
    ],
)
def test_transformed_takes_a_rigid_pose_only(T, match):
    # T_new_old is a pose: a scaled matrix made a 1000× larger mesh and a mirror flipped every
    # triangle's winding (its normals pointed inwards), silently.
    with pytest.raises(InputError, match=r"T_new_old .*" + match):
        _tetra().transformed(T)
    cloud = PointCloud(points=np.eye(3), normals=np.eye(3))
    with pytest.raises(InputError, match=r"T_new_old .*" + match):
        cloud.transformed(T)
    # a pose still moves both
    T_ok = yaw_transform(0.3, [1.0, 2.0, 3.0])
    assert np.allclose(_tetra().transformed(T_ok).vertices, _tetra().vertices @ T_ok[:3, :3].T + T_ok[:3, 3])
    assert np.allclose(cloud.transformed(T_ok).normals, np.eye(3) @ T_ok[:3, :3].T)


@pytest.mark.parametrize(
    ("n", "match"),
    [
        (-1, "n must be an integer ≥ 0; got -1"),  # NumPy's "negative dimensions are not allowed"
        ("500", "n must be an integer ≥ 0; got '500'"),  # NumPy's TypeError
        (2.5, r"n must be an integer ≥ 0; got 2\.5"),  # was cut to 2 points
        (None, "n must be an integer ≥ 0; got None"),
    ],
)
def test_sample_points_checks_the_count(n, match):
    with pytest.raises(InputError, match=match):
        _tetra().sample_points(n, rng=0)


def test_sample_points_of_none_and_of_a_whole_float():
    pts, nrm = _tetra().sample_points(0, rng=0)
    assert pts.shape == (0, 3) and nrm.shape == (0, 3)
    assert np.array_equal(_tetra().sample_points(7.0, rng=1)[0], _tetra().sample_points(7, rng=1)[0])
