"""Dempster–Shafer mass functions with explicit ignorance (ignorance paper §3, eq. 1–6 and eq. 20).

Two representations:

* :class:`BinaryMass` — the frame {h, ¬h} of one hypothesis, the paper's working form: the
  masses ``m(h)`` (belief), ``m(h_n)`` (disbelief, mass of ¬h) and ``m(h_u)`` (ignorance, mass of
  the whole frame {h, ¬h}).  :func:`combine_binary` is the practical formula eq. 6,
  :func:`combine_binary_many` the same rule for many sources at once (closed form below),
  :meth:`BinaryMass.weighted` the weighted modification eq. 20 and :func:`combine_weighted`
  the weighted rule of combination (§4.3).
* :class:`MassFunction` — a general frame of up to :data:`MAX_SINGLETONS` singletons, focal sets
  as integer bit masks (bit i set = singleton i in the set), with Dempster's rule eq. 5
  (:func:`combine`), belief eq. 3, plausibility eq. 4 and ignorance ``pl − bel``.  Eq. 6 is eq.
  5 on the frame ("h", "not_h"): :meth:`BinaryMass.to_mass_function` maps one onto the other,
  and the tests check that both rules agree.

Conflict.  Every combination reports Dempster's conflict ``K = Σ_{b∩c=∅} m1(b) m2(c)`` (the
mass the normaliser of eq. 5 removes).  Total conflict, K = 1, leaves eq. 5 undefined; it is a
legal, degenerate outcome and is returned as a falsy :class:`mvrec.errors.Failed`, never as
NaN (DESIGN §6).

Many sources in closed form (binary frame).  With commonalities ``Q(h) = m(h) + m(h_u) =
pl(h)``, ``Q(¬h) = pl(¬h)`` and ``Q(Θ) = m(h_u)``, the unnormalised conjunctive combination of
n sources multiplies commonalities, so Dempster's rule for all n at once is::

    1 − K   = Π pl_k(h) + Π pl_k(¬h) − Π m_k(h_u)
    m(h)    = (Π pl_k(h) − Π m_k(h_u)) / (1 − K)
    m(h_n)  = (Π pl_k(¬h) − Π m_k(h_u)) / (1 − K)
    m(h_u)  = Π m_k(h_u) / (1 − K)

which equals folding eq. 6 over the sources in any order (Dempster's rule is commutative and
associative).  The scene-theory search uses the vectorised form
:func:`combine_binary_arrays`.

Written by hand: no maintained library fits.  ``pyds`` and ``evidencelib`` implement Dempster's
rule on general frames, but neither has the paper's binary-frame shortcut, the weighted rule
eq. 20, a reported conflict with a flagged total conflict, or a vectorised form fast enough for
the genetic search; they serve as test oracles only (``tests/fusion/test_dempster_shafer.py``).

References
----------
Ignorance paper (``papers/ignorance_dempster_shafer_scene_understanding``) §3 eq. 1–6, §4.3
eq. 20; G. Shafer, *A Mathematical Theory of Evidence*, 1976; DESIGN §4.4.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_finite
from mvrec._typing import FloatArray
from mvrec.errors import Failed, InputError

__all__ = [
    "MASS_TOLERANCE",
    "MAX_SINGLETONS",
    "TOTAL_CONFLICT_MARGIN",
    "BinaryCombination",
    "BinaryMass",
    "Combination",
    "MassFunction",
    "combine",
    "combine_binary",
    "combine_binary_arrays",
    "combine_binary_many",
    "combine_weighted",
]

MAX_SINGLETONS = 16
"""Largest frame :class:`MassFunction` accepts (2¹⁶ subsets; bit masks fit an int64)."""

MASS_TOLERANCE = 1e-9
"""Absolute tolerance on a mass below 0 or above 1 and on masses summing to 1 (rounding only)."""

_CATEGORICAL = 1.0 - 1e-12
"""A mass at or above this counts as exactly 1 (a categorical statement), after rounding."""

TOTAL_CONFLICT_MARGIN = 1e-12
"""Dempster's rule reports total conflict when ``1 − K`` is at most this (renormalising less is noise)."""


