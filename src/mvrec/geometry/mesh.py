"""Triangle meshes and point clouds as frozen numpy values.

Open3D objects are mutable and not picklable, so mvrec keeps geometry in these two frozen
dataclasses and converts to Open3D at the point of use (:meth:`TriangleMesh.to_open3d`,
:meth:`PointCloud.to_open3d`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import as_rng, check_array, check_count, check_transform, readonly
from mvrec._typing import FloatArray, Points3D
from mvrec.errors import InputError

__all__ = ["PointCloud", "TriangleMesh"]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TriangleMesh:
    """A triangle mesh with optional texture coordinates, colours and part labels.

    Attributes
    ----------
    vertices : ndarray, shape (n_vertices, 3), float64
        Vertex positions in metres, in the mesh's own frame.
    triangles : ndarray, shape (n_triangles, 3), int64
        Vertex indices of each triangle, counter-clockwise seen from outside.
    triangle_uvs : ndarray, shape (n_triangles, 3, 2), float64, optional
        Texture coordinates (u right, v up, in [0, 1]) of each triangle corner.
    texture : ndarray, shape (H, W, 3), uint8, optional
        Texture image (row 0 is the top, i.e. v = 1).
    vertex_colors : ndarray, shape (n_vertices, 3), float64 in [0, 1], optional
        Used where there is no texture.
    triangle_parts : ndarray, shape (n_triangles,), int64, optional
        Index into ``part_names`` of the part each triangle belongs to.
    part_names : tuple of str
        Names of the labelled parts (empty when the mesh has no parts).
    """

    vertices: FloatArray
    triangles: np.ndarray
    triangle_uvs: FloatArray | None = None
    texture: np.ndarray | None = None
    vertex_colors: FloatArray | None = None
    triangle_parts: np.ndarray | None = None
    part_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        v = check_array(self.vertices, "vertices", shape=(None, 3), finite=True)
        f = check_array(self.triangles, "triangles", shape=(None, 3), dtype=np.int64)
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise InputError(f"triangles index vertices 0..{len(v) - 1}; got indices {f.min()}..{f.max()}")
        object.__setattr__(self, "vertices", readonly(v))
        object.__setattr__(self, "triangles", readonly(f))
        if self.triangle_uvs is not None:
            uv = check_array(self.triangle_uvs, "triangle_uvs", shape=(len(f), 3, 2), finite=True)
            object.__setattr__(self, "triangle_uvs", readonly(uv))
        if self.texture is not None:
            tex = np.asarray(self.texture)
            if tex.ndim != 3 or tex.shape[2] != 3 or tex.dtype != np.uint8:
                raise InputError(f"texture must be an (H, W, 3) uint8 image; got {tex.shape} {tex.dtype}")
            if self.triangle_uvs is None:
                raise InputError("texture needs triangle_uvs; pass both or neither")
            object.__setattr__(self, "texture", readonly(tex))
        if self.vertex_colors is not None:
            c = check_array(self.vertex_colors, "vertex_colors", shape=(len(v), 3), finite=True)
            if c.size and (c.min() < 0 or c.max() > 1):
                raise InputError(f"vertex_colors must lie in [0, 1]; got {c.min():.3g}..{c.max():.3g}")
            object.__setattr__(self, "vertex_colors", readonly(c))
        if self.triangle_parts is not None:
            p = check_array(self.triangle_parts, "triangle_parts", shape=(len(f),), dtype=np.int64)
            if p.size and (p.min() < 0 or p.max() >= len(self.part_names)):
                raise InputError(
                    f"triangle_parts must index part_names (0..{len(self.part_names) - 1}); "
                    f"got {p.min()}..{p.max()}"
                )
            object.__setattr__(self, "triangle_parts", readonly(p))
        object.__setattr__(self, "part_names", tuple(str(n) for n in self.part_names))

    # ------------------------------------------------------------------ derived values
    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    @property
    def bounds(self) -> FloatArray:
        """(2, 3) array: min and max corner of the axis-aligned bounding box (metres)."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    @property
    def extent(self) -> FloatArray:
        """(3,) size of the bounding box (metres)."""
        b = self.bounds
        return np.asarray(b[1] - b[0], dtype=np.float64)

    @property
    def diameter(self) -> float:
        """Largest distance between two vertices (metres), as BOP's models_info defines it.

        Computed exactly on the convex hull's vertices.
        """
        from scipy.spatial import ConvexHull, QhullError
        from scipy.spatial.distance import pdist

        v = self.vertices
        with contextlib.suppress(QhullError, ValueError):
            v = v[ConvexHull(v).vertices]
        return float(pdist(v).max()) if len(v) > 1 else 0.0

    def triangle_normals(self) -> FloatArray:
        """(n_triangles, 3) unit face normals (right-hand rule on the vertex order)."""
        a, b, c = (self.vertices[self.triangles[:, i]] for i in range(3))
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n, axis=1, keepdims=True)
        return np.asarray(n / np.where(norm > 0, norm, 1.0), dtype=np.float64)

    def triangle_areas(self) -> FloatArray:
        """(n_triangles,) triangle areas in m²."""
        a, b, c = (self.vertices[self.triangles[:, i]] for i in range(3))
        return np.asarray(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1), dtype=np.float64)

    def content_hash(self) -> str:
        """SHA-256 of every array and name, so a changed mesh never matches a stale cache."""
        h = hashlib.sha256()
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            h.update(f.name.encode())
            if isinstance(val, np.ndarray):
                h.update(str(val.dtype).encode() + str(val.shape).encode())
                h.update(np.ascontiguousarray(val).tobytes())
            else:
                h.update(repr(val).encode())
        return h.hexdigest()

    # ------------------------------------------------------------------ new meshes
    def transformed(self, T_new_old: ArrayLike) -> TriangleMesh:
        """The mesh moved into another frame by the rigid transform ``T_new_old`` (a pose).

        Raises
        ------
        InputError
            If ``T_new_old`` is not rigid (:func:`mvrec._checks.check_transform`): a scaled,
            sheared, reflected or projective matrix would change the object's size or turn its
            triangles inside out.  For a change of units, scale the vertices themselves, e.g.
            ``dataclasses.replace(mesh, vertices=mesh.vertices * 0.001)`` for millimetres.
        """
        T = check_transform(T_new_old, "T_new_old")
        v = self.vertices @ T[:3, :3].T + T[:3, 3]
        return dataclasses.replace(self, vertices=v)

    def part(self, name: str) -> TriangleMesh:
        """The sub-mesh of one labelled part (texture and colours kept)."""
        if name not in self.part_names or self.triangle_parts is None:
            raise InputError(f"part {name!r} not in this mesh; it has parts {list(self.part_names)}")
        keep = self.triangle_parts == self.part_names.index(name)
        return self._subset(keep)

    def _subset(self, keep_triangles: np.ndarray) -> TriangleMesh:
        tri = self.triangles[keep_triangles]
        used, inverse = np.unique(tri, return_inverse=True)
        return TriangleMesh(
            vertices=self.vertices[used],
            triangles=inverse.reshape(-1, 3),
            triangle_uvs=None if self.triangle_uvs is None else self.triangle_uvs[keep_triangles],
            texture=self.texture,
            vertex_colors=None if self.vertex_colors is None else self.vertex_colors[used],
            triangle_parts=None if self.triangle_parts is None else self.triangle_parts[keep_triangles],
            part_names=self.part_names,
        )

    @staticmethod
    def concatenate(meshes: list[TriangleMesh]) -> TriangleMesh:
        """Join meshes into one; part names are merged by name.

        Textures cannot be merged: all inputs must share one texture array or have none.
        """
        if not meshes:
            raise InputError("concatenate needs at least one mesh; got an empty list")
        names: list[str] = []
        for m in meshes:
            for n in m.part_names:
                if n not in names:
                    names.append(n)
        has_parts = any(m.triangle_parts is not None for m in meshes)
        textures = [m.texture for m in meshes]
        tex0 = textures[0]
        if any((t is None) != (tex0 is None) or (t is not None and t is not tex0) for t in textures):
            raise InputError("concatenate: meshes must share one texture array or all have none")
        offset = 0
        verts, tris, uvs, cols, parts = [], [], [], [], []
        for m in meshes:
            verts.append(m.vertices)
            tris.append(m.triangles + offset)
            offset += m.n_vertices
            if m.triangle_uvs is not None:
                uvs.append(m.triangle_uvs)
            cols.append(m.vertex_colors if m.vertex_colors is not None else np.full((m.n_vertices, 3), 0.5))
            if has_parts:
                if m.triangle_parts is None:
                    raise InputError("concatenate: either all meshes have part labels or none")
                remap = np.array([names.index(n) for n in m.part_names], dtype=np.int64)
                parts.append(remap[m.triangle_parts] if len(remap) else m.triangle_parts)
        any_colors = any(m.vertex_colors is not None for m in meshes)
        return TriangleMesh(
            vertices=np.concatenate(verts),
            triangles=np.concatenate(tris),
            triangle_uvs=np.concatenate(uvs) if tex0 is not None else None,
            texture=tex0,
            vertex_colors=np.concatenate(cols) if any_colors else None,
            triangle_parts=np.concatenate(parts) if has_parts else None,
            part_names=tuple(names) if has_parts else (),
        )

    def sample_points(
        self, n: int, *, rng: np.random.Generator | int | None = None
    ) -> tuple[Points3D, FloatArray]:
        """Sample ``n`` points uniformly by area; returns (points, face normals), each (n, 3)."""
        n = check_count(n, "n")
        rng = as_rng(rng)
        areas = self.triangle_areas()
        if areas.sum() <= 0:
            raise InputError("cannot sample a mesh whose triangles all have zero area")
        idx = rng.choice(len(areas), size=n, p=areas / areas.sum())
        r1, r2 = rng.random(n), rng.random(n)
        s = np.sqrt(r1)
        a, b, c = (self.vertices[self.triangles[idx, i]] for i in range(3))
        pts = (1 - s)[:, None] * a + (s * (1 - r2))[:, None] * b + (s * r2)[:, None] * c
        return pts, self.triangle_normals()[idx]

    def to_open3d(self) -> Any:
        """Convert to ``open3d.geometry.TriangleMesh`` (legacy), with colours and UVs."""
        import open3d as o3d

        # Open3D refuses read-only arrays, and this value's arrays are read-only: pass copies.
        m = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(np.array(self.vertices, dtype=np.float64)),
            o3d.utility.Vector3iVector(np.array(self.triangles, dtype=np.int32)),
        )
        if self.vertex_colors is not None:
            m.vertex_colors = o3d.utility.Vector3dVector(np.array(self.vertex_colors, dtype=np.float64))
        if self.triangle_uvs is not None:
            m.triangle_uvs = o3d.utility.Vector2dVector(
                np.array(self.triangle_uvs, dtype=np.float64).reshape(-1, 2)
            )
        m.compute_vertex_normals()
        return m


