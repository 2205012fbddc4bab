"""Read and write BOP datasets (models, scenes, whole datasets) and BOP19 result CSV files.

The layout and file formats follow the BOP toolkit's ``docs/bop_datasets_format.md``::

    ROOT/camera.json                      dataset camera (fx, fy, cx, cy, width, height, depth_scale)
    ROOT/dataset_info.json                mvrec extension: name, observers → scene ids, models, events
    ROOT/models/models_info.json          diameter, bbox, symmetries (mm)
    ROOT/models/obj_OBJID.ply             meshes in mm
    ROOT/models/models_mvrec.json         mvrec extension: model names, kinds, part labels, aspects
    ROOT/test/SCENE/scene_camera.json     cam_K (row-major), depth_scale, cam_R_w2c / cam_t_w2c
    ROOT/test/SCENE/scene_gt.json         obj_id, cam_R_m2c (row-major), cam_t_m2c (mm)
    ROOT/test/SCENE/scene_gt_info.json    bbox_obj, bbox_visib, px_count_*, visib_fract
    ROOT/test/SCENE/rgb/IMID.png          colour image
    ROOT/test/SCENE/depth/IMID.png        16-bit depth, value × depth_scale = mm
    ROOT/test/SCENE/mask_visib/IMID_GTID.png   visible mask of GT entry GTID (0 / 255)
    ROOT/test/SCENE/scene_mvrec.json      mvrec extension (see below)
    ROOT/test/SCENE/part_mask/IMID.png    mvrec extension: 16-bit part labels
    ROOT/test/SCENE/frame_mask/IMID.png   mvrec extension: 16-bit ``Frame.mask`` labels

IDs are written with six digits.  Units: files hold millimetres, mvrec holds metres; the
readers and writers convert.  ``cam_R_w2c`` / ``cam_t_w2c`` is the world-to-camera transform,
i.e. ``T_cam_world = inv(T_world_cam)``; ``cam_R_m2c`` / ``cam_t_m2c`` is ``T_cam_obj``.

**Depth scale.**  Depth is written with ``depth_scale_mm = 0.1`` by default
(:data:`DEFAULT_DEPTH_SCALE_MM`, as YCB-V and T-LESS do): 0.1 mm steps, so the quantisation
error (≤ 0.05 mm) is far below any depth sensor's noise, and a range up to 6.5535 m.  Deeper
scenes need ``depth_scale_mm=1.0`` (65.535 m); the writer says so rather than clipping.

**The mvrec extension.**  BOP has no place for a frame's time stamp, observer, odometry pose,
instance identity, the model's mvrec name, distractor flags, part masks or scene events.
``scene_mvrec.json`` keeps them, so that :func:`read_bop_scene` restores the
:class:`~mvrec.data.frame.Sequence` that :func:`write_bop_scene` was given: images and masks
exactly, depth to within ``depth_scale_mm / 2``, poses to within floating-point rounding of the
metre ↔ millimetre conversion.  BOP tools ignore the extension files; without them mvrec reads
plain BOP data with documented defaults (see :func:`read_bop_scene`).

Fields BOP defines that mvrec cannot fill exactly are documented where they are written:
``bbox_obj`` is the box of the projected model vertices (``[-1, -1, -1, -1]`` without a mesh),
``px_count_valid`` counts visible pixels with valid depth (BOP counts the whole silhouette,
which mvrec does not store; −1 when there is no depth or mask), and ``mask/`` (full silhouettes)
is not written.

References
----------
.. [1] T. Hodaň et al., BOP toolkit, ``docs/bop_datasets_format.md`` and
   ``bop_toolkit_lib/inout.py`` (github.com/thodan/bop_toolkit).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import json
import os
from collections.abc import Iterable, Iterator, Mapping
from collections.abc import Sequence as Seq
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvrec._checks import is_count, json_object
from mvrec._typing import Transform
from mvrec.data.frame import (
    Frame,
    FrameGroundTruth,
    ObjectGroundTruth,
    SceneEvent,
    Sequence,
    check_mask_sizes,
    check_pose_in_metres,
)
from mvrec.data.images import (
    read_depth_png,
    read_mask_png,
    read_rgb,
    write_depth_png,
    write_mask_png,
    write_rgb,
)
from mvrec.data.model import ContinuousSymmetry, ModelDatabase, ObjectModel
from mvrec.data.ply import read_ply_mesh, write_ply
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, TriangleMesh, invert, project_points

__all__ = [
    "DEFAULT_DEPTH_SCALE_MM",
    "BopResult",
    "bop_obj_ids",
    "read_bop19_csv",
    "read_bop_dataset",
    "read_bop_models",
    "read_bop_scene",
    "write_bop19_csv",
    "write_bop_dataset",
    "write_bop_models",
    "write_bop_scene",
]

DEFAULT_DEPTH_SCALE_MM = 0.1
"""Millimetres per depth-PNG unit used by the writers (0.1 mm steps, range 6.5535 m)."""

_SCENE_FORMAT = "mvrec-bop-scene"
_DATASET_FORMAT = "mvrec-bop-dataset"
_MODELS_FORMAT = "mvrec-bop-models"
_VERSION = 1
_MODELS_EXT = "models_mvrec.json"
_SCENE_EXT = "scene_mvrec.json"
_DATASET_INFO = "dataset_info.json"
_CAMERA_HINT = "every BOP scene folder needs scene_camera.json"
_BOP19_HEADER = ["scene_id", "im_id", "obj_id", "score", "R", "t", "time"]
_ROT_TOL = 1e-6
"""Rotations off by more than this (max |R Rᵀ − I|) are re-orthonormalised on reading."""
_ROT_REJECT = 1e-3
"""Rotations off by more than this are refused: the file does not hold a rotation."""


# ============================================================================ small helpers
@contextlib.contextmanager
def _in_file(path: Path, where: str = "") -> Iterator[None]:
    """Attach ``path`` (and a location such as ``"image 3: "``) to InputErrors raised inside."""
    try:
        yield
    except InputError as exc:
        if exc.source is not None:
            raise
        raise InputError(f"{where}{exc.detail}", source=str(path)) from None


def _reject_constant(name: str) -> float:
    raise InputError(
        f"the file holds the non-finite JSON value {name}; BOP files must hold finite numbers only"
    )


def _load_json(path: Path, *, hint: str = "") -> Any:
    """Parse a JSON file, refusing NaN/Infinity and naming the file on every error."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"file not found{'; ' + hint if hint else ''}", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the file ({exc})", source=str(path)) from None
    with _in_file(path):
        try:
            return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=json_object)
        except json.JSONDecodeError as exc:
            raise InputError(
                f"malformed JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}; fix or regenerate the file",
                source=str(path),
            ) from None


def _format_json(obj: Any, depth: int, level: int = 0) -> str:
    """JSON with one key per line down to ``depth`` levels, compact below (like BOP's files)."""
    if level >= depth or not isinstance(obj, dict) or not obj:
        return json.dumps(obj, allow_nan=False, separators=(", ", ": "))
    pad = "  " * (level + 1)
    items = [f"{pad}{json.dumps(str(k))}: {_format_json(v, depth, level + 1)}" for k, v in obj.items()]
    return "{\n" + ",\n".join(items) + "\n" + "  " * level + "}"


def _write_json(path: Path, obj: Any, *, depth: int = 1) -> None:
    try:
        text = _format_json(obj, depth) + "\n"
    except (TypeError, ValueError) as exc:  # pragma: no cover - inputs are validated before
        raise InputError(f"cannot encode as JSON: {exc}", source=str(path)) from None
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write the file ({exc.strerror or exc})", source=str(path)) from None


def _mkdir(path: Path) -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder ({exc.strerror or exc})", source=str(path)) from None
    return path


def _obj(value: Any, what: str, *, keyed_by: str = "") -> dict[str, Any]:
    if not isinstance(value, dict):
        by = f" keyed by {keyed_by}" if keyed_by else ""
        raise InputError(f"{what} must be a JSON object{by}; got {type(value).__name__}")
    return value


def _list(value: Any, what: str) -> list[Any]:
    if not isinstance(value, list):
        raise InputError(f"{what} must be a JSON list; got {type(value).__name__}")
    return value


def _key(mapping: Mapping[str, Any], key: str, what: str) -> Any:
    if key not in mapping:
        raise InputError(f"{what} has no {key!r} entry")
    return mapping[key]


def _int(value: Any, what: str) -> int:
    if not is_count(value):
        raise InputError(f"{what} must be an integer; got {value!r}")
    return int(value)


def _float(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise InputError(f"{what} must be a finite number; got {value!r}")
    return float(value)


def _bool(value: Any, what: str) -> bool:
    if not isinstance(value, bool):
        raise InputError(f"{what} must be true or false; got {value!r}")
    return value


def _numbers(value: Any, n: int, what: str) -> NDArray[np.float64]:
    """A list of exactly ``n`` finite numbers."""
    if not isinstance(value, list) or any(
        isinstance(v, bool) or not isinstance(v, int | float) for v in value
    ):
        raise InputError(f"{what} must be a list of {n} numbers; got {value!r:.80}")
    if len(value) != n:
        raise InputError(f"{what} must have {n} values; got {len(value)}")
    arr = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} must be finite; got {value}")
    return arr


