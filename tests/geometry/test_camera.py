import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, depth_from_points, points_from_depth, project_points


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
        ({"cx": None}, "cx must be a number; got None"),
        ({"cy": "239.5px"}, "cy must be a number; got '239.5px'"),
    ],
)
def test_intrinsics_name_the_bad_field(kwargs, match):
    base = {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}
    with pytest.raises(InputError, match=match):
        CameraIntrinsics(**{**base, **kwargs})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cx": 959.5}, r"cx .* must lie in the image, −0\.5 ≤ cx ≤ width − 0\.5 = 639\.5; got 959\.5"),  # a 1920-px K
        ({"cy": -3.0}, r"cy .* must lie in the image, −0\.5 ≤ cy ≤ height − 0\.5 = 479\.5; got -3\.0"),
    ],
)
def test_principal_point_outside_the_image_is_refused(kwargs, match):
    base = {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}
    with pytest.raises(InputError, match=match):
        CameraIntrinsics(**{**base, **kwargs})
    # the edges of the image (pixel centres at 0 … width − 1, borders at ±0.5) are fine
    K = CameraIntrinsics(**{**base, "cx": -0.5, "cy": 479.5})
    assert (K.cx, K.cy) == (-0.5, 479.5)
