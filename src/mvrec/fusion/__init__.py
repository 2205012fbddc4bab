"""Fusion: belief nets, HMMs, Dempster–Shafer, correspondence memory — pure maths, no I/O."""

from mvrec.fusion.belief_net import (
    BeliefState,
    aspect_transition_matrix,
    initial_belief,
    map_aspects,
    relative_aspect_shift,
    update_belief,
)

__all__ = [
    "BeliefState",
    "aspect_transition_matrix",
    "initial_belief",
    "map_aspects",
    "relative_aspect_shift",
    "update_belief",
]
