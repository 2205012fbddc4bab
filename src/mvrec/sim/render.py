"""CPU ray-cast renderer: RGB, depth, instance and part masks, and BOP-style visibility.

Built on Open3D's :class:`open3d.t.geometry.RaycastingScene` (Embree).  One ray is cast
through the centre of every pixel; the first hit gives depth, the hit triangle and the
barycentric coordinates of the hit inside it, from which the colour (texture or vertex
colours, Lambertian shading) and the labels are looked up with vectorised numpy.

Pixel convention (the same as :func:`mvrec.geometry.points_from_depth`): pixel centres sit at
integer (u, v) = (column, row); the ray through pixel (u, v) has the camera-frame direction
``((u - cx) / fx, (v - cy) / fy, 1)``.  Because that direction has z = 1, the hit distance in
units of the direction is the depth along the optical axis (not the ray length).

Visibility follows BOP's ``scene_gt_info`` (Hodaň et al., BOP toolkit ``calc_gt_info``):
``px_count_all`` is the number of pixels of the object rendered alone, ``px_count_visib`` the
number where it is the first surface, ``visible_fraction = px_count_visib / px_count_all``
(0 when the object covers no pixel).  "Rendered alone" is computed without a second full
render: a pixel whose first hit is the object itself is in its mask, a pixel whose ray
misses everything is not, and only the remaining rays inside the object's projected bounding
box (those that hit another object first) are tested against a scene holding that object
alone, in its own frame (so moving the object never rebuilds it).

Cost (measured with :func:`mvrec.sim.bench.bench_render`, 640×480, one core of a 2-core
Xeon VM shared with other jobs): Embree's ``cast_rays`` alone takes 40–60 ms per frame (about
18 ms even for a single quad, Open3D's per-ray overhead), shading and texturing ~30 ms,
labels ~5 ms, visibility ~10 ms for ten small objects and ~40 ms more for a floor and a table
(pass ``visibility=`` the ids that need it).  "Rendered alone" was chosen over
``list_intersections`` on all rays, which took 2.5× a ``cast_rays`` here.  Rebuilding the
scene for moved objects (:meth:`Renderer.with_poses`) costs 8–18 ms for 8–24 k triangles.
Textures are sampled by one ``cv2.remap`` on an atlas of all textures; rotations use
``cv2.transform`` (numpy's BLAS matmul on (n, 3) arrays was ten times slower and kept BLAS
threads spinning).

Written by hand because Open3D's ray caster returns hits only; shading, texturing and the
ground-truth bookkeeping are mvrec's.
"""

from __future__ import annotations

import time
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvrec._checks import check_array, check_transform, readonly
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

    def alone_scene(self, nthreads: int) -> Any:
        """A ray-casting scene with this mesh alone, in the object frame (built on first use)."""
        import open3d as o3d

        if self._alone is None:
            scene = o3d.t.geometry.RaycastingScene(nthreads=nthreads)
            scene.add_triangles(_tensor(self.vertices), _tensor(self.triangles))
            self._alone = scene
        return self._alone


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
        a = float(ambient)
        if not 0.0 <= a <= 1.0:
            raise InputError(f"ambient must lie in [0, 1]; got {ambient}")
        light = check_array(light_dir_world, "light_dir_world", shape=(3,), finite=True)
        if np.linalg.norm(light) < 1e-12:
            raise InputError("light_dir_world must be a non-zero vector")
        if texture_filter not in ("nearest", "bilinear"):
            raise InputError(f"texture_filter must be 'nearest' or 'bilinear'; got {texture_filter!r}")
        if isinstance(nthreads, bool) or not isinstance(nthreads, int | np.integer) or nthreads < 0:
            raise InputError(f"nthreads must be an int ≥ 0 (0 = automatic); got {nthreads!r}")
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
        self._rays_buf: dict[CameraIntrinsics, NDArray[np.float32]] = {}  # reused: not thread-safe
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
        for k, (inst, d) in enumerate(zip(self.instances, self._data, strict=True)):
            T = inst.T_world_obj.astype(np.float32)
            v_world = _transform(d.vertices, T[:3])
            gid = self._scene.add_triangles(_tensor(v_world), _tensor(d.triangles))
            if gid != k:
                raise RuntimeError(f"Open3D returned geometry id {gid} for instance {k}; expected {k}")
            tri_offset[k + 1] = tri_offset[k] + len(d.triangles)
            if self.smooth_shading:
                normals_world.append(d.vertex_normals[d.mesh.triangles] @ T[:3, :3].T)
        # Commit the BVH now so that build cost is not charged to the first frame.
        self._scene.cast_rays(_tensor(np.zeros((1, 6), dtype=np.float32)), nthreads=self.nthreads)
        self._tri_instance = np.repeat(np.arange(n, dtype=np.int32), np.diff(tri_offset))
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
            full_ids = {int(i) for i in visibility}
            if full_ids - known:
                raise InputError(
                    f"visibility names unknown instance ids {sorted(full_ids - known)}; "
                    f"this renderer has {sorted(known)}"
                )
        T = check_transform(T_world_cam, "T_world_cam")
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
        self, tri: NDArray[np.intp], w12: tuple[NDArray[np.float32], NDArray[np.float32]]
    ) -> NDArray[np.float32]:
        """Surface colour (0..255, float32) of each pixel: texture or interpolated vertex colours.

        ``tri`` holds global triangle indices, the sentinel for misses (whose colour is
        irrelevant: the background replaces it).
        """
        import cv2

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
        w_sel = w12 if isinstance(sel, slice) else (w12[0][sel], w12[1][sel])
        xy = self._interpolate(np.take(self._corner_atlas_xy, tri[sel], axis=1), w_sel)
        m = xy.shape[1]
        cols = 1024
        rows = -(-m // cols)
        if m == rows * cols:
            maps = xy
        else:
            maps = np.zeros((2, rows * cols), dtype=np.float32)
            maps[:, :m] = xy
        interp = cv2.INTER_NEAREST if self.texture_filter == "nearest" else cv2.INTER_LINEAR
        sampled = cv2.remap(
            self._atlas,
            maps[0].reshape(rows, cols),
            maps[1].reshape(rows, cols),
            interp,
            borderMode=cv2.BORDER_REPLICATE,
        )
        albedo[sel] = sampled.reshape(-1, 3)[:m]
        return albedo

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


def _bboxes_of_labels(labels: NDArray[np.intp], n: int) -> list[tuple[int, int, int, int]]:
    """Bounding boxes (x, y, w, h) of the pixels of each label 0..n-1 in an (H, W) label image."""
    h, w = labels.shape
    row_occ = np.zeros((n + 1, h), dtype=bool)
    col_occ = np.zeros((n + 1, w), dtype=bool)
    row_occ[labels, np.arange(h)[:, None]] = True
    col_occ[labels, np.arange(w)[None, :]] = True
    out = [_bbox_empty()] * n
    for k in np.flatnonzero(row_occ[:n].any(axis=1)):
        r = np.flatnonzero(row_occ[k])
        c = np.flatnonzero(col_occ[k])
        out[k] = (int(c[0]), int(r[0]), int(c[-1] - c[0] + 1), int(r[-1] - r[0] + 1))
    return out


def render_instances(
    instances: Sequence[RenderInstance],
    intrinsics: CameraIntrinsics,
    T_world_cam: ArrayLike,
    **options: Any,
) -> RenderResult:
    """Build a :class:`Renderer` for ``instances`` and render one frame (convenience)."""
    visibility = options.pop("visibility", True)
    return Renderer(instances, **options).render(intrinsics, T_world_cam, visibility=visibility)
