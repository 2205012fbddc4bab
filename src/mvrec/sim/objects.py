"""The simulator's object library: procedural textured objects made of labelled parts.

Every builder (:func:`box`, :func:`can`, …, :func:`robot`) returns an
:class:`~mvrec.data.ObjectModel` whose :class:`~mvrec.geometry.TriangleMesh` carries one
texture atlas (one tile per part, see :func:`mvrec.sim.textures.make_atlas`), UVs per triangle
corner, and part labels.  :data:`OBJECT_KINDS` lists the kinds with their size ranges and part
names; :func:`make_object` and :func:`make_library` build them by name; :func:`import_mesh`
turns a user's PLY/OBJ file into a model.

Object frame (all kinds)
------------------------
Metres; z up, x forward (the "front" of the object — the screen of a monitor or laptop, the
seat edge of a chair, the camera of a robot — faces +x), y to the object's left.  The origin
is the centre of the footprint of the axis-aligned bounding box, at the lowest point: the
object stands on the plane z = 0 and its bounding box is centred on the z axis.  So a scene
composer places an object by a yaw about z and a translation on the support plane, and its
half-extents in x and y bound its footprint.

Size
----
``size`` is the object's *main dimension*: the largest side of its bounding box in metres
(the height of a bottle, the diameter of a bowl, the length of a table).  Each kind documents
its range in :data:`OBJECT_KINDS`; proportions are random within the kind's plausible shapes
and the whole object is then scaled uniformly to ``size``.

Surfaces
--------
Each part is made of closed surfaces (solids of revolution from a closed meridian, swept
tubes with end caps, extruded polygons, boxes) with counter-clockwise triangles seen from
outside, so face normals point out and each part encloses a positive volume.  Parts may
overlap where they join (a mug's handle ends are buried in the wall).

Symmetries
----------
A symmetry is listed only where geometry *and* appearance are invariant.  Textured objects
(the default) have none, because their textures are random; with ``textured=False`` each part
has one uniform colour and the geometric symmetries are listed: continuous about z for cans,
bottles, cups, bowls and bins; the three half-turns of a box; the half-turn of a can about a
horizontal axis; the half-turn of a table about z.

Written by hand: no maintained library builds such objects; Open3D's primitives have no part
labels, texture atlas or per-corner UVs of the kind the renderer needs.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import as_rng, check_positive
from mvrec._typing import FloatArray, IntArray, Transform, UInt8Array
from mvrec.data.model import ContinuousSymmetry, ObjectModel, check_model_size
from mvrec.data.obj import material_libraries, texture_file
from mvrec.errors import InputError
from mvrec.geometry import TriangleMesh
from mvrec.sim import textures as tx

__all__ = [
    "OBJECT_KINDS",
    "KindSpec",
    "bottle",
    "bowl",
    "box",
    "can",
    "chair",
    "clock",
    "cup",
    "fan",
    "import_mesh",
    "lamp",
    "laptop",
    "make_library",
    "make_object",
    "monitor",
    "mouse",
    "mug",
    "pencil_case",
    "person",
    "robot",
    "table",
    "waste_bin",
]

RNGLike = np.random.Generator | int | None

_TILE = 256
"""Texture tile size per part, pixels."""

_N_SEG = 40
"""Segments around a solid of revolution (so a can has about 40 × 6 × 2 triangles)."""


# ================================================================================ geometry pieces
@dataclass(frozen=True, slots=True)
class _Piece:
    """A closed surface with tile-local UVs in [0, 1]² (before it is put into an atlas)."""

    vertices: FloatArray  # (n, 3)
    triangles: IntArray  # (m, 3)
    uvs: FloatArray  # (m, 3, 2)

    def moved(self, R: ArrayLike | None = None, t: ArrayLike = (0.0, 0.0, 0.0)) -> _Piece:
        """Rotate by the proper rotation ``R`` about the origin, then translate by ``t``."""
        v = self.vertices if R is None else self.vertices @ np.asarray(R, dtype=np.float64).T
        return _Piece(v + np.asarray(t, dtype=np.float64), self.triangles, self.uvs)

    def scaled(self, s: ArrayLike) -> _Piece:
        """Scale each axis by a positive factor (keeps the orientation of the triangles)."""
        return _Piece(self.vertices * np.asarray(s, dtype=np.float64), self.triangles, self.uvs)


def _v(*xs: float) -> FloatArray:
    """A float vector (so that ``p + _v(dx, dy, dz)`` is vector addition, not list joining)."""
    return np.array(xs, dtype=np.float64)


def _rot(axis: str | ArrayLike, angle: float) -> FloatArray:
    """Rotation matrix about ``axis`` ("x", "y", "z" or a vector) by ``angle`` radians."""
    if isinstance(axis, str):
        a = np.eye(3)["xyz".index(axis)]
    else:
        a = np.asarray(axis, dtype=np.float64)
        a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.asarray(np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K, dtype=np.float64)


def _rot_between(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """The smallest rotation taking direction ``a`` to direction ``b``."""
    a = np.asarray(a, dtype=np.float64) / np.linalg.norm(a)
    b = np.asarray(b, dtype=np.float64) / np.linalg.norm(b)
    c = np.cross(a, b)
    s, d = float(np.linalg.norm(c)), float(np.dot(a, b))
    if s < 1e-12:
        if d > 0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return _rot(perp, math.pi)
    return _rot(c, math.atan2(s, d))


def _sub_rect(rect: Sequence[float], uv: FloatArray) -> FloatArray:
    u0, v0, u1, v1 = rect
    return np.stack([u0 + uv[..., 0] * (u1 - u0), v0 + uv[..., 1] * (v1 - v0)], axis=-1)


_FACES = {  # outward normal, "up" direction on the face
    "+x": ((1, 0, 0), (0, 0, 1)),
    "-x": ((-1, 0, 0), (0, 0, 1)),
    "+y": ((0, 1, 0), (0, 0, 1)),
    "-y": ((0, -1, 0), (0, 0, 1)),
    "+z": ((0, 0, 1), (1, 0, 0)),
    "-z": ((0, 0, -1), (1, 0, 0)),
}


def _box(size: ArrayLike, centre: ArrayLike = (0.0, 0.0, 0.0), *, main: str | None = None) -> _Piece:
    """An axis-aligned box of ``size`` (sx, sy, sz) centred at ``centre``, 8 shared vertices.

    UVs: with ``main=None`` each face gets one cell of a 3 × 2 grid of the tile; with a face
    name (e.g. ``"+x"``) that face gets the top three quarters of the tile and the other five
    share the bottom strip.  Each face's texture is upright (v along the face's up direction).
    """
    half = np.asarray(size, dtype=np.float64) / 2
    c = np.asarray(centre, dtype=np.float64)
    names = list(_FACES)
    if main is None:
        rects = {
            n: ((i % 3) / 3, (1 - i // 3) / 2, (i % 3 + 1) / 3, (2 - i // 3) / 2) for i, n in enumerate(names)
        }
    else:
        others = [n for n in names if n != main]
        rects = {main: (0.0, 0.25, 1.0, 1.0)}
        rects.update({n: (i / 5, 0.0, (i + 1) / 5, 0.25) for i, n in enumerate(others)})
    verts: list[FloatArray] = []
    tris: list[list[int]] = []
    uvs: list[FloatArray] = []
    corner_uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    for name in names:
        n, up = (np.asarray(x, dtype=np.float64) for x in _FACES[name])
        right = np.cross(up, n)
        # Corners (-,-), (+,-), (+,+), (-,+) in (right, up): counter-clockwise seen from outside.
        k = len(verts)
        for sr, su in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            verts.append(c + half * (n + sr * right + su * up))
        tris += [[k, k + 1, k + 2], [k, k + 2, k + 3]]
        quv = _sub_rect(rects[name], corner_uv)
        uvs += [quv[[0, 1, 2]], quv[[0, 2, 3]]]
    return _weld(np.array(verts), np.array(tris, dtype=np.int64), np.array(uvs))


def _weld(vertices: FloatArray, triangles: IntArray, uvs: FloatArray) -> _Piece:
    """Merge vertices that coincide (to 1e-9 m) so that the surface is closed."""
    key = np.round(vertices / 1e-9).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return _Piece(vertices[first], inverse.reshape(-1)[triangles], uvs)


def _revolve(r: ArrayLike, z: ArrayLike, *, n_seg: int = _N_SEG) -> _Piece:
    """Solid of revolution about z of a meridian polyline ``(r, z)``.

    The polyline must start and end on the axis (r = 0) and go counter-clockwise round the
    meridian section in the (r, z) half-plane (along the bottom first, outward), so that the
    triangles face out.  UVs: u = angle / 2π (seam at +x), v = arc length along the meridian.
    """
    r = np.asarray(r, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if r[0] != 0 or r[-1] != 0:
        raise ValueError("meridian must start and end on the axis")
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r), np.diff(z)))])
    vcoord = arc / arc[-1]
    phi = 2 * math.pi * np.arange(n_seg) / n_seg
    verts: list[FloatArray] = []
    ring_index: list[IntArray] = []
    for rk, zk in zip(r, z, strict=True):
        start = sum(len(v) for v in verts)
        if rk == 0:
            verts.append(np.array([[0.0, 0.0, zk]]))
            ring_index.append(np.full(n_seg, start, dtype=np.int64))
        else:
            verts.append(np.stack([rk * np.cos(phi), rk * np.sin(phi), np.full(n_seg, zk)], axis=1))
            ring_index.append(start + np.arange(n_seg, dtype=np.int64))
    tris: list[tuple[int, int, int]] = []
    uvs: list[list[tuple[float, float]]] = []
    for k in range(len(r) - 1):
        lo, hi = ring_index[k], ring_index[k + 1]
        for j in range(n_seg):
            j1 = (j + 1) % n_seg
            u0, u1 = j / n_seg, (j + 1) / n_seg
            ul = (u0 + u1) / 2 if r[k] == 0 else None
            uh = (u0 + u1) / 2 if r[k + 1] == 0 else None
            a, b, c, d = lo[j], lo[j1], hi[j1], hi[j]
            ua = (ul if ul is not None else u0, vcoord[k])
            ub = (ul if ul is not None else u1, vcoord[k])
            uc = (uh if uh is not None else u1, vcoord[k + 1])
            ud = (uh if uh is not None else u0, vcoord[k + 1])
            if a != b:
                tris.append((a, b, c))
                uvs.append([ua, ub, uc])
            if c != d:
                tris.append((a, c, d))
                uvs.append([ua, uc, ud])
    return _Piece(np.concatenate(verts), np.array(tris, dtype=np.int64), np.array(uvs, dtype=np.float64))


def _cylinder(radius: float, height: float, *, n_seg: int = _N_SEG, bevel: float = 0.0) -> _Piece:
    """Closed cylinder on z = 0 .. height, optionally with bevelled edges of ``bevel`` m."""
    b = min(bevel, radius / 3, height / 3)
    if b > 0:
        r = [0, radius - b, radius, radius, radius - b, 0]
        z = [0, 0, b, height - b, height, height]
    else:
        r, z = [0, radius, radius, 0], [0, 0, height, height]
    return _revolve(r, z, n_seg=n_seg)


def _sphere(radius: float, *, n_seg: int = _N_SEG, n_rings: int = 12) -> _Piece:
    """Sphere centred at the origin."""
    t = np.linspace(0, math.pi, n_rings + 1)
    r = radius * np.sin(t)
    r[0] = r[-1] = 0.0
    return _revolve(r, -radius * np.cos(t), n_seg=n_seg)


def _tube(
    centre: ArrayLike, radius: float, binormal: ArrayLike, *, closed: bool = False, n_around: int = 16
) -> _Piece:
    """A tube of ``radius`` swept along a planar centreline (k, 3) perpendicular to ``binormal``.

    Open tubes get flat end caps; ``closed=True`` joins the last point to the first (a ring).
    The frame (T, N = B × T, B) is right-handed, which makes the triangles face out.
    """
    c = np.asarray(centre, dtype=np.float64)
    B = np.asarray(binormal, dtype=np.float64)
    B = B / np.linalg.norm(B)
    k = len(c)
    T = np.roll(c, -1, axis=0) - np.roll(c, 1, axis=0) if closed else np.gradient(c, axis=0)
    T = T / np.linalg.norm(T, axis=1, keepdims=True)
    N = np.cross(B, T)
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    Bk = np.cross(T, N)
    theta = 2 * math.pi * np.arange(n_around) / n_around
    ring = (
        c[:, None, :]
        + radius * np.cos(theta)[None, :, None] * N[:, None, :]
        + radius * np.sin(theta)[None, :, None] * Bk[:, None, :]
    )
    verts = ring.reshape(-1, 3)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    if closed:
        arc = np.append(arc, arc[-1] + np.linalg.norm(c[0] - c[-1]))
    vk = 0.1 + 0.8 * arc / arc[-1]
    tris: list[tuple[int, int, int]] = []
    uvs: list[list[tuple[float, float]]] = []
    n_steps = k if closed else k - 1
    for i in range(n_steps):
        i1 = (i + 1) % k
        for j in range(n_around):
            j1 = (j + 1) % n_around
            a, b, cc, d = i * n_around + j, i * n_around + j1, i1 * n_around + j1, i1 * n_around + j
            u0, u1 = j / n_around, (j + 1) / n_around
            tris += [(a, b, cc), (a, cc, d)]
            uvs += [
                [(u0, vk[i]), (u1, vk[i]), (u1, vk[i + 1])],
                [(u0, vk[i]), (u1, vk[i + 1]), (u0, vk[i + 1])],
            ]
    if not closed:
        verts = np.concatenate([verts, c[[0, -1]]])
        c0, c1 = len(verts) - 2, len(verts) - 1
        last = (k - 1) * n_around
        for j in range(n_around):
            j1 = (j + 1) % n_around
            u0, u1 = j / n_around, (j + 1) / n_around
            tris.append((c0, j1, j))  # start cap faces -T
            uvs.append([((u0 + u1) / 2, 0.0), (u1, vk[0]), (u0, vk[0])])
            tris.append((c1, last + j, last + j1))  # end cap faces +T
            uvs.append([((u0 + u1) / 2, 1.0), (u0, vk[-1]), (u1, vk[-1])])
    return _Piece(verts, np.array(tris, dtype=np.int64), np.array(uvs, dtype=np.float64))


def _rod(p0: ArrayLike, p1: ArrayLike, radius: float, *, n_around: int = 16) -> _Piece:
    """A capped cylinder from point ``p0`` to point ``p1``."""
    a, b = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    d = b - a
    ref = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 * np.linalg.norm(d) else np.array([1.0, 0.0, 0.0])
    B = np.cross(d, ref)
    return _tube(np.stack([a, b]), radius, B, n_around=n_around)


def _arc(
    centre: ArrayLike, radius: float, e1: ArrayLike, e2: ArrayLike, a0: float, a1: float, n: int
) -> FloatArray:
    """Points ``centre + radius (cos a e1 + sin a e2)`` for a from a0 to a1 (n points)."""
    a = np.linspace(a0, a1, n)
    c, u, v = (np.asarray(x, dtype=np.float64) for x in (centre, e1, e2))
    return np.asarray(c + radius * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v), dtype=np.float64)


def _extrude(
    polygon: ArrayLike,
    depth: float,
    *,
    uv_top: Sequence[float] = (0.0, 0.5, 0.5, 1.0),
    uv_bottom: Sequence[float] = (0.5, 0.5, 1.0, 1.0),
    uv_side: Sequence[float] = (0.0, 0.0, 1.0, 0.5),
) -> _Piece:
    """Extrude a polygon (n, 2) in the xy-plane, counter-clockwise seen from +z, from z = 0 to depth.

    The polygon must be star-shaped about its vertex mean (its caps are fans from there).
    UVs: caps planar (x, y scaled into ``uv_top`` / ``uv_bottom``), sides by perimeter × height.
    """
    p = np.asarray(polygon, dtype=np.float64)
    n = len(p)
    ctr = p.mean(axis=0)
    lo, hi = p.min(axis=0), p.max(axis=0)
    span = float(max(hi - lo))
    verts = np.concatenate(
        [
            np.column_stack([p, np.zeros(n)]),
            np.column_stack([p, np.full(n, depth)]),
            [[ctr[0], ctr[1], 0.0], [ctr[0], ctr[1], depth]],
        ]
    )
    cb, ct = 2 * n, 2 * n + 1
    per = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(np.vstack([p, p[:1]]), axis=0), axis=1))])
    per /= per[-1]

    def cap_uv(xy: FloatArray, rect: Sequence[float]) -> FloatArray:
        local = (xy - (lo + hi) / 2) / span + 0.5
        return _sub_rect(rect, local)

    tris: list[tuple[int, int, int]] = []
    uvs: list[FloatArray] = []
    for i in range(n):
        i1 = (i + 1) % n
        tris += [(i, i1, n + i1), (i, n + i1, n + i)]
        q = _sub_rect(uv_side, np.array([[per[i], 0.0], [per[i + 1], 0.0], [per[i + 1], 1.0], [per[i], 1.0]]))
        uvs += [q[[0, 1, 2]], q[[0, 2, 3]]]
        tris.append((ct, n + i, n + i1))
        uvs.append(cap_uv(np.array([ctr, p[i], p[i1]]), uv_top))
        tris.append((cb, i1, i))
        # Seen from below the cap is mirrored; flip y so its texture reads the right way round.
        uvs.append(cap_uv(np.array([ctr, p[i1], p[i]]) * [1, -1] + [0, lo[1] + hi[1]], uv_bottom))
    return _Piece(verts, np.array(tris, dtype=np.int64), np.array(uvs))


def _rounded_rect(lx: float, ly: float, radius: float, n_corner: int = 6) -> FloatArray:
    """Counter-clockwise outline of an lx × ly rectangle with rounded corners, centred at 0."""
    r = min(radius, lx / 2 - 1e-6, ly / 2 - 1e-6)
    pts = []
    for cx, cy, a0 in (
        (lx / 2 - r, ly / 2 - r, 0.0),
        (-lx / 2 + r, ly / 2 - r, 0.5 * math.pi),
        (-lx / 2 + r, -ly / 2 + r, math.pi),
        (lx / 2 - r, -ly / 2 + r, 1.5 * math.pi),
    ):
        for a in np.linspace(a0, a0 + math.pi / 2, n_corner):
            pts.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return np.array(pts)


def _ellipse(ax: float, ay: float, n: int = 32) -> FloatArray:
    a = 2 * math.pi * np.arange(n) / n
    return np.stack([ax * np.cos(a), ay * np.sin(a)], axis=1)


# ================================================================================ assembling models
_STYLES = ("value_noise", "checkerboard", "stripes", "blobs", "label")


@dataclass(frozen=True, slots=True)
class _Part:
    name: str
    pieces: tuple[_Piece, ...]
    style: str | None = None  # texture style; None = random among _STYLES; "clock_face" allowed


def _texture_for(style: str | None, rng: np.random.Generator, tile: int) -> UInt8Array:
    if style is None:
        style = _STYLES[int(rng.integers(0, len(_STYLES)))]
    if style == "clock_face":
        return tx.clock_face(tile, rng=rng)
    return tx.random_texture(tile, rng=rng, style=style)


def _part_colour(rng: np.random.Generator) -> FloatArray:
    """A random, fairly saturated RGB colour in [0, 1] for an untextured part."""
    hue = rng.uniform(0, 6)
    k = (np.array([5.0, 3.0, 1.0]) + hue) % 6
    rgb = 1 - rng.uniform(0.4, 0.8) * np.clip(np.minimum(k, 4 - k), 0, 1)
    return np.asarray(rgb * rng.uniform(0.6, 1.0), dtype=np.float64)


def _resolve_size(kind: str, size: float | None, rng: np.random.Generator) -> float:
    lo, hi = _SIZE_RANGES[kind]
    if size is None:
        return float(rng.uniform(lo, hi))
    s = check_positive(size, "size")
    if not lo <= s <= hi:
        raise InputError(f"size of a {kind} must be within {lo}..{hi} m (its largest side); got {s} m")
    return s


def _symmetries(
    tokens: Iterable[str], height: float
) -> tuple[tuple[Transform, ...], tuple[ContinuousSymmetry, ...]]:
    """Transforms for symmetry tokens, in the final object frame (origin at bottom centre)."""
    disc: list[Transform] = []
    cont: list[ContinuousSymmetry] = []
    centre = np.array([0.0, 0.0, height / 2])
    for tok in tokens:
        if tok == "z_continuous":
            cont.append(ContinuousSymmetry(axis=(0.0, 0.0, 1.0)))
            continue
        axis = {"flip_x": "x", "flip_y": "y", "flip_z": "z"}[tok]
        T = np.eye(4)
        T[:3, :3] = _rot(axis, math.pi)
        T[:3, 3] = centre - T[:3, :3] @ centre
        disc.append(np.round(T, 12))
    return tuple(disc), tuple(cont)


def _finish(
    *,
    kind: str,
    name: str | None,
    parts: Sequence[_Part],
    size: float,
    rng: np.random.Generator,
    textured: bool,
    symmetry: Sequence[str] = (),
    tile: int = _TILE,
) -> ObjectModel:
    """Scale to ``size`` (largest side), move the origin to the bottom centre, texture, label."""
    allv = np.concatenate([pc.vertices for p in parts for pc in p.pieces])
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    scale = size / float(np.max(hi - lo))
    shift = -np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]]) * scale
    verts, tris, uvs, labels, colours = [], [], [], [], []
    offset = 0
    atlas = tx.make_atlas([_texture_for(p.style, rng, tile) for p in parts]) if textured else None
    for ip, p in enumerate(parts):
        col = _part_colour(rng) if not textured else np.zeros(3)
        for pc in p.pieces:
            verts.append(pc.vertices * scale + shift)
            tris.append(pc.triangles + offset)
            offset += len(pc.vertices)
            labels.append(np.full(len(pc.triangles), ip, dtype=np.int64))
            if atlas is not None:
                uvs.append(atlas.map_uv(ip, np.clip(pc.uvs, 0.0, 1.0)))
            else:
                colours.append(np.broadcast_to(col, (len(pc.vertices), 3)))
    mesh = TriangleMesh(
        vertices=np.concatenate(verts),
        triangles=np.concatenate(tris),
        triangle_uvs=np.concatenate(uvs) if atlas is not None else None,
        texture=atlas.texture if atlas is not None else None,
        vertex_colors=None if textured else np.concatenate(colours),
        triangle_parts=np.concatenate(labels),
        part_names=tuple(p.name for p in parts),
    )
    disc, cont = ((), ()) if textured else _symmetries(symmetry, float(mesh.extent[2]))
    return ObjectModel(
        name=name or kind, mesh=mesh, kind=kind, symmetries_discrete=disc, symmetries_continuous=cont
    )


# ======================================================================================== builders
_SIZE_RANGES: dict[str, tuple[float, float]] = {
    "box": (0.05, 0.40),
    "can": (0.06, 0.20),
    "bottle": (0.12, 0.40),
    "mug": (0.07, 0.16),
    "bowl": (0.10, 0.30),
    "cup": (0.06, 0.16),
    "robot": (0.20, 1.50),
    "chair": (0.60, 1.20),
    "table": (0.50, 2.00),
    "monitor": (0.30, 0.80),
    "lamp": (0.25, 0.70),
    "laptop": (0.25, 0.45),
    "bin": (0.20, 0.60),
    "fan": (0.25, 1.20),
    "person": (0.20, 2.00),
    "pencil_case": (0.15, 0.30),
    "mouse": (0.08, 0.14),
    "clock": (0.10, 0.40),
}

_COMMON_DOC = """
    Parameters
    ----------
    rng : numpy.random.Generator or int or None
        Random source for proportions, textures and (when ``size`` is None) the size.
    size : float, optional
        Largest side of the bounding box, metres, within {range}; default random in it.
    textured : bool, default True
        Random procedural textures (no symmetries listed), or one uniform colour per part as
        vertex colours (geometric symmetries listed).
    name : str, optional
        Model name; default the kind.

    Returns
    -------
    ObjectModel
        Mesh in the object frame of the module docstring, parts {parts}.

    Raises
    ------
    InputError
        If ``size`` is outside the range.
