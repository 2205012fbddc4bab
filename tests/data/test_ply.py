"""PLY reader/writer: bunny scans (organised range grids), reconstruction meshes, round trips."""

from __future__ import annotations

import re

import numpy as np
import pytest

from mvrec.data.meshes import read_mesh, write_mesh
from mvrec.data.ply import read_ply, read_ply_cloud, read_ply_mesh, write_ply
from mvrec.errors import InputError
from mvrec.geometry.mesh import PointCloud, TriangleMesh

SCANS = {
    "bun000": 40256,
    "bun045": 40097,
    "bun090": 30379,
    "bun180": 40251,
    "bun270": 31701,
    "bun315": 35336,
    "chin": 37738,
    "ear_back": 32193,
    "top2": 38298,
    "top3": 36023,
}
MESHES = {
    "bun_zipper": (35947, 69451),
    "bun_zipper_res2": (8171, None),
    "bun_zipper_res3": (1889, None),
    "bun_zipper_res4": (453, None),
}


@pytest.mark.data
@pytest.mark.parametrize("name", sorted(SCANS))
def test_bunny_scans_organised(data_dir, name):
    c = read_ply(data_dir / "stanford_bunny_scans" / "data" / f"{name}.ply")
    assert isinstance(c, PointCloud)
    assert c.shape == (400, 512)
    assert int(c.finite_mask.sum()) == SCANS[name]
    if name == "bun000":
        # grid neighbours are ~0.5–0.8 mm apart in both directions: row-major, num_cols wide
        p = c.points
        h = np.nanmedian(np.linalg.norm(p[:, 1:] - p[:, :-1], axis=-1))
        v = np.nanmedian(np.linalg.norm(p[1:] - p[:-1], axis=-1))
        assert 0.0003 < h < 0.001 and 0.0003 < v < 0.001
        import open3d as o3d

        o = np.asarray(
            o3d.io.read_point_cloud(str(data_dir / "stanford_bunny_scans" / "data" / "bun000.ply")).points
        )
        np.testing.assert_allclose(np.sort(o, axis=0), np.sort(c.finite().points, axis=0), atol=1e-6)


@pytest.mark.data
@pytest.mark.parametrize("name", sorted(MESHES))
def test_bunny_meshes(data_dir, name):
    path = data_dir / "stanford_bunny_scans" / "reconstruction" / f"{name}.ply"
    m = read_ply(path)
    assert isinstance(m, TriangleMesh)
    nv, nt = MESHES[name]
    assert m.n_vertices == nv
    if nt is not None:
        assert m.n_triangles == nt
    assert np.all((m.extent > 0.11) & (m.extent < 0.16))  # metres
    cloud = read_ply_cloud(path)
    assert set(cloud.fields) == {"confidence", "intensity"}
    if name == "bun_zipper_res4":
        import open3d as o3d

        o = o3d.io.read_triangle_mesh(str(path))
        np.testing.assert_allclose(np.asarray(o.vertices), m.vertices, atol=1e-6)
        np.testing.assert_array_equal(np.asarray(o.triangles), m.triangles)


