"""PCD (Point Cloud Data, PCL) reader and writer, with the LZF codec of ``binary_compressed``.

Supports PCD v0.5–v0.7 headers and the three encodings ``DATA ascii``, ``binary`` (records
row by row) and ``binary_compressed`` (two little-endian uint32 sizes, compressed then
uncompressed, then an LZF stream of the fields stored one after another, i.e. column-major by
field; padding fields ``_`` are in the stream or, as PCL's reader and writer have it, left out,
which the uncompressed size tells apart).

Bytes after the binary data (``binary`` and ``binary_compressed``) are ignored, because PCL
wrote them: before PCL 1.9 (PR #2325 allocates the exact size with ``posix_fallocate``),
``PCDWriter::writeBinary`` and ``writeBinaryCompressed`` sized the file by seeking to
``getpagesize() + data_size - 1`` and writing one byte before mapping it, so a file is one
memory page plus the data, and a header shorter than the page leaves page size minus header
length bytes (zeros) after the data.  The binary files among mvrec's real test data (OSD,
PCL's tutorial clouds) all end so: 21 of 22 with header and trailing zeros making exactly
4096 bytes, one with 4097.  A warning would fire on each of them, so there is none; a file
shorter than declared is refused.  Ascii data has no slack: lines beyond POINTS are refused.

No maintained Python LZF binding is among mvrec's dependencies, so the LZF decompressor and a
simple compressor are written here by hand (STYLE §15).  The decompressor is a loop over LZF
runs with ``bytearray`` slicing; the runs are long, so a 640×480 ``x y z rgba`` cloud decodes in
a small fraction of a second.  The compressor emits literal runs plus back-references for
stretches that repeat the bytes four positions earlier (NaN points, constant fields), which is
valid LZF that PCL and Open3D read; it does not search for general matches.

Field mapping: ``x y z`` → ``points``; ``normal_x normal_y normal_z`` → ``normals``; ``rgb`` /
``rgba`` (packed float or uint32 ``0xAARRGGBB``) → ``colors`` (uint8 RGB) and, for ``rgba``, the
alpha channel in ``fields["alpha"]``; every other field goes into ``fields`` by name (padding
fields named ``_`` are dropped).  Organised clouds (HEIGHT > 1) are returned as (H, W, 3).
"""

from __future__ import annotations

import os
import re
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from mvrec.data._ascii import ascii_rows, is_number, unfit_integers
from mvrec.errors import InputError
from mvrec.geometry.mesh import PointCloud

__all__ = ["lzf_compress", "lzf_decompress", "read_pcd", "write_pcd"]

_TYPE_CODES = {"I": "i", "U": "u", "F": "f"}
_VALID_SIZES = {"I": (1, 2, 4, 8), "U": (1, 2, 4, 8), "F": (4, 8)}
_NORMAL_NAMES = ("normal_x", "normal_y", "normal_z")
_REQUIRED = ("FIELDS", "SIZE", "TYPE", "DATA")
# the header keys this reader knows (other lines are ignored); each may be given once
_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA")


# --------------------------------------------------------------------------------------- LZF
# per control byte of a back-reference: its length (for c < 224) and the high part of its distance
_REF_LENGTH = [(c >> 5) + 2 for c in range(256)]
_REF_OFFSET = [((c & 0x1F) << 8) + 1 for c in range(256)]


