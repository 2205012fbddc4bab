"""Procedural textures for the simulator's objects, rich enough for local-feature matching.

Every generator returns an (H, W, 3) uint8 RGB image (row 0 is the top, i.e. texture
coordinate v = 1, as :class:`mvrec.geometry.TriangleMesh` expects) and takes the random
generator as an argument (STYLE §8): the same seed always gives the same image.

The textures are made to give SIFT plenty of stable keypoints (hundreds on a 256 × 256 image,
checked in the tests) at the scales at which the simulator renders them: structure is mostly
at 8–60 px on a 256-px tile, so it survives being drawn at 50–150 px on screen, with finer
noise on top.  :func:`make_atlas` packs several tiles into one image, so a mesh made of
several parts can carry one texture array (:meth:`TriangleMesh.concatenate` needs a shared
texture) while each part keeps its own region of texture space.

Written by hand: no maintained library generates such textures; drawing uses OpenCV.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import cv2
import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import as_rng, check_array, readonly
from mvrec._typing import FloatArray, UInt8Array
from mvrec.errors import InputError

__all__ = [
    "TEXTURE_STYLES",
    "TextureAtlas",
    "blobs",
    "checkerboard",
    "clock_face",
    "label",
    "make_atlas",
    "random_texture",
    "stripes",
    "uniform",
    "value_noise",
]

RNGLike = np.random.Generator | int | None

_FONTS = (
    cv2.FONT_HERSHEY_SIMPLEX,
    cv2.FONT_HERSHEY_DUPLEX,
    cv2.FONT_HERSHEY_COMPLEX,
    cv2.FONT_HERSHEY_TRIPLEX,
    cv2.FONT_HERSHEY_PLAIN,
    cv2.FONT_HERSHEY_SCRIPT_SIMPLEX,
)
_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ0123456789#&%+"


# ---------------------------------------------------------------------------------------- helpers
def _size(size: int | tuple[int, int]) -> tuple[int, int]:
    """(height, width) from an int or a pair, each in 16..4096 px."""
    if isinstance(size, int | np.integer):
        hw = (int(size), int(size))
    else:
        try:
            h, w = size
            hw = (int(h), int(w))
        except (TypeError, ValueError):
            raise InputError(f"size must be an int or a (height, width) pair of ints; got {size!r}") from None
    if not all(16 <= s <= 4096 for s in hw):
        raise InputError(f"texture size must be 16..4096 px per side; got {hw[0]}×{hw[1]} (height×width)")
    return hw


def _colour(rng: np.random.Generator, *, saturated: bool = True) -> tuple[int, int, int]:
    """A random RGB colour; saturated colours come from random hues at high saturation."""
    if not saturated:
        return tuple(int(c) for c in rng.integers(0, 256, size=3))  # type: ignore[return-value]
    hsv = np.array([[[rng.integers(0, 180), rng.integers(140, 256), rng.integers(90, 256)]]], dtype=np.uint8)
    rgb = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0]
    return int(rgb[0]), int(rgb[1]), int(rgb[2])


def _palette(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3) float colours in 0..255: saturated hues mixed with a dark and a light one."""
    cols = [_colour(rng) for _ in range(max(n - 2, 1))]
    cols.append(tuple(int(c) for c in rng.integers(0, 60, size=3)))  # type: ignore[arg-type]
    cols.append(tuple(int(c) for c in rng.integers(200, 256, size=3)))  # type: ignore[arg-type]
    return np.asarray(cols[:n], dtype=np.float64)


def _noise_field(
    rng: np.random.Generator, hw: tuple[int, int], *, octaves: int, base_cells: int
) -> FloatArray:
    """Multi-octave value noise in [0, 1]: random grids upsampled bicubically, amplitudes 1/2^k."""
    h, w = hw
    out = np.zeros(hw, dtype=np.float64)
    total = 0.0
    for k in range(octaves):
        cells = base_cells * 2**k
        if cells > max(h, w) // 2:
            break
        grid = rng.random((cells + 1, cells + 1)).astype(np.float32)
        up = cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC).astype(np.float64)
        amp = 0.5**k
        out += amp * up
        total += amp
    out /= total
    lo, hi = np.percentile(out, [1, 99])
    return np.clip((out - lo) / max(hi - lo, 1e-9), 0.0, 1.0)


