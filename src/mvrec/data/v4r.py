"""Read and write the V4R library's file formats: model database, test sequences, results.

**Model database** (V4R ``docs/ObjectDetection.md``)::

    ROOT/<name>/3D_model.pcd                      full model cloud, object frame (metres)
    ROOT/<name>/views/cloud_000000.pcd            organised training view, camera frame
    ROOT/<name>/views/object_indices_000000.txt   indices of the object's points in that view
    ROOT/<name>/views/pose_000000.txt             4×4 pose: camera frame → object frame

The three prefixes can be changed (V4R's ``--cloud_fn_prefix``, ``--indices_fn_prefix``,
``--pose_fn_prefix``).  The pose maps view points into the common object frame
(``p_obj = pose · p_cam``, V4R's ``RegisteredViewsSource``), so mvrec calls it ``T_obj_cam``.
Object indices count points of the organised view in row-major order (``row · W + column``).
A V4R model has no mesh: :func:`read_v4r_models` returns :class:`~mvrec.data.model.ObjectModel`
values with ``mesh=None`` and the files in ``source_files``; the clouds are read with
:func:`read_v4r_model_cloud` and :func:`read_v4r_views`.

**Test sequences**: a folder of organised PCD views whose header ``VIEWPOINT``
(PCL's ``sensor_origin_`` / ``sensor_orientation_``) is the camera pose ``T_world_cam``;
see :func:`read_v4r_sequence`.

**Results and ground truth** (``.anno``): one object per line,
``object_08 (0.251965): r00 r01 r02 tx r10 … 0 0 0 1`` — the model name, a value in
brackets (the confidence in recognition results, −1 in old results; the visible fraction in
TUW ground truth), and the 4×4 model-to-camera pose ``T_cam_obj`` in row-major order, metres.
**Timings** (``.times``): one ``<ms> <description>`` line per stage.

Every reader raises :class:`~mvrec.errors.InputError` naming the file (and the line, for the
text formats) on malformed input.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from collections.abc import Sequence as Seq
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvrec._checks import check_transform, readonly
from mvrec._typing import BoolArray, IntArray, Transform
from mvrec.data.frame import Frame, FrameGroundTruth, ObjectGroundTruth, Sequence
from mvrec.data.model import ObjectModel
from mvrec.data.pcd import read_pcd, write_pcd
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, PointCloud, transform_from_quaternion

__all__ = [
    "AnnoEntry",
    "V4RView",
    "read_anno",
    "read_times",
    "read_v4r_model_cloud",
    "read_v4r_models",
    "read_v4r_sequence",
    "read_v4r_views",
    "write_anno",
    "write_times",
    "write_v4r_model",
]

MODEL_FILE = "3D_model.pcd"
VIEWS_DIR = "views"
_ROT_TOL = 1e-6
"""Rotations off by more than this (max |R Rᵀ − I|) are re-orthonormalised on reading."""
_ROT_REJECT = 1e-3
"""Rotations off by more than this are refused (V4R prints about 6 significant digits)."""


# ============================================================================ helpers
def _read_text(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"{what} not found; check the path", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the {what} ({exc})", source=str(path)) from None


def _write_text(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write the file ({exc.strerror or exc})", source=str(path)) from None


def _rigid_from_16(values: NDArray[np.float64], what: str, source: str) -> Transform:
    """A 4×4 rigid transform from 16 row-major values printed with limited precision."""
    T = values.reshape(4, 4).astype(np.float64)
    if not np.all(np.isfinite(T)):
        raise InputError(f"{what} must be finite", source=source)
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=_ROT_TOL):
        raise InputError(f"{what} must end with the row 0 0 0 1; got {T[3].tolist()}", source=source)
    R = T[:3, :3]
    err = float(np.max(np.abs(R @ R.T - np.eye(3))))
    det = float(np.linalg.det(R))
    if err > _ROT_REJECT or det <= 0:
        raise InputError(
            f"{what} is not a rigid transform (max |R Rᵀ − I| = {err:.3g}, det = {det:.4g}); it must hold "
            "16 row-major values of [R t; 0 0 0 1] with R a rotation",
            source=source,
        )
    if err > _ROT_TOL:
        U, _, Vt = np.linalg.svd(R)
        T[:3, :3] = U @ Vt
    T[3] = [0.0, 0.0, 0.0, 1.0]
    return T


def _fmt(x: float) -> str:
    """Shortest exact text of a float; integral values without a trailing ``.0``."""
    x = float(x)
    return str(int(x)) if x.is_integer() and abs(x) < 1e15 else repr(x)


def _check_name(name: str, what: str = "model name") -> str:
    if not isinstance(name, str) or not name or any(c.isspace() for c in name) or "/" in name or "\\" in name:
        raise InputError(f"{what} must be a non-empty string without spaces or slashes; got {name!r}")
    return name


def _natural_key(p: Path) -> tuple[Any, ...]:
    return tuple(int(s) if s.isdigit() else s for s in re.split(r"(\d+)", p.name))


def _model_dir(root: str | os.PathLike[str], name: str) -> Path:
    d = Path(root) / _check_name(name)
    if not d.is_dir():
        raise InputError(
            f"no V4R model folder {name!r}; check the database root and model name", source=str(d)
        )
    return d


# ============================================================================ model database
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class V4RView:
    """One training view of a V4R model.

    Attributes
    ----------
    cloud : PointCloud
        The view as recorded, organised (H, W, 3) with NaN for missing points, camera frame,
        metres.
    object_indices : ndarray, shape (n,), int64
        Row-major indices (``row · W + column``) of the object's points in ``cloud``.
    T_obj_cam : ndarray, shape (4, 4)
        Pose of the view's camera in the common object frame (``p_obj = T_obj_cam · p_cam``).
    """

    cloud: PointCloud
    object_indices: IntArray
    T_obj_cam: Transform

    def __post_init__(self) -> None:
        if not isinstance(self.cloud, PointCloud):
            raise InputError(f"cloud must be a PointCloud; got {type(self.cloud).__name__}")
        idx = np.asarray(self.object_indices)
        if idx.ndim != 1 or (idx.size and not np.issubdtype(idx.dtype, np.integer)):
            raise InputError(f"object_indices must be a 1-D integer array; got {idx.dtype} {idx.shape}")
        idx = idx.astype(np.int64)
        n = len(self.cloud)
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise InputError(
                f"object_indices must lie in 0..{n - 1} (points of the view); got {idx.min()}..{idx.max()}"
            )
        object.__setattr__(self, "object_indices", readonly(idx))
        object.__setattr__(self, "T_obj_cam", readonly(check_transform(self.T_obj_cam, "T_obj_cam")))

    @property
    def object_mask(self) -> BoolArray:
        """Boolean mask of the object's points, with the cloud's leading shape ((H, W) if organised)."""
        m = np.zeros(len(self.cloud), dtype=bool)
        m[self.object_indices] = True
        return m.reshape(self.cloud.shape)


def write_v4r_model(
    root: str | os.PathLike[str],
    name: str,
    full_model: PointCloud,
    views: Seq[V4RView] = (),
    *,
    cloud_prefix: str = "cloud_",
    indices_prefix: str = "object_indices_",
    pose_prefix: str = "pose_",
) -> Path:
    """Write one model of a V4R model database.

    Parameters
    ----------
    root : path-like
        Database root; the model goes to ``root/name/`` (created if needed).
    name : str
        Model name (folder name), without spaces or slashes.
    full_model : PointCloud
        Full model cloud in the object frame (metres), written as ``3D_model.pcd``.
    views : sequence of V4RView, optional
        Training views, written as ``views/<prefix>000000.pcd``, ``.txt`` … in order.
    cloud_prefix, indices_prefix, pose_prefix : str
        File-name prefixes (V4R's defaults).

    Returns
    -------
    Path
        The model folder.

    Notes
    -----
    Clouds are written as binary-compressed PCD with float32 coordinates, the type PCL's
    point types (and so V4R) use; coordinates round-trip to float32 precision (~0.1 µm at 1 m).
    Poses are written as four lines of four numbers, indices one per line.

    Raises
    ------
    InputError
        If the name is invalid, a view is not a V4RView, or a file cannot be written.
    """
    for p in (cloud_prefix, indices_prefix, pose_prefix):
        _check_name(p, "file-name prefix")
    if not isinstance(full_model, PointCloud):
        raise InputError(f"full_model must be a PointCloud; got {type(full_model).__name__}")
    d = Path(root) / _check_name(name)
    vd = d / VIEWS_DIR
    try:
        vd.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder ({exc.strerror or exc})", source=str(vd)) from None
    write_pcd(d / MODEL_FILE, full_model)
    for i, v in enumerate(views):
        if not isinstance(v, V4RView):
            raise InputError(f"views[{i}] must be a V4RView; got {type(v).__name__}")
        stem = f"{i:06d}"
        write_pcd(vd / f"{cloud_prefix}{stem}.pcd", v.cloud)
        _write_text(vd / f"{indices_prefix}{stem}.txt", "".join(f"{int(k)}\n" for k in v.object_indices))
        _write_text(
            vd / f"{pose_prefix}{stem}.txt",
            "".join(" ".join(_fmt(x) for x in row) + "\n" for row in v.T_obj_cam),
        )
    return d


def _view_files(
    d: Path, cloud_prefix: str, indices_prefix: str, pose_prefix: str
) -> list[tuple[Path, Path, Path]]:
    vd = d / VIEWS_DIR
    if not vd.is_dir():
        return []
    out = []
    for cloud in sorted(vd.glob(f"{cloud_prefix}*.pcd"), key=_natural_key):
        stem = cloud.name[len(cloud_prefix) : -len(".pcd")]
        idx = vd / f"{indices_prefix}{stem}.txt"
        pose = vd / f"{pose_prefix}{stem}.txt"
        for p, what in ((idx, "object indices"), (pose, "pose")):
            if not p.exists():
                raise InputError(
                    f"training view {cloud.name} has no {what} file; expected {p.name} (check the prefixes)",
                    source=str(p),
                )
        out.append((cloud, idx, pose))
    return out


def read_v4r_models(
    root: str | os.PathLike[str],
    *,
    cloud_prefix: str = "cloud_",
    indices_prefix: str = "object_indices_",
    pose_prefix: str = "pose_",
) -> tuple[ObjectModel, ...]:
    """List the models of a V4R model database.

    Parameters
    ----------
    root : path-like
        Database root: one folder per model holding ``3D_model.pcd`` and/or ``views/``.
    cloud_prefix, indices_prefix, pose_prefix : str
        File-name prefixes of the training views.

    Returns
    -------
    tuple of ObjectModel
        One per model folder, sorted by name, with ``mesh=None``, ``kind="v4r"`` and
        ``source_files`` = the model cloud and every view file, so
        :meth:`ObjectModel.content_hash` changes whenever any of them does.  Read the clouds
        with :func:`read_v4r_model_cloud` and :func:`read_v4r_views`.  Other folders (e.g.
        trained-descriptor caches) are skipped.

    Raises
    ------
    InputError
        If ``root`` is not a folder or holds no model, a view lacks its indices or pose file,
        or a folder name is not a valid model name.
    """
    base = Path(root)
    if not base.is_dir():
        raise InputError("V4R model database folder not found", source=str(base))
    out = []
    for d in sorted((p for p in base.iterdir() if p.is_dir()), key=lambda p: p.name):
        has_model = (d / MODEL_FILE).exists()
        views = _view_files(d, cloud_prefix, indices_prefix, pose_prefix)
        if not has_model and not views:
            continue
        files = ([str(d / MODEL_FILE)] if has_model else []) + [str(p) for v in views for p in v]
        try:
            out.append(ObjectModel(name=d.name, kind="v4r", source_files=tuple(files)))
        except InputError as exc:
            raise InputError(f"{exc.detail}; rename the folder", source=str(d)) from None
    if not out:
        raise InputError(
            f"no V4R models here: no sub-folder holds {MODEL_FILE} or {VIEWS_DIR}/{cloud_prefix}*.pcd",
            source=str(base),
        )
    return tuple(out)


def read_v4r_model_cloud(root: str | os.PathLike[str], name: str) -> PointCloud:
    """Read the full model cloud ``root/name/3D_model.pcd`` (object frame, metres).

    Parameters
    ----------
    root : str or path-like
        Database root (one folder per model).
    name : str
        Model name (folder name), without spaces or slashes.

    Raises
    ------
    InputError
        If the model folder or the file is missing or malformed.
    """
    p = _model_dir(root, name) / MODEL_FILE
    if not p.exists():
        raise InputError(f"model {name!r} has no {MODEL_FILE}; V4R needs it for verification", source=str(p))
    return read_pcd(p)


def _read_indices(path: Path, n_points: int) -> IntArray:
    text = _read_text(path, "object indices file")
    vals = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        for tok in line.split():
            try:
                vals.append(int(tok))
            except ValueError:
                raise InputError(
                    f"line {lineno}: {tok!r} is not an integer point index", source=str(path)
                ) from None
    idx = np.asarray(vals, dtype=np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= n_points):
        raise InputError(
            f"indices must lie in 0..{n_points - 1} (points of the view); got {idx.min()}..{idx.max()}",
            source=str(path),
        )
    return idx


def _read_pose(path: Path) -> Transform:
    text = _read_text(path, "pose file")
    try:
        vals = np.array([float(t) for t in text.split()], dtype=np.float64)
    except ValueError as exc:
        raise InputError(f"pose must hold 16 numbers ({exc})", source=str(path)) from None
    if vals.size != 16:
        raise InputError(
            f"pose must hold 16 numbers (a 4×4 matrix, row-major); got {vals.size}", source=str(path)
        )
    return _rigid_from_16(vals, "pose", str(path))


def read_v4r_views(
    root: str | os.PathLike[str],
    name: str,
    *,
    cloud_prefix: str = "cloud_",
    indices_prefix: str = "object_indices_",
    pose_prefix: str = "pose_",
) -> list[V4RView]:
    """Read the training views of one V4R model, in file-name order.

    Parameters
    ----------
    root : path-like
        Database root.
    name : str
        Model name (folder name).
    cloud_prefix, indices_prefix, pose_prefix : str
        File-name prefixes of the view clouds, object indices and poses.

    Returns
    -------
    list of V4RView
        Cloud, object indices and ``T_obj_cam`` of each view (empty if there is no ``views/``).

    Raises
    ------
    InputError
        Naming the file, if a view's indices or pose file is missing, an index is out of
        range or not an integer, or a pose does not hold 16 numbers of a rigid transform.
    """
    d = _model_dir(root, name)
    out = []
    for cloud_path, idx_path, pose_path in _view_files(d, cloud_prefix, indices_prefix, pose_prefix):
        cloud = read_pcd(cloud_path)
        out.append(
            V4RView(
                cloud=cloud,
                object_indices=_read_indices(idx_path, len(cloud)),
                T_obj_cam=_read_pose(pose_path),
            )
        )
    return out


# ============================================================================ .anno / .times
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class AnnoEntry:
    """One line of a V4R ``.anno`` file.

    Attributes
    ----------
    name : str
        Model name, without spaces.
    value : float
        In [0, 1]: the confidence (recognition results) or the visible fraction (ground
        truth); −1 = unknown (older V4R results).
    T_cam_obj : ndarray, shape (4, 4)
        Model-to-camera pose, metres.
    """

    name: str
    value: float
    T_cam_obj: Transform

    def __post_init__(self) -> None:
        _check_name(self.name, "name")
        v = float(self.value)
        if not (0.0 <= v <= 1.0 or v == -1.0):
            raise InputError(f"value must lie in [0, 1] or be −1 (unknown); got {v}")
        object.__setattr__(self, "value", v)
        object.__setattr__(self, "T_cam_obj", readonly(check_transform(self.T_cam_obj, "T_cam_obj")))


_ANNO_LINE = re.compile(r"^(?P<name>\S+)\s*\((?P<value>[^()]*)\)\s*:?\s*(?P<rest>.*)$")


def write_anno(path: str | os.PathLike[str], entries: Iterable[AnnoEntry]) -> None:
    """Write a V4R ``.anno`` file, one ``name (value): 16 row-major numbers`` line per entry.

    Parameters
    ----------
    path : str or path-like
        Output ``.anno`` file (overwritten).
    entries : iterable of AnnoEntry
        One line each, in order; poses ``T_cam_obj`` in metres.

    Raises
    ------
    InputError
        If an entry is not an AnnoEntry or the file cannot be written.
    """
    lines = []
    for i, e in enumerate(entries):
        if not isinstance(e, AnnoEntry):
            raise InputError(f"entries[{i}] must be an AnnoEntry; got {type(e).__name__}")
        lines.append(f"{e.name} ({_fmt(e.value)}): " + " ".join(_fmt(x) for x in e.T_cam_obj.ravel()) + "\n")
    _write_text(Path(path), "".join(lines))


def read_anno(path: str | os.PathLike[str]) -> list[AnnoEntry]:
    """Read a V4R ``.anno`` file (results or ground truth).

    Blank lines are skipped.  Rotations printed with limited precision are
    re-orthonormalised.

    Parameters
    ----------
    path : str or path-like
        The ``.anno`` file (text, UTF-8); poses in metres.

    Returns
    -------
    list of AnnoEntry
        In file order.

    Raises
    ------
    InputError
        Naming the file and line, if a line does not read ``name (value): 16 numbers``, the
        value is outside [0, 1] and not −1, or the pose is not rigid.
    """
    p = Path(path)
    out = []
    for lineno, line in enumerate(_read_text(p, "annotation file").splitlines(), start=1):
        if not line.strip():
            continue
        src = str(p)
        where = f"line {lineno}: "
        m = _ANNO_LINE.match(line.strip())
        if m is None:
            raise InputError(
                f"{where}expected 'name (value): r00 r01 r02 tx … 0 0 0 1'; got {line!r:.80}", source=src
            )
        try:
            value = float(m["value"])
            vals = np.array([float(t) for t in m["rest"].split()], dtype=np.float64)
        except ValueError as exc:
            raise InputError(f"{where}not a number ({exc})", source=src) from None
        if vals.size != 16:
            raise InputError(f"{where}expected 16 pose values (4×4, row-major); got {vals.size}", source=src)
        T = _rigid_from_16(vals, f"{where}pose", src)
        try:
            out.append(AnnoEntry(name=m["name"], value=value, T_cam_obj=T))
        except InputError as exc:
            raise InputError(f"{where}{exc.detail}", source=src) from None
    return out


def write_times(path: str | os.PathLike[str], times: Iterable[tuple[float, str]]) -> None:
    """Write a V4R ``.times`` file: one ``<ms> <description>`` line per (ms, description).

    Parameters
    ----------
    path : str or path-like
        Output ``.times`` file (overwritten).
    times : iterable of (float, str)
        (milliseconds ≥ 0, one-line description) per stage, in order.

    Raises
    ------
    InputError
        If a time is not a finite number ≥ 0 or a description is empty or spans lines.
    """
    lines = []
    for i, item in enumerate(times):
        try:
            ms, desc = item
        except (TypeError, ValueError):
            raise InputError(f"times[{i}] must be a pair (milliseconds, description); got {item!r}") from None
        ms = float(ms)
        if not np.isfinite(ms) or ms < 0:
            raise InputError(f"times[{i}]: milliseconds must be a finite number ≥ 0; got {ms}")
        desc = str(desc)
        if not desc.strip() or "\n" in desc or "\r" in desc:
            raise InputError(f"times[{i}]: description must be non-empty text on one line; got {desc!r}")
        lines.append(f"{_fmt(ms)} {desc}\n")
    _write_text(Path(path), "".join(lines))


def read_times(path: str | os.PathLike[str]) -> list[tuple[float, str]]:
    """Read a V4R ``.times`` file.

    Parameters
    ----------
    path : str or path-like
        The ``.times`` file (milliseconds).

    Returns
    -------
    list of (float, str)
        (milliseconds, description) per line, in file order; blank lines skipped.

    Raises
    ------
    InputError
        Naming the file and line, if a line does not start with a number ≥ 0 followed by a
        description.
    """
    p = Path(path)
    out = []
    for lineno, line in enumerate(_read_text(p, "timings file").splitlines(), start=1):
        if not line.strip():
            continue
        parts = line.strip().split(maxsplit=1)
        try:
            ms = float(parts[0])
        except ValueError:
            ms = float("nan")
        if len(parts) != 2 or not np.isfinite(ms) or ms < 0:
            raise InputError(f"line {lineno}: expected '<ms> <description>'; got {line!r:.80}", source=str(p))
        out.append((ms, parts[1]))
    return out


# ============================================================================ test sequences
def read_v4r_sequence(
    folder: str | os.PathLike[str],
    *,
    intrinsics: CameraIntrinsics | None = None,
    observer: str = "camera",
    frame_period_s: float = 1.0,
    annotations: str | os.PathLike[str] | None = None,
) -> Sequence:
    """Read a V4R test sequence: a folder of organised PCD views, in natural file-name order.

    Parameters
    ----------
    folder : path-like
        Folder of ``*.pcd`` views (camera frame, metres), each with its camera pose in the
        header ``VIEWPOINT`` (PCL's ``sensor_origin_`` / ``sensor_orientation_``).
    intrinsics : CameraIntrinsics, optional
        Camera of the views; default :meth:`CameraIntrinsics.default` at the clouds' size
        (f = 525 px, the PrimeSense / Kinect value V4R assumes).
    observer : str, default "camera"
        Observer name of the frames.
    frame_period_s : float, default 1.0
        V4R files have no time stamps: frame ``i`` gets ``t = i · frame_period_s`` seconds.
    annotations : path-like, optional
        Folder of TUW-style ground truth, ``<view stem>.anno`` per view (the bracketed value is
        the visible fraction).  Instance ids are per model name, numbered from 1 in order of
        first appearance; a model seen k > 1 times in one view gets ``id · 1000 + k``.

    Returns
    -------
    Sequence
        One Frame per view: ``rgb`` from the cloud's colours (if any), ``depth`` = the points'
        z (float32 metres, 0 where the point is NaN or z ≤ 0), ``T_world_cam`` from VIEWPOINT;
        with ground truth if ``annotations`` is given.  Its name is the folder name.

    Raises
    ------
    InputError
        Naming the file, if the folder holds no PCD, a view is not organised or does not match
        ``intrinsics``, the views differ in size, or an annotation is missing or malformed.
    """
    d = Path(folder)
    if not d.is_dir():
        raise InputError("V4R test sequence folder not found", source=str(d))
    files = sorted(d.glob("*.pcd"), key=_natural_key)
    if not files:
        raise InputError("no .pcd views in the sequence folder", source=str(d))
    period = float(frame_period_s)
    if not np.isfinite(period) or period <= 0:
        raise InputError(f"frame_period_s must be a finite number > 0; got {frame_period_s!r}")
    frames = []
    gts: list[FrameGroundTruth] = []
    instance_of: dict[str, int] = {}
    for i, f in enumerate(files):
        cloud = read_pcd(f)
        if not cloud.is_organized:
            raise InputError(
                f"view is not organised (HEIGHT 1, {len(cloud)} points); test views must be organised "
                "RGB-D clouds so that depth images can be formed",
                source=str(f),
            )
        h, w = cloud.shape
        K = intrinsics if intrinsics is not None else CameraIntrinsics.default(width=w, height=h)
        if K.shape != (h, w):
            raise InputError(
                f"view is {w}×{h} (width×height) but the intrinsics are {K.width}×{K.height}; pass the "
                "camera of this sequence",
                source=str(f),
            )
        z = cloud.points[..., 2]
        ok = np.isfinite(z) & (z > 0)
        depth = np.where(ok, z, 0.0).astype(np.float32)
        vp = cloud.viewpoint
        try:
            T_world_cam = transform_from_quaternion(vp[3:], vp[:3])
        except InputError as exc:
            raise InputError(f"VIEWPOINT {vp.tolist()}: {exc.detail}", source=str(f)) from None
        frames.append(
            Frame(
                t=i * period,
                observer=observer,
                intrinsics=K,
                rgb=None if cloud.colors is None else np.ascontiguousarray(cloud.colors),
                depth=depth,
                T_world_cam=T_world_cam,
                index=i,
            )
        )
        if annotations is not None:
            anno = Path(annotations) / f"{f.stem}.anno"
            entries = read_anno(anno)
            counts: dict[str, int] = {}
            objs = []
            for k, e in enumerate(entries):
                if e.value < 0:
                    raise InputError(
                        f"entry {k} ({e.name}) has value −1; ground truth needs the visible fraction in [0, 1]",
                        source=str(anno),
                    )
                base = instance_of.setdefault(e.name, len(instance_of) + 1)
                counts[e.name] = counts.get(e.name, 0) + 1
                total = sum(1 for x in entries if x.name == e.name)
                inst = base if total == 1 else base * 1000 + counts[e.name]
                objs.append(
                    ObjectGroundTruth(
                        instance_id=inst,
                        model=e.name,
                        T_cam_obj=e.T_cam_obj,
                        T_world_obj=T_world_cam @ e.T_cam_obj,
                        visible_fraction=e.value,
                    )
                )
            gts.append(FrameGroundTruth(objects=tuple(objs)))
    return Sequence(
        frames=tuple(frames),
        ground_truth=tuple(gts) if annotations is not None else None,
        models=tuple(instance_of),
        name=d.name,
    )
