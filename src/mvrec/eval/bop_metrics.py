"""BOP pose-error functions (VSD, MSSD, MSPD, ADD, ADD-S) and the BOP19 average recall.

Written by hand from the published definitions, because the BOP toolkit (thodan/bop_toolkit)
is not on PyPI, pins ``numpy<2`` and renders with OpenGL/EGL, which fails on headless
machines (bop_toolkit#185).  No code was taken from the toolkit or any other project; depth is
rendered on the CPU by Open3D's :class:`open3d.t.geometry.RaycastingScene`.

**Pose errors.**  A pose is ``(R, t)``, model to camera; ``x`` ranges over the model's vertices
``V_M``, ``S`` over its symmetry transformations ``S_M`` (identity included,
:func:`symmetry_transforms`), ``π`` is the pinhole projection.

* MSSD [2] ``= min_S max_x ‖(R_e x + t_e) − (R_g S x + t_g)‖``.
* MSPD [2] ``= min_S max_x ‖π(R_e x + t_e) − π(R_g S x + t_g)‖`` (pixels).
* VSD [1] ``= |{p ∈ V̂ ∪ V̄ : p ∉ V̂ ∩ V̄ or |D̂(p) − D̄(p)| ≥ τ}| / |V̂ ∪ V̄|`` ("step" cost),
  where ``D̂, D̄`` are *distance* maps (distance from the camera centre to the surface, not the
  z depth) of the model rendered in the estimated and the true pose, ``D_I`` the distance map of
  the test depth image, and the visibility masks are, with ``X̂, X̄`` the rendered silhouettes
  and tolerance ``δ`` (the BOP19 definition [2], where a pixel without depth counts as
  visible)::

      V̄ = {p ∈ X̄ : D_I(p) = 0  or  D̄(p) − D_I(p) ≤ δ}
      V̂ = {p ∈ X̂ : D_I(p) = 0  or  D̂(p) − D_I(p) ≤ δ}  ∪  (V̄ ∩ X̂)

  The second term keeps an estimate from being penalised where it covers the visible part of
  the object but lies behind the measured surface.  With an empty union the error is 1 (there
  is nothing visible that could confirm the pose).
* ADD [3] ``= mean_x ‖(R_e x + t_e) − (R_g x + t_g)‖`` and ADD-S [3, 4] (the BOP toolkit's
  "adi") ``= mean_x min_y ‖(R_e x + t_e) − (R_g y + t_g)‖``, as CosyPose reports them.

**Units.**  mvrec is metres inside; BOP files and BOP's reported errors are millimetres.  Every
function here takes and returns **millimetres** (and pixels for MSPD): translations, model
points, symmetry translations, depth images (``depth_mm``), ``δ`` (15 mm) and the diameter.
MSSD, ADD and ADD-S are only geometry, so any one unit used throughout gives the error in that
unit; VSD's ``δ`` is a length and must match.  :func:`score_bop19` converts at the file
boundary: the BOP19 CSV and the PLY models are read by mvrec's readers
(:func:`~mvrec.data.bop.read_bop19_csv`, :func:`~mvrec.data.bop.read_bop_models`), which
return metres, and multiplied by 1000; ``scene_gt.json``, the diameters of
``models_info.json`` and the depth PNGs (× ``depth_scale``) are used in their own mm, read
and checked by the helpers :func:`~mvrec.data.bop.read_bop_scene` reads them with (one parse
of each file per run).  Files that look like metres are refused (see :func:`score_bop19`).

**BOP19 score** (:func:`score_bop19`, the BOP Challenge 2019/2020 protocol [2]):

* Targets are the ground-truth instances with ``visib_fract ≥ 0.1``
  (:data:`VISIB_GT_MIN`): those listed by ``test_targets_bop19.json`` when the dataset has one,
  otherwise every such instance of every image of the split (mvrec's simulator writes no
  targets file).
* Per image and object the ``n`` estimates with the highest scores are kept, ``n`` being the
  number of target instances of that object in the image; estimates for images or objects
  without targets are not scored.
* Matching is greedy by decreasing score (ties: file order); each estimate takes the
  unmatched ground-truth instance of its object with the lowest error, if that error is below
  the threshold, and each instance is taken at most once.  Instances below the visibility
  limit take part in the matching but are not counted (a match to one is neither a hit nor a
  target).
* Recall = matched targets / targets over the whole selection, for every threshold:
  VSD with ``τ ∈ {0.05, …, 0.50}·d`` and ``θ ∈ {0.05, …, 0.50}`` (correct if ``e < θ``);
  MSSD with ``θ ∈ {0.05, …, 0.50}·d`` mm; MSPD with ``θ ∈ {5, …, 50}·w/640`` px (``w`` the
  image width).  ``AR_e`` is the mean recall over the thresholds of error ``e`` and
  ``AR = (AR_VSD + AR_MSSD + AR_MSPD) / 3``.  ``d`` is the diameter from ``models_info.json``.
* Continuous symmetries are discretised so that no model point moves by more than
  ``max_sym_disc_step · d`` (0.01) between steps: a point lies at most ``d/2`` from the
  axis, so ``n = ⌈π / max_sym_disc_step⌉`` steps of ``2π/n`` (315 steps for 0.01).

**Cost** (measured on this project's shared 2-core VM, 640×480 images of ``mvrec simulate
--scenario tabletop``, estimates 2 cm off): only the pixels inside the bounding box of each
pose's projected vertices are ray cast, each ground-truth render is reused by all estimates of
its object, and a pair whose boxes do not meet has ``e_VSD = 1`` without rendering (its masks
cannot intersect).  One estimate–ground-truth pair (VSD with its two renders, MSSD, MSPD)
takes a median of 2.3 ms (1–5 ms for cups to bowls, 57 pairs), and 35–80 ms for the table,
which fills the image (2 × 307 k rays).  MSSD and MSPD search the symmetries with a lower
bound from 64 of the points (exact: a symmetry is evaluated on every point only while its
bound can still beat the best value), about 1 ms each for 630 symmetries and 1000 vertices.

References
----------
.. [1] T. Hodaň, F. Michel, E. Brachmann et al., "BOP: Benchmark for 6D Object Pose
   Estimation", ECCV 2018 (VSD, the visibility masks, the step cost).
.. [2] T. Hodaň, M. Sundermeyer, B. Drost et al., "BOP Challenge 2020 on 6D Object
   Localization", ECCV Workshops 2020, and the BOP Challenge 2019 page
   (bop.felk.cvut.cz/challenges/bop-challenge-2019): MSSD, MSPD, the BOP19 visibility masks,
   the thresholds and the average recall.
.. [3] S. Hinterstoisser, V. Lepetit, S. Ilic et al., "Model Based Training, Detection and
   Pose Estimation of Texture-Less 3D Objects in Heavily Cluttered Scenes", ACCV 2012 (ADD,
   and its symmetric variant for indistinguishable views).
.. [4] Y. Xiang, T. Schmidt, V. Narayanan, D. Fox, "PoseCNN", RSS 2018 (the name ADD-S).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Collection, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvrec._checks import check_array, check_count, check_positive, check_transform, is_count
from mvrec._typing import FloatArray, IntArray
from mvrec.data.bop import (
    BopResult,
    _camera_entry,
    _gt_lists,
    _gt_pose,
    _in_file,
    _numeric_scene_dirs,
    _read_models_with_info,
    _scene_json,
    _visib_fract,
    load_bop_json,
    read_bop19_csv,
)
from mvrec.data.images import read_depth_png
from mvrec.data.model import MODEL_EXTENT, ObjectModel
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics

__all__ = [
    "MAX_SYM_DISC_STEP",
    "MSPD_THETAS_PX",
    "MSSD_THETAS",
    "VISIB_GT_MIN",
    "VSD_DELTA_MM",
    "VSD_TAUS",
    "VSD_THETAS",
    "DepthRenderer",
    "add",
    "add_s",
    "match_poses",
    "mspd",
    "mssd",
    "score_bop19",
    "symmetry_transforms",
    "vsd",
    "write_scores",
]

VSD_DELTA_MM = 15.0
"""VSD visibility tolerance δ (mm), BOP19 (5 mm for ITODD, pass ``delta=``)."""
VSD_TAUS: tuple[float, ...] = tuple(k / 20 for k in range(1, 11))
"""VSD misalignment tolerances τ, as fractions of the object diameter (0.05 … 0.50)."""
VSD_THETAS: tuple[float, ...] = tuple(k / 20 for k in range(1, 11))
"""VSD correctness thresholds θ (0.05 … 0.50): correct if ``e_VSD < θ``."""
MSSD_THETAS: tuple[float, ...] = tuple(k / 20 for k in range(1, 11))
"""MSSD correctness thresholds as fractions of the diameter (0.05 … 0.50)."""
MSPD_THETAS_PX: tuple[float, ...] = tuple(float(k) for k in range(5, 55, 5))
"""MSPD correctness thresholds (px at an image width of 640; scaled by ``width / 640``)."""
MAX_SYM_DISC_STEP = 0.01
"""Largest movement of a model point between discretisation steps of a continuous symmetry,
as a fraction of the diameter (BOP's ``max_sym_disc_step``)."""
VISIB_GT_MIN = 0.1
"""Least visible fraction of a ground-truth instance for it to be a target (BOP19)."""

Progress = Callable[[int, int], None]
_CHUNK = 1 << 18
"""Points × symmetries processed at once by MSSD/MSPD (bounds the temporary arrays)."""
_SUBSET = 64
"""Points whose largest distance bounds MSSD/MSPD of a symmetry from below (see ``_min_max``)."""
_BATCH = 8
"""Symmetries evaluated on all points at once, best bound first."""
_T_UNITS_FACTOR = 100.0
"""The estimates' median distance off from the ground truth's by more than this factor says
the CSV's t is not in millimetres (metres are a factor 1000 off)."""
_DEPTH_UNITS_FACTOR = 5.0
"""The test depth at the ground-truth objects off from their distance by more than this factor
says the depth scale is wrong."""


# ============================================================================ checks
def _rotation(value: ArrayLike, name: str) -> FloatArray:
    R = check_array(value, name, shape=(3, 3), finite=True)
    T = np.eye(4)
    T[:3, :3] = R
    check_transform(T, name, tol=1e-5)
    return R


def _vector3(value: ArrayLike, name: str) -> FloatArray:
    return check_array(value, name, shape=(3,), finite=True)


def _points(value: ArrayLike) -> FloatArray:
    pts = check_array(value, "points", shape=(None, 3), finite=True)
    if len(pts) == 0:
        raise InputError("points must hold at least one model point (mm); got none", source="points")
    return pts


def _symmetries(value: ArrayLike | None) -> FloatArray:
    if value is None:
        return np.eye(4)[None]
    S = check_array(value, "symmetries", shape=(None, 4, 4), finite=True)
    if len(S) == 0:
        raise InputError(
            "symmetries must hold at least the identity; pass None for an object without symmetries, "
            "or symmetry_transforms(model)",
            source="symmetries",
        )
    return S


def _K_matrix(K: CameraIntrinsics | ArrayLike) -> FloatArray:
    if isinstance(K, CameraIntrinsics):
        return np.asarray(K.K, dtype=np.float64)
    M = check_array(K, "K", shape=(3, 3), finite=True)
    if M[0, 0] <= 0 or M[1, 1] <= 0 or not np.allclose(M[2], [0.0, 0.0, 1.0]) or abs(M[1, 0]) > 1e-9:
        raise InputError(
            f"K must be a camera matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0; got {M.tolist()}",
            source="K",
        )
    return M


# ============================================================================ symmetries
def _axis_rotation(axis: FloatArray, angle: float) -> FloatArray:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    Kx = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * Kx + (1.0 - math.cos(angle)) * (Kx @ Kx)


def symmetry_transforms(model: ObjectModel, *, max_sym_disc_step: float = MAX_SYM_DISC_STEP) -> FloatArray:
    """The symmetry transformations of a model, identity first, translations in **mm**.

    Parameters
    ----------
    model : ObjectModel
        Its ``symmetries_discrete`` (4×4, metres, as :func:`mvrec.data.bop.read_bop_models`
        reads them from ``models_info.json``) and ``symmetries_continuous`` (axis, offset in
        metres).
    max_sym_disc_step : float, default 0.01
        Largest movement of a model point between two steps of a continuous symmetry, as a
        fraction of the diameter.  A point lies at most d/2 from the axis, so the rotation is
        cut into ``n = ⌈π / max_sym_disc_step⌉`` steps of ``2π / n`` (315 for 0.01), whatever
        the diameter.

    Returns
    -------
    ndarray, shape (n, 4, 4)
        ``S_M``: every product ``C_k · D`` of a step ``C_k`` of the continuous symmetry
        (rotation by ``2πk/n`` about the axis through ``offset``) and a discrete symmetry ``D``
        (identity included); ``[0]`` is the identity.

    Raises
    ------
    InputError
        If ``max_sym_disc_step`` is not in (0, 1], or the model has more than one continuous
        symmetry (BOP defines none such; their product would hold ``n²`` transforms).

    Examples
    --------
    >>> from mvrec.data.model import ContinuousSymmetry, ObjectModel
    >>> can = ObjectModel(name="can", symmetries_continuous=(ContinuousSymmetry(axis=(0, 0, 1)),))
    >>> symmetry_transforms(can).shape
    (315, 4, 4)
    """
    if not isinstance(model, ObjectModel):
        raise InputError(f"model must be a mvrec ObjectModel; got {type(model).__name__}", source="model")
    step = check_positive(max_sym_disc_step, "max_sym_disc_step")
    if step > 1.0:
        raise InputError(
            f"max_sym_disc_step is a fraction of the diameter and must be ≤ 1; got {step} (BOP uses 0.01)",
            source="max_sym_disc_step",
        )
    if len(model.symmetries_continuous) > 1:
        raise InputError(
            f"model {model.name!r} has {len(model.symmetries_continuous)} continuous symmetries; BOP "
            "defines at most one per object (an object symmetric about two axes is a sphere: list one "
            "axis and the discrete flips)",
            source="model",
        )
    discrete = [np.eye(4)]
    for S in model.symmetries_discrete:
        D = np.array(S, dtype=np.float64)
        D[:3, 3] *= 1000.0  # metres → mm
        if not np.allclose(D, np.eye(4), atol=1e-12):
            discrete.append(D)
    continuous = [np.eye(4)]
    if model.symmetries_continuous:
        sym = model.symmetries_continuous[0]
        axis = np.asarray(sym.axis, dtype=np.float64)
        offset = np.asarray(sym.offset, dtype=np.float64) * 1000.0  # metres → mm
        n = math.ceil(math.pi / step)
        for k in range(1, n):
            C = np.eye(4)
            C[:3, :3] = _axis_rotation(axis, 2.0 * math.pi * k / n)
            C[:3, 3] = offset - C[:3, :3] @ offset  # about the axis through offset
            continuous.append(C)
    return np.stack([C @ D for D in discrete for C in continuous])


# ============================================================================ point errors
def _gt_points(R_g: FloatArray, t_g: FloatArray, syms: FloatArray, points: FloatArray) -> FloatArray:
    """``R_g S x + t_g`` for every ``S`` of ``syms`` (k, 4, 4) and ``x`` of ``points``: (k, n, 3)."""
    A = R_g @ syms[:, :3, :3]
    b = syms[:, :3, 3] @ R_g.T + t_g
    return np.asarray(np.matmul(points, A.transpose(0, 2, 1)) + b[:, None, :])


SqDists = Callable[[FloatArray, Any], FloatArray]


def _min_max(sq_dists: SqDists, syms: FloatArray, n_points: int) -> float:
    """``min_S max_x sq_dists(S, x)``, exactly, without evaluating most ``S`` on every point.

    ``sq_dists(S, idx)`` gives the (k, m) squared distances of the points ``idx`` under the
    symmetries ``S``.  The largest distance over a subset of the points is a lower bound of the
    largest over all of them; symmetries are evaluated in full in order of that bound, until the
    bound of the next one is no better than the best full value found.
    """
    per = max(1, _CHUNK // n_points)
    if len(syms) == 1 or n_points <= _SUBSET:
        return min(
            float(sq_dists(syms[i : i + per], slice(None)).max(axis=1).min())
            for i in range(0, len(syms), per)
        )
    sub = np.unique(np.linspace(0, n_points - 1, _SUBSET).round().astype(np.int64))
    per_sub = max(1, _CHUNK // len(sub))
    bound = np.concatenate(
        [sq_dists(syms[i : i + per_sub], sub).max(axis=1) for i in range(0, len(syms), per_sub)]
    )
    order = np.argsort(bound, kind="stable")
    best = math.inf
    for i in range(0, len(order), _BATCH):
        idx = order[i : i + _BATCH]
        if bound[idx[0]] >= best:
            break
        best = min(best, float(sq_dists(syms[idx], slice(None)).max(axis=1).min()))
    return best


def _mssd(
    R_e: FloatArray, t_e: FloatArray, R_g: FloatArray, t_g: FloatArray, points: FloatArray, syms: FloatArray
) -> float:
    pe = points @ R_e.T + t_e

    def sq(S: FloatArray, idx: Any) -> FloatArray:
        d = _gt_points(R_g, t_g, S, points[idx]) - pe[idx]
        return np.asarray(np.einsum("knc,knc->kn", d, d))

    return math.sqrt(_min_max(sq, syms, len(points)))


def _project(p: FloatArray, K: FloatArray) -> FloatArray:
    z = p[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (K[0, 0] * p[..., 0] + K[0, 1] * p[..., 1]) / z + K[0, 2]
        v = K[1, 1] * p[..., 1] / z + K[1, 2]
    return np.stack([u, v], axis=-1)


def _mspd(
    R_e: FloatArray,
    t_e: FloatArray,
    R_g: FloatArray,
    t_g: FloatArray,
    K: FloatArray,
    points: FloatArray,
    syms: FloatArray,
) -> float:
    pe = points @ R_e.T + t_e
    if np.any(pe[:, 2] <= 0):
        return math.inf  # part of the estimate lies behind the camera: its projection is undefined
    uv_e = _project(pe, K)

    def sq(S: FloatArray, idx: Any) -> FloatArray:
        pg = _gt_points(R_g, t_g, S, points[idx])
        d = _project(pg, K) - uv_e[idx]
        d2 = np.einsum("knc,knc->kn", d, d)
        return np.asarray(np.where(pg[..., 2] > 0, d2, np.inf))  # no projection behind the camera

    return math.sqrt(_min_max(sq, syms, len(points)))


def mssd(
    R_e: ArrayLike,
    t_e: ArrayLike,
    R_g: ArrayLike,
    t_g: ArrayLike,
    points: ArrayLike,
    symmetries: ArrayLike | None = None,
) -> float:
    """Maximum Symmetry-aware Surface Distance ``min_S max_x ‖(R_e x + t_e) − (R_g S x + t_g)‖``.

    Parameters
    ----------
    R_e, t_e : (3, 3), (3,)
        Estimated pose, model to camera; t in mm.
    R_g, t_g : (3, 3), (3,)
        Ground-truth pose; t in mm.
    points : (n, 3)
        Model vertices, mm (BOP evaluates with the vertices of ``models_eval``).
    symmetries : (m, 4, 4), optional
        Symmetry transformations with the identity, translations in mm
        (:func:`symmetry_transforms`).  Default: the identity only.

    Returns
    -------
    float
        The error in mm (in whatever one length unit the arguments share).

    References
    ----------
    Hodaň et al., BOP Challenge 2020, ECCVW 2020, Sec. 2.2.

    Examples
    --------
    >>> import numpy as np
    >>> pts = np.array([[10.0, 0, 0], [-10.0, 0, 0]])
    >>> mssd(np.eye(3), [3.0, 4.0, 1000.0], np.eye(3), [0.0, 0.0, 1000.0], pts)
    5.0
    """
    return _mssd(
        _rotation(R_e, "R_e"),
        _vector3(t_e, "t_e"),
        _rotation(R_g, "R_g"),
        _vector3(t_g, "t_g"),
        _points(points),
        _symmetries(symmetries),
    )


def mspd(
    R_e: ArrayLike,
    t_e: ArrayLike,
    R_g: ArrayLike,
    t_g: ArrayLike,
    K: CameraIntrinsics | ArrayLike,
    points: ArrayLike,
    symmetries: ArrayLike | None = None,
) -> float:
    """Maximum Symmetry-aware Projection Distance ``min_S max_x ‖π(R_e x + t_e) − π(R_g S x + t_g)‖``.

    Parameters
    ----------
    R_e, t_e, R_g, t_g, points, symmetries
        As :func:`mssd` (mm).
    K : CameraIntrinsics or (3, 3)
        Camera matrix (pixels; pixel centres at integer coordinates, OpenCV convention).

    Returns
    -------
    float
        The error in pixels; ``inf`` when a transformed model point lies on or behind the
        camera plane (z ≤ 0), where the projection is undefined.

    References
    ----------
    Hodaň et al., BOP Challenge 2020, ECCVW 2020, Sec. 2.2.
    """
    return _mspd(
        _rotation(R_e, "R_e"),
        _vector3(t_e, "t_e"),
        _rotation(R_g, "R_g"),
        _vector3(t_g, "t_g"),
        _K_matrix(K),
        _points(points),
        _symmetries(symmetries),
    )


def add(R_e: ArrayLike, t_e: ArrayLike, R_g: ArrayLike, t_g: ArrayLike, points: ArrayLike) -> float:
    """Average Distance of model points ``mean_x ‖(R_e x + t_e) − (R_g x + t_g)‖`` (ADD), mm.

    Arguments as :func:`mssd` (mm).  CosyPose and PoseCNN count a pose as correct when ADD
    (ADD-S for symmetric objects) is below 0.1 of the diameter.

    References
    ----------
    Hinterstoisser et al., ACCV 2012.
    """
    R_e_, R_g_ = _rotation(R_e, "R_e"), _rotation(R_g, "R_g")
    pts = _points(points)
    d = pts @ (R_e_ - R_g_).T + (_vector3(t_e, "t_e") - _vector3(t_g, "t_g"))
    return float(np.linalg.norm(d, axis=1).mean())


def add_s(R_e: ArrayLike, t_e: ArrayLike, R_g: ArrayLike, t_g: ArrayLike, points: ArrayLike) -> float:
    """ADD-S (the BOP toolkit's "adi"): ``mean_x min_y ‖(R_e x + t_e) − (R_g y + t_g)‖``, mm.

    Each estimated model point is matched to the closest ground-truth model point (a k-d
    tree), so views that symmetries make indistinguishable cost nothing; no symmetry list is
    needed.  Arguments as :func:`mssd` (mm).

    References
    ----------
    Hinterstoisser et al., ACCV 2012; Xiang et al., PoseCNN, RSS 2018.
    """
    from scipy.spatial import cKDTree

    pts = _points(points)
    pe = pts @ _rotation(R_e, "R_e").T + _vector3(t_e, "t_e")
    pg = pts @ _rotation(R_g, "R_g").T + _vector3(t_g, "t_g")
    dist, _ = cKDTree(pg).query(pe, k=1)
    return float(np.mean(dist))


# ============================================================================ VSD
@dataclass(frozen=True, slots=True)
class _Crop:
    """A distance map (mm, 0 = no surface) of the pixels ``[r0:r0+h, c0:c0+w]``."""

    r0: int
    c0: int
    dist: FloatArray

    @property
    def box(self) -> tuple[int, int, int, int]:
        h, w = self.dist.shape
        return self.r0, self.r0 + h, self.c0, self.c0 + w


def _ray_dirs(K: FloatArray, rows: NDArray[Any], cols: NDArray[Any]) -> FloatArray:
    """Camera-frame directions with z = 1 through pixel centres (rows × cols, 3)."""
    y = (rows - K[1, 2]) / K[1, 1]
    x = (cols[None, :] - K[0, 2] - K[0, 1] * y[:, None]) / K[0, 0]
    d = np.empty((len(rows), len(cols), 3))
    d[..., 0] = x
    d[..., 1] = y[:, None]
    d[..., 2] = 1.0
    return d


def _distances(depth_mm: FloatArray, K: FloatArray) -> FloatArray:
    """Distance map (mm from the camera centre) of a depth image (mm along the optical axis)."""
    d = _ray_dirs(
        K, np.arange(depth_mm.shape[0], dtype=np.float64), np.arange(depth_mm.shape[1], dtype=np.float64)
    )
    return np.asarray(depth_mm * np.sqrt(np.einsum("hwk,hwk->hw", d, d)))


class DepthRenderer:
    """Distance maps of one model (mm) by CPU ray casting (Open3D ``RaycastingScene``).

    The model stays in its own frame; each render casts the camera's rays into that frame, so
    no scene is rebuilt per pose.  Only the pixels inside the bounding box of the projected
    vertices are cast (the whole image when a vertex lies on or behind the camera plane).

    Parameters
    ----------
    vertices_mm : (n, 3)
        Mesh vertices in mm (a BOP ``obj_*.ply`` as it is on disk).
    triangles : (m, 3) int
        Vertex indices.
    nthreads : int, default 0
        Embree threads (0 = all cores).
    """

    def __init__(self, vertices_mm: ArrayLike, triangles: ArrayLike, *, nthreads: int = 0) -> None:
        import open3d as o3d

        v = check_array(vertices_mm, "vertices_mm", shape=(None, 3), finite=True)
        tri = check_array(triangles, "triangles", shape=(None, 3), dtype=np.int64)
        if len(v) == 0 or len(tri) == 0:
            raise InputError(
                "the mesh must have vertices and triangles; VSD renders it", source="vertices_mm"
            )
        if tri.min() < 0 or tri.max() >= len(v):
            raise InputError(
                f"triangles index vertices 0..{len(v) - 1}; got indices {int(tri.min())}..{int(tri.max())}",
                source="triangles",
            )
        self.vertices_mm: FloatArray = v
        self.nthreads = check_count(nthreads, "nthreads")
        self._scene = o3d.t.geometry.RaycastingScene(nthreads=self.nthreads)
        self._scene.add_triangles(
            o3d.core.Tensor.from_numpy(np.ascontiguousarray(v, dtype=np.float32)),
            o3d.core.Tensor.from_numpy(np.ascontiguousarray(tri, dtype=np.uint32)),
        )

    @classmethod
    def from_model(cls, model: ObjectModel, *, nthreads: int = 0) -> DepthRenderer:
        """From a mvrec model (mesh in metres, converted to mm)."""
        if not isinstance(model, ObjectModel) or model.mesh is None:
            raise InputError(f"VSD renders a model's mesh; model {getattr(model, 'name', model)!r} has none")
        return cls(model.mesh.vertices * 1000.0, model.mesh.triangles, nthreads=nthreads)

    def _box(
        self, R: FloatArray, t: FloatArray, K: FloatArray, shape: tuple[int, int]
    ) -> tuple[int, int, int, int] | None:
        """Pixel box (r0, r1, c0, c1) that holds the projected model; None if it is empty."""
        p = self.vertices_mm @ R.T + t
        H, W = shape
        if np.any(p[:, 2] <= 1e-9):
            return 0, H, 0, W
        uv = _project(p, K)
        c0 = max(0, math.floor(float(uv[:, 0].min())))
        c1 = min(W, math.floor(float(uv[:, 0].max())) + 1)
        r0 = max(0, math.floor(float(uv[:, 1].min())))
        r1 = min(H, math.floor(float(uv[:, 1].max())) + 1)
        return (r0, r1, c0, c1) if r0 < r1 and c0 < c1 else None

    def _render_box(
        self, R: FloatArray, t: FloatArray, K: FloatArray, box: tuple[int, int, int, int]
    ) -> _Crop:
        import open3d as o3d

        r0, r1, c0, c1 = box
        dirs = _ray_dirs(K, np.arange(r0, r1, dtype=np.float64), np.arange(c0, c1, dtype=np.float64))
        rays = np.empty((*dirs.shape[:2], 6), dtype=np.float32)
        rays[..., :3] = -R.T @ t  # camera centre in the model frame
        rays[..., 3:] = dirs @ R  # Rᵀ d for every ray
        hit = self._scene.cast_rays(o3d.core.Tensor.from_numpy(rays), nthreads=self.nthreads)
        z = hit["t_hit"].numpy().astype(np.float64)  # in units of the direction, whose z is 1
        dist = np.where(np.isfinite(z), z * np.sqrt(np.einsum("hwk,hwk->hw", dirs, dirs)), 0.0)
        return _Crop(r0, c0, dist)

    def _crop(self, R: FloatArray, t: FloatArray, K: FloatArray, shape: tuple[int, int]) -> _Crop | None:
        box = self._box(R, t, K, shape)
        return None if box is None else self._render_box(R, t, K, box)

    def distance_image(
        self, R: ArrayLike, t: ArrayLike, K: CameraIntrinsics | ArrayLike, shape: tuple[int, int]
    ) -> FloatArray:
        """The model's distance map (mm from the camera centre, 0 = no surface) in pose (R, t mm).

        Parameters
        ----------
        R, t : (3, 3), (3,)
            Model-to-camera pose, t in mm.
        K : CameraIntrinsics or (3, 3)
        shape : (int, int)
            (height, width) of the image.
        """
        H = check_count(shape[0], "shape[0]", minimum=1)
        W = check_count(shape[1], "shape[1]", minimum=1)
        out = np.zeros((H, W))
        c = self._crop(_rotation(R, "R"), _vector3(t, "t"), _K_matrix(K), (H, W))
        if c is not None:
            r0, r1, c0, c1 = c.box
            out[r0:r1, c0:c1] = c.dist
        return out


def _vsd(
    est: _Crop | None, gt: _Crop | None, dist_test: FloatArray, taus_mm: FloatArray, delta: float
) -> FloatArray:
    """VSD per τ from the two renders and the test distance map (mm)."""
    crops = [c for c in (est, gt) if c is not None]
    if not crops:
        return np.ones(len(taus_mm))  # nothing visible in either pose
    r0 = min(c.box[0] for c in crops)
    r1 = max(c.box[1] for c in crops)
    c0 = min(c.box[2] for c in crops)
    c1 = max(c.box[3] for c in crops)

    def paste(c: _Crop | None) -> FloatArray:
        D = np.zeros((r1 - r0, c1 - c0))
        if c is not None:
            a0, a1, b0, b1 = c.box
            D[a0 - r0 : a1 - r0, b0 - c0 : b1 - c0] = c.dist
        return D

    De, Dg = paste(est), paste(gt)
    DI = dist_test[r0:r1, c0:c1]
    no_depth = DI == 0
    Xe, Xg = De > 0, Dg > 0
    Vg = Xg & (no_depth | (Dg - DI <= delta))  # BOP19: no measurement counts as visible
    Ve = Xe & (no_depth | (De - DI <= delta) | Vg)
    inter = Ve & Vg
    n_union = int(np.count_nonzero(Ve | Vg))
    if n_union == 0:
        return np.ones(len(taus_mm))
    n_inter = int(np.count_nonzero(inter))
    diff = np.abs(De[inter] - Dg[inter])
    costs = (diff[None, :] >= taus_mm[:, None]).sum(axis=1)  # "step" cost
    return np.asarray((costs + (n_union - n_inter)) / n_union, dtype=np.float64)


def vsd(
    R_e: ArrayLike,
    t_e: ArrayLike,
    R_g: ArrayLike,
    t_g: ArrayLike,
    depth_mm: ArrayLike,
    K: CameraIntrinsics | ArrayLike,
    renderer: DepthRenderer,
    *,
    diameter: float,
    taus: Iterable[float] = VSD_TAUS,
    delta: float = VSD_DELTA_MM,
    normalized_by_diameter: bool = True,
) -> FloatArray:
    """Visible Surface Discrepancy for each misalignment tolerance τ (BOP19 visibility, step cost).

    Parameters
    ----------
    R_e, t_e, R_g, t_g
        Estimated and true pose, model to camera, t in mm.
    depth_mm : (H, W)
        Test depth image in mm along the optical axis (0 = no measurement), e.g.
        ``read_depth_png(...) * 1000``.  Converted to distances from the camera centre, as the
        renders are.
    K : CameraIntrinsics or (3, 3)
    renderer : DepthRenderer
        The model's mesh (mm).
    diameter : float
        Object diameter, mm (``models_info.json``).
    taus : iterable of float, default VSD_TAUS (0.05 … 0.50)
        Misalignment tolerances: fractions of ``diameter``, or mm with
        ``normalized_by_diameter=False``.
    delta : float, default 15
        Visibility tolerance δ, mm.
    normalized_by_diameter : bool, default True
        BOP19 sets τ relative to the diameter.

    Returns
    -------
    ndarray, shape (n_taus,)
        ``e_VSD`` in [0, 1] per τ; 1 when the object is visible in neither pose.

    References
    ----------
    Hodaň et al., ECCV 2018, Sec. 2.2 (VSD), and BOP Challenge 2019/2020 (visibility with
    missing depth, τ relative to the diameter).
    """
    if not isinstance(renderer, DepthRenderer):
        raise InputError(
            f"renderer must be a DepthRenderer (DepthRenderer(vertices_mm, triangles) or "
            f"DepthRenderer.from_model(model)); got {type(renderer).__name__}",
            source="renderer",
        )
    D = check_array(depth_mm, "depth_mm", shape=(None, None), finite=True)
    if np.any(D < 0):
        raise InputError("depth_mm must be ≥ 0 (0 = no measurement); got negative values", source="depth_mm")
    d = check_positive(diameter, "diameter")
    delta = check_positive(delta, "delta", strict=False)
    tau = check_array(list(taus), "taus", shape=(None,), finite=True)
    if len(tau) == 0 or np.any(tau <= 0):
        raise InputError(f"taus must be one or more values > 0; got {tau.tolist()}", source="taus")
    Km = _K_matrix(K)
    shape = (int(D.shape[0]), int(D.shape[1]))
    Rg, tg = _rotation(R_g, "R_g"), _vector3(t_g, "t_g")
    Re, te = _rotation(R_e, "R_e"), _vector3(t_e, "t_e")
    dist_test = _distances(D, Km)
    return _vsd(
        renderer._crop(Re, te, Km, shape),
        renderer._crop(Rg, tg, Km, shape),
        dist_test,
        tau * d if normalized_by_diameter else tau,
        delta,
    )


# ============================================================================ matching
def match_poses(errors: ArrayLike, scores: ArrayLike, threshold: float) -> IntArray:
    """Greedy BOP matching of estimates to ground-truth instances of one object in one image.

    Estimates are taken by decreasing score (equal scores: in the given order); each takes
    the not yet matched instance with the lowest error, if that error is ``< threshold``
    (equal errors: the lower index).

    Parameters
    ----------
    errors : (n_est, n_gt)
        Error of every estimate against every instance (``inf`` = not comparable).
    scores : (n_est,)
        Confidences; higher first.
    threshold : float
        Correctness threshold (an estimate is correct if its error is below it).

    Returns
    -------
    ndarray of int, shape (n_est,)
        The matched instance of each estimate, −1 for none.

    Examples
    --------
    >>> match_poses([[5.0], [1.0]], [0.9, 0.5], 10.0).tolist()  # the better score wins
    [0, -1]
    """
    E = check_array(errors, "errors", shape=(None, None))
    s = check_array(scores, "scores", shape=(E.shape[0],), finite=True)
    if np.any(np.isnan(E)):
        raise InputError("errors must not hold NaN (use inf for pairs that cannot match)", source="errors")
    th = float(threshold)
    if np.isnan(th):
        raise InputError("threshold must be a number; got NaN", source="threshold")
    return _match(E, np.argsort(-s, kind="stable"), th)


def _match(E: FloatArray, order: IntArray, threshold: float) -> IntArray:
    out = np.full(E.shape[0], -1, dtype=np.int64)
    if E.shape[1] == 0:
        return out
    free = np.ones(E.shape[1], dtype=bool)
    for i in order:
        e = np.where(free, E[i], np.inf)
        j = int(np.argmin(e))
        if e[j] < threshold:
            out[i] = j
            free[j] = False
    return out


# ============================================================================ dataset reading
@dataclass(frozen=True, slots=True)
class _Gt:
    obj_id: int
    R: FloatArray
    t: FloatArray  # mm
    visib_fract: float


@dataclass(frozen=True, slots=True)
class _Image:
    scene_id: int
    im_id: int
    K: FloatArray
    depth_scale: float | None
    depth_path: Path
    gts: tuple[_Gt, ...]


@dataclass(slots=True)
class _Model:
    obj_id: int
    points: FloatArray  # vertices, mm
    triangles: NDArray[Any]
    diameter: float  # mm, from models_info.json
    syms: FloatArray  # (n, 4, 4), mm
    renderer: DepthRenderer | None = field(default=None)

    def raycaster(self) -> DepthRenderer:
        if self.renderer is None:
            self.renderer = DepthRenderer(self.points, self.triangles)
        return self.renderer


def _read_scene(split_dir: Path, scene_id: int) -> dict[int, _Image]:
    """The cameras and ground truth of a scene, read by :mod:`mvrec.data.bop`'s readers (as
    :func:`~mvrec.data.bop.read_bop_scene` reads them) in the files' own mm."""
    root = split_dir / f"{scene_id:06d}"
    cam_path = root / "scene_camera.json"
    gt_path = root / "scene_gt.json"
    info_path = root / "scene_gt_info.json"
    cams = _scene_json(root, "scene_camera.json", "every BOP scene folder has one")
    gts = _scene_json(root, "scene_gt.json", "scoring needs the ground-truth poses")
    infos = _scene_json(
        root,
        "scene_gt_info.json",
        "scoring needs the visible fractions (the BOP toolkit's scripts/calc_gt_info.py)",
    )
    out: dict[int, _Image] = {}
    for im, cam in cams.items():
        where = f"image {im}: "
        with _in_file(cam_path, where):
            K, scale = _camera_entry(cam)
            if K[0, 0] <= 0 or K[1, 1] <= 0 or K[1, 0] != 0 or not np.allclose(K[2], [0.0, 0.0, 1.0]):
                raise InputError(
                    "cam_K must be 9 row-major values of [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with "
                    f"fx, fy > 0; got {K.ravel().tolist()}"
                )
        g_list, i_list = _gt_lists(root, im, gts, infos)
        objs = []
        for k, (g, info) in enumerate(zip(g_list, i_list, strict=True)):
            w = f"{where}entry {k}: "
            with _in_file(gt_path, w):
                oid, R, t = _gt_pose(g, always_project=True)
                if oid < 1:
                    raise InputError(f"obj_id must be an integer ≥ 1 (BOP numbers objects from 1); got {oid}")
            with _in_file(info_path, w):
                vf = _visib_fract(info)
            objs.append(_Gt(obj_id=oid, R=R, t=t, visib_fract=vf))
        out[im] = _Image(
            scene_id=scene_id,
            im_id=im,
            K=K,
            depth_scale=scale,
            depth_path=root / "depth" / f"{im:06d}.png",
            gts=tuple(objs),
        )
    return out


def _read_models(models_dir: Path) -> dict[int, _Model]:
    """The models (mm) with their diameters, ``models_info.json`` read once."""
    info_path = models_dir / "models_info.json"
    models, info = _read_models_with_info(models_dir)
    out: dict[int, _Model] = {}
    for m in models:
        ply = models_dir / f"obj_{m.obj_id:06d}.ply"
        if m.mesh is None:  # pragma: no cover - read_bop_models reads a mesh for every model
            raise InputError("no mesh read", source=str(ply))
        d = info[m.obj_id].get("diameter")
        if isinstance(d, bool) or not isinstance(d, int | float) or not math.isfinite(d) or d <= 0:
            raise InputError(
                f"obj_id {m.obj_id}: diameter must be a number > 0 (mm); got {d!r}. BOP scores need it: "
                "it is the largest distance between two model vertices",
                source=str(info_path),
            )
        points = m.mesh.vertices * 1000.0  # metres (as read) → mm (as on disk)
        across = m.mesh.diameter * 1000.0
        if across < MODEL_EXTENT[0] * 1000.0:
            raise InputError(
                f"the mesh is {across:.3g} mm across: BOP models hold millimetres and this one looks like "
                "metres; scale its vertices by 1000",
                source=str(ply),
            )
        if not 0.5 <= across / float(d) <= 2.0:
            raise InputError(
                f"obj_id {m.obj_id}: diameter is {float(d):.4g} mm but the mesh {ply.name} is {across:.4g} mm "
                "across; both must be millimetres of the same model (regenerate models_info.json)",
                source=str(info_path),
            )
        out[m.obj_id] = _Model(
            obj_id=m.obj_id,
            points=points,
            triangles=m.mesh.triangles,
            diameter=float(d),
            syms=symmetry_transforms(m),
        )
    return out


def _read_targets(path: Path) -> dict[tuple[int, int, int], int]:
    raw = load_bop_json(path, hint="pass targets= a BOP test_targets_bop19.json, or None")
    if not isinstance(raw, list):
        raise InputError(f"must hold a JSON list of targets; got {type(raw).__name__}", source=str(path))
    out: dict[tuple[int, int, int], int] = {}
    for i, e in enumerate(raw):
        keys = ("scene_id", "im_id", "obj_id", "inst_count")
        if not isinstance(e, dict) or not all(is_count(e.get(k), 0) for k in keys):
            raise InputError(
                f"entry {i}: expected {{scene_id, im_id, obj_id, inst_count}} with whole numbers; got {str(e)[:100]}",
                source=str(path),
            )
        out[(int(e["scene_id"]), int(e["im_id"]), int(e["obj_id"]))] = int(e["inst_count"])
    return out


def _scene_ids(split_dir: Path) -> list[int]:
    return [int(d.name) for d in _numeric_scene_dirs(split_dir)]


def _read_depth_mm(image: _Image) -> FloatArray:
    if image.depth_scale is None:
        raise InputError(
            f"image {image.im_id} has no depth_scale (mm per depth unit); VSD needs the depth image, add it",
            source=str(image.depth_path.parent.parent / "scene_camera.json"),
        )
    if not image.depth_path.exists():
        raise InputError(
            f"depth image of scene {image.scene_id}, image {image.im_id} not found; VSD compares the renders "
            "with the test depth (BOP19 scores need depth images)",
            source=str(image.depth_path),
        )
    return (
        np.asarray(read_depth_png(image.depth_path, depth_scale_mm=image.depth_scale), dtype=np.float64)
        * 1000.0
    )


def _check_depth_units(depth_mm: FloatArray, image: _Image) -> None:
    """Refuse depth whose values at the objects are far from the objects' distances (a wrong depth_scale)."""
    H, W = depth_mm.shape
    ratios = []
    for g in image.gts:
        if g.t[2] <= 0:
            continue
        u, v = _project(g.t, image.K)
        c, r = round(float(u)), round(float(v))
        if 0 <= r < H and 0 <= c < W and depth_mm[r, c] > 0:
            ratios.append(depth_mm[r, c] / g.t[2])
    if not ratios:
        return
    q = float(np.median(ratios))
    if not 1.0 / _DEPTH_UNITS_FACTOR <= q <= _DEPTH_UNITS_FACTOR:
        scale = float(image.depth_scale or 0.0)
        raise InputError(
            f"at the ground-truth objects the depth reads {q:.3g} × their distance (scene_gt.json, mm), so "
            f"the depth_scale of scene {image.scene_id}, image {image.im_id} in scene_camera.json (mm per depth "
            f"unit, {scale:g}) looks wrong: expected about {scale / q:.3g}",
            source=str(image.depth_path),
        )


# ============================================================================ scoring
def _thresholds_json(values: Iterable[float]) -> list[str]:
    return [f"{v:.2f}" for v in values]


def score_bop19(
    dataset_dir: str | os.PathLike[str],
    results_csv: str | os.PathLike[str],
    *,
    split: str = "test",
    models_dir: str | os.PathLike[str] | None = None,
    targets: str | os.PathLike[str] | None = None,
    scene_ids: Collection[int] | None = None,
    obj_ids: Collection[int] | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Score a BOP19 results CSV against a BOP dataset: AR_VSD, AR_MSSD, AR_MSPD and AR.

    Parameters
    ----------
    dataset_dir : path-like
        BOP dataset folder (``models/`` or ``models_eval/``, ``SPLIT/SCENE/scene_camera.json``,
        ``scene_gt.json``, ``scene_gt_info.json``, ``depth/``), as ``mvrec simulate`` writes.
    results_csv : path-like
        BOP19 results (``scene_id,im_id,obj_id,score,R,t,time``; t in mm).
    split : str, default "test"
        Split folder.
    models_dir : path-like, optional
        Models folder; default ``ROOT/models_eval`` if it exists (BOP evaluates with its
        evenly resampled models), else ``ROOT/models``.
    targets : path-like, optional
        A ``test_targets_bop19.json``; default ``ROOT/test_targets_bop19.json`` if it exists,
        else every instance with ``visib_fract ≥ 0.1`` of every image is a target.
    scene_ids, obj_ids : collections of int, optional
        Score only these scenes / objects (default all).  Rows outside the selection are
        ignored.  mvrec's simulated scenes list the table and the distractors in the ground
        truth too, so by default they are targets; restrict ``obj_ids`` to the database
        models (``dataset_info.json``'s ``models``) to leave them out.
    out : path-like, optional
        Also write the scores as JSON there (:func:`write_scores`).
    progress : callable(done, total), optional
        Called after each image with targets.

    Returns
    -------
    dict
        ``bop19_average_recall`` (AR), ``bop19_average_recall_vsd`` / ``_mssd`` / ``_mspd``
        and ``bop19_average_time_per_image`` (s, mean over the images with rows; −1 if any of
        them has time −1), named as the BOP toolkit's ``scores_bop19.json``; ``recall_vsd``
        (per τ, per θ), ``recall_mssd`` (per θ as fraction of d), ``recall_mspd`` (per θ in px
        at width 640); ``per_object`` (each obj_id's targets, its AR per error and overall); counts ``targets``, ``estimates`` (rows in the selection), ``estimates_scored``
        (kept by the per-image top-n); ``settings`` and ``units``.

    Raises
    ------
    InputError
        Naming the file (and row, by its ids), if a file is missing or malformed, a CSV row names
        a scene, image or obj_id the dataset does not have, the CSV's t is not in mm (its
        distances are ~1000× off the ground truth's), a depth image's scale is off, a model is
        in metres, the selection names unknown scenes or objects, or it holds no target.
    """
    root = Path(dataset_dir)
    if not root.is_dir():
        raise InputError(
            "BOP dataset folder not found; expected models/ and a split folder such as test/ "
            "(as `mvrec simulate` writes)",
            source=str(root),
        )
    split_dir = root / split
    if not split_dir.is_dir():
        raise InputError(
            f"split folder {split!r} not found in the dataset; pass split=", source=str(split_dir)
        )
    mdir = Path(models_dir) if models_dir is not None else root / "models_eval"
    if models_dir is None and not mdir.is_dir():
        mdir = root / "models"
    if not (mdir / "models_info.json").is_file():
        raise InputError(
            "file not found: scoring needs the models (models_info.json and obj_OBJID.ply, in mm); "
            "pass models_dir=",
            source=str(mdir / "models_info.json"),
        )
    models = _read_models(mdir)
    all_scenes = _scene_ids(split_dir)
    if not all_scenes:
        raise InputError("the split holds no scene folder (000001, …)", source=str(split_dir))
    sel_scenes = _selection(scene_ids, all_scenes, "scene_ids", f"the split {split_dir}", minimum=0)
    sel_objs = set(_selection(obj_ids, sorted(models), "obj_ids", str(mdir / "models_info.json"), minimum=1))
    images: dict[tuple[int, int], _Image] = {}
    for s in sel_scenes:
        for im, image in _read_scene(split_dir, s).items():
            for k, g in enumerate(image.gts):
                if g.obj_id not in models:
                    raise InputError(
                        f"image {im}, entry {k}: obj_id {g.obj_id} has no model in {mdir} (it has {sorted(models)})",
                        source=str(split_dir / f"{s:06d}" / "scene_gt.json"),
                    )
            images[(s, im)] = image
    targets_path = Path(targets) if targets is not None else root / "test_targets_bop19.json"
    use_file = targets is not None or targets_path.is_file()
    n_targets = _targets(targets_path if use_file else None, images, sel_scenes, sel_objs)
    if not n_targets:
        raise InputError(
            f"the selection holds no target (ground-truth instance with visib_fract ≥ {VISIB_GT_MIN}); "
            "check scene_ids / obj_ids / the targets file",
            source=str(split_dir),
        )
    csv_path = Path(results_csv)
    rows = read_bop19_csv(csv_path)
    kept, n_rows, times = _estimates(
        rows, csv_path, split, all_scenes, sel_scenes, sel_objs, models, images, n_targets
    )
    _check_t_units(kept, images, csv_path)

    hits = {o: _Hits() for o in sel_objs}
    for (_, _, o), n in n_targets.items():
        hits[o].targets += n
    by_image: dict[tuple[int, int], list[int]] = {}
    for s, im, o in sorted(n_targets):
        if (s, im, o) in kept:
            by_image.setdefault((s, im), []).append(o)
    n_images = len({(s, im) for s, im, _ in n_targets})
    done = n_images - len(by_image)  # images with targets but no estimate: nothing to compute
    for s, im in sorted(by_image):
        image = images[(s, im)]
        depth_mm = _read_depth_mm(image)
        _check_depth_units(depth_mm, image)
        dist_test = _distances(depth_mm, image.K)  # the image's, for every object in it
        for o in by_image[(s, im)]:
            _score_group(
                hits[o],
                models[o],
                kept[(s, im, o)],
                [g for g in image.gts if g.obj_id == o],
                image,
                dist_test,
            )
        done += 1
        if progress is not None:
            progress(done, n_images)
    if progress is not None and not by_image:
        progress(n_images, n_images)  # no image had estimates: all done at once

    scores = _summary(hits, times)
    scores.update(
        {
            "targets": sum(h.targets for h in hits.values()),
            "estimates": n_rows,
            "estimates_scored": sum(len(v) for v in kept.values()),
            "images": n_images,
            "dataset": str(root),
            "split": split,
            "results": str(csv_path),
            "settings": {
                "vsd_delta_mm": VSD_DELTA_MM,
                "vsd_taus": list(VSD_TAUS),
                "vsd_thetas": list(VSD_THETAS),
                "mssd_thetas": list(MSSD_THETAS),
                "mspd_thetas_px": list(MSPD_THETAS_PX),
                "max_sym_disc_step": MAX_SYM_DISC_STEP,
                "visib_gt_min": VISIB_GT_MIN,
                "models": str(mdir),
                "targets": str(targets_path) if use_file else None,
                "scene_ids": sel_scenes,
                "obj_ids": sorted(sel_objs),
            },
            "units": (
                "recalls in [0, 1]; VSD τ and MSSD θ are fractions of the object diameter; MSPD θ in px "
                "at an image width of 640, scaled by width/640; time in s per image"
            ),
        }
    )
    if out is not None:
        write_scores(scores, out)
    return scores


def _selection(
    chosen: Collection[int] | None, available: list[int], name: str, where: str, *, minimum: int
) -> list[int]:
    if chosen is None:
        return available
    if isinstance(chosen, str | bytes) or not isinstance(chosen, Collection):
        raise InputError(f"{name} must be a collection of ids such as [1, 2]; got {chosen!r}", source=name)
    picked = sorted({check_count(v, f"{name}[]", minimum=minimum, source=name) for v in chosen})
    unknown = sorted(set(picked) - set(available))
    if unknown:
        raise InputError(f"{unknown} are not in {where} (it has {available})", source=name)
    return picked


def _targets(
    path: Path | None, images: Mapping[tuple[int, int], _Image], scenes: list[int], objs: set[int]
) -> dict[tuple[int, int, int], int]:
    """(scene, image, obj) → number of target instances, from the targets file or visib_fract."""
    out: dict[tuple[int, int, int], int] = {}
    if path is not None:
        for (s, im, o), n in _read_targets(path).items():
            if s not in scenes or o not in objs or n == 0:
                continue
            if (s, im) not in images:
                raise InputError(f"target scene {s}, image {im} is not in the dataset", source=str(path))
            out[(s, im, o)] = n
        return out
    for (s, im), image in images.items():
        for g in image.gts:
            if g.obj_id in objs and g.visib_fract >= VISIB_GT_MIN:
                out[(s, im, g.obj_id)] = out.get((s, im, g.obj_id), 0) + 1
    return out


def _estimates(
    rows: list[BopResult],
    csv_path: Path,
    split: str,
    all_scenes: list[int],
    scenes: list[int],
    objs: set[int],
    models: Mapping[int, _Model],
    images: Mapping[tuple[int, int], _Image],
    n_targets: Mapping[tuple[int, int, int], int],
) -> tuple[dict[tuple[int, int, int], list[BopResult]], int, dict[tuple[int, int], float]]:
    """Check the rows against the dataset; keep per target group the n best-scored estimates.

    Returns the kept estimates by (scene, image, obj), the number of rows in the selection and
    the time of each image with rows.
    """
    scene_set, sel = set(all_scenes), set(scenes)
    groups: dict[tuple[int, int, int], list[tuple[int, BopResult]]] = {}
    times: dict[tuple[int, int], float] = {}
    n_rows = 0
    for i, r in enumerate(rows):
        where = f"row {i + 1} (scene_id {r.scene_id}, im_id {r.im_id}, obj_id {r.obj_id})"
        if r.scene_id not in scene_set:
            raise InputError(
                f"{where}: the split {split!r} has no scene {r.scene_id} (it has {all_scenes}); is the CSV "
                "for this dataset and split?",
                source=str(csv_path),
            )
        if r.obj_id not in models:
            raise InputError(
                f"{where}: obj_id {r.obj_id} has no model (the models are {sorted(models)}); is the CSV for "
                "this dataset?",
                source=str(csv_path),
            )
        if r.scene_id not in sel:
            continue
        if (r.scene_id, r.im_id) not in images:
            ims = sorted(im for s, im in images if s == r.scene_id)
            raise InputError(
                f"{where}: scene {r.scene_id} has no image {r.im_id} (its images are {ims[0]}..{ims[-1]})",
                source=str(csv_path),
            )
        if r.obj_id not in objs:
            continue
        n_rows += 1
        times[(r.scene_id, r.im_id)] = r.time
        groups.setdefault((r.scene_id, r.im_id, r.obj_id), []).append((i, r))
    kept: dict[tuple[int, int, int], list[BopResult]] = {}
    for key, n in n_targets.items():
        best = sorted(groups.get(key, []), key=lambda ir: (-ir[1].score, ir[0]))[:n]  # stable on ties
        if best:
            kept[key] = [r for _, r in best]
    return kept, n_rows, times


@dataclass(slots=True)
class _Hits:
    """Matched targets of one object per threshold, and its number of targets."""

    vsd: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros((len(VSD_TAUS), len(VSD_THETAS)), np.int64)
    )
    mssd: NDArray[np.int64] = field(default_factory=lambda: np.zeros(len(MSSD_THETAS), np.int64))
    mspd: NDArray[np.int64] = field(default_factory=lambda: np.zeros(len(MSPD_THETAS_PX), np.int64))
    targets: int = 0


def _score_group(
    hits: _Hits, model: _Model, ests: list[BopResult], gts: list[_Gt], image: _Image, dist_test: FloatArray
) -> None:
    """Add the matches of one object's estimates in one image at every threshold to ``hits``
    (``dist_test``: the image's distance map, :func:`_distances`)."""
    shape = (int(dist_test.shape[0]), int(dist_test.shape[1]))
    valid = np.array([g.visib_fract >= VISIB_GT_MIN for g in gts])
    e_vsd, e_mssd, e_mspd = _errors(model, ests, gts, image.K, dist_test, shape)
    order = np.arange(len(ests))  # already sorted by decreasing score
    for a in range(len(VSD_TAUS)):
        for b, th in enumerate(VSD_THETAS):
            hits.vsd[a, b] += _hits(_match(e_vsd[:, :, a], order, th), valid)
    for b, th in enumerate(MSSD_THETAS):
        hits.mssd[b] += _hits(_match(e_mssd, order, th * model.diameter), valid)
    for b, th in enumerate(MSPD_THETAS_PX):
        hits.mspd[b] += _hits(_match(e_mspd, order, th * shape[1] / 640.0), valid)


def _summary(hits: Mapping[int, _Hits], times: Mapping[tuple[int, int], float]) -> dict[str, Any]:
    total = sum(h.targets for h in hits.values())
    rec_vsd = np.sum([h.vsd for h in hits.values()], axis=0) / total
    rec_mssd = np.sum([h.mssd for h in hits.values()], axis=0) / total
    rec_mspd = np.sum([h.mspd for h in hits.values()], axis=0) / total
    ar = (float(np.mean(rec_vsd)), float(np.mean(rec_mssd)), float(np.mean(rec_mspd)))
    per_object: dict[str, Any] = {}
    for o in sorted(hits):
        h = hits[o]
        if h.targets == 0:
            continue
        obj_ar = (
            float(np.mean(h.vsd / h.targets)),
            float(np.mean(h.mssd / h.targets)),
            float(np.mean(h.mspd / h.targets)),
        )
        per_object[str(o)] = {
            "targets": h.targets,
            "ar_vsd": obj_ar[0],
            "ar_mssd": obj_ar[1],
            "ar_mspd": obj_ar[2],
            "ar": float(np.mean(obj_ar)),
        }
    t_vals = list(times.values())
    mean_time = -1.0 if not t_vals or any(t < 0 for t in t_vals) else float(np.mean(t_vals))
    return {
        "bop19_average_recall": float(np.mean(ar)),
        "bop19_average_recall_vsd": ar[0],
        "bop19_average_recall_mssd": ar[1],
        "bop19_average_recall_mspd": ar[2],
        "bop19_average_time_per_image": mean_time,
        "recall_vsd": {
            tau: dict(zip(_thresholds_json(VSD_THETAS), map(float, rec_vsd[a]), strict=True))
            for a, tau in enumerate(_thresholds_json(VSD_TAUS))
        },
        "recall_mssd": dict(zip(_thresholds_json(MSSD_THETAS), map(float, rec_mssd), strict=True)),
        "recall_mspd": dict(zip([f"{v:g}" for v in MSPD_THETAS_PX], map(float, rec_mspd), strict=True)),
        "per_object": per_object,
    }


def _hits(matches: IntArray, valid: NDArray[np.bool_]) -> int:
    m = matches[matches >= 0]
    return int(np.count_nonzero(valid[m]))


def _errors(
    model: _Model,
    ests: list[BopResult],
    gts: list[_Gt],
    K: FloatArray,
    dist_test: FloatArray,
    shape: tuple[int, int],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """VSD (n_est, n_gt, n_tau), MSSD (n_est, n_gt) in mm and MSPD (n_est, n_gt) in px."""
    ren = model.raycaster()
    taus_mm = np.asarray(VSD_TAUS) * model.diameter
    e_vsd = np.ones((len(ests), len(gts), len(VSD_TAUS)))
    e_mssd = np.empty((len(ests), len(gts)))
    e_mspd = np.empty((len(ests), len(gts)))
    gt_boxes = [ren._box(g.R, g.t, K, shape) for g in gts]
    gt_crops: dict[int, _Crop] = {}
    for i, r in enumerate(ests):
        R_e, t_e = r.T_cam_obj[:3, :3], r.T_cam_obj[:3, 3] * 1000.0  # metres (mvrec) → mm
        e_box = ren._box(R_e, t_e, K, shape)
        e_crop: _Crop | None = None
        for j, g in enumerate(gts):
            e_mssd[i, j] = _mssd(R_e, t_e, g.R, g.t, model.points, model.syms)
            e_mspd[i, j] = _mspd(R_e, t_e, g.R, g.t, K, model.points, model.syms)
            gb = gt_boxes[j]
            if e_box is None or gb is None or not _overlap(e_box, gb):
                continue  # the silhouettes cannot meet: every pixel of the union costs 1 (e = 1)
            if e_crop is None:
                e_crop = ren._render_box(R_e, t_e, K, e_box)
            if j not in gt_crops:
                gt_crops[j] = ren._render_box(g.R, g.t, K, gb)
            e_vsd[i, j] = _vsd(e_crop, gt_crops[j], dist_test, taus_mm, VSD_DELTA_MM)
    return e_vsd, e_mssd, e_mspd


def _overlap(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> bool:
    return a[0] < b[1] and b[0] < a[1] and a[2] < b[3] and b[2] < a[3]


def _check_t_units(
    kept: Mapping[tuple[int, int, int], list[BopResult]],
    images: Mapping[tuple[int, int], _Image],
    csv_path: Path,
) -> None:
    """Refuse a CSV whose translations are ~1000× off the ground truth's (metres written as mm)."""
    est = [float(np.linalg.norm(r.T_cam_obj[:3, 3])) * 1000.0 for v in kept.values() for r in v]
    gt = [float(np.linalg.norm(g.t)) for (s, im, o) in kept for g in images[(s, im)].gts if g.obj_id == o]
    if not est or not gt:
        return
    me, mg = float(np.median(est)), float(np.median(gt))
    if mg <= 0:
        return
    if me < mg / _T_UNITS_FACTOR:
        raise InputError(
            f"the estimates lie a median {me:.3g} mm from the camera, the ground-truth objects {mg:.4g} mm: t "
            "looks like metres, but BOP19 CSVs hold t in millimetres; multiply t by 1000 "
            "(mvrec's write_bop19_csv writes mm)",
            source=str(csv_path),
        )
    if me > mg * _T_UNITS_FACTOR:
        raise InputError(
            f"the estimates lie a median {me:.4g} mm from the camera, the ground-truth objects {mg:.4g} mm: t "
            "looks scaled to mm twice; BOP19 CSVs hold t in millimetres",
            source=str(csv_path),
        )


def write_scores(scores: Mapping[str, Any], path: str | os.PathLike[str]) -> Path:
    """Write the scores of :func:`score_bop19` as JSON (e.g. ``scores_bop19.json``).

    Raises
    ------
    InputError
        If ``scores`` does not hold :func:`score_bop19`'s numbers, or the file cannot be written.
    """
    p = Path(path)
    if not isinstance(scores, Mapping) or "bop19_average_recall" not in scores:
        raise InputError("scores must be the dict that score_bop19 returns", source="scores")
    try:
        text = json.dumps(scores, indent=2, allow_nan=False, sort_keys=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise InputError(f"scores cannot be written as JSON ({exc})", source="scores") from None
    try:
        p.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write the file ({exc.strerror or exc})", source=str(p)) from None
    return p
