"""OBJ reader/writer: YCB meshes (missing textures warn), index forms, round trips, bad input."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from mvrec.data.obj import material_libraries, read_obj, texture_file, write_obj
from mvrec.errors import InputError
from mvrec.geometry.mesh import TriangleMesh

YCB = ["YcbCrackerBox", "YcbFoamBrick", "YcbGelatinBox", "YcbMasterChefCan", "YcbTomatoSoupCan"]


@pytest.mark.data
@pytest.mark.parametrize("name", YCB)
def test_ycb_without_texture_warns(data_dir, name):
    path = data_dir / "ycb_video_meshes_subset" / name / "textured_simple_reoriented.obj"
    with pytest.warns(UserWarning, match=r"texture_map\.png.*does not exist"):
        m = read_obj(path)
    assert 7_600 <= m.n_vertices <= 7_900 and m.n_triangles == 15_728
    assert m.texture is None and m.triangle_uvs is not None
    assert m.vertex_colors is not None  # from Kd
    assert np.all(m.extent < 0.25) and np.all(m.extent > 0.05)  # metres
    if name == "YcbMasterChefCan":
        np.testing.assert_allclose(m.extent, [0.102, 0.102, 0.140], atol=0.002)


@pytest.mark.data
def test_ycb_scissors_textured(data_dir):
    m = read_obj(data_dir / "ycb_video_meshes_subset" / "YcbScissors" / "textured_simple_reoriented.obj")
    assert m.n_triangles == 15_728 and 7_600 <= m.n_vertices <= 7_900
    assert m.texture is not None and m.texture.shape[2] == 3 and m.texture.dtype == np.uint8
    assert m.vertex_colors is None
    assert m.triangle_uvs.min() >= 0 and m.triangle_uvs.max() <= 1
    # the colour under the UVs is not uniform (a real texture, RGB order)
    h, w = m.texture.shape[:2]
    uv = m.triangle_uvs.reshape(-1, 2)[::50]
    px = m.texture[((1 - uv[:, 1]) * (h - 1)).astype(int), (uv[:, 0] * (w - 1)).astype(int)]
    assert px.std() > 5


def test_index_forms_and_polygons(tmp_path):
    p = tmp_path / "forms.obj"
    p.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
        "f 1/1/1 2/2/1 3/3/1 4/4/1\n"  # quad → 2 triangles
        "f -4/-4 -3/-3 -2/-2\n"  # negative indices
    )
    m = read_obj(p)
    np.testing.assert_array_equal(m.triangles, [[0, 1, 2], [0, 2, 3], [0, 1, 2]])
    np.testing.assert_array_equal(m.triangle_uvs[1], [[0, 0], [1, 1], [0, 1]])
    q = tmp_path / "plain.obj"
    q.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1 2 3\n")
    m2 = read_obj(q)
    assert m2.triangle_uvs is None and m2.n_triangles == 2


def test_kd_colours_and_two_textures(tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "a.png"), np.full((4, 4, 3), (10, 20, 30), np.uint8))  # BGR
    cv2.imwrite(str(tmp_path / "b.png"), np.zeros((4, 4, 3), np.uint8))
    (tmp_path / "m.mtl").write_text("newmtl A\nmap_Kd a.png\nnewmtl B\nmap_Kd b.png\nnewmtl red\nKd 1 0 0\n")
    p = tmp_path / "two.obj"
    p.write_text(
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
        "usemtl A\nf 1/1 2/2 3/3\nusemtl B\nf 1/1 3/3 2/2\n"
    )
    with pytest.warns(UserWarning, match=r"2 different textures.*a\.png"):
        m = read_obj(p)
    np.testing.assert_array_equal(m.texture[0, 0], [30, 20, 10])  # converted to RGB
    q = tmp_path / "kd.obj"
    q.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
    np.testing.assert_array_equal(read_obj(q).vertex_colors, [[1, 0, 0]] * 3)


@pytest.mark.parametrize(
    "statement",
    ["tex ture.png", "-s 1 1 1 tex ture.png", "-o 0.5 -clamp on tex ture.png", "-mm 0 1 -s 2 tex ture.png"],
)
def test_map_kd_options_and_a_name_with_spaces(tmp_path, statement):
    import cv2

    # The last token alone ("ture.png") was taken for the name, so the texture was lost with
    # a warning; texture options before the name must still be skipped.
    cv2.imwrite(str(tmp_path / "tex ture.png"), np.full((4, 4, 3), (10, 20, 30), np.uint8))
    (tmp_path / "my model.mtl").write_text(f"newmtl A\nmap_Kd {statement}\n")
    p = tmp_path / "m.obj"
    p.write_text(
        "mtllib my model.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl A\nf 1/1 2/2 3/3\n"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "does not exist" warning
        m = read_obj(p)
    assert m.texture is not None
    np.testing.assert_array_equal(m.texture[0, 0], [30, 20, 10])
    assert texture_file(statement, tmp_path) == tmp_path / "tex ture.png"


def test_mtllib_names_several_libraries(tmp_path):
    (tmp_path / "a.mtl").write_text("newmtl A\nKd 1 0 0\n")
    (tmp_path / "b.mtl").write_text("newmtl B\nKd 0 0 1\n")
    assert material_libraries("a.mtl  b.mtl", tmp_path) == [tmp_path / "a.mtl", tmp_path / "b.mtl"]
    p = tmp_path / "m.obj"
    p.write_text("mtllib a.mtl b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nusemtl B\nf 1 2 3\n")
    np.testing.assert_array_equal(read_obj(p).vertex_colors[:3], [[0, 0, 1]] * 3)


@pytest.mark.parametrize("textured", [True, False])
def test_round_trip(tmp_path, rng, textured):
    v = rng.normal(size=(10, 3))
    f = rng.integers(0, 10, (15, 3))
    if textured:
        m = TriangleMesh(
            vertices=v,
            triangles=f,
            triangle_uvs=rng.random((15, 3, 2)),
            texture=rng.integers(0, 256, (6, 5, 3)).astype(np.uint8),
        )
    else:
        m = TriangleMesh(vertices=v, triangles=f, vertex_colors=rng.random((10, 3)))
    write_obj(tmp_path / "m.obj", m)
    back = read_obj(tmp_path / "m.obj")
    np.testing.assert_array_equal(back.vertices, m.vertices)
    np.testing.assert_array_equal(back.triangles, m.triangles)
    if textured:
        assert (tmp_path / "m.mtl").is_file() and (tmp_path / "m.png").is_file()
        np.testing.assert_array_equal(back.triangle_uvs, m.triangle_uvs)
        np.testing.assert_array_equal(back.texture, m.texture)
    else:
        np.testing.assert_array_equal(back.vertex_colors, m.vertex_colors)


def test_open3d_reads_our_obj(tmp_path, rng):
    import open3d as o3d

    m = TriangleMesh(vertices=rng.normal(size=(6, 3)), triangles=[[0, 1, 2], [3, 4, 5]])
    write_obj(tmp_path / "m.obj", m)
    o = o3d.io.read_triangle_mesh(str(tmp_path / "m.obj"))
    np.testing.assert_allclose(np.asarray(o.vertices), m.vertices)


def _raises(path, pattern):
    with pytest.raises(InputError, match=re.escape(str(path)) + ".*" + pattern):
        read_obj(path)


def test_bad_inputs(tmp_path):
    p = tmp_path / "range.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    _raises(p, "vertex index 9 is out of range")
    p = tmp_path / "nofaces.obj"
    p.write_text("v 0 0 0\n")
    _raises(p, "no faces")
    p = tmp_path / "empty.obj"
    p.write_text("# nothing\n")
    _raises(p, "no vertices")
    p = tmp_path / "text.obj"
    p.write_text("v 0 zero 0\n")
    _raises(p, "line 1: expected numbers")
    _raises(tmp_path / "missing.obj", "cannot read")


def test_vertex_colours_outside_0_1_are_refused_not_clipped(tmp_path):
    # 0..255 vertex colours (some exporters) were clipped to 1: mid grey 128 became white
    p = tmp_path / "c255.obj"
    p.write_text("v 0 0 0 0.5 0.5 0.5\nv 1 0 0 128 128 128\nv 0 1 0 0 0 1\nf 1 2 3\n")
    with pytest.raises(InputError, match=re.escape(str(p)) + r".*vertex 2 has the colour .*128.*\[0, 1\]"):
        read_obj(p)
    p.write_text("v 0 0 0 0.5 0.5 0.5\nv 1 0 0 1 0 0\nv 0 1 0 0 0 1\nf 1 2 3\n")
    np.testing.assert_array_equal(read_obj(p).vertex_colors, [[0.5, 0.5, 0.5], [1, 0, 0], [0, 0, 1]])


def test_a_backslash_continues_a_statement_on_the_next_line(tmp_path):
    # 'f 1 2 \' + '3 4' was "vertex index '\\' is not an integer"
    p = tmp_path / "cont.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 \\\n  0\nf 1 2 \\\n3 4\n# end\nf 1 x 3\n")
    with pytest.raises(InputError, match="line 9: vertex index 'x'"):  # numbers of the file's lines
        read_obj(p)
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 \\\n  0\nf 1 2 \\\n3 4\n")
    mesh = read_obj(p)
    assert len(mesh.vertices) == 4 and len(mesh.triangles) == 2
    assert np.allclose(mesh.vertices[3], [0, 1, 0])