def _to_uint8(img: np.ndarray) -> UInt8Array:
    return np.ascontiguousarray(np.clip(np.rint(img), 0, 255).astype(np.uint8))


def _grain(rng: np.random.Generator, img: np.ndarray, amount: float) -> np.ndarray:
    """Add fine per-pixel noise of standard deviation ``amount`` (0..255 units)."""
    return img + rng.normal(0.0, amount, size=img.shape[:2])[..., None]


def _draw_shape(rng: np.random.Generator, img: np.ndarray, radius: float) -> None:
    """Draw one random filled circle, ellipse, rectangle, polygon or star in place."""
    h, w = img.shape[:2]
    cx, cy = int(rng.integers(0, w)), int(rng.integers(0, h))
    col = _colour(rng, saturated=bool(rng.random() < 0.8))
    kind = int(rng.integers(0, 5))
    r = max(2, int(radius))
    if kind == 0:
        cv2.circle(img, (cx, cy), r, col, -1, cv2.LINE_AA)
        if rng.random() < 0.5:
            cv2.circle(img, (cx, cy), max(1, r // 2), _colour(rng), -1, cv2.LINE_AA)
    elif kind == 1:
        axes = (r, max(2, int(r * rng.uniform(0.3, 0.9))))
        cv2.ellipse(img, (cx, cy), axes, float(rng.uniform(0, 180)), 0, 360, col, -1, cv2.LINE_AA)
    elif kind == 2:
        pts = cv2.boxPoints(((cx, cy), (2 * r, 2 * r * rng.uniform(0.3, 1.0)), float(rng.uniform(0, 90))))
        cv2.fillPoly(img, [np.rint(pts).astype(np.int32)], col, cv2.LINE_AA)
    elif kind == 3:
        n = int(rng.integers(3, 8))
        ang = np.sort(rng.uniform(0, 2 * math.pi, n))
        rad = r * rng.uniform(0.4, 1.0, n)
        pts = np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], axis=1)
        cv2.fillPoly(img, [np.rint(pts).astype(np.int32)], col, cv2.LINE_AA)
    else:
        n = int(rng.integers(4, 8))
        ang = np.arange(2 * n) * math.pi / n + rng.uniform(0, math.pi)
        rad = np.where(np.arange(2 * n) % 2 == 0, r, r * 0.45)
        pts = np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], axis=1)
        cv2.fillPoly(img, [np.rint(pts).astype(np.int32)], col, cv2.LINE_AA)


def _random_word(rng: np.random.Generator, n: int) -> str:
    return "".join(_ALPHABET[int(i)] for i in rng.integers(0, len(_ALPHABET), size=n))


# ------------------------------------------------------------------------------------- generators
def value_noise(
    size: int | tuple[int, int] = 256, *, rng: RNGLike = None, octaves: int = 6, n_colours: int = 4
) -> UInt8Array:
    """Multi-scale coloured value noise (a marbled, camouflage-like pattern).

    Parameters
    ----------
    size : int or (int, int), default 256
        Side length, or (height, width), in pixels (16..4096).
    rng : numpy.random.Generator or int or None
        Random source, normalised with :func:`numpy.random.default_rng`.
    octaves : int, default 6
        Number of noise octaves, from 4 × 4 cells doubling each time.
    n_colours : int, default 4
        Colours of the palette the noise levels are mapped through (≥ 2).

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
    """
    rng = as_rng(rng)
    hw = _size(size)
    if octaves < 1 or n_colours < 2:
        raise InputError(f"value_noise needs octaves ≥ 1 and n_colours ≥ 2; got {octaves}, {n_colours}")
    field = _noise_field(rng, hw, octaves=octaves, base_cells=4)
    # Map the noise through a banded palette: sharp level sets make blob-like regions with
    # corners and junctions, which is what detectors lock on to.
    pal = _palette(rng, n_colours)
    bands = n_colours * 2
    idx = np.minimum((field * bands).astype(np.int64), bands - 1)
    frac = field * bands - idx
    base = pal[idx % n_colours]
    shade = 0.75 + 0.5 * frac[..., None] * 0.5
    img = base * shade
    second = _noise_field(rng, hw, octaves=3, base_cells=16)
    img = img * (0.7 + 0.6 * second[..., None])
    return _to_uint8(_grain(rng, img, 4.0))


