"""Keypoint features and model–scene correspondences: the values local-feature recognition passes on.

A :class:`FeatureSet` is what a front end extracts from one view or one model (keypoints with
normals and one descriptor array per kind); :class:`Correspondences` are the model–scene pairs
that matching produces and that the correspondence memory of the temporal-integration paper
(§III-D) carries from view to view.  Correspondences store coordinates, not indices, so that
they can be transferred into another camera frame after the view they came from is gone.

References
----------
Fäulhammer et al., "Temporal integration of feature correspondences for enhanced recognition
in cluttered and dynamic environments", ICRA 2015, §III-A, §III-D.
"""

from __future__ import annotations

from collections.abc import Mapping
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, check_transform, readonly
from mvrec._typing import FloatArray
from mvrec.errors import InputError

__all__ = ["Correspondences", "FeatureSet"]

_ARRAYS = ("model_points", "model_normals", "scene_points", "scene_normals", "distances", "views")
"""The array fields of :class:`Correspondences`, one row per pair."""


def _normals(arr: ArrayLike, name: str, n: int) -> FloatArray:
    out = check_array(arr, name, shape=(n, 3), dtype=np.float64, finite=True)
    return np.asarray(out, dtype=np.float64)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class FeatureSet:
    """Keypoints of one view (camera frame) or one model (object frame), with descriptors.

    Attributes
    ----------
    points : (N, 3) float64
        Keypoint positions, metres, in the frame of the view or the object.
    normals : (N, 3) float64
        Unit normals at the keypoints (scene: oriented towards the sensor; model: outward).
    descriptors : mapping of str to (N, D) float32
        One array per descriptor kind (``"sift"`` 128, ``"shot"`` 352, ``"fpfh"`` 33, ...).
        Kinds that were computed on a subset of keypoints are not allowed: each array has N rows.
    notes : tuple of str
        What was switched off and why (e.g. ``"no colour: SIFT off"``).
    """

    points: FloatArray
    normals: FloatArray
    descriptors: Mapping[str, np.ndarray] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        pts = np.asarray(check_array(self.points, "points", shape=(None, 3), dtype=np.float64, finite=True))
        n = len(pts)
        object.__setattr__(self, "points", readonly(pts))
        object.__setattr__(self, "normals", readonly(_normals(self.normals, "normals", n)))
        descs: dict[str, np.ndarray] = {}
        for kind, d in self.descriptors.items():
            arr = np.asarray(d, dtype=np.float32)
            if arr.ndim != 2 or len(arr) != n:
                raise InputError(
                    f"descriptor {kind!r} must have shape ({n}, D), one row per keypoint; got {arr.shape}"
                )
            if not np.isfinite(arr).all():
                raise InputError(f"descriptor {kind!r} contains NaN or infinity")
            descs[kind] = readonly(arr)
        object.__setattr__(self, "descriptors", descs)
        object.__setattr__(self, "notes", tuple(self.notes))

    def __len__(self) -> int:
        return len(self.points)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Correspondences:
    """Model–scene keypoint pairs of one model, in the current camera frame.

    Attributes
    ----------
    model : str
        Model name.
    model_points, model_normals : (N, 3) float64
        Model keypoints and outward normals in the object frame (metres).
    scene_points, scene_normals : (N, 3) float64
        Scene keypoints and normals in the frame of the camera they are expressed in (metres).
    distances : (N,) float64
        Descriptor distance of each pair (L1), ≥ 0; smaller is better.
    views : (N,) int64
        Index of the view in which each scene keypoint was observed (for the window of
        §III-D; the current view for fresh correspondences).
    """

    model: str
    model_points: FloatArray
    model_normals: FloatArray
    scene_points: FloatArray
    scene_normals: FloatArray
    distances: FloatArray
    views: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.model, str) or not self.model:
            raise InputError(f"model must be a non-empty model name; got {self.model!r}")
        mp = np.asarray(
            check_array(self.model_points, "model_points", shape=(None, 3), dtype=np.float64, finite=True)
        )
        n = len(mp)
        object.__setattr__(self, "model_points", readonly(mp))
        for name in ("model_normals", "scene_points", "scene_normals"):
            object.__setattr__(self, name, readonly(_normals(getattr(self, name), name, n)))
        dist = np.asarray(check_array(self.distances, "distances", shape=(n,), dtype=np.float64, finite=True))
        if (dist < 0).any():
            raise InputError("distances must be ≥ 0 (L1 descriptor distances)")
        object.__setattr__(self, "distances", readonly(dist))
        views = np.asarray(self.views)
        if views.shape != (n,) or (n and not np.issubdtype(views.dtype, np.integer)):
            raise InputError(f"views must be ({n},) integers; got shape {views.shape}, dtype {views.dtype}")
        object.__setattr__(self, "views", readonly(views.astype(np.int64)))

    def __len__(self) -> int:
        return len(self.model_points)

    @classmethod
    def empty(cls, model: str) -> Correspondences:
        """No correspondences of ``model``."""
        z = np.zeros((0, 3))
        return cls(
            model=model,
            model_points=z,
            model_normals=z,
            scene_points=z,
            scene_normals=z,
            distances=np.zeros(0),
            views=np.zeros(0, dtype=np.int64),
        )

    @classmethod
    def _trusted(cls, model: str, arrays: Mapping[str, np.ndarray]) -> Correspondences:
        """Built from arrays derived from checked ones, without ``__post_init__``.

        :meth:`subset`, :meth:`transformed` and :meth:`concatenate` only index, rigidly move
        or stack arrays that were checked when their sources were built, so checking them
        again finds nothing (a transfer checks its transform instead).  Hypothesis generation
        and the correspondence memory call them about 200 times per ten-view featint frame;
        on 120 pairs, on this project's 2-core VM (best of 5), a subset took 33 instead of
        129 µs, a transfer 64 instead of 137 µs and a concatenation of 8 sets 67 instead of
        165 µs.
        """
        out = object.__new__(cls)
        object.__setattr__(out, "model", model)
        for name in _ARRAYS:
            object.__setattr__(out, name, readonly(arrays[name]))
        return out

    def subset(self, index: np.ndarray) -> Correspondences:
        """The pairs selected by ``index`` (integer indices or a boolean mask).

        A bad ``index`` raises NumPy's ``IndexError``.
        """
        return self._trusted(self.model, {name: getattr(self, name)[index] for name in _ARRAYS})

    def transformed(self, T_new_old: np.ndarray) -> Correspondences:
        """The same pairs with the scene side moved into another camera frame.

        ``T_new_old`` maps points of the current scene frame into the new one
        (``T_camnew_camold``); model points stay in the object frame.
        """
        T = check_transform(T_new_old, "T_new_old")
        R = T[:3, :3]
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        if len(self):
            arrays["scene_points"] = self.scene_points @ R.T + T[:3, 3]
            arrays["scene_normals"] = self.scene_normals @ R.T
        return self._trusted(self.model, arrays)

    @staticmethod
    def concatenate(parts: SequenceABC[Correspondences]) -> Correspondences:
        """All pairs of ``parts`` (which must share one model), in order."""
        if not parts:
            raise InputError("concatenate needs at least one Correspondences")
        for i, p in enumerate(parts):
            if not isinstance(p, Correspondences):
                raise InputError(f"parts[{i}] must be a Correspondences; got {type(p).__name__}")
        models = {p.model for p in parts}
        if len(models) != 1:
            raise InputError(f"cannot concatenate correspondences of different models: {sorted(models)}")
        return Correspondences._trusted(
            parts[0].model, {name: np.concatenate([getattr(p, name) for p in parts]) for name in _ARRAYS}
        )