def _mass_value(value: float, name: str) -> float:
    v = check_finite(value, name)
    if v < -MASS_TOLERANCE or v > 1.0 + MASS_TOLERANCE:
        raise InputError(
            f"{name} must be a mass in [0, 1]; got {v}. Masses are non-negative and at most 1 (eq. 2)"
        )
    return min(max(v, 0.0), 1.0)


@dataclass(frozen=True, slots=True)
class BinaryMass:
    """A mass function on the binary frame {h, ¬h} (eq. 1–2, the triple of eq. 6).

    Attributes
    ----------
    h : float
        ``m(h)``, mass supporting the hypothesis (its belief).
    not_h : float
        ``m(h_n)``, mass denying it (its disbelief).
    ignorance : float
        ``m(h_u)``, mass on the whole frame {h, ¬h}: lack of evidence either way.

    The three are non-negative and sum to 1 (within :data:`MASS_TOLERANCE`; rounding below it is
    absorbed, anything larger raises :class:`InputError`).

    Examples
    --------
    >>> m = BinaryMass(0.6, 0.1, 0.3)
    >>> m.belief, round(m.plausibility, 12), m.uncertainty
    (0.6, 0.9, 0.3)
    >>> BinaryMass.from_support(0.5, 0.2).ignorance
    0.3
    """

    h: float
    not_h: float
    ignorance: float

    def __post_init__(self) -> None:
        h = _mass_value(self.h, "m(h)")
        n = _mass_value(self.not_h, "m(h_n)")
        u = _mass_value(self.ignorance, "m(h_u)")
        total = h + n + u
        if abs(total - 1.0) > 1e-6:
            raise InputError(
                f"m(h) + m(h_n) + m(h_u) must sum to 1 (eq. 2); got {h} + {n} + {u} = {total}. "
                "Use BinaryMass.from_support(h, not_h) to put the remainder on ignorance"
            )
        object.__setattr__(self, "h", h)
        object.__setattr__(self, "not_h", n)
        object.__setattr__(self, "ignorance", u)

    @classmethod
    def from_support(cls, h: float, not_h: float) -> BinaryMass:
        """The mass with belief ``h``, disbelief ``not_h`` and the rest, ``1 − h − not_h``, on ignorance.

        Raises
        ------
        InputError
            If ``h + not_h`` exceeds 1 (beyond rounding) or either is outside [0, 1].
        """
        hv = _mass_value(h, "m(h)")
        nv = _mass_value(not_h, "m(h_n)")
        if hv + nv > 1.0 + MASS_TOLERANCE:
            raise InputError(
                f"m(h) + m(h_n) must be at most 1; got {hv} + {nv} = {hv + nv}. "
                "Belief and disbelief share one unit of mass with ignorance"
            )
        return cls(hv, nv, max(1.0 - hv - nv, 0.0))

    @classmethod
    def vacuous(cls) -> BinaryMass:
        """Total ignorance, ``m(h_u) = 1``: the neutral element of Dempster's rule."""
        return cls(0.0, 0.0, 1.0)

    @property
    def belief(self) -> float:
        """``bel(h) = m(h)`` (eq. 3 on the binary frame)."""
        return self.h

    @property
    def disbelief(self) -> float:
        """``bel(¬h) = m(h_n)``."""
        return self.not_h

    @property
    def plausibility(self) -> float:
        """``pl(h) = m(h) + m(h_u) = 1 − m(h_n)`` (eq. 4)."""
        return self.h + self.ignorance

    @property
    def uncertainty(self) -> float:
        """``pl(h) − bel(h) = m(h_u)`` (§3)."""
        return self.ignorance

    @property
    def is_rejection(self) -> bool:
        """True if the mass categorically denies h, ``m(h_n) = 1`` (§4.4)."""
        return self.not_h >= _CATEGORICAL

    @property
    def is_vacuous(self) -> bool:
        """True if the mass carries no evidence, ``m(h_u) = 1``."""
        return self.ignorance >= _CATEGORICAL

    def as_tuple(self) -> tuple[float, float, float]:
        """``(m(h), m(h_n), m(h_u))``."""
        return (self.h, self.not_h, self.ignorance)

    def weighted(self, w: float) -> BinaryMass:
        """The weighted modification of eq. 20, applied before combination (§4.3).

        ``m_w(h) = w m(h) / (w m(h) + w m(h_n) + m(h_u))``, the same for ``m(h_n)``, and
        ``m_w(h_u) = 1 − m_w(h) − m_w(h_n)``.  ``w > 1`` moves mass from ignorance to evidence,
        ``w < 1`` from evidence to ignorance; ``w = 1`` leaves the mass unchanged, and a mass
        without ignorance is unchanged by any ``w > 0``.

        Parameters
        ----------
        w : float
            Weight, ≥ 0 (the paper's positive weight for found parts, negative weight for absent
            parts: both are non-negative numbers).  ``w = 0`` discards the source: the result is
            vacuous (mvrec's reading; the formula's limit depends on how w reaches 0).

        Raises
        ------
        InputError
            If ``w`` is negative or not finite.
        """
        wv = check_finite(w, "w")
        if wv < 0:
            raise InputError(f"the weight w of eq. 20 must be ≥ 0; got {wv}")
        if wv == 0.0:
            return BinaryMass.vacuous()
        denom = wv * self.h + wv * self.not_h + self.ignorance  # eq. 20, > 0 since the masses sum to 1
        mh = wv * self.h / denom
        mn = wv * self.not_h / denom
        return BinaryMass(mh, mn, max(1.0 - mh - mn, 0.0))

    def scaled(self, factor: float) -> BinaryMass:
        """``m(h)`` and ``m(h_n)`` multiplied by ``factor`` in [0, 1], the rest to ignorance.

        This is the scene stage's scaling (§4.4, factor 0.1) and Shafer's discounting by a
        source reliability ``factor``; it does not check for a categorical rejection (the scene
        stage does, :mod:`mvrec.fusion.scene_theory`).
        """
        f = check_finite(factor, "factor")
        if not 0.0 <= f <= 1.0:
            raise InputError(f"factor must lie in [0, 1]; got {f}")
        return BinaryMass.from_support(self.h * f, self.not_h * f)

    def to_mass_function(self) -> MassFunction:
        """This mass on the general frame ``("h", "not_h")``: {h} = 0b01, {¬h} = 0b10, Θ = 0b11."""
        return MassFunction(("h", "not_h"), {0b01: self.h, 0b10: self.not_h, 0b11: self.ignorance})


