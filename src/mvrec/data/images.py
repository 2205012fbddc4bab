"""Read and write colour, depth and mask images (PNG / JPEG) through OpenCV.

mvrec keeps colour images as (H, W, 3) uint8 **RGB** arrays; OpenCV stores BGR, so every reader
and writer here swaps the channels.  Depth images are (H, W) float32 **metres** inside mvrec
(0 = no data) and 16-bit PNGs in files, where ``value × depth_scale_mm`` gives millimetres
(BOP's convention, ``depth_scale`` in ``scene_camera.json``).  Masks are 8- or 16-bit
single-channel PNGs holding labels or a binary mask (0 / 255, as BOP writes them).

Files are read with :func:`cv2.imdecode` from their bytes, so a missing, unreadable or truncated
file raises :class:`~mvrec.errors.InputError` naming the file, never a silent ``None``.  Nothing
is clipped: a depth that does not fit 16 bits at the chosen scale raises.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvrec._typing import DepthImage, Image
from mvrec.errors import InputError

__all__ = [
    "read_depth_png",
    "read_mask_png",
    "read_rgb",
    "write_depth_png",
    "write_mask_png",
    "write_rgb",
]

_PNG = (".png",)
_JPEG = (".jpg", ".jpeg")
_UINT16_MAX = 65535


# ---------------------------------------------------------------------------------------- helpers
def _read_bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise InputError("image file not found; check the path", source=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read image file ({exc.strerror or exc})", source=str(path)) from None


def _decode(path: Path) -> NDArray[Any]:
    """Decode an image file unchanged (bit depth and channels kept), or raise InputError."""
    data = _read_bytes(path)
    img = None
    if data:
        img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(
            f"cannot decode the image ({len(data)} bytes): the file is empty, truncated or not a "
            "PNG/JPEG image; re-export or re-copy it",
            source=str(path),
        )
    return np.asarray(img)


def _check_size(img: NDArray[Any], expected_size: tuple[int, int] | None, path: Path) -> None:
    if expected_size is None:
        return
    h, w = (int(expected_size[0]), int(expected_size[1]))
    if img.shape[:2] != (h, w):
        raise InputError(
            f"image is {img.shape[1]}×{img.shape[0]} (width×height) but {w}×{h} was expected "
            "(from the camera intrinsics); check that the image belongs to this camera",
            source=str(path),
        )


def _encode_and_write(path: Path, img: NDArray[Any], params: list[int] | None = None) -> None:
    ext = path.suffix.lower()
    ok, buf = cv2.imencode(ext, img, params or [])
    if not ok:  # pragma: no cover - OpenCV refuses only formats we filter out beforehand
        raise InputError(
            f"OpenCV could not encode a {img.dtype} {img.shape} image as {ext}", source=str(path)
        )
    try:
        path.write_bytes(buf.tobytes())
    except OSError as exc:
        raise InputError(
            f"cannot write image file ({exc.strerror or exc}); does the folder exist and is it writable?",
            source=str(path),
        ) from None


def _check_suffix(path: Path, allowed: tuple[str, ...], what: str) -> None:
    if path.suffix.lower() not in allowed:
        raise InputError(
            f"{what} must be saved as {' or '.join(allowed)}; got suffix {path.suffix!r}",
            source=str(path),
        )


# ---------------------------------------------------------------------------------------- colour
def read_rgb(path: str | os.PathLike[str], *, expected_size: tuple[int, int] | None = None) -> Image:
    """Read an 8-bit colour PNG or JPEG as an RGB array.

    Parameters
    ----------
    path : path-like
        Image file.
    expected_size : (int, int), optional
        Expected (height, width) in pixels, e.g. ``intrinsics.shape``.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
        RGB image, indexed (row, column).  An alpha channel, if present, is dropped.

    Raises
    ------
    InputError
        If the file is missing, unreadable or truncated, is not 8-bit colour (grey or 16-bit
        images are refused rather than guessed at), or does not have ``expected_size``.
    """
    p = Path(path)
    img = _decode(p)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] not in (3, 4):
        channels = 1 if img.ndim == 2 else img.shape[2]
        raise InputError(
            f"expected an 8-bit colour image (3 or 4 channels); got {img.dtype} with {channels} "
            "channel(s). Grey or 16-bit images are not RGB; use read_mask_png or read_depth_png",
            source=str(p),
        )
    _check_size(img, expected_size, p)
    code = cv2.COLOR_BGRA2RGB if img.shape[2] == 4 else cv2.COLOR_BGR2RGB
    return np.ascontiguousarray(cv2.cvtColor(img, code), dtype=np.uint8)


def write_rgb(path: str | os.PathLike[str], rgb: ArrayLike, *, jpeg_quality: int = 95) -> None:
    """Write an RGB image as PNG (lossless) or JPEG, chosen by the file suffix.

    Parameters
    ----------
    path : path-like
        Target file ending in ``.png``, ``.jpg`` or ``.jpeg``.  The folder must exist.
    rgb : array-like, shape (H, W, 3), uint8
        RGB image.
    jpeg_quality : int, default 95
        JPEG quality in [0, 100]; ignored for PNG.

    Raises
    ------
    InputError
        If the suffix is not PNG/JPEG, the array is not (H, W, 3) uint8, or the file cannot be
        written.
    """
    p = Path(path)
    _check_suffix(p, _PNG + _JPEG, "a colour image")
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise InputError(f"rgb must be an (H, W, 3) uint8 array; got {a.dtype} {a.shape}", source=str(p))
    if not 0 <= int(jpeg_quality) <= 100:
        raise InputError(f"jpeg_quality must lie in [0, 100]; got {jpeg_quality}")
    params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if p.suffix.lower() in _JPEG else None
    _encode_and_write(p, cv2.cvtColor(np.ascontiguousarray(a), cv2.COLOR_RGB2BGR), params)


# ---------------------------------------------------------------------------------------- depth
def _check_scale(depth_scale_mm: float) -> float:
    try:
        s = float(depth_scale_mm)
    except (TypeError, ValueError):
        raise InputError(f"depth_scale_mm must be a number; got {depth_scale_mm!r}") from None
    if not np.isfinite(s) or s <= 0:
        raise InputError(f"depth_scale_mm must be a finite number > 0 (mm per unit); got {s}")
    return s


def read_depth_png(
    path: str | os.PathLike[str],
    *,
    depth_scale_mm: float = 1.0,
    expected_size: tuple[int, int] | None = None,
) -> DepthImage:
    """Read a 16-bit depth PNG as metres.

    Parameters
    ----------
    path : path-like
        Single-channel 16-bit PNG.
    depth_scale_mm : float, default 1.0
        Millimetres per stored unit: ``depth_mm = value × depth_scale_mm`` (BOP ``depth_scale``).
    expected_size : (int, int), optional
        Expected (height, width) in pixels.

    Returns
    -------
    ndarray, shape (H, W), float32
        Depth in metres; 0 where the file holds 0 (no data).

    Raises
    ------
    InputError
        If the file is missing, unreadable or truncated, is not a single-channel 16-bit image,
        or does not have ``expected_size``.
    """
    p = Path(path)
    scale = _check_scale(depth_scale_mm)
    img = _decode(p)
    if img.ndim != 2 or img.dtype != np.uint16:
        channels = 1 if img.ndim == 2 else img.shape[2]
        raise InputError(
            f"expected a single-channel 16-bit depth PNG; got {img.dtype} with {channels} channel(s). "
            "An 8-bit image cannot hold depth in mm; re-save the depth as 16-bit",
            source=str(p),
        )
    _check_size(img, expected_size, p)
    return np.asarray(img.astype(np.float64) * (scale / 1000.0), dtype=np.float32)


def write_depth_png(
    path: str | os.PathLike[str],
    depth: ArrayLike,
    *,
    depth_scale_mm: float = 1.0,
) -> None:
    """Write a depth image (metres) as a 16-bit PNG, ``value = round(depth_mm / depth_scale_mm)``.

    The round trip through :func:`read_depth_png` with the same scale is exact to within
    ``depth_scale_mm / 2`` millimetres.

    Parameters
    ----------
    path : path-like
        Target ``.png`` file; the folder must exist.
    depth : array-like, shape (H, W), float
        Depth in metres, 0 = no data.
    depth_scale_mm : float, default 1.0
        Millimetres per stored unit.  1.0 reaches 65.535 m in 1 mm steps; 0.1 reaches 6.5535 m
        in 0.1 mm steps.

    Raises
    ------
    InputError
        If ``depth`` is not 2-D, holds NaN, inf or negative values, holds a positive depth that
        would round to 0 (no data) or a depth beyond ``65535 × depth_scale_mm`` mm — the value is
        never clipped; pick another ``depth_scale_mm`` instead.
    """
    p = Path(path)
    _check_suffix(p, _PNG, "a depth image")
    scale = _check_scale(depth_scale_mm)
    d = np.asarray(depth)
    if d.ndim != 2 or not np.issubdtype(d.dtype, np.number) or np.iscomplexobj(d):
        raise InputError(
            f"depth must be a real (H, W) array in metres; got {d.dtype} {d.shape}", source=str(p)
        )
    d = d.astype(np.float64)
    if not np.all(np.isfinite(d)):
        bad = int(np.count_nonzero(~np.isfinite(d)))
        raise InputError(f"depth holds {bad} NaN or inf values; use 0 for pixels without data", source=str(p))
    if np.any(d < 0):
        raise InputError(f"depth must be ≥ 0 metres (0 = no data); minimum is {d.min():.6g} m", source=str(p))
    q = np.rint(d * (1000.0 / scale))
    if q.size and q.max() > _UINT16_MAX:
        raise InputError(
            f"depth up to {d.max():.4f} m does not fit a 16-bit PNG at depth_scale_mm={scale:g} "
            f"(maximum {_UINT16_MAX * scale / 1000.0:.4f} m); use a larger depth_scale_mm "
            "(e.g. 1.0) or set far pixels to 0 (no data)",
            source=str(p),
        )
    lost = (q == 0) & (d > 0)
    if np.any(lost):
        raise InputError(
            f"{int(np.count_nonzero(lost))} positive depths (smallest {d[d > 0].min():.3g} m) would "
            f"round to 0 = no data at depth_scale_mm={scale:g}; use a smaller depth_scale_mm or set "
            "them to 0 yourself",
            source=str(p),
        )
    _encode_and_write(p, q.astype(np.uint16))


# ---------------------------------------------------------------------------------------- masks
def read_mask_png(
    path: str | os.PathLike[str], *, expected_size: tuple[int, int] | None = None
) -> NDArray[Any]:
    """Read a single-channel 8- or 16-bit mask PNG.

    Parameters
    ----------
    path : path-like
        Label or binary mask.  BOP writes binary masks as 0 / 255; test ``mask > 0``.
    expected_size : (int, int), optional
        Expected (height, width) in pixels.

    Returns
    -------
    ndarray, shape (H, W), uint8 or uint16
        The stored values, with the stored bit depth.

    Raises
    ------
    InputError
        If the file is missing, unreadable or truncated, has more than one channel, or does not
        have ``expected_size``.
    """
    p = Path(path)
    img = _decode(p)
    if img.ndim != 2 or img.dtype not in (np.uint8, np.uint16):
        channels = 1 if img.ndim == 2 else img.shape[2]
        raise InputError(
            f"expected a single-channel 8- or 16-bit mask; got {img.dtype} with {channels} channel(s)",
            source=str(p),
        )
    _check_size(img, expected_size, p)
    return img


def write_mask_png(path: str | os.PathLike[str], mask: ArrayLike, *, bit_depth: int | None = None) -> None:
    """Write a label or binary mask as a single-channel PNG.

    Parameters
    ----------
    path : path-like
        Target ``.png`` file; the folder must exist.
    mask : array-like, shape (H, W), bool or integer
        A boolean mask is written as 0 / 255 (BOP's convention); integer labels as they are.
    bit_depth : {8, 16}, optional
        Bits per pixel.  By default 8 if every value fits (≤ 255), else 16.

    Raises
    ------
    InputError
        If the mask is not 2-D, not boolean/integer, has negative values, or has values that do
        not fit ``bit_depth`` bits (never clipped).
    """
    p = Path(path)
    _check_suffix(p, _PNG, "a mask")
    m = np.asarray(mask)
    if m.ndim != 2:
        raise InputError(f"mask must be a 2-D (H, W) array; got shape {m.shape}", source=str(p))
    if m.dtype == np.bool_:
        m = m.astype(np.uint8) * np.uint8(255)
    elif not np.issubdtype(m.dtype, np.integer):
        raise InputError(f"mask must be boolean or integer; got {m.dtype}", source=str(p))
    lo = int(m.min()) if m.size else 0
    hi = int(m.max()) if m.size else 0
    if lo < 0:
        raise InputError(f"mask values must be ≥ 0; minimum is {lo}", source=str(p))
    if bit_depth is None:
        bit_depth = 8 if hi <= 255 else 16
    if bit_depth not in (8, 16):
        raise InputError(f"bit_depth must be 8 or 16; got {bit_depth!r}", source=str(p))
    limit = 255 if bit_depth == 8 else _UINT16_MAX
    if hi > limit:
        raise InputError(
            f"mask value {hi} does not fit {bit_depth} bits (maximum {limit}); "
            + ("use bit_depth=16" if bit_depth == 8 else "relabel the mask with smaller ids"),
            source=str(p),
        )
    _encode_and_write(p, m.astype(np.uint8 if bit_depth == 8 else np.uint16))
