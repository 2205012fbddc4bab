"""Procedural textures: shape, determinism, SIFT richness, atlas layout, errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.sim import textures as tx

GENERATORS = {**tx.TEXTURE_STYLES, "clock_face": tx.clock_face}


@pytest.mark.parametrize("style", sorted(GENERATORS))
def test_shape_dtype_and_determinism(style):
    f = GENERATORS[style]
    a = f(256, rng=7)
    assert a.shape == (256, 256, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, f(256, rng=7))
    np.testing.assert_array_equal(a, f(256, rng=np.random.default_rng(7)))
    assert not np.array_equal(a, f(256, rng=8))
    assert a.std() > 20, "a texture should have contrast"


@pytest.mark.parametrize("style", sorted(GENERATORS))
def test_rectangular_size(style):
    img = GENERATORS[style]((96, 200), rng=0)
    assert img.shape == (96, 200, 3)


@pytest.mark.parametrize("style", sorted(GENERATORS))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sift_finds_at_least_100_keypoints(style, seed):
    img = GENERATORS[style](256, rng=seed)
    keypoints = cv2.SIFT_create().detect(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), None)
    assert len(keypoints) >= 100


def test_random_texture_picks_a_style_reproducibly():
    a = tx.random_texture(64, rng=3)
    np.testing.assert_array_equal(a, tx.random_texture(64, rng=3))
    np.testing.assert_array_equal(tx.random_texture(64, rng=5, style="label"), tx.label(64, rng=5))


def test_uniform():
    img = tx.uniform((16, 24), colour=(10, 20, 30))
    assert img.shape == (16, 24, 3)
    assert (img == [10, 20, 30]).all()


def test_atlas_layout_row_zero_is_v_one():
    tiles = [tx.uniform(32, colour=(40 * i, 0, 0)) for i in range(5)]
    atlas = tx.make_atlas(tiles, pad=2)
    H, W = atlas.texture.shape[:2]
    assert (H, W) == (64, 96)  # 5 tiles → 3 columns × 2 rows
    assert atlas.n_tiles == 5
    for i, (u0, v0, u1, v1) in enumerate(atlas.rects):
        assert 0 <= u0 < u1 <= 1 and 0 <= v0 < v1 <= 1
        # The texel under the rectangle's centre belongs to tile i (row = (1 - v) * H).
        uc, vc = atlas.map_uv(i, [0.5, 0.5])
        row, col = int((1 - vc) * H), int(uc * W)
        assert atlas.texture[row, col, 0] == 40 * i
        # Tile 0 is the top-left one: its v range is the top of the texture.
    assert atlas.rects[0, 3] > atlas.rects[3, 3]
    # The padding keeps corners a couple of texels inside the tile.
    u, v = atlas.map_uv(0, [0.0, 1.0])
    assert u == pytest.approx(2 / W) and v == pytest.approx(1 - 2 / H)


def test_atlas_is_read_only():
    atlas = tx.make_atlas([tx.uniform(16)])
    with pytest.raises(ValueError, match="read-only"):
        atlas.texture[0, 0, 0] = 1


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: tx.value_noise(8), "16..4096"),
        (lambda: tx.blobs("big"), "size must be an int"),
        (lambda: tx.random_texture(32, style="plaid"), "unknown texture style 'plaid'; choose one of"),
        (lambda: tx.uniform(16, colour=(300, 0, 0)), "0..255"),
        (lambda: tx.make_atlas([]), "at least one tile"),
        (lambda: tx.make_atlas([tx.uniform(16), tx.uniform(32)]), "one shape"),
        (lambda: tx.make_atlas([np.zeros((16, 16), np.uint8)]), r"\(h, w, 3\) uint8"),
        (lambda: tx.make_atlas([tx.uniform(16)], pad=8), "pad must be"),
        (lambda: tx.make_atlas([tx.uniform(16)]).map_uv(1, [0.5, 0.5]), "tile must be 0..0"),
        (lambda: tx.make_atlas([tx.uniform(16)]).map_uv(0, [1.5, 0.5]), r"\[0, 1\]"),
    ],
)
def test_errors(call, match):
    with pytest.raises(InputError, match=match):
        call()