def lzf_decompress(data: bytes, size: int, *, source: str | None = None) -> bytes:
    """Decompress an LZF stream (liblzf format, as PCL's ``binary_compressed`` uses).

    Parameters
    ----------
    data : bytes
        The compressed stream.
    size : int
        Expected size of the decompressed data in bytes.
    source : str, optional
        File the stream came from, for error messages.

    Returns
    -------
    bytes
        Exactly ``size`` bytes.

    Raises
    ------
    InputError
        If the stream is corrupt (a run beyond the end of the input, a back-reference before the
        start of the output, runs that go on past ``size`` bytes) or decompresses to fewer than
        ``size`` bytes.

    Examples
    --------
    >>> lzf_decompress(lzf_compress(b"abcabcabcabc"), 12)
    b'abcabcabcabc'
    """
    d = bytes(data)
    out = bytearray()
    n = len(d)
    i = 0
    op = 0  # len(out)
    base, hi = _REF_LENGTH, _REF_OFFSET
    try:
        while i < n:
            c = d[i]
            if c < 32:  # literal run of c + 1 bytes
                j = i + c + 2
                out += d[i + 1 : j]
                op += c + 1
                i = j
            else:  # back-reference: length (c >> 5) + 2, or 9 + next byte; distance 13 bits + 1
                if c < 224:
                    length = base[c]
                    start = op - hi[c] - d[i + 1]
                    i += 2
                else:
                    length = 9 + d[i + 1]
                    start = op - hi[c] - d[i + 2]
                    i += 3
                if start < 0:
                    raise InputError(
                        f"corrupt LZF stream: a back-reference at output byte {op} points {op - start} "
                        "bytes back, before the start of the data. The file is damaged; re-export it.",
                        source=source,
                    )
                dist = op - start
                if dist >= length:
                    out += out[start : start + length]
                else:  # overlapping copy: the last `dist` bytes repeat
                    out += (out[start:] * (length // dist + 1))[:length]
                op += length
            if op > size:  # stop: the rest cannot be data the caller expects
                break
    except IndexError:
        i = n + 1
    if i > n:
        raise InputError(
            f"corrupt LZF stream: its last run goes past the end of the {n}-byte stream. "
            "The file is truncated or damaged; re-export it.",
            source=source,
        )
    if op > size:
        raise InputError(
            f"corrupt LZF stream: it decodes to more than the {size} bytes declared (past them in the "
            f"run that ends at input byte {i} of {n}). The file is damaged; re-export it.",
            source=source,
        )
    if len(out) != size:
        raise InputError(
            f"LZF stream decompressed to {len(out)} bytes; the header declares {size}. "
            "The file is truncated or damaged; re-export it.",
            source=source,
        )
    return bytes(out)


def _literal_runs(seg: NDArray[np.uint8]) -> bytes:
    """Encode bytes as LZF literal runs of at most 32 bytes each."""
    n = len(seg)
    nfull, rem = divmod(n, 32)
    parts = []
    if nfull:
        blk = np.empty((nfull, 33), dtype=np.uint8)
        blk[:, 0] = 31
        blk[:, 1:] = seg[: nfull * 32].reshape(nfull, 32)
        parts.append(blk.tobytes())
    if rem:
        parts.append(bytes([rem - 1]) + seg[nfull * 32 :].tobytes())
    return b"".join(parts)


def lzf_compress(data: bytes, *, distance: int = 4, min_run: int = 8) -> bytes:
    """Compress bytes into a valid LZF stream.

    Literal runs, plus back-references of ``distance`` bytes wherever at least ``min_run``
    consecutive bytes equal the bytes ``distance`` positions earlier (runs of NaN points or
    constant 4-byte fields in PCD's column-major layout).  Not a general LZF matcher, but fast
    (vectorised) and never larger than ``len(data) · 33/32 + 1``.

    Parameters
    ----------
    data : bytes
        What to compress.
    distance : int, default 4
        Back-reference distance in bytes (1..8192).
    min_run : int, default 8
        Shortest repeat encoded as a back-reference (≥ 3).

    Returns
    -------
    bytes
        The LZF stream; :func:`lzf_decompress` restores ``data``.
    """
    if not 1 <= distance <= 8192:
        raise InputError(f"distance must be in 1..8192 bytes; got {distance}")
    if min_run < 3:
        raise InputError(f"min_run must be at least 3 (LZF's shortest match); got {min_run}")
    a = np.frombuffer(data, dtype=np.uint8)
    n = len(a)
    if n <= distance:
        return _literal_runs(a)
    eq = np.zeros(n, dtype=np.int8)
    eq[distance:] = a[distance:] == a[:-distance]
    d = np.diff(np.concatenate([[0], eq, [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    keep = (ends - starts) >= min_run
    starts, ends = starts[keep], ends[keep]
    off = distance - 1
    hi, lo = off >> 8, off & 0xFF
    full = bytes([(7 << 5) | hi, 255, lo])  # a 264-byte reference
    parts: list[bytes] = []
    pos = 0
    for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
        if s > pos:
            parts.append(_literal_runs(a[pos:s]))
        nfull, rem = divmod(e - s, 264)
        if nfull:
            parts.append(full * nfull)
        if rem >= 3:
            L = rem - 2
            if L < 7:
                parts.append(bytes([(L << 5) | hi, lo]))
            else:
                parts.append(bytes([(7 << 5) | hi, L - 7, lo]))
        elif rem:
            parts.append(_literal_runs(a[e - rem : e]))
        pos = e
    if pos < n:
        parts.append(_literal_runs(a[pos:]))
    return b"".join(parts)


# ------------------------------------------------------------------------------------ header
@dataclass(frozen=True, slots=True)
class _Header:
    fields: tuple[str, ...]
    sizes: tuple[int, ...]
    types: tuple[str, ...]
    counts: tuple[int, ...]
    width: int
    height: int
    viewpoint: tuple[float, ...]
    points: int
    data: str

    def dtypes(self) -> list[np.dtype[Any]]:
        return [np.dtype(f"<{_TYPE_CODES[t]}{s}") for t, s in zip(self.types, self.sizes, strict=True)]


def _parse_header(raw: bytes, src: str) -> tuple[_Header, int]:
    """Parse the header; return it and the byte offset where the data starts.

    A key this reader knows (:data:`_KEYS`; ``COLUMNS`` is PCD v0.5's ``FIELDS``) given on
    two lines is refused: PCL keeps the last, so two ``POINTS`` or ``FIELDS`` lines (a header
    edited by hand or concatenated) would silently decide the cloud.
    """
    pos = 0
    entries: dict[str, list[str]] = {}
    seen: dict[str, tuple[int, str]] = {}  # key: (line number, line)
    number = 0
    while True:
        nl = raw.find(b"\n", pos)
        if nl < 0:
            missing = [k for k in _REQUIRED if k not in entries]
            raise InputError(
                f"PCD header ends before a DATA line (missing {', '.join(missing) or 'DATA'}). "
                "Expected a PCD file with lines VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, "
                "VIEWPOINT, POINTS, DATA. The file is truncated or not a PCD file.",
                source=src,
            )
        try:
            line = raw[pos:nl].decode("ascii").strip()
        except UnicodeDecodeError:
            raise InputError(
                f"PCD header line at byte {pos} is not ASCII text; this is not a PCD file "
                "or its header is damaged.",
                source=src,
            ) from None
        pos = nl + 1
        number += 1
        if not line or line.startswith("#"):
            continue
        key, *vals = line.split()
        key = key.upper()
        if key == "COLUMNS":  # PCD v0.5 name for FIELDS
            key = "FIELDS"
        if key in seen and key in _KEYS:
            first, text = seen[key]
            raise InputError(
                f"PCD header gives {key} twice, on line {first} ({text!r}) and line {number} "
                f"({line!r}); one would silently replace the other. Remove the wrong line.",
                source=src,
            )
        seen[key] = (number, line)
        entries[key] = vals
        if key == "DATA":
            break
    missing = [k for k in _REQUIRED if k not in entries]
    if missing:
        raise InputError(
            f"PCD header is missing the required key(s) {', '.join(missing)}. Every PCD header needs "
            "FIELDS, SIZE, TYPE and DATA (and POINTS or WIDTH); fix the header.",
            source=src,
        )
    fields = tuple(entries["FIELDS"])
    nf = len(fields)
    twice = next((f for k, f in enumerate(fields) if f != "_" and f in fields[:k]), None)
    if twice is not None:
        raise InputError(
            f"PCD header FIELDS names {twice!r} twice (FIELDS {' '.join(fields)}); one of them would "
            "overwrite the other. Rename one (only the padding name _ may repeat).",
            source=src,
        )

    def ints(key: str, default: list[str] | None = None) -> tuple[int, ...]:
        vals = entries.get(key, default)
        if vals is None or len(vals) != nf:
            raise InputError(
                f"PCD header {key} must list {nf} values (one per field {' '.join(fields)}); "
                f"got {entries.get(key)}",
                source=src,
            )
        try:
            return tuple(int(v) for v in vals)
        except ValueError:
            raise InputError(f"PCD header {key} must be integers; got {vals}", source=src) from None

    sizes = ints("SIZE")
    counts = ints("COUNT", ["1"] * nf)
    types = tuple(t.upper() for t in entries["TYPE"])
    if len(types) != nf:
        raise InputError(
            f"PCD header TYPE must list {nf} values (one per field); got {entries['TYPE']}", source=src
        )
    for name, t, s in zip(fields, types, sizes, strict=True):
        if t not in _VALID_SIZES or s not in _VALID_SIZES[t]:
            raise InputError(
                f"PCD field {name!r} has TYPE {t} SIZE {s}; supported are I and U with SIZE 1, 2, 4, 8 "
                "and F with SIZE 4 or 8. Convert the field to a supported type.",
                source=src,
            )
    if any(c < 1 for c in counts):
        raise InputError(f"PCD header COUNT values must be ≥ 1; got {counts}", source=src)

    def one_int(key: str) -> int | None:
        if key not in entries:
            return None
        vals = entries[key]
        if len(vals) != 1 or not re.fullmatch(r"\d+", vals[0]):
            raise InputError(f"PCD header {key} must be one non-negative integer; got {vals}", source=src)
        return int(vals[0])

    width, height, points = one_int("WIDTH"), one_int("HEIGHT"), one_int("POINTS")
    if width is None and points is None:
        raise InputError(
            "PCD header is missing the required key POINTS (and WIDTH); add POINTS <n>.", source=src
        )
    if height is None:
        height = 1
    if points is None:
        points = (width or 0) * height
        if points == 0:  # PCL always writes POINTS, POINTS 0 for an empty cloud
            raise InputError(
                f"PCD header has no POINTS line and WIDTH × HEIGHT = {width} × {height} = 0 points; "
                "PCL writes an empty cloud with POINTS 0, so a WIDTH or HEIGHT of 0 without it is most "
                "likely a damaged header. Fix WIDTH and HEIGHT, or add POINTS 0 if the cloud is meant "
                "to be empty.",
                source=src,
            )
    if width is None:
        width = points // max(height, 1)
    if points != width * height:
        raise InputError(
            f"PCD header POINTS {points} does not equal WIDTH × HEIGHT = {width} × {height} = "
            f"{width * height}. Fix the header so that the counts agree.",
            source=src,
        )
    vp_vals = entries.get("VIEWPOINT", ["0", "0", "0", "1", "0", "0", "0"])
    try:
        viewpoint = tuple(float(v) for v in vp_vals)
    except ValueError:
        viewpoint = ()
    if len(viewpoint) != 7:
        raise InputError(
            f"PCD header VIEWPOINT must be 7 numbers (tx ty tz qw qx qy qz); got {vp_vals}", source=src
        )
    data = entries["DATA"][0].lower() if entries["DATA"] else ""
    if data not in ("ascii", "binary", "binary_compressed"):
        raise InputError(
            f"PCD DATA must be ascii, binary or binary_compressed; got {entries['DATA']}", source=src
        )
    header = _Header(fields, sizes, types, counts, width, height, viewpoint, points, data)
    return header, pos


# ------------------------------------------------------------------------------------- read
def _read_columns(header: _Header, body: bytes, src: str) -> list[NDArray[Any]]:
    """One (n, count) array per field, in the field's own dtype."""
    n = header.points
    dts = header.dtypes()
    widths = [s * c for s, c in zip(header.sizes, header.counts, strict=True)]
    rec = sum(widths)
    if header.data == "binary":
        need = n * rec
        if len(body) < need:
            raise InputError(
                f"PCD binary data is {len(body)} bytes; {n} points × {rec} bytes = {need} were declared. "
                "The file is truncated; re-export it.",
                source=src,
            )
        st = np.dtype([(f"f{i}", dt, (c,)) for i, (dt, c) in enumerate(zip(dts, header.counts, strict=True))])
        arr = np.frombuffer(body, dtype=st, count=n)  # bytes after: PCL's page slack (module docstring)
        return [np.ascontiguousarray(arr[f"f{i}"]) for i in range(len(dts))]
    if header.data == "binary_compressed":
        if len(body) < 8:
            raise InputError(
                f"PCD binary_compressed data is {len(body)} bytes, shorter than its 8-byte size header. "
                "The file is truncated; re-export it.",
                source=src,
            )
        csize, usize = struct.unpack("<II", body[:8])
        if len(body) - 8 < csize:
            raise InputError(
                f"PCD binary_compressed stream is {len(body) - 8} bytes; the header declares {csize}. "
                "The file is truncated; re-export it.",
                source=src,
            )
        # PCL leaves the padding fields _ out of the stream, Open3D keeps them: the size says which
        pad = sum(w for name, w in zip(header.fields, widths, strict=True) if name == "_")
        if usize != n * rec and not (pad and usize == n * (rec - pad)):
            unpadded = f", or {n * (rec - pad)} without the padding fields _," if pad else ""
            raise InputError(
                f"PCD binary_compressed declares {usize} uncompressed bytes; {n} points × {rec} bytes "
                f"= {n * rec}{unpadded} were expected from the header. The file is damaged; re-export it.",
                source=src,
            )
        stored = [usize == n * rec or name != "_" for name in header.fields]
        raw = lzf_decompress(body[8 : 8 + csize], usize, source=src) if usize else b""
        cols = []
        off = 0
        for dt, c, w, kept in zip(dts, header.counts, widths, stored, strict=True):
            if not kept:  # padding, dropped by read_pcd
                cols.append(np.zeros((n, c), dtype=dt))
                continue
            cols.append(np.frombuffer(raw, dtype=dt, count=n * c, offset=off).reshape(n, c))
            off += n * w
        return cols
    # ascii
    text = body.decode("ascii", errors="replace")
    lines = _point_lines(header, text, src)
    fast = _ascii_fast(header, text)
    if fast is not None:
        return fast
    total = sum(header.counts)
    tok = np.array([ln.split() for ln in lines], dtype=str).reshape(n, total)
    cols = []
    start = 0
    for name, dt, c, code in zip(header.fields, dts, header.counts, header.types, strict=True):
        t = tok[:, start : start + c]
        start += c
        if name in ("rgb", "rgba") and dt.kind == "f":
            cols.append(_ascii_packed_float(t, name, src).reshape(n, c))
            continue
        try:
            cols.append(_ascii_floats(t, dt) if dt.kind == "f" else _ascii_ints(t, dt))
        except (ValueError, OverflowError) as exc:
            values = t.ravel().tolist()
            shown = (
                exc.args[0]
                if isinstance(exc, _BadValue)
                else next((v for v in values if not is_number(v)), values[0])
            )
            line = values.index(shown) // c + 1
            why = "which is not such a number. Fix the data or the TYPE/SIZE line."
            if isinstance(exc, _OutOfRange):
                wider = (
                    " or store the field as TYPE F SIZE 8 (float64)"
                    if dt.itemsize == 4 and np.isfinite(float(shown))
                    else ""
                )
                why = (
                    f"which is beyond {dt.name}'s range (±{float(np.finfo(dt).max):.4g}) and would read "
                    f"as inf. Fix the value (write inf if an infinite value is meant){wider}."
                )
            raise InputError(
                f"PCD ascii field {name!r} is TYPE {code} SIZE {dt.itemsize} ({dt.name}) but holds "
                f"{shown!r} (point line {line}), {why}",
                source=src,
            ) from None
    return cols


def _point_lines(header: _Header, text: str, src: str) -> list[str]:
    """The point lines of ascii data, checked: one per point, each with one value per COUNT.

    A point line is a line that is neither blank nor a ``#`` comment; both ascii parsers rely
    on this one count, so they accept and refuse the same files.
    """
    n, total = header.points, sum(header.counts)
    lines = [ln for ln in text.splitlines() if ln and not ln.isspace()]
    if "#" in text:
        lines = [ln for ln in lines if not ln.lstrip().startswith("#")]
    if len(lines) != n:
        declared = f"{n} (POINTS {n}, WIDTH {header.width} × HEIGHT {header.height})"
        if len(lines) < n:
            why = "The file is truncated: re-export it"
        else:
            why = f"The first extra one is point line {n + 1}: remove the extra lines"
        raise InputError(
            f"PCD ascii data has {len(lines)} point lines; the header declares {declared}. {why}, or, "
            f"if the header's count is what is wrong, set POINTS (and WIDTH × HEIGHT) to {len(lines)}. "
            "Blank lines and # comment lines are not counted.",
            source=src,
        )
    if set(map(len, map(str.split, lines))) - {total}:
        bad = next(k for k, ln in enumerate(lines) if len(ln.split()) != total)
        raise InputError(
            f"PCD ascii point line {bad + 1} has {len(lines[bad].split())} values; {total} (the sum of "
            "COUNT) were expected. Each point is one line; fix or re-export the file.",
            source=src,
        )
    return lines


class _BadValue(ValueError):
    """An ascii value that does not fit its field's type; ``args[0]`` is the text."""


class _OutOfRange(_BadValue):
    """An ascii number beyond its float type's range (it would read as inf); ``args[0]`` is the text."""


_INF_WORDS = ("inf", "infinity")


def _overflowed(t: NDArray[np.str_], values: NDArray[Any]) -> NDArray[np.bool_]:
    """Where ``values``, read from the texts ``t``, are infinite though the text is no ``inf``.

    A literal beyond the type's range (``1e999`` in any float field, ``1e39`` in a float32
    one) reads as inf; an ``inf``/``Infinity`` (any case, any sign) is what the writer meant.
    """
    over = np.isinf(values)
    if over.any():
        words = np.char.lower(np.char.lstrip(t[over], "+-"))
        over[over] = ~np.isin(words, _INF_WORDS)
    return over


def _ascii_floats(t: NDArray[np.str_], dt: np.dtype[Any]) -> NDArray[Any]:
    """Ascii floats in type ``dt``; a number beyond its range is refused, not made inf.

    ``inf`` and ``nan`` as written stay inf and NaN.
    """
    try:
        f = t.astype(np.float64)
    except ValueError:
        values = t.ravel().tolist()
        raise _BadValue(next((v for v in values if not is_number(v)), values[0])) from None
    with np.errstate(over="ignore"):
        out = f.astype(dt)
    over = _overflowed(t, out)
    if np.any(over):
        raise _OutOfRange(str(t[over][0]))
    return out


def _ascii_ints(t: NDArray[np.str_], dt: np.dtype[Any]) -> NDArray[Any]:
    """Ascii integers in type ``dt``: whole, finite and within its range, never wrapped or cut."""
    if dt.itemsize == 8:  # float64 does not hold every 64-bit integer: parse as integers
        try:
            return t.astype(dt)  # ValueError for 2.5 or nan, OverflowError for -1 in U 8
        except (ValueError, OverflowError):
            info8 = np.iinfo(dt)
            for v in t.ravel().tolist():
                try:
                    ok = info8.min <= int(v) <= info8.max
                except ValueError:
                    ok = False
                if not ok:
                    raise _BadValue(v) from None
            raise
    f = t.astype(np.float64)
    bad = unfit_integers(f, dt)
    if np.any(bad):
        raise _BadValue(str(t[bad].ravel()[0]))
    return f.astype(dt)


def _ascii_fast(header: _Header, text: str) -> list[NDArray[Any]] | None:
    """Parse ascii data in C with ``np.fromstring`` when float64 holds every value exactly.

    Called after :func:`_point_lines` has checked the lines.  Returns None (use the
    line-by-line parser, which also words the errors) when a field is a 64-bit integer or a
    packed float colour, the data has comments, a float field holds an infinity (the text
    tells an ``inf`` from a number beyond the type's range), or ``np.fromstring`` reads another
    count of values than ``str.split`` did.
    """
    dts = header.dtypes()
    if "#" in text or any(
        (dt.kind in "iu" and dt.itemsize == 8) or (name in ("rgb", "rgba") and dt.kind == "f")
        for name, dt in zip(header.fields, dts, strict=True)
    ):
        return None
    n, total = header.points, sum(header.counts)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            flat = np.fromstring(text, dtype=np.float64, sep=" ")
        except (ValueError, DeprecationWarning):
            return None
    if flat.size != n * total:
        return None
    table = flat.reshape(n, total)
    cols = []
    start = 0
    for dt, c in zip(dts, header.counts, strict=True):
        part = table[:, start : start + c]
        start += c
        if dt.kind != "f":
            info = np.iinfo(dt)
            if not (
                np.all(part == np.round(part))
                and part.min(initial=0) >= info.min
                and part.max(initial=0) <= info.max
            ):
                return None
        with np.errstate(over="ignore"):
            cast = part.astype(dt)
        if dt.kind == "f" and np.any(np.isinf(cast)):
            return None  # inf, or a number beyond the type: the line-by-line parser tells them apart
        cols.append(cast)
    return cols


def _ascii_packed_float(t: NDArray[np.str_], name: str, src: str) -> NDArray[np.float32]:
    """Packed float rgb in ascii: PCL writes the uint32 bits as an integer, others the float.

    A ``nan`` cannot be read back: the float of an opaque colour (alpha 255, red ≥ 128) is a
    NaN, and its text keeps none of the bits (PCL before 1.8 wrote such files), so it is refused,
    as is an integer beyond 32 bits.
    """
    flat = t.ravel()
    out = np.empty(flat.shape, dtype=np.float32)
    is_int = np.char.isdigit(flat)
    try:
        if is_int.any():
            ints = flat[is_int].astype(np.uint64)  # OverflowError beyond 64 bits
            if ints.max() > 0xFFFFFFFF:
                raise _BadValue(str(flat[is_int][ints > 0xFFFFFFFF][0]))
            out[is_int] = ints.astype(np.uint32).view(np.float32)
        if (~is_int).any():
            texts = flat[~is_int]
            with np.errstate(over="ignore"):
                floats = texts.astype(np.float64).astype(np.float32)
            over = _overflowed(texts, floats)
            if over.any():
                raise _OutOfRange(str(texts[over][0]))
            out[~is_int] = floats
    except (ValueError, OverflowError) as exc:
        shown = (
            exc.args[0]
            if isinstance(exc, _BadValue)
            else next(str(v) for v in flat if not is_number(v) or (v.isdigit() and int(v) > 0xFFFFFFFF))
        )
        if isinstance(exc, _OutOfRange):
            line = flat.tolist().index(shown) // t.shape[1] + 1
            why = f" (point line {line}), a float beyond float32's range (it would read as inf), so no colour"
        else:
            why = ", which is not a 32-bit colour"
        raise InputError(
            f"PCD ascii field {name!r} (a packed 0xAARRGGBB colour) holds {shown!r}{why}. Fix the "
            "data or re-export the file.",
            source=src,
        ) from None
    lost = np.isnan(out) & ~is_int
    if lost.any():
        first = int(np.flatnonzero(lost)[0]) // t.shape[1]
        raise InputError(
            f"PCD ascii field {name!r} is a packed float colour, but {int(lost.sum())} of {flat.size} "
            f"values (first at point line {first + 1}) are nan: the float of an opaque colour is a NaN "
            "and its text keeps none of the colour's bits (old PCL versions wrote such files). "
            "Re-export the cloud as binary, or with PCL 1.8 or later (rgb as an integer); or remove "
            "the rgb field from FIELDS/SIZE/TYPE/COUNT and the data to read the points without colour.",
            source=src,
        )
    return out


def read_pcd(path: str | os.PathLike[str]) -> PointCloud:
    """Read a PCD file (v0.5–v0.7; ascii, binary or binary_compressed).

    Parameters
    ----------
    path : str or path-like
        The ``.pcd`` file.

    Returns
    -------
    PointCloud
        ``points`` (H, W, 3) for an organised cloud (HEIGHT > 1, NaN for missing points) or
        (n, 3) otherwise, in the file's units (PCL: metres); ``colors`` uint8 RGB from an
        ``rgb``/``rgba`` field; ``normals`` from ``normal_x/y/z``; ``fields`` with every other
        field (shape (..., COUNT) when COUNT > 1) and ``alpha`` for ``rgba``; ``viewpoint``
        (tx ty tz qw qx qy qz).

    Raises
    ------
    InputError
        If the file cannot be read, the header lacks a required key, gives a key twice or
        declares an unknown TYPE/SIZE or inconsistent counts (among them no POINTS line and a
        WIDTH × HEIGHT of 0: an empty cloud says POINTS 0, as PCL writes it), or the data is
        shorter than declared or corrupt;
        for ascii data, if a value is no number of its field's type (an integer out of range
        or with a fraction, a float beyond its type's range such as ``1e999``, which would
        read as inf: the line is named).  ``inf``, ``-inf`` and ``nan`` as written are kept.
    """
    src = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read the PCD file ({exc.strerror}); check the path.", source=src) from None
    header, start = _parse_header(raw, src)
    cols = _read_columns(header, raw[start:], src)
    lead: tuple[int, ...] = (header.height, header.width) if header.height > 1 else (header.points,)
    by_name: dict[str, NDArray[Any]] = {}
    for name, col, c in zip(header.fields, cols, header.counts, strict=True):
        if name == "_":
            continue
        by_name[name] = col.reshape(*lead, c) if c > 1 else col.reshape(lead)
    for axis in "xyz":
        if axis not in by_name:
            raise InputError(
                f"PCD file has no {axis!r} field (FIELDS {' '.join(header.fields)}); "
                "a point cloud needs x, y and z.",
                source=src,
            )
    points = np.stack([by_name.pop(a).astype(np.float64) for a in "xyz"], axis=-1)
    normals = None
    if all(k in by_name for k in _NORMAL_NAMES):
        normals = np.stack([by_name.pop(k).astype(np.float64) for k in _NORMAL_NAMES], axis=-1)
    colors = None
    fields: dict[str, NDArray[Any]] = {}
    for key in ("rgba", "rgb"):
        if key in by_name and colors is None:
            col = by_name.pop(key)
            if col.ndim != len(lead) or col.dtype.itemsize != 4:
                raise InputError(
                    f"PCD field {key!r} must be one 4-byte value per point (packed 0xAARRGGBB); "
                    f"got dtype {col.dtype} and COUNT {col.shape[len(lead) :] or 1}",
                    source=src,
                )
            packed = np.ascontiguousarray(col).view(np.uint32)
            colors = np.stack([(packed >> 16) & 0xFF, (packed >> 8) & 0xFF, packed & 0xFF], axis=-1).astype(
                np.uint8
            )
            if key == "rgba":
                if "alpha" in by_name:
                    raise InputError(
                        "PCD file has both an 'rgba' and an 'alpha' field; the alpha channel of rgba "
                        "is returned as fields['alpha'], so one would overwrite the other. Rename "
                        "the alpha field in FIELDS.",
                        source=src,
                    )
                fields["alpha"] = (packed >> 24).astype(np.uint8)
    for k, v in by_name.items():
        fields[k] = np.array(v)
    return PointCloud(
        points=points,
        colors=colors,
        normals=normals,
        fields=fields,
        viewpoint=np.array(header.viewpoint, dtype=np.float64),
    )


# ------------------------------------------------------------------------------------ write
def _pcd_type(dt: np.dtype[Any], name: str) -> tuple[str, int]:
    if dt.kind == "b":
        return "U", 1
    code = {"i": "I", "u": "U", "f": "F"}.get(dt.kind)
    if code is not None and dt.itemsize in _VALID_SIZES[code]:
        return code, dt.itemsize
    raise InputError(
        f"field {name!r} has dtype {dt}, which PCD cannot store; use an integer type or float32/float64"
    )


def write_pcd(
    path: str | os.PathLike[str],
    cloud: PointCloud,
    *,
    data: Literal["binary_compressed", "binary", "ascii"] = "binary_compressed",
    points_dtype: Literal["float32", "float64"] = "float32",
) -> None:
    """Write a point cloud as PCD v0.7.

    Parameters
    ----------
    path : str or path-like
        Output ``.pcd`` file.
    cloud : PointCloud
        Organised clouds are written with HEIGHT > 1 (NaN points kept), unorganised with
        HEIGHT 1.
    data : {"binary_compressed", "binary", "ascii"}, default "binary_compressed"
        Encoding.
    points_dtype : {"float32", "float64"}, default "float32"
        Type of x y z (and normals). float32 is what PCL's point types use; choose float64 for a
        lossless round trip of double-precision coordinates.

    Notes
    -----
    Colours are written as ``rgb`` (TYPE U, alpha byte 255) or, when ``fields["alpha"]`` exists,
    as ``rgba`` with that alpha.  Other fields keep their dtype; a field of shape (..., k) is
    written with COUNT k.

    Raises
    ------
    InputError
        For an unknown ``data`` encoding or a field dtype PCD cannot store.
    """
    if data not in ("binary_compressed", "binary", "ascii"):
        raise InputError(f"data must be 'binary_compressed', 'binary' or 'ascii'; got {data!r}")
    if points_dtype not in ("float32", "float64"):
        raise InputError(f"points_dtype must be 'float32' or 'float64'; got {points_dtype!r}")
    lead = cloud.shape
    n = int(np.prod(lead))
    pdt = np.dtype(points_dtype)
    names: list[str] = []
    cols: list[NDArray[Any]] = []  # each (n, count)
    pts = cloud.points.reshape(n, 3).astype(pdt)
    for i, a in enumerate("xyz"):
        names.append(a)
        cols.append(pts[:, i : i + 1])
    if cloud.normals is not None:
        nrm = cloud.normals.reshape(n, 3).astype(pdt)
        for i, a in enumerate(_NORMAL_NAMES):
            names.append(a)
            cols.append(nrm[:, i : i + 1])
    extra = dict(cloud.fields)
    if cloud.colors is not None:
        c = cloud.colors.reshape(n, 3).astype(np.uint32)
        alpha = extra.pop("alpha", None)
        a32 = np.full(n, 255, np.uint32) if alpha is None else np.asarray(alpha).reshape(n).astype(np.uint32)
        packed = (a32 << 24) | (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]
        names.append("rgb" if alpha is None else "rgba")
        cols.append(packed.reshape(n, 1))
    for k, v in extra.items():
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", k):
            raise InputError(f"field name {k!r} cannot be written to PCD; use letters, digits and _")
        arr = np.asarray(v)
        arr = arr.astype(np.uint8) if arr.dtype.kind == "b" else arr
        names.append(k)
        cols.append(arr.reshape(n, -1))
    types, sizes = zip(*(_pcd_type(c.dtype, nm) for c, nm in zip(cols, names, strict=True)), strict=True)
    counts = [c.shape[1] for c in cols]
    height, width = (lead[0], lead[1]) if len(lead) == 2 else (1, n)
    vp = " ".join(f"{v:.17g}" for v in cloud.viewpoint)
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\n"
        "VERSION 0.7\n"
        f"FIELDS {' '.join(names)}\n"
        f"SIZE {' '.join(map(str, sizes))}\n"
        f"TYPE {' '.join(types)}\n"
        f"COUNT {' '.join(map(str, counts))}\n"
        f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT {vp}\nPOINTS {n}\nDATA {data}\n"
    ).encode("ascii")
    cols = [np.ascontiguousarray(c.astype(c.dtype.newbyteorder("<"))) for c in cols]
    if data == "ascii":
        body = ascii_rows(cols)
    elif data == "binary":
        st = np.dtype([(f"f{i}", c.dtype, (c.shape[1],)) for i, c in enumerate(cols)])
        rec = np.empty(n, dtype=st)
        for i, c in enumerate(cols):
            rec[f"f{i}"] = c
        body = rec.tobytes()
    else:
        raw = b"".join(c.tobytes() for c in cols)  # column-major: fields one after another
        comp = lzf_compress(raw)
        body = struct.pack("<II", len(comp), len(raw)) + comp
    Path(path).write_bytes(header + body)
