"""CPU renderer: RGB, depth, instance and part masks, and BOP-style visibility.

The answer is what Open3D's :class:`open3d.t.geometry.RaycastingScene` (Embree) gives for one
ray through the centre of every pixel: the first hit gives depth, the hit triangle and the
barycentric coordinates of the hit inside it, from which the colour (texture or vertex
colours, Lambertian shading) and the labels are looked up with vectorised numpy.  Two methods
find the first hits (``Renderer(method=...)``):

* ``"hybrid"`` (default): every triangle is rasterised in numpy (:mod:`mvrec.sim._raster`:
  the same ray–triangle test, solved per image row in double precision), and Embree rays are
  cast only through the pixel centres that lie within 0.01 px of some triangle edge, where the
  two tests could disagree (~0.5 % of the pixels).  Back faces of closed meshes are skipped
  while the camera is outside the mesh's bounding box (they are never a first hit then).
* ``"raycast"``: one Embree ray per pixel; the reference.

They agree up to floating-point detail: on the benchmark scene masks and visibility counts are
identical, depth differs by ≤ 1.1·10⁻⁵ m (Embree's single precision at grazing incidence; the
rasteriser matches a float64 intersection there) and colours by at most one level except at a
handful of texel edges (``tests/sim/test_render_hybrid.py``).

Pixel convention (the same as :func:`mvrec.geometry.points_from_depth`): pixel centres sit at
integer (u, v) = (column, row); the ray through pixel (u, v) has the camera-frame direction
``((u - cx) / fx, (v - cy) / fy, 1)``.  Because that direction has z = 1, the hit distance in
units of the direction is the depth along the optical axis (not the ray length).

Visibility follows BOP's ``scene_gt_info`` (Hodaň et al., BOP toolkit ``calc_gt_info``):
``px_count_all`` is the number of pixels of the object rendered alone, ``px_count_visib`` the
number where it is the first surface, ``visible_fraction = px_count_visib / px_count_all``
(0 when the object covers no pixel).  "Rendered alone" is computed without a second full
render.  Hybrid: the object's silhouette is the union of its rasterised fragments and its
visible pixels; only its edge-band pixels that hit something else first are tested against a
scene holding the object alone.  Ray cast: a pixel whose first hit is the object itself is in
its mask, a pixel whose ray misses everything is not, and the remaining rays inside the
object's projected bounding box are tested against the object alone (in its own frame, so
moving the object never rebuilds that scene).  Pass ``visibility=`` only the ids that need it
(:func:`mvrec.sim.simulate` leaves out the background floor).

Cost (:func:`mvrec.sim.bench.bench_render`, 640×480, 10 objects on a table on a floor, one
core of a 2-core Xeon VM): Embree's ``cast_rays`` costs 100–350 ns per ray here (74 ns even
when every ray misses: Open3D's per-ray overhead), 40–60 ms per frame for all pixels; the
hybrid method's rasterisation (~430 k fragments, ~57 k row spans) takes 16–25 ms and its
~1.5 k edge rays ~1.5 ms.  A whole frame with visibility and the sensor model takes 31–53 ms
of CPU time with "hybrid" (median of 30–60 frames; the spread is the load of the shared VM),
a quarter less than before the changes below when both are timed frame by frame alternately
(median ratio 0.75), and 121–129 ms with "raycast".  The per-pixel colour work runs over the hit pixels, or over the whole frame
when at least 75 % of it is hit (no gathers, no scatter); visible counts and boxes come from
the runs of equal labels along rows, and each object's silhouette "rendered alone" is
counted inside its projected bounding box only.  Per-triangle flat shading is one 12-byte
gather per pixel.  Rebuilding the scene for moved objects
(:meth:`Renderer.with_poses`) costs 8–18 ms for 8–24 k triangles.  Textures are sampled by one
``cv2.remap`` on an atlas of all textures; rotations use ``cv2.transform`` (numpy's BLAS
matmul on (n, 3) arrays was ten times slower and kept BLAS threads spinning).

Written by hand because Open3D's ray caster returns hits only and no maintained library
rasterises into numpy with exactness bands; shading, texturing and the ground-truth
bookkeeping are mvrec's.
"""

from __future__ import annotations

import time
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvrec._checks import check_array, check_finite, check_transform, readonly
from mvrec._typing import DepthImage, Image, Transform
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, TriangleMesh

__all__ = [
    "MAX_INSTANCE_ID",
    "MAX_PARTS",
    "InstanceVisibility",
    "RenderInstance",
    "RenderResult",
    "Renderer",
    "render_instances",
]

MAX_PARTS = 999
"""Most labelled parts per mesh: part labels are ``instance_id * 1000 + part_index + 1``."""
MAX_INSTANCE_ID = (2**31 - 1) // 1000 - 1
"""Largest instance id whose part labels still fit in int32."""

_INVALID = np.uint32(0xFFFFFFFF)
_DEFAULT_GREY = 0.7


def _tensor(a: np.ndarray) -> Any:
    """Zero-copy Open3D tensor of a C-contiguous array."""
    import open3d as o3d

    return o3d.core.Tensor.from_numpy(np.ascontiguousarray(a))


def _transform(points: NDArray[np.float32], M: NDArray[Any]) -> NDArray[np.float32]:
    """(n, 3) float32 points times an (m, 3) or (m, 4) matrix (affine), → (n, m) float32.

    OpenCV's ``transform`` instead of ``@``: numpy's BLAS matmul on tall-thin arrays is ten
    times slower here and leaves BLAS threads spinning on other cores.
    """
    import cv2

    pts = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 1, 3)
    M = np.asarray(M, dtype=np.float64)
    if len(pts) == 0:
        return np.zeros((0, M.shape[0]), dtype=np.float32)
    out = cv2.transform(pts, M)
    return np.asarray(out.reshape(len(pts), -1))


def _row_dots(a: NDArray[np.float32], b: NDArray[np.float32]) -> NDArray[np.float32]:
    """Row-wise dot products of two (n, 3) float32 arrays (OpenCV: 4× faster than einsum)."""
    import cv2

    if len(a) == 0:
        return np.zeros(0, dtype=np.float32)
    prod = cv2.multiply(np.ascontiguousarray(a).reshape(-1, 1, 3), np.ascontiguousarray(b).reshape(-1, 1, 3))
    return np.asarray(cv2.transform(prod, np.ones((1, 3))).reshape(-1))


def _bbox_empty() -> tuple[int, int, int, int]:
    return (-1, -1, -1, -1)


# ---------------------------------------------------------------------------- public values
@dataclass(frozen=True, slots=True, eq=False)
class RenderInstance:
    """One object placed in the world for rendering.

    Parameters
    ----------
    instance_id : int
        Label of the object in ``instance_mask``; ≥ 1 (0 is background), unique per scene,
        at most :data:`MAX_INSTANCE_ID`.
    mesh : TriangleMesh
        Surface in the object frame (metres), with optional texture, colours and parts
        (at most :data:`MAX_PARTS`).
    T_world_obj : (4, 4) array
        Rigid pose of the object in the world.

    Raises
    ------
    InputError
        On a non-integer or out-of-range id, a mesh of the wrong type or with too many
        parts, or a non-rigid transform.
    """

    instance_id: int
    mesh: TriangleMesh
    T_world_obj: Transform

    def __post_init__(self) -> None:
        iid = self.instance_id
        if isinstance(iid, bool) or not isinstance(iid, int | np.integer):
            raise InputError(f"instance_id must be an int ≥ 1; got {type(iid).__name__} {iid!r}")
        if not 1 <= int(iid) <= MAX_INSTANCE_ID:
            raise InputError(
                f"instance_id must be in 1..{MAX_INSTANCE_ID} (0 is the background label); got {iid}"
            )
        object.__setattr__(self, "instance_id", int(iid))
        if not isinstance(self.mesh, TriangleMesh):
            raise InputError(
                f"mesh of instance {iid} must be a mvrec.geometry.TriangleMesh; got {type(self.mesh).__name__}"
            )
        if len(self.mesh.part_names) > MAX_PARTS:
            raise InputError(
                f"mesh of instance {iid} has {len(self.mesh.part_names)} parts; at most {MAX_PARTS} fit "
                "the part label instance_id*1000 + part + 1"
            )
        T = check_transform(self.T_world_obj, f"T_world_obj of instance {iid}")
        object.__setattr__(self, "T_world_obj", readonly(T))


