"""Pinhole camera intrinsics and projection / back-projection (OpenCV convention).

Camera frame: x right, y down, z forward (DESIGN §3).  Images are indexed (row, column) =
(v, u); pixel centres sit at integer coordinates, so ``u = fx·x/z + cx``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, check_finite, check_positive, is_count
from mvrec._typing import DepthImage, FloatArray, Points3D
from mvrec.errors import InputError

__all__ = [
    "CameraIntrinsics",
    "PrincipalPointWarning",
    "depth_from_points",
    "points_from_depth",
    "project_points",
]

#: Widest angle between the optical axis and the ray through an image border that intrinsics
#: with the principal point outside the image may give (degrees): a crop of a larger image
#: lies within that image's field of view, and a pinhole image (a rectified one too) spans
#: at most about 120° across.  Beyond it the intrinsics are not a crop but a mistake.
MAX_CROP_ANGLE_DEG = 60.0
_TAN_MAX_CROP = math.tan(math.radians(MAX_CROP_ANGLE_DEG))


class PrincipalPointWarning(UserWarning):
    """The principal point lies outside the image.

    Right for a crop or ROI of a larger image (its principal point is the full image's minus
    the crop's corner, and can lie beyond the crop); a sign of intrinsics for another image
    size otherwise (a 1920-px calibration used on a 640-px image).  A program that works on
    crops silences it with ``warnings.simplefilter("ignore", PrincipalPointWarning)``; one
    that never does makes it an error with ``"error"``.
    """


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraIntrinsics:
    """Pinhole intrinsics.

    Attributes
    ----------
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        Principal point in pixels (column, row).  Usually inside the image: −0.5 ≤ cx ≤
        width − 0.5 and −0.5 ≤ cy ≤ height − 0.5 (the pixel-centre convention).  Outside
        it, as in a crop or ROI of a larger image, the intrinsics are accepted with a
        :class:`PrincipalPointWarning` as long as every pixel's ray lies within
        :data:`MAX_CROP_ANGLE_DEG` (60°) of the optical axis, i.e. each image border is at
        most ``tan 60° · fx`` (``· fy``) pixels from ``cx`` (``cy``).
    width, height : int
        Image size in pixels.

    Raises
    ------
    InputError
        If a field is not a number of its kind, or the principal point lies outside the
        image and farther from it than a crop of any pinhole image could (intrinsics for
        another image size: 959.5 for cx on a 640-px image with fx = 525 puts the far border
        61° off the axis).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        for name in ("width", "height"):
            v = getattr(self, name)
            if not is_count(v, minimum=1):
                raise InputError(f"{name} must be a positive integer (pixels); got {v!r}")
            object.__setattr__(self, name, int(v))
        for name, size, side, f in (
            ("cx", self.width, "width", self.fx),
            ("cy", self.height, "height", self.fy),
        ):
            v = check_finite(getattr(self, name), name)
            object.__setattr__(self, name, v)
            # Pixel centres sit at 0 … size − 1, so the image spans −0.5 … size − 0.5.
            if -0.5 <= v <= size - 0.5:
                continue
            _check_outside_principal_point(name, v, size, side, f)

    @classmethod
    def from_matrix(cls, K: ArrayLike, width: int, height: int) -> CameraIntrinsics:
        """From a row-major 3×3 camera matrix ``K``."""
        K = check_array(K, "K", shape=(3, 3), finite=True)
        if abs(K[0, 1]) > 1e-9 or abs(K[1, 0]) > 1e-9 or not np.allclose(K[2], [0, 0, 1]):
            raise InputError(f"K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew); got {K.tolist()}")
        return cls(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2], width=width, height=height)

    @classmethod
    def default(cls, width: int = 640, height: int = 480) -> CameraIntrinsics:
        """The PrimeSense/Kinect default: f = 525 px, principal point at the image centre."""
        return cls(fx=525.0, fy=525.0, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)

    @property
    def K(self) -> FloatArray:
        """Row-major 3×3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape (height, width)."""
        return (self.height, self.width)

    def scaled(self, factor: float) -> CameraIntrinsics:
        """Intrinsics of the image resized by ``factor`` (pixel-centre convention)."""
        f = check_positive(factor, "factor")
        return CameraIntrinsics(
            fx=self.fx * f,
            fy=self.fy * f,
            cx=(self.cx + 0.5) * f - 0.5,
            cy=(self.cy + 0.5) * f - 0.5,
            width=round(self.width * f),
            height=round(self.height * f),
        )


