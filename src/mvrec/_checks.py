"""Validation helpers for the public boundary (STYLE §5).

Each ``check_*`` coerces its argument and raises :class:`mvrec.errors.InputError` naming the
argument, the expected shape or range, and what arrived.  Never ``assert``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from mvrec.errors import InputError

_T = TypeVar("_T")

__all__ = [
    "check_array",
    "check_finite",
    "check_image",
    "check_positive",
    "check_probabilities",
    "check_transform",
    "det3",
    "json_object",
    "readonly",
]


def _shape_text(shape: Sequence[int | None]) -> str:
    return "(" + ", ".join("n" if s is None or s < 0 else str(s) for s in shape) + ")"


def check_array(
    value: ArrayLike,
    name: str,
    *,
    shape: Sequence[int | None] | None = None,
    dtype: DTypeLike = np.float64,
    finite: bool = False,
    source: str | None = None,
) -> NDArray[Any]:
    """Coerce ``value`` to an array of ``dtype`` and check its shape.

    Parameters
    ----------
    value : array-like
        What the caller passed.
    name : str
        The argument's name, used in the message.
    shape : sequence of int or None, optional
        Expected shape; ``None`` or a negative entry matches any length on that axis.
    dtype : dtype, default float64
        Target dtype.
    finite : bool, default False
        Also require every value to be finite (no NaN or inf).
    source : str, optional
        File path the value came from, for the message.

    Raises
    ------
    InputError
        If the value cannot be converted, or has the wrong shape or non-finite values.
    """
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"{name} must be convertible to a {np.dtype(dtype).name} array; got {type(value).__name__} ({exc})",
            source=source,
        ) from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            s is None or s < 0 or s == d for s, d in zip(shape, arr.shape, strict=True)
        )
        if not ok:
            raise InputError(f"{name} must have shape {_shape_text(shape)}; got {arr.shape}", source=source)
    if finite and arr.size and not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise InputError(f"{name} must be finite; {bad} of {arr.size} values are NaN or inf", source=source)
    return arr


def _refuse_non_number(value: object, name: str, source: str | None) -> None:
    """Raise for text or a truth value given where a number belongs (:func:`check_finite`)."""
    kind = np.asarray(value).dtype.kind
    if isinstance(value, np.ndarray) and kind in "iuf":
        return  # a 0-d numeric array: float() takes it, or says why not
    what = type(value).__name__ + (f" of {value.dtype}" if isinstance(value, np.ndarray) else "")
    if kind == "b":
        fix = "a truth value is not a number; pass 1.0 or 0.0 if that is what is meant"
    else:
        fix = "pass the number itself, not its text (convert text with float() where it is read)"
    raise InputError(f"{name} must be a number; got {value!r} (a {what}): {fix}", source=source)


def check_finite(value: float, name: str, *, source: str | None = None) -> float:
    """Return ``value`` as a float, raising if it is not a number, or is NaN or infinite.

    A number is an int, a float, a NumPy integer or floating scalar (or a 0-d array of one),
    or any other object ``float()`` takes that is not text or a truth value.  Strings and bytes
    are refused although ``float("0.02")`` would parse them: a config field given ``"0.02"``
    kept the string.  So are ``True`` and ``False`` (as :func:`is_count` refuses them for
    counts): ``True`` read as 1.0 is a mistake, not a number.  A reader of text values converts
    them itself, naming the file and field.
    """
    if isinstance(value, str | bytes | bytearray | bool | np.bool_ | np.ndarray):
        _refuse_non_number(value, name, source)
    try:
        v = float(value)
    except OverflowError:  # an int (or Fraction) beyond float's range, e.g. 10**400
        raise InputError(
            f"{name} must be finite; got {'an integer' if isinstance(value, int) else 'a number'} "
            "beyond a float's range (±1.8e308)",
            source=source,
        ) from None
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number; got {value!r}", source=source) from None
    if not np.isfinite(v):
        raise InputError(f"{name} must be finite; got {v}", source=source)
    return v


def check_positive(value: float, name: str, *, strict: bool = True, source: str | None = None) -> float:
    """Return ``value`` as a finite float > 0 (or ≥ 0 with ``strict=False``); a number as
    :func:`check_finite` takes it (not text, not a truth value)."""
    v = check_finite(value, name, source=source)
    if (strict and v <= 0) or (not strict and v < 0):
        want = "> 0" if strict else ">= 0"
        raise InputError(f"{name} must be {want}; got {v}", source=source)
    return v


def is_count(value: object, minimum: float = -math.inf) -> bool:
    """Whether ``value`` is a whole number ≥ ``minimum``; never raises.

    ``3``, ``3.0`` and ``np.int64(3)`` are; ``True``, ``"3"``, ``None``, NaN and ``2.5`` are not.
    Unlike ``int(value) != value`` it never raises, so a config field of the wrong type reaches
    the caller's own ConfigError or InputError instead of Python's TypeError or ValueError.
    """
    if isinstance(value, bool):
        return False
    if isinstance(value, int | np.integer):
        return bool(value >= minimum)
    if not isinstance(value, float | np.floating):
        return False
    return bool(math.isfinite(value) and value.is_integer() and value >= minimum)


def check_items(value: object, name: str, kind: type[_T], *, holder: str = "list") -> tuple[_T, ...]:
    """``value`` as a tuple of ``kind``, or an InputError naming ``name`` and what came instead:
    one item not in a ``holder`` ("list" or "tuple", the fix the message names), or a string
    (``tuple`` would split it into its letters)."""
    what = kind.__name__
    if isinstance(value, kind | str | bytes) or not isinstance(value, Iterable):
        if isinstance(value, str):
            got = f"{value!r}: pass [{value!r}]"
        elif isinstance(value, bytes):
            got = repr(value)
        elif isinstance(value, kind):
            got = f"one {what}: put it in a {holder}"
        else:
            got = type(value).__name__
        raise InputError(f"{name} must be a tuple or list of {what}; got {got}", source=name)
    items = tuple(value)
    article = "an" if what[0] in "AEIOU" else "a"
    for i, x in enumerate(items):
        if not isinstance(x, kind):
            raise InputError(f"{name}[{i}] must be {article} {what}; got {type(x).__name__}", source=name)
    return items


def json_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``object_pairs_hook`` for :func:`json.loads` that refuses a key given twice in one object.

    ``json.loads`` keeps the last of two equal keys and drops the first without a word, so a
    config file that sets ``"pixel_stride"`` twice, or a BOP file with an image listed twice,
    would lose one of them silently.  Raises InputError naming the key; the caller adds the file.
    """
    d: dict[str, Any] = {}
    for key, value in pairs:
        if key in d:
            raise InputError(
                f"the JSON object holds the key {key!r} twice; a JSON reader keeps only the last "
                f"value and drops the first without a word: remove one of them"
            )
        d[key] = value
    return d


