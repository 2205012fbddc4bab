"""The protocol every pipeline implements (DESIGN §1)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

from mvrec.data.estimate import SceneEstimate
from mvrec.data.frame import Frame
from mvrec.errors import InputError

__all__ = ["Recognizer", "step_frames"]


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
