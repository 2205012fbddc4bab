"""Text rows for the ASCII variants of PCD and PLY, shared by both writers."""

from __future__ import annotations

from typing import Any

from numpy.typing import NDArray

__all__ = ["ascii_rows"]


def ascii_rows(columns: list[NDArray[Any]]) -> bytes:
    """One line per point from (n, k) column blocks, space-separated.

    Floats get enough digits to read back exactly (9 for float32, 17 for float64); integers
    are written as integers.
    """
    fmts: list[str] = []
    lists: list[list[Any]] = []
    for c in columns:
        for j in range(c.shape[1]):
            if c.dtype.kind == "f":
                fmts.append("%.9g" if c.dtype.itemsize == 4 else "%.17g")
            else:
                fmts.append("%d")
            lists.append(c[:, j].tolist())
    if not lists or not lists[0]:
        return b""
    row = " ".join(fmts)
    return ("\n".join(map(row.__mod__, zip(*lists, strict=True))) + "\n").encode("ascii")
