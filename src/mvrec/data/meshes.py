"""Read and write triangle meshes by file suffix (``.ply``, ``.obj``)."""

from __future__ import annotations

import os
from pathlib import Path

from mvrec.data.obj import read_obj, write_obj
from mvrec.data.ply import read_ply_mesh, write_ply
from mvrec.errors import InputError
from mvrec.geometry.mesh import TriangleMesh

__all__ = ["MESH_SUFFIXES", "read_mesh", "write_mesh"]

MESH_SUFFIXES = (".obj", ".ply")
"""File suffixes :func:`read_mesh` and :func:`write_mesh` understand (case-insensitive)."""


def _suffix(path: str | os.PathLike[str]) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(
            f"unknown mesh file type {suffix or '(no suffix)'!r}; expected one of "
            f"{', '.join(MESH_SUFFIXES)}. Convert the mesh (e.g. with MeshLab) or rename the file.",
            source=str(path),
        )
    return suffix


def read_mesh(path: str | os.PathLike[str]) -> TriangleMesh:
    """Read a triangle mesh from a ``.ply`` or ``.obj`` file.

    Parameters
    ----------
    path : str or path-like
        A ``.ply`` or ``.obj`` file (suffix case-insensitive); vertices in the file's units.

    Raises
    ------
    InputError
        For an unknown suffix, or whatever :func:`~mvrec.data.ply.read_ply_mesh` /
        :func:`~mvrec.data.obj.read_obj` reports.
    """
    if _suffix(path) == ".ply":
        return read_ply_mesh(path)
    return read_obj(path)


def write_mesh(path: str | os.PathLike[str], mesh: TriangleMesh, *, binary: bool = True) -> None:
    """Write a triangle mesh to a ``.ply`` (binary unless ``binary=False``) or ``.obj`` file.

    Parameters
    ----------
    path : str or path-like
        Output ``.ply`` or ``.obj`` file (suffix case-insensitive); textures are written next
        to it.
    mesh : TriangleMesh
        The mesh, in the units it is to be stored in (mvrec: metres).
    binary : bool, default True
        PLY only: binary little-endian, or ascii; ignored for OBJ.

    Raises
    ------
    InputError
        For an unknown suffix or a value that is not a :class:`TriangleMesh`.
    """
    suffix = _suffix(path)
    if not isinstance(mesh, TriangleMesh):
        raise InputError(f"mesh must be a TriangleMesh; got {type(mesh).__name__}", source=str(path))
    if suffix == ".ply":
        write_ply(path, mesh, binary=binary)
    else:
        write_obj(path, mesh)
