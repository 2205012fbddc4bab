"""The procedural object library and mesh import: parts, frame, closed outward surfaces, UVs,
determinism, symmetries, asymmetric robots, YCB import and errors."""

from __future__ import annotations

import math
import shutil
from functools import cache

import cv2
import numpy as np
import pytest
from scipy.spatial import cKDTree

from mvrec.data.meshes import write_mesh
from mvrec.errors import InputError
from mvrec.geometry import TriangleMesh
from mvrec.sim.objects import OBJECT_KINDS, import_mesh, make_library, make_object, robot

CASES = [(k, v) for k, spec in OBJECT_KINDS.items() for v in range(spec.n_variants)]
IDS = [f"{k}{v}" if OBJECT_KINDS[k].n_variants > 1 else k for k, v in CASES]


def fresh(kind: str, variant: int, seed: int = 0, textured: bool = True):
    spec = OBJECT_KINDS[kind]
    lo, hi = spec.size_range
    return make_object(
        kind,
        rng=seed,
        size=(lo + hi) / 2,
        textured=textured,
        variant=variant if spec.n_variants > 1 else None,
    )


build = cache(fresh)
"""Models are immutable, so tests share one build per argument tuple."""


def signed_volume(mesh: TriangleMesh) -> float:
    a, b, c = (mesh.vertices[mesh.triangles[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


def unmatched_edges(mesh: TriangleMesh) -> int:
    """Directed edges without their reverse: 0 for a closed, consistently oriented surface."""
    t = mesh.triangles
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    fwd = {tuple(x) for x in e.tolist()}
    return sum((b, a) not in fwd for a, b in fwd) + (len(e) - len(fwd))


# ------------------------------------------------------------------------------------ every kind
def test_at_least_twelve_kinds_with_the_required_ones():
    required = {
        "box",
        "can",
        "bottle",
        "mug",
        "bowl",
        "cup",
        "robot",
        "chair",
        "table",
        "monitor",
        "lamp",
        "laptop",
    }
    assert required <= set(OBJECT_KINDS)
    assert OBJECT_KINDS["robot"].n_variants == 5
    assert OBJECT_KINDS["mug"].part_names == ("body", "handle")
    assert OBJECT_KINDS["chair"].part_names == ("seat", "back", "legs")


@pytest.mark.parametrize(("kind", "variant"), CASES, ids=IDS)
def test_kind_builds_with_parts_size_and_frame(kind, variant):
    spec = OBJECT_KINDS[kind]
    model = build(kind, variant)
    mesh = model.mesh
    assert model.kind == kind and model.name == kind
    assert mesh.part_names == spec.part_names
    counts = np.bincount(mesh.triangle_parts, minlength=len(spec.part_names))
    assert (counts > 0).all(), dict(zip(spec.part_names, counts, strict=True))
    assert 12 <= mesh.n_triangles <= 5000
    # Main dimension = largest side of the bounding box = the requested size.
    assert mesh.extent.max() == pytest.approx(sum(spec.size_range) / 2, rel=1e-9)
    # Stands on z = 0 with the footprint of its bounding box centred on the origin.
    lo, hi = mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-12)
    assert model.symmetries_discrete == () and model.symmetries_continuous == ()


@pytest.mark.parametrize(("kind", "variant"), CASES, ids=IDS)
def test_parts_are_closed_with_outward_triangles(kind, variant):
    mesh = build(kind, variant).mesh
    for name in mesh.part_names:
        part = mesh.part(name)
        assert unmatched_edges(part) == 0, f"{name} is not closed and consistently oriented"
        assert signed_volume(part) > 0, f"{name} faces inward"
        # Outward on average: normals point away from the part's centre.
        centres = part.vertices[part.triangles].mean(axis=1)
        out = np.einsum("ij,ij->i", part.triangle_normals(), centres - part.vertices.mean(axis=0))
        assert np.sum(out * part.triangle_areas()) > 0


@pytest.mark.parametrize(("kind", "variant"), CASES, ids=IDS)
def test_uvs_lie_in_each_parts_own_atlas_tile(kind, variant):
    mesh = build(kind, variant).mesh
    uv = mesh.triangle_uvs
    assert mesh.texture is not None and uv.shape == (mesh.n_triangles, 3, 2)
    assert uv.min() >= 0.0 and uv.max() <= 1.0
    n = len(mesh.part_names)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    H, W = mesh.texture.shape[:2]
    assert H % rows == 0 and W % cols == 0 and H // rows == W // cols  # square tiles, row-major grid
    cell = np.floor(uv[..., 0] * cols).astype(int) + cols * np.floor((1 - uv[..., 1]) * rows).astype(int)
    for i in range(n):
        tiles = np.unique(cell[mesh.triangle_parts == i])
        assert tiles.tolist() == [i], f"part {mesh.part_names[i]} uses tiles {tiles}"


@pytest.mark.parametrize(("kind", "variant"), CASES, ids=IDS)
def test_same_seed_same_arrays_other_seed_differs(kind, variant):
    a, b = build(kind, variant).mesh, fresh(kind, variant).mesh
    for attr in ("vertices", "triangles", "triangle_uvs", "texture", "triangle_parts"):
        np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr))
    assert a.content_hash() == b.content_hash()
    c = fresh(kind, variant, seed=1).mesh
    assert not np.array_equal(a.texture, c.texture)
    assert a.vertices.shape != c.vertices.shape or not np.allclose(a.vertices, c.vertices)


