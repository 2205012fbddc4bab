"""PLY (Stanford polygon file) reader and writer for meshes and point clouds.

An own parser for ``ascii``, ``binary_little_endian`` and ``binary_big_endian`` PLY, because
Open3D's reader drops elements it does not know, in particular the ``range_grid`` of the
Stanford scans (STYLE §15).  When a file has ``element range_grid`` and ``obj_info num_cols`` /
``num_rows`` (Cyberware scans), the cloud is returned organised, (num_rows, num_cols, 3), with
NaN where a grid entry is empty; the grid is stored row-major, ``num_cols`` entries per row, so
entry ``k`` is pixel (row ``k // num_cols``, column ``k % num_cols``), row 0 first as in the file.
(Checked on bun000: grid neighbours are 0.56 mm apart along a row and 0.82 mm across rows, and
y grows with the row index, so row 0 is the bottom of the scan; flip rows for an image view.)

Vertex properties: ``x y z`` → positions; ``nx ny nz`` → normals; ``red green blue`` (uchar,
ushort scaled by 255/65535, or float in [0, 1]) → colours, ``alpha`` into ``fields``; texture
coordinates from ``u v``, ``s t`` or ``texture_u texture_v``; every other vertex property (``confidence``, ``intensity``…)
into ``fields`` of a cloud.  Faces come from ``vertex_indices`` or ``vertex_index`` lists and are
fan-triangulated; per-corner texture coordinates from a face ``texcoord`` list.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvrec.data._ascii import ascii_rows, unfit_integers
from mvrec.errors import InputError
from mvrec.geometry.mesh import PointCloud, TriangleMesh

__all__ = ["read_ply", "read_ply_cloud", "read_ply_mesh", "write_ply"]

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
_UV_NAMES = (("u", "v"), ("s", "t"), ("texture_u", "texture_v"))
_FACE_LISTS = ("vertex_indices", "vertex_index")
_XYZ = ("x", "y", "z")
_NORMALS = ("nx", "ny", "nz")
_COLORS = ("red", "green", "blue")


@dataclass(slots=True)
class _Property:
    name: str
    dtype: str
    count_dtype: str | None = None  # set for list properties


@dataclass(slots=True)
class _Element:
    name: str
    count: int
    props: list[_Property] = field(default_factory=list)


@dataclass(frozen=True, slots=True)
class _Ragged:
    """Variable-length lists: ``counts[k]`` items of list k, all items concatenated."""

    counts: NDArray[np.int64]
    items: NDArray[Any]

    @staticmethod
    def from_lists(lists: list[NDArray[Any]], dtype: str) -> _Ragged:
        counts = np.fromiter((len(a) for a in lists), dtype=np.int64, count=len(lists))
        items = np.concatenate([np.zeros(0, dtype), *lists]).astype(dtype)
        return _Ragged(counts, items)


@dataclass(slots=True)
class _Ply:
    fmt: str
    elements: list[_Element]
    obj_info: dict[str, str]
    comments: list[str]
    data: dict[str, dict[str, Any]]  # element → property → array (scalars) or list of arrays


# --------------------------------------------------------------------------------- header
def _parse_header(raw: bytes, src: str) -> tuple[str, list[_Element], dict[str, str], list[str], int]:
    if not raw.startswith(b"ply"):
        raise InputError(
            f"not a PLY file: it starts with {raw[:8]!r}, expected the magic line 'ply'.", source=src
        )
    end = re.search(rb"end_header[ \t]*\r?\n", raw)
    if end is None:
        raise InputError(
            "PLY header has no 'end_header' line; the file is truncated or not a PLY file.", source=src
        )
    lines = raw[: end.start()].decode("ascii", errors="replace").splitlines()[1:]
    fmt = None
    elements: list[_Element] = []
    obj_info: dict[str, str] = {}
    comments: list[str] = []
    for ln in lines:
        tok = ln.split()
        if not tok:
            continue
        key = tok[0]
        if key == "format":
            if len(tok) < 2 or tok[1] not in _FORMATS:
                raise InputError(
                    f"PLY format must be ascii, binary_little_endian or binary_big_endian; got {ln!r}",
                    source=src,
                )
            fmt = tok[1]
        elif key == "comment":
            comments.append(ln.partition("comment")[2].strip())
        elif key == "obj_info":
            if len(tok) >= 3:
                obj_info[tok[1]] = tok[2]
            elif len(tok) == 2:
                obj_info[tok[1]] = ""
        elif key == "element":
            if len(tok) != 3 or not tok[2].isdigit():
                raise InputError(f"PLY element line must be 'element <name> <count>'; got {ln!r}", source=src)
            elements.append(_Element(tok[1], int(tok[2])))
        elif key == "property":
            if not elements:
                raise InputError(f"PLY property before any element: {ln!r}", source=src)
            if len(tok) == 5 and tok[1] == "list":
                ct, it = tok[2], tok[3]
                if ct not in _PLY_TYPES or it not in _PLY_TYPES or _PLY_TYPES[ct][0] == "f":
                    raise InputError(
                        f"PLY list property {ln!r} needs an integer count type and a known item type "
                        f"({', '.join(sorted(_PLY_TYPES))})",
                        source=src,
                    )
                elements[-1].props.append(_Property(tok[4], _PLY_TYPES[it], _PLY_TYPES[ct]))
            elif len(tok) == 3 and tok[1] in _PLY_TYPES:
                elements[-1].props.append(_Property(tok[2], _PLY_TYPES[tok[1]]))
            else:
                raise InputError(
                    f"PLY property line {ln!r} has an unknown type; expected one of "
                    f"{', '.join(sorted(_PLY_TYPES))} or 'list <count type> <item type>'",
                    source=src,
                )
        # other keywords are ignored
    if fmt is None:
        raise InputError("PLY header has no 'format' line; add 'format ascii 1.0'.", source=src)
    return fmt, elements, obj_info, comments, end.end()


# ----------------------------------------------------------------------------------- body
def _read_ascii(elements: list[_Element], body: bytes, src: str) -> dict[str, dict[str, Any]]:
    tokens = body.split()
    pos = 0
    out: dict[str, dict[str, Any]] = {}
    for el in elements:
        res: dict[str, Any] = {}
        if all(p.count_dtype is None for p in el.props):
            k = len(el.props)
            need = el.count * k
            if pos + need > len(tokens):
                raise InputError(
                    f"PLY ascii data ends inside element {el.name!r}: {el.count} × {k} values declared, "
                    f"{max(len(tokens) - pos, 0)} present. The file is truncated.",
                    source=src,
                )
            arr = _to_float(tokens[pos : pos + need], src, el.name).reshape(el.count, k)
            pos += need
            for j, p in enumerate(el.props):
                res[p.name] = _as_type(arr[:, j], p, el, src)
            out[el.name] = res
            continue
        # elements with lists: try the common fixed-length layout first (all lists equally long)
        done = False
        if el.count and pos < len(tokens):
            lengths = []
            q = pos
            ok = True
            for p in el.props:
                if p.count_dtype is None:
                    lengths.append(1)
                    q += 1
                else:
                    c = _list_count(tokens, q)
                    if c is None:  # the layouts below find and word the problem
                        ok = False
                        break
                    lengths.append(1 + c)
                    q += 1 + c
            k = q - pos
            if ok and k > 0 and pos + el.count * k <= len(tokens):
                arr = _to_float(tokens[pos : pos + el.count * k], src, el.name).reshape(el.count, k)
                col = 0
                counts_ok = True
                for p, w in zip(el.props, lengths, strict=True):
                    if p.count_dtype is not None and not np.all(arr[:, col] == w - 1):
                        counts_ok = False
                        break
                    col += w
                if counts_ok:
                    col = 0
                    for p, w in zip(el.props, lengths, strict=True):
                        if p.count_dtype is None:
                            res[p.name] = _as_type(arr[:, col], p, el, src)
                        else:
                            res[p.name] = _as_type(arr[:, col + 1 : col + w], p, el, src)
                        col += w
                    pos += el.count * k
                    done = True
        if not done and len(el.props) == 1:  # one variable-length list: scan counts, convert at once
            p = el.props[0]
            starts = np.empty(el.count, np.int64)
            counts = np.empty(el.count, np.int64)
            q = pos
            try:
                for k in range(el.count):
                    c = int(tokens[q])
                    if c < 0:
                        raise ValueError
                    starts[k] = q + 1
                    counts[k] = c
                    q += 1 + c
            except (IndexError, ValueError):
                raise InputError(
                    f"PLY ascii element {el.name!r} is truncated or has a bad list count near token {q}.",
                    source=src,
                ) from None
            if q > len(tokens):
                raise InputError(
                    f"PLY ascii data ends inside element {el.name!r} ({el.count} declared). The file is truncated.",
                    source=src,
                )
            span = _to_float(tokens[pos:q], src, el.name)
            keep = np.ones(q - pos, bool)
            keep[starts - 1 - pos] = False
            items = _as_type(span[keep], p, el, src)
            res[p.name] = _Ragged(counts, items)
            pos = q
            done = True
        if not done:  # variable-length lists: one element at a time
            lists: dict[str, list[Any]] = {p.name: [] for p in el.props}
            try:
                for _ in range(el.count):
                    for p in el.props:
                        if p.count_dtype is None:
                            lists[p.name].append(float(tokens[pos]))
                            pos += 1
                        else:
                            c = int(tokens[pos])
                            if c < 0:
                                raise ValueError
                            lists[p.name].append(np.array([float(t) for t in tokens[pos + 1 : pos + 1 + c]]))
                            pos += 1 + c
                            if pos > len(tokens):
                                raise IndexError
            except IndexError:
                raise InputError(
                    f"PLY ascii data ends inside element {el.name!r} ({el.count} declared). "
                    "The file is truncated.",
                    source=src,
                ) from None
            except ValueError:
                raise InputError(
                    f"PLY ascii element {el.name!r} has a value that is not a number, or a list count "
                    f"that is not a whole number ≥ 0, near token {pos}.",
                    source=src,
                ) from None
            for p in el.props:
                if p.count_dtype is None:
                    res[p.name] = _as_type(np.array(lists[p.name], dtype=np.float64), p, el, src)
                else:
                    flat = _Ragged.from_lists(lists[p.name], "f8")
                    res[p.name] = _Ragged(flat.counts, _as_type(flat.items, p, el, src))
        out[el.name] = res
    return out


def _list_count(tokens: list[bytes], q: int) -> int | None:
    """The list count at token ``q``, or None if there is none or it is not a whole number ≥ 0."""
    try:
        c = int(tokens[q])
    except (IndexError, ValueError):
        return None
    return c if c >= 0 else None


def _as_type(values: NDArray[np.float64], prop: _Property, el: _Element, src: str) -> NDArray[Any]:
    """Ascii values (parsed as float64) in the property's type; integers must be whole and fit
    it (:func:`~mvrec.data._ascii.unfit_integers`)."""
    dt = np.dtype(prop.dtype)
    if dt.kind == "f":
        return values.astype(dt)
    bad = unfit_integers(values, dt)
    if np.any(bad):
        info = np.iinfo(dt)
        v = values[bad].ravel()[0]
        raise InputError(
            f"PLY ascii element {el.name!r} property {prop.name!r} is declared {dt.name} "
            f"({info.min}..{info.max}) but holds {v:g}; fix the value or declare a wider type "
            "(e.g. int or float) in the header.",
            source=src,
        )
    return values.astype(dt)


def _to_float(tokens: list[bytes], src: str, element: str) -> NDArray[np.float64]:
    try:
        return np.array(tokens, dtype=np.float64)
    except ValueError:
        raise InputError(
            f"PLY ascii element {element!r} has values that are not numbers.", source=src
        ) from None


def _read_binary(elements: list[_Element], body: bytes, order: str, src: str) -> dict[str, dict[str, Any]]:
    pos = 0
    n = len(body)
    out: dict[str, dict[str, Any]] = {}
    for el in elements:
        res: dict[str, Any] = {}
        fixed = _fixed_layout(el, body, pos, order)
        if fixed is not None:
            st = fixed
            need = el.count * st.itemsize
            ok = pos + need <= n
            if ok:
                arr = np.frombuffer(body, st, el.count, pos)
                for p in el.props:
                    if p.count_dtype is not None:
                        c = arr[p.name].shape[1] if arr[p.name].ndim == 2 else 1
                        if not np.all(arr["__count_" + p.name] == c):
                            ok = False
            if ok:
                for p in el.props:
                    res[p.name] = np.array(arr[p.name]).astype(p.dtype)
                pos += need
                out[el.name] = res
                continue
            if all(p.count_dtype is None for p in el.props):
                raise InputError(
                    f"PLY binary data ends inside element {el.name!r}: {el.count} × {st.itemsize} bytes "
                    f"declared, {n - pos} present. The file is truncated.",
                    source=src,
                )
        if len(el.props) == 1 and el.props[0].count_dtype in ("u1", "i1"):
            pos = _single_list(el, body, pos, order, res, src)
            out[el.name] = res
            continue
        lists: dict[str, list[Any]] = {p.name: [] for p in el.props}
        for _ in range(el.count):
            for p in el.props:
                if p.count_dtype is None:
                    dt = np.dtype(order + p.dtype)
                    if pos + dt.itemsize > n:
                        raise _truncated(el, src)
                    lists[p.name].append(np.frombuffer(body, dt, 1, pos)[0])
                    pos += dt.itemsize
                else:
                    ct = np.dtype(order + p.count_dtype)
                    if pos + ct.itemsize > n:
                        raise _truncated(el, src)
                    c = int(np.frombuffer(body, ct, 1, pos)[0])
                    if c < 0:  # np.frombuffer(count=-1) would read the rest of the file as the list
                        raise InputError(
                            f"PLY binary element {el.name!r} has a list {p.name!r} of length {c}; list "
                            "counts must be ≥ 0. The file is damaged.",
                            source=src,
                        )
                    pos += ct.itemsize
                    it = np.dtype(order + p.dtype)
                    if pos + c * it.itemsize > n:
                        raise _truncated(el, src)
                    lists[p.name].append(np.frombuffer(body, it, c, pos).astype(p.dtype))
                    pos += c * it.itemsize
        for p in el.props:
            res[p.name] = (
                np.array(lists[p.name]).astype(p.dtype)
                if p.count_dtype is None
                else _Ragged.from_lists(lists[p.name], p.dtype)
            )
        out[el.name] = res
    return out


def _fixed_layout(el: _Element, body: bytes, pos: int, order: str) -> np.dtype[Any] | None:
    """Record dtype of ``el`` assuming every list is as long as in its first element.

    None if there is no element, the first one is cut off or has a negative list count; the
    caller checks the counts.
    """
    fields: list[tuple[str, str] | tuple[str, str, tuple[int]]] = []
    q = pos
    for p in el.props:
        if p.count_dtype is None:
            fields.append((p.name, order + p.dtype))
            q += np.dtype(p.dtype).itemsize
            continue
        if el.count == 0 or q + np.dtype(p.count_dtype).itemsize > len(body):
            return None
        c = int(np.frombuffer(body, order + p.count_dtype, 1, q)[0])
        if c < 0:  # a damaged count: the element-by-element reader names it
            return None
        fields.append(("__count_" + p.name, order + p.count_dtype))
        fields.append((p.name, order + p.dtype, (c,)))
        q += np.dtype(p.count_dtype).itemsize + c * np.dtype(p.dtype).itemsize
    return np.dtype(fields)


def _single_list(el: _Element, body: bytes, pos: int, order: str, res: dict[str, Any], src: str) -> int:
    """An element made of one list with a 1-byte count: scan the counts, then gather at once."""
    p = el.props[0]
    it = np.dtype(order + p.dtype)
    isz = it.itemsize
    n = len(body)
    starts = np.empty(el.count, np.int64)
    counts = np.empty(el.count, np.int64)
    for k in range(el.count):
        if pos >= n:
            raise _truncated(el, src)
        c = body[pos]
        if c > 127 and p.count_dtype == "i1":  # a signed 'char' count: 0xFF is -1, not 255
            raise InputError(
                f"PLY element {el.name!r} item {k}: list {p.name!r} has length {c - 256} (a signed "
                "char count); the file is damaged or not the format it declares",
                source=src,
            )
        starts[k] = pos + 1
        counts[k] = c
        pos += 1 + c * isz
    if pos > n:
        raise _truncated(el, src)
    total = int(counts.sum())
    byte_idx = np.repeat(starts, counts * isz) + (
        np.arange(total * isz) - np.repeat(np.cumsum(counts * isz) - counts * isz, counts * isz)
    )
    items = np.frombuffer(body, np.uint8)[byte_idx].view(it).astype(p.dtype)
    res[p.name] = _Ragged(counts, items)
    return pos


def _truncated(el: _Element, src: str) -> InputError:
    return InputError(
        f"PLY binary data ends inside element {el.name!r} ({el.count} declared). The file is truncated.",
        source=src,
    )


def _load(path: str | os.PathLike[str]) -> tuple[_Ply, str]:
    src = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read the PLY file ({exc.strerror}); check the path.", source=src) from None
    fmt, elements, obj_info, comments, start = _parse_header(raw, src)
    body = raw[start:]
    if fmt == "ascii":
        data = _read_ascii(elements, body, src)
    else:
        data = _read_binary(elements, body, _FORMATS[fmt], src)
    return _Ply(fmt, elements, obj_info, comments, data), src


# ---------------------------------------------------------------------------- conversion
def _vertex_parts(
    ply: _Ply, src: str
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, NDArray[np.uint8] | None, dict[str, Any]]:
    v = ply.data.get("vertex")
    if v is None or not all(a in v for a in _XYZ):
        raise InputError(
            "PLY file has no 'vertex' element with x, y, z properties; it holds no geometry.", source=src
        )
    for name, val in v.items():
        if isinstance(val, _Ragged) or (isinstance(val, np.ndarray) and val.ndim != 1):
            raise InputError(f"PLY vertex property {name!r} is a list; expected scalars.", source=src)
    pts = np.stack([v[a].astype(np.float64) for a in _XYZ], axis=1)
    normals = (
        np.stack([v[a].astype(np.float64) for a in _NORMALS], axis=1)
        if all(a in v for a in _NORMALS)
        else None
    )
    colors = None
    if all(a in v for a in _COLORS):
        colors = _colors_u8(np.stack([v[a] for a in _COLORS], axis=1), src)
    used = (
        set(_XYZ)
        | ({*_NORMALS} if normals is not None else set())
        | ({*_COLORS} if colors is not None else set())
    )
    extra = {k: np.asarray(a) for k, a in v.items() if k not in used}
    return pts, normals, colors, extra


def _colors_u8(c: NDArray[Any], src: str) -> NDArray[np.uint8]:
    """``red green blue`` as uint8: uchar as stored, ushort scaled (65535 → 255), float in [0, 1].

    Nothing is wrapped or clipped: other integer types must hold 0..255 and floats 0..1.
    """
    if c.dtype == np.uint8:
        return c
    if c.dtype == np.uint16:  # 16-bit colour (some scanners): 257 = 65535 / 255
        return np.rint(c.astype(np.float64) / 257.0).astype(np.uint8)
    lo, hi = (0.0, 1.0) if c.dtype.kind == "f" else (0, 255)
    if c.size and not (np.all(np.isfinite(c)) and c.min() >= lo and c.max() <= hi):
        bad = c[~(np.isfinite(c) & (c >= lo) & (c <= hi))].ravel()[0]
        raise InputError(
            f"PLY vertex colours red/green/blue are {c.dtype.name}, which must lie in {lo:g}..{hi:g}, but "
            f"one is {bad:g}; store them as uchar 0..255 (or float 0..1).",
            source=src,
        )
    return (np.rint(c * 255.0) if c.dtype.kind == "f" else c).astype(np.uint8)


def _faces(ply: _Ply, src: str) -> tuple[NDArray[np.int64], NDArray[np.float64] | None] | None:
    f = ply.data.get("face")
    if f is None or not any(k in f for k in _FACE_LISTS):
        return None
    key = next(k for k in _FACE_LISTS if k in f)
    lists = f[key]
    uv_lists = f.get("texcoord")
    if isinstance(lists, np.ndarray):  # all faces have the same number of corners
        poly = lists.astype(np.int64)
        k = poly.shape[1] if poly.ndim == 2 else 0
        if k < 3:
            raise InputError(f"PLY faces must have at least 3 corners; got {k}", source=src)
        fan = np.stack([np.zeros(k - 2, np.int64), np.arange(1, k - 1), np.arange(2, k)], axis=1)
        tris = poly[:, fan].reshape(-1, 3)
        uvs = None
        if isinstance(uv_lists, np.ndarray) and uv_lists.ndim == 2 and uv_lists.shape[1] == 2 * k:
            uvs = uv_lists.astype(np.float64).reshape(-1, k, 2)[:, fan].reshape(-1, 3, 2)
        return tris, uvs
    if not isinstance(lists, _Ragged):
        raise InputError(f"PLY face property {key!r} must be a list property", source=src)
    counts = lists.counts
    offsets = np.cumsum(counts) - counts
    uv_ok = (
        isinstance(uv_lists, _Ragged)
        and len(uv_lists.counts) == len(counts)
        and np.array_equal(uv_lists.counts, 2 * counts)
    )
    tri_parts: list[NDArray[np.int64]] = []
    uv_parts: list[NDArray[np.float64]] = []
    order: list[NDArray[np.int64]] = []
    for k in np.unique(counts).tolist():
        if k < 3:
            continue  # degenerate faces: nothing to draw
        faces_k = np.flatnonzero(counts == k)
        corner = offsets[faces_k][:, None] + np.arange(k)
        fan = np.stack([np.zeros(k - 2, np.int64), np.arange(1, k - 1), np.arange(2, k)], axis=1)
        tri_parts.append(lists.items[corner][:, fan].reshape(-1, 3).astype(np.int64))
        order.append(np.repeat(faces_k, k - 2))
        if uv_ok and isinstance(uv_lists, _Ragged):
            uvc = uv_lists.items.astype(np.float64)[(2 * corner)[..., None] + np.arange(2)]
            uv_parts.append(uvc[:, fan].reshape(-1, 3, 2))
    if not tri_parts:
        return np.zeros((0, 3), np.int64), None
    perm = np.argsort(np.concatenate(order), kind="stable")  # keep the file's face order
    tris = np.concatenate(tri_parts)[perm]
    uvs2 = np.concatenate(uv_parts)[perm] if uv_ok else None
    return tris, uvs2


def _vertex_uv(extra: dict[str, Any]) -> NDArray[np.float64] | None:
    for a, b in _UV_NAMES:
        if a in extra and b in extra:
            return np.stack([extra.pop(a), extra.pop(b)], axis=1).astype(np.float64)
    return None


def _texture(ply: _Ply, path: Path) -> NDArray[np.uint8] | None:
    """The texture a ``comment TextureFile`` names; with several (MeshLab numbers them, a face's
    ``texnumber`` choosing one), the one all faces use, else the first, with a warning."""
    names = [
        tok[1].strip()
        for tok in (c.split(None, 1) for c in ply.comments)
        if len(tok) == 2 and tok[0].lower() == "texturefile"
    ]
    if not names:
        return None
    pick = 0
    if len(names) > 1:
        texnumber = ply.data.get("face", {}).get("texnumber")
        used = np.unique(texnumber) if isinstance(texnumber, np.ndarray) and texnumber.ndim == 1 else None
        if used is not None and used.size == 1 and 0 <= int(used[0]) < len(names):
            pick = int(used[0])
        else:
            warnings.warn(
                f"{path}: the faces use {len(names)} textures ({', '.join(names)}); a TriangleMesh holds "
                f"one, so only {names[0]} is kept and faces of the others are coloured from it wrongly.",
                stacklevel=4,
            )
    tex_path = path.parent / names[pick]
    import cv2

    img = cv2.imread(str(tex_path), cv2.IMREAD_COLOR) if tex_path.is_file() else None
    if img is None:
        warnings.warn(
            f"{path}: texture file {tex_path} named in the PLY header does not exist or cannot "
            "be read; loading the geometry without texture.",
            stacklevel=4,
        )
        return None
    return np.ascontiguousarray(img[:, :, ::-1])


def _mesh_from(ply: _Ply, src: str) -> TriangleMesh:
    pts, _normals, colors, extra = _vertex_parts(ply, src)
    faces = _faces(ply, src)
    if faces is None:
        raise InputError(
            "PLY file has no faces (no 'face' element with vertex_indices); it is a point cloud. "
            "Use read_ply_cloud or read_ply.",
            source=src,
        )
    tris, uvs = faces
    if tris.size and (tris.min() < 0 or tris.max() >= len(pts)):
        raise InputError(
            f"PLY faces index vertices {tris.min()}..{tris.max()}, but there are {len(pts)} vertices.",
            source=src,
        )
    if uvs is None:
        vuv = _vertex_uv(extra)
        if vuv is not None:
            uvs = vuv[tris]
    texture = _texture(ply, Path(src)) if uvs is not None else None
    return TriangleMesh(
        vertices=pts,
        triangles=tris,
        triangle_uvs=uvs,
        texture=texture,
        vertex_colors=None if colors is None else colors.astype(np.float64) / 255.0,
    )


def _cloud_from(ply: _Ply, src: str) -> PointCloud:
    pts, normals, colors, extra = _vertex_parts(ply, src)
    grid = ply.data.get("range_grid")
    if grid is not None and "num_cols" in ply.obj_info and "num_rows" in ply.obj_info:
        try:
            cols, rows = int(ply.obj_info["num_cols"]), int(ply.obj_info["num_rows"])
        except ValueError:
            raise InputError(
                f"PLY obj_info num_cols/num_rows must be integers; got {ply.obj_info['num_cols']!r}, "
                f"{ply.obj_info['num_rows']!r}",
                source=src,
            ) from None
        entries = next(iter(grid.values()), None)
        el = next(e for e in ply.elements if e.name == "range_grid")
        if el.count != rows * cols or entries is None:
            raise InputError(
                f"PLY range_grid has {el.count} entries; num_rows × num_cols = {rows} × {cols} = "
                f"{rows * cols} expected.",
                source=src,
            )
        pix, idx = _grid_entries(entries, src)
        if idx.size and (idx.min() < 0 or idx.max() >= len(pts)):
            raise InputError(
                f"PLY range_grid indexes vertices {idx.min()}..{idx.max()}; there are {len(pts)}.", source=src
            )
        n = rows * cols

        def scatter(a: NDArray[Any], fill: Any) -> NDArray[Any]:
            o = np.full((n, *a.shape[1:]), fill, dtype=a.dtype)
            o[pix] = a[idx]
            return o.reshape(rows, cols, *a.shape[1:])

        return PointCloud(
            points=scatter(pts, np.nan),
            colors=None if colors is None else scatter(colors, 0),
            normals=None if normals is None else scatter(normals, np.nan),
            fields={k: scatter(a, np.nan if a.dtype.kind == "f" else 0) for k, a in extra.items()},
        )
    return PointCloud(points=pts, colors=colors, normals=normals, fields=extra)


def _grid_entries(entries: Any, src: str) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Pixel numbers and vertex indices of the non-empty range-grid entries."""
    if isinstance(entries, np.ndarray):  # every entry has the same length
        if entries.ndim != 2 or entries.shape[1] not in (0, 1):
            raise InputError(
                f"PLY range_grid entries must hold 0 or 1 vertex index; got {entries.shape[1:]}", source=src
            )
        if entries.shape[1] == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return np.arange(len(entries), dtype=np.int64), entries[:, 0].astype(np.int64)
    if not isinstance(entries, _Ragged):
        raise InputError("PLY range_grid must hold a list property of vertex indices", source=src)
    lengths = entries.counts
    if lengths.size and lengths.max() > 1:
        raise InputError(
            f"PLY range_grid entries must hold 0 or 1 vertex index; one holds {lengths.max()}", source=src
        )
    pix = np.flatnonzero(lengths == 1).astype(np.int64)
    idx = entries.items.astype(np.int64)
    return pix, idx