def _mesh(rng, *, textured: bool) -> TriangleMesh:
    v = rng.normal(size=(12, 3))
    f = rng.integers(0, 12, (20, 3))
    if textured:
        return TriangleMesh(
            vertices=v,
            triangles=f,
            triangle_uvs=rng.integers(0, 64, (20, 3, 2)) / 64.0,
            texture=rng.integers(0, 256, (8, 16, 3)).astype(np.uint8),
        )
    return TriangleMesh(vertices=v, triangles=f, vertex_colors=rng.integers(0, 256, (12, 3)) / 255.0)


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("textured", [True, False])
def test_mesh_round_trip(tmp_path, rng, binary, textured):
    m = _mesh(rng, textured=textured)
    write_ply(tmp_path / "m.ply", m, binary=binary)
    back = read_ply_mesh(tmp_path / "m.ply")
    np.testing.assert_array_equal(back.vertices, m.vertices)
    np.testing.assert_array_equal(back.triangles, m.triangles)
    if textured:
        np.testing.assert_allclose(back.triangle_uvs, m.triangle_uvs, atol=1e-7)
        np.testing.assert_array_equal(back.texture, m.texture)
    else:
        np.testing.assert_allclose(back.vertex_colors, m.vertex_colors, atol=1e-12)


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("organised", [True, False])
def test_cloud_round_trip(tmp_path, rng, binary, organised):
    lead = (5, 9) if organised else (30,)
    pts = rng.normal(size=(*lead, 3))
    pts[rng.random(lead) < 0.3] = np.nan
    c = PointCloud(
        points=pts,
        colors=rng.integers(0, 256, (*lead, 3)).astype(np.uint8),
        normals=rng.normal(size=(*lead, 3)),
        fields={
            "confidence": rng.random(lead).astype(np.float32),
            "tag": rng.integers(0, 9, lead).astype(np.int32),
        },
    )
    write_ply(tmp_path / "c.ply", c, binary=binary)
    back = read_ply(tmp_path / "c.ply")
    assert isinstance(back, PointCloud) and back.shape == c.shape
    np.testing.assert_array_equal(back.points, c.points)
    fm = c.finite_mask
    np.testing.assert_array_equal(back.normals[fm], c.normals[fm])
    np.testing.assert_array_equal(back.colors[fm], c.colors[fm])
    for k in c.fields:
        np.testing.assert_array_equal(back.fields[k][fm], c.fields[k][fm])


def test_open3d_reads_our_mesh(tmp_path, rng):
    import open3d as o3d

    m = _mesh(rng, textured=False)
    write_ply(tmp_path / "m.ply", m)
    o = o3d.io.read_triangle_mesh(str(tmp_path / "m.ply"))
    np.testing.assert_allclose(np.asarray(o.vertices), m.vertices)
    np.testing.assert_array_equal(np.asarray(o.triangles), m.triangles)


def test_big_endian_quads_and_vertex_uv(tmp_path):
    v = np.array([[0, 0, 0, 0, 0], [1, 0, 0, 1, 0], [1, 1, 0, 1, 1], [0, 1, 0, 0, 1]], ">f4")
    head = (
        b"ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        b"property float z\nproperty float s\nproperty float t\nelement face 2\n"
        b"property list uchar int vertex_index\nend_header\n"
    )
    faces = (
        bytes([4])
        + np.array([0, 1, 2, 3], ">i4").tobytes()
        + bytes([3])
        + np.array([0, 1, 2], ">i4").tobytes()
    )
    p = tmp_path / "be.ply"
    p.write_bytes(head + v.tobytes() + faces)
    m = read_ply_mesh(p)
    np.testing.assert_array_equal(m.triangles, [[0, 1, 2], [0, 2, 3], [0, 1, 2]])
    np.testing.assert_array_equal(m.triangle_uvs[1], [[0, 0], [1, 1], [0, 1]])


def test_ascii_mixed_polygons(tmp_path):
    p = tmp_path / "mix.ply"
    p.write_text(
        "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 0\n4 0 1 2 3\n3 1 4 2\n"
    )
    m = read_mesh(p)
    np.testing.assert_array_equal(m.triangles, [[0, 1, 2], [0, 2, 3], [1, 4, 2]])


def test_write_mesh_dispatch(tmp_path, rng):
    m = _mesh(rng, textured=False)
    for suffix in (".ply", ".obj"):
        write_mesh(tmp_path / f"m{suffix}", m)
        np.testing.assert_array_equal(read_mesh(tmp_path / f"m{suffix}").triangles, m.triangles)
    with pytest.raises(InputError, match=r"m\.stl.*unknown mesh file type"):
        read_mesh(tmp_path / "m.stl")
    with pytest.raises(InputError, match=r"m\.off.*unknown mesh file type"):
        write_mesh(tmp_path / "m.off", m)


def test_bad_not_ply(tmp_path):
    p = tmp_path / "bad.ply"
    p.write_text("solid cube\n")
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*not a PLY file"):
        read_ply(p)


def test_bad_truncated_binary(tmp_path, rng):
    write_ply(tmp_path / "ok.ply", _mesh(rng, textured=False))
    p = tmp_path / "cut.ply"
    p.write_bytes((tmp_path / "ok.ply").read_bytes()[:-30])
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*truncated"):
        read_ply(p)


def test_bad_truncated_ascii(tmp_path):
    p = tmp_path / "cut.ply"
    p.write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n"
    )
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*truncated"):
        read_ply(p)