def checkerboard(
    size: int | tuple[int, int] = 256, *, rng: RNGLike = None, cells: int | None = None
) -> UInt8Array:
    """An irregular checkerboard: random cell colours, jittered grid lines, a dot in some cells.

    A perfectly regular checkerboard gives repeated, ambiguous features, so every cell differs.

    Parameters
    ----------
    size : int or (int, int), default 256
        Side length, or (height, width), in pixels.
    rng : numpy.random.Generator or int or None
        Random source.
    cells : int, optional
        Cells along the longer side; default random in 6..10.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
    """
    rng = as_rng(rng)
    hw = _size(size)
    h, w = hw
    n = int(rng.integers(6, 11)) if cells is None else int(cells)
    if n < 2:
        raise InputError(f"checkerboard needs cells ≥ 2; got {cells}")
    step = max(h, w) / n
    ny, nx = max(2, round(h / step)), max(2, round(w / step))
    xs = np.linspace(0, w, nx + 1)
    ys = np.linspace(0, h, ny + 1)
    xs[1:-1] += rng.uniform(-0.25, 0.25, nx - 1) * (w / nx)
    ys[1:-1] += rng.uniform(-0.25, 0.25, ny - 1) * (h / ny)
    pal = _palette(rng, 6)
    img = np.zeros((h, w, 3), dtype=np.float64)
    for i in range(ny):
        for j in range(nx):
            y0, y1, x0, x1 = round(ys[i]), round(ys[i + 1]), round(xs[j]), round(xs[j + 1])
            dark = (i + j) % 2 == 0
            base = pal[int(rng.integers(0, 4))] * (0.35 if dark else 1.0)
            img[y0:y1, x0:x1] = base
    img8 = _to_uint8(img)
    for i in range(ny):
        for j in range(nx):
            if rng.random() < 0.6:
                cy = int((ys[i] + ys[i + 1]) / 2)
                cx = int((xs[j] + xs[j + 1]) / 2)
                r = step * rng.uniform(0.12, 0.3)
                cv2.circle(img8, (cx, cy), max(2, int(r)), _colour(rng), -1, cv2.LINE_AA)
    return _to_uint8(_grain(rng, img8.astype(np.float64), 4.0))


def stripes(
    size: int | tuple[int, int] = 256, *, rng: RNGLike = None, n_stripes: int | None = None
) -> UInt8Array:
    """Wavy stripes of random widths and colours (a wood-grain or fabric look) with knots.

    Parameters
    ----------
    size : int or (int, int), default 256
        Side length, or (height, width), in pixels.
    rng : numpy.random.Generator or int or None
        Random source.
    n_stripes : int, optional
        Number of stripes across the image; default random in 12..24.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
    """
    rng = as_rng(rng)
    hw = _size(size)
    h, w = hw
    n = int(rng.integers(12, 25)) if n_stripes is None else int(n_stripes)
    if n < 1:
        raise InputError(f"stripes needs n_stripes ≥ 1; got {n_stripes}")
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    theta = rng.uniform(0, math.pi)
    coord = (xx * math.cos(theta) + yy * math.sin(theta)) / max(h, w)
    warp = _noise_field(rng, hw, octaves=3, base_cells=3)
    coord = coord + 0.25 * warp
    edges = np.sort(rng.random(n - 1) * (coord.max() - coord.min()) + coord.min())
    idx = np.searchsorted(edges, coord)
    pal = _palette(rng, 5)
    stripe_col = pal[rng.integers(0, len(pal), size=n)]
    img = stripe_col[idx]
    fine = _noise_field(rng, hw, octaves=2, base_cells=24)
    img = img * (0.75 + 0.5 * fine[..., None])
    img8 = _to_uint8(img)
    for _ in range(int(rng.integers(25, 40))):
        _draw_shape(rng, img8, radius=rng.uniform(4, 14) * math.sqrt(h * w) / 256.0)
    return _to_uint8(_grain(rng, img8.astype(np.float64), 4.0))


