"""The ASCII variants of PCD and PLY: text rows for both writers, integer checks for both readers."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ascii_rows", "is_number", "unfit_integers"]


def is_number(text: str) -> bool:
    """Whether ``text`` reads as a Python float (``nan`` and ``inf`` too)."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def unfit_integers(values: NDArray[np.float64], dt: np.dtype[Any]) -> NDArray[np.bool_]:
    """Where ascii ``values`` (parsed as float64) are no value of integer type ``dt``.

    Not finite, not whole, or outside ``dt``'s range: a plain cast would wrap 300 to 44 in a
    uint8, cut 2.7 to 2, or turn NaN into 0, without a word.
    """
    info = np.iinfo(dt)
    return ~np.isfinite(values) | (values != np.round(values)) | (values < info.min) | (values > info.max)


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
