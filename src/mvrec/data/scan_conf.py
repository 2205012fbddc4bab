"""Stanford range-scan registration files (``bun.conf``).

Lines are ``camera tx ty tz qx qy qz qw`` (the viewer's camera; kept but not needed) and
``bmesh <file> tx ty tz qx qy qz qw``, one per scan.  The convention was verified on the Stanford
bunny (``../shared/data/stanford_bunny_scans/PROVENANCE.md``): with R from the quaternion read as
(x, y, z, w), a scan point maps to the common frame as ``p_world = Rᵀ · p_scan + t``, i.e.
``T_world_scan = [[Rᵀ, t], [0, 1]]``.  Reading it as ``R · p + t`` misplaces six of the ten
bunny scans by 16–130 mm.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mvrec._typing import Transform
from mvrec.errors import InputError

__all__ = ["ScanConf", "read_scan_conf"]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ScanConf:
    """The registration of a set of range scans.

    Attributes
    ----------
    T_world_scan : dict of scan file name to (4, 4) array
        Pose of each scan in the common frame, metres.
    camera : (4, 4) array or None
        The ``camera`` line as the same kind of transform, if present.
    folder : Path
        Folder of the conf file; scan names are relative to it.
    """

    T_world_scan: dict[str, Transform] = field(default_factory=dict)
    camera: Transform | None = None
    folder: Path = Path()

    def path_of(self, scan: str) -> Path:
        """Full path of a scan named in the file."""
        return self.folder / scan


def _transform(values: list[str], path: str, lineno: int) -> Transform:
    try:
        tx, ty, tz, qx, qy, qz, qw = (float(v) for v in values)
    except ValueError:
        raise InputError(
            f"line {lineno}: expected 7 numbers 'tx ty tz qx qy qz qw'; got {' '.join(values)!r}", source=path
        ) from None
    q = np.array([qx, qy, qz, qw])
    if not np.all(np.isfinite(q)) or not np.all(np.isfinite([tx, ty, tz])) or np.linalg.norm(q) < 1e-9:
        raise InputError(f"line {lineno}: pose must be finite with a non-zero quaternion", source=path)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(q / np.linalg.norm(q)).as_matrix().T  # p_world = Rᵀ p_scan + t
    T[:3, 3] = (tx, ty, tz)
    return T


def read_scan_conf(path: str | os.PathLike[str]) -> ScanConf:
    """Read a Stanford ``.conf`` registration file.

    Parameters
    ----------
    path : str or path-like
        The ``.conf`` file; scan names are relative to its folder, translations in the
        scans' units (the bunny: metres).

    Raises
    ------
    InputError
        Unreadable file, an unknown keyword, a line with the wrong number of values, a scan
        registered twice, no scans.
    """
    src = str(path)
    try:
        lines = Path(path).read_text(encoding="ascii").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the registration file ({exc})", source=src) from None
    poses: dict[str, Transform] = {}
    first_line: dict[str, int] = {}
    camera = None
    for lineno, line in enumerate(lines, start=1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if parts[0] == "camera" and len(parts) == 8:
            camera = _transform(parts[1:], src, lineno)
        elif parts[0] == "bmesh" and len(parts) == 9:
            if parts[1] in poses:
                raise InputError(
                    f"line {lineno}: scan {parts[1]!r} is registered a second time (line "
                    f"{first_line[parts[1]]} gave its pose); keep one 'bmesh' line per scan",
                    source=src,
                )
            first_line[parts[1]] = lineno
            poses[parts[1]] = _transform(parts[2:], src, lineno)
        else:
            raise InputError(
                f"line {lineno}: expected 'camera tx ty tz qx qy qz qw' or 'bmesh FILE tx ty tz qx qy qz qw'; "
                f"got {line.strip()!r}",
                source=src,
            )
    if not poses:
        raise InputError("no 'bmesh' line: the file registers no scan", source=src)
    return ScanConf(T_world_scan=poses, camera=camera, folder=Path(path).parent)