def blobs(
    size: int | tuple[int, int] = 256, *, rng: RNGLike = None, n_shapes: int | None = None
) -> UInt8Array:
    """Random filled circles, ellipses, rectangles, polygons and stars over a noise background.

    Shape radii span 4–40 px at 256 px (scaled with the image), largest first, so big shapes
    are partly covered by smaller ones and make many corners and junctions.

    Parameters
    ----------
    size : int or (int, int), default 256
        Side length, or (height, width), in pixels.
    rng : numpy.random.Generator or int or None
        Random source.
    n_shapes : int, optional
        Number of shapes; default proportional to the area (about 120 at 256²).

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
    """
    rng = as_rng(rng)
    hw = _size(size)
    h, w = hw
    scale = math.sqrt(h * w) / 256.0
    n = int(120 * scale**2) if n_shapes is None else int(n_shapes)
    if n < 0:
        raise InputError(f"blobs needs n_shapes ≥ 0; got {n_shapes}")
    bg = _noise_field(rng, hw, octaves=3, base_cells=4)
    c0, c1 = np.asarray(_colour(rng), float), np.asarray(_colour(rng, saturated=False), float)
    img = _to_uint8(c0 * (1 - bg[..., None]) + c1 * bg[..., None])
    radii = np.sort(rng.uniform(4, 40, size=n) * scale)[::-1]
    for r in radii:
        _draw_shape(rng, img, radius=float(r))
    return _to_uint8(_grain(rng, img.astype(np.float64), 3.0))