@dataclass(frozen=True, slots=True)
class BinaryCombination:
    """The result of Dempster's rule on the binary frame.

    Attributes
    ----------
    mass : BinaryMass
        The combined, normalised mass (eq. 6).
    conflict : float
        Dempster's conflict K in [0, 1): the mass the normaliser removed.  For many sources it is
        the total conflict of the n-fold combination, ``1 − Π_k (1 − K_k)``.
    """

    mass: BinaryMass
    conflict: float


def combine_binary(m1: BinaryMass, m2: BinaryMass) -> BinaryCombination | Failed:
    """Dempster's rule for two sources on the binary frame, the practical formula eq. 6.

    Parameters
    ----------
    m1, m2 : BinaryMass

    Returns
    -------
    BinaryCombination, or Failed
        ``Failed`` on total conflict, ``K = m1(h) m2(h_n) + m1(h_n) m2(h) = 1`` (one source
        is certain of h, the other certain of ¬h).

    Examples
    --------
    >>> r = combine_binary(BinaryMass(0.6, 0.2, 0.2), BinaryMass(0.5, 0.0, 0.5))
    >>> round(r.mass.h, 4), round(r.mass.not_h, 4), round(r.conflict, 4)
    (0.7778, 0.1111, 0.1)
    """
    if not isinstance(m1, BinaryMass) or not isinstance(m2, BinaryMass):
        raise InputError(
            f"combine_binary takes two BinaryMass values; got {type(m1).__name__}, {type(m2).__name__}"
        )
    k = m1.h * m2.not_h + m1.not_h * m2.h  # conflict K; the denominator of eq. 6 is 1 − K
    num_h = m1.h * m2.h + m1.h * m2.ignorance + m1.ignorance * m2.h  # eq. 6, first numerator
    num_n = m1.not_h * m2.not_h + m1.not_h * m2.ignorance + m1.ignorance * m2.not_h  # second
    num_u = m1.ignorance * m2.ignorance
    # 1 − K as the sum of the non-conflicting products: equal in exact arithmetic, and free of
    # the cancellation of 1 − K near total conflict.
    norm = num_h + num_n + num_u
    if norm <= TOTAL_CONFLICT_MARGIN:
        return Failed(
            f"total conflict (K = {k:.6g}): one source has m(h) = 1, the other m(h_n) = 1; "
            "Dempster's rule is undefined"
        )
    h, n = min(num_h / norm, 1.0), min(num_n / norm, 1.0)  # eq. 6, first and second lines
    return BinaryCombination(BinaryMass(h, n, max(1.0 - h - n, 0.0)), k)  # eq. 6, third line


