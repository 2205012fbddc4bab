"""Kinect-like RGB-D sensor model: depth noise, disparity quantisation, dropout, image noise.

:func:`apply_sensor` turns an ideal rendered frame into what a structured-light sensor of the
first Kinect / PrimeSense generation returns:

1. **Range**: depth outside ``[min_range, max_range]`` is lost (0).
2. **Depth discontinuities**: where the ideal disparity changes by more than
   ``edge_disparity_threshold_px`` inside a 3 × 3 window, a band of ``edge_band_px`` pixels is
   lost with probability ``edge_dropout_prob`` per pixel (pixels next to missing data count
   as edges, so holes grow by the band).  Thresholding in disparity (not
   depth) keeps a tilted floor intact at every distance, and the width of the projector's
   shadow at a depth step is about the disparity step in pixels, which makes 1–2 px bands
   the typical case.
3. **Axial noise**: Gaussian, σ(z) = ``noise_a + noise_b · (z − noise_z0)²`` (Nguyen, Izadi and
   Lovell 2012; DESIGN §5).  That σ was measured on a real Kinect and so includes the
   quantisation below; when both are on and ``compensate_quantisation`` is set, the Gaussian
   part is reduced to ``sqrt(max(σ² − q²/12, 0))`` (q the local depth step) so the total
   spread still follows the formula.
4. **Disparity quantisation**: d = b·f / z is rounded to ``disparity_step_px`` (1/8 px for the
   Kinect) and converted back, which gives the sensor's characteristic depth layers, a step
   of z²·step / (b·f): 3.2 mm at 1 m, 28 mm at 3 m with the defaults.
5. **Image noise**: optional Gaussian blur of σ ``rgb_blur_sigma_px`` and additive Gaussian
   noise of σ ``rgb_noise_sigma`` intensity levels per channel.

Gaussian samples are drawn through an inverse-CDF table of 2¹⁶ quantiles from random 16-bit
integers (8-bit for the image noise), which is several times faster than
``Generator.standard_normal`` and exact up to the tails (cut at ±4.3σ, or ±2.9σ for images).

Written by hand: no maintained library models Kinect depth noise.

References
----------
C. V. Nguyen, S. Izadi, D. Lovell, "Modeling Kinect Sensor Noise for Improved 3D
Reconstruction and Tracking", 3DIMPVT 2012 (σ_z = 1.2 mm + 1.9 mm·(z − 0.4 m)²).
K. Konolige, P. Mihelich, "Technical description of Kinect calibration", ROS wiki
``kinect_calibration/technical`` (baseline ≈ 7.5 cm, 1/8-pixel disparity).
K. Khoshelham, S. O. Elberink, "Accuracy and resolution of Kinect depth data for indoor
mapping applications", Sensors 12(2), 2012 (resolution falls with z², range 0.5–5 m).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvrec._checks import as_rng, check_array, check_finite, check_image
from mvrec._typing import DepthImage, Image
from mvrec.errors import ConfigError, InputError
from mvrec.geometry import CameraIntrinsics

__all__ = ["SensorModel", "apply_sensor", "depth_noise_sigma"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SensorModel:
    """Configuration of the simulated RGB-D sensor; the default is Kinect-like.

    Every effect can be switched off; :meth:`ideal` switches off all of them.
    """

    depth_noise: bool = True
    """Add Gaussian axial noise σ(z).  Default on."""
    noise_a: float = 0.0012
    """Constant term of σ(z), metres, in [0, 0.1].  Default 0.0012 m = 1.2 mm (Nguyen et al. 2012,
    eq. 6; DESIGN §5)."""
    noise_b: float = 0.0019
    """Quadratic coefficient of σ(z), metres per m², in [0, 0.1].  Default 0.0019 m/m² = 1.9 mm/m²
    (Nguyen et al. 2012)."""
    noise_z0: float = 0.4
    """Distance of the quadratic's minimum, metres, in [0, 100].  Default 0.4 m (Nguyen et al. 2012)."""

    quantise: bool = True
    """Quantise in disparity space.  Default on."""
    baseline: float = 0.075
    """Projector–camera baseline b, metres, in (0, 1].  Default 0.075 m (Konolige & Mihelich, ROS
    wiki)."""
    disparity_step_px: float = 0.125
    """Disparity resolution, pixels.  Default 1/8 px (Konolige & Mihelich: 1/8-pixel matching)."""
    focal_length_px: float = 525.0
    """Focal length used for d = b·f/z when :func:`apply_sensor` gets no intrinsics, pixels.
    Default 525 px (PrimeSense / Kinect registered depth, as in the PCL frames' calibration)."""
    compensate_quantisation: bool = True
    """Reduce the Gaussian part so noise plus quantisation follow σ(z) (the formula was measured
    on a real, quantising sensor).  Default on."""

    range_dropout: bool = True
    """Lose depth outside [min_range, max_range].  Default on."""
    min_range: float = 0.4
    """Nearest measurable depth, metres, in [0, max_range).  Default 0.4 m (DESIGN §5; Kinect near
    limit)."""
    max_range: float = 4.0
    """Farthest returned depth, metres, in (min_range, 100].  Default 4.0 m (Microsoft's Kinect v1 range; real
    sensors return noisier data up to about 5–8 m, Khoshelham & Elberink 2012)."""

    edge_dropout: bool = True
    """Lose depth at discontinuities.  Default on."""
    edge_disparity_threshold_px: float = 1.0
    """Disparity range in a 3 × 3 window above which a pixel is at an edge, pixels.
    Default 1 px (≈ a 2.6 cm step at 1 m, 11 cm at 2 m; mvrec's choice)."""
    edge_band_px: int = 1
    """Half-width of the band dilated around edge pixels, pixels (0 = edge pixels only).
    Default 1, so the lost band is 1–2 px either side (DESIGN §5)."""
    edge_dropout_prob: float = 0.7
    """Probability that a band pixel is lost.  Default 0.7 (partly random, mvrec's choice)."""

    rgb_noise: bool = True
    """Add Gaussian intensity noise and blur.  Default on."""
    rgb_noise_sigma: float = 2.0
    """Standard deviation of the additive noise, intensity levels (0..255).  Default 2.0
    (mvrec's choice, a well-lit webcam-class sensor)."""
    rgb_blur_sigma_px: float = 0.5
    """Gaussian blur σ, pixels, in [0, 25]; 0 = no blur.  Default 0.5 px (Kinect RGB is slightly
    soft).  The limit keeps OpenCV's kernel (≈ 8σ + 1 taps) to a fraction of a second per frame."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(f.default, bool):
                if not isinstance(v, bool | np.bool_):
                    raise ConfigError(f"SensorModel.{f.name} must be a bool; got {v!r}")
                continue
            try:  # not text, not a truth value, finite
                check_finite(v, f"SensorModel.{f.name}")
            except InputError as exc:
                raise ConfigError(str(exc)) from None
            if not isinstance(v, int | float | np.integer | np.floating):
                # The value is kept as given, not float()-ed (a NumPy scalar's precision carries
                # into the noise maths), so it must be a number scalar itself.
                raise ConfigError(
                    f"SensorModel.{f.name} must be an int or a float (or a NumPy scalar); got {v!r} "
                    f"(a {type(v).__name__}): pass float(value)"
                )
        positive = ("baseline", "disparity_step_px", "focal_length_px", "max_range")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ConfigError(f"SensorModel.{name} must be > 0; got {getattr(self, name)}")
        nonneg = (
            "noise_a",
            "noise_b",
            "noise_z0",
            "min_range",
            "edge_disparity_threshold_px",
            "rgb_noise_sigma",
            "rgb_blur_sigma_px",
        )
        for name in nonneg:
            if getattr(self, name) < 0:
                raise ConfigError(f"SensorModel.{name} must be >= 0; got {getattr(self, name)}")
        for name, unit, top in _METRE_LIMITS:
            if getattr(self, name) > top:
                raise ConfigError(
                    f"SensorModel.{name} must be ≤ {top:g} {unit}; got {getattr(self, name):g}, which "
                    f"looks like millimetres: the unit is metres (Kinect default {_DEFAULTS[name]:g} {unit})"
                )
        if self.rgb_blur_sigma_px > _MAX_BLUR_PX:
            raise ConfigError(
                f"SensorModel.rgb_blur_sigma_px must be ≤ {_MAX_BLUR_PX:g} px; got {self.rgb_blur_sigma_px:g} "
                f"(a lens blur of a pixel or two; Kinect default {_DEFAULTS['rgb_blur_sigma_px']:g} px)"
            )
        if self.min_range >= self.max_range:
            raise ConfigError(
                f"SensorModel.min_range ({self.min_range} m) must be below max_range ({self.max_range} m)"
            )
        if int(self.edge_band_px) != self.edge_band_px or self.edge_band_px < 0:
            raise ConfigError(f"SensorModel.edge_band_px must be an int >= 0; got {self.edge_band_px}")
        if not 0.0 <= self.edge_dropout_prob <= 1.0:
            raise ConfigError(
                f"SensorModel.edge_dropout_prob must lie in [0, 1]; got {self.edge_dropout_prob}"
            )

    @classmethod
    def ideal(cls) -> SensorModel:
        """Every effect off: :func:`apply_sensor` returns the input unchanged."""
        return cls(
            depth_noise=False, quantise=False, range_dropout=False, edge_dropout=False, rgb_noise=False
        )

    @classmethod
    def kinect(cls) -> SensorModel:
        """The default, Kinect v1-like model (named preset)."""
        return cls()

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of the fields (for JSON/TOML)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SensorModel:
        """Inverse of :meth:`to_dict`; unknown keys are an error."""
        known = {f.name for f in fields(cls)}
        bad = sorted(set(d) - known)
        if bad:
            raise ConfigError(f"unknown SensorModel fields {bad}; known fields: {sorted(known)}")
        return cls(**d)


#: Largest rgb_blur_sigma_px, pixels: OpenCV's kernel has about 8σ + 1 taps, ~0.3 s per
#: 640 × 480 frame at this σ (σ = 10⁴ ran for minutes).
_MAX_BLUR_PX = 25.0

#: Largest ideal depth apply_sensor takes, metres (max_range's limit below).
_MAX_DEPTH_M = 100.0

#: Upper limits of the metre-valued fields (name, unit, limit): a value above is no RGB-D
#: sensor's, and most likely millimetres typed where metres are meant.
_METRE_LIMITS = (
    ("noise_a", "m", 0.1),
    ("noise_b", "m per m²", 0.1),
    ("noise_z0", "m", 100.0),
    ("baseline", "m", 1.0),
    ("max_range", "m", 100.0),
    ("min_range", "m", 100.0),
)
_DEFAULTS = {f.name: f.default for f in fields(SensorModel)}


def depth_noise_sigma(z: ArrayLike, model: SensorModel | None = None) -> NDArray[np.float64]:
    """Axial noise σ(z) = a + b·(z − z0)² in metres (Nguyen et al. 2012), for depth ``z`` in metres.

    Parameters
    ----------
    z : array-like
        Depths along the optical axis, metres (finite, ≥ 0).
    model : SensorModel, optional
        Where a, b and z0 come from; default :class:`SensorModel` (1.2 mm, 1.9 mm/m², 0.4 m).

    Returns
    -------
    ndarray
        σ in metres, the shape of ``z``.

    Raises
    ------
    InputError
        If ``z`` is negative or not finite, or ``model`` is not a :class:`SensorModel`.

    Examples
    --------
    >>> float(depth_noise_sigma(1.0).round(6))
    0.001884
    """
    m = SensorModel() if model is None else model
    if not isinstance(m, SensorModel):
        raise InputError(f"model must be a SensorModel or None; got {type(m).__name__}")
    z = check_array(z, "z", dtype=np.float64)
    if z.size and not (np.all(np.isfinite(z)) and z.min() >= 0):
        raise InputError("z must be finite and ≥ 0 metres; got NaN, inf or negative depths")
    return np.asarray(m.noise_a + m.noise_b * (z - m.noise_z0) ** 2)


@lru_cache(maxsize=2)
def _normal_quantiles(bits: int) -> NDArray[np.float32]:
    """Standard normal quantiles at (k + ½)/2^bits, rescaled to unit variance."""
    from scipy.special import ndtri

    n = 2**bits
    q = ndtri((np.arange(n) + 0.5) / n)
    q /= q.std()
    out = q.astype(np.float32)
    out.setflags(write=False)
    return out


def _random_bytes(rng: np.random.Generator, n: int) -> NDArray[np.uint8]:
    """The bytes of ``rng.bytes(n)`` as an array, without its two copies.

    ``Generator.bytes`` draws ``integers(0, 2**32, ceil(n / 4), dtype=uint32)`` and returns
    their little-endian bytes; this draws the same integers and views them.
    """
    words = rng.integers(0, 2**32, size=-(-n // 4), dtype=np.uint32)
    if not np.little_endian:
        words = words.byteswap()
    return words.view(np.uint8)[:n]


def _standard_normal16(rng: np.random.Generator, n: int) -> NDArray[np.float32]:
    idx = _random_bytes(rng, 2 * n).view(np.uint16)
    return np.take(_normal_quantiles(16), idx.astype(np.intp))


def apply_sensor(
    rgb: ArrayLike | None,
    depth: ArrayLike,
    model: SensorModel,
    *,
    rng: np.random.Generator | int | None,
    intrinsics: CameraIntrinsics | None = None,
) -> tuple[Image | None, DepthImage]:
    """Apply the sensor model to an ideal frame.

    Parameters
    ----------
    rgb : (H, W, 3) uint8 or None
        Ideal colour image; None for depth only.
    depth : (H, W) float32
        Ideal depth along the optical axis in metres, 0 = no surface.
    model : SensorModel
        What to apply (see the module docstring for the order).
    rng : Generator, int or None
        Randomness; the same seed gives the same output.
    intrinsics : CameraIntrinsics, optional
        Camera of the frame; its ``fx`` is the focal length in the disparity d = b·f/z.
        Without it ``model.focal_length_px`` is used.

    Returns
    -------
    rgb : (H, W, 3) uint8 or None
        New array (the input is not modified).
    depth : (H, W) float32
        Metres, 0 = no data.

    Raises
    ------
    InputError
        On wrong shapes or dtypes, an empty image, negative or non-finite depth, depth beyond 100 m (millimetres
        where metres are meant), a model that is not a
        :class:`SensorModel`, or intrinsics whose size does not match the images.
    """
    import cv2

    if not isinstance(model, SensorModel):
        raise InputError(f"model must be a SensorModel; got {type(model).__name__}")
    d = check_image(depth, "depth", channels=None, dtype=np.float32)
    if d.size == 0:
        raise InputError(f"depth is empty (shape {d.shape}); a frame needs at least one pixel")
    lo, hi = float(d.min()), float(d.max())
    if not (lo >= 0 and hi < np.inf):  # also false for NaN, which min and max propagate
        raise InputError("depth must be finite and ≥ 0 metres (0 = no data); got NaN, inf or negative values")
    if hi > _MAX_DEPTH_M:
        # Millimetre depth (a uint16 PNG cast to float) would otherwise come back all zero: every
        # pixel beyond max_range is dropped, with no word said.
        raise InputError(
            f"depth must be in metres; its largest value is {hi:g}, beyond any RGB-D sensor's "
            f"{_MAX_DEPTH_M:g} m, which looks like millimetres: divide by 1000 (or by the file's depth scale)"
        )
    if rgb is not None:
        img = check_image(rgb, "rgb", channels=3, dtype=np.uint8, size=d.shape)
    if intrinsics is not None:
        if not isinstance(intrinsics, CameraIntrinsics):
            raise InputError(f"intrinsics must be a CameraIntrinsics; got {type(intrinsics).__name__}")
        if intrinsics.shape != d.shape:
            raise InputError(f"intrinsics are for {intrinsics.shape} (H, W) images; depth is {d.shape}")
        f = intrinsics.fx
    else:
        f = model.focal_length_px
    gen = as_rng(rng)
    bf = np.float32(model.baseline * f)

    valid = d > 0
    if model.range_dropout:
        lost = (d < model.min_range) | (d > model.max_range)
        lost &= valid
    else:
        lost = np.zeros(d.shape, dtype=bool)
    if model.edge_dropout:
        disp = np.zeros(d.shape, dtype=np.float32)
        np.divide(bf, d, out=disp, where=valid)
        # dilate − erode over 3 × 3: the disparity range of each window
        spread = cv2.morphologyEx(disp, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8))
        edge = (spread > model.edge_disparity_threshold_px).view(np.uint8)
        if model.edge_band_px > 0:
            # A band reaching beyond the image covers what one of the image's size does: the
            # same output, without a kernel of (2·band + 1)² bytes.
            k = 2 * min(int(model.edge_band_px), max(d.shape)) + 1
            edge = np.asarray(cv2.dilate(edge, np.ones((k, k), np.uint8)), dtype=np.uint8)
        band = edge.view(bool)
        band &= valid
        idx = np.flatnonzero(band)
        if len(idx):
            drop = _random_bytes(gen, 2 * len(idx)).view(np.uint16) < model.edge_dropout_prob * 65536
            lost.flat[idx[drop]] = True

    keep = np.flatnonzero(valid > lost)  # valid and not lost
    if model.depth_noise or model.quantise:
        # Only kept pixels get a value; lost and empty ones stay 0 (no copy, no masked clear).
        out = np.zeros_like(d)
        flat = out.reshape(-1)  # a view
        z = d.reshape(-1)[keep]
        if model.depth_noise and len(keep):
            # float32 throughout and in place (z is a copy): σ = a + b·(z − z0)²
            sigma = z - np.float32(model.noise_z0)
            np.square(sigma, out=sigma)
            sigma *= model.noise_b
            sigma += model.noise_a
            if model.quantise and model.compensate_quantisation:
                q = np.square(z)
                q *= np.float32(model.disparity_step_px / bf)  # local depth step, eq. in docstring
                np.square(q, out=q)
                q /= 12.0
                np.square(sigma, out=sigma)
                sigma -= q
                np.maximum(sigma, 0.0, out=sigma)
                np.sqrt(sigma, out=sigma)
            sigma *= _standard_normal16(gen, len(keep))
            z += sigma
        if model.quantise:
            bf_steps = bf * np.float32(1.0 / model.disparity_step_px)
            levels = np.maximum(z, np.float32(1e-6))
            np.divide(bf_steps, levels, out=levels)
            np.rint(levels, out=levels)  # disparity in steps
            np.maximum(levels, np.float32(1.0), out=levels)
            z = np.divide(bf_steps, levels, out=levels)
        np.maximum(z, 0.0, out=z)
        flat[keep] = z
    else:
        out = d.copy()
        out[lost] = 0.0

    rgb_out: Image | None = None
    if rgb is not None:
        if model.rgb_noise and (model.rgb_noise_sigma > 0 or model.rgb_blur_sigma_px > 0):
            work = img
            if model.rgb_blur_sigma_px > 0:
                work = cv2.GaussianBlur(img, (0, 0), model.rgb_blur_sigma_px)
            if model.rgb_noise_sigma > 0:
                levels = np.rint(_normal_quantiles(8) * model.rgb_noise_sigma)
                # int8 noise through cv2.LUT (3× faster than np.take into int16); larger σ
                # than fits in int8 takes the int16 route.
                raw = _random_bytes(gen, work.size).reshape(work.shape)
                if np.abs(levels).max() <= 127:
                    noise = cv2.LUT(raw, levels.astype(np.int8))
                else:
                    noise = np.take(levels.astype(np.int16), raw)
                work = cv2.add(work, noise, dtype=cv2.CV_8U)  # saturating
            rgb_out = np.ascontiguousarray(work)
        else:
            rgb_out = img.copy()
    return rgb_out, out
