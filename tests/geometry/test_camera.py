import warnings

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import (
    CameraIntrinsics,
    PrincipalPointWarning,
    depth_from_points,
    points_from_depth,
    project_points,
)


def test_back_projection_and_projection_are_inverse(rng):
    K = CameraIntrinsics.default(64, 48)
    depth = rng.uniform(0.5, 3.0, size=(48, 64)).astype(np.float32)
    depth[5, 7] = 0.0
    pts = points_from_depth(depth, K)
    assert pts.shape == (48, 64, 3) and np.all(np.isnan(pts[5, 7]))
    uv = project_points(pts.reshape(-1, 3), K).reshape(48, 64, 2)
    v, u = np.mgrid[0:48, 0:64]
    ok = depth > 0
    assert np.allclose(uv[ok, 0], u[ok]) and np.allclose(uv[ok, 1], v[ok])
    assert np.allclose(depth_from_points(pts, K), depth, atol=1e-6)


def test_known_pixel():
    K = CameraIntrinsics(fx=500, fy=400, cx=320, cy=240, width=640, height=480)
    assert np.allclose(project_points([[0.1, -0.2, 2.0]], K), [[345.0, 200.0]])
    assert np.isnan(project_points([[0, 0, -1.0]], K)).all()
    assert np.allclose(K.K, [[500, 0, 320], [0, 400, 240], [0, 0, 1]])
    assert CameraIntrinsics.from_matrix(K.K, 640, 480) == K


def test_scaled_keeps_pixel_centres():
    K = CameraIntrinsics.default(640, 480)
    half = K.scaled(0.5)
    assert (half.width, half.height) == (320, 240)
    # the image centre stays the image centre
    assert np.isclose(half.cx, (half.width - 1) / 2) and np.isclose(half.cy, (half.height - 1) / 2)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fx": 0}, "fx must be > 0"),
        ({"width": 0}, "width must be a positive integer"),
        ({"cx": float("nan")}, "cx must be finite"),
    ],
)
def test_bad_intrinsics(kwargs, match):
    base = {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}
    with pytest.raises(InputError, match=match):
        CameraIntrinsics(**{**base, **kwargs})


def test_depth_size_must_match():
    with pytest.raises(InputError, match=r"depth must have shape \(480, 640\)"):
        points_from_depth(np.zeros((10, 10), np.float32), CameraIntrinsics.default())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        # each of these used to raise a raw TypeError / ValueError, or pass as 1 pixel
        ({"width": None}, r"width must be a positive integer \(pixels\); got None"),
        ({"height": float("nan")}, r"height must be a positive integer \(pixels\); got nan"),
        ({"width": True}, r"width must be a positive integer \(pixels\); got True"),
        ({"width": np.bool_(True)}, r"width must be a positive integer \(pixels\); got .*True"),
        ({"width": 640.5}, r"width must be a positive integer \(pixels\); got 640\.5"),
        ({"height": "480"}, r"height must be a positive integer \(pixels\); got '480'"),
        ({"height": -480}, r"height must be a positive integer \(pixels\); got -480"),
        ({"cx": None}, "cx must be a number; got None"),
        ({"cy": "239.5px"}, "cy must be a number; got '239.5px'"),
    ],
)
def test_intrinsics_name_the_bad_field(kwargs, match):
    base = {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}
    with pytest.raises(InputError, match=match):
        CameraIntrinsics(**{**base, **kwargs})


def test_intrinsics_take_a_whole_number_of_pixels_of_any_number_type():
    # width and height are checked with is_count: a whole float or a NumPy integer is a size
    K = CameraIntrinsics(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=np.int64(640), height=480.0)
    assert (K.width, K.height) == (640, 480) and type(K.width) is int and type(K.height) is int


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"cx": 959.5},
            r"cx .* must lie in the image, −0\.5 ≤ cx ≤ width − 0\.5 = 639\.5; got 959\.5",
        ),  # a 1920-px K
        # 1,480 px above the far border with fy = 525 px: 70° off the axis, beyond any crop
        (
            {"cy": -1000.0},
            r"cy .* must lie in the image, −0\.5 ≤ cy ≤ height − 0\.5 = 479\.5; got -1000\.0\. .*"
            r"tan 60° · fy = 909\.3 px from cy\); the far border of this one is 1479\.5 px = 70° off it",
        ),
    ],
)
def test_principal_point_outside_the_image_is_refused(kwargs, match):
    base = {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}
    with pytest.raises(InputError, match=match):
        CameraIntrinsics(**{**base, **kwargs})
    # the edges of the image (pixel centres at 0 … width − 1, borders at ±0.5) are fine
    K = CameraIntrinsics(**{**base, "cx": -0.5, "cy": 479.5})
    assert (K.cx, K.cy) == (-0.5, 479.5)