@pytest.mark.parametrize("kind", sorted(OBJECT_KINDS))
def test_default_size_is_drawn_inside_the_range(kind):
    lo, hi = OBJECT_KINDS[kind].size_range
    for seed in range(3):
        assert lo <= make_object(kind, rng=seed, textured=False).mesh.extent.max() <= hi


# ------------------------------------------------------------------------------------ symmetries
SYMMETRIC = {
    "box": (3, 0),
    "can": (1, 1),
    "bottle": (0, 1),
    "cup": (0, 1),
    "bowl": (0, 1),
    "bin": (0, 1),
    "table": (1, 0),
}


@pytest.mark.parametrize("kind", sorted(SYMMETRIC))
def test_untextured_symmetries_map_the_mesh_onto_itself(kind):
    model = build(kind, 0, textured=False)
    mesh = model.mesh
    assert mesh.texture is None and mesh.triangle_uvs is None and mesh.vertex_colors is not None
    n_disc, n_cont = SYMMETRIC[kind]
    assert (len(model.symmetries_discrete), len(model.symmetries_continuous)) == (n_disc, n_cont)
    tree = cKDTree(mesh.vertices)
    tol = 1e-9 * mesh.extent.max()
    for S in model.symmetries_discrete:
        moved = mesh.vertices @ S[:3, :3].T + S[:3, 3]
        assert tree.query(moved)[0].max() < tol
    for sym in model.symmetries_continuous:
        assert sym.axis == (0.0, 0.0, 1.0) and sym.offset == (0.0, 0.0, 0.0)
        quarter = mesh.vertices @ np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]).T
        assert tree.query(quarter)[0].max() < 1e-9


@pytest.mark.parametrize("kind", ["mug", "chair", "lamp", "laptop", "robot"])
def test_asymmetric_kinds_list_no_symmetry_even_untextured(kind):
    model = build(kind, 0, textured=False)
    assert model.symmetries_discrete == () and model.symmetries_continuous == ()


