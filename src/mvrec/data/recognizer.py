"""The protocol every pipeline implements (DESIGN §1)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from mvrec.data.estimate import SceneEstimate
from mvrec.data.frame import Frame

__all__ = ["Recognizer"]


@runtime_checkable
class Recognizer(Protocol):
    """A multi-view recogniser: fed all observers' frames of one time step, it returns its estimate.

    Implementations keep their memory between calls; :meth:`reset` forgets it.
    """

    def reset(self) -> None:
        """Forget everything seen so far."""
        ...

    def step(self, frames: Sequence[Frame]) -> SceneEstimate:
        """Integrate the frames of time t (one per observer) and return the estimate at t."""
        ...