@pytest.mark.parametrize(
    ("points", "match"),
    [
        # (3, 4) homogeneous points were reshaped to (4, 3) rows of mixed coordinates, an
        # all-empty depth image and no word; (4, 2) raised numpy's "cannot reshape".
        (np.ones((3, 4)), r"points_cam must have shape \(n, 3\) or \(H, W, 3\); got \(3, 4\)"),
        (np.ones((4, 2)), r"points_cam must have shape \(n, 3\) or \(H, W, 3\); got \(4, 2\)"),
        (np.ones(3), r"points_cam must have shape \(n, 3\) or \(H, W, 3\); got \(3,\)"),
        ("abc", "points_cam must be convertible to a float64 array"),
    ],
)
def test_depth_from_points_refuses_other_shapes(points, match):
    with pytest.raises(InputError, match=match):
        depth_from_points(points, CameraIntrinsics.default(64, 48))


def test_depth_from_points_takes_flat_and_organised_clouds():
    K = CameraIntrinsics.default(64, 48)
    pts = points_from_depth(np.full((48, 64), 1.5, np.float32), K)
    assert np.allclose(depth_from_points(pts, K), 1.5)
    assert np.allclose(depth_from_points(pts.reshape(-1, 3), K), 1.5)
    assert not depth_from_points(np.zeros((0, 3)), K).any()


def test_points_from_depth_wants_metres_not_sensor_units():
    # a raw 16-bit depth PNG (millimetres) became a cloud 1000 times too large
    K = CameraIntrinsics.default(64, 48)
    with pytest.raises(
        InputError,
        match=r"depth must be a float image in metres; got uint16\. .*divide by its depth scale .*1000",
    ):
        points_from_depth(np.full((48, 64), 1500, np.uint16), K)
    with pytest.raises(InputError, match="depth must be a float image in metres; got bool"):
        points_from_depth(np.ones((48, 64), bool), K)
    assert np.nanmax(points_from_depth(np.full((48, 64), 1.5, np.float64), K)[..., 2]) == 1.5


def test_the_intrinsics_of_a_crop_are_accepted_with_a_warning():
    # A 320 × 240 crop at column 1200, row 600 of a 1920 × 1080 image: its principal point
    # (the full image's minus the crop's corner) lies left of and above the crop, and that is
    # right; a point projects into the crop where it projected into the full image, shifted.
    full = CameraIntrinsics(fx=1050.0, fy=1050.0, cx=959.5, cy=539.5, width=1920, height=1080)
    with pytest.warns(PrincipalPointWarning) as caught:
        crop = CameraIntrinsics(fx=1050.0, fy=1050.0, cx=959.5 - 1200, cy=539.5 - 600, width=320, height=240)
    assert [str(w.message).split(" (")[0] for w in caught] == ["cx = -240.5", "cy = -60.5"]
    assert "right for a crop or ROI of a larger image" in str(caught[0].message)
    p = np.array([[0.31, 0.07, 1.2]])
    assert np.allclose(project_points(p, crop), project_points(p, full) - [1200, 600])
    # just outside the image (cy = −3, which 12cccc9 refused) is a crop too
    with pytest.warns(PrincipalPointWarning, match=r"cy = -3 \(principal point"):
        CameraIntrinsics(fx=525.0, fy=525.0, cx=319.5, cy=-3.0, width=640, height=480)
    # the warning is all there is: it can be made an error, or silenced for a program of crops
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PrincipalPointWarning)
        assert crop == CameraIntrinsics(fx=1050.0, fy=1050.0, cx=-240.5, cy=-60.5, width=320, height=240)


def test_a_principal_point_inside_the_image_gives_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for cx, cy in ((-0.5, 479.5), (639.5, -0.5), (319.5, 239.5)):
            assert CameraIntrinsics(fx=5.0, fy=5.0, cx=cx, cy=cy, width=640, height=480).cx == cx