def test_bad_face_index(tmp_path):
    p = tmp_path / "idx.ply"
    p.write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"
    )
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*3 vertices"):
        read_ply_mesh(p)


def test_bad_cloud_as_mesh(tmp_path):
    p = tmp_path / "pts.ply"
    p.write_text(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n"
    )
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*no faces"):
        read_ply_mesh(p)


def test_int64_field_and_missing_texture(tmp_path, rng):
    c = PointCloud(points=rng.normal(size=(5, 3)), fields={"label": np.arange(5, dtype=np.int64)})
    write_ply(tmp_path / "c.ply", c)
    back = read_ply_cloud(tmp_path / "c.ply")
    np.testing.assert_array_equal(back.fields["label"], np.arange(5))
    big = PointCloud(points=rng.normal(size=(1, 3)), fields={"id": np.array([2**40], np.int64)})
    with pytest.raises(InputError, match="32-bit"):
        write_ply(tmp_path / "big.ply", big)
    p = tmp_path / "tex.ply"
    p.write_text(
        "ply\nformat ascii 1.0\ncomment TextureFile gone.png\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
        "property list uchar float texcoord\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 6 0 0 1 0 0 1\n"
    )
    with pytest.warns(UserWarning, match=r"gone\.png"):
        m = read_ply_mesh(p)
    assert m.texture is None and m.triangle_uvs.shape == (1, 3, 2)


def _two_texture_ply(tmp_path, texnumbers: tuple[int, int]):
    # MeshLab's multi-texture PLY: one TextureFile comment per texture, a face's texnumber picks one
    import cv2

    for name, grey in (("a.png", 0), ("b.png", 255)):
        cv2.imwrite(str(tmp_path / name), np.full((2, 2, 3), grey, np.uint8))
    p = tmp_path / "two.ply"
    p.write_text(
        "ply\nformat ascii 1.0\ncomment TextureFile a.png\ncomment TextureFile b.png\nelement vertex 3\n"
        "property float x\nproperty float y\nproperty float z\nelement face 2\n"
        "property list uchar int vertex_indices\nproperty list uchar float texcoord\nproperty int texnumber\n"
        "end_header\n0 0 0\n1 0 0\n0 1 0\n"
        f"3 0 1 2 6 0 0 1 0 0 1 {texnumbers[0]}\n3 0 2 1 6 0 0 0 1 1 0 {texnumbers[1]}\n"
    )
    return p


def test_texture_of_the_faces_texnumber(tmp_path):
    m = read_ply_mesh(_two_texture_ply(tmp_path, (1, 1)))  # the first texture was taken
    assert m.texture is not None and np.all(m.texture == 255)


def test_several_textures_used_warn(tmp_path):
    p = _two_texture_ply(tmp_path, (0, 1))  # the second texture was dropped unsaid
    with pytest.warns(UserWarning, match=re.escape(str(p)) + r".*2 textures \(a\.png, b\.png\).*only a\.png"):
        m = read_ply_mesh(p)
    assert m.texture is not None and np.all(m.texture == 0)


_TRI_HEAD = (
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face {n}\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
)


@pytest.mark.parametrize("count", ["2.5", "x", "-1"])
def test_bad_ascii_list_count_is_an_input_error(tmp_path, count):
    # a list count that is not a whole number ≥ 0 was a raw ValueError (int(b'2.5')) from the
    # fixed-length probe (2.5, x), or made lists of negative length (-1); it must be an
    # InputError naming the file and the element, like the other ascii errors
    p = tmp_path / "count.ply"
    p.write_text(_TRI_HEAD.format(n=1) + f"{count} 0 1 2\n")
    with pytest.raises(InputError, match=re.escape(str(p)) + r".*element 'face'"):
        read_ply(p)
    p.write_text(_TRI_HEAD.format(n=2) + f"3 0 1 2\n{count} 0 1 2\n")
    with pytest.raises(InputError, match=re.escape(str(p)) + r".*element 'face'"):
        read_ply(p)