# ---------------------------------------------------------------------------------------- robots
def silhouette(mesh: TriangleMesh, yaw: float, n: int = 96) -> np.ndarray:
    """Orthographic silhouette seen from +x after turning the object by ``yaw`` about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    v = mesh.vertices
    right, up = -s * v[:, 0] + c * v[:, 1], v[:, 2] - mesh.extent[2] / 2
    r = 0.5 * float(np.linalg.norm(mesh.extent))
    px = np.stack([(right / r + 1) * n / 2, (1 - up / r) * n / 2], axis=1)
    img = np.zeros((n, n), np.uint8)
    for tri in np.rint(px[mesh.triangles] * 16).astype(np.int32):
        cv2.fillConvexPoly(img, tri, 1, shift=4)
    return img.astype(bool)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


@pytest.mark.parametrize("variant", range(5))
def test_robot_has_24_distinct_yaw_aspects(variant):
    mesh = build("robot", variant).mesh
    views = [silhouette(mesh, 2 * math.pi * k / 24) for k in range(24)]
    assert iou(views[0], views[12]) < 0.85, "front and back views must differ"
    for i in range(24):
        for j in range(i + 1, 24):
            assert iou(views[i], views[j]) < 0.97, f"yaw {15 * i}° and {15 * j}° look alike"


def test_five_robot_variants_differ_from_each_other():
    views = [silhouette(build("robot", v).mesh, math.radians(30)) for v in range(5)]
    for i in range(5):
        for j in range(i + 1, 5):
            assert iou(views[i], views[j]) < 0.9


# --------------------------------------------------------------------------- registry and library
def test_make_library_names_ids_and_robot_variants():
    kinds = ["robot"] * 5 + ["mug", "mug", "can"]
    lib = make_library(kinds, rng=3, textured=False)
    assert [m.name for m in lib] == [f"robot_{i:02d}" for i in range(5)] + ["mug_00", "mug_01", "can_00"]
    assert [m.obj_id for m in lib] == list(range(1, 9))
    assert [m.kind for m in lib] == kinds
    assert len({m.mesh.n_triangles for m in lib[:5]}) == 5  # five different layouts
    assert lib[5].mesh.content_hash() != lib[6].mesh.content_hash()
    again = make_library(kinds, rng=3, textured=False)
    assert [m.mesh.content_hash() for m in lib] == [m.mesh.content_hash() for m in again]
    textured = make_library(["can", "can"], rng=3)
    assert textured[0].mesh.texture is not None
    assert not np.array_equal(textured[0].mesh.texture, textured[1].mesh.texture)
    assert make_library([], rng=0) == ()


def test_robot_variant_argument():
    a = robot(rng=0, variant=2, size=0.5)
    b = make_object("robot", rng=0, variant=2, size=0.5)
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: make_object("teapot"), r"unknown object kind 'teapot'; choose one of \[.*'bottle'.*'robot'"),
        (lambda: make_object("mug", size=0.5), r"size of a mug must be within 0.07..0.16 m"),
        (lambda: make_object("can", size=-1.0), "size must be > 0"),
        (lambda: make_object("can", size=float("nan")), "size must be finite"),
        (lambda: make_object("can", variant=1), "has no variants"),
        (lambda: make_object("robot", variant=5), r"robot variant must be an int 0..4"),
        (lambda: make_library("robot", rng=0), "list of kind names"),
        (lambda: make_library(["robot", "ufo"], rng=0), "unknown object kind 'ufo'"),
        (lambda: make_object("box", name="my box"), "without spaces"),
    ],
)
def test_errors(call, match):
    with pytest.raises(InputError, match=match):
        call()


# ---------------------------------------------------------------------------------------- import
YCB = ["YcbCrackerBox", "YcbFoamBrick", "YcbGelatinBox", "YcbMasterChefCan", "YcbTomatoSoupCan"]


@pytest.mark.data
@pytest.mark.parametrize("name", YCB)
def test_import_ycb_without_texture_file(data_dir, name):
    path = data_dir / "ycb_video_meshes_subset" / name / "textured_simple_reoriented.obj"
    with pytest.warns(UserWarning, match="does not exist"):
        model = import_mesh(path)
    mesh = model.mesh
    assert model.name == name and model.kind == "imported"
    assert mesh.texture is None and mesh.vertex_colors is not None
    assert mesh.n_triangles == 15728
    lo, hi = mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-12)
    assert model.source_files == (str(path), str(path.with_suffix(".mtl")))


@pytest.mark.data
def test_import_ycb_scissors_with_texture(data_dir):
    folder = data_dir / "ycb_video_meshes_subset" / "YcbScissors"
    path = folder / "textured_simple_reoriented.obj"
    model = import_mesh(path, name="scissors", kind="tool")
    mesh = model.mesh
    assert model.name == "scissors" and model.kind == "tool"
    assert mesh.texture is not None and mesh.texture.dtype == np.uint8
    assert mesh.triangle_uvs.shape == (mesh.n_triangles, 3, 2)
    assert model.source_files == tuple(
        str(folder / f)
        for f in ("textured_simple_reoriented.obj", "textured_simple_reoriented.mtl", "texture_map.png")
    )
    lo, hi = mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-12)


def test_import_round_trip_and_hash_follows_texture_file(tmp_path):
    model = make_object("mug", rng=0, size=0.1)
    write_mesh(tmp_path / "mug.obj", model.mesh)
    imported = import_mesh(tmp_path / "mug.obj")
    assert imported.name == "mug"
    assert imported.source_files == tuple(str(tmp_path / f) for f in ("mug.obj", "mug.mtl", "mug.png"))
    np.testing.assert_array_equal(imported.mesh.texture, model.mesh.texture)
    np.testing.assert_allclose(imported.mesh.vertices, model.mesh.vertices, atol=1e-12)
    before = imported.content_hash()
    shutil.copy(tmp_path / "mug.png", tmp_path / "orig.png")
    cv2.imwrite(str(tmp_path / "mug.png"), np.zeros((8, 8, 3), np.uint8))
    assert import_mesh(tmp_path / "mug.obj").content_hash() != before


def test_import_hash_follows_a_texture_named_with_options_and_spaces(tmp_path):
    # _companion_files took "-s 1 1 1 my tex.png" as one option and its argument, then
    # "1 my tex.png" as the name: the texture was not in source_files, so the content hash
    # did not change when the texture did.
    model = make_object("mug", rng=0, size=0.1)
    write_mesh(tmp_path / "mug.obj", model.mesh)
    (tmp_path / "mug.png").rename(tmp_path / "my tex.png")
    (tmp_path / "mug.mtl").write_text(
        (tmp_path / "mug.mtl").read_text().replace("map_Kd mug.png", "map_Kd -s 1 1 1 my tex.png")
    )
    imported = import_mesh(tmp_path / "mug.obj")
    assert imported.source_files[-1] == str(tmp_path / "my tex.png")
    np.testing.assert_array_equal(imported.mesh.texture, model.mesh.texture)
    before = imported.content_hash()
    cv2.imwrite(str(tmp_path / "my tex.png"), np.zeros((8, 8, 3), np.uint8))
    assert import_mesh(tmp_path / "mug.obj").content_hash() != before


def test_import_a_millimetre_mesh(tmp_path):
    # a BOP model (millimetres) came in 1000 × too large, without a word
    model = make_object("mug", rng=0, size=0.1)
    mm = TriangleMesh(vertices=model.mesh.vertices * 1e3, triangles=model.mesh.triangles)
    write_mesh(tmp_path / "obj_000001.ply", mm)
    with pytest.raises(InputError, match=r"the mesh is 1\d\d.\d m across .* pass units='mm'"):
        import_mesh(tmp_path / "obj_000001.ply")
    got = import_mesh(tmp_path / "obj_000001.ply", units="mm")
    np.testing.assert_allclose(got.mesh.extent, model.mesh.extent, rtol=1e-6)
    with pytest.raises(InputError, match="units must be 'm' or 'mm'"):
        import_mesh(tmp_path / "obj_000001.ply", units="cm")


def test_import_a_metre_mesh_as_millimetres_is_refused(tmp_path):
    # a 10 cm mug read as millimetres would be 0.1 mm across: the units were wrong
    model = make_object("mug", rng=0, size=0.1)
    write_mesh(tmp_path / "mug.ply", model.mesh)
    with pytest.raises(InputError, match=r"millimetres, the mesh is 0.000\d+ m across .* leave units at 'm'"):
        import_mesh(tmp_path / "mug.ply", units="mm")
    assert import_mesh(tmp_path / "mug.ply").mesh.extent.max() > 0.05


def test_import_untextured_gets_uniform_colour(tmp_path):
    plain = TriangleMesh(
        vertices=[[0, 0, 1.0], [1, 0, 1], [0, 1, 1], [0, 0, 2]],
        triangles=[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
    write_mesh(tmp_path / "tet.ply", plain)
    model = import_mesh(tmp_path / "tet.ply", colour=(0.2, 0.4, 0.6))
    np.testing.assert_allclose(model.mesh.vertex_colors, np.tile([0.2, 0.4, 0.6], (4, 1)))
    assert model.mesh.bounds[0].tolist() == [-0.5, -0.5, 0.0]
    assert model.source_files == (str(tmp_path / "tet.ply"),)
    assert model.name == "tet"
    kept = import_mesh(tmp_path / "tet.ply", recentre=False).mesh
    np.testing.assert_array_equal(kept.vertices, plain.vertices)
    with pytest.raises(InputError, match=r"colour must be an RGB triple in \[0, 1\]"):
        import_mesh(tmp_path / "tet.ply", colour=(2, 0, 0))


def test_import_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"nothing\.obj"):
        import_mesh(tmp_path / "nothing.obj")