@dataclass(frozen=True, slots=True)
class InstanceVisibility:
    """Per-instance ground truth of one rendered frame (BOP ``scene_gt_info`` fields).

    Attributes
    ----------
    instance_id : int
    px_count_all : int or None
        Pixels of the object rendered alone (inside the image); None if the frame was
        rendered with ``visibility=False``.
    px_count_visib : int
        Pixels where the object is the first surface.
    visible_fraction : float or None
        ``px_count_visib / px_count_all`` (BOP's ``visib_fract``), 0.0 when
        ``px_count_all == 0``; None with ``visibility=False``.
    bbox_obj : tuple of 4 int or None
        ``(x, y, w, h)`` in pixels of the object's silhouette rendered alone.  Like BOP it may
        extend beyond the image when the object is entirely in front of the camera (computed
        from the projected vertices); otherwise it is the bounding box of the in-image mask.
        ``(-1, -1, -1, -1)`` when empty; None with ``visibility=False``.
    bbox_visib : tuple of 4 int
        ``(x, y, w, h)`` of the visible pixels, ``(-1, -1, -1, -1)`` when none.
    """

    instance_id: int
    px_count_all: int | None
    px_count_visib: int
    visible_fraction: float | None
    bbox_obj: tuple[int, int, int, int] | None
    bbox_visib: tuple[int, int, int, int]


@dataclass(frozen=True, slots=True, eq=False)
class RenderResult:
    """One rendered frame.  All arrays are read-only.

    Attributes
    ----------
    rgb : (H, W, 3) uint8
        Shaded colour image.
    depth : (H, W) float32
        Depth along the optical axis z in metres; 0 where the ray hits nothing.
    instance_mask : (H, W) int32
        Instance id of the first surface, 0 = background.
    part_mask : (H, W) int32
        ``instance_id * 1000 + part_index + 1`` of the first surface, 0 where there is no
        surface or the mesh has no parts.
    visibility : dict of int to InstanceVisibility
        Per instance id, in the renderer's instance order.
    timings : dict of str to float
        Seconds spent in each stage (``cast``, ``shade``, ``visibility``, ...).
    """

    rgb: Image
    depth: DepthImage
    instance_mask: NDArray[np.int32]
    part_mask: NDArray[np.int32]
    visibility: dict[int, InstanceVisibility]
    timings: dict[str, float] = field(default_factory=dict)


# ---------------------------------------------------------------------------- mesh data
class _MeshData:
    """Per-instance arrays in the object frame, shared by renderers that differ in poses only."""

    def __init__(self, instance_id: int, mesh: TriangleMesh) -> None:
        self.mesh = mesh
        self._alone: Any = None
        self._orientation: int | None = None
        self.vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float32)
        self.triangles = np.ascontiguousarray(mesh.triangles, dtype=np.uint32)
        n_tri = mesh.n_triangles
        if mesh.texture is not None and mesh.triangle_uvs is not None:
            self.uvs: NDArray[np.float32] | None = mesh.triangle_uvs.astype(np.float32)
            self.texture: NDArray[np.uint8] | None = np.ascontiguousarray(mesh.texture)
        else:
            self.uvs = None
            self.texture = None
        if mesh.vertex_colors is not None:
            corner = mesh.vertex_colors[mesh.triangles] * 255.0
        else:
            corner = np.full((n_tri, 3, 3), _DEFAULT_GREY * 255.0)
        self.corner_colors = corner.astype(np.float32)
        if mesh.triangle_parts is not None:
            self.part_labels = (instance_id * 1000 + mesh.triangle_parts + 1).astype(np.int32)
        else:
            self.part_labels = np.zeros(n_tri, dtype=np.int32)
        vn = np.zeros((mesh.n_vertices, 3))
        fn = np.cross(
            mesh.vertices[mesh.triangles[:, 1]] - mesh.vertices[mesh.triangles[:, 0]],
            mesh.vertices[mesh.triangles[:, 2]] - mesh.vertices[mesh.triangles[:, 0]],
        )  # area-weighted face normals
        for i in range(3):
            np.add.at(vn, mesh.triangles[:, i], fn)
        norm = np.linalg.norm(vn, axis=1, keepdims=True)
        self.vertex_normals = (vn / np.where(norm > 0, norm, 1.0)).astype(np.float32)

    @property
    def orientation(self) -> int:
        """+1 (−1) if the mesh is closed with outward (inward) faces, else 0 (computed once).

        Closed means every edge, after welding coincident vertices, is used exactly once in
        each direction; the orientation is the sign of the enclosed volume, which must agree
        over all connected components.  Back faces of such a mesh are never the first hit
        of a ray from outside its bounding box, so the rasteriser may skip them.
        """
        if self._orientation is None:
            self._orientation = _closed_orientation(self.vertices, self.triangles)
        return self._orientation

    def alone_scene(self, nthreads: int) -> Any:
        """A ray-casting scene with this mesh alone, in the object frame (built on first use)."""
        import open3d as o3d

        if self._alone is None:
            scene = o3d.t.geometry.RaycastingScene(nthreads=nthreads)
            scene.add_triangles(_tensor(self.vertices), _tensor(self.triangles))
            self._alone = scene
        return self._alone


