"""The whole-number test shared by the perception configs' ``__post_init__`` checks."""

from __future__ import annotations

import numpy as np


def is_count(value: object, minimum: int) -> bool:
    """Whether ``value`` is a whole number ≥ ``minimum``.

    ``3``, ``3.0`` and ``np.int64(3)`` are; ``True``, ``"3"``, ``None``, NaN and ``2.5`` are not.
    Unlike ``int(value) != value`` it never raises, so a config field of the wrong type reaches
    the caller's ConfigError instead of Python's TypeError or ValueError.
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer | float | np.floating):
        return False
    return bool(np.isfinite(value) and int(value) == value and value >= minimum)