def combine_binary_arrays(
    h: ArrayLike,
    not_h: ArrayLike,
    *,
    ignorance: ArrayLike | None = None,
    axis: int = -1,
    where: ArrayLike | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Dempster's rule over many binary masses at once, vectorised (closed form of the module docstring).

    Parameters
    ----------
    h, not_h : array-like, same shape
        ``m(h)`` and ``m(h_n)`` of the sources.  Not validated beyond shape (this is the inner
        loop of the scene-theory search; validate at the boundary).
    ignorance : array-like, optional
        ``m(h_u)``; default ``1 − h − not_h``.  Pass the stored value when masses are nearly
        categorical: ``pl(h) = m(h) + m(h_u)`` then avoids the cancellation of ``1 − m(h_n)``.
    axis : int, default -1
        The axis along which the sources lie (it is reduced).
    where : array-like of bool, optional
        Which sources take part (others count as vacuous); default all.

    Returns
    -------
    h, not_h, ignorance, conflict : ndarray
        The combined masses and Dempster's conflict K, with ``axis`` removed.  Where K = 1
        (total conflict, ``1 − K ≤`` :data:`TOTAL_CONFLICT_MARGIN`) the masses are 0, 0, 0 and
        the conflict exactly 1 — treat those entries as failed; nothing is NaN.
    """
    hh = np.asarray(h, dtype=np.float64)
    nn = np.asarray(not_h, dtype=np.float64)
    if hh.shape != nn.shape:
        raise InputError(f"h and not_h must have the same shape; got {hh.shape} and {nn.shape}")
    if ignorance is None:
        uu = np.clip(1.0 - hh - nn, 0.0, 1.0)
    else:
        uu = np.asarray(ignorance, dtype=np.float64)
        if uu.shape != hh.shape:
            raise InputError(f"ignorance must have the shape of h, {hh.shape}; got {uu.shape}")
    pl_h, pl_n = hh + uu, nn + uu
    if where is not None:
        w = np.broadcast_to(np.asarray(where, dtype=bool), hh.shape)
        pl_h, pl_n, uu = np.where(w, pl_h, 1.0), np.where(w, pl_n, 1.0), np.where(w, uu, 1.0)
    q_h = np.prod(pl_h, axis=axis)  # Π Q_k(h)
    q_n = np.prod(pl_n, axis=axis)  # Π Q_k(¬h)
    q_u = np.prod(uu, axis=axis)  # Π Q_k(Θ)
    norm = q_h + q_n - q_u  # 1 − K
    ok = norm > TOTAL_CONFLICT_MARGIN
    safe = np.where(ok, norm, 1.0)
    out_h = np.where(ok, np.clip((q_h - q_u) / safe, 0.0, 1.0), 0.0)
    out_n = np.where(ok, np.clip((q_n - q_u) / safe, 0.0, 1.0), 0.0)
    out_u = np.where(ok, np.clip(1.0 - out_h - out_n, 0.0, 1.0), 0.0)
    conflict = np.where(ok, np.clip(1.0 - norm, 0.0, 1.0), 1.0)
    return out_h, out_n, out_u, conflict


def combine_binary_many(masses: Iterable[BinaryMass]) -> BinaryCombination | Failed:
    """Dempster's rule over any number of binary sources (eq. 6 folded; closed form).

    An empty sequence gives the vacuous mass with K = 0.

    Returns
    -------
    BinaryCombination, or Failed
        ``Failed`` on total conflict.
    """
    ms = list(masses)
    for i, m in enumerate(ms):
        if not isinstance(m, BinaryMass):
            raise InputError(f"masses[{i}] must be a BinaryMass; got {type(m).__name__}")
    if not ms:
        return BinaryCombination(BinaryMass.vacuous(), 0.0)
    h, n, u, k = combine_binary_arrays(
        [m.h for m in ms], [m.not_h for m in ms], ignorance=[m.ignorance for m in ms]
    )
    if float(k) >= 1.0:
        return Failed(f"total conflict (K = 1) among {len(ms)} sources: some are certain of h, others of ¬h")
    return BinaryCombination(BinaryMass(float(h), float(n), float(u)), float(k))


def combine_weighted(masses: Sequence[BinaryMass], weights: Sequence[float]) -> BinaryCombination | Failed:
    """The weighted modification of Dempster's rule (§4.3): each mass reweighted by eq. 20, then eq. 6.

    Parameters
    ----------
    masses : sequence of BinaryMass
    weights : sequence of float, same length
        One weight ≥ 0 per source (the positive or the negative part weight).

    Returns
    -------
    BinaryCombination, or Failed
        ``Failed`` on total conflict.

    Examples
    --------
    >>> r = combine_weighted([BinaryMass(0.4, 0.0, 0.6), BinaryMass(0.0, 0.5, 0.5)], [2.0, 1.0])
    >>> round(r.mass.h, 4), round(r.mass.not_h, 4)
    (0.4, 0.3)
    """
    ms = list(masses)
    if isinstance(weights, str | bytes) or not isinstance(weights, Iterable):
        raise InputError(
            f"weights must be a sequence with one weight per mass ({len(ms)}); got {weights!r}. "
            "For one weight for all, pass [w] * len(masses)"
        )
    ws = [check_finite(w, f"weights[{i}]") for i, w in enumerate(weights)]
    if len(ms) != len(ws):
        raise InputError(f"weights must have one entry per mass ({len(ms)}); got {len(ws)}")
    for i, m in enumerate(ms):
        if not isinstance(m, BinaryMass):
            raise InputError(f"masses[{i}] must be a BinaryMass; got {type(m).__name__}")
    return combine_binary_many([m.weighted(w) for m, w in zip(ms, ws, strict=True)])  # eq. 20, eq. 6


def _frame_names(frame: Sequence[str]) -> tuple[str, ...]:
    if isinstance(frame, str) or not isinstance(frame, Iterable):
        raise InputError(
            f"frame must be a sequence of singleton names, e.g. ('a', 'b'); got {frame!r}. "
            "A bare string is not split into letters: write (name,) for a one-singleton frame"
        )
    names = tuple(frame)
    if not 1 <= len(names) <= MAX_SINGLETONS:
        raise InputError(
            f"frame must list 1..{MAX_SINGLETONS} singleton names; got {len(names)}. "
            "Larger frames need another representation than bit masks"
        )
    for s in names:
        if not isinstance(s, str) or not s:
            raise InputError(f"frame entries must be non-empty strings; got {s!r}")
    if len(set(names)) != len(names):
        raise InputError(f"frame singleton names must be unique; got {list(names)}")
    return names


@dataclass(frozen=True, slots=True)
class MassFunction:
    """A mass function on a general frame of discernment, focal sets as bit masks (eq. 1–2).

    Attributes
    ----------
    frame : tuple of str
        Names of the singletons (mutually exclusive hypotheses), at most :data:`MAX_SINGLETONS`.
        Singleton i is bit ``1 << i``; the whole frame Θ is ``(1 << n) − 1``.
    masses : mapping of int to float
        Focal set (bit mask) → mass.  Masses are non-negative and sum to 1; the empty set (0)
        carries none (eq. 2).  Zero entries are dropped.

    Raises
    ------
    InputError
        On a negative mass, masses not summing to 1, mass on the empty set, or a focal set with
        bits outside the frame (an unknown focal set).

    Examples
    --------
    >>> m = MassFunction.from_sets(("a", "b", "c"), {("a",): 0.5, ("a", "b"): 0.3, ("a", "b", "c"): 0.2})
    >>> m.belief(("a", "b")), m.plausibility(("b",)), round(m.ignorance(("a",)), 12)
    (0.8, 0.5, 0.5)
    """

    frame: tuple[str, ...]
    masses: Mapping[int, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = _frame_names(self.frame)
        full = (1 << len(names)) - 1
        if not isinstance(self.masses, Mapping):
            raise InputError(
                f"masses must be a mapping of focal set (int bit mask) to mass; got "
                f"{type(self.masses).__name__}. For a vector indexed by bit mask (length "
                f"{full + 1}, entry 0 the empty set) pass dict(enumerate(vector)); for name tuples "
                "use MassFunction.from_sets"
            )
        clean: dict[int, float] = {}
        total = 0.0
        for key, value in dict(self.masses).items():
            if isinstance(key, bool) or not isinstance(key, int | np.integer):
                raise InputError(
                    f"focal sets are int bit masks over the frame {list(names)}; got {key!r}. "
                    "Use MassFunction.from_sets to give them as name tuples"
                )
            mask = int(key)
            v = check_finite(value, f"m({self._label(mask, names)})")
            if v < -MASS_TOLERANCE:
                raise InputError(
                    f"mass of focal set {self._label(mask, names)} must be non-negative (eq. 2); got {v}"
                )
            if mask <= 0 or mask > full:
                if v <= MASS_TOLERANCE and mask == 0:
                    continue
                raise InputError(
                    f"unknown focal set {mask:#b}: focal sets must be non-empty subsets of the frame "
                    f"{list(names)} (bit masks 1..{full:#b}); the empty set carries no mass (eq. 2)"
                )
            total += v
            if v > 0.0:
                clean[mask] = clean.get(mask, 0.0) + v
        if abs(total - 1.0) > 1e-6:
            raise InputError(
                f"masses must sum to 1 (eq. 2); got {total:.9g} over {len(clean)} focal sets. "
                "Put the remainder on the whole frame (ignorance) if that is what it means"
            )
        object.__setattr__(self, "frame", names)
        object.__setattr__(self, "masses", dict(sorted(clean.items())))

    @staticmethod
    def _label(mask: int, names: Sequence[str]) -> str:
        if mask <= 0 or mask >= 1 << len(names):
            return f"{mask:#b}"
        return "{" + ", ".join(n for i, n in enumerate(names) if mask >> i & 1) + "}"

    @classmethod
    def from_sets(cls, frame: Sequence[str], masses: Mapping[Iterable[str] | str, float]) -> MassFunction:
        """Build from focal sets given as names: ``{("a", "b"): 0.3, "c": 0.7}`` (a bare string is a singleton)."""
        names = _frame_names(frame)
        if not isinstance(masses, Mapping):
            raise InputError(
                f"masses must be a mapping of focal set (names) to mass, e.g. {{('a', 'b'): 0.3, 'c': 0.7}}; "
                f"got {type(masses).__name__}"
            )
        out: dict[int, float] = {}
        for key, value in masses.items():
            if not isinstance(key, str | Iterable):
                raise InputError(
                    f"focal sets of from_sets are names (a name or a tuple of names); got {key!r}. "
                    "Give bit masks to MassFunction(frame, masses) instead"
                )
            mask = _mask_of(names, key)
            v = check_finite(value, f"m({MassFunction._label(mask, names)})")
            out[mask] = out.get(mask, 0.0) + v
        return cls(names, out)

    @classmethod
    def vacuous(cls, frame: Sequence[str]) -> MassFunction:
        """Total ignorance: all mass on the whole frame Θ."""
        names = _frame_names(frame)
        return cls(names, {(1 << len(names)) - 1: 1.0})

    @property
    def full(self) -> int:
        """Bit mask of the whole frame Θ."""
        return (1 << len(self.frame)) - 1

    def mask(self, subset: Iterable[str] | str | int) -> int:
        """The bit mask of ``subset`` (names, one name, or a mask, checked against the frame)."""
        if isinstance(subset, int | np.integer) and not isinstance(subset, bool):
            m = int(subset)
            if m <= 0 or m > self.full:
                raise InputError(
                    f"unknown set {m:#b}: must be a non-empty subset of the frame {list(self.frame)} "
                    f"(bit masks 1..{self.full:#b})"
                )
            return m
        if isinstance(subset, bool):
            raise InputError(f"a set is names or an int bit mask; got {subset!r}")
        return _mask_of(self.frame, subset)

    def mass(self, subset: Iterable[str] | str | int) -> float:
        """``m(A)``."""
        return float(self.masses.get(self.mask(subset), 0.0))

    def belief(self, subset: Iterable[str] | str | int) -> float:
        """``bel(A) = Σ_{B ⊆ A, B ≠ ∅} m(B)`` (eq. 3)."""
        a = self.mask(subset)
        return float(sum(v for b, v in self.masses.items() if b & ~a == 0))

    def plausibility(self, subset: Iterable[str] | str | int) -> float:
        """``pl(A) = Σ_{B ∩ A ≠ ∅} m(B)`` (eq. 4)."""
        a = self.mask(subset)
        return float(sum(v for b, v in self.masses.items() if b & a))

    def ignorance(self, subset: Iterable[str] | str | int) -> float:
        """``pl(A) − bel(A)``, the uncertainty about A (§3)."""
        return self.plausibility(subset) - self.belief(subset)

    def focal_sets(self) -> tuple[tuple[str, ...], ...]:
        """The focal sets as name tuples, in bit-mask order."""
        return tuple(tuple(n for i, n in enumerate(self.frame) if m >> i & 1) for m in self.masses)


def _mask_of(names: Sequence[str], subset: Iterable[str] | str) -> int:
    items = [subset] if isinstance(subset, str) else list(subset)
    index = {n: i for i, n in enumerate(names)}
    mask = 0
    for s in items:
        if s not in index:
            raise InputError(f"unknown singleton {s!r}: the frame is {list(names)}")
        mask |= 1 << index[s]
    if mask == 0:
        raise InputError("a focal set must not be empty (eq. 2: the empty set carries no mass)")
    return mask


@dataclass(frozen=True, slots=True)
class Combination:
    """The result of Dempster's rule on a general frame.

    Attributes
    ----------
    mass : MassFunction
        The combined, normalised mass (eq. 5).
    conflict : float
        Dempster's conflict ``K = Σ_{b∩c=∅} m1(b) m2(c)`` in [0, 1).
    """

    mass: MassFunction
    conflict: float


def combine(m1: MassFunction, m2: MassFunction) -> Combination | Failed:
    """Dempster's rule of combination for two sources on the same frame (eq. 5).

    ``m12(a) = Σ_{b∩c=a} m1(b) m2(c) / (1 − K)``, ``K = Σ_{b∩c=∅} m1(b) m2(c)``.  Vectorised
    over all pairs of focal sets (numpy outer bitwise and, then a bincount over the masks).

    Returns
    -------
    Combination, or Failed
        ``Failed`` on total conflict (K = 1: every pair of focal sets is disjoint).

    Raises
    ------
    InputError
        If the frames differ.

    Examples
    --------
    >>> f = ("a", "b")
    >>> r = combine(MassFunction.from_sets(f, {"a": 0.6, f: 0.4}), MassFunction.from_sets(f, {"b": 0.5, f: 0.5}))
    >>> round(r.conflict, 3), round(r.mass.mass("a"), 4)
    (0.3, 0.4286)
    """
    if not isinstance(m1, MassFunction) or not isinstance(m2, MassFunction):
        raise InputError(
            f"combine takes two MassFunction values; got {type(m1).__name__}, {type(m2).__name__}"
        )
    if m1.frame != m2.frame:
        raise InputError(
            f"both mass functions must be on the same frame; got {list(m1.frame)} and {list(m2.frame)}"
        )
    a_mask = np.fromiter(m1.masses.keys(), dtype=np.int64)
    a_val = np.fromiter(m1.masses.values(), dtype=np.float64)
    b_mask = np.fromiter(m2.masses.keys(), dtype=np.int64)
    b_val = np.fromiter(m2.masses.values(), dtype=np.float64)
    inter = np.bitwise_and.outer(a_mask, b_mask).ravel()  # b ∩ c
    prod = np.multiply.outer(a_val, b_val).ravel()  # m1(b) m2(c)
    joint = np.bincount(inter, weights=prod, minlength=m1.full + 1)
    k = float(joint[0])  # Σ_{b∩c=∅}, the conflict
    norm = float(joint[1:].sum())  # 1 − K without cancellation
    if norm <= TOTAL_CONFLICT_MARGIN:
        return Failed(f"total conflict (K = {k:.6g}): every pair of focal sets is disjoint")
    nz = np.flatnonzero(joint[1:] > 0) + 1
    out = {int(m): float(joint[m] / norm) for m in nz}  # eq. 5
    s = sum(out.values())
    out = {m: v / s for m, v in out.items()}  # rounding only
    return Combination(MassFunction(m1.frame, out), k)