def _closed_orientation(vertices: NDArray[np.float32], triangles: NDArray[np.uint32]) -> int:
    """+1 closed and outward, −1 closed and inward, 0 open, non-manifold or mixed."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if len(triangles) == 0:
        return 0
    v = np.asarray(vertices, dtype=np.float64)
    _, weld = np.unique(v, axis=0, return_inverse=True)
    t = weld.reshape(-1)[triangles.astype(np.intp)]
    if np.any((t[:, 0] == t[:, 1]) | (t[:, 1] == t[:, 2]) | (t[:, 0] == t[:, 2])):
        return 0
    nv = int(weld.max()) + 1
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    code = e[:, 0].astype(np.int64) * nv + e[:, 1]
    uniq, counts = np.unique(code, return_counts=True)
    if np.any(counts != 1) or not np.all(np.isin(e[:, 1].astype(np.int64) * nv + e[:, 0], uniq)):
        return 0
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(nv, nv))
    n_comp, label = connected_components(graph, directed=False)
    a, b, c = v[triangles[:, 0]], v[triangles[:, 1]], v[triangles[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c))
    comp = np.bincount(label[t[:, 0]], weights=vol, minlength=n_comp)
    if np.all(comp > 0):
        return 1
    if np.all(comp < 0):
        return -1
    return 0


# ---------------------------------------------------------------------------- renderer
def _normalise_background(background: ArrayLike) -> NDArray[np.float32]:
    bg = check_array(background, "background", finite=True)
    if bg.shape == (3,):
        bg = np.stack([bg, bg])
    if bg.shape != (2, 3):
        raise InputError(
            "background must be one RGB colour (3,) or a vertical gradient ((top RGB), (bottom RGB)) "
            f"with shape (2, 3), values 0..255; got shape {bg.shape}"
        )
    if bg.min() < 0 or bg.max() > 255:
        raise InputError(f"background values must lie in 0..255; got {bg.min():g}..{bg.max():g}")
    return bg.astype(np.float32)


class Renderer:
    """Ray-cast RGB-D renderer of a set of rigid, textured meshes.

    The scene is built once in the constructor; :meth:`render` can then be called for any
    number of cameras.  For objects that move, :meth:`with_poses` returns a renderer with new
    poses that shares all per-mesh data and rebuilds only the world scene (see
    ``build_seconds``).  Rendering does not change what a renderer draws, but it reuses
    internal buffers: use one renderer per thread.

    Parameters
    ----------
    instances : iterable of RenderInstance
        The objects.  Instance ids must be unique.
    ambient : float, default 0.35
        Ambient share of the shading, in [0, 1]: intensity = ambient + (1 − ambient)·max(0, n·l).
    light_dir_world : (3,) array, default (0.3, 0.2, 1.0)
        Direction from the surface towards the (directional) light, world frame; normalised
        here.  The default lights from above when the world z axis points up (mvrec's sim).
    background : (3,) or (2, 3) array, default ((205, 210, 220), (120, 120, 128))
        RGB in 0..255 where rays hit nothing: one colour, or a vertical gradient from the top
        row colour to the bottom row colour.
    texture_filter : {"nearest", "bilinear"}, default "bilinear"
        Texture lookup.  Texel (i, j) covers u ∈ [j/W, (j+1)/W], v ∈ [1 − (i+1)/H, 1 − i/H]
        (row 0 at v = 1); UVs outside [0, 1] are clamped.
    smooth_shading : bool, default False
        Interpolate area-weighted vertex normals instead of the flat triangle normal.
    nthreads : int, default 0
        Threads for Embree ray casting; 0 lets Open3D choose (all cores).  Use 1 for
        single-core figures.
    method : {"hybrid", "raycast"}, default "hybrid"
        How first hits are found.  "raycast" casts one Embree ray per pixel.  "hybrid"
        rasterises all triangles in numpy (:mod:`mvrec.sim._raster`) and casts Embree rays
        only through pixel centres within 0.01 px of a triangle edge, where the two tests
        could disagree; back faces of closed meshes are skipped while the camera is outside
        the mesh's bounding box.  Both give the same images up to floating-point detail
        (depth within ~10 µm, texture lookups within a rounding step, ties between
        coincident surfaces resolved either way); "hybrid" halves the frame time of the
        benchmark table scene (:func:`mvrec.sim.bench.bench_render`).

    Raises
    ------
    InputError
        On duplicated instance ids, items that are not :class:`RenderInstance`, or options
        out of range.
    """

    def __init__(
        self,
        instances: Iterable[RenderInstance],
        *,
        ambient: float = 0.35,
        light_dir_world: ArrayLike = (0.3, 0.2, 1.0),
        background: ArrayLike = ((205, 210, 220), (120, 120, 128)),
        texture_filter: str = "bilinear",
        smooth_shading: bool = False,
        nthreads: int = 0,
        method: str = "hybrid",
        _mesh_data: Mapping[int, _MeshData] | None = None,
    ) -> None:
        items = list(instances)
        for i, inst in enumerate(items):
            if not isinstance(inst, RenderInstance):
                raise InputError(f"instances[{i}] must be a RenderInstance; got {type(inst).__name__}")
        ids = [inst.instance_id for inst in items]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise InputError(f"instance ids must be unique; ids {dup} appear more than once")
        a = check_finite(ambient, "ambient")
        if not 0.0 <= a <= 1.0:
            raise InputError(f"ambient must lie in [0, 1]; got {ambient}")
        light = check_array(light_dir_world, "light_dir_world", shape=(3,), finite=True)
        if np.linalg.norm(light) < 1e-12:
            raise InputError("light_dir_world must be a non-zero vector")
        if texture_filter not in ("nearest", "bilinear"):
            raise InputError(f"texture_filter must be 'nearest' or 'bilinear'; got {texture_filter!r}")
        if isinstance(nthreads, bool) or not isinstance(nthreads, int | np.integer) or nthreads < 0:
            raise InputError(f"nthreads must be an int ≥ 0 (0 = automatic); got {nthreads!r}")
        if method not in ("hybrid", "raycast"):
            raise InputError(f"method must be 'hybrid' or 'raycast'; got {method!r}")
        self.method = method
        self.instances: tuple[RenderInstance, ...] = tuple(items)
        self.ambient = a
        self.light_dir_world = (light / np.linalg.norm(light)).astype(np.float32)
        self.background = _normalise_background(background)
        self.texture_filter = texture_filter
        self.smooth_shading = bool(smooth_shading)
        self.nthreads = int(nthreads)
        shared = dict(_mesh_data or {})
        self._data: list[_MeshData] = []
        for inst in items:
            d = shared.get(inst.instance_id)
            if d is None or d.mesh is not inst.mesh:  # never reuse data of another mesh
                d = _MeshData(inst.instance_id, inst.mesh)
            self._data.append(d)
        self._rays_cache: dict[CameraIntrinsics, NDArray[np.float32]] = {}
        self._bg_cache: dict[CameraIntrinsics, NDArray[np.uint8]] = {}
        self._dirs_xy_cache: dict[CameraIntrinsics, tuple[NDArray[np.float32], NDArray[np.float32]]] = {}
        self._rays_buf: dict[CameraIntrinsics, NDArray[np.float32]] = {}  # reused: not thread-safe
        self._cov_buf: dict[int, NDArray[np.bool_]] = {}  # all False between uses; not thread-safe
        t0 = time.perf_counter()
        self._build()
        self.build_seconds = time.perf_counter() - t0
        """Seconds spent building and committing the world scene (the cost of a pose change)."""

    # ------------------------------------------------------------------ construction
    def _build(self) -> None:
        import open3d as o3d

        n = len(self.instances)
        self._ids = np.array([i.instance_id for i in self.instances], dtype=np.int32)
        self._scene = o3d.t.geometry.RaycastingScene(nthreads=self.nthreads)
        tri_offset = np.zeros(n + 1, dtype=np.int64)
        normals_world = []
        v_worlds: list[NDArray[np.float32]] = []
        for k, (inst, d) in enumerate(zip(self.instances, self._data, strict=True)):
            T = inst.T_world_obj.astype(np.float32)
            v_world = _transform(d.vertices, T[:3])
            v_worlds.append(v_world)
            gid = self._scene.add_triangles(_tensor(v_world), _tensor(d.triangles))
            if gid != k:
                raise RuntimeError(f"Open3D returned geometry id {gid} for instance {k}; expected {k}")
            tri_offset[k + 1] = tri_offset[k] + len(d.triangles)
            if self.smooth_shading:
                normals_world.append(d.vertex_normals[d.mesh.triangles] @ T[:3, :3].T)
        # Commit the BVH now so that build cost is not charged to the first frame.
        self._scene.cast_rays(_tensor(np.zeros((1, 6), dtype=np.float32)), nthreads=self.nthreads)
        self._tri_instance = np.repeat(np.arange(n, dtype=np.int32), np.diff(tri_offset))
        self._build_raster_tables(v_worlds, tri_offset)
        cat = np.concatenate
        # Per-triangle tables, each with one sentinel row at the end for pixels that miss.
        zero = np.int32(0)
        self._ids = np.append(self._ids, zero)
        self._tri_offset = np.append(tri_offset[:-1], 0)
        self._part_labels = np.append(
            cat([d.part_labels for d in self._data] + [np.zeros(0, np.int32)]), zero
        )
        self._corner_colors = _affine_corners(
            cat([d.corner_colors for d in self._data] + [np.zeros((1, 3, 3), np.float32)])
        )
        self._corner_normals = (
            _affine_corners(cat([*normals_world, np.zeros((1, 3, 3))]).astype(np.float32))
            if normals_world
            else None
        )
        # Textures packed into one atlas image, so that a single cv2.remap call samples every
        # textured pixel.  Corner UVs are clamped to [0, 1] and stored as atlas pixel
        # coordinates (texel (i, j) covers u in [j/W, (j+1)/W], v in [1-(i+1)/H, 1-i/H], its
        # centre at j, i), which are linear in the UVs and so interpolate the same way.
        has_tex = np.array([d.texture is not None for d in self._data], dtype=bool)
        self._tri_textured = np.append(has_tex[self._tri_instance], True)  # sentinel: any
        self._all_textured = bool(has_tex.all())
        origin = np.zeros((n, 2), dtype=np.float32)
        size = np.ones((n, 2), dtype=np.float32)
        tiles = [(k, d.texture) for k, d in enumerate(self._data) if d.texture is not None]
        self._atlas = _pack_atlas(tiles, origin, size)
        self._any_texture = bool(tiles)
        xy = [np.zeros((1, 3, 2), dtype=np.float32)]  # sentinel appended last
        for k, d in enumerate(self._data):
            if d.uvs is None:
                xy.insert(-1, np.zeros((len(d.triangles), 3, 2), dtype=np.float32))
                continue
            uv = np.clip(d.uvs, 0.0, 1.0)
            c = np.empty_like(uv)
            c[..., 0] = uv[..., 0] * size[k, 0] - 0.5 + origin[k, 0]
            c[..., 1] = (1.0 - uv[..., 1]) * size[k, 1] - 0.5 + origin[k, 1]
            xy.insert(-1, c)
        self._corner_atlas_xy = _affine_corners(cat(xy))

    def _build_raster_tables(
        self, v_worlds: list[NDArray[np.float32]], tri_offset: NDArray[np.int64]
    ) -> None:
        """World-frame tables of the hybrid method: vertices, triangles, normals, bounds."""
        n = len(self.instances)
        vert_offset = np.zeros(n + 1, dtype=np.int64)
        vert_offset[1:] = np.cumsum([len(v) for v in v_worlds])
        self._vert_offset = vert_offset
        cat = np.concatenate
        self._v_world = cat([*v_worlds, np.zeros((0, 3), np.float32)]).astype(np.float64)
        self._tris = cat(
            [d.triangles.astype(np.intp) + vert_offset[k] for k, d in enumerate(self._data)]
            + [np.zeros((0, 3), np.intp)]
        )
        tv = self._v_world[self._tris]  # (T, 3, 3)
        nrm = np.cross(tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0])
        length = np.linalg.norm(nrm, axis=1)
        nrm /= np.where(length > 0, length, 1.0)[:, None]
        self._n_world = [np.ascontiguousarray(nrm[:, i]) for i in range(3)]
        self._n_dot_p0 = np.einsum("ij,ij->i", nrm, tv[:, 0])
        self._n_dot_l = nrm @ self.light_dir_world.astype(np.float64)
        orient = np.array([d.orientation for d in self._data] + [0], dtype=np.int8)
        self._tri_orient = orient[self._tri_instance]
        big = np.finfo(np.float64).max
        self._bounds = np.array(
            [
                [v.min(axis=0), v.max(axis=0)] if len(v) else [[big] * 3, [-big] * 3]
                for v in (self._v_world[vert_offset[k] : vert_offset[k + 1]] for k in range(n))
            ]
        ).reshape(n, 2, 3)
        self._tri_ids = np.append(self._ids[:n][self._tri_instance], np.int32(0))  # sentinel → 0

    def with_poses(self, poses: Mapping[int, ArrayLike]) -> Renderer:
        """A renderer with some objects moved; per-mesh data is shared, the scene rebuilt.

        Parameters
        ----------
        poses : mapping of instance id to (4, 4) T_world_obj
            New poses; instances not named keep theirs.

        Raises
        ------
        InputError
            On an unknown instance id or a non-rigid transform.
        """
        if not isinstance(poses, Mapping):
            raise InputError(
                "poses must be a mapping of instance id to a (4, 4) T_world_obj; got "
                f"{type(poses).__name__} (write {{instance_id: T_world_obj}})",
                source="poses",
            )
        known = {i.instance_id for i in self.instances}
        unknown = sorted(set(poses) - known)
        if unknown:
            raise InputError(f"with_poses: unknown instance ids {unknown}; this renderer has {sorted(known)}")
        insts = [
            RenderInstance(i.instance_id, i.mesh, np.asarray(poses[i.instance_id], dtype=np.float64))
            if i.instance_id in poses
            else i
            for i in self.instances
        ]
        return Renderer(
            insts,
            ambient=self.ambient,
            light_dir_world=self.light_dir_world,
            background=self.background,
            texture_filter=self.texture_filter,
            smooth_shading=self.smooth_shading,
            nthreads=self.nthreads,
            method=self.method,
            _mesh_data={i.instance_id: d for i, d in zip(self.instances, self._data, strict=True)},
        )

    # ------------------------------------------------------------------ per-camera caches
    def _camera_dirs(self, intrinsics: CameraIntrinsics) -> NDArray[np.float32]:
        d = self._rays_cache.get(intrinsics)
        if d is None:
            v, u = np.mgrid[0 : intrinsics.height, 0 : intrinsics.width]
            d = np.empty((intrinsics.height * intrinsics.width, 3), dtype=np.float32)
            d[:, 0] = ((u - intrinsics.cx) / intrinsics.fx).ravel()
            d[:, 1] = ((v - intrinsics.cy) / intrinsics.fy).ravel()
            d[:, 2] = 1.0
            self._rays_cache[intrinsics] = d
        return d

    def _camera_dirs_xy(
        self, intrinsics: CameraIntrinsics
    ) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        xy = self._dirs_xy_cache.get(intrinsics)
        if xy is None:
            d = self._camera_dirs(intrinsics)
            xy = self._dirs_xy_cache[intrinsics] = (
                np.ascontiguousarray(d[:, 0]),
                np.ascontiguousarray(d[:, 1]),
            )
        return xy

    def _background_image(self, intrinsics: CameraIntrinsics) -> NDArray[np.uint8]:
        bg = self._bg_cache.get(intrinsics)
        if bg is None:
            h, w = intrinsics.shape
            s = np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None] if h > 1 else np.zeros((1, 1), np.float32)
            rows = (1 - s) * self.background[0] + s * self.background[1]
            bg = np.ascontiguousarray(
                np.broadcast_to(np.rint(rows)[:, None, :], (h, w, 3)).astype(np.uint8).reshape(-1, 3)
            )
            self._bg_cache[intrinsics] = bg
        return bg

    # ------------------------------------------------------------------ rendering
    def render(
        self,
        intrinsics: CameraIntrinsics,
        T_world_cam: ArrayLike,
        *,
        visibility: bool | Collection[int] = True,
    ) -> RenderResult:
        """Render one frame.

        Parameters
        ----------
        intrinsics : CameraIntrinsics
            Pinhole camera (pixel centres at integer coordinates).
        T_world_cam : (4, 4) array
            Camera pose (OpenCV camera frame: x right, y down, z forward).
        visibility : bool or collection of int, default True
            Also compute ``px_count_all``, ``visible_fraction`` and ``bbox_obj`` (needs the
            objects "rendered alone") for every instance (True), none (False) or the given
            instance ids (e.g. leave out a floor or table that is not a GT object: large
            background surfaces are the most expensive part); the other instances get None
            in those fields.

        Returns
        -------
        RenderResult

        Raises
        ------
        InputError
            If ``intrinsics`` is not a :class:`CameraIntrinsics` or ``T_world_cam`` is not a
            rigid transform.
        """

        if not isinstance(intrinsics, CameraIntrinsics):
            raise InputError(
                f"intrinsics must be a mvrec.geometry.CameraIntrinsics; got {type(intrinsics).__name__}"
            )
        known = {i.instance_id for i in self.instances}
        if isinstance(visibility, bool | np.bool_):
            full_ids = known if visibility else set()
        else:
            if isinstance(visibility, str | bytes) or not isinstance(visibility, Collection):
                raise InputError(
                    "visibility must be True, False or a collection of instance ids; got "
                    f"{type(visibility).__name__} {visibility!r}",
                    source="visibility",
                )
            full_ids = set()
            for k, i in enumerate(visibility):
                if (
                    isinstance(i, bool | np.bool_)
                    or not isinstance(i, int | np.integer | float | np.floating)
                    or not np.isfinite(i)
                    or int(i) != i
                    or i < 1
                ):
                    raise InputError(
                        f"visibility[{k}] must be an instance id (an integer ≥ 1); got {i!r}",
                        source="visibility",
                    )
                full_ids.add(int(i))
            if full_ids - known:
                raise InputError(
                    f"visibility names unknown instance ids {sorted(full_ids - known)}; "
                    f"this renderer has {sorted(known)}"
                )
        T = check_transform(T_world_cam, "T_world_cam")
        if self.method == "hybrid":
            return self._render_hybrid(intrinsics, T, full_ids)
        return self._render_raycast(intrinsics, T, full_ids)

    @staticmethod
    def _result(
        intrinsics: CameraIntrinsics,
        rgb: NDArray[np.uint8],
        depth: NDArray[np.float32],
        instance_mask: NDArray[np.int32],
        part_mask: NDArray[np.int32],
        vis: dict[int, InstanceVisibility],
        timings: dict[str, float],
    ) -> RenderResult:
        h, w = intrinsics.shape

        def ro(a: np.ndarray) -> np.ndarray:
            a.setflags(write=False)
            return a

        return RenderResult(
            rgb=ro(rgb.reshape(h, w, 3)),
            depth=ro(depth.reshape(h, w)),
            instance_mask=ro(instance_mask.reshape(h, w)),
            part_mask=ro(part_mask.reshape(h, w)),
            visibility=vis,
            timings=timings,
        )

    def _cast(self, origin: NDArray[np.float64], dirs: NDArray[np.float32]) -> dict[str, Any]:
        rays = np.empty((len(dirs), 6), dtype=np.float32)
        rays[:, :3] = origin
        rays[:, 3:] = dirs
        out: dict[str, Any] = self._scene.cast_rays(_tensor(rays), nthreads=self.nthreads)
        return out

    def _render_hybrid(self, intrinsics: CameraIntrinsics, T: Transform, full_ids: set[int]) -> RenderResult:
        """Rasterise, cast rays only at triangle edges, then shade (see ``method``)."""
        import cv2

        from mvrec.sim import _raster

        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        n = len(self.instances)
        n_tri = len(self._tris)
        centre = T[:3, 3]
        M = np.concatenate([T[:3, :3].T, -(T[:3, :3].T @ centre)[:, None]], axis=1)
        v_cam = np.asarray(cv2.transform(self._v_world.reshape(-1, 1, 3), M), dtype=np.float64).reshape(-1, 3)
        nx, ny, nz = self._n_world
        side = nx * centre[0] + ny * centre[1] + nz * centre[2] - self._n_dot_p0  # > 0: front side
        outside = np.any((centre < self._bounds[:, 0] - 1e-9) | (centre > self._bounds[:, 1] + 1e-9), axis=1)
        skip = (self._tri_orient * side < 0) & np.append(outside, False)[self._tri_instance]
        t1 = time.perf_counter()
        timings["rays"] = t1 - t0
        frags = _raster.rasterize(v_cam, self._tris, intrinsics, skip=skip)
        # Little-endian halves of the z-buffer keys: triangle (low) and depth bits (high).
        halves = frags.zbuf.view(np.uint32).reshape(-1, 2)
        low = halves[:, 0] if np.little_endian else halves[:, 1]
        high = halves[:, 1] if np.little_endian else halves[:, 0]
        tri_full = low.astype(np.intp)
        np.minimum(tri_full, n_tri, out=tri_full)  # no fragment (0xFFFFFFFF) → sentinel n_tri
        depth = np.ascontiguousarray(high.view(np.float32))
        cv2.patchNaNs(depth, 0.0)  # the high word of NO_FRAGMENT is a NaN; depths never are
        t2 = time.perf_counter()
        timings["raster"] = t2 - t1

        # Pixels near an edge: Embree decides.
        band = np.unique(frags.band_pixels)
        dirs_cam = self._camera_dirs(intrinsics)
        R32 = T[:3, :3].astype(np.float32)
        band_w12 = None
        if len(band):
            hit = self._cast(centre, _transform(dirs_cam[band], R32))
            geom = hit["geometry_ids"].numpy()
            valid = geom != _INVALID
            k_b = np.minimum(geom, np.uint32(n)).astype(np.intp)
            tri_full[band] = np.where(valid, self._tri_offset[k_b] + hit["primitive_ids"].numpy(), n_tri)
            depth[band] = np.where(valid, hit["t_hit"].numpy(), np.float32(0.0))
            band_w12 = hit["primitive_uvs"].numpy()
        t3 = time.perf_counter()
        timings["cast"] = t3 - t2

        # Per-pixel work runs over the whole frame when most pixels hit something (no
        # gathers of the ray directions, no scatter of the colours), else over the hits.
        is_hit = tri_full != n_tri
        n_px = len(tri_full)
        n_hit = int(np.count_nonzero(is_hit))
        xs, ys = self._camera_dirs_xy(intrinsics)
        hit_px: NDArray[np.intp] | None
        if n_hit and n_hit >= 0.75 * n_px:
            hit_px, tri, x, y = None, tri_full, xs, ys
        else:
            hit_px = np.flatnonzero(is_hit)
            tri, x, y = tri_full[hit_px], xs[hit_px], ys[hit_px]
        # Per triangle, texture-atlas coordinates are a projective function of the ray:
        # atlas_x = (x0·D + dx1·P + dx2·Q)·d / (D·d), the same for y (see _raster).  The
        # sentinel column n_tri (no hit) gives (0, 0).
        bary = frags.bary
        axy = self._corner_atlas_xy[:, :n_tri]  # rows x0, y0, dx1, dy1, dx2, dy2
        table = np.zeros((9, n_tri + 1), dtype=np.float32)
        for i in range(2):
            table[3 * i : 3 * i + 3, :n_tri] = axy[i] * bary[2] + axy[2 + i] * bary[0] + axy[4 + i] * bary[1]
        table[6:, :n_tri] = bary[2]
        table[8, n_tri] = 1.0
        if len(tri):  # whole 36-byte columns, then a transpose: faster than nine row gathers
            coef = np.asarray(cv2.transpose(np.take(np.ascontiguousarray(table.T), tri, axis=0)), np.float32)
        else:
            coef = np.zeros((9, 0), dtype=np.float32)

        def affine(c: NDArray[np.float32]) -> NDArray[np.float32]:
            out = c[0] * x
            out += c[1] * y
            out += c[2]
            return out

        den = affine(coef[6:])
        xy = np.empty((2, len(tri)), dtype=np.float32)
        for i in range(2):
            np.multiply(coef[3 * i], x, out=xy[i])
            xy[i] += coef[3 * i + 1] * y
            xy[i] += coef[3 * i + 2]
        # 0/0 only where Embree hit a triangle edge-on in a band pixel, replaced below.
        with np.errstate(divide="ignore", invalid="ignore"):
            xy /= den
        textured: NDArray[np.bool_] | None = None
        all_textured = self._all_textured
        if not all_textured:
            textured = self._tri_textured[tri]
            all_textured = bool(textured.all())
        need_w = self.smooth_shading or not all_textured
        if need_w:
            bary_pq = np.zeros((6, n_tri + 1), dtype=np.float32)
            bary_pq[:, :n_tri] = bary[:2].reshape(6, -1)
            c_pq = np.take(bary_pq, tri, axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                w1 = affine(c_pq[0:3]) / den
                w2 = affine(c_pq[3:6]) / den
        else:
            w1 = w2 = np.zeros(0, dtype=np.float32)
        if band_w12 is not None and len(tri):
            if hit_px is None:
                on = tri_full[band] != n_tri  # band pixels that hit something
                pb = band[on]
            else:
                pos = np.minimum(np.searchsorted(hit_px, band), len(hit_px) - 1)
                on = hit_px[pos] == band
                pb = pos[on]
            wb = (band_w12[on, 0], band_w12[on, 1])
            xy[:, pb] = self._interpolate(np.take(self._corner_atlas_xy, tri[pb], axis=1), wb)
            if need_w:
                w1[pb], w2[pb] = wb
        instance_mask = self._tri_ids[tri_full]
        part_mask = self._part_labels[tri_full]
        t4 = time.perf_counter()
        timings["labels"] = t4 - t3

        w12 = (w1, w2)
        if self.smooth_shading and self._corner_normals is not None:
            normals = np.ascontiguousarray(
                self._interpolate(np.take(self._corner_normals, tri, axis=1), w12).T
            )
            normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
            ndotl = _transform(normals, self.light_dir_world[None, :])[:, 0]
            ndotv = _row_dots(normals, _transform(dirs_cam if hit_px is None else dirs_cam[hit_px], R32))
            lit = np.clip(np.where(ndotv > 0, -ndotl, ndotl), 0.0, 1.0)
            intensity3 = np.repeat((self.ambient + (1.0 - self.ambient) * lit).astype(np.float32), 3)
        else:
            # Flat, two-sided: the side of each triangle that faces the camera is lit.  One
            # (r, g, b) intensity triple per triangle, gathered as a 12-byte item.
            lit_tri = np.clip(np.where(side < 0, -self._n_dot_l, self._n_dot_l), 0.0, 1.0)
            lit3 = np.empty((n_tri + 1, 3), dtype=np.float32)
            lit3[:n_tri] = (self.ambient + (1.0 - self.ambient) * lit_tri).astype(np.float32)[:, None]
            lit3[n_tri] = 0.0
            intensity3 = np.take(lit3.view("V12").reshape(-1), tri).view(np.float32)
        bg = self._background_image(intrinsics)
        shaded = np.zeros((0, 3), dtype=np.uint8)
        if len(tri):
            # round(albedo · intensity); albedo ≤ 255 and intensity ≤ 1, so no overflow.
            if all_textured:  # uint8 texels times float32 intensities, as float32
                albedo: NDArray[Any] = self._sample_atlas(xy)
            else:
                albedo = self._albedo(tri, w12, xy=xy, textured=textured)
            product = cv2.multiply(albedo.reshape(-1, 1, 3), intensity3.reshape(-1, 1, 3), dtype=cv2.CV_8U)
            shaded = np.asarray(product, dtype=np.uint8).reshape(-1, 3)
        # Whole pixels are moved as 3-byte items: 2.5× faster than (n, 3) row assignment.
        if hit_px is None:
            rgb = shaded
            if n_hit < n_px:
                miss = np.flatnonzero(~is_hit)
                rgb.view("V3").reshape(-1)[miss] = bg.view("V3").reshape(-1)[miss]
        else:
            rgb = bg.copy()
            if len(hit_px):
                rgb.view("V3").reshape(-1)[hit_px] = shaded.view("V3").reshape(-1)
        t5 = time.perf_counter()
        timings["shade"] = t5 - t4

        vis = self._visibility_hybrid(intrinsics, T, instance_mask, frags, v_cam, dirs_cam, full_ids=full_ids)
        timings["visibility"] = time.perf_counter() - t5
        return self._result(intrinsics, rgb, depth, instance_mask, part_mask, vis, timings)

    def _render_raycast(self, intrinsics: CameraIntrinsics, T: Transform, full_ids: set[int]) -> RenderResult:
        """One Embree ray per pixel (``method="raycast"``)."""
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        h, w = intrinsics.shape
        n_px = h * w
        R = T[:3, :3].astype(np.float32)
        dirs_cam = self._camera_dirs(intrinsics)
        dirs_world = _transform(dirs_cam, R)
        rays = self._rays_buf.get(intrinsics)
        if rays is None:
            rays = self._rays_buf[intrinsics] = np.empty((n_px, 6), dtype=np.float32)
        for i in range(3):  # column-wise scalar fills are twice as fast as a broadcast
            rays[:, i] = T[i, 3]
        rays[:, 3:] = dirs_world
        t1 = time.perf_counter()
        timings["rays"] = t1 - t0
        hit = self._scene.cast_rays(_tensor(rays), nthreads=self.nthreads)
        t_hit = hit["t_hit"].numpy()
        t2 = time.perf_counter()
        timings["cast"] = t2 - t1

        geom = hit["geometry_ids"].numpy()
        is_hit = geom != _INVALID
        n = len(self.instances)
        k_px = np.minimum(geom, np.uint32(n)).astype(np.intp)  # instance index, n = miss
        n_tri = len(self._part_labels) - 1  # last entry is the "no triangle" sentinel
        tri = np.where(is_hit, self._tri_offset[k_px] + hit["primitive_ids"].numpy(), n_tri)
        bary = hit["primitive_uvs"].numpy()
        w12 = (np.ascontiguousarray(bary[:, 0]), np.ascontiguousarray(bary[:, 1]))
        depth = np.where(is_hit, t_hit, np.float32(0.0))
        instance_mask = self._ids[k_px]
        part_mask = self._part_labels[tri]
        t3 = time.perf_counter()
        timings["labels"] = t3 - t2

        if self.smooth_shading and self._corner_normals is not None:
            normals = np.ascontiguousarray(
                self._interpolate(np.take(self._corner_normals, tri, axis=1), w12).T
            )
            normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        else:
            normals = hit["primitive_normals"].numpy()
        albedo = self._albedo(tri, w12)
        # Two-sided lighting: use the side of the surface that faces the camera.
        ndotl = _transform(normals, self.light_dir_world[None, :])[:, 0]
        ndotv = _row_dots(normals, dirs_world)
        lit = np.clip(np.where(ndotv > 0, -ndotl, ndotl), 0.0, 1.0)
        intensity = self.ambient + (1.0 - self.ambient) * lit
        shaded = albedo * intensity[:, None]
        shaded += 0.5  # round; albedo ≤ 255 and intensity ≤ 1 (+ rounding), so no overflow
        rgb = shaded.astype(np.uint8)
        miss = np.flatnonzero(~is_hit)
        if len(miss):
            rgb[miss] = self._background_image(intrinsics)[miss]
        t4 = time.perf_counter()
        timings["shade"] = t4 - t3

        vis = self._visibility(intrinsics, T, k_px, dirs_world, full_ids=full_ids)
        timings["visibility"] = time.perf_counter() - t4
        return self._result(intrinsics, rgb, depth, instance_mask, part_mask, vis, timings)

    @staticmethod
    def _interpolate(
        corners: NDArray[np.float32], w12: tuple[NDArray[np.float32], NDArray[np.float32]]
    ) -> NDArray[np.float32]:
        """Barycentric interpolation of (3c, n) affine corners (see :func:`_affine_corners`) → (c, n).

        ``w12`` holds Open3D's ``primitive_uvs`` split in two (n,) arrays: the weights of
        corners 1 and 2.
        """
        c = corners.shape[0] // 3
        out = corners[c : 2 * c] * w12[0]
        out += corners[2 * c :] * w12[1]
        out += corners[:c]
        return out

    def _albedo(
        self,
        tri: NDArray[np.intp],
        w12: tuple[NDArray[np.float32], NDArray[np.float32]],
        *,
        xy: NDArray[np.float32] | None = None,
        textured: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.float32]:
        """Surface colour (0..255, float32) of each pixel: texture or interpolated vertex colours.

        ``tri`` holds global triangle indices, the sentinel for misses (whose colour is
        irrelevant: the background replaces it).  ``xy`` (2, n), if given, holds the atlas
        coordinates of the textured pixels (``w12`` is then used for the others only).
        """

        if textured is None:
            textured = self._tri_textured[tri]
        n_tex = int(np.count_nonzero(textured))
        if n_tex == 0 or not self._any_texture:
            return np.ascontiguousarray(self._interpolate(np.take(self._corner_colors, tri, axis=1), w12).T)
        albedo = np.empty((len(tri), 3), dtype=np.float32)
        if n_tex == len(tri):
            sel: NDArray[np.intp] | slice = slice(None)
        else:
            sel = np.flatnonzero(textured)
            rest = np.flatnonzero(~textured)
            w_rest = (w12[0][rest], w12[1][rest])
            albedo[rest] = self._interpolate(np.take(self._corner_colors, tri[rest], axis=1), w_rest).T
        if xy is None:
            w_sel = w12 if isinstance(sel, slice) else (w12[0][sel], w12[1][sel])
            xy = self._interpolate(np.take(self._corner_atlas_xy, tri[sel], axis=1), w_sel)
        elif not isinstance(sel, slice):
            xy = xy[:, sel]
        albedo[sel] = self._sample_atlas(xy)
        return albedo

    def _sample_atlas(self, xy: NDArray[np.float32]) -> NDArray[np.uint8]:
        """(n, 3) uint8 texels of the atlas at (2, n) atlas pixel coordinates.

        ``cv2.remap`` wants maps narrower than 32767 px: the first ``n − n mod 1024``
        coordinates go as 1024-wide rows (views, no copy), the rest as one short row.
        """
        import cv2

        xy = np.ascontiguousarray(xy, dtype=np.float32)
        m = xy.shape[1]
        out = np.empty((m, 3), dtype=np.uint8)
        interp = cv2.INTER_NEAREST if self.texture_filter == "nearest" else cv2.INTER_LINEAR
        cols = 1024
        split = m - m % cols
        for a, b, shape in ((0, split, (split // cols, cols)), (split, m, (1, m - split))):
            if b > a:
                cv2.remap(
                    self._atlas,
                    xy[0, a:b].reshape(shape),
                    xy[1, a:b].reshape(shape),
                    interp,
                    dst=out[a:b].reshape(*shape, 3),
                    borderMode=cv2.BORDER_REPLICATE,
                )
        return out

    def _visibility(
        self,
        intrinsics: CameraIntrinsics,
        T_world_cam: Transform,
        k_px: NDArray[np.intp],
        dirs_world: NDArray[np.float32],
        *,
        full_ids: set[int],
    ) -> dict[int, InstanceVisibility]:
        h, w = intrinsics.shape
        n = len(self.instances)
        counts = np.bincount(k_px, minlength=n + 1)[:n]
        bbox_visib = _bboxes_of_labels(k_px.reshape(h, w), n)
        out: dict[int, InstanceVisibility] = {}
        T_cam_world = np.linalg.inv(T_world_cam)
        k_img = k_px.reshape(h, w)
        for k, (inst, d) in enumerate(zip(self.instances, self._data, strict=True)):
            iid = inst.instance_id
            if iid not in full_ids:
                out[iid] = InstanceVisibility(iid, None, int(counts[k]), None, None, bbox_visib[k])
                continue
            T_cam_obj = T_cam_world @ inst.T_world_obj
            v_cam = _transform(d.vertices, T_cam_obj[:3])
            z = v_cam[:, 2]
            if not np.any(z > 0):
                out[iid] = InstanceVisibility(iid, 0, 0, 0.0, _bbox_empty(), _bbox_empty())
                continue
            in_front = bool(np.all(z > 1e-6))
            silhouette_bbox = _bbox_empty()
            if in_front:
                u = intrinsics.fx * v_cam[:, 0] / z + intrinsics.cx
                v = intrinsics.fy * v_cam[:, 1] / z + intrinsics.cy
                u0, u1 = int(np.ceil(u.min())), int(np.floor(u.max()))
                v0, v1 = int(np.ceil(v.min())), int(np.floor(v.max()))
                if u1 >= u0 and v1 >= v0:
                    silhouette_bbox = (u0, v0, u1 - u0 + 1, v1 - v0 + 1)
                c0, c1 = max(u0, 0), min(u1, w - 1)
                r0, r1 = max(v0, 0), min(v1, h - 1)
            else:  # part of the object is behind the camera: its projection is unbounded
                c0, c1, r0, r1 = 0, w - 1, 0, h - 1
            n_all = int(counts[k])
            alone_px = np.zeros(0, dtype=np.intp)
            if c1 >= c0 and r1 >= r0:
                # Rays that hit another object first may still hit this one behind it.
                win = k_img[r0 : r1 + 1, c0 : c1 + 1]
                rr, cc = np.nonzero((win != k) & (win != n))
                if len(rr):
                    px = (rr + r0) * w + (cc + c0)
                    R_obj_world = T_cam_obj[:3, :3].T @ T_cam_world[:3, :3]
                    t_obj_cam = -T_cam_obj[:3, :3].T @ T_cam_obj[:3, 3]  # camera centre, object frame
                    sub = np.empty((len(px), 6), dtype=np.float32)
                    for i in range(3):
                        sub[:, i] = t_obj_cam[i]
                    sub[:, 3:] = _transform(dirs_world[px], R_obj_world)
                    occ = d.alone_scene(self.nthreads).test_occlusions(_tensor(sub), nthreads=self.nthreads)
                    alone_px = px[occ.numpy().astype(bool)]
                    n_all += len(alone_px)
            if in_front:
                bbox_obj = silhouette_bbox
            else:
                bbox_obj = _bbox_union(bbox_visib[k], _bbox_of_pixels(alone_px, w))
            frac = float(counts[k]) / n_all if n_all > 0 else 0.0
            out[iid] = InstanceVisibility(iid, n_all, int(counts[k]), frac, bbox_obj, bbox_visib[k])
        return out

    def _visibility_hybrid(
        self,
        intrinsics: CameraIntrinsics,
        T_world_cam: Transform,
        instance_mask: NDArray[np.int32],
        frags: Any,
        v_cam: NDArray[np.float64],
        dirs_cam: NDArray[np.float32],
        *,
        full_ids: set[int],
    ) -> dict[int, InstanceVisibility]:
        """BOP visibility from the rasterised fragments.

        An object's silhouette rendered alone is the union of its fragments (hit for
        certain), its visible pixels, and those pixels of its edge bands whose ray, tested
        against the object alone, hits it.
        """
        h, w = intrinsics.shape
        n = len(self.instances)
        id_img = instance_mask.reshape(h, w)
        counts, bbox_visib = _label_stats(id_img, n, self._ids[:n])
        out: dict[int, InstanceVisibility] = {}
        T_cam_world = np.linalg.inv(T_world_cam)
        cov = self._cov_buf.get(h * w)
        if cov is None:
            cov = self._cov_buf[h * w] = np.zeros(h * w, dtype=bool)
        cov2d = cov.reshape(h, w)
        for k, (inst, d) in enumerate(zip(self.instances, self._data, strict=True)):
            iid = inst.instance_id
            if iid not in full_ids:
                out[iid] = InstanceVisibility(iid, None, int(counts[k]), None, None, bbox_visib[k])
                continue
            T_cam_obj = T_cam_world @ inst.T_world_obj
            z = v_cam[self._vert_offset[k] : self._vert_offset[k + 1], 2]
            if not np.any(z > 0):
                out[iid] = InstanceVisibility(iid, 0, 0, 0.0, _bbox_empty(), _bbox_empty())
                continue
            in_front = bool(np.all(z > 1e-6))
            silhouette_bbox = _bbox_empty()
            if in_front:
                vc = _transform(d.vertices, T_cam_obj[:3])  # as in the ray-cast method
                u = intrinsics.fx * vc[:, 0] / vc[:, 2] + intrinsics.cx
                v = intrinsics.fy * vc[:, 1] / vc[:, 2] + intrinsics.cy
                u0, u1 = int(np.ceil(u.min())), int(np.floor(u.max()))
                v0, v1 = int(np.ceil(v.min())), int(np.floor(v.max()))
                if u1 >= u0 and v1 >= v0:
                    silhouette_bbox = (u0, v0, u1 - u0 + 1, v1 - v0 + 1)
            t0, t1 = self._tri_offset[k], self._tri_offset[k + 1] if k + 1 < n else len(self._tris)
            band = frags.band_pixels[frags.band_offsets[t0] : frags.band_offsets[t1]]
            # cov: the silhouette in a reused all-False image; everything set lies in the
            # window (r0..r1, c0..c1), which is counted and cleared afterwards.
            if in_front:  # all hits lie in the projected bounding box (+1 px of rounding)
                u0, v0, bw0, bh0 = silhouette_bbox
                c0, c1 = max(u0 - 1, 0), min(u0 + bw0, w - 1)
                r0, r1 = max(v0 - 1, 0), min(v0 + bh0, h - 1)
            else:
                c0, c1, r0, r1 = 0, w - 1, 0, h - 1
            cov[frags.pixels[frags.offsets[t0] : frags.offsets[t1]]] = True
            x, y, bw, bh = bbox_visib[k]
            if bw > 0:
                cov2d[y : y + bh, x : x + bw] |= id_img[y : y + bh, x : x + bw] == iid
                c0, c1, r0, r1 = min(c0, x), max(c1, x + bw - 1), min(r0, y), max(r1, y + bh - 1)
            if len(band):
                band = band[~cov[band]]
                band = band[instance_mask[band] != 0]  # rays that hit nothing cannot hit this object
                if len(band):
                    band = np.unique(band)
                    R_obj_cam = T_cam_obj[:3, :3].T
                    t_obj_cam = -R_obj_cam @ T_cam_obj[:3, 3]  # camera centre, object frame
                    sub = np.empty((len(band), 6), dtype=np.float32)
                    sub[:, :3] = t_obj_cam
                    sub[:, 3:] = _transform(dirs_cam[band], R_obj_cam)
                    occ = d.alone_scene(self.nthreads).test_occlusions(_tensor(sub), nthreads=self.nthreads)
                    hit_band = band[occ.numpy().astype(bool)]
                    if len(hit_band):
                        cov[hit_band] = True
                        hb_r, hb_c = np.divmod(hit_band, w)
                        c0, c1 = min(c0, int(hb_c.min())), max(c1, int(hb_c.max()))
                        r0, r1 = min(r0, int(hb_r.min())), max(r1, int(hb_r.max()))
            bbox_obj = silhouette_bbox if in_front else _bbox_of_mask(cov2d)
            if c1 >= c0 and r1 >= r0:
                win = cov2d[r0 : r1 + 1, c0 : c1 + 1]
                n_all = int(np.count_nonzero(win))
                win[...] = False
            else:  # nothing was set
                n_all = 0
            frac = float(counts[k]) / n_all if n_all > 0 else 0.0
            out[iid] = InstanceVisibility(iid, n_all, int(counts[k]), frac, bbox_obj, bbox_visib[k])
        return out


_ATLAS_PAD = 1


def _affine_corners(corners: NDArray[Any]) -> NDArray[np.float32]:
    """(m, 3, c) per-corner values → (3c, m) rows ``[c0, c1 − c0, c2 − c0]``.

    Transposed so that a gather along axis 1 and the interpolation work on contiguous rows.
    """
    c0 = corners[:, 0]
    out = np.concatenate([c0, corners[:, 1] - c0, corners[:, 2] - c0], axis=1)
    return np.ascontiguousarray(out.T, dtype=np.float32)


def _pack_atlas(
    tiles: list[tuple[int, np.ndarray]], origin: NDArray[np.float32], size: NDArray[np.float32]
) -> NDArray[np.uint8]:
    """Pack (index, texture) tiles into one image in shelves ≤ 8192 px wide; fill origin/size.

    Each tile gets a one-texel border replicating its edge, so bilinear lookups at u, v in
    [0, 1] never read a neighbouring tile.
    """
    if not tiles:
        return np.zeros((1, 1, 3), dtype=np.uint8)
    p = _ATLAS_PAD
    max_w = max(8192, max(t.shape[1] + 2 * p for _, t in tiles))
    x = y = shelf_h = 0
    places = []
    for k, tex in tiles:
        th, tw = tex.shape[0] + 2 * p, tex.shape[1] + 2 * p
        if x + tw > max_w:
            x, y, shelf_h = 0, y + shelf_h, 0
        places.append((x, y))
        origin[k] = (x + p, y + p)
        size[k] = (tex.shape[1], tex.shape[0])
        x += tw
        shelf_h = max(shelf_h, th)
    width = max(px + t.shape[1] + 2 * p for (px, _), (_, t) in zip(places, tiles, strict=True))
    atlas = np.zeros((y + shelf_h, width, 3), dtype=np.uint8)
    for (px, py), (_, tex) in zip(places, tiles, strict=True):
        padded = np.pad(tex, ((p, p), (p, p), (0, 0)), mode="edge")
        atlas[py : py + padded.shape[0], px : px + padded.shape[1]] = padded
    if max(atlas.shape[:2]) >= 32767:
        raise InputError(
            f"textures too large to pack: atlas would be {atlas.shape[1]}×{atlas.shape[0]} px "
            "(OpenCV's remap needs < 32767); use smaller textures"
        )
    return atlas


def _bbox_union(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    if a[2] < 0:
        return b
    if b[2] < 0:
        return a
    x0, y0 = min(a[0], b[0]), min(a[1], b[1])
    x1, y1 = max(a[0] + a[2], b[0] + b[2]), max(a[1] + a[3], b[1] + b[3])
    return (x0, y0, x1 - x0, y1 - y0)


def _bbox_of_pixels(px: NDArray[np.int64], width: int) -> tuple[int, int, int, int]:
    if len(px) == 0:
        return _bbox_empty()
    rows, cols = px // width, px % width
    x0, y0 = int(cols.min()), int(rows.min())
    return (x0, y0, int(cols.max()) - x0 + 1, int(rows.max()) - y0 + 1)


def _bbox_of_mask(mask: NDArray[np.bool_]) -> tuple[int, int, int, int]:
    rows = np.flatnonzero(mask.any(axis=1))
    if len(rows) == 0:
        return _bbox_empty()
    cols = np.flatnonzero(mask.any(axis=0))
    return (int(cols[0]), int(rows[0]), int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1))


def _bboxes_of_labels(labels: NDArray[np.intp], n: int) -> list[tuple[int, int, int, int]]:
    """Bounding boxes (x, y, w, h) of the pixels of each label 0..n-1 in an (H, W) label image."""
    return _label_stats(labels, n)[1]


def _label_stats(
    labels: NDArray[np.integer[Any]], n: int, ids: NDArray[np.int32] | None = None
) -> tuple[NDArray[np.int64], list[tuple[int, int, int, int]]]:
    """Pixel counts and bounding boxes (x, y, w, h) of labels 0..n-1 (label n is ignored).

    With ``ids`` ((n,) unique, > 0) the image holds ``ids[k]`` for label k and 0 elsewhere.

    From the runs of equal labels along the rows (a run starts at column 0 and wherever the
    label changes): one comparison over the image, then work per run only (a few thousand
    in a 640×480 frame, against two ``bincount`` passes over (label, row) and (label,
    column) codes before).
    """
    h, w = labels.shape
    flat = np.ascontiguousarray(labels).reshape(-1)
    starts = np.empty(h * w, dtype=bool)
    np.not_equal(flat[1:], flat[:-1], out=starts[1:])  # contiguous: faster than row-wise
    starts.reshape(h, w)[:, 0] = True
    first = np.flatnonzero(starts)
    lab = flat[first].astype(np.intp)
    length = np.diff(first, append=h * w)  # runs never cross a row end: each row starts one
    if ids is not None:
        order = np.argsort(ids)
        pos = np.minimum(np.searchsorted(ids[order], lab), n - 1) if n else np.zeros_like(lab)
        lab = np.where(ids[order][pos] == lab, order[pos], n) if n else lab + n
    keep = lab < n
    first, lab, length = first[keep], lab[keep], length[keep]
    counts = np.zeros(n, dtype=np.int64)
    np.add.at(counts, lab, length)
    row = first // w
    col0 = first - row * w
    col1 = col0 + length - 1
    lo = np.full((2, n), np.iinfo(np.int64).max)
    hi = np.full((2, n), -1, dtype=np.int64)
    np.minimum.at(lo[0], lab, col0)
    np.minimum.at(lo[1], lab, row)
    np.maximum.at(hi[0], lab, col1)
    np.maximum.at(hi[1], lab, row)
    out = [_bbox_empty()] * n
    for k in np.flatnonzero(counts):
        x0, y0 = int(lo[0, k]), int(lo[1, k])
        out[k] = (x0, y0, int(hi[0, k]) - x0 + 1, int(hi[1, k]) - y0 + 1)
    return counts, out


def render_instances(
    instances: Sequence[RenderInstance],
    intrinsics: CameraIntrinsics,
    T_world_cam: ArrayLike,
    **options: Any,
) -> RenderResult:
    """Build a :class:`Renderer` for ``instances`` and render one frame (convenience)."""
    visibility = options.pop("visibility", True)
    return Renderer(instances, **options).render(intrinsics, T_world_cam, visibility=visibility)
