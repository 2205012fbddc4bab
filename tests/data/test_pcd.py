"""PCD reader/writer and the LZF codec: real files, Open3D cross-checks, round trips, bad input."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mvrec.data.pcd import lzf_compress, lzf_decompress, read_pcd, write_pcd
from mvrec.errors import InputError
from mvrec.geometry.mesh import PointCloud

OSD = ["test0", "test16", "test24", "test31", "test43", "test50", "test55", "test58"]
GRABBER = ["frame_20121214T142255.814212", "frame_20121214T142256.068683", "frame_20121214T142256.332395"]


def _o3d_points(path: Path) -> np.ndarray:
    import open3d as o3d

    return np.asarray(o3d.io.read_point_cloud(str(path), remove_nan_points=True).points)


# ------------------------------------------------------------------------------------ LZF
def test_lzf_known_stream():
    # literal "abc", then a back-reference of length 6 at distance 3 (overlapping copy)
    stream = bytes([2]) + b"abc" + bytes([(4 << 5) | 0, 2])
    assert lzf_decompress(stream, 9) == b"abcabcabc"


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=3000))
def test_lzf_round_trip_random(data):
    assert lzf_decompress(lzf_compress(data), len(data)) == data


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.binary(min_size=1, max_size=8), st.integers(1, 400)), max_size=12),
    st.integers(1, 9),
)
def test_lzf_round_trip_repetitive(chunks, distance):
    data = b"".join(c * k for c, k in chunks)
    comp = lzf_compress(data, distance=distance)
    assert lzf_decompress(comp, len(data)) == data


def test_lzf_compresses_runs():
    data = np.full(100_000, np.nan, np.float32).tobytes()
    assert len(lzf_compress(data)) < len(data) / 50


def test_lzf_corrupt_reference():
    with pytest.raises(InputError, match="before the start"):
        lzf_decompress(bytes([0x20, 0x05]), 3, source="x.pcd")


def test_lzf_truncated_literal():
    with pytest.raises(InputError, match="past the end"):
        lzf_decompress(bytes([10]) + b"abc", 11)


# ------------------------------------------------------------------------------- real data
@pytest.mark.data
@pytest.mark.parametrize("name", OSD)
def test_osd_scenes(data_dir, name):
    path = data_dir / "osd_mosd_subset" / "test" / f"{name}.pcd"
    c = read_pcd(path)
    if name in ("test43", "test58"):
        assert not c.is_organized and c.points.ndim == 2
        assert len(c) == {"test43": 170986, "test58": 186764}[name]
    else:
        assert c.shape == (480, 640)
    fm = c.finite_mask
    z = c.points[..., 2][fm]
    assert 0.3 < np.median(z) < 2.0
    label = c.fields["label"]
    assert label.dtype == np.uint32 and label.shape == c.shape
    assert np.all(label[~fm] == 0) and np.all(label[fm] > 0)  # label 0 = NaN point
    assert c.colors is not None and c.colors[fm].mean() > 50
    if name == "test43":  # cross-check with Open3D (once: it is slow)
        np.testing.assert_array_equal(_o3d_points(path), c.points[fm])


@pytest.mark.data
def test_osd_label_count(data_dir):
    c = read_pcd(data_dir / "osd_mosd_subset" / "test" / "test55.pcd")
    labels = np.unique(c.fields["label"])  # PROVENANCE's 23 include 0 (the NaN points)
    assert len(labels) == 23 and labels[0] == 0
    assert set(labels[(labels >= 1) & (labels < 10)].tolist()) == set(range(1, 8))


@pytest.mark.data
@pytest.mark.parametrize("frame", GRABBER)
def test_grabber_pcd_matches_depth_tiff(data_dir, frame):
    import cv2

    root = data_dir / "pcl_kinect_frames" / "grabber_sequence"
    c = read_pcd(root / "pcd" / f"{frame}.pcd")
    assert c.shape == (480, 640)
    np.testing.assert_array_equal(c.viewpoint, [0, 0, 0, 0, 1, 0, 0])
    depth_mm = cv2.imread(str(root / "tiff" / f"{frame}_depth.tiff"), cv2.IMREAD_UNCHANGED)
    z_mm = c.points[..., 2] * 1000.0
    both = np.isfinite(z_mm) & (depth_mm > 0)
    assert both.sum() > 250_000
    assert np.median(np.abs(z_mm[both] - depth_mm[both])) < 0.01
    assert np.all(np.isfinite(z_mm) == (depth_mm > 0))
    assert np.all(c.fields["alpha"] == 255)
    rgb = cv2.imread(str(root / "tiff" / f"{frame}_rgb.tiff"))[:, :, ::-1]
    assert np.mean(np.abs(rgb.astype(int) - c.colors.astype(int))) < 2.0


@pytest.mark.data
@pytest.mark.parametrize("data", ["binary_compressed", "ascii"])
def test_real_cloud_round_trip(data_dir, tmp_path, data):
    c = read_pcd(data_dir / "pcl_kinect_frames" / "grabber_sequence" / "pcd" / f"{GRABBER[0]}.pcd")
    write_pcd(tmp_path / "g.pcd", c, data=data)
    _assert_same(c, read_pcd(tmp_path / "g.pcd"))


@pytest.mark.data
def test_pcl_kinect_frames(data_dir):
    root = data_dir / "pcl_kinect_frames"
    for k in range(1, 6):
        c = read_pcd(root / "pairwise_room" / f"capture000{k}.pcd")
        n = int(c.finite_mask.sum())
        assert c.shape == (480, 640) and 244_000 <= n <= 250_000 and c.colors is None
        z = c.points[..., 2][c.finite_mask]
        assert z.min() > 1.3 and z.max() < 3.8
    mug = read_pcd(root / "table_scene_mug" / "table_scene_mug_stereo_textured.pcd")
    assert mug.shape == (480, 640) and int(mug.finite_mask.sum()) == 209_280
    assert mug.colors[mug.finite_mask].std() > 10
    assert np.all(mug.fields["alpha"][mug.finite_mask] == 255)  # PCL's alpha fix
    person = read_pcd(root / "template_alignment" / "person.pcd")
    assert person.shape == (480, 640)
    np.testing.assert_array_equal(
        _o3d_points(root / "template_alignment" / "person.pcd"), person.finite().points
    )


@pytest.mark.data
@pytest.mark.parametrize("k", range(6))
def test_ascii_templates_with_padding(data_dir, k):
    path = data_dir / "pcl_kinect_frames" / "template_alignment" / f"object_template_{k}.pcd"
    c = read_pcd(path)
    assert c.points.ndim == 2 and 1159 <= len(c) <= 1552
    assert "_" not in c.fields and c.colors is None
    np.testing.assert_allclose(_o3d_points(path), c.points, atol=1e-6)


@pytest.mark.data
def test_milk_recognition(data_dir):
    root = data_dir / "pcl_milk_recognition"
    model = read_pcd(root / "milk_model.pcd")
    assert model.points.shape == (12575, 3) and model.finite_mask.all()
    assert model.points[:, 2].min() > -0.9 and model.points[:, 2].max() < -0.6
    scene = read_pcd(root / "milk_cartoon_all_small_clorox.pcd")
    assert scene.shape == (480, 640) and int(scene.finite_mask.sum()) == 241_407
    fm = scene.finite_mask
    assert np.all(scene.fields["alpha"][fm] == 255)
    assert scene.colors[fm].mean() > 30 and scene.colors[fm].std() > 20
    seg = read_pcd(root / "milk_scene_segment.pcd")
    seg_c = read_pcd(root / "milk_scene_segment_color.pcd")
    assert seg.points.shape == (13704, 3)
    np.testing.assert_array_equal(seg.points, seg_c.points)
    assert np.all(seg_c.fields["alpha"] == 255) and seg_c.colors.std() > 10
    # the model's stored colour is uniform pure blue (Open3D reads the same)
    np.testing.assert_array_equal(np.unique(model.colors.reshape(-1, 3), axis=0), [[0, 0, 255]])
    np.testing.assert_array_equal(_o3d_points(root / "milk_model.pcd"), model.points)


# ------------------------------------------------------------------------------ round trips
def _cloud(rng, organised: bool, *, alpha: bool = True) -> PointCloud:
    lead = (6, 7) if organised else (40,)
    pts = rng.normal(size=(*lead, 3)).astype(np.float32).astype(np.float64)
    pts[rng.random(lead) < 0.2] = np.nan
    fields = {
        "label": rng.integers(0, 50, lead).astype(np.uint32),
        "intensity": rng.random(lead).astype(np.float32),
        "hist": rng.integers(-5, 5, (*lead, 4)).astype(np.int16),
        "big": rng.integers(0, 2**40, lead).astype(np.uint64),
    }
    if alpha:
        fields["alpha"] = rng.integers(0, 256, lead).astype(np.uint8)
    normals = rng.normal(size=(*lead, 3)).astype(np.float32).astype(np.float64)
    return PointCloud(
        points=pts,
        colors=rng.integers(0, 256, (*lead, 3)).astype(np.uint8),
        normals=normals,
        fields=fields,
        viewpoint=np.array([1.0, 2.0, 3.0, 0.0, 1.0, 0.0, 0.0]),
    )


def _assert_same(a: PointCloud, b: PointCloud) -> None:
    np.testing.assert_array_equal(a.points, b.points)  # NaN compare equal here
    np.testing.assert_array_equal(a.normals, b.normals)
    np.testing.assert_array_equal(a.colors, b.colors)
    np.testing.assert_array_equal(a.viewpoint, b.viewpoint)
    assert set(a.fields) == set(b.fields)
    for k in a.fields:
        assert a.fields[k].dtype == b.fields[k].dtype, k
        np.testing.assert_array_equal(a.fields[k], b.fields[k])


@pytest.mark.parametrize("data", ["binary_compressed", "binary", "ascii"])
@pytest.mark.parametrize("organised", [True, False])
def test_round_trip(tmp_path, rng, data, organised):
    c = _cloud(rng, organised)
    path = tmp_path / "c.pcd"
    write_pcd(path, c, data=data)
    back = read_pcd(path)
    assert back.is_organized == organised
    _assert_same(c, back)


def test_round_trip_float64_points(tmp_path, rng):
    c = PointCloud(points=rng.normal(size=(30, 3)))
    write_pcd(tmp_path / "c.pcd", c, points_dtype="float64")
    np.testing.assert_array_equal(read_pcd(tmp_path / "c.pcd").points, c.points)


def test_round_trip_rgb_without_alpha(tmp_path, rng):
    c = _cloud(rng, False, alpha=False)
    write_pcd(tmp_path / "c.pcd", c)
    assert b"rgb" in (tmp_path / "c.pcd").read_bytes()[:300]
    back = read_pcd(tmp_path / "c.pcd")
    np.testing.assert_array_equal(back.colors, c.colors)
    assert "alpha" not in back.fields


@pytest.mark.parametrize("data", ["binary_compressed", "binary", "ascii"])
def test_open3d_reads_what_we_write(tmp_path, rng, data):
    import open3d as o3d

    lead = (20, 30)
    pts = rng.normal(size=(*lead, 3)).astype(np.float32).astype(np.float64)
    pts[:6] = np.nan  # long NaN runs: the compressor emits overlapping back-references
    colors = rng.integers(0, 256, (*lead, 3)).astype(np.uint8)
    colors[10:] = (200, 100, 50)
    c = PointCloud(points=pts, colors=colors)
    path = tmp_path / "c.pcd"
    write_pcd(path, c, data=data)
    if data == "binary_compressed":
        assert path.stat().st_size < 0.8 * (20 * 30 * 16)
    o = o3d.io.read_point_cloud(str(path), remove_nan_points=True)
    f = c.finite()
    np.testing.assert_allclose(np.asarray(o.points), f.points, atol=1e-6)
    np.testing.assert_allclose(np.asarray(o.colors) * 255, f.colors, atol=0.51)


def test_reads_open3d_output(tmp_path, rng):
    import open3d as o3d

    pts = rng.normal(size=(50, 3))
    o = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    o.colors = o3d.utility.Vector3dVector(rng.integers(0, 256, (50, 3)) / 255.0)
    for compressed in (False, True):
        path = tmp_path / f"o3d_{compressed}.pcd"
        o3d.io.write_point_cloud(str(path), o, write_ascii=False, compressed=compressed)
        c = read_pcd(path)
        np.testing.assert_allclose(c.points, pts, atol=1e-6)
        np.testing.assert_allclose(c.colors, np.asarray(o.colors) * 255, atol=0.51)


def test_pcd_v05_header(tmp_path):
    path = tmp_path / "old.pcd"
    path.write_text(
        "VERSION .5\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 nan\n"
    )
    c = read_pcd(path)
    assert c.points.shape == (2, 3) and np.isnan(c.points[1, 2])
    np.testing.assert_array_equal(c.viewpoint, [0, 0, 0, 1, 0, 0, 0])


def test_ascii_packed_float_rgb(tmp_path):
    # PCL writes float rgb in ascii as the uint32 bits; other writers as the float value
    bits = np.array([0xFF102030], np.uint32)
    as_float = repr(float(bits.view(np.float32)[0]))
    path = tmp_path / "rgb.pcd"
    path.write_text(
        "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\n"
        f"POINTS 2\nDATA ascii\n0 0 1 {int(bits[0])}\n0 0 2 {as_float}\n"
    )
    c = read_pcd(path)
    np.testing.assert_array_equal(c.colors, [[0x10, 0x20, 0x30], [0x10, 0x20, 0x30]])


# ------------------------------------------------------------------------------- bad input
_HEAD = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {w}\nHEIGHT 1\nPOINTS {n}\nDATA {d}\n"


def _raises(path: Path, pattern: str) -> None:
    with pytest.raises(InputError, match=re.escape(str(path)) + ".*" + pattern):
        read_pcd(path)


def test_bad_missing_key(tmp_path):
    p = tmp_path / "nokey.pcd"
    p.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nCOUNT 1 1 1\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n")
    _raises(p, "missing the required key.*TYPE")


def test_bad_no_points_or_width(tmp_path):
    p = tmp_path / "nopoints.pcd"
    p.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nDATA ascii\n1 2 3\n")
    _raises(p, "POINTS")


def test_bad_unknown_type(tmp_path):
    p = tmp_path / "type.pcd"
    p.write_text(_HEAD.format(w=1, n=1, d="ascii").replace("TYPE F F F", "TYPE F F Q") + "1 2 3\n")
    _raises(p, "TYPE Q")


def test_bad_unknown_size(tmp_path):
    p = tmp_path / "size.pcd"
    p.write_text(_HEAD.format(w=1, n=1, d="ascii").replace("SIZE 4 4 4", "SIZE 4 4 3") + "1 2 3\n")
    _raises(p, "SIZE 3")


def test_bad_points_not_width_height(tmp_path):
    p = tmp_path / "count.pcd"
    p.write_text(_HEAD.format(w=2, n=3, d="ascii") + "1 2 3\n4 5 6\n7 8 9\n")
    _raises(p, "POINTS 3 does not equal WIDTH")


@pytest.mark.parametrize(
    ("size", "shown"),
    [("WIDTH 5\nHEIGHT 0\n", "5 × 0"), ("WIDTH 0\nHEIGHT 1\n", "0 × 1")],
    ids=["height_0", "width_0"],
)
def test_bad_no_points_and_width_times_height_zero(tmp_path, size, shown):
    # read as an empty cloud, although the 5 × 0 of the first is most likely a damaged HEIGHT
    p = tmp_path / "zero.pcd"
    p.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n" + size + "DATA binary\n")
    _raises(p, rf"no POINTS line and WIDTH × HEIGHT = {shown} = 0.*add POINTS 0")


@pytest.mark.parametrize(
    "size", ["WIDTH 0\nHEIGHT 0\n", "WIDTH 0\nHEIGHT 1\n", ""], ids=["0x0", "0x1", "v05"]
)
@pytest.mark.parametrize("data", ["ascii", "binary"])
def test_an_empty_cloud_with_points_0_is_read(tmp_path, size, data):
    # PCL writes an empty pcl::PointCloud as WIDTH 0 HEIGHT 0 (its default) or HEIGHT 1, POINTS 0
    p = tmp_path / "empty.pcd"
    p.write_text(
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n" + size + f"POINTS 0\nDATA {data}\n"
    )
    c = read_pcd(p)
    assert c.points.shape == (0, 3) and len(c) == 0


def test_bad_truncated_header(tmp_path):
    p = tmp_path / "head.pcd"
    p.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n")
    _raises(p, "ends before a DATA line")


def test_bad_short_binary(tmp_path):
    p = tmp_path / "short.pcd"
    p.write_bytes(_HEAD.format(w=4, n=4, d="binary").encode() + np.zeros(10, np.float32).tobytes())
    _raises(p, "truncated")


def test_bad_short_ascii(tmp_path):
    p = tmp_path / "shortascii.pcd"
    p.write_text(_HEAD.format(w=3, n=3, d="ascii") + "1 2 3\n")
    _raises(p, "3 point lines|1 point lines")


def test_bad_ascii_points_not_one_per_line(tmp_path):
    # two points' six values on one line passed the fast parser, which counted values only
    p = tmp_path / "oneline.pcd"
    p.write_text(_HEAD.format(w=2, n=2, d="ascii") + "1 2 3 4 5 6\n")
    _raises(p, "point lines")


# "# ..." lines send the ascii data past the fast (np.fromstring) parser to the line-by-line one;
# both must count point lines and values per line alike
_PARSERS = pytest.mark.parametrize("comment", ["", "# a comment line\n"], ids=["fast", "line_by_line"])


@_PARSERS
def test_bad_ascii_fewer_lines_than_points(tmp_path, comment):
    p = tmp_path / "fewer.pcd"
    p.write_text(_HEAD.format(w=3, n=3, d="ascii") + comment + "1 2 3\n4 5 6\n")
    _raises(p, r"has 2 point lines; the header declares 3 \(POINTS.*truncated.*set POINTS")


@_PARSERS
def test_bad_ascii_more_lines_than_points(tmp_path, comment):
    # the third point was dropped without a word
    p = tmp_path / "more.pcd"
    p.write_text(_HEAD.format(w=2, n=2, d="ascii") + comment + "1 2 3\n4 5 6\n7 8 9\n")
    _raises(p, r"has 3 point lines; the header declares 2 \(POINTS.*first extra one is point line 3")


@_PARSERS
def test_ascii_trailing_blank_lines_accepted(tmp_path, comment):
    p = tmp_path / "blank.pcd"
    p.write_text(_HEAD.format(w=2, n=2, d="ascii") + comment + "1 2 3\n\n4 5 6\n\n  \n\t\n\n")
    np.testing.assert_array_equal(read_pcd(p).points, [[1, 2, 3], [4, 5, 6]])


@_PARSERS
def test_bad_ascii_values_split_across_lines(tmp_path, comment):
    # right number of values and of lines, wrongly split: the fast parser read (1 2 3) (4 5 6)
    p = tmp_path / "split.pcd"
    p.write_text(_HEAD.format(w=2, n=2, d="ascii") + comment + "1 2\n3 4 5 6\n")
    _raises(p, r"point line 1 has 2 values; 3 \(the sum of COUNT\)")


def test_bad_truncated_compressed(tmp_path, rng):
    good = tmp_path / "good.pcd"
    write_pcd(good, PointCloud(points=rng.normal(size=(100, 3))))
    raw = good.read_bytes()
    p = tmp_path / "cut.pcd"
    p.write_bytes(raw[:-50])
    _raises(p, "truncated")


def test_bad_corrupt_lzf(tmp_path):
    head = _HEAD.format(w=2, n=2, d="binary_compressed").encode()
    stream = bytes([0x20, 0x30]) + b"\x00" * 30  # a back-reference before the start of the data
    p = tmp_path / "corrupt.pcd"
    p.write_bytes(head + struct.pack("<II", len(stream), 24) + stream)
    _raises(p, "corrupt LZF")


def test_bad_declared_size(tmp_path):
    head = _HEAD.format(w=2, n=2, d="binary_compressed").encode()
    stream = lzf_compress(b"\x00" * 20)
    p = tmp_path / "usize.pcd"
    p.write_bytes(head + struct.pack("<II", len(stream), 20) + stream)
    _raises(p, "declares 20 uncompressed bytes")


def test_bad_duplicate_field(tmp_path):
    # the second x overwrote the first: the point read as (9, 2, 3)
    p = tmp_path / "dup.pcd"
    p.write_text(
        "VERSION 0.7\nFIELDS x y z x\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 1\nHEIGHT 1\n"
        "POINTS 1\nDATA ascii\n1 2 3 9\n"
    )
    _raises(p, r"FIELDS names 'x' twice \(FIELDS x y z x\)")


@pytest.mark.parametrize(
    ("lines", "pattern"),
    [
        # the last one was kept: five points were declared, two read without a word
        (
            ("WIDTH 2", "HEIGHT 1", "POINTS 5", "POINTS 2"),
            r"gives POINTS twice, on line 8 \('POINTS 5'\) and line 9 \('POINTS 2'\)",
        ),
        # the second FIELDS line was kept: x and y swapped without a word
        (
            ("FIELDS y x z", "WIDTH 2", "HEIGHT 1", "POINTS 2"),
            r"gives FIELDS twice, on line 2 \('FIELDS x y z'\) and line 6 \('FIELDS y x z'\)",
        ),
        # COLUMNS is PCD v0.5's name for FIELDS
        (
            ("COLUMNS x y z", "WIDTH 2", "HEIGHT 1", "POINTS 2"),
            r"gives FIELDS twice, on line 2 \('FIELDS x y z'\) and line 6 \('COLUMNS x y z'\)",
        ),
    ],
    ids=["POINTS", "FIELDS", "COLUMNS"],
)
def test_bad_header_key_given_twice(tmp_path, lines, pattern):
    p = tmp_path / "twice.pcd"
    head = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n" + "\n".join(lines)
    p.write_text(head + "\nDATA ascii\n1 2 3\n4 5 6\n")
    _raises(p, pattern)


def test_repeated_padding_fields(tmp_path):
    # "_" marks padding, and a file may have several padding fields
    p = tmp_path / "pad.pcd"
    p.write_text(
        "VERSION 0.7\nFIELDS x _ y z _\nSIZE 4 1 4 4 1\nTYPE F U F F U\nCOUNT 1 2 1 1 4\nWIDTH 1\n"
        "HEIGHT 1\nPOINTS 1\nDATA ascii\n1 0 0 2 3 0 0 0 0\n"
    )
    c = read_pcd(p)
    np.testing.assert_array_equal(c.points, [[1, 2, 3]])
    assert c.fields == {}


def _compressed(path: Path, fields: str, sizes: str, types: str, counts: str, n: int, raw: bytes) -> None:
    comp = lzf_compress(raw)
    path.write_bytes(
        f"VERSION 0.7\nFIELDS {fields}\nSIZE {sizes}\nTYPE {types}\nCOUNT {counts}\nWIDTH {n}\n"
        f"HEIGHT 1\nPOINTS {n}\nDATA binary_compressed\n".encode()
        + struct.pack("<II", len(comp), len(raw))
        + comp
    )


_XYZ = np.arange(6, dtype=np.float32).reshape(3, 2)  # x, y, z of two points, field after field


def test_compressed_padding_fields_left_out_of_the_stream(tmp_path):
    # PCL's reader and writer leave the padding fields _ out of the compressed stream; this
    # was refused as "declares 24 uncompressed bytes; ... 32 were expected"
    p = tmp_path / "pcl_pad.pcd"
    _compressed(p, "x y z _", "4 4 4 1", "F F F U", "1 1 1 4", 2, _XYZ.tobytes())
    np.testing.assert_array_equal(read_pcd(p).points, _XYZ.T)


def test_compressed_padding_fields_in_the_stream(tmp_path):
    p = tmp_path / "o3d_pad.pcd"
    _compressed(p, "x y z _", "4 4 4 1", "F F F U", "1 1 1 4", 2, _XYZ.tobytes() + bytes(8))
    np.testing.assert_array_equal(read_pcd(p).points, _XYZ.T)


def test_compressed_page_padding_after_the_stream(tmp_path):
    # PCL stretches the file to whole memory pages: bytes after the stream are not data
    p = tmp_path / "page.pcd"
    _compressed(p, "x y z", "4 4 4", "F F F", "1 1 1", 2, _XYZ.tobytes())
    p.write_bytes(p.read_bytes() + bytes(4000) + b"\n")
    np.testing.assert_array_equal(read_pcd(p).points, _XYZ.T)


def test_binary_page_slack_after_the_data(tmp_path):
    # PCL before 1.9 made the file one page plus the data: 4096 - len(header) bytes follow it
    head = _HEAD.format(w=2, n=2, d="binary").encode()
    p = tmp_path / "pcl18.pcd"
    p.write_bytes(head + _XYZ.T.tobytes() + bytes(4096 - len(head)))
    np.testing.assert_array_equal(read_pcd(p).points, _XYZ.T)


def test_bad_declared_size_with_padding(tmp_path):
    p = tmp_path / "usize_pad.pcd"
    _compressed(p, "x y z _", "4 4 4 1", "F F F U", "1 1 1 4", 2, _XYZ.tobytes() + bytes(4))
    _raises(p, r"declares 28 uncompressed bytes; 2 points × 16 bytes = 32, or 24 without the padding")


def test_bad_compressed_stream_longer_than_declared(tmp_path):
    # a stream that goes on past the declared size was called "truncated"
    head = _HEAD.format(w=2, n=2, d="binary_compressed").encode()
    stream = lzf_compress(bytes(24)) + bytes([3]) + b"more"
    p = tmp_path / "long.pcd"
    p.write_bytes(head + struct.pack("<II", len(stream), 24) + stream)
    _raises(p, rf"decodes to more than the 24 bytes declared.*input byte \d+ of {len(stream)}\)")


def test_bad_no_xyz(tmp_path):
    p = tmp_path / "noxyz.pcd"
    p.write_text(_HEAD.format(w=1, n=1, d="ascii").replace("FIELDS x y z", "FIELDS a b c") + "1 2 3\n")
    _raises(p, "no 'x' field")


def test_bad_missing_file(tmp_path):
    _raises(tmp_path / "nothere.pcd", "cannot read")


def test_write_bad_encoding(tmp_path, rng):
    with pytest.raises(InputError, match="data must be"):
        write_pcd(tmp_path / "x.pcd", PointCloud(points=rng.normal(size=(3, 3))), data="zip")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("ftype", "value"),
    [
        ("U 4", "-1"),  # was read as 4294967295
        ("U 4", "nan"),  # was read as 0, with a RuntimeWarning
        ("U 1", "300"),  # was read as 44
        ("I 4", "2.5"),  # was read as 2
        ("U 8", "-1"),  # was a raw OverflowError
        ("U 2", "x7"),  # the message showed the first values of the column, not this one
    ],
)
def test_bad_ascii_integer_field_value(tmp_path, ftype, value):
    t, size = ftype.split()
    p = tmp_path / "label.pcd"
    p.write_text(
        f"VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 {size}\nTYPE F F F {t}\nCOUNT 1 1 1 1\nWIDTH 2\n"
        f"HEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 7\n1 2 3 {value}\n"
    )
    _raises(p, rf"field 'label' is TYPE {t} SIZE {size}.*holds '{re.escape(value)}'")


def test_bad_ascii_float_value_named(tmp_path):
    # the message showed the column's first three values ('3', '3', '3'), not the bad one
    p = tmp_path / "oops.pcd"
    p.write_text(_HEAD.format(w=5, n=5, d="ascii") + "1 2 3\n" * 4 + "1 2 oops\n")
    _raises(p, r"field 'z' is TYPE F SIZE 4 \(float32\) but holds 'oops' \(point line 5\)")


@_PARSERS
def test_bad_ascii_float32_overflow(tmp_path, comment):
    # 1e39 became inf, with a RuntimeWarning from numpy's cast; an "inf" in the text stays inf
    p = tmp_path / "big.pcd"
    p.write_text(_HEAD.format(w=2, n=2, d="ascii") + comment + "1 2 inf\n1 2 1e39\n")
    _raises(p, r"field 'z' is TYPE F SIZE 4 \(float32\) but holds '1e39' \(point line 2\)")


# text of a point with one value per float size: F 4 (float32) or F 8 (float64) x y z
def _float_head(size: int, n: int) -> str:
    return _HEAD.format(w=n, n=n, d="ascii").replace("SIZE 4 4 4", f"SIZE {size} {size} {size}")


@_PARSERS
@pytest.mark.parametrize("size", [4, 8])
def test_bad_ascii_float_literal_beyond_float64(tmp_path, comment, size):
    # 1e999 overflows float64 itself: it read as inf without a word, in F 8 and F 4 fields alike
    # (the float32 check of b7c2bbd caught only values finite in float64, such as 1e39)
    p = tmp_path / "huge.pcd"
    p.write_text(_float_head(size, 3) + comment + "1 2 inf\n1 2 -Infinity\n1 2 -1e999\n")
    _raises(
        p,
        rf"field 'z' is TYPE F SIZE {size} \(float{8 * size}\) but holds '-1e999' \(point line 3\), "
        r"which is beyond .* would read as inf",
    )


@_PARSERS
@pytest.mark.parametrize("size", [4, 8])
def test_ascii_inf_and_nan_literals_stay_inf_and_nan(tmp_path, comment, size):
    # what a writer wrote as infinite or NaN is read as such, in every spelling numpy parses
    p = tmp_path / "inf.pcd"
    p.write_text(_float_head(size, 2) + comment + "inf -inf nan\n+Infinity -INF 1.5\n")
    np.testing.assert_array_equal(read_pcd(p).points, [[np.inf, -np.inf, np.nan], [np.inf, -np.inf, 1.5]])


def test_bad_rgba_and_alpha_fields(tmp_path):
    # the alpha field silently replaced the alpha channel of rgba in fields["alpha"]
    p = tmp_path / "alpha.pcd"
    p.write_text(
        "VERSION 0.7\nFIELDS x y z rgba alpha\nSIZE 4 4 4 4 1\nTYPE F F F U U\nCOUNT 1 1 1 1 1\n"
        "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3 4278190335 7\n"
    )
    _raises(p, r"both an 'rgba' and an 'alpha' field")


@pytest.mark.parametrize(
    ("value", "pattern"),
    [
        ("nan", r"1 of 2 values \(first at point line 2\) are nan"),  # was read as (192, 0, 0)
        ("-nan", r"1 of 2 values \(first at point line 2\) are nan"),
        ("4294967296", r"holds '4294967296', which is not a 32-bit colour"),  # was black
        # beyond float32: 1e39 raised numpy's RuntimeWarning (read as (128, 0, 0) without -W error),
        # 1e999 read as (128, 0, 0) without a word
        ("1e39", r"holds '1e39' \(point line 2\), a float beyond float32's range"),
        ("-1e999", r"holds '-1e999' \(point line 2\), a float beyond float32's range"),
    ],
)
def test_bad_ascii_packed_float_rgb(tmp_path, value, pattern):
    # PCL before 1.8 printed float rgb as a float: an opaque colour's float is a NaN
    path = tmp_path / "rgb.pcd"
    path.write_text(
        "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\n"
        f"POINTS 2\nDATA ascii\n0 0 1 4278190335\n0 0 2 {value}\n"
    )
    _raises(path, rf"field 'rgb'.*{pattern}")
