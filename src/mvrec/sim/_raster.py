"""Scanline rasterisation of triangles in numpy, exact away from edges, for the renderer.

The renderer (:mod:`mvrec.sim.render`) needs the first surface hit by the ray through every
pixel centre.  Casting all of them through Open3D's Embree binding costs 100–350 ns per ray
(measured on a 2-core Xeon VM, 640×480, ~8 k triangles), most of a frame's budget.  This module
answers the same question for most pixels with array arithmetic and says which pixels it
cannot answer for certain, so that only those rays are cast.

For a triangle with camera-frame vertices a, b, c, Möller–Trumbore's quantities for the ray
``t·d``, ``d = ((u − cx)/fx, (v − cy)/fy, 1)`` through pixel (u, v), are affine in (u, v):
with e1 = b − a, e2 = c − a, s = −a,

* ``D(d) = d·(e2 × e1)`` (the determinant),
* ``P(d) = d·(e2 × s)`` and ``Q(d) = d·(s × e1)``, so that the barycentric weights of b and c
  are ``w1 = P/D`` and ``w2 = Q/D``,
* ``t = K / D`` with the constant ``K = e2·(s × e1)``: the depth along the optical axis.

The ray hits the triangle iff σP ≥ 0, σQ ≥ 0, σ(D − P − Q) ≥ 0 and σD > 0, σ = sign(K): four
half-planes of the image (the last is implied by the others when the triangle lies in front
of the camera), so each image row meets the hit region in one interval of columns, computed
per (triangle, row) pair without projecting or clipping the triangle.  Each half-plane is
scaled to pixel distance; pixel centres at least ``delta`` pixels inside all of them are
*fragments* (hit for certain), those within ``delta`` of an edge form the triangle's *band*,
left to the ray caster.  With ``delta`` = 0.01 px the band is about 2 % of a triangle's
outline, while this double-precision test and Embree's single-precision one disagree by less
than 10⁻³ px in scenes of a few metres.  The nearest fragment per pixel is found with one
``np.minimum.at`` over 64-bit keys (float32 depth bits above the triangle index).

Triangles the caller marks as ``skip`` produce nothing (the renderer skips back faces of
closed meshes, which are never a first hit from outside).

Written by hand: no maintained library rasterises into a numpy z-buffer with exactness bands.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvrec.geometry import CameraIntrinsics

__all__ = ["DELTA_PX", "NO_FRAGMENT", "Fragments", "rasterize"]

NO_FRAGMENT = np.uint64(0xFFFFFFFFFFFFFFFF)
"""Z-buffer value of a pixel that no fragment covers."""

DELTA_PX = 0.01
"""Default half-width of the band around each edge, in pixels."""

_F64 = NDArray[np.float64]
_I64 = NDArray[np.int64]


@dataclass(frozen=True, slots=True, eq=False)
class Fragments:
    """Rasterised triangles of one frame.

    Attributes
    ----------
    zbuf : (H·W,) uint64
        Per pixel (row-major), ``(depth float32 bits << 32) | triangle`` of the nearest
        fragment; :data:`NO_FRAGMENT` where there is none.
    pixels : (N,) intp
        Pixel indices of all fragments, grouped by triangle in ascending order.
    offsets : (T + 1,) int64
        Fragments of triangle i are ``pixels[offsets[i]:offsets[i + 1]]``.
    band_pixels : (M,) intp
        Pixel indices within ``delta`` of an edge of some triangle (with repeats), grouped
        by triangle like ``pixels``.
    band_offsets : (T + 1,) int64
        Band pixels of triangle i are ``band_pixels[band_offsets[i]:band_offsets[i + 1]]``.
    bary : (3, 3, T) float32
        Per triangle the coefficients of P, Q, D (first axis) on the camera-frame ray
        direction (x, y, 1) (second axis), scaled by 1/|K|: ``w1 = P/D``, ``w2 = Q/D``.
    """

    zbuf: NDArray[np.uint64]
    pixels: NDArray[np.intp]
    offsets: _I64
    band_pixels: NDArray[np.intp]
    band_offsets: _I64
    bary: NDArray[np.float32]


def _spans_to_pixels(start: _I64, lengths: _I64) -> NDArray[np.intp]:
    """Flat indices of the spans ``start[i] .. start[i] + lengths[i] - 1``, in order."""
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.intp)
    before = np.cumsum(lengths)
    before -= lengths
    out = np.repeat(start - before, lengths)
    out += np.arange(total, dtype=np.intp)
    return out


def _offsets(first_pair: NDArray[np.intp], lengths: _I64) -> _I64:
    """Per triangle the start of its items, from the pairs' lengths (pairs sorted by triangle).

    ``first_pair`` (T + 1,) holds the index of each triangle's first pair (``searchsorted``).
    """
    ends = np.zeros(len(lengths) + 1, dtype=np.int64)
    np.cumsum(lengths, out=ends[1:])
    return ends[first_pair]


def _merge_sorted(
    front: tuple[NDArray[np.int64], ...], straddle: tuple[NDArray[np.int64], ...]
) -> tuple[NDArray[np.int64], ...]:
    """Merge two sets of equally long pair arrays, each sorted by its first array (triangle).

    The second set comes in a few blocks of consecutive triangles, each inserted at one
    place: joining slices is a plain copy, where ``np.insert`` scatters through a mask.
    """
    if len(straddle[0]) == 0:
        return front
    at = np.searchsorted(front[0], straddle[0], side="right")
    cuts = np.flatnonzero(np.diff(at)) + 1
    if len(cuts) > 64:
        return tuple(np.insert(a, at, b) for a, b in zip(front, straddle, strict=True))
    b0 = np.concatenate([[0], cuts])
    b1 = np.concatenate([cuts, [len(at)]])
    out = []
    for a, b in zip(front, straddle, strict=True):
        pieces, prev = [], 0
        for s0, s1 in zip(b0.tolist(), b1.tolist(), strict=True):
            pos = int(at[s0])
            pieces += [a[prev:pos], b[s0:s1]]
            prev = pos
        pieces.append(a[prev:])
        out.append(np.concatenate(pieces))
    return tuple(out)


def _slot_table(
    A: _F64, B: _F64, C: _F64, width: int, delta: float, slots: int
) -> tuple[_F64, _F64, NDArray[np.bool_]]:
    """Half-planes A·u + B·v + C ≥ ±delta·|(A, B)| of some triangles as column bounds per row.

    ``A``, ``B``, ``C`` are (H, n).  Returns ``table`` (6·slots + 2, n): for ``slots`` lower
    and ``slots`` upper bounds the rows (p, q, r) with the bound ``u ≥ p·v + q ± r`` (inner
    margin +r for lower bounds, −r for upper ones), then the rows of certain rows
    ``[v_in0, v_in1]``; ``outer_rows`` (2, n) the rows that may be hit ``[v_out0, v_out1]``
    (float, unclipped); and ``bad`` (n,) for triangles with more bounds of one kind than
    ``slots`` (numerically degenerate: the caller leaves them to the ray caster).

    Half-planes whose boundary is within delta/4 of horizontal across the image are row
    conditions; the rest bound the columns with a well-conditioned slope p = −B/A.
    """
    norm = np.hypot(A, B)
    span_u = float(max(width - 1, 1))
    horiz = np.abs(A) * span_u <= 0.25 * delta * norm
    lower = ~horiz & (A > 0)
    upper = ~horiz & (A < 0)
    n = A.shape[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_a = np.where(horiz, 0.0, 1.0 / np.where(horiz, 1.0, A))
        p = -B * inv_a
        q = -C * inv_a
        r = delta * norm * np.abs(inv_a)
    table = np.empty((6 * slots + 2, n))
    bad = (lower.sum(axis=0) > slots) | (upper.sum(axis=0) > slots)
    for kind, mask, fill in ((0, lower, -np.inf), (1, upper, np.inf)):
        # Bounds of this kind in their order go to the first slots; the rest are inert.
        base = 3 * slots * kind
        table[base : base + slots] = 0.0
        table[base + slots : base + 2 * slots] = fill
        table[base + 2 * slots : base + 3 * slots] = 0.0
        count = np.zeros(n, dtype=np.int8)  # bounds of this kind among the planes so far
        for j in range(A.shape[0]):  # 3 or 4 planes: row-wise masked copies beat 2-D scatters
            for s in range(min(slots, j + 1)):  # plane j is at most the (j + 1)-th bound
                put = mask[j] & (count == s)
                np.copyto(table[base + s], p[j], where=put)
                np.copyto(table[base + slots + s], q[j], where=put)
                np.copyto(table[base + 2 * slots + s], r[j], where=put)
            count += mask[j]
    # Row conditions of (near-)horizontal half-planes: inner = for every column in the
    # image, outer = for some column.  Only triangles with such a plane have any (the
    # others get all rows), so only those are computed.
    table[-2], table[-1] = -np.inf, np.inf
    outer = np.empty((2, n))
    outer[0], outer[1] = -np.inf, np.inf
    has_h = np.flatnonzero(horiz.any(axis=0))
    if len(has_h):
        Ah, Bh, Ch, nh = (a[:, has_h] for a in (A, B, C, norm))
        hh = horiz[:, has_h]
        span = Ah * span_u
        rows = []
        for m, extreme in ((delta, np.minimum), (-delta, np.maximum)):
            thr = m * nh - Ch - extreme(span, 0.0)  # need B·v ≥ thr
            with np.errstate(divide="ignore", invalid="ignore"):
                v_b = thr / Bh
            const_ok = thr <= 0
            lo = np.where(hh & (Bh > 0), v_b, np.where(hh & (Bh == 0) & ~const_ok, np.inf, -np.inf))
            hi = np.where(hh & (Bh < 0), v_b, np.where(hh & (Bh == 0) & ~const_ok, -np.inf, np.inf))
            rows.append((lo.max(axis=0), hi.min(axis=0)))
        (table[-2, has_h], table[-1, has_h]), (outer[0, has_h], outer[1, has_h]) = rows
    return table, outer, bad


def _pair_spans(
    table: _F64, row: _F64, slots: int, width: int, *, has_rows: bool = True
) -> tuple[_I64, _I64, _I64, _I64]:
    """Inner and outer column intervals (inclusive, clipped to the image) of (triangle, row) pairs.

    ``table`` is the per-pair expansion of :func:`_slot_table`'s table; with ``has_rows``
    False its last two rows (the certain rows) are taken to be (−∞, ∞) and not read.
    """
    up = 3 * slots  # first row of the upper-bound block

    def bound(base: int, s: int) -> _F64:
        x = table[base + s] * row
        x += table[base + slots + s]
        return x

    x_lo, r_lo = bound(0, 0), table[2 * slots]
    x_hi, r_hi = bound(up, 0), table[up + 2 * slots]
    lo_in, lo_out = x_lo + r_lo, x_lo - r_lo
    hi_in, hi_out = x_hi - r_hi, x_hi + r_hi
    for s in range(1, slots):
        x_lo, r_lo = bound(0, s), table[2 * slots + s]
        x_hi, r_hi = bound(up, s), table[up + 2 * slots + s]
        np.maximum(lo_in, x_lo + r_lo, out=lo_in)
        np.maximum(lo_out, x_lo - r_lo, out=lo_out)
        np.minimum(hi_in, x_hi - r_hi, out=hi_in)
        np.minimum(hi_out, x_hi + r_hi, out=hi_out)
    out = []
    for lo, hi in ((lo_in, hi_in), (lo_out, hi_out)):
        np.clip(lo, 0, width, out=lo)
        np.clip(hi, -1, width - 1, out=hi)
        out.append(np.ceil(lo, out=lo).astype(np.int64))
        out.append(np.floor(hi, out=hi).astype(np.int64))
    ci0, ci1, co0, co1 = out
    if has_rows:  # some triangle has a (near-)horizontal edge
        ci1[(row < table[-2]) | (row > table[-1])] = -1
    return ci0, ci1, co0, co1


def rasterize(
    vertices_cam: _F64,
    triangles: NDArray[np.intp],
    intrinsics: CameraIntrinsics,
    *,
    skip: NDArray[np.bool_] | None = None,
    delta: float = DELTA_PX,
) -> Fragments:
    """Fragments, nearest-fragment z-buffer and edge bands of triangles seen by a pinhole camera.

    Parameters
    ----------
    vertices_cam : (V, 3) float64
        Vertices in the camera frame (x right, y down, z forward), metres.
    triangles : (T, 3) intp
        Vertex indices.  Degenerate triangles and triangles whose plane contains the camera
        centre produce nothing (no ray hits them).
    intrinsics : CameraIntrinsics
        Pixel centres at integer (u, v).
    skip : (T,) bool, optional
        Triangles to leave out.
    delta : float, default 0.01
        Half-width of the edge band, pixels.

    Returns
    -------
    Fragments
        A pixel whose ray hits a triangle that is not skipped is covered by a fragment of it
        or in its band; a pixel in no band has as first hit (among those triangles) the one
        of its ``zbuf`` entry, none if :data:`NO_FRAGMENT`, up to depth ties.
    """
    h, w = intrinsics.shape
    n_tri = len(triangles)
    X, Y, Z = (np.ascontiguousarray(vertices_cam[:, i]) for i in range(3))
    i0, i1, i2 = (np.ascontiguousarray(triangles[:, i]) for i in range(3))
    ax, ay, az = X[i0], Y[i0], Z[i0]
    bx, by, bz = X[i1], Y[i1], Z[i1]
    cx_, cy_, cz_ = X[i2], Y[i2], Z[i2]
    e1x, e1y, e1z = bx - ax, by - ay, bz - az
    e2x, e2y, e2z = cx_ - ax, cy_ - ay, cz_ - az
    # g_d = e2 × e1, g_p = e2 × s, g_q = s × e1 with s = −a
    gd = (e2y * e1z - e2z * e1y, e2z * e1x - e2x * e1z, e2x * e1y - e2y * e1x)
    gp = (e2z * ay - e2y * az, e2x * az - e2z * ax, e2y * ax - e2x * ay)
    gq = (e1y * az - e1z * ay, e1z * ax - e1x * az, e1x * ay - e1y * ax)
    k = e2x * gq[0] + e2y * gq[1] + e2z * gq[2]  # t·D, constant per triangle
    with np.errstate(divide="ignore"):
        scale = np.where(k != 0, 1.0 / np.abs(k), 0.0)
    bary = np.empty((3, 3, n_tri), dtype=np.float32)
    for f, gv in enumerate((gp, gq, gd)):
        for c in range(3):
            np.multiply(gv[c], scale, out=bary[f, c], casting="unsafe")
    sigma = np.sign(k)

    zmin = np.minimum(np.minimum(az, bz), cz_)
    zmax = np.maximum(np.maximum(az, bz), cz_)
    front = zmin > 0
    active = (k != 0) & (zmax > 0)
    if skip is not None:
        active &= ~skip
    fx, fy, ccx, ccy = intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy
    with np.errstate(divide="ignore", invalid="ignore"):
        zs = [np.where(front, zz, 1.0) for zz in (az, bz, cz_)]
        us = [fx * xx / zz + ccx for xx, zz in zip((ax, bx, cx_), zs, strict=True)]
        vs = [fy * yy / zz + ccy for yy, zz in zip((ay, by, cy_), zs, strict=True)]
    umin = np.minimum(np.minimum(us[0], us[1]), us[2])
    umax = np.maximum(np.maximum(us[0], us[1]), us[2])
    vmin = np.minimum(np.minimum(vs[0], vs[1]), vs[2])
    vmax = np.maximum(np.maximum(vs[0], vs[1]), vs[2])
    active &= ~(front & ((umax < -delta) | (umin > w - 1 + delta) | (vmax < -delta) | (vmin > h - 1 + delta)))

    # Half-planes σP, σQ, σ(D − P − Q), σD as A·u + B·v + C in pixel coordinates.
    def plane(g: tuple[_F64, _F64, _F64], ids: NDArray[np.intp]) -> tuple[_F64, _F64, _F64]:
        s_ = sigma[ids]
        gx, gy, gz = g[0][ids] * s_, g[1][ids] * s_, g[2][ids] * s_
        return gx / fx, gy / fy, gz - gx * (ccx / fx) - gy * (ccy / fy)

    gr = (gd[0] - gp[0] - gq[0], gd[1] - gp[1] - gq[1], gd[2] - gp[2] - gq[2])
    groups = []
    for is_front, slots in ((True, 2), (False, 4)):
        ids = np.flatnonzero(active & (front if is_front else ~front))
        if len(ids) == 0:
            continue
        planes = [plane(g, ids) for g in ((gp, gq, gr) if is_front else (gp, gq, gr, gd))]
        A, B, C = (np.stack([pl[i] for pl in planes]) for i in range(3))
        table, outer, bad = _slot_table(A, B, C, w, delta, slots)
        if is_front:
            r0 = np.maximum(np.ceil(np.maximum(vmin[ids] - delta, outer[0])), 0)
            r1 = np.minimum(np.floor(np.minimum(vmax[ids] + delta, outer[1])), h - 1)
        else:
            r0 = np.maximum(np.ceil(np.clip(outer[0], -1, h)), 0)
            r1 = np.minimum(np.floor(np.clip(outer[1], -1, h)), h - 1)
        if np.any(bad):  # leave the whole row range to the ray caster
            table[:, bad] = 0.0
            table[slots : 2 * slots, bad] = -np.inf
            table[3 * slots + slots : 3 * slots + 2 * slots, bad] = np.inf
            table[-2, bad], table[-1, bad] = np.inf, -np.inf
        n_rows = np.maximum(r1 - r0 + 1, 0).astype(np.int64)
        keep = n_rows > 0
        groups.append((ids[keep], table[:, keep], r0[keep].astype(np.int64), n_rows[keep], slots))

    zbuf = np.full(h * w, NO_FRAGMENT, dtype=np.uint64)
    parts = []
    for ids, table, r0, n_rows, slots in groups:
        first = np.cumsum(n_rows) - n_rows
        row = np.arange(int(n_rows.sum()), dtype=np.int64) - np.repeat(first - r0, n_rows)
        # Certain-row limits exist only for triangles with a (near-)horizontal edge.
        has_rows = bool(np.any(table[-2] > -np.inf) or np.any(table[-1] < np.inf))
        pair_table = np.repeat(table if has_rows else table[:-2], n_rows, axis=1)
        spans = _pair_spans(pair_table, row.astype(np.float64), slots, w, has_rows=has_rows)
        parts.append((np.repeat(ids, n_rows), row, *spans))
    if not parts:
        zeros = np.zeros(n_tri + 1, dtype=np.int64)
        empty = np.zeros(0, dtype=np.intp)
        return Fragments(zbuf, empty, zeros, empty, zeros.copy(), bary)
    if len(parts) == 1:
        pair_tri, row, ci0, ci1, co0, co1 = parts[0]
    else:  # merge the (few) pairs of straddling triangles into the sorted front pairs
        front_p, straddle_p = parts
        pair_tri, row, ci0, ci1, co0, co1 = _merge_sorted(front_p, straddle_p)

    # The inner interval lies inside the outer one; keep it so after rounding.
    np.maximum(ci0, co0, out=ci0)
    np.minimum(ci1, co1, out=ci1)
    n_in = np.maximum(ci1 - ci0 + 1, 0)
    base = row * w
    pixels = _spans_to_pixels(base + ci0, n_in)
    first_pair = np.searchsorted(pair_tri, np.arange(n_tri + 1))
    offsets = _offsets(first_pair, n_in)

    # Band = outer interval minus inner interval: a left and a right piece.  Few pairs have
    # one (the band is 0.01 px wide), so only those are expanded.
    has_in = n_in > 0
    n_left = np.maximum(np.where(has_in, ci0 - 1, co1) - co0 + 1, 0)
    n_right = np.where(has_in, np.maximum(co1 - ci1, 0), 0)
    n_band = n_left + n_right
    with_band = np.flatnonzero(n_band)
    nl, nr = n_left[with_band], n_right[with_band]
    lengths = np.stack([nl, nr], axis=1).reshape(-1)
    b_base = base[with_band]
    starts = np.stack([b_base + co0[with_band], b_base + ci1[with_band] + 1], axis=1).reshape(-1)
    band = _spans_to_pixels(starts, lengths)
    band_offsets = _offsets(first_pair, n_band)

    if len(pixels):
        # 1/t = σD/|K| is affine in the flat pixel index along each row.
        a3 = gd[0] * sigma / fx
        b3 = gd[1] * sigma / fy
        c3 = (gd[2] * sigma) - a3 * ccx - b3 * ccy
        inv_k = scale  # 1/t = D/K = σD/|K|
        slope_t = a3 * inv_k
        slope = slope_t[pair_tri]
        icpt = (b3 * inv_k)[pair_tri] * row + (c3 * inv_k)[pair_tri] - slope * base
        inv_t = np.repeat(slope, n_in)
        inv_t *= pixels
        inv_t += np.repeat(icpt, n_in)
        key = np.repeat(pair_tri.astype(np.uint64), n_in)  # triangle in the low word
        halves = key.view(np.uint32).reshape(-1, 2)  # (low, high) words of each key
        depth = halves[:, 1 if np.little_endian else 0].view(np.float32)
        np.reciprocal(inv_t, out=depth, casting="same_kind")  # float32 depth bits, high word
        np.minimum.at(zbuf, pixels, key)
    return Fragments(zbuf, pixels, offsets, band, band_offsets, bary)