# ----------------------------------------------------------------------------------- public
def read_ply(path: str | os.PathLike[str]) -> TriangleMesh | PointCloud:
    """Read a PLY file: a :class:`TriangleMesh` if it has faces, else a :class:`PointCloud`.

    Parameters
    ----------
    path : str or path-like
        The ``.ply`` file (ascii or binary, either byte order).

    Returns
    -------
    TriangleMesh or PointCloud
        See :func:`read_ply_mesh` and :func:`read_ply_cloud`.

    Raises
    ------
    InputError
        If the file is not PLY, is truncated, or has no vertex positions.
    """
    ply, src = _load(path)
    if _has_faces(ply) and _faces(ply, src) is not None:
        return _mesh_from(ply, src)
    return _cloud_from(ply, src)


def _has_faces(ply: _Ply) -> bool:
    el = next((e for e in ply.elements if e.name == "face"), None)
    return el is not None and el.count > 0


def read_ply_mesh(path: str | os.PathLike[str]) -> TriangleMesh:
    """Read a PLY triangle mesh (polygons are fan-triangulated).

    Vertex colours become ``vertex_colors`` in [0, 1]; texture coordinates come from a face
    ``texcoord`` list or vertex ``u v`` / ``s t`` / ``texture_u texture_v``; a texture image is
    loaded from a ``comment TextureFile <name>`` header line (MeshLab's convention), with a
    warning if that file is missing.  Of several such lines, the one whose number every face's
    ``texnumber`` gives is loaded; if the faces use several, the first, with a warning (a
    :class:`TriangleMesh` holds one texture).  Normals and other vertex properties are not kept (a
    :class:`TriangleMesh` has no place for them).

    Parameters
    ----------
    path : str or path-like
        The ``.ply`` file.

    Returns
    -------
    TriangleMesh
        Vertices in the file's units (the Stanford models: metres).

    Raises
    ------
    InputError
        If the file has no faces, or on any problem :func:`read_ply` reports.
    """
    ply, src = _load(path)
    return _mesh_from(ply, src)


