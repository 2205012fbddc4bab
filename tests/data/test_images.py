"""Tests of mvrec.data.images: round trips, channel order, depth quantisation, bad files."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mvrec.data.images import (
    read_depth_png,
    read_mask_png,
    read_rgb,
    write_depth_png,
    write_mask_png,
    write_rgb,
)
from mvrec.errors import InputError


@pytest.fixture()
def rgb(rng):
    return rng.integers(0, 256, size=(48, 64, 3), dtype=np.uint8)


def test_rgb_png_round_trip_is_exact(tmp_path, rgb):
    p = tmp_path / "a.png"
    write_rgb(p, rgb)
    out = read_rgb(p, expected_size=(48, 64))
    assert out.dtype == np.uint8 and out.shape == (48, 64, 3)
    np.testing.assert_array_equal(out, rgb)


def test_rgb_is_stored_as_bgr_on_disk(tmp_path):
    img = np.zeros((4, 5, 3), dtype=np.uint8)
    img[..., 0] = 200  # red
    p = tmp_path / "red.png"
    write_rgb(p, img)
    raw = cv2.imdecode(np.frombuffer(p.read_bytes(), np.uint8), cv2.IMREAD_UNCHANGED)
    assert raw[0, 0].tolist() == [0, 0, 200]  # OpenCV's BGR order
    assert read_rgb(p)[0, 0].tolist() == [200, 0, 0]


def test_rgb_jpeg_round_trip_is_close(tmp_path):
    img = np.full((48, 64, 3), (10, 120, 240), dtype=np.uint8)
    p = tmp_path / "a.jpg"
    write_rgb(p, img)
    out = read_rgb(p)
    assert np.abs(out.astype(int) - img).max() <= 3


def test_rgba_png_drops_alpha(tmp_path):
    bgra = np.zeros((3, 3, 4), dtype=np.uint8)
    bgra[..., 2] = 50  # red in BGRA
    bgra[..., 3] = 255
    p = tmp_path / "rgba.png"
    cv2.imwrite(str(p), bgra)
    assert read_rgb(p)[0, 0].tolist() == [50, 0, 0]


def test_depth_round_trip_within_half_a_step(tmp_path, rng):
    depth = rng.uniform(0.3, 6.0, size=(48, 64)).astype(np.float32)
    depth[:5] = 0.0
    p = tmp_path / "d.png"
    write_depth_png(p, depth, depth_scale_mm=0.1)
    out = read_depth_png(p, depth_scale_mm=0.1, expected_size=(48, 64))
    assert out.dtype == np.float32
    assert np.abs(out - depth).max() <= 0.05e-3 + 1e-6
    assert np.all(out[:5] == 0)


def test_depth_known_values(tmp_path):
    depth = np.array([[0.0, 1.0], [0.0125, 2.5]], dtype=np.float32)
    p = tmp_path / "d.png"
    write_depth_png(p, depth, depth_scale_mm=0.5)
    raw = cv2.imdecode(np.frombuffer(p.read_bytes(), np.uint8), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16
    assert raw.tolist() == [[0, 2000], [25, 5000]]
    np.testing.assert_allclose(read_depth_png(p, depth_scale_mm=0.5), depth, atol=1e-7)


def test_quantised_depth_round_trips_exactly(tmp_path, rng):
    depth = (rng.integers(0, 60000, size=(48, 64)) * 0.1e-3).astype(np.float32)
    p = tmp_path / "d.png"
    write_depth_png(p, depth, depth_scale_mm=0.1)
    np.testing.assert_array_equal(read_depth_png(p, depth_scale_mm=0.1), depth)


@pytest.mark.parametrize(
    ("value", "match"),
    [(np.nan, "NaN or inf"), (np.inf, "NaN or inf"), (-0.1, "≥ 0"), (7.0, "does not fit a 16-bit PNG")],
)
def test_bad_depth_is_refused_not_clipped(tmp_path, value, match):
    depth = np.ones((4, 4), dtype=np.float32)
    depth[1, 2] = value
    p = tmp_path / "bad_depth.png"
    with pytest.raises(InputError, match=match) as info:
        write_depth_png(p, depth, depth_scale_mm=0.1)
    assert "bad_depth.png" in str(info.value)
    assert not p.exists()


def test_tiny_positive_depth_would_become_no_data(tmp_path):
    depth = np.full((2, 2), 1e-5, dtype=np.float32)
    with pytest.raises(InputError, match="round to 0"):
        write_depth_png(tmp_path / "d.png", depth, depth_scale_mm=1.0)


def test_depth_scale_must_be_positive(tmp_path):
    with pytest.raises(InputError, match="depth_scale_mm"):
        write_depth_png(tmp_path / "d.png", np.zeros((2, 2)), depth_scale_mm=0)


def test_eight_bit_depth_is_wrong_bit_depth(tmp_path):
    p = tmp_path / "depth8.png"
    cv2.imwrite(str(p), np.zeros((4, 4), dtype=np.uint8))
    with pytest.raises(InputError, match=r"depth8\.png.*16-bit"):
        read_depth_png(p)


def test_sixteen_bit_image_is_not_rgb(tmp_path):
    p = tmp_path / "wide.png"
    cv2.imwrite(str(p), np.zeros((4, 4, 3), dtype=np.uint16))
    with pytest.raises(InputError, match=r"wide\.png.*8-bit colour"):
        read_rgb(p)


def test_truncated_png_names_the_file(tmp_path, rgb):
    p = tmp_path / "cut.png"
    write_rgb(p, rgb)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match=r"cut\.png.*truncated"):
        read_rgb(p)


def test_empty_and_garbage_files(tmp_path):
    (tmp_path / "empty.png").write_bytes(b"")
    (tmp_path / "junk.png").write_bytes(b"not an image at all")
    for name in ("empty.png", "junk.png"):
        with pytest.raises(InputError, match=name.replace(".", r"\.")):
            read_mask_png(tmp_path / name)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"nope\.png.*not found"):
        read_depth_png(tmp_path / "nope.png")


def test_expected_size_mismatch_names_file(tmp_path, rgb):
    p = tmp_path / "small.png"
    write_rgb(p, rgb)
    with pytest.raises(InputError, match=r"small\.png.*64×48.*640×480"):
        read_rgb(p, expected_size=(480, 640))


def test_write_refuses_unknown_suffix_and_bad_arrays(tmp_path, rgb):
    with pytest.raises(InputError, match="suffix"):
        write_rgb(tmp_path / "a.bmp", rgb)
    with pytest.raises(InputError, match=r"\(H, W, 3\) uint8"):
        write_rgb(tmp_path / "a.png", rgb.astype(np.float32))
    with pytest.raises(InputError, match="writable"):
        write_rgb(tmp_path / "no" / "such" / "dir.png", rgb)


def test_mask_bool_is_written_as_255(tmp_path):
    m = np.zeros((6, 7), dtype=bool)
    m[2:4, 3:5] = True
    p = tmp_path / "m.png"
    write_mask_png(p, m)
    out = read_mask_png(p, expected_size=(6, 7))
    assert out.dtype == np.uint8
    np.testing.assert_array_equal(out, m.astype(np.uint8) * 255)


def test_mask_labels_choose_bit_depth(tmp_path):
    small = np.arange(12).reshape(3, 4)
    big = small * 5000
    write_mask_png(tmp_path / "s.png", small)
    write_mask_png(tmp_path / "b.png", big)
    assert read_mask_png(tmp_path / "s.png").dtype == np.uint8
    out = read_mask_png(tmp_path / "b.png")
    assert out.dtype == np.uint16
    np.testing.assert_array_equal(out, big)
    write_mask_png(tmp_path / "s16.png", small, bit_depth=16)
    assert read_mask_png(tmp_path / "s16.png").dtype == np.uint16


@pytest.mark.parametrize(
    ("mask", "bit_depth", "match"),
    [
        (np.full((2, 2), 300), 8, "does not fit 8 bits"),
        (np.full((2, 2), 70000), None, "does not fit 16 bits"),
        (np.full((2, 2), -1), None, "≥ 0"),
        (np.full((2, 2), 0.5), None, "boolean or integer"),
        (np.zeros((2, 2, 3), dtype=np.uint8), None, "2-D"),
    ],
)
def test_bad_masks(tmp_path, mask, bit_depth, match):
    with pytest.raises(InputError, match=match):
        write_mask_png(tmp_path / "m.png", mask, bit_depth=bit_depth)


def test_colour_mask_file_is_refused(tmp_path, rgb):
    p = tmp_path / "colour_mask.png"
    write_rgb(p, rgb)
    with pytest.raises(InputError, match=r"colour_mask\.png.*single-channel"):
        read_mask_png(p)
