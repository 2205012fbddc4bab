"""Sensor model: noise vs. distance, quantisation, dropout, image noise, determinism, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mvrec.errors import ConfigError, InputError
from mvrec.geometry import CameraIntrinsics
from mvrec.sim.sensor import SensorModel, apply_sensor, depth_noise_sigma

K = CameraIntrinsics.default()
ONLY_NOISE = SensorModel(quantise=False, range_dropout=False, edge_dropout=False, rgb_noise=False)


def flat(z: float) -> np.ndarray:
    return np.full(K.shape, z, dtype=np.float32)


def test_sigma_formula_known_values():
    np.testing.assert_allclose(depth_noise_sigma([0.4, 1.0, 3.0]), [0.0012, 0.001884, 0.014044], atol=1e-9)


def test_sigma_refuses_bad_depths_and_models():
    # A negative or NaN depth has no σ (it used to come back as a number or NaN).
    with pytest.raises(InputError, match=r"z must be finite and ≥ 0 metres"):
        depth_noise_sigma(-1.0)
    with pytest.raises(InputError, match=r"z must be finite"):
        depth_noise_sigma([1.0, float("nan")])
    with pytest.raises(InputError, match="model must be a SensorModel"):
        depth_noise_sigma(1.0, model={"noise_a": 0.001})  # type: ignore[arg-type]
    assert float(depth_noise_sigma(1.0, SensorModel(noise_a=0.0))) == pytest.approx(0.000684)


@pytest.mark.parametrize("z", [1.0, 3.0])
def test_noise_std_follows_the_formula(z):
    _, d = apply_sensor(None, flat(z), ONLY_NOISE, rng=0)
    assert np.all(d > 0)
    assert float(np.mean(d)) == pytest.approx(z, abs=1e-4)
    assert float(np.std(d)) == pytest.approx(float(depth_noise_sigma(z)), rel=0.03)


def test_total_spread_with_quantisation_still_follows_the_formula():
    m = SensorModel(range_dropout=False, edge_dropout=False, rgb_noise=False)
    stds = [float(np.std(apply_sensor(None, flat(z), m, rng=1, intrinsics=K)[1])) for z in (1.0, 2.0, 3.0)]
    assert stds[0] < stds[1] < stds[2]
    for z, s in zip((1.0, 2.0, 3.0), stds, strict=True):
        assert s == pytest.approx(float(depth_noise_sigma(z)), rel=0.15)


def test_ideal_leaves_everything_unchanged(rng):
    depth = rng.uniform(0.1, 9.0, K.shape).astype(np.float32)
    depth[::7, ::5] = 0.0
    rgb = rng.integers(0, 256, (*K.shape, 3), dtype=np.uint8)
    rgb2, d2 = apply_sensor(rgb, depth, SensorModel.ideal(), rng=0)
    np.testing.assert_array_equal(d2, depth)
    np.testing.assert_array_equal(rgb2, rgb)
    assert d2 is not depth and rgb2 is not rgb


def test_quantisation_gives_discrete_disparity_levels():
    m = SensorModel(depth_noise=False, range_dropout=False, edge_dropout=False, rgb_noise=False)
    z = np.linspace(1.0, 1.1, K.width * K.height, dtype=np.float32).reshape(K.shape)
    _, d = apply_sensor(None, z, m, rng=0, intrinsics=K)
    levels = np.unique(d)
    bf = 0.075 * K.fx
    # 1/8-px disparity steps between 1.0 and 1.1 m: bf/z from 39.375 to 35.80 px → about 29 levels
    assert 25 <= len(levels) <= 31
    k = bf / levels / 0.125
    np.testing.assert_allclose(k, np.rint(k), atol=1e-3)
    # at most about half a depth step (1/d is not linear, hence 2 %)
    assert np.max(np.abs(d - z)) <= 0.5 * 1.1**2 * 0.125 / bf * 1.02


def test_dropout_beyond_range_and_below_min():
    m = SensorModel(depth_noise=False, quantise=False, edge_dropout=False, rgb_noise=False, max_range=4.0)
    z = flat(2.0)
    z[:, :100] = 5.0
    z[:, 100:200] = 0.3
    _, d = apply_sensor(None, z, m, rng=0)
    assert np.all(d[:, :200] == 0)
    np.testing.assert_array_equal(d[:, 200:], 2.0)


def test_dropout_at_depth_edges_is_a_partly_random_band():
    m = SensorModel(depth_noise=False, quantise=False, range_dropout=False, rgb_noise=False)
    z = flat(1.0)
    z[:, 320:] = 2.0  # a 1 m step: disparity jumps by 19.7 px
    _, d = apply_sensor(None, z, m, rng=3)
    lost = d == 0
    cols = lost.mean(axis=0)
    assert np.all(cols[:317] == 0) and np.all(cols[323:] == 0)
    band = cols[318:322]
    assert np.all((band > 0.5) & (band < 0.9))  # edge_dropout_prob 0.7, partly random
    # a tilted floor-like ramp (smooth in disparity) loses nothing
    v = np.arange(K.height, dtype=np.float32)[:, None]
    ramp = np.broadcast_to(1.0 / (0.2 + v / 600.0), K.shape).astype(np.float32)
    _, d2 = apply_sensor(None, ramp, m, rng=3)
    assert not np.any((d2 == 0) & (ramp > 0))


def test_missing_input_stays_missing():
    z = flat(1.5)
    z[100:200, 100:200] = 0.0
    _, d = apply_sensor(None, z, SensorModel(), rng=0)
    assert np.all(d[100:200, 100:200] == 0)
    assert d.dtype == np.float32


def test_image_noise_std_and_blur():
    m = SensorModel(rgb_blur_sigma_px=0.0, rgb_noise_sigma=3.0)
    rgb = np.full((*K.shape, 3), 128, np.uint8)
    out, _ = apply_sensor(rgb, flat(1.0), m, rng=0)
    diff = out.astype(float) - 128
    assert abs(diff.mean()) < 0.05 and diff.std() == pytest.approx(3.0, rel=0.05)
    edge = np.zeros((*K.shape, 3), np.uint8)
    edge[:, 320:] = 255
    blurred, _ = apply_sensor(edge, flat(1.0), SensorModel(rgb_noise_sigma=0.0, rgb_blur_sigma_px=1.0), rng=0)
    assert 0 < blurred[10, 319, 0] < 128 < blurred[10, 320, 0] < 255


def test_same_rng_same_result_and_input_untouched(rng):
    rgb = rng.integers(0, 256, (*K.shape, 3), dtype=np.uint8)
    z = rng.uniform(0.5, 3.5, K.shape).astype(np.float32)
    z0, rgb0 = z.copy(), rgb.copy()
    a = apply_sensor(rgb, z, SensorModel(), rng=42, intrinsics=K)
    b = apply_sensor(rgb, z, SensorModel(), rng=np.random.default_rng(42), intrinsics=K)
    c = apply_sensor(rgb, z, SensorModel(), rng=43, intrinsics=K)
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.array_equal(a[1], c[1])
    np.testing.assert_array_equal(z, z0)
    np.testing.assert_array_equal(rgb, rgb0)


def test_config_roundtrip_and_presets():
    m = SensorModel(max_range=6.0)
    assert SensorModel.from_dict(json.loads(json.dumps(m.to_dict()))) == m
    assert SensorModel.kinect() == SensorModel()
    assert not any(getattr(SensorModel.ideal(), f) for f in ("depth_noise", "quantise", "rgb_noise"))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"noise_a": -1.0}, "noise_a must be >= 0"),
        ({"min_range": 5.0}, "min_range"),
        ({"edge_dropout_prob": 1.5}, "edge_dropout_prob"),
        ({"baseline": 0.0}, "baseline must be > 0"),
        ({"depth_noise": 1}, "must be a bool"),
        ({"edge_band_px": 1.5}, "edge_band_px"),
        ({"noise_b": float("nan")}, "finite"),
        # Millimetres where metres are expected: a 1.2 m noise floor, a 75 m baseline.
        ({"noise_a": 1.2}, r"noise_a must be ≤ 0\.1 m.*millimetres"),
        ({"noise_b": 1.9}, r"noise_b must be ≤ 0\.1 m.*millimetres"),
        ({"baseline": 75.0}, r"baseline must be ≤ 1 m.*millimetres"),
        ({"min_range": 400.0, "max_range": 4000.0}, r"max_range must be ≤ 100 m.*millimetres"),
        ({"noise_z0": -0.4}, "noise_z0 must be >= 0"),
        ({"noise_a": True}, "must be a number"),
    ],
)
def test_bad_config(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        SensorModel(**kwargs)
    with pytest.raises(ConfigError, match="unknown SensorModel fields"):
        SensorModel.from_dict({"sigma": 1.0})


def test_bad_inputs():
    m = SensorModel()
    with pytest.raises(InputError, match="depth must have dtype float32"):
        apply_sensor(None, np.ones(K.shape), m, rng=0)
    with pytest.raises(InputError, match="finite"):
        apply_sensor(None, np.full(K.shape, np.nan, np.float32), m, rng=0)
    with pytest.raises(InputError, match=r"largest value is 1500, .* looks like millimetres: divide by 1000"):
        apply_sensor(None, flat(1500.0), m, rng=0)  # was all zero: every pixel beyond max_range
    with pytest.raises(InputError, match="rgb must be"):
        apply_sensor(np.zeros((10, 10, 3), np.uint8), flat(1.0), m, rng=0)
    with pytest.raises(InputError, match="SensorModel"):
        apply_sensor(None, flat(1.0), {"depth_noise": True}, rng=0)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="CameraIntrinsics"):
        apply_sensor(None, flat(1.0), m, rng=0, intrinsics=K.K)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="intrinsics are for"):
        apply_sensor(None, flat(1.0), m, rng=0, intrinsics=K.scaled(0.5))


def _step(h: int = 24, w: int = 32) -> np.ndarray:
    d = np.full((h, w), 1.0, dtype=np.float32)
    d[:, w // 2 :] = 2.0  # a depth step: an edge down the middle
    return d


def test_an_edge_band_wider_than_the_image_drops_every_pixel_without_a_huge_kernel():
    # edge_band_px=100000 built a 200001 × 200001 kernel: MemoryError (37 GiB).  A band wider
    # than the image reaches every pixel, as a band of the image's size does.
    model = dict(
        depth_noise=False, quantise=False, range_dropout=False, edge_dropout_prob=1.0, rgb_noise=False
    )
    d = _step()
    _, wide = apply_sensor(None, d, SensorModel(edge_band_px=100_000, **model), rng=0)
    _, exact = apply_sensor(None, d, SensorModel(edge_band_px=32, **model), rng=0)
    assert not wide.any()
    np.testing.assert_array_equal(wide, exact)
    _, one = apply_sensor(None, d, SensorModel(edge_band_px=1, **model), rng=0)
    assert np.count_nonzero(one == 0) == 24 * 4  # columns 14..17: the edge pixels and 1 px either side


def test_an_empty_depth_image_is_refused():
    # It reached OpenCV: "error: (-215:Assertion failed) !_src.empty() in function 'morphologyEx'".
    with pytest.raises(
        InputError, match=r"^depth is empty \(shape \(0, 0\)\); a frame needs at least one pixel"
    ):
        apply_sensor(None, np.zeros((0, 0), np.float32), SensorModel(), rng=0)


def test_a_blur_of_more_than_25_px_is_refused():
    # rgb_blur_sigma_px=1e4 made cv2.GaussianBlur run for minutes on a 32 × 24 image; 50 typed for
    # 0.5 blurs the whole frame to a smear.
    with pytest.raises(ConfigError, match=r"SensorModel.rgb_blur_sigma_px must be ≤ 25 px; got 10000"):
        SensorModel(rgb_blur_sigma_px=1e4)
    assert SensorModel(rgb_blur_sigma_px=25.0).rgb_blur_sigma_px == 25.0


@pytest.mark.parametrize(
    ("value", "match"),
    [
        # the number's text (a TOML/JSON field written as a string): say so and how to fix it
        ("0.002", r"^SensorModel\.noise_a must be a number; got '0\.002' \(a str\): pass the number itself"),
        (True, r"^SensorModel\.noise_a must be a number; got True \(a bool\): a truth value is not a number"),
        (np.bool_(False), r"^SensorModel\.noise_a must be a number; got .*False.* a truth value"),
        (None, r"^SensorModel\.noise_a must be a number; got None"),
        (float("inf"), r"^SensorModel\.noise_a must be finite; got inf"),
    ],
)
def test_a_field_that_is_not_a_number_says_what_came(value, match):
    with pytest.raises(ConfigError, match=match):
        SensorModel(noise_a=value)


def test_a_field_keeps_its_number_type_so_only_number_scalars_pass():
    from decimal import Decimal

    # Values are kept as given (a NumPy scalar's precision carries into the noise maths), so a
    # 0-d array or a Decimal, which float() would take, is refused rather than stored.
    for value in (np.array(0.002), Decimal("0.002")):
        with pytest.raises(ConfigError, match=r"^SensorModel\.noise_a must be an int or a float"):
            SensorModel(noise_a=value)
    m = SensorModel(noise_a=np.float32(0.002), noise_b=np.float64(0.002), edge_band_px=np.int64(2))
    assert (
        type(m.noise_a) is np.float32 and type(m.noise_b) is np.float64 and type(m.edge_band_px) is np.int64
    )