def _vectors3(value: Any, what: str) -> NDArray[np.float64]:
    """A list of 3-vectors (lists of 3 numbers) as an (n, 3) array."""
    if not isinstance(value, list) or any(
        not isinstance(r, list)
        or len(r) != 3
        or any(isinstance(x, bool) or not isinstance(x, int | float) for x in r)
        for r in value
    ):
        raise InputError(f"{what} must be a list of 3-vectors (lists of 3 numbers); got {value!r:.80}")
    return np.asarray(value, dtype=np.float64).reshape(-1, 3)


def _whole_numbers(value: Any, what: str) -> NDArray[np.int64]:
    """A list of whole numbers (2.0 passes; 2.5, true and "2" do not)."""
    if not isinstance(value, list) or not all(is_count(x) for x in value):
        raise InputError(f"{what} must be a list of whole numbers; got {value!r:.80}")
    return np.asarray(value, dtype=np.int64)


def _int_keyed(mapping: Mapping[str, Any], what: str, *, ids: str = "id") -> dict[int, Any]:
    """``{"3": v}`` → ``{3: v}``, sorted by key; keys must be distinct integers (``ids``: what
    they are, for the messages)."""
    out: dict[int, Any] = {}
    for k, v in mapping.items():
        # digits only: int() would also take "1_0" (as 10), "-3" and "+3"
        if not isinstance(k, str) or not k.strip().isascii() or not k.strip().isdigit():
            raise InputError(f"{what} keys must be integer {ids}s (digits 0-9 only); got {k!r}")
        i = int(k)
        if i in out:
            raise InputError(f"{what} lists {ids} {i} twice")
        out[i] = v
    return dict(sorted(out.items()))


def _rotation(values: NDArray[np.float64], what: str, *, always_project: bool = False) -> NDArray[np.float64]:
    """3×3 rotation from 9 row-major values; tiny errors (printed precision) are projected away,
    or with ``always_project`` every rotation is (as :func:`mvrec.eval.bop_metrics.score_bop19`
    has always taken the ground truth's, so its scores do not move by a rounding)."""
    R = values.reshape(3, 3)
    err = float(np.max(np.abs(R @ R.T - np.eye(3))))
    det = float(np.linalg.det(R))
    if err > _ROT_REJECT or det <= 0:
        raise InputError(
            f"{what} is not a rotation matrix (max |R Rᵀ − I| = {err:.3g}, det = {det:.4g}); "
            "it must hold 9 row-major values of an orthonormal matrix with det +1"
        )
    if err > _ROT_TOL or always_project:
        U, _, Vt = np.linalg.svd(R)
        R = U @ Vt
    return R


def _transform(R: NDArray[np.float64], t_m: NDArray[np.float64]) -> Transform:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t_m
    return T


def _flat(T: NDArray[np.float64]) -> list[float]:
    return [float(x) for x in np.asarray(T, dtype=np.float64).ravel()]


def _opt_T(value: Any, what: str) -> Transform | None:
    return None if value is None else _T16(value, what)


def _T16(value: Any, what: str) -> Transform:
    """A rigid transform from 16 row-major values (metres), checked like ``check_transform``."""
    v = _numbers(value, 16, what).reshape(4, 4)
    R = _rotation(v[:3, :3].ravel(), what)
    if not np.allclose(v[3], [0.0, 0.0, 0.0, 1.0], atol=_ROT_TOL):
        raise InputError(f"{what} must end with the row 0 0 0 1; got {v[3].tolist()}")
    return _transform(R, v[:3, 3])


# ============================================================================ models
def bop_obj_ids(models: Iterable[ObjectModel]) -> dict[str, int]:
    """BOP object ids for ``models``: their ``obj_id`` if set, else the smallest unused ids.

    Parameters
    ----------
    models : iterable of ObjectModel

    Returns
    -------
    dict of str to int
        Model name → obj_id (≥ 1), in the order of ``models``.

    Raises
    ------
    InputError
        If two models share a name or an assigned ``obj_id``.

    Examples
    --------
    >>> from mvrec.data.model import ObjectModel
    >>> bop_obj_ids([ObjectModel(name="a"), ObjectModel(name="b", obj_id=1)])
    {'a': 2, 'b': 1}
    """
    models = list(models)
    names = [m.name for m in models]
    if len(set(names)) != len(names):
        raise InputError(f"model names must be unique; got {names}")
    taken = [int(m.obj_id) for m in models if m.obj_id > 0]
    dup = sorted({i for i in taken if taken.count(i) > 1})
    if dup:
        raise InputError(f"models share obj_id {dup}; give each model its own obj_id (or 0 to assign one)")
    used = set(taken)
    out: dict[str, int] = {}
    nxt = 1
    for m in models:
        if m.obj_id > 0:
            out[m.name] = int(m.obj_id)
            continue
        while nxt in used:
            nxt += 1
        out[m.name] = nxt
        used.add(nxt)
    return out


def _model_list(models: Seq[ObjectModel] | ModelDatabase) -> list[ObjectModel]:
    out = list(models.models if isinstance(models, ModelDatabase) else models)
    for m in out:
        if not isinstance(m, ObjectModel):
            raise InputError(f"models must be ObjectModel instances; got {type(m).__name__}")
    return out


def write_bop_models(
    models_dir: str | os.PathLike[str], models: Seq[ObjectModel] | ModelDatabase
) -> dict[str, int]:
    """Write object models as BOP ``models/``: PLY meshes in mm and ``models_info.json``.

    Parameters
    ----------
    models_dir : path-like
        Folder to write (created if needed).
    models : sequence of ObjectModel or ModelDatabase
        Models with meshes (metres).  Ids come from :func:`bop_obj_ids`.

    Returns
    -------
    dict of str to int
        Model name → obj_id, to pass to :func:`write_bop_scene`.

    Notes
    -----
    ``models_info.json`` holds, per obj_id, ``diameter`` (largest vertex distance),
    ``min_x/min_y/min_z`` and ``size_x/size_y/size_z`` (axis-aligned box) in mm, and, when the
    model has them, ``symmetries_discrete`` (flattened row-major 4×4, translation in mm) and
    ``symmetries_continuous`` (``{"axis": unit 3-vector, "offset": mm}``).  The mvrec extension
    ``models_mvrec.json`` keeps each model's name, kind, aspects and part labels (part names
    and the part index of every triangle, in PLY triangle order).

    Raises
    ------
    InputError
        If a model has no mesh, names or ids collide, or a file cannot be written.
    """
    root = Path(models_dir)
    mlist = _model_list(models)
    ids = bop_obj_ids(mlist)
    meshes: dict[str, TriangleMesh] = {}
    for m in mlist:
        if m.mesh is None:
            raise InputError(
                f"model {m.name!r} has no mesh; BOP models are meshes (give it one, or use the V4R format "
                "for point-cloud models)"
            )
        meshes[m.name] = m.mesh
    _mkdir(root)
    info: dict[str, Any] = {}
    ext: dict[str, Any] = {}
    for m in sorted(mlist, key=lambda m: ids[m.name]):
        mesh = meshes[m.name]
        oid = ids[m.name]
        mesh_mm = dataclasses.replace(mesh, vertices=mesh.vertices * 1000.0)
        write_ply(root / f"obj_{oid:06d}.ply", mesh_mm, binary=True)
        lo = mesh.bounds[0] * 1000.0
        size = mesh.extent * 1000.0
        entry: dict[str, Any] = {
            "diameter": mesh.diameter * 1000.0,
            "min_x": float(lo[0]),
            "min_y": float(lo[1]),
            "min_z": float(lo[2]),
            "size_x": float(size[0]),
            "size_y": float(size[1]),
            "size_z": float(size[2]),
        }
        if m.symmetries_discrete:
            syms = []
            for S in m.symmetries_discrete:
                S_mm = np.array(S, dtype=np.float64)
                S_mm[:3, 3] *= 1000.0
                syms.append(_flat(S_mm))
            entry["symmetries_discrete"] = syms
        if m.symmetries_continuous:
            entry["symmetries_continuous"] = [
                {"axis": list(s.axis), "offset": [float(x) * 1000.0 for x in s.offset]}
                for s in m.symmetries_continuous
            ]
        info[str(oid)] = entry
        ext[str(oid)] = {
            "name": m.name,
            "kind": m.kind,
            "part_names": list(mesh.part_names),
            "triangle_parts": None if mesh.triangle_parts is None else mesh.triangle_parts.tolist(),
            "aspects": None if m.aspects is None else m.aspects.tolist(),
        }
    _write_json(root / "models_info.json", info)
    _write_json(root / _MODELS_EXT, {"format": _MODELS_FORMAT, "version": _VERSION, "models": ext}, depth=2)
    return ids


