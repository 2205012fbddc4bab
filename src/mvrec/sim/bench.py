"""Render benchmark: 640×480 RGB-D frames of a table with 10 objects from a moving camera.

:func:`bench_render` measures what a simulated sequence costs per frame on one core
(``nthreads=1``), a full frame as :func:`mvrec.sim.simulate` makes it: first hits
(rasterisation and Embree rays at triangle edges, see :mod:`mvrec.sim.render`), labels,
shading and texturing, visibility of the ground-truth instances (objects "rendered alone")
and the default Kinect-like sensor model.  The scene is made of textured
primitives of a few thousand triangles each (a table of top and four legs, boxes, cylinders
and spheres, a floor), so that the figure does not depend on the object library.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mvrec._checks import as_rng
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, TriangleMesh
from mvrec.sim.render import Renderer, RenderInstance
from mvrec.sim.sensor import SensorModel, apply_sensor

__all__ = ["bench_render"]


def _noise_texture(rng: np.random.Generator, size: int = 256) -> np.ndarray:
    """A blocky random-colour texture (cheap, structured at several scales)."""
    import cv2

    img = np.zeros((size, size, 3), dtype=np.float32)
    for cells in (4, 16, 64):
        coarse = rng.random((cells, cells, 3)).astype(np.float32)
        img += np.asarray(cv2.resize(coarse, (size, size), interpolation=cv2.INTER_NEAREST), np.float32) / 3.0
    return np.asarray(np.clip(img * 255.0, 0, 255), dtype=np.uint8)


def _from_open3d(m: Any, texture: np.ndarray) -> TriangleMesh:
    uvs = np.asarray(m.triangle_uvs).reshape(-1, 3, 2)
    return TriangleMesh(
        vertices=np.asarray(m.vertices),
        triangles=np.asarray(m.triangles),
        triangle_uvs=uvs,
        texture=texture,
    )


def _grid_box(size: tuple[float, float, float], n: int, texture: np.ndarray) -> TriangleMesh:
    """Axis-aligned box from the origin to ``size``, each face an n × n grid mapped to the texture."""
    verts, tris, uvs = [], [], []
    g = np.linspace(0.0, 1.0, n + 1)
    a, b = np.meshgrid(g, g, indexing="ij")
    quad = np.array([[0, n + 1, n + 2], [0, n + 2, 1]])
    base = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    face_tris = (base[:, None, None] + quad[None]).reshape(-1, 3)
    sx, sy, sz = size
    # (origin, axis a, axis b) per face, wound counter-clockwise seen from outside
    faces = [
        ((0, 0, 0), (0, sy, 0), (sx, 0, 0)),
        ((0, 0, sz), (sx, 0, 0), (0, sy, 0)),
        ((0, 0, 0), (sx, 0, 0), (0, 0, sz)),
        ((0, sy, 0), (0, 0, sz), (sx, 0, 0)),
        ((0, 0, 0), (0, 0, sz), (0, sy, 0)),
        ((sx, 0, 0), (0, sy, 0), (0, 0, sz)),
    ]
    offset = 0
    for o, ea, eb in faces:
        p = np.asarray(o) + a.ravel()[:, None] * np.asarray(ea) + b.ravel()[:, None] * np.asarray(eb)
        verts.append(p)
        tris.append(face_tris + offset)
        uv = np.stack([a.ravel(), b.ravel()], axis=1)
        uvs.append(uv[face_tris])
        offset += len(p)
    return TriangleMesh(
        vertices=np.concatenate(verts),
        triangles=np.concatenate(tris),
        triangle_uvs=np.concatenate(uvs),
        texture=texture,
    )


def _primitive_scene(rng: np.random.Generator) -> list[tuple[TriangleMesh, np.ndarray]]:
    """Floor, a 1.2 × 0.8 m table (top at z = 0.75 m) and 10 textured objects on it."""
    import open3d as o3d

    out: list[tuple[TriangleMesh, np.ndarray]] = []
    out.append((_grid_box((6.0, 6.0, 0.01), 1, _noise_texture(rng)), _translated_xyz(-3.0, -3.0, -0.01)))
    tex = _noise_texture(rng)
    tex.setflags(write=False)  # one shared array, so the parts can be concatenated
    top = _grid_box((1.2, 0.8, 0.04), 8, tex).transformed(_translated_xyz(-0.6, -0.4, 0.71))
    legs = [o3d.geometry.TriangleMesh.create_cylinder(0.025, 0.71, resolution=24, split=4) for _ in range(4)]
    parts = [top]
    for leg, (x, y) in zip(legs, [(-0.55, -0.35), (0.55, -0.35), (0.55, 0.35), (-0.55, 0.35)], strict=True):
        leg.translate((x, y, 0.355))
        leg_mesh = TriangleMesh(
            vertices=np.asarray(leg.vertices),
            triangles=np.asarray(leg.triangles),
            triangle_uvs=np.zeros((len(leg.triangles), 3, 2)),
            texture=tex,
        )
        parts.append(leg_mesh)
    out.append((TriangleMesh.concatenate(parts), np.eye(4)))
    for i in range(10):
        kind = i % 3
        tex_i = _noise_texture(rng, 128)
        if kind == 0:
            mesh = _grid_box((0.12, 0.08, 0.15), 12, tex_i).transformed(_translated_xyz(-0.06, -0.04, 0.0))
        elif kind == 1:
            m = o3d.geometry.TriangleMesh.create_cylinder(
                0.04, 0.12, resolution=60, split=12, create_uv_map=True
            )
            mesh = _from_open3d(m.translate((0.0, 0.0, 0.06)), tex_i)
        else:
            m = o3d.geometry.TriangleMesh.create_sphere(0.05, resolution=30, create_uv_map=True)
            mesh = _from_open3d(m.translate((0.0, 0.0, 0.05)), tex_i)
        x = -0.45 + 0.9 * (i % 5) / 4 + rng.uniform(-0.03, 0.03)
        y = -0.2 + 0.4 * (i // 5) + rng.uniform(-0.03, 0.03)
        yaw = rng.uniform(0, 2 * np.pi)
        T = np.eye(4)
        c, s = np.cos(yaw), np.sin(yaw)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = (x, y, 0.75)
        out.append((mesh, T))
    return out


_TABLETOP_KINDS = ("box", "can", "bottle", "mug", "bowl", "cup", "pencil_case", "mouse", "clock", "lamp")


def _mesh_of(model: Any) -> TriangleMesh:
    if model.mesh is None:
        raise InputError(f"object model {model.name!r} has no mesh to render")
    mesh: TriangleMesh = model.mesh
    return mesh


def _library_scene(rng: np.random.Generator) -> list[tuple[TriangleMesh, np.ndarray]]:
    """Floor, a table from :mod:`mvrec.sim.objects` and 10 library objects on a grid on its top."""
    from mvrec.sim import objects

    out: list[tuple[TriangleMesh, np.ndarray]] = []
    out.append((_grid_box((6.0, 6.0, 0.01), 1, _noise_texture(rng)), _translated_xyz(-3.0, -3.0, -0.01)))
    table = _mesh_of(objects.make_object("table", rng=rng, size=1.4))
    out.append((table, np.eye(4)))
    top_z = float(table.bounds[1, 2])
    half = table.extent[:2] / 2 - 0.1
    for i, kind in enumerate(_TABLETOP_KINDS):
        mesh = _mesh_of(objects.make_object(kind, rng=rng))
        x = -half[0] + 2 * half[0] * (i % 5) / 4
        y = -half[1] / 2 + half[1] * (i // 5)
        yaw = rng.uniform(0, 2 * np.pi)
        T = np.eye(4)
        c, s = np.cos(yaw), np.sin(yaw)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = (x, y, top_z)
        out.append((mesh, T))
    return out


def _translated_xyz(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """T_world_cam of an OpenCV camera at ``eye`` looking at ``target``, world z up."""
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, (0.0, 0.0, 1.0))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = eye
    return T


def bench_render(
    *,
    quick: bool = False,
    rng: np.random.Generator | int | None = 0,
    progress: Callable[[int, int], None] | None = None,
    nthreads: int = 1,
    scene: str = "library",
    visibility: str = "ground_truth",
) -> dict[str, Any]:
    """Time rendering + sensor model of a table with 10 objects seen from a moving camera.

    Parameters
    ----------
    quick : bool, default False
        5 frames instead of 30.
    rng : Generator, int or None, default 0
        Seed of the scene, textures and sensor noise.
    progress : callable(done, total), optional
        Called after each frame.
    nthreads : int, default 1
        Ray-casting threads (1 = the single-core figure); OpenCV is limited to the same
        number of threads during the run and restored afterwards.
    visibility : {"ground_truth", "all", "objects"}, default "ground_truth"
        Visible fractions for the instances that get ground truth in
        :func:`mvrec.sim.simulate` (the table and the 10 objects, not the background floor),
        for every instance including the floor, or for the 10 objects only.
    scene : {"library", "primitives"}, default "library"
        A table and 10 objects from :mod:`mvrec.sim.objects` (low-poly, 12–2000 triangles
        each), or textured primitives of a few thousand triangles each; both on a floor.

    Returns
    -------
    dict
        ``ms_per_frame_median`` (render + sensor, ms), ``frames``, ``objects`` (on the
        table), ``triangles``, ``nthreads``, ``build_ms`` (scene build = cost of a pose
        change), ``ms_<stage>_median`` for each renderer stage and the sensor, and
        ``ms_per_frame_p90``, ``ms_per_frame_min``, ``cpu_ms_per_frame_median`` (process
        CPU time: robust against other processes on the machine, but counts every thread).
    """
    import cv2

    if scene not in ("library", "primitives"):
        raise InputError(f"scene must be 'library' or 'primitives'; got {scene!r}")
    if visibility not in ("ground_truth", "all", "objects"):
        raise InputError(f"visibility must be 'ground_truth', 'all' or 'objects'; got {visibility!r}")
    gen = as_rng(rng)
    meshes = _library_scene(gen) if scene == "library" else _primitive_scene(gen)
    cv_threads = cv2.getNumThreads()
    cv2.setNumThreads(max(int(nthreads), 1) if nthreads else cv_threads)
    try:
        return _run(
            meshes,
            quick=quick,
            gen=gen,
            progress=progress,
            nthreads=nthreads,
            scene=scene,
            visibility=visibility,
        )
    finally:
        cv2.setNumThreads(cv_threads)


def _run(
    scene_meshes: list[tuple[TriangleMesh, np.ndarray]],
    *,
    quick: bool,
    gen: np.random.Generator,
    progress: Callable[[int, int], None] | None,
    nthreads: int,
    scene: str,
    visibility: str,
) -> dict[str, Any]:
    instances = [RenderInstance(i + 1, m, T) for i, (m, T) in enumerate(scene_meshes)]
    # instance 1 is the floor, 2 the table, 3.. the objects
    first = {"all": 0, "ground_truth": 1, "objects": 2}[visibility]
    vis_ids = [i.instance_id for i in instances[first:]]
    renderer = Renderer(instances, nthreads=nthreads)
    rebuild = []
    for _ in range(3):
        rebuild.append(renderer.with_poses({3: instances[2].T_world_obj}).build_seconds)
    K = CameraIntrinsics.default()
    sensor = SensorModel()
    n_frames = 5 if quick else 30
    totals: list[float] = []
    cpu: list[float] = []
    stages: dict[str, list[float]] = {}
    target = np.array([0.0, 0.0, 0.75])
    # Warm-up frame (builds the per-intrinsics ray cache and the alone scenes).
    renderer.render(K, _look_at(np.array([1.3, 0.0, 1.3]), target))
    for f in range(n_frames):
        a = 2 * np.pi * f / max(n_frames, 1) * 0.5
        eye = np.array([1.3 * np.cos(a), 1.3 * np.sin(a), 1.25 + 0.1 * np.sin(3 * a)])
        T_world_cam = _look_at(eye, target)
        c0 = time.process_time()
        t0 = time.perf_counter()
        res = renderer.render(K, T_world_cam, visibility=vis_ids)
        t1 = time.perf_counter()
        apply_sensor(res.rgb, res.depth, sensor, rng=gen, intrinsics=K)
        t2 = time.perf_counter()
        cpu.append(time.process_time() - c0)
        totals.append(t2 - t0)
        for k, v in res.timings.items():
            stages.setdefault(k, []).append(v)
        stages.setdefault("sensor", []).append(t2 - t1)
        if progress is not None:
            progress(f + 1, n_frames)
    out: dict[str, Any] = {
        "ms_per_frame_median": 1e3 * float(np.median(totals)),
        "ms_per_frame_min": 1e3 * float(np.min(totals)),
        "ms_per_frame_p90": 1e3 * float(np.percentile(totals, 90)),
        "cpu_ms_per_frame_median": 1e3 * float(np.median(cpu)),
        "frames": n_frames,
        "objects": len(scene_meshes) - 2,
        "instances": len(scene_meshes),
        "scene": scene,
        "triangles": int(sum(m.n_triangles for m, _ in scene_meshes)),
        "nthreads": nthreads,
        "visibility": visibility,
        "width": K.width,
        "height": K.height,
        "build_ms": 1e3 * float(np.median(rebuild)),
    }
    for stage, values in stages.items():
        out[f"ms_{stage}_median"] = 1e3 * float(np.median(values))
    return out
