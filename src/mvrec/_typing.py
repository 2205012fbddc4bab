"""Semantic array aliases used in signatures across the package."""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

FloatArray: TypeAlias = NDArray[np.float64]
IntArray: TypeAlias = NDArray[np.int64]
BoolArray: TypeAlias = NDArray[np.bool_]
UInt8Array: TypeAlias = NDArray[np.uint8]
Transform: TypeAlias = NDArray[np.float64]
"""A 4×4 homogeneous rigid transform ``T_<to>_<from>``."""
Points3D: TypeAlias = NDArray[np.float64]
"""An (n, 3) array of points, in the frame its name says (``points_cam``)."""
Image: TypeAlias = NDArray[np.uint8]
"""An (H, W, 3) uint8 RGB image, indexed (row, column)."""
DepthImage: TypeAlias = NDArray[np.float32]
"""An (H, W) float32 depth image in metres, 0 = no data."""

__all__ = [
    "BoolArray",
    "DepthImage",
    "FloatArray",
    "Image",
    "IntArray",
    "Points3D",
    "Transform",
    "UInt8Array",
]