NO_VIEWPOINT = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
"""PCD's default ``VIEWPOINT`` (origin, identity rotation: tx ty tz qw qx qy qz): no sensor pose recorded."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PointCloud:
    """A point cloud, organised (H, W, 3) with NaN for missing points, or unorganised (n, 3).

    Attributes
    ----------
    points : ndarray, shape (n, 3) or (H, W, 3), float64
        Positions in metres.
    colors : ndarray, same leading shape, 3, uint8, optional
        RGB colours.
    normals : ndarray, same shape as points, float64, optional
        Unit normals.
    fields : dict of str to ndarray
        Any other per-point field (e.g. ``label``, ``alpha``, ``intensity``), same leading shape.
    viewpoint : ndarray, shape (7,), float64
        Sensor pose as in PCD: tx ty tz qw qx qy qz.
    """

    points: FloatArray
    colors: np.ndarray | None = None
    normals: FloatArray | None = None
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    viewpoint: FloatArray = field(default_factory=lambda: np.array(NO_VIEWPOINT, dtype=np.float64))

    def __post_init__(self) -> None:
        p = np.asarray(self.points, dtype=np.float64)
        if not (p.ndim in (2, 3) and p.shape[-1] == 3):
            raise InputError(f"points must have shape (n, 3) or (H, W, 3); got {p.shape}")
        object.__setattr__(self, "points", readonly(p))
        lead = p.shape[:-1]
        if self.colors is not None:
            c = np.asarray(self.colors)
            if c.shape != (*lead, 3) or c.dtype != np.uint8:
                raise InputError(f"colors must be uint8 with shape {(*lead, 3)}; got {c.dtype} {c.shape}")
            object.__setattr__(self, "colors", readonly(c))
        if self.normals is not None:
            n = check_array(self.normals, "normals", shape=(*lead, 3))
            object.__setattr__(self, "normals", readonly(n))
        fields = {}
        for k, v in self.fields.items():
            a = np.asarray(v)
            if a.shape[: len(lead)] != lead:
                raise InputError(f"field {k!r} must have leading shape {lead}; got {a.shape}")
            fields[str(k)] = readonly(a)
        object.__setattr__(self, "fields", fields)
        vp = check_array(self.viewpoint, "viewpoint", shape=(7,), finite=True)
        object.__setattr__(self, "viewpoint", readonly(vp))

    @property
    def is_organized(self) -> bool:
        return bool(self.points.ndim == 3)

    @property
    def has_viewpoint(self) -> bool:
        """Whether the cloud records a sensor pose: ``viewpoint`` is not :data:`NO_VIEWPOINT`,
        which a PCD file holds by default and a PLY file (which has no viewpoint) is given."""
        return bool(np.any(self.viewpoint != NO_VIEWPOINT))

    @property
    def shape(self) -> tuple[int, ...]:
        """(H, W) for an organised cloud, (n,) otherwise."""
        return tuple(self.points.shape[:-1])

    @property
    def finite_mask(self) -> np.ndarray:
        """Boolean mask (leading shape) of points whose coordinates are all finite."""
        return np.asarray(np.all(np.isfinite(self.points), axis=-1))

    def __len__(self) -> int:
        return int(np.prod(self.shape))

    def finite(self) -> PointCloud:
        """An unorganised cloud of the finite points only (all fields kept)."""
        m = self.finite_mask
        return PointCloud(
            points=self.points[m],
            colors=None if self.colors is None else self.colors[m],
            normals=None if self.normals is None else self.normals[m],
            fields={k: v[m] for k, v in self.fields.items()},
            viewpoint=self.viewpoint,
        )

    def transformed(self, T_new_old: ArrayLike) -> PointCloud:
        """The cloud moved into another frame by the rigid transform ``T_new_old`` (normals
        rotated, NaN kept).

        Raises
        ------
        InputError
            If ``T_new_old`` is not rigid (:func:`mvrec._checks.check_transform`): its rotation
            part is what turns the normals, which a scaled or sheared matrix would leave
            non-unit or no longer normal.  For a change of units, scale the points themselves.
        """
        T = check_transform(T_new_old, "T_new_old")
        pts = self.points @ T[:3, :3].T + T[:3, 3]
        nrm = None if self.normals is None else self.normals @ T[:3, :3].T
        return dataclasses.replace(self, points=pts, normals=nrm)

    def to_open3d(self) -> Any:
        """Convert the finite points to ``open3d.geometry.PointCloud`` (legacy)."""
        import open3d as o3d

        f = self.finite()
        # Copies: Open3D refuses the read-only arrays this value holds.
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(f.points, dtype=np.float64)))
        if f.colors is not None:
            pc.colors = o3d.utility.Vector3dVector(f.colors.astype(np.float64) / 255.0)
        if f.normals is not None:
            pc.normals = o3d.utility.Vector3dVector(np.array(f.normals, dtype=np.float64))
        return pc
