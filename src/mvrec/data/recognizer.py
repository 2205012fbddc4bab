"""The protocol every pipeline implements (DESIGN §1)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from mvrec.data.estimate import SceneEstimate
from mvrec.data.frame import Frame
from mvrec.errors import InputError, NoDepthWarning

__all__ = [
    "DepthGate",
    "Recognizer",
    "check_depth_seen",
    "frames_with_depth",
    "one_frame_per_observer",
    "one_pose_source",
    "pose_source",
    "step_frames",
    "time_ordered",
]


def step_frames(frames: Any) -> list[Frame]:
    """The ``frames`` of a :meth:`Recognizer.step` as a non-empty list of :class:`Frame`, or an
    :class:`~mvrec.errors.InputError` saying what came instead (one Frame, not in a list, too)."""
    if isinstance(frames, Frame):
        raise InputError("frames must be a list of the frames of time t; got one Frame: pass [frame]")
    try:
        fs = list(frames)
    except TypeError:
        raise InputError(
            f"frames must be a list of Frame; got {type(frames).__name__}", source="frames"
        ) from None
    if not fs:
        raise InputError("frames is empty; give the frames of this time step", source="frames")
    for i, f in enumerate(fs):
        if not isinstance(f, Frame):
            raise InputError(f"frames[{i}] must be a Frame; got {type(f).__name__}", source="frames")
    return fs


def _range_text(max_depth: float | None, parameter: str | None) -> str:
    if max_depth is None:
        return ""
    return f" within {max_depth:g} m" + (f" ({parameter})" if parameter else "")


def frames_with_depth(
    frames: Sequence[Frame],
    *,
    pipeline: str,
    max_depth: float | None = None,
    parameter: str | None = None,
    stride: int = 1,
) -> tuple[list[Frame], list[str]]:
    """The frames of a step that have depth the pipeline can use, and a note for each other one.

    A depth pixel is usable when it is > 0 (0 is "no data") and, with ``max_depth`` given, at
    most ``max_depth`` metres along the optical axis; the pipeline reads every ``stride``-th row
    and column.  A frame without any (a dropped or saturated frame: all 0; or everything beyond
    the range) is legal input that brings no evidence (STYLE §6): it is left out, with a
    :class:`~mvrec.errors.NoDepthWarning` and a note that name the frame (index, ``t``,
    observer), why, and ``parameter``, the config field that sets the range.  Frames without a
    depth image (None) are kept: refusing them is the caller's check.  Malformed depth never
    gets here: :class:`~mvrec.data.Frame` refuses it.

    Examples
    --------
    >>> import warnings
    >>> from mvrec.geometry import CameraIntrinsics
    >>> K = CameraIntrinsics.default(4, 3)
    >>> blank = Frame(t=0.5, observer="cam", intrinsics=K, depth=np.zeros((3, 4), np.float32), index=7)
    >>> with warnings.catch_warnings(record=True):
    ...     warnings.simplefilter("always")
    ...     kept, notes = frames_with_depth([blank], pipeline="demo", max_depth=2.5)
    >>> kept
    []
    >>> print(notes[0])
    frame 7 of observer 'cam' at t=0.5 s skipped: it has no depth pixel within 2.5 m; every pixel is 0 (no data: a dropped or blank frame)
    """
    kept: list[Frame] = []
    notes: list[str] = []
    for f in frames:
        if f.depth is None:
            kept.append(f)
            continue
        d = np.asarray(f.depth)[::stride, ::stride]
        seen = d[d > 0]
        if len(seen) and (max_depth is None or float(seen.min()) <= max_depth):
            kept.append(f)
            continue
        why = (
            "every pixel is 0 (no data: a dropped or blank frame)"
            if not len(seen)
            else f"all its {len(seen)} pixels with depth are farther (the nearest at {float(seen.min()):.3g} m)"
        )
        note = (
            f"frame {f.index} of observer {f.observer!r} at t={float(f.t):g} s skipped: it has no depth "
            f"pixel{_range_text(max_depth, parameter)}; {why}"
        )
        notes.append(note)
        warnings.warn(
            f"{pipeline}: {note}. The step adds no new evidence; the run goes on with what was accumulated",
            NoDepthWarning,
            stacklevel=3,
        )
    return kept, notes


def check_depth_seen(
    n_with_depth: int,
    n_without_depth: int,
    *,
    pipeline: str,
    max_depth: float | None = None,
    parameter: str | None = None,
) -> None:
    """Raise an InputError if frames were given and none had usable depth (:func:`frames_with_depth`).

    One blank frame is a dropout; a whole sequence of them is almost always a unit or scale
    mistake, which the error says.  Run it after a sequence (the pipelines'
    ``check_depth_seen()``), with the counts of frames kept and left out so far.
    """
    if n_with_depth or not n_without_depth:
        return
    raise InputError(
        f"{pipeline}: none of the {n_without_depth} frames had a depth pixel"
        f"{_range_text(max_depth, parameter)}, so nothing could be recognised. A whole sequence without "
        "depth is most likely a unit or scale mistake: depth in millimetres read as metres, or the "
        "wrong depth scale for the 16-bit depth images (1000 per metre for most RGB-D sensors, 5000 "
        "for TUM); check the depth images and their scale",
        source="frames",
    )


class DepthGate:
    """What the RGB-D recognisers share about frames without usable depth.

    :meth:`_usable_frames` filters a step's frames with :func:`frames_with_depth` and counts
    what it kept and left out; :meth:`check_depth_seen` raises after a sequence in which every
    frame was left out (:func:`check_depth_seen`).  A recogniser sets ``name``, calls
    :meth:`_reset_depth_counts` in its ``reset()``, and overrides :meth:`_depth_range` when it
    has a range (``max_depth`` in metres and the config ``parameter`` that sets it).
    """

    name: str
    n_frames_with_depth: int = 0
    """Frames integrated since the last reset (usable depth)."""
    n_frames_without_depth: int = 0
    """Frames left out since the last reset for having no usable depth."""

    def _depth_range(self) -> dict[str, Any]:
        """``max_depth`` (metres) and ``parameter`` for :func:`frames_with_depth`; none by default."""
        return {}

    def _reset_depth_counts(self) -> None:
        self.n_frames_with_depth = 0
        self.n_frames_without_depth = 0

    def _usable_frames(self, frames: Sequence[Frame], *, stride: int = 1) -> tuple[list[Frame], list[str]]:
        """:func:`frames_with_depth` of ``frames``, counted."""
        usable, notes = frames_with_depth(frames, pipeline=self.name, stride=stride, **self._depth_range())
        self.n_frames_with_depth += len(usable)
        self.n_frames_without_depth += len(frames) - len(usable)
        return usable, notes

    def check_depth_seen(self) -> None:
        """Raise InputError if every frame since the last reset was left out for no depth (call after a sequence)."""
        check_depth_seen(
            self.n_frames_with_depth, self.n_frames_without_depth, pipeline=self.name, **self._depth_range()
        )


def time_ordered(frames: Sequence[Frame], last_t: Mapping[str, float]) -> dict[str, float]:
    """Each observer's latest ``t`` after ``frames``, or an InputError if one goes back in time.

    A multi-view recogniser integrates views as a sequence: a frame older than one it already
    integrated would be taken for the newest view (and its scene for the current one).  Order is
    checked per observer (``Frame.observer``), because robots' clocks and frame rates differ:
    an observer's ``t`` (seconds) must never decrease, within ``frames`` and from ``last_t``
    (the latest ``t`` per observer so far).  ``last_t`` is not changed.
    """
    out = dict(last_t)
    for i, f in enumerate(frames):
        t = float(f.t)
        before = out.get(f.observer)
        if before is not None and t < before:
            raise InputError(
                f"frames[{i}] (frame {f.index} of observer {f.observer!r}) has t = {t:g} s, earlier than "
                f"t = {before:g} s of a frame of that observer already integrated; give each observer's "
                "frames in time order, and call reset() before a new sequence",
                source=f"frames[{i}].t",
            )
        out[f.observer] = t
    return out


def one_frame_per_observer(frames: Sequence[Frame]) -> None:
    """Raise an InputError if two of the frames of one step have the same ``Frame.observer``.

    A step holds each observer's frame of time t; a multi-view recogniser given one observer's
    view twice (the same frame, or two robots given one name) counts its evidence twice.
    """
    seen: dict[str, int] = {}
    for i, f in enumerate(frames):
        if f.observer in seen:
            raise InputError(
                f"observer {f.observer!r} has a second frame in one step (also frames"
                f"[{seen[f.observer]}]); its evidence would count twice: give one frame per "
                "observer per step (and each robot its own observer name)",
                source=f"frames[{i}]",
            )
        seen[f.observer] = i


def pose_source(frame: Frame) -> str:
    """Which camera pose the pipelines take of ``frame``: ``"odometry"`` (``T_odom_cam``, first
    if both are given), ``"ground truth"`` (``T_world_cam``) or ``"none"``."""
    if frame.T_odom_cam is not None:
        return "odometry"
    return "ground truth" if frame.T_world_cam is not None else "none"


def one_pose_source(frames: Sequence[Frame], before: str | None) -> str | None:
    """The :func:`pose_source` that ``frames`` share with the frames integrated ``before``
    (None: none yet), or an InputError naming the first frame that takes the other kind.

    Odometry and ground truth are two reference frames: a recogniser that keeps a world (a
    memory, tracks) in one and is given a pose in the other puts that view's evidence in the
    wrong place.  Frames without a pose are passed over (the pipelines that need one say so).
    """
    source = before
    for i, f in enumerate(frames):
        kind = pose_source(f)
        if kind == "none":
            continue
        if source is not None and kind != source:
            raise InputError(
                f"frames[{i}] (frame {f.index} of observer {f.observer!r} at t={f.t}) has its camera "
                f"pose from {kind}, the frames before it from {source}: two different "
                "reference frames. Give every frame the same kind of pose (T_odom_cam for all frames "
                "or for none), or reset() the recogniser between sequences",
                source="frames",
            )
        source = kind
    return source


@runtime_checkable
class Recognizer(Protocol):
    """A multi-view recogniser: fed all observers' frames of one time step, it returns its estimate.

    Implementations keep their memory between calls; :meth:`reset` forgets it.
    """

    def reset(self) -> None:
        """Forget everything seen so far."""
        ...

    def step(self, frames: Sequence[Frame]) -> SceneEstimate:
        """Integrate the frames of time t (one per observer) and return the estimate at t.

        The estimate holds what the frames together give (every pipeline: all observers'
        evidence), and its ``t`` is the latest frame's.  A frame list, not one Frame
        (:func:`step_frames`); frames are refused (:class:`~mvrec.errors.InputError`) before
        any of them changes the recogniser's state.
        """
        ...