def _models_files(root: Path) -> tuple[dict[int, Any], dict[int, Any]]:
    """``models_info.json``'s entries and ``models_mvrec.json``'s (empty without that file), by obj_id."""
    info_path = root / "models_info.json"
    info = _load_json(
        info_path, hint="a BOP models folder needs models_info.json next to the obj_*.ply files"
    )
    with _in_file(info_path):
        entries = _int_keyed(_obj(info, "models_info.json"), "models_info.json")
    ext_path = root / _MODELS_EXT
    if not ext_path.exists():
        return entries, {}
    raw = _load_json(ext_path)
    with _in_file(ext_path):
        raw = _obj(raw, _MODELS_EXT)
        if raw.get("format") != _MODELS_FORMAT:
            raise InputError(f"'format' must be {_MODELS_FORMAT!r}; got {raw.get('format')!r}")
        return entries, _int_keyed(_obj(_key(raw, "models", _MODELS_EXT), "'models'"), "'models'")


def read_bop_models(models_dir: str | os.PathLike[str]) -> tuple[ObjectModel, ...]:
    """Read BOP ``models/`` as ObjectModels (metres), sorted by obj_id.

    Parameters
    ----------
    models_dir : path-like
        Folder with ``models_info.json`` and ``obj_OBJID.ply``.

    Returns
    -------
    tuple of ObjectModel
        Names, kinds, part labels and aspects come from ``models_mvrec.json`` when present;
        otherwise names are ``obj_000001`` … and kind is ``"imported"``.  ``obj_id`` is set and
        ``source_files`` names the PLY, so :meth:`ObjectModel.content_hash` follows the file.
        Pass the result to :class:`~mvrec.data.model.ModelDatabase` for a database.

    Raises
    ------
    InputError
        If ``models_info.json`` or a PLY is missing or malformed, a symmetry is not rigid, or
        ``models_mvrec.json`` holds aspects that are not 3-vectors or part labels that are not
        whole numbers.
    """
    return _read_models_with_info(Path(models_dir))[0]


def _read_models_with_info(root: Path) -> tuple[tuple[ObjectModel, ...], dict[int, dict[str, Any]]]:
    """:func:`read_bop_models` and the ``models_info.json`` entries it read them from (JSON
    objects, by obj_id), for a reader that needs more of them (the diameters) without parsing
    the file again."""
    info_path, ext_path = root / "models_info.json", root / _MODELS_EXT
    entries, ext = _models_files(root)
    out = []
    checked: dict[int, dict[str, Any]] = {}
    for oid, entry in entries.items():
        where = f"obj_id {oid}: "
        ply = root / f"obj_{oid:06d}.ply"
        if not ply.exists():
            raise InputError(
                f"mesh of obj_id {oid} listed in models_info.json not found; expected obj_{oid:06d}.ply",
                source=str(ply),
            )
        mesh_mm = read_ply_mesh(ply)
        mesh = dataclasses.replace(mesh_mm, vertices=mesh_mm.vertices / 1000.0)
        with _in_file(info_path, where):
            entry = checked[oid] = _obj(entry, "entry")
            sym_d = []
            for i, s in enumerate(_list(entry.get("symmetries_discrete", []), "symmetries_discrete")):
                S = _T16(s, f"symmetries_discrete[{i}]")
                S[:3, 3] /= 1000.0
                sym_d.append(S)
            sym_c = []
            for i, s in enumerate(_list(entry.get("symmetries_continuous", []), "symmetries_continuous")):
                s = _obj(s, f"symmetries_continuous[{i}]")
                axis = _numbers(_key(s, "axis", f"symmetries_continuous[{i}]"), 3, "axis")
                offset = _numbers(s.get("offset", [0.0, 0.0, 0.0]), 3, "offset") / 1000.0
                sym_c.append(
                    ContinuousSymmetry(
                        axis=(float(axis[0]), float(axis[1]), float(axis[2])),
                        offset=(float(offset[0]), float(offset[1]), float(offset[2])),
                    )
                )
        name, kind, aspects = f"obj_{oid:06d}", "imported", None
        if oid in ext:
            with _in_file(ext_path, where):
                e = _obj(ext[oid], "entry")
                name = str(_key(e, "name", "entry"))
                kind = str(e.get("kind", kind))
                if e.get("aspects") is not None:
                    aspects = _vectors3(e["aspects"], "aspects")
                parts = e.get("triangle_parts")
                if parts is not None:
                    tp = _whole_numbers(parts, "triangle_parts")
                    if tp.shape != (mesh.n_triangles,):
                        raise InputError(
                            f"triangle_parts has {tp.size} entries but obj_{oid:06d}.ply has "
                            f"{mesh.n_triangles} triangles; the PLY and the sidecar are out of step, "
                            "rewrite both with write_bop_models"
                        )
                    mesh = dataclasses.replace(
                        mesh,
                        triangle_parts=tp,
                        part_names=tuple(_list(e.get("part_names", []), "part_names")),
                    )
        with _in_file(info_path, where):
            out.append(
                ObjectModel(
                    name=name,
                    mesh=mesh,
                    kind=kind,
                    symmetries_discrete=tuple(sym_d),
                    symmetries_continuous=tuple(sym_c),
                    aspects=aspects,
                    source_files=(str(ply),),
                    obj_id=oid,
                )
            )
    return tuple(out), checked


# ============================================================================ scenes: writing
def _bbox_obj(model: ObjectModel | None, T_cam_obj: Transform, K: CameraIntrinsics) -> list[int]:
    """Box [x, y, w, h] (px) of the projected model vertices, as BOP's calc_gt_info (unclipped)."""
    if model is None or model.mesh is None:
        return [-1, -1, -1, -1]
    pts = model.mesh.vertices @ T_cam_obj[:3, :3].T + T_cam_obj[:3, 3]
    uv = project_points(pts[pts[:, 2] > 0], K)
    if len(uv) == 0:
        return [-1, -1, -1, -1]
    lo, hi = np.floor(uv.min(axis=0)), np.floor(uv.max(axis=0))
    return [int(lo[0]), int(lo[1]), int(hi[0] - lo[0]), int(hi[1] - lo[1])]


def _event_json(e: SceneEvent) -> dict[str, Any]:
    return {
        "t": e.t,
        "kind": e.kind,
        "instance_id": int(e.instance_id),
        "model": e.model,
        "T_world_obj": None if e.T_world_obj is None else _flat(e.T_world_obj),
    }


def _event_from_json(value: Any, what: str) -> SceneEvent:
    e = _obj(value, what)
    return SceneEvent(
        t=_float(_key(e, "t", what), f"{what} t"),
        kind=str(_key(e, "kind", what)),
        instance_id=_int(_key(e, "instance_id", what), f"{what} instance_id"),
        model=str(e.get("model", "")),
        T_world_obj=_opt_T(e.get("T_world_obj"), f"{what} T_world_obj"),
    )


def write_bop_scene(
    scene_dir: str | os.PathLike[str],
    frames: Seq[Frame],
    ground_truth: Seq[FrameGroundTruth] | None = None,
    *,
    obj_ids: Mapping[str, int] | None = None,
    models: Seq[ObjectModel] | ModelDatabase = (),
    depth_scale_mm: float = DEFAULT_DEPTH_SCALE_MM,
    events: Seq[SceneEvent] = (),
    name: str = "",
    database: Seq[str] = (),
) -> Path:
    """Write frames (and their ground truth) as one BOP scene folder, plus the mvrec extension.

    Image ids are the positions of the frames in ``frames`` (0, 1, …); ``Frame.index`` is kept
    in the extension.  One scene normally holds one observer's frames (see
    :func:`write_bop_dataset`), but each image records its own observer.

    Parameters
    ----------
    scene_dir : path-like
        Scene folder to write (created if needed).  Existing files of the same names are
        overwritten.
    frames : sequence of Frame
        The images, in the order their image ids should follow.
    ground_truth : sequence of FrameGroundTruth, optional
        One per frame.  Without it no ``scene_gt*.json`` or masks are written.
    obj_ids : mapping of str to int, optional
        Model name → BOP obj_id; every model named in ``ground_truth`` needs one.  Defaults to
        :func:`bop_obj_ids` of ``models``.
    models : sequence of ObjectModel or ModelDatabase, optional
        Used for ``bbox_obj`` (projected mesh vertices) and for the default ``obj_ids``.
    depth_scale_mm : float, default DEFAULT_DEPTH_SCALE_MM (0.1)
        Millimetres per depth-PNG unit, written as ``depth_scale``.
    events : sequence of SceneEvent, optional
        Scene changes, kept in the extension.
    name : str, optional
        Sequence name, kept in the extension.
    database : sequence of str, optional
        Names of the models in the recognition database (``Sequence.models``), kept in the
        extension.

    Returns
    -------
    Path
        ``scene_dir``.

    Raises
    ------
    InputError
        If ``ground_truth`` does not match ``frames``, a model has no obj_id, an instance mask
        holds ids without ground truth or has the wrong size, or an image cannot be written
        (e.g. depth beyond ``65535 × depth_scale_mm`` mm, part labels beyond 16 bits).
    """
    out = Path(scene_dir)
    frames = list(frames)
    for i, f in enumerate(frames):
        if not isinstance(f, Frame):
            raise InputError(f"frames[{i}] must be a Frame; got {type(f).__name__}")
    gts = None if ground_truth is None else list(ground_truth)
    if gts is not None and len(gts) != len(frames):
        raise InputError(f"ground_truth must have one entry per frame ({len(frames)}); got {len(gts)}")
    mlist = _model_list(models)
    by_name = {m.name: m for m in mlist}
    ids = dict(obj_ids) if obj_ids is not None else bop_obj_ids(mlist)
    scale = float(depth_scale_mm)
    if not np.isfinite(scale) or scale <= 0:
        raise InputError(f"depth_scale_mm must be a finite number > 0; got {depth_scale_mm!r}")

    _mkdir(out)
    cams: dict[str, Any] = {}
    scene_gt: dict[str, Any] = {}
    scene_info: dict[str, Any] = {}
    ext_images: dict[str, Any] = {}
    for im, f in enumerate(frames):
        key = str(im)
        stem = f"{im:06d}"
        K = f.intrinsics
        cam: dict[str, Any] = {"cam_K": _flat(K.K), "depth_scale": scale}
        if f.T_world_cam is not None:
            T_cw = invert(f.T_world_cam)
            cam["cam_R_w2c"] = _flat(T_cw[:3, :3])
            cam["cam_t_w2c"] = _flat(T_cw[:3, 3] * 1000.0)
        cams[key] = cam
        if f.rgb is not None:
            write_rgb(_mkdir(out / "rgb") / f"{stem}.png", f.rgb)
        if f.depth is not None:
            write_depth_png(_mkdir(out / "depth") / f"{stem}.png", f.depth, depth_scale_mm=scale)
        if f.mask is not None:
            write_mask_png(_mkdir(out / "frame_mask") / f"{stem}.png", f.mask, bit_depth=16)
        e_img: dict[str, Any] = {
            "t": f.t,
            "observer": f.observer,
            "index": int(f.index),
            "width": K.width,
            "height": K.height,
            "rgb": f.rgb is not None,
            "depth": f.depth is not None,
            "mask": f.mask is not None,
            "rois": [list(r) for r in f.rois],
            "T_odom_cam": None if f.T_odom_cam is None else _flat(f.T_odom_cam),
        }
        if gts is not None:
            g = gts[im]
            if not isinstance(g, FrameGroundTruth):
                raise InputError(f"ground_truth[{im}] must be a FrameGroundTruth; got {type(g).__name__}")
            e_img["gt"] = _write_frame_gt(out, im, f, g, ids, by_name, scene_gt, scene_info)
        ext_images[key] = e_img

    _write_json(out / "scene_camera.json", cams)
    if gts is not None:
        _write_json(out / "scene_gt.json", scene_gt)
        _write_json(out / "scene_gt_info.json", scene_info)
    ext = {
        "format": _SCENE_FORMAT,
        "version": _VERSION,
        "name": str(name),
        "models": [str(n) for n in database],
        "has_ground_truth": gts is not None,
        "events": [_event_json(e) for e in events],
        "images": ext_images,
    }
    _write_json(out / _SCENE_EXT, ext, depth=3)
    return out


