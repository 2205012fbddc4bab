"""Wavefront OBJ (+ MTL) reader and writer for triangle meshes.

Reads ``v`` (optionally ``v x y z r g b``), ``vt``, ``vn``, ``f`` with ``v``, ``v/vt``,
``v//vn`` and ``v/vt/vn`` corners (negative, relative indices too), fan-triangulates polygons,
and follows ``mtllib`` / ``usemtl`` (file names may hold spaces; ``map_Kd``'s texture options
such as ``-s 1 1 1`` are skipped).  A material's ``map_Kd`` texture is read with OpenCV and
converted to RGB; its ``Kd`` becomes the vertex colour of the vertices its faces use when no
material has a texture.  Normals are parsed but not kept (a :class:`TriangleMesh` derives
them).

A texture file that the ``.mtl`` names but that does not exist is not an error: the geometry
is loaded without texture and a :class:`UserWarning` names the missing file.  When ``usemtl``
sections use different textures, the first is kept and a warning is emitted (a
:class:`TriangleMesh` holds one texture).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvrec.data._ascii import is_number
from mvrec.errors import InputError
from mvrec.geometry.mesh import TriangleMesh

__all__ = ["material_libraries", "read_obj", "texture_file", "write_obj"]

#: MTL texture options and how many arguments each takes (the MTL spec; ``-o``, ``-s`` and
#: ``-t`` take one to three numbers, the others exactly this many).
_MAP_OPTIONS = {
    "-blendu": 1, "-blendv": 1, "-cc": 1, "-clamp": 1, "-boost": 1, "-texres": 1,
    "-imfchan": 1, "-bm": 1, "-type": 1, "-mm": 2, "-o": 3, "-s": 3, "-t": 3,
}  # fmt: skip


def texture_file(statement: str, folder: Path) -> Path:
    """The file a ``map_Kd`` statement names, under ``folder`` (the ``.mtl``'s).

    ``statement`` is the line after ``map_Kd``.  The texture options before the name (``-s 1 1
    1``, ``-mm 0 1``, ``-clamp on`` …) are skipped; the rest of the line is the name, spaces
    included (``map_Kd my texture.png``).
    """
    tokens = statement.split()
    i = 0
    while i < len(tokens) - 1 and tokens[i] in _MAP_OPTIONS:
        n = _MAP_OPTIONS[tokens[i]]
        i += 1
        if tokens[i - 1] in ("-o", "-s", "-t"):  # one to three numbers
            k = 0
            while k < n and i < len(tokens) - 1 and is_number(tokens[i]):
                i, k = i + 1, k + 1
        else:
            i = min(i + n, len(tokens) - 1)
    return folder / " ".join(tokens[i:])


def material_libraries(statement: str, folder: Path) -> list[Path]:
    """The files an ``mtllib`` statement names, under ``folder`` (the ``.obj``'s).

    The spec separates several libraries by spaces; a name with spaces (``mtllib my
    model.mtl``) is taken whole when that file exists.
    """
    whole = folder / " ".join(statement.split())
    if whole.is_file():
        return [whole]
    return [folder / name for name in statement.split()]


@dataclass(slots=True)
class _Material:
    kd: tuple[float, float, float] | None = None
    map_kd: Path | None = None


def _read_mtl(path: Path, obj_src: str) -> dict[str, _Material]:
    mats: dict[str, _Material] = {}
    try:
        text = path.read_text(encoding="utf-8-sig", errors="replace")
    except OSError:
        warnings.warn(
            f"{obj_src}: material library {path} named by mtllib does not exist; "
            "loading the geometry without materials.",
            stacklevel=3,
        )
        return mats
    cur: _Material | None = None
    for ln in text.splitlines():
        tok = ln.split()
        if not tok or tok[0].startswith("#"):
            continue
        key = tok[0]
        if key == "newmtl":
            cur = mats.setdefault(" ".join(tok[1:]), _Material())
        elif cur is None:
            continue
        elif key == "Kd" and len(tok) >= 4:
            try:
                cur.kd = (float(tok[1]), float(tok[2]), float(tok[3]))
            except ValueError:
                raise InputError(f"Kd must be three numbers; got {ln!r}", source=str(path)) from None
        elif key == "map_Kd" and len(tok) >= 2:
            cur.map_kd = texture_file(ln.split(None, 1)[1], path.parent)
    return mats


def _logical_lines(text: str) -> list[tuple[int, str]]:
    """(number of its first line, text) of each statement: a line ending in ``\\`` goes on in
    the next (the OBJ format's line continuation)."""
    out: list[tuple[int, str]] = []
    start, parts = 0, list[str]()
    for lineno, ln in enumerate(text.splitlines(), start=1):
        if not parts:
            start = lineno
        stripped = ln.rstrip()
        if stripped.endswith("\\"):
            parts.append(stripped[:-1])
            continue
        parts.append(ln)
        out.append((start, " ".join(parts)))
        parts = []
    if parts:
        out.append((start, " ".join(parts)))
    return out


def _index(tok: str, n: int, what: str, src: str, line: int) -> int:
    try:
        i = int(tok)
    except ValueError:
        raise InputError(f"line {line}: {what} index {tok!r} is not an integer", source=src) from None
    j = i - 1 if i > 0 else n + i
    if i == 0 or not 0 <= j < n:
        raise InputError(
            f"line {line}: {what} index {i} is out of range; {n} {what}s are defined before it "
            "(OBJ indices start at 1; negative ones count back from the last).",
            source=src,
        )
    return j


def read_obj(path: str | os.PathLike[str]) -> TriangleMesh:
    """Read a Wavefront OBJ mesh, with its material's texture or diffuse colour.

    Parameters
    ----------
    path : str or path-like
        The ``.obj`` file; ``mtllib`` files and textures are looked up next to it.

    Returns
    -------
    TriangleMesh
        Vertices as in the file (its units; YCB: metres), fan-triangulated faces,
        ``triangle_uvs`` when every face corner has a ``vt``, ``texture`` (RGB) from the first
        material with a readable ``map_Kd``, or ``vertex_colors`` from ``Kd`` / ``v x y z r g b``
        when there is no texture.

    Raises
    ------
    InputError
        If the file cannot be read, has no vertices or faces, or has a malformed line or an
        out-of-range index.

    Warns
    -----
    UserWarning
        If a texture or material library named by the file does not exist, or several
        different textures are used.
    """
    src = str(path)
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as exc:
        raise InputError(f"cannot read the OBJ file ({exc.strerror}); check the path.", source=src) from None
    verts: list[list[float]] = []
    vcols: list[list[float]] = []
    uvs: list[list[float]] = []
    n_normals = 0
    tri_v: list[tuple[int, int, int]] = []
    tri_t: list[tuple[int, int, int] | None] = []
    tri_mat: list[str | None] = []
    mats: dict[str, _Material] = {}
    cur_mat: str | None = None
    for lineno, ln in _logical_lines(text):
        if not ln or ln[0] == "#":
            continue
        tok = ln.split()
        if not tok:
            continue
        key = tok[0]
        try:
            if key == "v":
                vals = [float(t) for t in tok[1:]]
                if len(vals) < 3:
                    raise ValueError
                verts.append(vals[:3])
                if len(vals) >= 6:
                    vcols.append(vals[3:6])
            elif key == "vt":
                vals = [float(t) for t in tok[1:3]]
                if len(vals) < 1:
                    raise ValueError
                uvs.append(vals if len(vals) == 2 else [vals[0], 0.0])
            elif key == "vn":
                n_normals += 1
            elif key == "f":
                corners = tok[1:]
                if len(corners) < 3:
                    raise InputError(
                        f"line {lineno}: a face needs at least 3 corners; got {ln!r}", source=src
                    )
                vi: list[int] = []
                ti: list[int] = []
                for c in corners:
                    parts = c.split("/")
                    vi.append(_index(parts[0], len(verts), "vertex", src, lineno))
                    if len(parts) > 1 and parts[1]:
                        ti.append(_index(parts[1], len(uvs), "texture coordinate", src, lineno))
                    if len(parts) > 2 and parts[2]:
                        _index(parts[2], n_normals, "normal", src, lineno)
                has_t = len(ti) == len(vi)
                for j in range(1, len(vi) - 1):
                    tri_v.append((vi[0], vi[j], vi[j + 1]))
                    tri_t.append((ti[0], ti[j], ti[j + 1]) if has_t else None)
                    tri_mat.append(cur_mat)
            elif key == "mtllib" and len(tok) >= 2:
                for lib in material_libraries(ln.split(None, 1)[1], p.parent):
                    mats.update(_read_mtl(lib, src))
            elif key == "usemtl":
                cur_mat = " ".join(tok[1:])
        except InputError:
            raise
        except ValueError:
            raise InputError(
                f"line {lineno}: expected numbers in {key!r} line; got {ln!r}. Fix the file.", source=src
            ) from None
    if not verts:
        raise InputError("OBJ file has no vertices ('v' lines); it holds no mesh.", source=src)
    if not tri_v:
        raise InputError("OBJ file has no faces ('f' lines); it is not a mesh.", source=src)
    V = np.asarray(verts, dtype=np.float64)
    F = np.asarray(tri_v, dtype=np.int64)
    all_uv = all(t is not None for t in tri_t)
    triangle_uvs = None
    if all_uv and uvs:
        T = np.asarray(tri_t, dtype=np.int64)
        triangle_uvs = np.asarray(uvs, dtype=np.float64)[T]
    texture = _texture(mats, tri_mat, src) if triangle_uvs is not None else None
    vertex_colors = None
    if texture is None:
        if len(vcols) == len(verts):
            vertex_colors = np.asarray(vcols, dtype=np.float64)
            if not np.all((vertex_colors >= 0.0) & (vertex_colors <= 1.0)):
                k = int(np.flatnonzero(~np.all((vertex_colors >= 0.0) & (vertex_colors <= 1.0), axis=1))[0])
                raise InputError(
                    f"vertex {k + 1} has the colour {vcols[k]}; 'v x y z r g b' colours must lie in "
                    "[0, 1] (they would have to be clipped). Divide 0..255 colours by 255.",
                    source=src,
                )
        elif any(m is not None and mats.get(m, _Material()).kd is not None for m in set(tri_mat)):
            vertex_colors = _kd_colors(mats, tri_mat, F, len(V))
    return TriangleMesh(
        vertices=V, triangles=F, triangle_uvs=triangle_uvs, texture=texture, vertex_colors=vertex_colors
    )


def _texture(mats: dict[str, _Material], tri_mat: list[str | None], src: str) -> NDArray[np.uint8] | None:
    used: list[Path] = []
    for name in dict.fromkeys(tri_mat):  # in order of first use
        m = mats.get(name) if name is not None else None
        if m is not None and m.map_kd is not None and m.map_kd not in used:
            used.append(m.map_kd)
    if not used:
        return None
    if len(used) > 1:
        warnings.warn(
            f"{src}: materials use {len(used)} different textures ({', '.join(u.name for u in used)}); "
            f"a TriangleMesh holds one, so only {used[0].name} is kept.",
            stacklevel=3,
        )
    tex_path = used[0]
    if not tex_path.is_file():
        warnings.warn(
            f"{src}: texture file {tex_path} named in the material library does not exist; "
            "loading the geometry without texture.",
            stacklevel=3,
        )
        return None
    import cv2

    img = cv2.imread(str(tex_path), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(
            f"texture {tex_path} exists but OpenCV cannot read it; convert it to PNG or JPEG.", source=src
        )
    return np.ascontiguousarray(img[:, :, ::-1])


def _kd_colors(
    mats: dict[str, _Material], tri_mat: list[str | None], F: NDArray[np.int64], n: int
) -> NDArray[np.float64]:
    """Per-vertex colour from the Kd of the faces' materials (the last face to use a vertex wins)."""
    kd = np.full((len(F), 3), 0.5)
    for k, name in enumerate(tri_mat):
        m = mats.get(name) if name is not None else None
        if m is not None and m.kd is not None:
            kd[k] = m.kd
    cols = np.full((n, 3), 0.5)
    cols[F.reshape(-1)] = np.repeat(kd, 3, axis=0)
    return np.clip(cols, 0.0, 1.0)


def _fmt_rows(a: NDArray[Any], prefix: str) -> str:
    if a.size == 0:
        return ""
    body = np.char.mod("%.17g", a.astype(np.float64))
    return "\n".join(prefix + " ".join(r) for r in body.tolist()) + "\n"


def write_obj(path: str | os.PathLike[str], mesh: TriangleMesh) -> None:
    """Write a mesh as Wavefront OBJ.

    With a texture, ``<stem>.mtl`` and ``<stem>.png`` are written next to the file and faces
    carry ``v/vt`` corners (one ``vt`` per triangle corner).  Vertex colours, when there is no
    texture, are written as ``v x y z r g b`` (read by Open3D, MeshLab and :func:`read_obj`).
    Coordinates are written with 17 significant digits, so a round trip is exact.

    Parameters
    ----------
    path : str or path-like
        Output ``.obj`` file; with a texture, ``<stem>.mtl`` and ``<stem>.png`` are written
        next to it (existing files of those names are overwritten).
    mesh : TriangleMesh
        The mesh, in the units it is to be stored in (mvrec: metres).

    Raises
    ------
    InputError
        If ``mesh`` is not a :class:`TriangleMesh`.
    """
    if not isinstance(mesh, TriangleMesh):
        raise InputError(f"mesh must be a TriangleMesh; got {type(mesh).__name__}")
    p = Path(path)
    lines = ["# written by mvrec\n"]
    if mesh.texture is not None:
        import cv2

        mtl, png = p.with_suffix(".mtl"), p.with_suffix(".png")
        cv2.imwrite(str(png), np.ascontiguousarray(mesh.texture[:, :, ::-1]))
        mtl.write_text(
            f"newmtl material_0\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd {png.name}\n", encoding="utf-8"
        )
        lines.append(f"mtllib {mtl.name}\n")
    if mesh.vertex_colors is not None and mesh.texture is None:
        lines.append(_fmt_rows(np.concatenate([mesh.vertices, mesh.vertex_colors], axis=1), "v "))
    else:
        lines.append(_fmt_rows(mesh.vertices, "v "))
    F = mesh.triangles + 1
    if mesh.triangle_uvs is not None:
        lines.append(_fmt_rows(mesh.triangle_uvs.reshape(-1, 2), "vt "))
        if mesh.texture is not None:
            lines.append("usemtl material_0\n")
        T = np.arange(1, 3 * len(F) + 1).reshape(-1, 3)
        corners = np.char.add(np.char.add(F.astype(str), "/"), T.astype(str))
        lines.append("\n".join("f " + " ".join(r) for r in corners.tolist()) + ("\n" if len(F) else ""))
    else:
        lines.append("\n".join("f " + " ".join(r) for r in F.astype(str).tolist()) + ("\n" if len(F) else ""))
    p.write_text("".join(lines), encoding="utf-8")