def _check_outside_principal_point(name: str, v: float, size: int, side: str, f: float) -> None:
    """A principal point ``v`` outside the image: a warning for a crop, an error past one."""
    far = max(abs(-0.5 - v), abs(size - 0.5 - v))  # pixels from the axis to the farther border
    focal = "fx" if name == "cx" else "fy"
    if far > f * _TAN_MAX_CROP:
        raise InputError(
            f"{name} (principal point, pixels) must lie in the image, −0.5 ≤ {name} ≤ {side} − 0.5 "
            f"= {size - 0.5:g}; got {v}. Outside the image it is accepted for a crop of a larger "
            f"image, whose pixels all lie within {MAX_CROP_ANGLE_DEG:g}° of the optical axis "
            f"(every border at most tan {MAX_CROP_ANGLE_DEG:g}° · {focal} = {f * _TAN_MAX_CROP:.1f} px "
            f"from {name}); the far border of this one is {far:g} px = "
            f"{math.degrees(math.atan(far / f)):.0f}° off it. Are the intrinsics for another image "
            "size? Use CameraIntrinsics.scaled() for a resized image."
        )
    warnings.warn(
        f"{name} = {v:g} (principal point, pixels) lies outside the image (−0.5 ≤ {name} ≤ "
        f"{side} − 0.5 = {size - 0.5:g}): right for a crop or ROI of a larger image, whose "
        f"principal point is the full image's minus the crop's corner; otherwise the intrinsics "
        "are for another image size (CameraIntrinsics.scaled() for a resized image). "
        "warnings.simplefilter('ignore', PrincipalPointWarning) silences this.",
        PrincipalPointWarning,
        stacklevel=4,
    )


def project_points(points_cam: ArrayLike, intrinsics: CameraIntrinsics) -> FloatArray:
    """Project (n, 3) camera-frame points to (n, 2) pixel coordinates (u, v).

    Points with z ≤ 0 give NaN.
    """
    p = check_array(points_cam, "points_cam", shape=(None, 3))
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.stack(
            [intrinsics.fx * p[:, 0] / z + intrinsics.cx, intrinsics.fy * p[:, 1] / z + intrinsics.cy], axis=1
        )
    uv[~(z > 0)] = np.nan
    return uv


def points_from_depth(depth: ArrayLike, intrinsics: CameraIntrinsics) -> Points3D:
    """Back-project a float depth image (metres, 0 = no data) to an organised (H, W, 3) cloud.

    Pixels without depth become NaN, so the cloud stays organised.

    Examples
    --------
    >>> import numpy as np
    >>> K = CameraIntrinsics(fx=2, fy=2, cx=0.5, cy=0.5, width=2, height=2)
    >>> pts = points_from_depth(np.array([[1.0, 0.0], [2.0, 2.0]], dtype=np.float32), K)
    >>> pts.shape, bool(np.isnan(pts[0, 1, 0])), pts[1, 1].tolist()
    ((2, 2, 3), True, [0.5, 0.5, 2.0])
    """
    d = np.asarray(depth)
    if not np.issubdtype(d.dtype, np.floating):
        raise InputError(
            f"depth must be a float image in metres; got {d.dtype}. A raw sensor depth image holds "
            "integer units: divide by its depth scale first (1000 for millimetres, e.g. a 16-bit PNG)"
        )
    if d.shape != intrinsics.shape:
        raise InputError(
            f"depth must have shape {intrinsics.shape} (H, W) to match the intrinsics; got {d.shape}"
        )
    d = d.astype(np.float64)
    # the ray of each column and row once, broadcast over the image (no pixel-grid temporaries;
    # the same products, 13 → 6 ms for 640 × 480 on this project's 2-core VM)
    xs = (np.arange(intrinsics.width) - intrinsics.cx) / intrinsics.fx
    ys = (np.arange(intrinsics.height) - intrinsics.cy) / intrinsics.fy
    pts = np.empty((*d.shape, 3), dtype=np.float64)
    np.multiply(xs[None, :], d, out=pts[..., 0])
    np.multiply(ys[:, None], d, out=pts[..., 1])
    pts[..., 2] = d
    pts[~(d > 0) | ~np.isfinite(d)] = np.nan
    return pts


def depth_from_points(points_cam: ArrayLike, intrinsics: CameraIntrinsics) -> DepthImage:
    """Z-buffer (n, 3) camera-frame points into a depth image (metres, 0 = no data).

    Each point lands in the pixel it projects into; the nearest wins.  An organised (H, W, 3)
    cloud is accepted too.
    """
    p = check_array(points_cam, "points_cam")
    if p.ndim not in (2, 3) or p.shape[-1] != 3:
        raise InputError(f"points_cam must have shape (n, 3) or (H, W, 3); got {p.shape}")
    p = p.reshape(-1, 3)
    ok = np.all(np.isfinite(p), axis=1) & (p[:, 2] > 0)
    p = p[ok]
    uv = np.rint(project_points(p, intrinsics)).astype(np.int64)
    inside = (
        (uv[:, 0] >= 0) & (uv[:, 0] < intrinsics.width) & (uv[:, 1] >= 0) & (uv[:, 1] < intrinsics.height)
    )
    uv, z = uv[inside], p[inside, 2]
    depth = np.full(intrinsics.shape, np.inf)
    np.minimum.at(depth, (uv[:, 1], uv[:, 0]), z)
    depth[~np.isfinite(depth)] = 0.0
    return depth.astype(np.float32)