def _write_frame_gt(
    out: Path,
    im: int,
    f: Frame,
    g: FrameGroundTruth,
    ids: Mapping[str, int],
    by_name: Mapping[str, ObjectModel],
    scene_gt: dict[str, Any],
    scene_info: dict[str, Any],
) -> dict[str, Any]:
    """Write one frame's GT entries, masks and part mask; return its extension record."""
    stem = f"{im:06d}"
    check_mask_sizes(g, f, im)  # ground truth given apart from a Sequence is checked here
    inst_ids = [o.instance_id for o in g.objects]
    if len(set(inst_ids)) != len(inst_ids):
        raise InputError(f"ground_truth[{im}] lists instance ids {inst_ids}; each may appear once per frame")
    if g.instance_mask is not None:
        extra = sorted(set(np.unique(g.instance_mask).tolist()) - {0, *inst_ids})
        if extra:
            raise InputError(
                f"ground_truth[{im}].instance_mask holds instance ids {extra} that have no ObjectGroundTruth; "
                "BOP masks are per ground-truth entry, so add the objects or clear those pixels"
            )
    gt_list, info_list, objs = [], [], []
    for k, o in enumerate(g.objects):
        if o.model not in ids:
            raise InputError(
                f"ground_truth[{im}] has model {o.model!r} with no BOP obj_id; pass its ObjectModel in "
                f"models (distractors too) or add it to obj_ids (known: {sorted(ids)})"
            )
        T = o.T_cam_obj
        gt_list.append(
            {
                "cam_R_m2c": _flat(T[:3, :3]),
                "cam_t_m2c": _flat(T[:3, 3] * 1000.0),
                "obj_id": int(ids[o.model]),
            }
        )
        valid = -1
        if g.instance_mask is not None:
            vis = g.instance_mask == o.instance_id
            write_mask_png(_mkdir(out / "mask_visib") / f"{stem}_{k:06d}.png", vis)
            if f.depth is not None:
                valid = int(np.count_nonzero(vis & (f.depth > 0)))
        info_list.append(
            {
                "bbox_obj": _bbox_obj(by_name.get(o.model), T, f.intrinsics),
                "bbox_visib": [int(x) for x in o.bbox_visib],
                "px_count_all": int(o.px_count_all),
                "px_count_valid": valid,
                "px_count_visib": int(o.px_count_visib),
                "visib_fract": float(o.visible_fraction),
            }
        )
        objs.append(
            {
                "instance_id": int(o.instance_id),
                "model": o.model,
                "in_database": bool(o.in_database),
                "T_world_obj": None if o.T_world_obj is None else _flat(o.T_world_obj),
            }
        )
    if g.part_mask is not None:
        write_mask_png(_mkdir(out / "part_mask") / f"{stem}.png", g.part_mask, bit_depth=16)
    scene_gt[str(im)] = gt_list
    scene_info[str(im)] = info_list
    return {
        "instance_mask": g.instance_mask is not None,
        "part_mask": g.part_mask is not None,
        "part_names": {str(k): list(v) for k, v in g.part_names.items()},
        "objects": objs,
    }


# ============================================================================ scenes: reading
_RGB_SUFFIXES = (".png", ".jpg", ".jpeg")


def _find_image(folder: Path, stem: str, suffixes: tuple[str, ...]) -> Path | None:
    for s in suffixes:
        p = folder / f"{stem}{s}"
        if p.exists():
            return p
    return None


def _read_scene_ext(root: Path) -> tuple[dict[str, Any] | None, dict[int, dict[str, Any]]]:
    path = root / _SCENE_EXT
    if not path.exists():
        return None, {}
    raw = _load_json(path)
    with _in_file(path):
        ext = _obj(raw, _SCENE_EXT)
        if ext.get("format") != _SCENE_FORMAT:
            raise InputError(f"'format' must be {_SCENE_FORMAT!r}; got {ext.get('format')!r}")
        if _int(ext.get("version"), "'version'") > _VERSION:
            raise InputError(f"written by a newer mvrec (version {ext['version']}); upgrade mvrec to read it")
        images = {
            k: _obj(v, f"image {k}")
            for k, v in _int_keyed(_obj(_key(ext, "images", _SCENE_EXT), "'images'"), "'images'").items()
        }
    return ext, images


def _scene_json(root: Path, name: str, hint: str) -> dict[int, Any]:
    """The entries of the scene folder ``root``'s ``name`` (``scene_camera.json``,
    ``scene_gt.json``, ``scene_gt_info.json``) by image id, in id order; ``hint`` is added to
    "file not found"."""
    path = root / name
    raw = _load_json(path, hint=hint)
    with _in_file(path):
        return _int_keyed(_obj(raw, name, keyed_by="image id"), name, ids="image id")


def _frame_id(root: Path, im: int, e: Mapping[str, Any] | None) -> tuple[float, str, int]:
    """``(t, observer, index)`` of image ``im`` of the scene folder ``root``, as its Frame gets
    them: from its ``scene_mvrec.json`` entry ``e``, else (``im`` seconds, the folder's name,
    ``im``) as for plain BOP data.  :func:`read_bop_scene` and :func:`bop_image_ids` both read
    them here, so a frame is always found by what it was read with."""
    if e is None:
        return float(im), root.name, im
    with _in_file(root / _SCENE_EXT, f"image {im}: "):
        return (
            _float(_key(e, "t", "the entry"), "t"),
            str(_key(e, "observer", "the entry")),
            _int(e.get("index", im), "index"),
        )


def _camera_entry(cam: Any) -> tuple[NDArray[np.float64], float | None]:
    """An image's ``scene_camera.json`` entry: ``cam_K`` (3×3, px) and ``depth_scale`` (mm per
    depth unit; None when the entry has none).  Call inside ``_in_file(path, "image N: ")``."""
    cam = _obj(cam, "the entry")
    K = _numbers(_key(cam, "cam_K", "the entry"), 9, "cam_K").reshape(3, 3)
    depth_scale = None
    if "depth_scale" in cam:
        depth_scale = _float(cam["depth_scale"], "depth_scale")
        if depth_scale <= 0:
            raise InputError(f"depth_scale must be > 0 (mm per depth unit); got {depth_scale}")
    return K, depth_scale