def read_ply_cloud(path: str | os.PathLike[str]) -> PointCloud:
    """Read the vertices of a PLY file as a point cloud (faces are ignored).

    A Cyberware scan with ``element range_grid`` and ``obj_info num_cols/num_rows`` gives an
    organised cloud (num_rows, num_cols, 3) with NaN where the grid is empty; otherwise (n, 3).
    Colours (uint8), normals and every other vertex property (in ``fields``) are kept.

    Parameters
    ----------
    path : str or path-like
        The ``.ply`` file.

    Returns
    -------
    PointCloud
        Points in the file's units (the Stanford scans: metres, scanner frame).

    Raises
    ------
    InputError
        On any problem :func:`read_ply` reports, or an inconsistent range grid.
    """
    ply, src = _load(path)
    return _cloud_from(ply, src)


_NP_TO_PLY = {
    "i1": "char",
    "u1": "uchar",
    "i2": "short",
    "u2": "ushort",
    "i4": "int",
    "u4": "uint",
    "f4": "float",
    "f8": "double",
}


def _ply_type(dt: np.dtype[Any], name: str) -> str:
    key = f"{dt.kind}{dt.itemsize}"
    if dt.kind == "b":
        return "uchar"
    if key not in _NP_TO_PLY:
        raise InputError(f"field {name!r} has dtype {dt}, which PLY cannot store")
    return _NP_TO_PLY[key]


