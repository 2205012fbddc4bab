"""Edge features of a region of interest (cooperative recognition paper, §2.1, eq. 1–2).

The features of a target are the Canny edge pixels (OpenCV ``cv2.Canny``) inside the region of
interest a tracker hands over: a mask, or the convex hull of a point set, per observer per
frame.  Each feature is its image location ``c_i = (c_x, c_y)`` (column, row, pixels) plus
optional attributes ``D_i`` (eq. 2): the gradient orientation and magnitude are offered.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, check_count, check_positive, readonly
from mvrec._typing import FloatArray
from mvrec.errors import InputError

__all__ = ["EdgeFeatures", "edge_features", "hull_mask"]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class EdgeFeatures:
    """Edge features M = {M_1..M_n} of one region (eq. 1–2).

    Attributes
    ----------
    points : ndarray, shape (n, 2)
        ``(c_x, c_y)`` = (column, row) of each edge pixel.
    orientation : ndarray, shape (n,)
        Gradient direction at the pixel, radians (attribute D_i).
    magnitude : ndarray, shape (n,)
        Sobel gradient magnitude (attribute D_i).
    """

    points: FloatArray
    orientation: FloatArray
    magnitude: FloatArray

    def __post_init__(self) -> None:
        p = check_array(self.points, "points", shape=(None, 2), finite=True)
        for name in ("points", "orientation", "magnitude"):
            a = p if name == "points" else check_array(getattr(self, name), name, shape=(len(p),))
            object.__setattr__(self, name, readonly(a))

    def __len__(self) -> int:
        return len(self.points)


def hull_mask(points_xy: ArrayLike, shape: tuple[int, int]) -> np.ndarray:
    """Filled convex hull of (n, 2) pixel points (x, y) as an (H, W) bool mask.

    ``shape`` is the mask's (height, width) in pixels, two whole numbers ≥ 1 (``image.shape[:2]``).

    Raises
    ------
    InputError
        If ``points_xy`` is not (n ≥ 3, 2) finite, or ``shape`` is not two whole numbers ≥ 1.
    """
    p = check_array(points_xy, "points_xy", shape=(None, 2), finite=True)
    if len(p) < 3:
        raise InputError(f"a convex hull needs at least 3 points; got {len(p)}")
    pair = (isinstance(shape, Sequence) and not isinstance(shape, str | bytes)) or (
        isinstance(shape, np.ndarray) and shape.ndim == 1
    )
    if not pair or len(shape) != 2:
        raise InputError(
            f"shape must be the mask's (height, width) in pixels, e.g. image.shape[:2]; got {shape!r}",
            source="shape",
        )
    size = tuple(check_count(s, f"shape[{i}]", minimum=1, source="shape") for i, s in enumerate(shape))
    hull = cv2.convexHull(np.round(p).astype(np.int32))
    mask = np.zeros(size, dtype=np.uint8)
    cv2.fillConvexPoly(mask, hull, 1)
    return mask.astype(bool)


def edge_features(
    image: ArrayLike,
    roi: ArrayLike,
    *,
    low_threshold: float = 50.0,
    high_threshold: float = 150.0,
    aperture: int = 3,
    blur_sigma: float = 1.0,
) -> EdgeFeatures:
    """Canny edge pixels of ``image`` inside the region of interest ``roi``.

    Parameters
    ----------
    image : array-like, (H, W) or (H, W, 3) uint8
        Grey or RGB image.
    roi : array-like, (H, W) bool
        Region of interest (the tracker's mask or :func:`hull_mask`).  Edges on the ROI's own
        border are kept only where the image has them: the ROI is applied after Canny.
    low_threshold, high_threshold : float, default 50, 150
        Canny hysteresis thresholds on the gradient magnitude (grey levels per pixel).
    aperture : int, default 3
        Sobel aperture of Canny (3, 5 or 7).
    blur_sigma : float, default 1.0
        Gaussian pre-blur, pixels (0 = none).

    Returns
    -------
    EdgeFeatures

    Raises
    ------
    InputError
        Wrong image type or shape, a ROI of another size, an empty ROI, thresholds that are negative,
        not finite or in the wrong order, an aperture other than 3, 5 or 7, a negative blur.
    """
    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
        raise InputError(f"image must be an (H, W) or (H, W, 3) uint8 array; got {img.dtype} {img.shape}")
    mask = np.asarray(roi).astype(bool)
    if mask.shape != img.shape[:2]:
        raise InputError(f"roi must have the image's shape {img.shape[:2]}; got {mask.shape}")
    if not mask.any():
        raise InputError("roi is empty: the region of interest selects no pixel")
    low = check_positive(low_threshold, "low_threshold", strict=False)
    high = check_positive(high_threshold, "high_threshold", strict=False)
    if low > high:
        raise InputError(f"low_threshold must be ≤ high_threshold; got {low} > {high}")
    if not isinstance(aperture, int | np.integer) or isinstance(aperture, bool) or aperture not in (3, 5, 7):
        raise InputError(f"aperture must be 3, 5 or 7 (Sobel kernel size); got {aperture!r}")
    sigma = check_positive(blur_sigma, "blur_sigma", strict=False)
    grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img
    if sigma > 0:
        grey = cv2.GaussianBlur(grey, (0, 0), sigma)
    # Canny's thresholds are on the Sobel magnitude; L2 gradient for isotropy
    edges = cv2.Canny(grey, low, high, apertureSize=int(aperture), L2gradient=True)
    rows, cols = np.nonzero((edges > 0) & mask)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)[rows, cols]
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)[rows, cols]
    return EdgeFeatures(
        points=np.stack([cols, rows], axis=1).astype(np.float64),
        orientation=np.arctan2(gy, gx).astype(np.float64),
        magnitude=np.hypot(gx, gy).astype(np.float64),
    )