"""


_F = TypeVar("_F", bound=Callable[..., ObjectModel])


def _doc(kind: str, parts: Sequence[str]) -> Callable[[_F], _F]:
    """Append the parameters shared by every builder to its docstring."""

    def deco(f: _F) -> _F:
        lo, hi = _SIZE_RANGES[kind]
        f.__doc__ = (
            (f.__doc__ or "").rstrip()
            + "\n"
            + _COMMON_DOC.format(range=f"{lo}..{hi} m", parts=", ".join(f'"{p}"' for p in parts))
        )
        return f

    return deco


@_doc("box", ["body"])
def box(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A cuboid packet (cereal box, book, carton), each face textured differently."""
    rng = as_rng(rng)
    s = _resolve_size("box", size, rng)
    dims = np.array([rng.uniform(0.3, 1.0), rng.uniform(0.5, 1.0), rng.uniform(0.15, 1.0)])
    rng.shuffle(dims)
    body = _Part("body", (_box(dims, (0, 0, dims[2] / 2)),), "label")
    return _finish(
        kind="box",
        name=name,
        parts=[body],
        size=s,
        rng=rng,
        textured=textured,
        symmetry=("flip_x", "flip_y", "flip_z"),
        tile=512,
    )


@_doc("can", ["body"])
def can(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A food or drink can with rolled rims at the top and bottom, a label round the side."""
    rng = as_rng(rng)
    s = _resolve_size("can", size, rng)
    R, H = rng.uniform(0.25, 0.6), 1.0
    e = 0.04 * R
    r = [0, R - 2 * e, R - e, R, R, R - e, R - 2 * e, 0]
    z = [0, 0, 0.5 * e, 2 * e, H - 2 * e, H - 0.5 * e, H, H]
    body = _Part("body", (_revolve(r, z),), "label")
    return _finish(
        kind="can",
        name=name,
        parts=[body],
        size=s,
        rng=rng,
        textured=textured,
        symmetry=("z_continuous", "flip_x"),
    )


@_doc("bottle", ["body", "neck", "cap"])
def bottle(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A bottle: cylindrical body with a curved shoulder, a neck and a screw cap."""
    rng = as_rng(rng)
    s = _resolve_size("bottle", size, rng)
    R = rng.uniform(0.12, 0.2)
    h1 = rng.uniform(0.45, 0.62)
    rn = R * rng.uniform(0.3, 0.45)
    h2 = h1 + rng.uniform(0.12, 0.22)
    h3 = h2 + rng.uniform(0.06, 0.14)
    rc = rn * rng.uniform(1.1, 1.25)
    h4 = h3 + rng.uniform(0.05, 0.08)
    t = np.linspace(0, 1, 7)[1:-1]
    shoulder_r = rn + (R - rn) * (1 + np.cos(math.pi * t)) / 2
    shoulder_z = h1 + (h2 - h1) * t
    rb = 0.03 * R
    body = _revolve([0, R - rb, R, R, *shoulder_r, rn, 0], [0, 0, rb, h1, *shoulder_z, h2, h2])
    neck = _cylinder(rn, h3 - h2 + 0.01).moved(t=(0, 0, h2 - 0.01))
    cap = _cylinder(rc, h4 - h3, bevel=0.15 * (h4 - h3)).moved(t=(0, 0, h3))
    return _finish(
        kind="bottle",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        symmetry=("z_continuous",),
        parts=[
            _Part("body", (body,), "label"),
            _Part("neck", (neck,), "stripes"),
            _Part("cap", (cap,), "checkerboard"),
        ],
    )


def _vessel(rb: float, rt: float, H: float, wall: float, floor: float, *, lip: bool = True) -> _Piece:
    """An open-topped straight or tapered vessel (cup, mug body, bin) with walls of ``wall``."""
    ri_b = rb + (rt - rb) * floor / H - wall
    r = [0, rb, rt, rt - wall, ri_b, 0]
    z = [0, 0, H, H, floor, floor]
    if lip:  # a rounded rim: two extra points
        r = [0, rb, rt, rt - 0.3 * wall, rt - 0.7 * wall, rt - wall, ri_b, 0]
        z = [0, 0, H - 0.3 * wall, H, H, H - 0.3 * wall, floor, floor]
    return _revolve(r, z)


@_doc("mug", ["body", "handle"])
def mug(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A mug: an open cylindrical body and a handle that is a section of a torus (on +y)."""
    rng = as_rng(rng)
    s = _resolve_size("mug", size, rng)
    H = 1.0
    R = rng.uniform(0.33, 0.45)
    wall = 0.08 * R
    body = _vessel(R * rng.uniform(0.9, 1.0), R, H, wall, 0.08)
    Rh = H * rng.uniform(0.25, 0.33)  # handle arc radius
    rt = Rh * rng.uniform(0.18, 0.25)  # handle tube radius
    zc = H * rng.uniform(0.48, 0.55)
    yc = R - 0.5 * wall
    # A half circle in the yz-plane (binormal x) from the top attachment (angle 0: +z) out
    # through +y to the bottom one; both ends sit inside the wall.
    centre = _arc((0, yc, zc), Rh, (0, 0, 1), (0, 1, 0), 0.0, math.pi, 24)
    handle = _tube(centre, rt, (1, 0, 0), n_around=14)
    return _finish(
        kind="mug",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[_Part("body", (body,), "label"), _Part("handle", (handle,), "value_noise")],
    )


@_doc("cup", ["body"])
def cup(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A tapered drinking cup without a handle (open top, walls with thickness)."""
    rng = as_rng(rng)
    s = _resolve_size("cup", size, rng)
    rt = rng.uniform(0.3, 0.45)
    rb = rt * rng.uniform(0.6, 0.85)
    body = _vessel(rb, rt, 1.0, 0.05 * rt, 0.05)
    return _finish(
        kind="cup",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        symmetry=("z_continuous",),
        parts=[_Part("body", (body,), "blobs")],
    )


@_doc("bowl", ["body"])
def bowl(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A bowl: a foot ring and a rounded wall of constant thickness (open top)."""
    rng = as_rng(rng)
    s = _resolve_size("bowl", size, rng)
    R = 0.5
    H = R * rng.uniform(0.35, 0.7)
    rf = R * rng.uniform(0.35, 0.5)
    hf = 0.04 * R
    t = 0.035 * R
    th = np.linspace(0, math.pi / 2, 9)
    outer_r, outer_z = rf + (R - rf) * np.sin(th), hf + (H - hf) * (1 - np.cos(th))
    rfi = rf - t
    inner_r = rfi + (R - t - rfi) * np.sin(th[::-1])
    inner_z = hf + t + (H - hf - t) * (1 - np.cos(th[::-1]))
    r = [0, rf, *outer_r, *inner_r, 0]
    z = [0, 0, *outer_z, *inner_z, hf + t]
    body = _revolve(r, z, n_seg=48)
    return _finish(
        kind="bowl",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        symmetry=("z_continuous",),
        parts=[_Part("body", (body,), "value_noise")],
    )


@_doc("bin", ["body", "rim"])
def waste_bin(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A round waste bin: an open tapered body and a thick rim ring (a torus) round its top."""
    rng = as_rng(rng)
    s = _resolve_size("bin", size, rng)
    H = 1.0
    rt = rng.uniform(0.3, 0.4)
    rb = rt * rng.uniform(0.75, 0.95)
    wall = 0.03 * rt
    body = _vessel(rb, rt, H, wall, 0.03, lip=False)
    ring = _arc((0, 0, H), rt - wall / 2, (1, 0, 0), (0, 1, 0), 0, 2 * math.pi, 49)[:-1]
    rim = _tube(ring, 2.0 * wall, (0, 0, 1), closed=True, n_around=10)
    return _finish(
        kind="bin",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        symmetry=("z_continuous",),
        parts=[_Part("body", (body,), "stripes"), _Part("rim", (rim,), "value_noise")],
    )


@_doc("table", ["top", "legs"])
def table(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A table: a rectangular top and four legs (square or round, set in from the corners)."""
    rng = as_rng(rng)
    s = _resolve_size("table", size, rng)
    L = 1.0
    W = L * rng.uniform(0.5, 1.0)
    H = L * rng.uniform(0.45, 0.65)
    T = rng.uniform(0.025, 0.045)
    leg = rng.uniform(0.03, 0.06)
    inset = rng.uniform(0.03, 0.08)
    round_legs = bool(rng.random() < 0.5)
    top = _box((L, W, T), (0, 0, H - T / 2), main="+z")
    legs = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = sx * (L / 2 - inset - leg / 2), sy * (W / 2 - inset - leg / 2)
            if round_legs:
                legs.append(_cylinder(leg / 2, H - T + 0.002, n_seg=16).moved(t=(x, y, 0)))
            else:
                legs.append(_box((leg, leg, H - T + 0.002), (x, y, (H - T + 0.002) / 2)))
    return _finish(
        kind="table",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        symmetry=("flip_z",),
        parts=[_Part("top", (top,), "stripes"), _Part("legs", tuple(legs), "value_noise")],
    )


@_doc("chair", ["seat", "back", "legs"])
def chair(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A chair: a seat, a backrest tilted back at the −x edge, four legs (front faces +x)."""
    rng = as_rng(rng)
    s = _resolve_size("chair", size, rng)
    w = rng.uniform(0.42, 0.5)
    d = rng.uniform(0.4, 0.48)
    hs = rng.uniform(0.42, 0.48)
    ts = rng.uniform(0.03, 0.05)
    hb = rng.uniform(0.35, 0.5)
    tb = rng.uniform(0.025, 0.04)
    tilt = math.radians(rng.uniform(5, 14))
    leg = rng.uniform(0.03, 0.045)
    seat = _box((d, w, ts), (0, 0, hs - ts / 2), main="+z")
    # Backrest: a slab standing on the seat's back edge, rotated back about the y axis.
    back = _box((tb, w, hb), (0, 0, hb / 2), main="+x").moved(
        _rot("y", -tilt), (-d / 2 + tb / 2, 0, hs - 0.005)
    )
    round_legs = bool(rng.random() < 0.5)
    legs = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = sx * (d / 2 - leg / 2 - 0.01), sy * (w / 2 - leg / 2 - 0.01)
            hl = hs - ts + 0.002
            if round_legs:
                legs.append(_cylinder(leg / 2, hl, n_seg=12).moved(t=(x, y, 0)))
            else:
                legs.append(_box((leg, leg, hl), (x, y, hl / 2)))
    return _finish(
        kind="chair",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[
            _Part("seat", (seat,), "checkerboard"),
            _Part("back", (back,), "blobs"),
            _Part("legs", tuple(legs), "stripes"),
        ],
    )


@_doc("monitor", ["screen", "stand", "base"])
def monitor(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A flat-screen monitor: screen facing +x on a column stand behind it, on a flat base."""
    rng = as_rng(rng)
    s = _resolve_size("monitor", size, rng)
    W = 1.0
    Hs = W * rng.uniform(0.56, 0.75)
    D = rng.uniform(0.03, 0.06)
    z0 = rng.uniform(0.1, 0.2)
    screen = _box((D, W, Hs), (0, 0, z0 + Hs / 2), main="+x")
    col_w = rng.uniform(0.06, 0.12)
    stand = _box((0.04, col_w, z0 + Hs / 2), (-D / 2 - 0.02, 0, (z0 + Hs / 2) / 2))
    base_shape = _rounded_rect(rng.uniform(0.2, 0.3), rng.uniform(0.25, 0.45), 0.05)
    base = _extrude(base_shape, rng.uniform(0.015, 0.03)).moved(t=(-D / 2 - 0.02 + 0.03, 0, 0))
    return _finish(
        kind="monitor",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[
            _Part("screen", (screen,), "blobs"),
            _Part("stand", (stand,), "stripes"),
            _Part("base", (base,), "value_noise"),
        ],
    )


def _shade(r_top: float, r_bot: float, h: float, t: float) -> _Piece:
    """A lamp shade: a thick-walled truncated cone closed at the top, open at the bottom (axis z)."""
    r = [0, r_top - t, r_bot - t, r_bot, r_top, 0]
    z = [h - t, h - t, 0, 0, h, h]
    return _revolve(r, z)


@_doc("lamp", ["base", "arm", "shade"])
def lamp(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A desk lamp: round base, a two-segment arm rising at the back, a shade aimed forward-down."""
    rng = as_rng(rng)
    s = _resolve_size("lamp", size, rng)
    Rb = rng.uniform(0.08, 0.11)
    hb = rng.uniform(0.02, 0.035)
    base = _cylinder(Rb, hb, bevel=0.008)
    ra = rng.uniform(0.008, 0.012)
    p0 = np.array([-0.3 * Rb, 0.0, hb - 0.005])
    p1 = p0 + rng.uniform(0.25, 0.35) * np.array([-math.sin(0.25), 0, math.cos(0.25)])
    ang = math.radians(rng.uniform(20, 45))
    p2 = p1 + rng.uniform(0.22, 0.32) * np.array([math.cos(ang), 0, math.sin(ang)])
    arm = (_rod(p0, p1, ra), _rod(p1, p2, ra), _sphere(1.8 * ra, n_seg=16, n_rings=8).moved(t=p1))
    hs = rng.uniform(0.08, 0.12)
    shade = _shade(rng.uniform(0.02, 0.03), rng.uniform(0.06, 0.08), hs, 0.004)
    aim = np.array([math.sin(math.radians(35)), 0, -math.cos(math.radians(35))])  # opening direction
    # The shade's opening faces −z; rotate −z to ``aim`` and hang its top on the arm's end.
    R = _rot_between((0, 0, -1), aim)
    sh = shade.moved(R, p2 - R @ np.array([0, 0, hs]))
    return _finish(
        kind="lamp",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[
            _Part("base", (base,), "checkerboard"),
            _Part("arm", arm, "stripes"),
            _Part("shade", (sh,), "blobs"),
        ],
    )


@_doc("laptop", ["base", "lid"])
def laptop(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """An open laptop: a keyboard base and a lid hinged at its back edge, screen facing +x."""
    rng = as_rng(rng)
    s = _resolve_size("laptop", size, rng)
    W = 1.0
    D = W * rng.uniform(0.62, 0.72)
    T = rng.uniform(0.018, 0.03)
    Tl = T * rng.uniform(0.5, 0.8)
    alpha = math.radians(rng.uniform(100, 125))  # opening angle between base and lid
    base = _box((D, W, T), (0, 0, T / 2), main="+z")
    # Closed, the lid would lie on the base with its screen (−z face) down; open it about the
    # hinge line (x = −D/2, z = T) by alpha: R_y(−alpha) turns +x towards +z.
    lid = _box((D, W, Tl), (D / 2, 0, Tl / 2), main="-z").moved(_rot("y", -alpha), (-D / 2, 0, T))
    return _finish(
        kind="laptop",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[_Part("base", (base,), "checkerboard"), _Part("lid", (lid,), "label")],
    )


@_doc("fan", ["base", "stand", "motor", "blades", "guard"])
def fan(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A pedestal fan blowing along +x: base, pole, motor housing, blades and a ring guard."""
    rng = as_rng(rng)
    s = _resolve_size("fan", size, rng)
    H = rng.uniform(0.6, 1.2)
    Rg = rng.uniform(0.18, 0.25)
    H = max(H, Rg + 0.15)
    base = _cylinder(rng.uniform(0.14, 0.2), 0.03, bevel=0.01)
    stand = _cylinder(0.015, H - 0.05).moved(t=(0, 0, 0.02))
    lm = rng.uniform(0.1, 0.16)
    motor = (
        _cylinder(0.06, lm, bevel=0.015).moved(_rot("y", math.pi / 2), (-lm + 0.04, 0, H)),
        _sphere(0.025, n_seg=16, n_rings=8).moved(t=(0.085, 0, H)),
    )
    n_blades = int(rng.integers(3, 6))
    blades = []
    for k in range(n_blades):
        a = 2 * math.pi * k / n_blades + rng.uniform(0, 0.3)
        blade = _box((0.008, 0.6 * Rg, 0.35 * Rg), (0, 0.55 * Rg, 0)).moved(_rot("y", 0.3))
        blades.append(blade.moved(_rot("x", a), (0.075, 0, H)))
    ring = _arc((0.09, 0, H), Rg, (0, 1, 0), (0, 0, 1), 0, 2 * math.pi, 57)[:-1]
    guard: list[_Piece] = [_tube(ring, 0.006, (1, 0, 0), closed=True, n_around=8)]
    for k in range(4):
        a = math.pi / 4 + k * math.pi / 2
        tip = np.array([0.09, Rg * math.cos(a), H + Rg * math.sin(a)])
        guard.append(_rod((0.09, 0, H), tip, 0.004, n_around=6))
    return _finish(
        kind="fan",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[
            _Part("base", (base,), "value_noise"),
            _Part("stand", (stand,), "stripes"),
            _Part("motor", motor, "label"),
            _Part("blades", tuple(blades), "blobs"),
            _Part("guard", tuple(guard), "checkerboard"),
        ],
    )


@_doc("person", ["legs", "torso", "arms", "head"])
def person(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A person-like figure facing +x: two legs, a torso, two arms (one raised forward), a head."""
    rng = as_rng(rng)
    s = _resolve_size("person", size, rng)
    H = 1.0
    hl = H * rng.uniform(0.44, 0.5)
    ht = H * rng.uniform(0.3, 0.34)
    rh = H * rng.uniform(0.055, 0.065)
    sw = H * rng.uniform(0.2, 0.25)  # shoulder width
    depth = sw * rng.uniform(0.45, 0.6)
    rl = sw * 0.14
    legs = tuple(
        _rod((0, y, 0), (0.02 * sgn, y, hl + 0.02), rl) for sgn, y in ((1, 0.25 * sw), (-1, -0.25 * sw))
    )
    torso = _extrude(_rounded_rect(depth, sw, 0.3 * depth), ht).moved(t=(0, 0, hl))
    neck_top = hl + ht
    head = _sphere(rh).scaled((0.9, 0.85, 1.0)).moved(t=(0.01, 0, neck_top + 0.02 + rh))
    ra = 0.11 * sw
    shoulder_l = np.array([0, sw / 2 + ra, neck_top - 0.03])
    shoulder_r = shoulder_l * [1, -1, 1]
    la = 0.38 * H
    left = _rod(
        shoulder_l, shoulder_l + la * np.array([0.05, 0.12, -1.0]) / np.linalg.norm([0.05, 0.12, -1]), ra
    )
    fwd = np.array(
        [math.cos(math.radians(rng.uniform(-10, 30))), -0.1, math.sin(math.radians(rng.uniform(-10, 30)))]
    )
    right = _rod(shoulder_r, shoulder_r + la * fwd / np.linalg.norm(fwd), ra)
    return _finish(
        kind="person",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[
            _Part("legs", legs, "stripes"),
            _Part("torso", (torso,), "blobs"),
            _Part("arms", (left, right), "checkerboard"),
            _Part("head", (head,), "value_noise"),
        ],
    )


@_doc("pencil_case", ["body"])
def pencil_case(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A pencil case: a prism along y whose cross-section is a rectangle with a rounded top."""
    rng = as_rng(rng)
    s = _resolve_size("pencil_case", size, rng)
    L = 1.0
    d = L * rng.uniform(0.2, 0.3)
    h = d * rng.uniform(0.25, 0.5)
    r = d / 2
    arc = _arc((0, h), r, (1, 0), (0, 1), 0, math.pi, 13)
    section = np.vstack([[[-d / 2, 0.0], [d / 2, 0.0]], arc])  # counter-clockwise in (x, z)
    # Extruded along +z with the section in the xy-plane, then stood up: rotating about x by
    # +90° maps y → z and z → −y, so the prism lies along −y; shift it back to be centred.
    body = _extrude(
        section, L, uv_side=(0.0, 0.0, 1.0, 0.7), uv_top=(0, 0.7, 0.5, 1), uv_bottom=(0.5, 0.7, 1, 1)
    )
    body = body.moved(_rot("x", math.pi / 2), (0, L / 2, 0))
    return _finish(
        kind="pencil_case",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[_Part("body", (body,), "label")],
    )


@_doc("mouse", ["body", "wheel"])
def mouse(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A computer mouse: a dome, higher at the back, long along x, and a scroll wheel at the front."""
    rng = as_rng(rng)
    s = _resolve_size("mouse", size, rng)
    L, W = 1.0, rng.uniform(0.5, 0.62)
    Hm = rng.uniform(0.3, 0.38)
    th = np.linspace(0, math.pi / 2, 9)
    mr, mz = np.concatenate([[0.0], np.cos(th)]), np.concatenate([[0.0], np.sin(th)])
    mr[-1] = 0.0  # the meridian (0, 0) → (1, 0) → quarter circle → (0, 1) ends on the axis
    dome = _revolve(mr, mz, n_seg=32)
    dome = dome.scaled((L / 2, W / 2, Hm))
    v = dome.vertices.copy()
    v[:, 0] -= 0.25 * L * v[:, 2] / Hm  # shear: the hump sits towards the back (−x)
    dome = _Piece(v, dome.triangles, dome.uvs)
    # Shell height at the wheel's x: on the sheared ellipse x = x0 − k t with z = Hm t and
    # (x0 / (L/2))² + t² = 1, i.e. a quadratic in t.  Sink the wheel's axle below it.
    xw, rw, k = 0.18, 0.05, 0.25 * L
    a, b, c = 4 * k**2 / L**2 + 1, 8 * xw * k / L**2, 4 * xw**2 / L**2 - 1
    t_top = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    wheel = _cylinder(rw, 0.03, n_seg=16).moved(_rot("x", math.pi / 2), (xw, 0.015, Hm * t_top - 0.4 * rw))
    return _finish(
        kind="mouse",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[_Part("body", (dome,), "value_noise"), _Part("wheel", (wheel,), "stripes")],
    )


@_doc("clock", ["body", "face", "stand"])
def clock(
    *, rng: RNGLike = None, size: float | None = None, textured: bool = True, name: str | None = None
) -> ObjectModel:
    """A round desk clock facing +x: a disc-shaped case, a dial on its front, a foot below."""
    rng = as_rng(rng)
    s = _resolve_size("clock", size, rng)
    R = 0.5
    depth = R * rng.uniform(0.2, 0.4)
    zc = R + rng.uniform(0.06, 0.12)
    case = _cylinder(R, depth, bevel=0.03).moved(_rot("y", math.pi / 2), (-depth / 2, 0, zc))
    # The dial: a thin 48-gon prism whose +z cap carries the whole clock_face tile, turned so
    # that +z faces +x with the dial's "12" up: R_y(π/2) maps z → x and x → −z, so first turn
    # the outline by −90° about z to bring the tile's up (+y) to … +z after the second turn.
    dial = _extrude(
        _ellipse(0.9 * R, 0.9 * R, 48),
        0.01,
        uv_top=(0, 0, 1, 1),
        uv_bottom=(0, 0, 0.1, 0.1),
        uv_side=(0, 0, 0.1, 0.1),
    )
    dial = dial.moved(_rot("z", math.pi / 2)).moved(_rot("y", math.pi / 2), (depth / 2 - 0.005, 0, zc))
    foot = _box((depth * 1.4, R * rng.uniform(0.8, 1.2), zc - R + 0.03), (0, 0, (zc - R + 0.03) / 2))
    return _finish(
        kind="clock",
        name=name,
        size=s,
        rng=rng,
        textured=textured,
        parts=[
            _Part("body", (case,), "stripes"),
            _Part("face", (dial,), "clock_face"),
            _Part("stand", (foot,), "blobs"),
        ],
    )


# ---------------------------------------------------------------------------------------- robots
_ROBOT_VARIANTS = 5


def _wheel(radius: float, width: float, centre: ArrayLike) -> _Piece:
    """A wheel with its axle along y, centred at ``centre``."""
    return _cylinder(radius, width, n_seg=20, bevel=0.2 * width).moved(
        _rot("x", -math.pi / 2), np.asarray(centre) - np.array([0, width / 2, 0])
    )


def _robot_parts(variant: int, rng: np.random.Generator) -> list[_Part]:
    """The five robot layouts (DESIGN §4.1: 5 models with asymmetric parts, 24 distinct aspects).

    Each has the camera head facing +x, and its mast, head and arm off the mid-plane on
    different sides, so that no yaw rotation or mirror maps the robot onto itself.
    """
    u = rng.uniform
    if variant == 0:  # rover: box base on 4 wheels, mast back-left, camera head, arm front-right
        L, W, Hb, rw = 1.0, u(0.6, 0.75), u(0.22, 0.3), u(0.13, 0.17)
        zb = rw * 0.8
        base = [_box((L, W, Hb), (0, 0, zb + Hb / 2))]
        wheels = [
            _wheel(rw, 0.1, (sx * 0.32 * L, sy * (W / 2 + 0.06), rw)) for sx in (-1, 1) for sy in (-1, 1)
        ]
        top = zb + Hb
        mx, my, mh = -0.3 * L, 0.22 * W, u(0.55, 0.8)
        mast = [_cylinder(0.04, mh).moved(t=(mx, my, top - 0.01))]
        head = [
            _box((0.18, 0.26, 0.12), (mx + 0.05, my, top + mh + 0.05)),
            _cylinder(0.04, 0.08, n_seg=16).moved(
                _rot("y", math.pi / 2), (mx + 0.13, my - 0.06, top + mh + 0.05)
            ),
        ]
        s0 = np.array([0.3 * L, -0.25 * W, top])
        s1 = s0 + _v(0.12, 0, u(0.25, 0.35))
        s2 = s1 + _v(u(0.2, 0.3), -0.05, -0.12)
        arm = [_rod(s0, s1, 0.03), _rod(s1, s2, 0.025), _box((0.05, 0.1, 0.04), s2 + _v(0.02, 0, 0))]
    elif (
        variant == 1
    ):  # turtle: round base, 2 drive wheels + caster, mast back-right, dome head, arm to the left
        Rb, Hb = 0.5, u(0.12, 0.18)
        base = [
            _cylinder(Rb, Hb, bevel=0.02).moved(t=(0, 0, 0.05)),
            _cylinder(Rb * 0.9, 0.03).moved(t=(0, 0, 0.05 + Hb + 0.12)),
        ]
        wheels = [_wheel(0.09, 0.05, (0, sy * (Rb - 0.04), 0.09)) for sy in (-1, 1)] + [
            _sphere(0.05, n_seg=12, n_rings=6).moved(t=(-0.35, 0, 0.05))
        ]
        posts = [
            _cylinder(0.015, 0.13).moved(t=(0.3 * math.cos(a), 0.3 * math.sin(a), 0.05 + Hb - 0.005))
            for a in (0.8, 2.4, 3.9, 5.5)
        ]
        base += posts
        top = 0.05 + Hb + 0.15
        mx, my, mh = -0.2, -0.18, u(0.5, 0.75)
        mast = [_box((0.08, 0.08, mh), (mx, my, top + mh / 2 - 0.005))]
        head = [
            _sphere(0.12, n_seg=24, n_rings=10).moved(t=(mx, my, top + mh + 0.06)),
            _box((0.1, 0.18, 0.06), (mx + 0.11, my + 0.05, top + mh + 0.04)),
        ]
        a0 = np.array([mx + 0.04, my + 0.04, top + 0.55 * mh])
        a1 = a0 + _v(u(0.35, 0.45), u(0.25, 0.35), 0.05)
        arm = [_rod(a0, a1, 0.025), _sphere(0.04, n_seg=12, n_rings=6).moved(t=a1)]
    elif (
        variant == 2
    ):  # tracked: tracks along the sides, tall mast front-left, lidar head, 3-segment arm back-right
        L, W, Hb = 1.0, u(0.55, 0.7), u(0.15, 0.22)
        th = 0.16
        base = [_box((L * 0.85, W, Hb), (0, 0, th * 0.6 + Hb / 2))]
        wheels = [_box((L, 0.14, th), (0, sy * (W / 2 + 0.07), th / 2)) for sy in (-1, 1)]
        top = th * 0.6 + Hb
        mx, my, mh = 0.28, 0.18 * W, u(0.7, 1.0)
        mast = [_box((0.09, 0.09, mh), (mx, my, top + mh / 2 - 0.005))]
        head = [
            _cylinder(0.08, 0.1, n_seg=24).moved(t=(mx, my, top + mh - 0.01)),
            _box((0.12, 0.1, 0.07), (mx + 0.06, my - 0.1, top + mh + 0.12)),
        ]
        b0 = np.array([-0.3, -0.22 * W, top])
        b1 = b0 + _v(0, 0, u(0.3, 0.4))
        b2 = b1 + _v(u(-0.3, -0.2), 0, 0.15)
        b3 = b2 + _v(0.05, 0, -0.2)
        arm = [_rod(b0, b1, 0.035), _rod(b1, b2, 0.03), _rod(b2, b3, 0.025), _box((0.05, 0.09, 0.05), b3)]
    elif (
        variant == 3
    ):  # arrow: pointed pentagonal base on 3 wheels, mast front-right, ball head, L-arm back-left
        L, W, Hb = 1.0, u(0.6, 0.75), u(0.16, 0.22)
        poly = np.array(
            [[0.5 * L, 0.0], [0.1 * L, W / 2], [-0.5 * L, 0.42 * W], [-0.5 * L, -0.42 * W], [0.1 * L, -W / 2]]
        )
        base = [_extrude(poly, Hb).moved(t=(0, 0, 0.1))]
        wheels = [_wheel(0.1, 0.07, (-0.3, sy * (0.42 * W + 0.04), 0.1)) for sy in (-1, 1)] + [
            _sphere(0.06, n_seg=12, n_rings=6).moved(t=(0.3, 0, 0.06))
        ]
        top = 0.1 + Hb
        mx, my, mh = 0.12, -0.18 * W, u(0.45, 0.7)
        mast = [_cylinder(0.035, mh).moved(t=(mx, my, top - 0.005))]
        head = [
            _sphere(0.1, n_seg=24, n_rings=10).moved(t=(mx, my, top + mh + 0.07)),
            _cylinder(0.03, 0.07, n_seg=12).moved(_rot("y", math.pi / 2), (mx + 0.07, my, top + mh + 0.09)),
        ]
        c0 = np.array([-0.3, 0.2 * W, top])
        c1 = c0 + _v(0, 0, u(0.35, 0.5))
        c2 = c1 + _v(-0.25, 0.1, 0)
        arm = [_rod(c0, c1, 0.03), _rod(c1, c2, 0.025), _sphere(0.04, n_seg=12, n_rings=6).moved(t=c2)]
    else:  # forklift: long base, 4 small wheels, lift frame with forks at the front-left, cabin back-right
        L, W, Hb = 1.0, u(0.5, 0.6), u(0.12, 0.18)
        rw = 0.08
        base = [_box((L, W, Hb), (0, 0, 0.09 + Hb / 2))]
        wheels = [
            _wheel(rw, 0.06, (sx * 0.35 * L, sy * (W / 2 + 0.035), rw)) for sx in (-1, 1) for sy in (-1, 1)
        ]
        top = 0.09 + Hb
        mh = u(0.5, 0.7)
        mast = [_box((0.05, 0.05, mh), (0.47 * L, y, 0.09 + mh / 2)) for y in (0.05, 0.3 * W)]
        mast.append(_box((0.05, 0.3 * W + 0.05, 0.05), (0.47 * L, 0.15 * W + 0.025, 0.09 + mh)))
        fz = u(0.15, 0.35)
        arm = [_box((0.04, 0.3 * W, 0.15), (0.52 * L, 0.15 * W + 0.025, fz))] + [
            _box((0.3, 0.04, 0.02), (0.52 * L + 0.15, y, fz - 0.065)) for y in (0.07, 0.28 * W)
        ]
        cab_h = u(0.3, 0.45)
        head = [
            _box((0.35, 0.3, cab_h), (-0.2, -0.1, top + cab_h / 2 - 0.005)),
            _cylinder(0.04, 0.09, n_seg=16).moved(t=(-0.1, -0.15, top + cab_h - 0.01)),
        ]
    return [
        _Part("base", tuple(base), "value_noise"),
        _Part("wheels", tuple(wheels), "checkerboard"),
        _Part("mast", tuple(mast), "stripes"),
        _Part("head", tuple(head), "label"),
        _Part("arm", tuple(arm), "blobs"),
    ]


def robot(
    *,
    rng: RNGLike = None,
    size: float | None = None,
    textured: bool = True,
    name: str | None = None,
    variant: int | None = None,
) -> ObjectModel:
    """A mobile robot of asymmetric parts, one of five layouts (the models of DESIGN §4.1).

    Variants: 0 rover (box base on four wheels, mast at the back left, arm at the front
    right), 1 turtle (round two-deck base, dome head, arm reaching left), 2 tracked (tall mast
    at the front left, three-segment arm at the back right), 3 arrow (pointed pentagonal base,
    ball head, L-shaped arm at the back left), 4 forklift (lift frame and forks at the front
    left, cabin at the back right).  The camera head faces +x.  No rotation about z, and no
    mirror, maps any of them onto itself, so their 24 yaw aspects all differ.

    Parameters
    ----------
    rng : numpy.random.Generator or int or None
        Random source for proportions, textures and, when None, the size and variant.
    size : float, optional
        Largest side of the bounding box, metres, within 0.2..1.5 m; default random in it.
    textured : bool, default True
        Random procedural textures, or one uniform colour per part.
    name : str, optional
        Model name; default ``"robot"``.
    variant : int, optional
        Layout 0..4; default random.

    Returns
    -------
    ObjectModel
        Parts "base", "wheels", "mast", "head", "arm".

    Raises
    ------
    InputError
        If ``size`` is outside the range or ``variant`` is not 0..4.
    """
    rng = as_rng(rng)
    s = _resolve_size("robot", size, rng)
    if variant is None:
        variant = int(rng.integers(0, _ROBOT_VARIANTS))
    if not isinstance(variant, int | np.integer) or not 0 <= variant < _ROBOT_VARIANTS:
        raise InputError(f"robot variant must be an int 0..{_ROBOT_VARIANTS - 1}; got {variant!r}")
    return _finish(
        kind="robot", name=name, parts=_robot_parts(int(variant), rng), size=s, rng=rng, textured=textured
    )


# ======================================================================================== registry
@dataclass(frozen=True, slots=True)
class KindSpec:
    """An object kind of the procedural library.

    Attributes
    ----------
    name : str
        The kind (``ObjectModel.kind`` of what it builds).
    size_range : (float, float)
        Minimum and maximum main dimension (largest bounding-box side), metres.
    part_names : tuple of str
        The labelled parts every object of this kind has, in mesh order.
    builder : callable
        ``builder(*, rng, size, textured, name) -> ObjectModel`` (robots also take ``variant``).
    n_variants : int
        Number of distinct layouts (``variant`` 0..n_variants−1); 1 for kinds without variants.
    """

    name: str
    size_range: tuple[float, float]
    part_names: tuple[str, ...]
    builder: Callable[..., ObjectModel]
    n_variants: int = 1


_PARTS: dict[str, tuple[str, ...]] = {
    "box": ("body",),
    "can": ("body",),
    "bottle": ("body", "neck", "cap"),
    "mug": ("body", "handle"),
    "bowl": ("body",),
    "cup": ("body",),
    "robot": ("base", "wheels", "mast", "head", "arm"),
    "chair": ("seat", "back", "legs"),
    "table": ("top", "legs"),
    "monitor": ("screen", "stand", "base"),
    "lamp": ("base", "arm", "shade"),
    "laptop": ("base", "lid"),
    "bin": ("body", "rim"),
    "fan": ("base", "stand", "motor", "blades", "guard"),
    "person": ("legs", "torso", "arms", "head"),
    "pencil_case": ("body",),
    "mouse": ("body", "wheel"),
    "clock": ("body", "face", "stand"),
}

_BUILDERS: dict[str, Callable[..., ObjectModel]] = {
    "box": box,
    "can": can,
    "bottle": bottle,
    "mug": mug,
    "bowl": bowl,
    "cup": cup,
    "robot": robot,
    "chair": chair,
    "table": table,
    "monitor": monitor,
    "lamp": lamp,
    "laptop": laptop,
    "bin": waste_bin,
    "fan": fan,
    "person": person,
    "pencil_case": pencil_case,
    "mouse": mouse,
    "clock": clock,
}

OBJECT_KINDS: Mapping[str, KindSpec] = MappingProxyType(
    {
        k: KindSpec(
            name=k,
            size_range=_SIZE_RANGES[k],
            part_names=_PARTS[k],
            builder=_BUILDERS[k],
            n_variants=_ROBOT_VARIANTS if k == "robot" else 1,
        )
        for k in _BUILDERS
    }
)
"""Every procedural object kind by name (read-only)."""


def make_object(
    kind: str,
    *,
    name: str | None = None,
    rng: RNGLike = None,
    size: float | None = None,
    textured: bool = True,
    variant: int | None = None,
) -> ObjectModel:
    """Build one object of a kind from :data:`OBJECT_KINDS`.

    Parameters
    ----------
    kind : str
        A key of :data:`OBJECT_KINDS`.
    name : str, optional
        Model name; default the kind.
    rng : numpy.random.Generator or int or None
        Random source; the same seed gives identical arrays.
    size : float, optional
        Main dimension (largest bounding-box side), metres, within the kind's ``size_range``;
        default random in it.
    textured : bool, default True
        Procedural textures, or uniform part colours with the geometric symmetries listed.
    variant : int, optional
        Layout, 0..``n_variants − 1`` of the kind; default random (robots) or 0.

    Returns
    -------
    ObjectModel

    Raises
    ------
    InputError
        For an unknown kind (the message lists the kinds), a size outside the kind's range,
        or a variant the kind does not have.
    """
    spec = OBJECT_KINDS.get(kind) if isinstance(kind, str) else None
    if spec is None:
        raise InputError(f"unknown object kind {kind!r}; choose one of {sorted(OBJECT_KINDS)}")
    if spec.n_variants > 1:
        return spec.builder(rng=rng, size=size, textured=textured, name=name, variant=variant)
    if variant not in (None, 0):
        raise InputError(f"object kind {kind!r} has no variants (only 0); got variant={variant!r}")
    return spec.builder(rng=rng, size=size, textured=textured, name=name)


def make_library(
    kinds: Iterable[str], *, rng: RNGLike = None, textured: bool = True
) -> tuple[ObjectModel, ...]:
    """Build several objects with unique names and BOP object ids.

    The i-th object (0-based) is named ``f"{kind}_{n:02d}"``, where n counts earlier objects of
    the same kind, and gets ``obj_id = i + 1``.  Repeated kinds cycle through the kind's
    variants, so ``make_library(["robot"] * 5, rng=0)`` gives the five different robots.

    Parameters
    ----------
    kinds : iterable of str
        Kinds from :data:`OBJECT_KINDS`, repeats allowed.
    rng : numpy.random.Generator or int or None
        Random source; each object draws from its own child generator, so the library is
        reproducible from one seed.
    textured : bool, default True
        Passed to every builder.

    Returns
    -------
    tuple of ObjectModel

    Raises
    ------
    InputError
        For an unknown kind, or if ``kinds`` is a single string (pass a list).
    """
    if isinstance(kinds, str):
        raise InputError(f"kinds must be a list of kind names, not one string; got {kinds!r}")
    kinds = list(kinds)
    for k in kinds:
        if k not in OBJECT_KINDS:
            raise InputError(f"unknown object kind {k!r}; choose one of {sorted(OBJECT_KINDS)}")
    gen = as_rng(rng)
    children = gen.spawn(len(kinds)) if kinds else []
    count: dict[str, int] = {}
    out = []
    for i, (k, child) in enumerate(zip(kinds, children, strict=True)):
        n = count.get(k, 0)
        count[k] = n + 1
        spec = OBJECT_KINDS[k]
        model = make_object(
            k,
            name=f"{k}_{n:02d}",
            rng=child,
            textured=textured,
            variant=n % spec.n_variants if spec.n_variants > 1 else None,
        )
        out.append(dataclasses.replace(model, obj_id=i + 1))
    return tuple(out)


# ==================================================================================== user meshes
def _companion_files(path: Path) -> list[str]:
    """Texture files a mesh file names and that exist (OBJ: its .mtl and map_Kd; PLY: TextureFile)."""
    out: list[str] = []
    try:
        head = path.read_bytes()[:1_000_000].decode("utf-8", errors="replace")
    except OSError:
        return out
    if path.suffix.lower() == ".obj":
        for m in re.finditer(r"^\s*mtllib\s+(.+?)\s*$", head, flags=re.MULTILINE):
            for mtl in material_libraries(m.group(1), path.parent):
                if not mtl.is_file() or str(mtl) in out:
                    continue
                out.append(str(mtl))
                text = mtl.read_text(encoding="utf-8", errors="replace")
                for t in re.finditer(r"^\s*map_Kd\s+(.+?)\s*$", text, flags=re.MULTILINE):
                    tex = texture_file(t.group(1), mtl.parent)
                    if tex.is_file() and str(tex) not in out:
                        out.append(str(tex))
    elif path.suffix.lower() == ".ply":
        end = head.find("end_header")
        for t in re.finditer(r"^comment\s+TextureFile\s+(.+?)\s*$", head[: max(end, 0)], flags=re.MULTILINE):
            tex = path.parent / t.group(1)
            if tex.is_file():
                out.append(str(tex))
    return out


def import_mesh(
    path: str | Path,
    *,
    name: str | None = None,
    kind: str = "imported",
    recentre: bool = True,
    colour: ArrayLike = (0.7, 0.7, 0.7),
    units: str = "m",
) -> ObjectModel:
    """Read a PLY or OBJ mesh (via :func:`mvrec.data.meshes.read_mesh`) as an object model.

    Parameters
    ----------
    path : str or Path
        The mesh file, in ``units``.
    name : str, optional
        Model name; default the file's stem (or its folder's name when the stem is generic
        like ``textured`` or ``model``), with spaces replaced by ``_``.
    kind : str, default "imported"
        ``ObjectModel.kind``.
    recentre : bool, default True
        Translate (never rotate or scale) the mesh so its origin is the centre of its
        bounding box's footprint at the lowest z — the library's object frame, which assumes
        the file's z axis points up.  With False the file's frame is kept.
    colour : (3,) array-like in [0, 1], default light grey
        Vertex colour given to a mesh that has neither texture nor vertex colours (the
        renderer uses vertex colours when there is no texture).
    units : {"m", "mm"}, default "m"
        Units of the file's coordinates (BOP models are in millimetres); the model is in
        metres.  A model larger than 10 m across read as metres, or smaller than 5 mm read as
        millimetres, is refused (:func:`mvrec.data.model.check_model_size`): its units were wrong.

    Returns
    -------
    ObjectModel
        ``source_files`` holds the mesh file, then the material and texture files it names that
        exist, so :meth:`ObjectModel.content_hash` changes when any of them does.

    Raises
    ------
    InputError
        If the file is missing, unreadable or not a mesh (from the reader), ``colour`` is
        not an RGB triple in [0, 1], ``units`` is not "m" or "mm", or the model's size says the
        units are wrong.
    """
    from mvrec.data.meshes import read_mesh

    if units not in ("m", "mm"):
        raise InputError(f"units must be 'm' or 'mm'; got {units!r}", source="units")
    p = Path(path)
    mesh = read_mesh(p)
    if mesh.n_triangles == 0:
        raise InputError("the file has no triangles; import_mesh needs a triangle mesh", source=str(p))
    if units == "mm":
        mesh = dataclasses.replace(mesh, vertices=mesh.vertices * 1e-3)
    check_model_size(
        mesh.vertices,
        units,
        source=str(p),
        what="mesh",
        mm_hint="pass units='mm' (as for BOP models)",
        m_hint="leave units at 'm'",
    )
    col = np.asarray(colour, dtype=np.float64)
    if col.shape != (3,) or not np.all(np.isfinite(col)) or col.min() < 0 or col.max() > 1:
        raise InputError(f"colour must be an RGB triple in [0, 1]; got {colour!r}")
    if mesh.texture is None and mesh.vertex_colors is None:
        mesh = TriangleMesh(
            vertices=mesh.vertices,
            triangles=mesh.triangles,
            vertex_colors=np.broadcast_to(col, (mesh.n_vertices, 3)),
            triangle_parts=mesh.triangle_parts,
            part_names=mesh.part_names,
        )
    if recentre:
        lo, hi = mesh.bounds
        T = np.eye(4)
        T[:3, 3] = -np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
        mesh = mesh.transformed(T)
    if name is None:
        stem = p.stem
        if stem.lower().split("_")[0] in {"textured", "model", "mesh", "object", "untitled"}:
            stem = p.parent.name or stem
        name = re.sub(r"\s+", "_", stem) or "imported"
    return ObjectModel(name=name, mesh=mesh, kind=kind, source_files=(str(p), *_companion_files(p)))