def write_ply(
    path: str | os.PathLike[str], geometry: TriangleMesh | PointCloud, *, binary: bool = True
) -> None:
    """Write a mesh or a point cloud as PLY (binary little-endian or ascii).

    Parameters
    ----------
    path : str or path-like
        Output ``.ply`` file.
    geometry : TriangleMesh or PointCloud
        A mesh is written with ``double x y z``, ``uchar red green blue`` if it has vertex
        colours, and faces as ``list uchar int vertex_indices`` (+ ``list uchar float texcoord``
        with a texture, whose image is written next to the file as ``<stem>_texture.png`` and
        named in a ``comment TextureFile`` line).  A cloud is written with its normals, colours
        and 1-D fields; an organised cloud keeps its organisation as a Cyberware-style
        ``range_grid`` (only finite points are stored as vertices).
    binary : bool, default True
        Binary little-endian, or ascii.

    Raises
    ------
    InputError
        If ``geometry`` is neither type or has a field PLY cannot store.
    """
    path = Path(path)
    fmt = "binary_little_endian" if binary else "ascii"
    header = ["ply", f"format {fmt} 1.0", "comment written by mvrec"]
    vcols: list[tuple[str, NDArray[Any]]] = []
    face_lists: list[tuple[str, str, str, list[NDArray[Any]] | NDArray[Any]]] = []
    grid: NDArray[np.int64] | None = None
    if isinstance(geometry, TriangleMesh):
        v = geometry.vertices
        vcols += [(a, v[:, i]) for i, a in enumerate(_XYZ)]
        if geometry.vertex_colors is not None:
            c = np.clip(np.rint(geometry.vertex_colors * 255.0), 0, 255).astype(np.uint8)
            vcols += [(a, c[:, i]) for i, a in enumerate(_COLORS)]
        tris = geometry.triangles.astype(np.int32)
        face_lists.append(("uchar", "int", "vertex_indices", tris))
        if geometry.triangle_uvs is not None:
            face_lists.append(
                ("uchar", "float", "texcoord", geometry.triangle_uvs.reshape(-1, 6).astype(np.float32))
            )
            if geometry.texture is not None:
                import cv2

                tex_name = f"{path.stem}_texture.png"
                cv2.imwrite(str(path.parent / tex_name), np.ascontiguousarray(geometry.texture[:, :, ::-1]))
                header.append(f"comment TextureFile {tex_name}")
        n_vertices = len(v)
    elif isinstance(geometry, PointCloud):
        cloud = geometry
        if cloud.is_organized:
            rows, cols = cloud.shape
            fm = cloud.finite_mask.reshape(-1)
            grid = np.where(fm, np.cumsum(fm) - 1, -1).astype(np.int64)
            sel: Any = fm
            header += ["obj_info num_cols " + str(cols), "obj_info num_rows " + str(rows)]
        else:
            sel = slice(None)
        n_all = int(np.prod(cloud.shape))
        lead_ndim = cloud.points.ndim - 1

        def flat(a: NDArray[Any]) -> NDArray[Any]:
            return a.reshape(n_all, *a.shape[lead_ndim:])[sel]

        p = flat(cloud.points)
        vcols += [(a, p[:, i]) for i, a in enumerate(_XYZ)]
        if cloud.normals is not None:
            nn = flat(cloud.normals)
            vcols += [(a, nn[:, i]) for i, a in enumerate(_NORMALS)]
        if cloud.colors is not None:
            cc = flat(cloud.colors)
            vcols += [(a, cc[:, i]) for i, a in enumerate(_COLORS)]
        for k, a in cloud.fields.items():
            fa = flat(np.asarray(a))
            if fa.ndim != 1:
                raise InputError(f"field {k!r} has {fa.shape[1:]} values per point; PLY stores one")
            if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", k) or k in {n for n, _ in vcols}:
                raise InputError(f"field name {k!r} cannot be written to PLY (invalid or clashes)")
            if fa.dtype.kind in "iu" and fa.dtype.itemsize == 8:  # PLY has no 64-bit integers
                small = np.int32 if fa.dtype.kind == "i" else np.uint32
                if fa.size and (fa.min() < np.iinfo(small).min or fa.max() > np.iinfo(small).max):
                    raise InputError(
                        f"field {k!r} has 64-bit integers outside the {np.dtype(small).name} range; "
                        "PLY stores at most 32-bit integers. Store it as float64 or split it."
                    )
                fa = fa.astype(small)
            vcols.append((k, fa))
        n_vertices = len(p)
    else:
        raise InputError(f"geometry must be a TriangleMesh or PointCloud; got {type(geometry).__name__}")
    header.append(f"element vertex {n_vertices}")
    for name, a in vcols:
        t = (
            "double"
            if name in _XYZ or (name in _NORMALS and a.dtype.kind == "f")
            else _ply_type(a.dtype, name)
        )
        header.append(f"property {t} {name}")
    n_faces = len(face_lists[0][3]) if face_lists else 0
    if face_lists:
        header.append(f"element face {n_faces}")
        for ct, it, name, _ in face_lists:
            header.append(f"property list {ct} {it} {name}")
    if grid is not None:
        header.append(f"element range_grid {len(grid)}")
        header.append("property list uchar int vertex_indices")
    header.append("end_header")
    head = ("\n".join(header) + "\n").encode("ascii")
    vtypes = []
    for name, a in vcols:
        t = (
            "double"
            if name in _XYZ or (name in _NORMALS and a.dtype.kind == "f")
            else _ply_type(a.dtype, name)
        )
        vtypes.append(_PLY_TYPES[t])
    parts = [head]
    if binary:
        st = np.dtype([(f"c{i}", "<" + t) for i, t in enumerate(vtypes)])
        rec = np.empty(n_vertices, st)
        for i, (_, a) in enumerate(vcols):
            rec[f"c{i}"] = a
        parts.append(rec.tobytes())
        if face_lists:
            fst = []
            for i, (_, it, _, arr) in enumerate(face_lists):
                a2 = np.asarray(arr)
                fst += [(f"n{i}", "u1"), (f"l{i}", "<" + _PLY_TYPES[it], (a2.shape[1],))]
            frec = np.empty(n_faces, np.dtype(fst))
            for i, (_, _, _, arr) in enumerate(face_lists):
                a2 = np.asarray(arr)
                frec[f"n{i}"] = a2.shape[1]
                frec[f"l{i}"] = a2
            parts.append(frec.tobytes())
        if grid is not None:
            out = bytearray()
            for g in grid.tolist():
                out += b"\x00" if g < 0 else b"\x01" + int(g).to_bytes(4, "little", signed=True)
            parts.append(bytes(out))
    else:
        parts.append(ascii_rows([a[:, None] for _, a in vcols]))
        if face_lists:
            columns: list[NDArray[Any]] = []
            for _, _, _, arr in face_lists:
                a2 = np.asarray(arr)
                columns += [np.full((len(a2), 1), a2.shape[1], np.int64), a2]
            parts.append(ascii_rows(columns))
        if grid is not None:
            parts.append(("\n".join("0" if g < 0 else f"1 {g}" for g in grid.tolist()) + "\n").encode())
    path.write_bytes(b"".join(parts))