def label(size: int | tuple[int, int] = 256, *, rng: RNGLike = None, text: str | None = None) -> UInt8Array:
    """A printed product label: coloured bands, a logo, lines of text, a bar code and icons.

    Parameters
    ----------
    size : int or (int, int), default 256
        Side length, or (height, width), in pixels.
    rng : numpy.random.Generator or int or None
        Random source.
    text : str, optional
        The brand name printed largest; default random capitals and digits.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
    """
    rng = as_rng(rng)
    hw = _size(size)
    h, w = hw
    s = min(h, w) / 256.0
    bg = np.asarray(_colour(rng, saturated=bool(rng.random() < 0.6)), dtype=np.float64)
    img = _to_uint8(np.broadcast_to(bg, (h, w, 3)) * 1.0)
    # Horizontal colour bands.
    y = 0
    while y < h:
        bh = int(rng.integers(int(12 * s) + 1, int(60 * s) + 2))
        if rng.random() < 0.5:
            cv2.rectangle(img, (0, y), (w - 1, y + bh), _colour(rng), -1)
        y += bh
    # Logo: a few overlapping shapes in one corner region.
    lx, ly = int(rng.uniform(0.1, 0.5) * w), int(rng.uniform(0.1, 0.5) * h)
    for _ in range(int(rng.integers(3, 7))):
        sub = img[max(0, ly - int(40 * s)) : ly + int(40 * s), max(0, lx - int(40 * s)) : lx + int(40 * s)]
        _draw_shape(rng, sub, radius=rng.uniform(8, 30) * s)
    # Text lines, the first large.
    brand = text if text is not None else _random_word(rng, int(rng.integers(3, 7)))
    ty = int(rng.uniform(0.15, 0.35) * h)
    n_lines = int(rng.integers(5, 9))
    for k in range(n_lines):
        word = brand if k == 0 else " ".join(_random_word(rng, int(rng.integers(2, 7))) for _ in range(3))
        font = _FONTS[int(rng.integers(0, len(_FONTS)))]
        fs = (rng.uniform(1.2, 2.0) if k == 0 else rng.uniform(0.45, 0.9)) * s
        thick = max(1, int((3 if k == 0 else 1) * s))
        (tw, th), _ = cv2.getTextSize(word, font, fs, thick)
        tx = int(rng.uniform(0.02, max(0.03, 1 - tw / w - 0.02)) * w)
        col = _colour(rng, saturated=False) if rng.random() < 0.5 else (20, 20, 20)
        cv2.putText(img, word, (tx, ty), font, fs, col, thick, cv2.LINE_AA)
        ty += th + int(rng.integers(6, 16) * s)
        if ty > h:
            ty = int(rng.uniform(0.05, 0.3) * h)
    # Bar code.
    bx, by = int(rng.uniform(0.05, 0.55) * w), int(rng.uniform(0.6, 0.8) * h)
    bw_ = int(0.35 * w)
    x = bx
    cv2.rectangle(img, (bx - 4, by - 4), (bx + bw_ + 4, by + int(40 * s) + 4), (250, 250, 250), -1)
    while x < bx + bw_:
        lw = int(rng.integers(1, 4) * max(1.0, s))
        if rng.random() < 0.55:
            cv2.rectangle(img, (x, by), (x + lw - 1, by + int(40 * s)), (10, 10, 10), -1)
        x += lw
    # Icons.
    for _ in range(int(rng.integers(4, 9))):
        _draw_shape(rng, img, radius=rng.uniform(5, 14) * s)
    return _to_uint8(_grain(rng, img.astype(np.float64), 3.0))


def uniform(size: int | tuple[int, int] = 16, *, colour: ArrayLike = (128, 128, 128)) -> UInt8Array:
    """A texture of one colour (for untextured-looking objects that still carry UVs).

    Parameters
    ----------
    size : int or (int, int), default 16
        Side length, or (height, width), in pixels.
    colour : (3,) array-like of 0..255, default mid grey
        RGB colour.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
    """
    hw = _size(size)
    c = check_array(colour, "colour", shape=(3,), finite=True)
    if c.min() < 0 or c.max() > 255:
        raise InputError(f"colour must be RGB in 0..255; got {c.tolist()}")
    return _to_uint8(np.broadcast_to(c, (*hw, 3)).copy())