def _gt_lists(
    root: Path, im: int, gt_all: Mapping[int, Any], info_all: Mapping[int, Any]
) -> tuple[list[Any], list[Any]]:
    """Image ``im``'s entries of ``scene_gt.json`` (``gt_all``) and ``scene_gt_info.json``
    (``info_all``, :func:`_scene_json`) of the scene folder ``root``: lists of one length."""
    gt_path, info_path = root / "scene_gt.json", root / "scene_gt_info.json"
    where = f"image {im}: "
    if im not in gt_all:
        raise InputError(f"{where}listed in scene_camera.json but has no entry here", source=str(gt_path))
    if im not in info_all:
        raise InputError(f"{where}listed in scene_camera.json but has no entry here", source=str(info_path))
    with _in_file(gt_path, where):
        entries = _list(gt_all[im], "the entry")
    with _in_file(info_path, where):
        infos = _list(info_all[im], "the entry")
        if len(infos) != len(entries):
            raise InputError(f"has {len(infos)} entries but scene_gt.json has {len(entries)} for this image")
    return entries, infos


def _gt_pose(
    entry: Any, *, always_project: bool = False
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """A ``scene_gt.json`` entry: ``obj_id``, ``cam_R_m2c`` (3×3, see :func:`_rotation` for
    ``always_project``) and ``cam_t_m2c`` (mm, as in the file).  Call inside ``_in_file``."""
    ge = _obj(entry, "the entry")
    oid = _int(_key(ge, "obj_id", "the entry"), "obj_id")
    R = _rotation(
        _numbers(_key(ge, "cam_R_m2c", "the entry"), 9, "cam_R_m2c"),
        "cam_R_m2c",
        always_project=always_project,
    )
    return oid, R, _numbers(_key(ge, "cam_t_m2c", "the entry"), 3, "cam_t_m2c")


def _visib_fract(entry: Any) -> float:
    """A ``scene_gt_info.json`` entry's ``visib_fract``, in [0, 1].  Call inside ``_in_file``."""
    vf = _float(_key(_obj(entry, "the entry"), "visib_fract", "the entry"), "visib_fract")
    if not 0.0 <= vf <= 1.0:
        raise InputError(f"visib_fract must lie in [0, 1] (visible over all pixels); got {vf}")
    return vf


def _names_by_obj_id(models: Seq[ObjectModel] | ModelDatabase | Mapping[int, str] | None) -> dict[int, str]:
    if models is None:
        return {}
    if isinstance(models, Mapping):
        return {int(k): str(v) for k, v in models.items()}
    return {v: k for k, v in bop_obj_ids(_model_list(models)).items()}


def _read_frame(
    root: Path,
    im: int,
    cam: Any,
    e: dict[str, Any] | None,
    image_size: tuple[int, int] | None,
) -> Frame:
    cam_path = root / "scene_camera.json"
    ext_path = root / _SCENE_EXT
    where = f"image {im}: "
    stem = f"{im:06d}"
    with _in_file(cam_path, where):
        K, depth_scale = _camera_entry(cam)
        cam = _obj(cam, "the entry")
        has_R, has_t = "cam_R_w2c" in cam, "cam_t_w2c" in cam
        if has_R != has_t:
            raise InputError("cam_R_w2c and cam_t_w2c must be given together (or neither)")
        T_world_cam = None
        if has_R:
            R = _rotation(_numbers(cam["cam_R_w2c"], 9, "cam_R_w2c"), "cam_R_w2c")
            t = _numbers(cam["cam_t_w2c"], 3, "cam_t_w2c") / 1000.0
            T_world_cam = invert(_transform(R, t))
    t_s, observer, index = _frame_id(root, im, e)
    size = image_size
    want_rgb: bool | None = None
    want_depth: bool | None = None
    frame_mask = None
    rois: list[Any] = []
    T_odom_cam = None
    if e is not None:
        with _in_file(ext_path, where):
            size = (
                _int(_key(e, "height", "the entry"), "height"),
                _int(_key(e, "width", "the entry"), "width"),
            )
            want_rgb = _bool(e.get("rgb", False), "rgb")
            want_depth = _bool(e.get("depth", False), "depth")
            rois = _list(e.get("rois", []), "rois")
            T_odom_cam = _opt_T(e.get("T_odom_cam"), "T_odom_cam")
            if _bool(e.get("mask", False), "mask"):
                mp = root / "frame_mask" / f"{stem}.png"
                frame_mask = read_mask_png(mp, expected_size=size).astype(np.int32)

    rgb = None
    rgb_path = _find_image(root / "rgb", stem, _RGB_SUFFIXES)
    if want_rgb is None:
        want_rgb = (root / "rgb").is_dir()
    if want_rgb:
        if rgb_path is None:
            raise InputError(
                f"colour image of image {im} (listed in scene_camera.json) not found; restore the file or "
                "remove the image from scene_camera.json",
                source=str(root / "rgb" / f"{stem}.png"),
            )
        rgb = read_rgb(rgb_path, expected_size=size)
        size = rgb.shape[:2] if size is None else size
    depth = None
    depth_path = root / "depth" / f"{stem}.png"
    if want_depth is None:
        want_depth = (root / "depth").is_dir()
    if want_depth:
        if not depth_path.exists():
            raise InputError(
                f"depth image of image {im} (listed in scene_camera.json) not found; restore the file or "
                "remove the image from scene_camera.json",
                source=str(depth_path),
            )
        if depth_scale is None:
            raise InputError(
                f"{where}has a depth image but no depth_scale (mm per depth unit); add it",
                source=str(cam_path),
            )
        depth = read_depth_png(depth_path, depth_scale_mm=depth_scale, expected_size=size)
        size = depth.shape if size is None else size
    if size is None:
        raise InputError(
            f"{where}cannot tell the image size: there is no colour or depth image and no mvrec "
            "extension; pass image_size=(height, width)",
            source=str(cam_path),
        )
    with _in_file(cam_path, where):
        intrinsics = CameraIntrinsics.from_matrix(K, width=int(size[1]), height=int(size[0]))
        return Frame(
            t=t_s,
            observer=observer,
            intrinsics=intrinsics,
            rgb=rgb,
            depth=depth,
            T_world_cam=T_world_cam,
            T_odom_cam=T_odom_cam,
            mask=frame_mask,
            rois=tuple(tuple(r) for r in rois),
            index=index,
        )


def _read_scene_gt(
    root: Path,
    frames: list[Frame],
    im_ids: list[int],
    ext_images: Mapping[int, dict[str, Any]],
    names_by_id: Mapping[int, str],
) -> list[FrameGroundTruth]:
    gt_path = root / "scene_gt.json"
    info_path = root / "scene_gt_info.json"
    ext_path = root / _SCENE_EXT
    gt_all = _scene_json(
        root,
        "scene_gt.json",
        "BOP scenes keep object poses in scene_gt.json; pass with_ground_truth=False to read the "
        "images without ground truth",
    )
    info_all = _scene_json(
        root,
        "scene_gt_info.json",
        "mvrec needs the visible fractions it holds; compute it with the BOP toolkit's "
        "scripts/calc_gt_info.py, or pass with_ground_truth=False",
    )
    out = []
    for im, f in zip(im_ids, frames, strict=True):
        stem = f"{im:06d}"
        where = f"image {im}: "
        entries, infos = _gt_lists(root, im, gt_all, info_all)
        e_gt: dict[str, Any] | None = None
        e_objs: list[Any] = []
        if im in ext_images:
            with _in_file(ext_path, where):
                e_gt = _obj(_key(ext_images[im], "gt", "the entry"), "'gt'")
                e_objs = _list(_key(e_gt, "objects", "'gt'"), "'objects'")
                if len(e_objs) != len(entries):
                    raise InputError(f"lists {len(e_objs)} objects but scene_gt.json has {len(entries)}")
        obj_ids: list[int] = []
        poses: list[Transform] = []
        for k, ge in enumerate(entries):
            with _in_file(gt_path, f"{where}entry {k}: "):
                oid, R, t_mm = _gt_pose(ge)
                obj_ids.append(oid)
                poses.append(_transform(R, t_mm / 1000.0))
        objects = []
        for k, (oid, T) in enumerate(zip(obj_ids, poses, strict=True)):
            with _in_file(info_path, f"{where}entry {k}: "):
                vf = _visib_fract(infos[k])
                ie = _obj(infos[k], "the entry")
                px_all = _int(ie.get("px_count_all", 0), "px_count_all")
                px_visib = _int(ie.get("px_count_visib", 0), "px_count_visib")
                bbox = _numbers(ie.get("bbox_visib", [-1, -1, -1, -1]), 4, "bbox_visib")
            if e_gt is not None:
                with _in_file(ext_path, f"{where}object {k}: "):
                    eo = _obj(e_objs[k], "the entry")
                    inst = _int(_key(eo, "instance_id", "the entry"), "instance_id")
                    model = str(_key(eo, "model", "the entry"))
                    in_db = _bool(eo.get("in_database", True), "in_database")
                    T_world_obj = _opt_T(eo.get("T_world_obj"), "T_world_obj")
            else:
                # Plain BOP: an object's id is its obj_id if it appears once in the image,
                # else obj_id * 1000 + its rank among the entries with that obj_id (from 1).
                inst = oid if obj_ids.count(oid) == 1 else oid * 1000 + obj_ids[: k + 1].count(oid)
                model = names_by_id.get(oid, f"obj_{oid:06d}")
                in_db = True
                T_world_obj = None if f.T_world_cam is None else f.T_world_cam @ T
            with _in_file(gt_path, f"{where}entry {k}: "):
                objects.append(
                    ObjectGroundTruth(
                        instance_id=inst,
                        model=model,
                        T_cam_obj=T,
                        T_world_obj=T_world_obj,
                        visible_fraction=vf,
                        px_count_all=px_all,
                        px_count_visib=px_visib,
                        bbox_visib=(int(bbox[0]), int(bbox[1]), int(bbox[2]), int(bbox[3])),
                        in_database=in_db,
                    )
                )
        size = f.intrinsics.shape
        want_masks = (root / "mask_visib").is_dir() if e_gt is None else bool(e_gt.get("instance_mask"))
        instance_mask = None
        if want_masks:
            instance_mask = np.zeros(size, dtype=np.int32)
            for k, o in enumerate(objects):
                mp = root / "mask_visib" / f"{stem}_{k:06d}.png"
                if not mp.exists():
                    raise InputError(
                        f"visible mask of image {im}, ground-truth entry {k} not found; every entry of "
                        "scene_gt.json needs one when mask_visib/ exists",
                        source=str(mp),
                    )
                instance_mask[read_mask_png(mp, expected_size=size) > 0] = o.instance_id
        part_mask = None
        part_names: dict[str, tuple[str, ...]] = {}
        if e_gt is not None:
            with _in_file(ext_path, where):
                if _bool(e_gt.get("part_mask", False), "part_mask"):
                    part_mask = read_mask_png(root / "part_mask" / f"{stem}.png", expected_size=size)
                pn = _obj(e_gt.get("part_names", {}), "part_names")
                part_names = {str(k): tuple(str(x) for x in _list(v, "part_names")) for k, v in pn.items()}
        out.append(
            FrameGroundTruth(
                objects=tuple(objects),
                instance_mask=instance_mask,
                part_mask=part_mask,
                part_names=part_names,
            )
        )
    return out


def read_bop_scene(
    scene_dir: str | os.PathLike[str],
    *,
    models: Seq[ObjectModel] | ModelDatabase | Mapping[int, str] | None = None,
    image_size: tuple[int, int] | None = None,
    with_ground_truth: bool = True,
) -> Sequence:
    """Read one BOP scene folder as a Sequence (metres, seconds).

    Parameters
    ----------
    scene_dir : path-like
        Folder with ``scene_camera.json`` (and ``scene_gt.json``, ``scene_gt_info.json``,
        ``rgb/``, ``depth/``, ``mask_visib/``).
    models : sequence of ObjectModel, ModelDatabase or mapping of obj_id to name, optional
        Names the objects of a plain BOP scene (ids as :func:`bop_obj_ids` assigns them).
        Without it, and without the mvrec extension, objects are named ``obj_000001`` ….
    image_size : (int, int), optional
        (height, width) of every image, e.g. from ``camera.json``; used only when the mvrec
        extension is absent.  Otherwise the size is taken from the images themselves.
    with_ground_truth : bool, default True
        Read ``scene_gt.json`` and ``scene_gt_info.json``.  False reads the images only.

    Returns
    -------
    Sequence
        Frames sorted by (t, observer) with their ground truth.  With ``scene_mvrec.json`` the
        sequence is the one :func:`write_bop_scene` wrote.  Without it (plain BOP data):
        ``t`` = image id in seconds, ``observer`` = the folder name, ``index`` = image id, no
        odometry, ``T_world_obj = T_world_cam · T_cam_obj`` where the camera pose is given,
        ``in_database`` = True, and an object's ``instance_id`` is its obj_id if it appears
        once in the image, else ``obj_id · 1000 + k`` for its k-th appearance.

    Raises
    ------
    InputError
        Naming the file, if a file is missing (an image listed in ``scene_camera.json``,
        ``scene_gt.json``, a mask), JSON is malformed or holds NaN/inf, ``cam_K``/R/t have the
        wrong number of values or R is not a rotation, or an image has the wrong size.
    """
    root = Path(scene_dir)
    if not root.is_dir():
        raise InputError("BOP scene folder not found", source=str(root))
    cams = _scene_json(root, "scene_camera.json", _CAMERA_HINT)
    ext, ext_images = _read_scene_ext(root)
    if ext is not None and set(ext_images) != set(cams):
        missing = sorted(set(cams) - set(ext_images))
        unknown = sorted(set(ext_images) - set(cams))
        raise InputError(
            f"the images do not match scene_camera.json (missing here: {missing}, not in scene_camera.json: "
            f"{unknown}); rewrite the scene or delete this extension file to read it as plain BOP",
            source=str(root / _SCENE_EXT),
        )
    im_ids = list(cams)
    frames = [_read_frame(root, im, cams[im], ext_images.get(im), image_size) for im in im_ids]
    has_gt = True
    if ext is not None:
        with _in_file(root / _SCENE_EXT):
            has_gt = _bool(ext.get("has_ground_truth", True), "has_ground_truth")
    gts = None
    if with_ground_truth and has_gt:
        gts = _read_scene_gt(root, frames, im_ids, ext_images, _names_by_obj_id(models))
    events: list[SceneEvent] = []
    name, database = root.name, []
    if ext is not None:
        with _in_file(root / _SCENE_EXT):
            events = [
                _event_from_json(e, f"events[{i}]")
                for i, e in enumerate(_list(ext.get("events", []), "events"))
            ]
            name = str(ext.get("name", name))
            database = [str(n) for n in _list(ext.get("models", []), "models")]
    elif models is not None:
        database = list(_names_by_obj_id(models).values())
    order = sorted(range(len(frames)), key=lambda i: (frames[i].t, frames[i].observer))
    return Sequence(
        frames=tuple(frames[i] for i in order),
        ground_truth=None if gts is None else tuple(gts[i] for i in order),
        events=tuple(events),
        models=tuple(database),
        name=name,
    )


# ============================================================================ datasets
def write_bop_dataset(
    root: str | os.PathLike[str],
    sequence: Sequence,
    models: Seq[ObjectModel] | ModelDatabase,
    *,
    depth_scale_mm: float = DEFAULT_DEPTH_SCALE_MM,
    split: str = "test",
) -> Path:
    """Write a Sequence and its object models as a BOP dataset, one scene per observer.

    Parameters
    ----------
    root : path-like
        Dataset folder (created if needed).
    sequence : Sequence
        Frames of every observer, with ground truth if any.
    models : sequence of ObjectModel or ModelDatabase
        Every model named in the ground truth, distractors included (BOP needs a mesh per
        obj_id); ``sequence.models`` says which of them form the recognition database.
    depth_scale_mm : float, default DEFAULT_DEPTH_SCALE_MM (0.1)
        Millimetres per depth-PNG unit.
    split : str, default "test"
        Name of the split folder.

    Returns
    -------
    Path
        ``root``, holding ``models/``, ``camera.json`` (the first frame's camera),
        ``dataset_info.json`` (mvrec extension: name, observer → scene id, database models,
        events) and ``SPLIT/000001/ …``: scene ids 1, 2, … follow ``sequence.observers``.

    Raises
    ------
    InputError
        As :func:`write_bop_models` and :func:`write_bop_scene`.
    """
    out = _mkdir(Path(root))
    if not isinstance(sequence, Sequence):
        raise InputError(f"sequence must be a mvrec Sequence; got {type(sequence).__name__}")
    if not split or any(c in split for c in "/\\") or split in (".", ".."):
        raise InputError(f"split must be a plain folder name such as 'test'; got {split!r}")
    mlist = _model_list(models)
    ids = write_bop_models(out / "models", mlist)
    if sequence.frames:
        K = sequence.frames[0].intrinsics
        _write_json(
            out / "camera.json",
            {
                "cx": K.cx,
                "cy": K.cy,
                "depth_scale": float(depth_scale_mm),
                "fx": K.fx,
                "fy": K.fy,
                "height": K.height,
                "width": K.width,
            },
        )
    scenes: dict[str, int] = {}
    gts = sequence.ground_truth
    for sid, observer in enumerate(sequence.observers, start=1):
        idx = [i for i, f in enumerate(sequence.frames) if f.observer == observer]
        write_bop_scene(
            out / split / f"{sid:06d}",
            [sequence.frames[i] for i in idx],
            None if gts is None else [gts[i] for i in idx],
            obj_ids=ids,
            models=mlist,
            depth_scale_mm=depth_scale_mm,
            events=sequence.events,
            name=sequence.name,
            database=sequence.models,
        )
        scenes[observer] = sid
    _write_json(
        out / _DATASET_INFO,
        {
            "format": _DATASET_FORMAT,
            "version": _VERSION,
            "name": sequence.name,
            "split": split,
            "observers": scenes,
            "models": list(sequence.models),
            "events": [_event_json(e) for e in sequence.events],
        },
        depth=2,
    )
    return out


def read_bop_dataset(
    root: str | os.PathLike[str],
    *,
    split: str = "test",
    with_ground_truth: bool = True,
    models_dir: str | os.PathLike[str] | None = None,
) -> tuple[Sequence, tuple[ObjectModel, ...]]:
    """Read a BOP dataset as one Sequence (all scenes merged) and its object models.

    Parameters
    ----------
    root : path-like
        Dataset folder with ``SPLIT/<scene id>/`` and, unless ``models_dir`` is given,
        ``models/``.
    split : str, default "test"
        Split folder to read.
    with_ground_truth : bool, default True
        Read the ground truth of every scene.
    models_dir : path-like, optional
        A BOP models folder (``models_info.json`` and ``obj_OBJID.ply``, as
        :func:`read_bop_models` reads) used instead of ``ROOT/models``: BOP ships the models as
        an archive of their own (``ycbv_models.zip`` beside ``ycbv_test_bop19.zip``), which may
        be unpacked elsewhere.  The ground truth's obj_ids name its models as with
        ``ROOT/models``.  Default: ``ROOT/models``.

    Returns
    -------
    sequence : Sequence
        Frames of every scene sorted by (t, observer).  With mvrec's ``dataset_info.json`` the
        scenes are those it lists and name, database models and events are restored; otherwise
        every numeric scene folder is read (observer = folder name) and all models count as the
        database.
    models : tuple of ObjectModel
        From ``models_dir``, else ``models/`` (:func:`read_bop_models`).

    Raises
    ------
    InputError
        Naming the file, as :func:`read_bop_models` and :func:`read_bop_scene`; also if the
        split folder or a listed scene is missing, if the split holds no scene folder, if
        ``models_dir`` is not given and ``ROOT/models/models_info.json`` does not exist (saying
        to pass ``models_dir``), or if ``models_dir`` holds no ``models_info.json`` (without it
        its files cannot be matched to the ground truth's obj_ids).
    """
    base = Path(root)
    if not base.is_dir():
        what = "is a file" if base.exists() else "does not exist"
        raise InputError(
            f"{what}; expected a BOP dataset folder (models/, {split}/, as `mvrec simulate` writes)",
            source=str(base),
        )
    if models_dir is None and not (base / "models").is_dir() and not (base / split).is_dir():
        raise InputError(
            f"not a BOP dataset folder: it has neither models/ nor {split}/ "
            "(as `mvrec simulate` or write_bop_dataset writes)",
            source=str(base),
        )
    if models_dir is None:
        own_info = base / "models" / "models_info.json"
        if not own_info.is_file():
            raise InputError(
                "file not found: the dataset has no models of its own. BOP ships them as an archive "
                "of their own (e.g. ycbv_models.zip beside ycbv_test_bop19.zip): pass the BOP models "
                "folder (models_info.json, obj_XXXXXX.ply) as models_dir= (--models of mvrec run)",
                source=str(own_info),
            )
    else:
        given_info = Path(models_dir) / "models_info.json"
        if not given_info.is_file():
            raise InputError(
                "file not found, so models_dir is not a BOP models folder: its files cannot be matched "
                "to the ground truth's obj_ids without it; pass the BOP models folder (models_info.json, "
                "obj_XXXXXX.ply) as models_dir= (--models of mvrec run)",
                source=str(given_info),
            )
    models = read_bop_models(base / "models" if models_dir is None else Path(models_dir))
    split_dir = base / split
    if not split_dir.is_dir():
        raise InputError(
            f"split folder {split!r} not found; is this a BOP dataset root?", source=str(split_dir)
        )
    image_size = None
    cam_path = base / "camera.json"
    if cam_path.exists():
        with _in_file(cam_path):
            cam = _obj(_load_json(cam_path), "camera.json")
            image_size = (
                _int(_key(cam, "height", "camera.json"), "height"),
                _int(_key(cam, "width", "camera.json"), "width"),
            )
    info = _dataset_info(base)
    info_path = base / _DATASET_INFO
    name, database, events = base.name, [m.name for m in models], []
    scene_dirs = _scene_dirs(split_dir, info, info_path)
    if info is not None:
        with _in_file(info_path):
            name = str(info.get("name", name))
            database = [str(n) for n in _list(info.get("models", database), "models")]
            events = [
                _event_from_json(e, f"events[{i}]")
                for i, e in enumerate(_list(info.get("events", []), "events"))
            ]
        for d in scene_dirs:
            if not d.is_dir():
                raise InputError(f"scene folder listed in {_DATASET_INFO} not found", source=str(d))
    else:
        if not scene_dirs:
            raise InputError(
                "no scene folder (000001, …) in the split; a BOP split holds one folder per scene, "
                "named by its scene id",
                source=str(split_dir),
            )
    frames: list[Frame] = []
    gts: list[FrameGroundTruth | None] = []
    for d in scene_dirs:
        s = read_bop_scene(d, models=models, image_size=image_size, with_ground_truth=with_ground_truth)
        frames.extend(s.frames)
        gts.extend(s.ground_truth if s.ground_truth is not None else [None] * len(s.frames))
        if info is None and not events:
            events = list(s.events)
    have = [g is not None for g in gts]
    if any(have) and not all(have):
        raise InputError(
            "some scenes have ground truth and some do not; read with with_ground_truth=False",
            source=str(split_dir),
        )
    order = sorted(range(len(frames)), key=lambda i: (frames[i].t, frames[i].observer))
    present = [g for g in gts if g is not None]  # all of gts when every scene has ground truth
    ground_truth = tuple(present[i] for i in order) if all(have) and have else None
    sequence = Sequence(
        frames=tuple(frames[i] for i in order),
        ground_truth=ground_truth,
        events=tuple(events),
        models=tuple(database),
        name=name,
    )
    return sequence, models


# ============================================================================ BOP19 results
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BopResult:
    """One row of a BOP19 results file: an estimated pose of one object in one image.

    Attributes
    ----------
    scene_id, im_id, obj_id : int
        BOP ids.
    score : float
        Confidence of the estimate (higher is better).
    T_cam_obj : ndarray, shape (4, 4)
        Estimated model-to-camera pose, metres (the file holds R row-major and t in mm).  A
        translation farther than :data:`~mvrec.data.frame.MAX_MEDIAN_DEPTH` (100 m) from the
        camera is refused as millimetres, as a ground-truth pose's is
        (:class:`~mvrec.data.ObjectGroundTruth`).
    time : float
        Seconds spent on the whole image (the same for every row of an image), or −1 if unknown.
    """

    scene_id: int
    im_id: int
    obj_id: int
    score: float
    T_cam_obj: Transform
    time: float = -1.0

    def __post_init__(self) -> None:
        for name in ("scene_id", "im_id", "obj_id"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 0:
                raise InputError(f"{name} must be an integer ≥ 0; got {v!r}")
            object.__setattr__(self, name, int(v))
        s = float(self.score)
        if not np.isfinite(s):
            raise InputError(f"score must be finite; got {s}")
        object.__setattr__(self, "score", s)
        object.__setattr__(self, "T_cam_obj", check_pose_in_metres(self.T_cam_obj, "T_cam_obj"))
        tm = float(self.time)
        if not np.isfinite(tm) or (tm < 0 and tm != -1.0):
            raise InputError(f"time must be ≥ 0 seconds or −1 (unknown); got {tm}")
        object.__setattr__(self, "time", tm)


def _check_timings(rows: Iterable[BopResult], source: str | None) -> None:
    times: dict[tuple[int, int], float] = {}
    for r in rows:
        key = (r.scene_id, r.im_id)
        if times.setdefault(key, r.time) != r.time:
            raise InputError(
                f"rows of scene {key[0]}, image {key[1]} have different times ({times[key]} and {r.time} s); "
                "BOP19 needs one time per image (the same on every row of the image)",
                source=source,
            )


def write_bop19_csv(path: str | os.PathLike[str], rows: Iterable[BopResult]) -> None:
    """Write pose estimates as a BOP19 results CSV (``scene_id,im_id,obj_id,score,R,t,time``).

    Parameters
    ----------
    path : path-like
        Output file; BOP names it ``METHOD_DATASET-SPLIT.csv``.
    rows : iterable of BopResult
        R is written as 9 space-separated row-major values, t as 3 values in mm.

    Raises
    ------
    InputError
        If the rows of one image disagree on the time (``check_consistent_timings``), or the
        file cannot be written.
    """
    p = Path(path)
    rows = list(rows)
    for i, r in enumerate(rows):
        if not isinstance(r, BopResult):
            raise InputError(f"rows[{i}] must be a BopResult; got {type(r).__name__}")
    _check_timings(rows, None)
    try:
        with p.open("w", encoding="utf-8", newline="") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(_BOP19_HEADER)
            for r in rows:
                T = r.T_cam_obj
                w.writerow(
                    [
                        r.scene_id,
                        r.im_id,
                        r.obj_id,
                        repr(r.score),
                        " ".join(repr(float(x)) for x in T[:3, :3].ravel()),
                        " ".join(repr(float(x)) for x in T[:3, 3] * 1000.0),
                        repr(r.time),
                    ]
                )
    except OSError as exc:
        raise InputError(f"cannot write the file ({exc.strerror or exc})", source=str(p)) from None


def read_bop19_csv(path: str | os.PathLike[str]) -> list[BopResult]:
    """Read a BOP19 results CSV.

    Parameters
    ----------
    path : path-like
        File with the header ``scene_id,im_id,obj_id,score,R,t,time``.

    Returns
    -------
    list of BopResult
        In file order; poses in metres.

    Raises
    ------
    InputError
        Naming the file and line, if the header is wrong, a row has the wrong number of columns
        or values (R needs 9, t needs 3), a value is not a finite number, R is not a rotation,
        t is more than 100 m (100,000 mm) from the camera, or the rows of one image disagree on
        the time.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError("results file not found", source=str(p)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the file ({exc})", source=str(p)) from None
    lines = list(csv.reader(text.splitlines()))
    if not lines or [c.strip() for c in lines[0]] != _BOP19_HEADER:
        got = ",".join(lines[0]) if lines else "an empty file"
        raise InputError(f"line 1 must be the header {','.join(_BOP19_HEADER)}; got {got!r}", source=str(p))
    out = []
    for lineno, cells in enumerate(lines[1:], start=2):
        if not cells or all(not c.strip() for c in cells):
            continue
        with _in_file(p, f"line {lineno}: "):
            if len(cells) != len(_BOP19_HEADER):
                raise InputError(f"expected {len(_BOP19_HEADER)} comma-separated columns; got {len(cells)}")
            try:
                scene_id, im_id, obj_id = (int(c) for c in cells[:3])
                score, time = float(cells[3]), float(cells[6])
                R = np.array([float(x) for x in cells[4].split()], dtype=np.float64)
                t = np.array([float(x) for x in cells[5].split()], dtype=np.float64)
            except ValueError as exc:
                raise InputError(f"not a number ({exc})") from None
            if R.size != 9:
                raise InputError(f"R must have 9 space-separated values; got {R.size}")
            if t.size != 3:
                raise InputError(f"t must have 3 space-separated values (mm); got {t.size}")
            if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
                raise InputError("R and t must be finite")
            T = _transform(_rotation(R, "R"), t / 1000.0)
            check_pose_in_metres(  # said for the file before BopResult says it for an array
                T,
                "T_cam_obj",
                hint=(
                    f"too far for an estimate of an object in view: BOP19's t is in millimetres, and this "
                    f"row's is {_flat(t)} (a file in micrometres? a lost estimate is better left out)"
                ),
            )
            out.append(
                BopResult(scene_id=scene_id, im_id=im_id, obj_id=obj_id, score=score, T_cam_obj=T, time=time)
            )
    _check_timings(out, str(p))
    return out


# ============================================================================ BOP ids of what was read
def _dataset_info(base: Path) -> dict[str, Any] | None:
    """mvrec's ``dataset_info.json`` of the dataset at ``base``, as :func:`read_bop_dataset` takes
    it (a file of another format is not mvrec's and is ignored there too); None without it."""
    path = base / _DATASET_INFO
    if not path.exists():
        return None
    raw = _load_json(path)
    return raw if isinstance(raw, dict) and raw.get("format") == _DATASET_FORMAT else None


def read_bop_database(root: str | os.PathLike[str]) -> tuple[str, ...] | None:
    """The database models a BOP dataset written by mvrec names: ``dataset_info.json``'s ``models``.

    mvrec's simulated scenes hold more objects than the recognition database (the table, the
    distractors); ``scene_gt.json`` lists them all, and only ``dataset_info.json`` (the mvrec
    extension) says which models the recognisers were given.

    Returns
    -------
    tuple of str or None
        Model names, as :func:`read_bop_models` names them (``models_mvrec.json``); None for a
        dataset without mvrec's ``dataset_info.json`` or without a ``models`` entry in it
        (plain BOP data, where :func:`read_bop_dataset` takes every model as the database).

    Raises
    ------
    InputError
        Naming the file, if it is malformed or ``models`` is not a list of names.
    """
    path = Path(root) / _DATASET_INFO
    info = _dataset_info(Path(root))
    if info is None or "models" not in info:
        return None
    with _in_file(path):
        names = _list(info["models"], "'models'")
        if not all(isinstance(n, str) and n for n in names):
            raise InputError(f"'models' must be a list of model names; got {names!r:.80}")
    return tuple(names)


def read_bop_obj_ids(models_dir: str | os.PathLike[str]) -> dict[str, int]:
    """Model name → obj_id of a BOP models folder, without reading its meshes.

    The names are those :func:`read_bop_models` gives: ``models_mvrec.json``'s, else
    ``obj_000001`` ….  For naming the objects of a BOP19 results file by the dataset's
    obj_ids, or its obj_ids by name, where the meshes are not needed.

    Returns
    -------
    dict of str to int
        In obj_id order.

    Raises
    ------
    InputError
        Naming the file, if ``models_info.json`` is missing or malformed, ``models_mvrec.json``
        is malformed, or two obj_ids have the same name.
    """
    root = Path(models_dir)
    entries, ext = _models_files(root)
    ext_path = root / _MODELS_EXT
    names = {oid: f"obj_{oid:06d}" for oid in entries}
    with _in_file(ext_path):
        for oid in entries:
            if oid in ext:
                names[oid] = str(_key(_obj(ext[oid], f"obj_id {oid}"), "name", f"obj_id {oid}"))
    out: dict[str, int] = {}
    for oid, name in names.items():
        if name in out:
            raise InputError(
                f"obj_ids {out[name]} and {oid} are both named {name!r}; give each model its own name",
                source=str(ext_path),
            )
        out[name] = oid
    return out


def _scene_dirs(split_dir: Path, info: dict[str, Any] | None, info_path: Path) -> list[Path]:
    """The scene folders :func:`read_bop_dataset` reads: those ``info`` (mvrec's
    ``dataset_info.json``, :func:`_dataset_info`) lists, else every numeric folder of the split,
    by scene id."""
    if info is not None:
        with _in_file(info_path):
            observers = _obj(_key(info, "observers", _DATASET_INFO), "'observers'")
            return [split_dir / f"{_int(v, f'scene id of {k!r}'):06d}" for k, v in observers.items()]
    return _numeric_scene_dirs(split_dir)


def _numeric_scene_dirs(split_dir: Path) -> list[Path]:
    """Every folder of the split named by a scene id (``000001`` …), by scene id: the scenes of
    plain BOP data."""
    return sorted(
        (d for d in split_dir.iterdir() if d.is_dir() and d.name.isdigit()), key=lambda d: int(d.name)
    )


def bop_image_ids(
    root: str | os.PathLike[str], frames: Iterable[Frame], *, split: str = "test"
) -> tuple[tuple[int, int], ...]:
    """The BOP ``(scene_id, im_id)`` of each of ``frames`` that :func:`read_bop_dataset` read from ``root``.

    :func:`read_bop_dataset` merges the scenes into one Sequence in time order and keeps no
    BOP ids, which a BOP19 results file names its images by.  A frame is known by what the
    reader gives it from the files: ``(observer, t, index)`` — ``scene_mvrec.json``'s entry of
    the image, else (the scene folder's name, im_id, im_id) as for plain BOP data.  This reads
    those from ``scene_camera.json`` and ``scene_mvrec.json`` (no image) and finds each frame
    by them, so the ids do not depend on the order of the frames: a subset
    (:func:`mvrec.eval.run_sequence.first_frames`) gets its own.

    Parameters
    ----------
    root : path-like
        The dataset folder the frames were read from.
    frames : iterable of Frame
        Frames :func:`read_bop_dataset` (``root``, ``split``) returned.
    split : str, default "test"
        The split they were read from.

    Returns
    -------
    tuple of (int, int)
        ``(scene_id, im_id)`` per frame, in the order of ``frames``.

    Raises
    ------
    InputError
        If a frame is no image of the split (frames read elsewhere, or changed), or two images
        of the split are the same frame to the reader (same observer, time and index: the
        frames cannot tell them apart), or a file is missing or malformed.
    """
    base = Path(root)
    split_dir = base / split
    if not split_dir.is_dir():
        raise InputError(
            f"split folder {split!r} not found; is this a BOP dataset root?", source=str(split_dir)
        )
    images: dict[tuple[str, float, int], list[tuple[int, int]]] = {}
    for d in _scene_dirs(split_dir, _dataset_info(base), base / _DATASET_INFO):
        if not d.name.isdigit():
            continue
        _, ext_images = _read_scene_ext(d)
        for im in _scene_json(d, "scene_camera.json", _CAMERA_HINT):
            t, observer, index = _frame_id(d, im, ext_images.get(im))
            images.setdefault((observer, t, index), []).append((int(d.name), im))
    out = []
    for i, f in enumerate(frames):
        if not isinstance(f, Frame):
            raise InputError(f"frames[{i}] must be a Frame; got {type(f).__name__}", source="frames")
        found = images.get((f.observer, f.t, f.index), [])
        what = f"frames[{i}] (observer {f.observer!r}, t={f.t:g} s, index {f.index})"
        if not found:
            raise InputError(
                f"{what} is no image of the split; give frames that read_bop_dataset read from this folder",
                source=str(split_dir),
            )
        if len(found) > 1:
            raise InputError(
                f"{what} could be any of the images (scene_id, im_id) {found}: they have the same "
                "observer, time and index; give each image its own time or index in scene_mvrec.json",
                source=str(split_dir),
            )
        out.append(found[0])
    return tuple(out)


__all__ += ["bop_image_ids", "load_bop_json", "read_bop_database", "read_bop_obj_ids"]


load_bop_json = _load_json
"""Parse one of a BOP dataset's JSON files (``load_bop_json(path, hint=...)``): NaN and Infinity
refused, every error an InputError naming the file, ``hint`` added to "file not found"."""
