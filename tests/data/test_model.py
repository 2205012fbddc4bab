import numpy as np
import pytest

from mvrec.data import ModelDatabase, ObjectModel
from mvrec.errors import InputError
from mvrec.geometry import TriangleMesh, yaw_transform


def _mesh(scale=1.0):
    v = scale * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    return TriangleMesh(vertices=v, triangles=[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_descriptor_cache_hits_and_invalidates(tmp_path):
    calls = []

    def compute(model):
        calls.append(model.name)
        return {"desc": model.mesh.vertices.sum(axis=0)}

    db = ModelDatabase(models=(ObjectModel(name="a", mesh=_mesh()),), cache_dir=str(tmp_path))
    first = db.descriptors("a", "toy", {"k": 1}, compute)
    again = db.descriptors("a", "toy", {"k": 1}, compute)
    assert calls == ["a"] and np.array_equal(first["desc"], again["desc"])
    # a new database object on the same folder reads the file instead of recomputing
    db2 = ModelDatabase(models=(ObjectModel(name="a", mesh=_mesh()),), cache_dir=str(tmp_path))
    db2.descriptors("a", "toy", {"k": 1}, compute)
    assert calls == ["a"]
    # another parameter value, or a changed model, is a miss
    db2.descriptors("a", "toy", {"k": 2}, compute)
    db3 = ModelDatabase(models=(ObjectModel(name="a", mesh=_mesh(2.0)),), cache_dir=str(tmp_path))
    out = db3.descriptors("a", "toy", {"k": 1}, compute)
    assert calls == ["a", "a", "a"] and np.allclose(out["desc"], [2, 2, 2])


def test_hash_covers_source_files(tmp_path):
    f = tmp_path / "m.ply"
    f.write_text("one")
    m = ObjectModel(name="m", source_files=(str(f),))
    h1 = m.content_hash()
    f.write_text("two")
    assert m.content_hash() != h1


def test_hash_covers_where_the_name_and_the_files_part(tmp_path):
    # name + file bytes were hashed back to back: "ab" + "c" hashed like "a" + "bc", and two
    # files "x", "yz" like "xy", "z"
    for name, a in (("ab", "c"), ("a", "bc")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "m.ply").write_text(a)
    one = ObjectModel(name="ab", source_files=(str(tmp_path / "ab" / "m.ply"),))
    two = ObjectModel(name="a", source_files=(str(tmp_path / "a" / "m.ply"),))
    assert one.content_hash() != two.content_hash()
    for f, text in (("x", "x"), ("yz", "yz"), ("xy", "xy"), ("z", "z")):
        (tmp_path / f).write_text(text)
    split = ObjectModel(name="m", source_files=(str(tmp_path / "x"), str(tmp_path / "yz")))
    other = ObjectModel(name="m", source_files=(str(tmp_path / "xy"), str(tmp_path / "z")))
    assert split.content_hash() != other.content_hash()


def test_corrupt_cache_file_is_named(tmp_path):
    db = ModelDatabase(models=(ObjectModel(name="a", mesh=_mesh()),), cache_dir=str(tmp_path))
    key = ModelDatabase.cache_key(db["a"], "toy", {})
    p = tmp_path / "a" / f"toy-{key}.npz"
    p.parent.mkdir()
    p.write_bytes(b"not a zip")
    with pytest.raises(InputError, match=r"toy-.*\.npz: descriptor cache file is damaged") as e:
        db.descriptors("a", "toy", {}, lambda m: {"x": np.zeros(1)})
    assert "allow_pickle" not in str(e.value)


@pytest.mark.parametrize("damage", ["truncated", "empty", "bit_flip", "npy", "not_npy_member"])
def test_damaged_cache_file_is_an_input_error(tmp_path, damage):
    import io
    import zipfile

    calls = []

    def compute(model):
        calls.append(model.name)
        return {"desc": np.arange(300.0)}

    db = ModelDatabase(models=(ObjectModel(name="a", mesh=_mesh()),), cache_dir=str(tmp_path))
    db.descriptors("a", "toy", {}, compute)
    (p,) = (tmp_path / "a").glob("toy-*.npz")
    raw = p.read_bytes()
    if damage == "truncated":  # e.g. the disk filled up or the copy was interrupted
        p.write_bytes(raw[: len(raw) // 2])
    elif damage == "empty":
        p.write_bytes(b"")
    elif damage == "bit_flip":
        flipped = bytearray(raw)
        flipped[raw.index(b"\x93NUMPY") + 500] ^= 0xFF
        p.write_bytes(bytes(flipped))
    elif damage == "npy":  # a plain .npy under the .npz name
        buf = io.BytesIO()
        np.save(buf, np.zeros(3))
        p.write_bytes(buf.getvalue())
    else:
        with zipfile.ZipFile(p, "w") as zf:
            zf.writestr("desc.npy", b"some text")
    fresh = ModelDatabase(models=(ObjectModel(name="a", mesh=_mesh()),), cache_dir=str(tmp_path))
    with pytest.raises(InputError, match=r"damaged \(not a readable \.npz\); delete it to recompute") as e:
        fresh.descriptors("a", "toy", {}, compute)
    assert str(p) in str(e.value) and calls == ["a"]
    p.unlink()
    assert np.array_equal(fresh.descriptors("a", "toy", {}, compute)["desc"], np.arange(300.0))


def test_model_validation():
    with pytest.raises(InputError, match="without spaces"):
        ObjectModel(name="a b")
    with pytest.raises(InputError, match="unique"):
        ModelDatabase(models=(ObjectModel(name="a"), ObjectModel(name="a")))
    with pytest.raises(InputError, match="no model named 'z'"):
        ModelDatabase(models=(ObjectModel(name="a"),))["z"]
    with pytest.raises(InputError, match="orthonormal"):
        ObjectModel(name="a", symmetries_discrete=(np.diag([2.0, 1, 1, 1]),))
    m = ObjectModel(name="a", aspects=[[2, 0, 0], [0, 3, 0]], symmetries_discrete=(yaw_transform(np.pi),))
    assert np.allclose(np.linalg.norm(m.aspects, axis=1), 1)