def clock_face(size: int | tuple[int, int] = 256, *, rng: RNGLike = None) -> UInt8Array:
    """A clock dial: tinted background, minute and hour ticks, numerals, hands and a brand name.

    The dial fills the inscribed circle of the image, so a planar UV map onto a disc shows it
    whole.  The hands show a random time, which makes the dial orientation unambiguous.

    Parameters
    ----------
    size : int or (int, int), default 256
        Side length, or (height, width), in pixels.
    rng : numpy.random.Generator or int or None
        Random source.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
    """
    rng = as_rng(rng)
    hw = _size(size)
    h, w = hw
    s = min(h, w) / 256.0
    tint = np.asarray(_colour(rng), dtype=np.float64)
    paper = 0.25 * tint + 0.75 * np.array([235.0, 232.0, 220.0])
    bg = _noise_field(rng, hw, octaves=3, base_cells=4)
    img = _to_uint8(paper * (0.85 + 0.3 * bg[..., None]))
    c = (w // 2, h // 2)
    R = min(h, w) / 2 - 2
    cv2.circle(img, c, int(R), _colour(rng), max(2, int(8 * s)), cv2.LINE_AA)
    for k in range(60):
        a = 2 * math.pi * k / 60
        r0 = R * (0.80 if k % 5 == 0 else 0.86)
        p0 = (int(c[0] + r0 * math.sin(a)), int(c[1] - r0 * math.cos(a)))
        p1 = (int(c[0] + 0.92 * R * math.sin(a)), int(c[1] - 0.92 * R * math.cos(a)))
        cv2.line(img, p0, p1, (20, 20, 20), max(1, int((3 if k % 5 == 0 else 1) * s)), cv2.LINE_AA)
    font = _FONTS[int(rng.integers(0, 4))]
    for k in range(1, 13):
        a = 2 * math.pi * k / 12
        txt = str(k)
        fs = 0.75 * s
        (tw, th), _ = cv2.getTextSize(txt, font, fs, max(1, int(2 * s)))
        x = int(c[0] + 0.66 * R * math.sin(a) - tw / 2)
        y = int(c[1] - 0.66 * R * math.cos(a) + th / 2)
        cv2.putText(img, txt, (x, y), font, fs, (30, 30, 30), max(1, int(2 * s)), cv2.LINE_AA)
    brand = _random_word(rng, int(rng.integers(3, 6)))
    (tw, _th), _ = cv2.getTextSize(brand, font, 0.6 * s, 1)
    cv2.putText(
        img, brand, (c[0] - tw // 2, int(c[1] - 0.3 * R)), font, 0.6 * s, _colour(rng), 1, cv2.LINE_AA
    )
    _draw_shape(
        rng,
        img[int(c[1] + 0.25 * R) : int(c[1] + 0.45 * R), c[0] - int(0.2 * R) : c[0] + int(0.2 * R)],
        8 * s,
    )
    hour, minute = rng.uniform(0, 12), rng.uniform(0, 60)
    for ang, length, thick in (
        (2 * math.pi * hour / 12, 0.5, 6),
        (2 * math.pi * minute / 60, 0.78, 4),
        (rng.uniform(0, 2 * math.pi), 0.85, 1),
    ):
        p1 = (int(c[0] + length * R * math.sin(ang)), int(c[1] - length * R * math.cos(ang)))
        cv2.line(
            img, c, p1, (15, 15, 15) if thick > 1 else (200, 30, 30), max(1, int(thick * s)), cv2.LINE_AA
        )
    cv2.circle(img, c, max(2, int(5 * s)), (15, 15, 15), -1, cv2.LINE_AA)
    return _to_uint8(_grain(rng, img.astype(np.float64), 3.0))


TextureFunction = Callable[..., UInt8Array]

TEXTURE_STYLES: Mapping[str, TextureFunction] = MappingProxyType(
    {
        "value_noise": value_noise,
        "checkerboard": checkerboard,
        "stripes": stripes,
        "blobs": blobs,
        "label": label,
    }
)
"""The random texture styles by name; each is called as ``f(size, rng=rng)``."""


def random_texture(
    size: int | tuple[int, int] = 256, *, rng: RNGLike = None, style: str | None = None
) -> UInt8Array:
    """A texture of a given or random style from :data:`TEXTURE_STYLES`.

    Parameters
    ----------
    size : int or (int, int), default 256
        Side length, or (height, width), in pixels.
    rng : numpy.random.Generator or int or None
        Random source (also picks the style when ``style`` is None).
    style : str, optional
        One of ``TEXTURE_STYLES``; default random.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8

    Raises
    ------
    InputError
        If ``style`` is not a known style.
    """
    rng = as_rng(rng)
    names = sorted(TEXTURE_STYLES)
    if style is None:
        style = names[int(rng.integers(0, len(names)))]
    if style not in TEXTURE_STYLES:
        raise InputError(f"unknown texture style {style!r}; choose one of {names}")
    return TEXTURE_STYLES[style](size, rng=rng)


# ------------------------------------------------------------------------------------------ atlas
@dataclass(frozen=True, slots=True, eq=False)
class TextureAtlas:
    """Several texture tiles packed into one image, with the UV rectangle of each tile.

    Attributes
    ----------
    texture : ndarray, shape (H, W, 3), uint8
        The packed image (row 0 is v = 1).
    rects : ndarray, shape (n_tiles, 4), float64
        ``(u0, v0, u1, v1)`` of each tile in texture coordinates, already shrunk by the
        padding so that nearest or bilinear look-ups never read a neighbouring tile.
    """

    texture: UInt8Array
    rects: FloatArray

    @property
    def n_tiles(self) -> int:
        return len(self.rects)

    def map_uv(self, tile: int, uv: ArrayLike) -> FloatArray:
        """Map tile-local coordinates in [0, 1]² into the atlas.

        Parameters
        ----------
        tile : int
            Tile index.
        uv : array-like, shape (..., 2)
            Local (u, v), u to the right and v up, each in [0, 1].

        Returns
        -------
        ndarray, shape (..., 2), float64
            Atlas coordinates inside tile ``tile``'s rectangle.
        """
        if not 0 <= tile < self.n_tiles:
            raise InputError(f"tile must be 0..{self.n_tiles - 1}; got {tile}")
        a = np.asarray(uv, dtype=np.float64)
        if a.shape[-1:] != (2,):
            raise InputError(f"uv must have shape (..., 2); got {a.shape}")
        if a.size and (a.min() < -1e-9 or a.max() > 1 + 1e-9):
            raise InputError(f"tile-local uv must lie in [0, 1]; got {a.min():.3g}..{a.max():.3g}")
        u0, v0, u1, v1 = self.rects[tile]
        a = np.clip(a, 0.0, 1.0)
        return np.stack([u0 + a[..., 0] * (u1 - u0), v0 + a[..., 1] * (v1 - v0)], axis=-1)


def make_atlas(tiles: Sequence[ArrayLike], *, pad: int = 2) -> TextureAtlas:
    """Pack tiles of equal size into a near-square grid (row-major from the top left).

    Parameters
    ----------
    tiles : sequence of (h, w, 3) uint8 arrays
        The textures, all the same shape.
    pad : int, default 2
        Texels by which each tile's UV rectangle is shrunk on every side, so look-ups near a
        tile's border stay inside it.

    Returns
    -------
    TextureAtlas

    Raises
    ------
    InputError
        If there are no tiles, they differ in shape or are not uint8 RGB, or ``pad`` is
        negative or too large for the tiles.
    """
    if len(tiles) == 0:
        raise InputError("make_atlas needs at least one tile; got none")
    arrs = [np.asarray(t) for t in tiles]
    shp = arrs[0].shape
    for i, a in enumerate(arrs):
        if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
            raise InputError(f"tiles[{i}] must be an (h, w, 3) uint8 image; got {a.shape} {a.dtype}")
        if a.shape != shp:
            raise InputError(f"all tiles must have one shape; tiles[0] is {shp}, tiles[{i}] is {a.shape}")
    th, tw = shp[:2]
    if pad < 0 or 2 * pad >= min(th, tw):
        raise InputError(f"pad must be 0..{min(th, tw) // 2 - 1} texels for {th}×{tw} tiles; got {pad}")
    n = len(arrs)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    H, W = rows * th, cols * tw
    tex = np.zeros((H, W, 3), dtype=np.uint8)
    rects = np.zeros((n, 4), dtype=np.float64)
    for k, a in enumerate(arrs):
        r, c = divmod(k, cols)
        tex[r * th : (r + 1) * th, c * tw : (c + 1) * tw] = a
        # Pixel rows r*th .. (r+1)*th map to v from 1 - r*th/H down to 1 - (r+1)*th/H.
        rects[k] = (
            (c * tw + pad) / W,
            1.0 - ((r + 1) * th - pad) / H,
            ((c + 1) * tw - pad) / W,
            1.0 - (r * th + pad) / H,
        )
    return TextureAtlas(texture=readonly(tex), rects=readonly(rects))