@pytest.mark.parametrize(
    ("prop", "row", "shown"),
    [
        ("uchar red", "1 2 3 300", "300"),  # was read as 44 (wrapped)
        ("uchar red", "1 2 3 -1", "-1"),  # was read as 255
        ("int label", "1 2 3 2.7", "2.7"),  # was read as 2
        ("ushort label", "1 2 3 nan", "nan"),  # was read as 0 with a RuntimeWarning
    ],
)
def test_ascii_integer_values_that_do_not_fit_their_type_are_refused(tmp_path, prop, row, shown):
    p = tmp_path / "v.ply"
    p.write_text(
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
        f"property {prop}\nend_header\n1 2 3 7\n{row}\n"
    )
    name = prop.split()[1]
    with pytest.raises(InputError, match=re.escape(str(p)) + rf".*'vertex' property '{name}'.*holds {shown}"):
        read_ply(p)


def test_ascii_face_index_that_is_not_whole_is_refused(tmp_path):
    p = tmp_path / "f.ply"
    for faces in ("3 0 1 1.5\n", "3 0 1 2\n4 0 1 2 1.5\n"):  # fixed-length and ragged lists
        p.write_text(_TRI_HEAD.format(n=faces.count("\n")) + faces)
        with pytest.raises(InputError, match=r"'face' property 'vertex_indices'.*holds 1\.5"):
            read_ply(p)


def _coloured(tmp_path, kind, values):
    p = tmp_path / f"{kind}.ply"
    p.write_text(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
        + "".join(f"property {kind} {c}\n" for c in ("red", "green", "blue"))
        + f"end_header\n1 2 3 {values}\n"
    )
    return p


def test_vertex_colours_of_other_types_are_scaled_not_wrapped(tmp_path):
    # 16-bit colours: 32768 was read as 0 (wrapped), not as mid grey
    c = read_ply_cloud(_coloured(tmp_path, "ushort", "65535 32768 0")).colors
    np.testing.assert_array_equal(c, [[255, 128, 0]])
    np.testing.assert_array_equal(
        read_ply_cloud(_coloured(tmp_path, "float", "1 0.5 0")).colors, [[255, 128, 0]]
    )
    np.testing.assert_array_equal(
        read_ply_cloud(_coloured(tmp_path, "int", "10 20 255")).colors, [[10, 20, 255]]
    )


@pytest.mark.parametrize(
    ("kind", "values", "shown"), [("float", "200 100 0", "200"), ("int", "10 20 256", "256")]
)
def test_vertex_colours_out_of_range_are_refused_not_clipped(tmp_path, kind, values, shown):
    # float 0..255 colours were clipped to white, int 256 wrapped to 0
    p = _coloured(tmp_path, kind, values)
    with pytest.raises(InputError, match=re.escape(str(p)) + rf".*colours.*one is {shown}"):
        read_ply_cloud(p)


def _triangle_ply(count_type: str, faces: int) -> bytes:
    """Header and the three vertices of a little-endian binary PLY; the faces' bytes go after."""
    head = (
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        b"property float z\nelement face %d\nproperty list %s int vertex_indices\nend_header\n"
        % (faces, count_type.encode())
    )
    return head + np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4").tobytes()


def test_binary_negative_list_count_is_refused(tmp_path):
    # a signed count of -1 made np.frombuffer read the rest of the file as that face's corners,
    # so a damaged face came back as a valid triangle
    p = tmp_path / "neg.ply"
    p.write_bytes(_triangle_ply("int", 2) + np.array([3, 0, 1, 2, -1, 0, 1, 2], "<i4").tobytes())
    with pytest.raises(InputError, match=re.escape(str(p)) + r".*'face'.*length -1"):
        read_ply(p)


def test_binary_negative_char_list_count_is_refused(tmp_path):
    # a 'char' (signed) count byte 0xFF was read as 255 corners, not as the length -1 it declares
    p = tmp_path / "neg_char.ply"
    p.write_bytes(_triangle_ply("char", 1) + b"\xff" + np.zeros(300, "<i4").tobytes())
    with pytest.raises(InputError, match=r"'face'.*length -1"):
        read_ply(p)
    q = tmp_path / "uchar.ply"  # the same byte as an unsigned count is a face of 255 corners
    q.write_bytes(_triangle_ply("uchar", 1) + b"\xff" + (np.arange(255) % 3).astype("<i4").tobytes())
    assert len(read_ply_mesh(q).triangles) == 253  # one polygon of 255 corners, as a fan
