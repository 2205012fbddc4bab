import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.perception.edges import edge_features, hull_mask


def _square_image():
    img = np.zeros((60, 80), np.uint8)
    img[20:40, 30:50] = 200
    return img


def test_edges_of_a_square_lie_on_its_border():
    img = _square_image()
    f = edge_features(img, np.ones_like(img, bool))
    assert len(f) > 40
    x, y = f.points[:, 0], f.points[:, 1]
    near_border = (np.minimum(np.abs(x - 29.5), np.abs(x - 49.5)) <= 1.5) | (
        np.minimum(np.abs(y - 19.5), np.abs(y - 39.5)) <= 1.5
    )
    assert near_border.all()
    # the gradient points from dark to bright, i.e. into the square on its left edge
    left = np.abs(x - 29.5) <= 1.5
    assert np.all(np.abs(f.orientation[left & (y > 24) & (y < 36)]) < 0.3)


def test_roi_restricts_the_features():
    img = _square_image()
    roi = np.zeros_like(img, bool)
    roi[:, :40] = True
    f = edge_features(img, roi)
    assert len(f) > 0 and f.points[:, 0].max() < 40


def test_hull_mask():
    m = hull_mask([[10, 10], [30, 10], [20, 30]], (40, 40))
    assert m[15, 20] and not m[35, 35]


def test_bad_input():
    img = _square_image()
    with pytest.raises(InputError, match="roi is empty"):
        edge_features(img, np.zeros_like(img, bool))
    with pytest.raises(InputError, match="roi must have the image's shape"):
        edge_features(img, np.ones((10, 10), bool))
    with pytest.raises(InputError, match="uint8"):
        edge_features(img.astype(float), np.ones_like(img, bool))
    with pytest.raises(InputError, match="at least 3 points"):
        hull_mask([[0, 0], [1, 1]], (5, 5))


def test_canny_parameters_are_checked():
    # aperture 4 raised OpenCV's cv2.error (-206 Bad flag), blur_sigma NaN or < 0 silently
    # skipped the blur, and low > high was swapped inside OpenCV without a word.
    img = _square_image()
    roi = np.ones_like(img, bool)
    for bad in (4, 1, 9, 3.5, True):
        with pytest.raises(InputError, match=r"aperture must be 3, 5 or 7 \(Sobel kernel size\); got"):
            edge_features(img, roi, aperture=bad)
    for bad in (np.nan, -1.0):
        with pytest.raises(InputError, match="blur_sigma"):
            edge_features(img, roi, blur_sigma=bad)
    with pytest.raises(InputError, match=r"low_threshold must be ≤ high_threshold; got 200.0 > 100.0"):
        edge_features(img, roi, low_threshold=200, high_threshold=100)
    with pytest.raises(InputError, match="high_threshold must be finite"):
        edge_features(img, roi, high_threshold=np.inf)
    assert len(edge_features(img, roi, aperture=np.int64(5), blur_sigma=0)) > 0


def test_hull_mask_needs_a_height_and_a_width():
    # (10,) gave a 1-D mask, (10, 10, 3) a 3-D one, (-1, 10) NumPy's "negative dimensions are
    # not allowed" and (10.5, 10) a TypeError.
    tri = [[0, 0], [5, 0], [0, 5]]
    for bad in ((10,), (10, 10, 3), 10, "ab", None):
        with pytest.raises(InputError, match=r"shape must be the mask's \(height, width\) in pixels"):
            hull_mask(tri, bad)
    with pytest.raises(InputError, match=r"shape\[0\] must be an integer ≥ 1; got -1"):
        hull_mask(tri, (-1, 10))
    with pytest.raises(InputError, match=r"shape\[0\] must be an integer ≥ 1; got 10\.5"):
        hull_mask(tri, (10.5, 10))
    assert hull_mask(tri, np.array([8, 6])).shape == (8, 6)
    assert hull_mask(tri, (8.0, 6)).shape == (8, 6)