def check_seed(seed: Any) -> int:
    """Return ``seed`` as an int ≥ 0 (an int or NumPy integer, not a bool or a float: a seed of
    1.5 cut to 1 would give another seed's scenes, silently); InputError otherwise."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed must be an integer ≥ 0; got {seed!r}", source="seed")
    return int(seed)


def check_count(value: Any, name: str, *, minimum: int = 0, source: str | None = None) -> int:
    """Return ``value`` as an int ≥ ``minimum``: a whole number (2.0 passes, 2.5 and True do not)."""
    if not is_count(value, minimum):
        raise InputError(f"{name} must be an integer ≥ {minimum}; got {value!r}", source=source)
    return int(value)


_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def det3(m: Sequence[Sequence[float]]) -> float:
    """Determinant of a 3×3 matrix given as nested Python floats (``R.tolist()``), by Sarrus' rule.

    For the hot paths that test one small matrix at a time (pose checks, Kabsch's reflection
    test), where ``np.linalg.det`` costs more than the arithmetic.
    """
    (a, b, c), (d, e, f), (g, h, i) = m
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def check_transform(
    value: ArrayLike, name: str, *, tol: float = 1e-6, source: str | None = None
) -> NDArray[np.float64]:
    """Check a 4×4 rigid transform: finite, orthonormal rotation with det +1, last row 0 0 0 1.

    Parameters
    ----------
    tol : float, default 1e-6
        Tolerance on ``R Rᵀ = I`` and ``det R = 1``; the last row must match ``[0, 0, 0, 1]``
        within ``tol + 1e-5 · |entry|`` (NumPy's ``allclose`` rule with ``atol=tol``).

    Notes
    -----
    Hypothesis generation checks over a hundred poses per frame, so the tests run on Python
    floats (the determinant by the rule of Sarrus) instead of ``np.allclose`` and
    ``np.linalg.det``: 98 → 18 µs per call on this project's 2-core VM, with the same
    accept/reject rule.
    """
    T = check_array(value, name, shape=(4, 4), finite=True, source=source)
    *rows, last = T.tolist()
    if not (
        abs(last[0]) <= tol
        and abs(last[1]) <= tol
        and abs(last[2]) <= tol
        and abs(last[3] - 1.0) <= tol + 1e-5
    ):
        raise InputError(f"{name} must have last row [0, 0, 0, 1]; got {last}", source=source)
    R = T[:3, :3]
    err = float(np.abs(R @ R.T - _EYE3).max())
    det = det3([r[:3] for r in rows])
    if err > tol or abs(det - 1.0) > tol:
        raise InputError(
            f"{name} rotation part must be orthonormal with det +1 (tolerance {tol}); "
            f"max |R Rᵀ − I| = {err:.3g}, det = {det:.6f}. "
            "Re-orthonormalise it (e.g. scipy Rotation.from_matrix) before passing it.",
            source=source,
        )
    return T


def check_image(
    value: ArrayLike,
    name: str,
    *,
    channels: int | None,
    dtype: DTypeLike,
    size: tuple[int, int] | None = None,
    source: str | None = None,
) -> NDArray[Any]:
    """Check an image array: (H, W) if ``channels`` is None, else (H, W, channels).

    ``size`` is (height, width) when given.
    """
    arr = np.asarray(value)
    want_ndim = 2 if channels is None else 3
    if arr.ndim != want_ndim or (channels is not None and arr.shape[2] != channels):
        want = "(H, W)" if channels is None else f"(H, W, {channels})"
        raise InputError(f"{name} must have shape {want}; got {arr.shape}", source=source)
    if arr.dtype != np.dtype(dtype):
        raise InputError(f"{name} must have dtype {np.dtype(dtype).name}; got {arr.dtype}", source=source)
    if size is not None and arr.shape[:2] != tuple(size):
        raise InputError(
            f"{name} must be {size[1]}×{size[0]} (width×height) to match the camera; "
            f"got {arr.shape[1]}×{arr.shape[0]}",
            source=source,
        )
    return arr


def check_probabilities(
    value: ArrayLike, name: str, *, axis: int | None = -1, atol: float = 1e-6
) -> NDArray[np.float64]:
    """Check non-negative finite probabilities that sum to 1 along ``axis`` (all if None)."""
    p = check_array(value, name, finite=True)
    if np.any(p < 0):
        raise InputError(f"{name} must be non-negative; min is {p.min():.3g}")
    s = p.sum(axis=axis)
    if not np.allclose(s, 1.0, atol=atol):
        raise InputError(
            f"{name} must sum to 1 along axis {axis}; sums range {np.min(s):.6g}..{np.max(s):.6g}"
        )
    return p


def readonly(arr: NDArray[Any]) -> NDArray[Any]:
    """Return a read-only view of ``arr``'s data, copying unless it is read-only already.

    The caller's array stays writable; the frozen dataclass holds its own copy.
    """
    if not arr.flags.writeable:
        return arr
    out = arr.copy()
    out.setflags(write=False)
    return out


def as_rng(rng: Any, name: str = "rng") -> np.random.Generator:
    """``np.random.default_rng(rng)``, or an InputError naming ``name`` for what it cannot seed from.

    Accepted: None (fresh entropy), an integer ≥ 0 or a sequence of them, a SeedSequence, a
    BitGenerator or a Generator (used as it is, not copied).
    """
    try:
        return np.random.default_rng(rng)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"{name} must be a seed (an integer ≥ 0), a numpy Generator or SeedSequence, or None; "
            f"got {rng!r} ({exc})",
            source=name,
        ) from None


def replayable_seed(rng: Any) -> Any:
    """What a recogniser keeps of its ``rng`` so that every ``reset()`` replays the same run.

    An int, a SeedSequence or None is kept as it is (``np.random.default_rng`` of it starts the
    same stream each time).  A Generator is copied at its current state, and ``reset()`` draws
    from a fresh copy of that (:func:`fresh_rng`); the caller's own generator is not advanced.
    """
    import copy

    return copy.deepcopy(rng) if isinstance(rng, np.random.Generator) else rng


def fresh_rng(seed: Any) -> np.random.Generator:
    """A generator at the start of the stream that :func:`replayable_seed` kept."""
    import copy

    return as_rng(copy.deepcopy(seed) if isinstance(seed, np.random.Generator) else seed)
