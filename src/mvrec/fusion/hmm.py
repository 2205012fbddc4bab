"""HMM over (object, view) states with odometry-driven transitions; online Viterbi (odometry HMM paper, §II-F).

Hidden states are the views of the objects in the database: state ``s`` is view ``view_of[s]``
(azimuth ``angle_of[s]``, radians, the direction from the object to the camera in the object's
frame) of object ``object_of[s]``.  Between two observations the robot moves around the
tracked object by ``δ = atan2(d1) − atan2(d0)`` with ``d0 = p0 − p_obj``, ``d1 = p1 − p_obj``
the robot positions relative to the object before and after the motion (eq. 1,
:func:`odometry_delta`).  The object does not move, so in its own frame the camera's azimuth
changes by δ too, and the transition weight from view i to view j of the same object is
highest when their angular separation ``θ_j − θ_i`` equals δ.  The kernel is a von Mises
density on the mismatch::

    a_ij ∝ exp(κ · cos(θ_j − θ_i − δ))   if object(i) = object(j),   0 otherwise      (eq. 1)

normalised so every row sums to 1 (``A[i, j] = P(next = j | now = i)``).  κ defaults to 6.5,
an angular standard deviation of 1/√κ ≈ 22.5° — half the spacing of the paper's 8-view
database, so a motion of 45° moves the mass one view on while a motion of 10° mostly keeps it.
``object_switch`` > 0 lets a small probability leak between objects (the paper's joint model
for objects that merge, e.g. a person sitting down on a chair); the paper's value is 0.

Emissions are eq. 2 (:func:`mvrec.perception.knn.emission_probabilities`).  The online Viterbi
recursion, in log space::

    log V_1,k = log P(y_1 | k) + log π_k                                  (eq. 3, first line)
    log V_t,k = log P(y_t | k) + max_x (log a_x,k + log V_t−1,x)          (eq. 3, second line)
    x_t = argmax_x log V_t,x                                              (eq. 4)

with back-pointers kept so the whole Viterbi path can be recovered at any time
(:func:`viterbi_path`).  The forward recursion (sum instead of max) runs alongside and gives
the filtered posterior over states and the log-likelihood of each object's own chain, which is
the "one HMM per object" decision the paper also proposes: with transitions zero between
objects, the joint chain *is* the set of per-object chains, and the two decisions differ only in
how the best object is chosen — the best single path (``decode="joint"``) or the object whose
chain explains the observations best, summed over its paths (``decode="per_object"``).

Written by hand: hmmlearn (in limited-maintenance mode) cannot take transition matrices that
change at every step — ``transmat_`` must be 2-D and its maintainer confirmed it does not
support changing transitions (hmmlearn#521; research/anchors.md §4).  The tests check this
module against hmmlearn's Viterbi with a fixed matrix, and against brute force.

References
----------
Odometry HMM paper, ``papers/odometry_viewpoint_recognition_hmm``, §II-F, eq. 1, 3, 4;
DESIGN §4.3; Rabiner, "A tutorial on hidden Markov models", Proc. IEEE 1989 (log-space Viterbi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import check_array, check_finite, check_positive, readonly
from mvrec._typing import FloatArray, IntArray
from mvrec.errors import Failed, InputError

__all__ = [
    "DEFAULT_KAPPA",
    "BlockTransitions",
    "HmmState",
    "hmm_extend",
    "hmm_start",
    "hmm_step",
    "object_log_likelihoods",
    "odometry_delta",
    "refine_aspects",
    "state_posterior",
    "transition_blocks",
    "transition_matrix",
    "viterbi",
    "viterbi_current",
    "viterbi_path",
]

DEFAULT_KAPPA = 6.5
"""Concentration of the von Mises transition kernel (1/rad²): σ ≈ 1/√κ ≈ 22.5°."""


def odometry_delta(p_object: ArrayLike, p0: ArrayLike, p1: ArrayLike) -> float:
    """Eq. 1: the angle the robot turned around the object, ``atan2(d1) − atan2(d0)``.

    Parameters
    ----------
    p_object : array-like, shape (2,) or (3,)
        Object position (world or odometry frame, metres); only x, y are used.
    p0, p1 : array-like, shape (2,) or (3,)
        Robot (camera) positions before and after the motion, same frame.

    Returns
    -------
    float
        δ in radians, wrapped to (−π, π]; positive counter-clockwise seen from above.

    Examples
    --------
    >>> round(odometry_delta([0, 0], [1, 0], [0, 1]), 6)
    1.570796
    """
    o, a, b = (_check_position(p, name) for p, name in ((p_object, "p_object"), (p0, "p0"), (p1, "p1")))
    d0, d1 = a - o, b - o
    if np.linalg.norm(d0) < 1e-9 or np.linalg.norm(d1) < 1e-9:
        raise InputError("the robot stands on the object (d0 or d1 is zero); δ of eq. 1 is undefined")
    delta = math.remainder(math.atan2(d1[1], d1[0]) - math.atan2(d0[1], d0[0]), 2 * math.pi)  # [−π, π]
    return float(delta + 2 * math.pi if delta <= -math.pi else delta)  # (−π, π]


def _check_position(p: ArrayLike, name: str) -> FloatArray:
    """x, y of a (2,) or (3,) position; anything else would broadcast into a wrong δ."""
    arr = check_array(p, name, finite=True)
    if arr.shape not in ((2,), (3,)):
        raise InputError(f"{name} must have shape (2,) or (3,) (metres); got {arr.shape}", source=name)
    return arr[:2]


def refine_aspects(
    object_of: ArrayLike, angle_of: ArrayLike, subdivision: int
) -> tuple[IntArray, FloatArray, FloatArray]:
    """A finer aspect grid for the HMM's states, with emissions interpolated between views.

    The paper's states are the database views themselves (``subdivision=1``).  With 8 views
    45° apart and a robot that moves ~12° between frames, a chain on those states cannot
    carry the robot's progress *between* views: staying is always likelier than moving on, so
    the decoded view lags.  Splitting each gap into ``subdivision`` steps lets the state follow
    the motion; the emission of an in-between state is the linear interpolation (in angle) of
    the eq. 2 probabilities of the two views around it.  Objects with one view keep one state.
    The grid step should be well below the motion per frame: the Viterbi path moves by whole
    steps, so a 12° motion on a 15° grid is rounded to 15° at every frame and the decoded view
    drifts (3° per frame); on a 5° grid (``subdivision=9``) the rounding costs the path almost
    nothing and the emissions keep it on the true view.

    Parameters
    ----------
    object_of, angle_of : array-like, shape (n_views,)
        Database views (object index, azimuth in radians).
    subdivision : int
        States per gap between consecutive views of an object (≥ 1; no unit).

    Raises
    ------
    InputError
        With ``subdivision > 1``, if two views of one object share an azimuth (modulo 2π): the
        gap between them has no direction to subdivide.

    Returns
    -------
    object_of, angle_of : ndarray, shape (n_states,)
        The refined state space, grouped by object in order of first appearance.
    interpolation : ndarray, shape (n_states, n_views)
        ``emission_states = interpolation @ emission_views``; rows sum to 1.

    Examples
    --------
    >>> o, a, M = refine_aspects([0, 0], [0.0, np.pi], 2)
    >>> np.degrees(a).round().tolist(), M.tolist()
    ([0.0, 90.0, 180.0, -90.0], [[1.0, 0.0], [0.5, 0.5], [0.0, 1.0], [0.5, 0.5]])
    """
    obj, ang = _check_states(object_of, angle_of)
    if isinstance(subdivision, bool) or int(subdivision) != subdivision or subdivision < 1:
        raise InputError(f"subdivision must be an integer ≥ 1; got {subdivision!r}")
    sub = int(subdivision)
    objs: list[int] = []
    angs: list[float] = []
    rows: list[FloatArray] = []
    for o in dict.fromkeys(obj.tolist()):
        idx = np.flatnonzero(obj == o)
        order = idx[np.argsort(np.mod(ang[idx], 2 * math.pi), kind="stable")]
        th = np.mod(ang[order], 2 * math.pi)
        m = len(order)
        if m > 1 and sub > 1:
            gaps = np.diff(np.r_[th, th[0] + 2 * math.pi])
            if np.min(gaps) < 1e-9:
                i = int(np.argmin(gaps))
                a, b = sorted((int(order[i]), int(order[(i + 1) % m])))
                raise InputError(
                    f"object {o} has views {a} and {b} at the same azimuth ({math.degrees(th[i]):.0f}°) "
                    "(indices into angle_of): the states between two views need distinct azimuths; "
                    "merge or drop the repeated view, or use subdivision 1 (the paper's states)",
                    source="angle_of",
                )
        for i in range(m):
            gap = (th[(i + 1) % m] - th[i]) % (2 * math.pi) if m > 1 else 0.0
            steps = sub if m > 1 else 1
            for s in range(steps):
                w = s / steps
                row = np.zeros(len(obj))
                row[order[i]] += 1.0 - w
                row[order[(i + 1) % m]] += w
                objs.append(int(o))
                angs.append(float(math.remainder(th[i] + w * gap, 2 * math.pi)))
                rows.append(row)
    return np.asarray(objs, dtype=np.int64), np.asarray(angs), np.stack(rows)


def _check_states(object_of: ArrayLike, angle_of: ArrayLike) -> tuple[IntArray, FloatArray]:
    obj = check_array(object_of, "object_of", shape=(None,), dtype=np.int64)
    ang = check_array(angle_of, "angle_of", shape=obj.shape, finite=True)
    if len(obj) == 0:
        raise InputError("the HMM has no states: the database has no views", source="object_of")
    return obj, ang


def _normalised_rows(log_w: FloatArray) -> FloatArray:
    """Rows of ``exp(log_w)`` scaled to sum to 1, computed in log space.

    Each row's largest log-weight is subtracted before ``exp``, so that entry is 1 and the sum
    is at least 1: with a concentrated kernel (large κ) and no state near δ (a one-view object
    turned half round) every ``exp(κ (cos − 1))`` underflows to 0 and the plain ratio is 0/0.
    Entries of −inf (other objects) stay 0.  Every row needs one finite entry (its own state).
    """
    w = np.exp(log_w - np.max(log_w, axis=1, keepdims=True))
    return np.asarray(w / w.sum(axis=1, keepdims=True), dtype=np.float64)


def transition_matrix(
    object_of: ArrayLike,
    angle_of: ArrayLike,
    delta: float,
    *,
    kappa: float = DEFAULT_KAPPA,
    object_switch: float = 0.0,
) -> FloatArray:
    """Transitions for one motion δ (eq. 1): block diagonal, von Mises on ``θ_j − θ_i − δ``.

    Parameters
    ----------
    object_of : array-like of int, shape (n,)
        Object index of each state.
    angle_of : array-like, shape (n,)
        View azimuth of each state (radians).
    delta : float
        Robot motion around the object, :func:`odometry_delta` (radians).
    kappa : float, default 6.5
        Von Mises concentration (1/rad²); σ ≈ 22.5°, half the paper's view spacing.  0 makes
        the views of an object equally likely whatever the motion.
    object_switch : float, default 0
        Probability of moving to another object, shared equally among the other objects'
        states (the paper: 0).

    Returns
    -------
    ndarray, shape (n, n)
        ``A[i, j] = P(next = j | now = i)``; rows sum to 1, zero across objects when
        ``object_switch = 0``.
    """
    obj, ang = _check_states(object_of, angle_of)
    d = check_finite(delta, "delta")
    k = check_positive(kappa, "kappa", strict=False)
    eps = check_positive(object_switch, "object_switch", strict=False)
    if eps >= 1:
        raise InputError(f"object_switch must be < 1; got {eps}")
    same = obj[:, None] == obj[None, :]
    mismatch = ang[None, :] - ang[:, None] - d
    A = _normalised_rows(np.where(same, k * np.cos(mismatch), -np.inf))  # eq. 1
    if eps > 0:
        other = ~same
        n_other = other.sum(axis=1, keepdims=True)
        has = n_other[:, 0] > 0
        A[has] = (1 - eps) * A[has] + eps * other[has] / n_other[has]
    return np.asarray(A, dtype=np.float64)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BlockTransitions:
    """A block-diagonal transition matrix kept as its blocks (no transitions between objects).

    ``blocks[b] = (states, A_b)``: the state indices of one object and its square transition
    block ``A_b[i, j] = P(next = states[j] | now = states[i])``.  :func:`hmm_step` uses it
    without forming the n × n matrix: with 20 objects × 24 states that is 20 small products
    instead of one 480 × 480 one.

    Raises
    ------
    InputError
        Unless the blocks' state indices cover ``0..n_states − 1`` exactly once and every block
        is square, non-negative, with rows summing to 1 (a state in no block would have no
        transition at all).
    """

    n_states: int
    blocks: tuple[tuple[IntArray, FloatArray], ...]

    def __post_init__(self) -> None:
        if isinstance(self.n_states, bool) or int(self.n_states) != self.n_states or self.n_states < 1:
            raise InputError(f"n_states must be an integer ≥ 1; got {self.n_states!r}")
        n = int(self.n_states)
        blocks = []
        checked: set[int] = set()
        for b, (states, B) in enumerate(self.blocks):
            idx = check_array(states, f"blocks[{b}] state indices", shape=(None,), dtype=np.int64)
            if len(idx) and (idx.min() < 0 or idx.max() >= n):
                raise InputError(f"blocks[{b}] state indices must lie in 0..{n - 1}; got {idx.tolist()}")
            m = len(idx)
            Bm = np.asarray(B, dtype=np.float64)
            if Bm.shape != (m, m):
                raise InputError(
                    f"blocks[{b}] must be a ({m}, {m}) matrix for its {m} states; got {Bm.shape}"
                )
            if id(B) not in checked:  # transition_blocks shares one block among objects
                if (
                    not np.all(np.isfinite(Bm))
                    or np.any(Bm < 0)
                    or not np.allclose(Bm.sum(axis=1), 1.0, atol=1e-6)
                ):
                    raise InputError(
                        f"blocks[{b}] must be non-negative with rows summing to 1 (A[i, j] = P(j | i))"
                    )
                checked.add(id(B))
            blocks.append((readonly(idx), B if isinstance(B, np.ndarray) and B.dtype == np.float64 else Bm))
        count = (
            np.bincount(np.concatenate([idx for idx, _ in blocks]), minlength=n) if blocks else np.zeros(n)
        )
        if np.any(count > 1):
            raise InputError(
                f"blocks must cover every state 0..{n - 1} once; states {np.flatnonzero(count > 1).tolist()} "
                "are in more than one block"
            )
        if np.any(count == 0):
            raise InputError(
                f"blocks must cover every state 0..{n - 1} once; states {np.flatnonzero(count == 0).tolist()} "
                "are in none (give each object's states a block, e.g. with transition_blocks)"
            )
        object.__setattr__(self, "n_states", n)
        object.__setattr__(self, "blocks", tuple(blocks))

    def dense(self) -> FloatArray:
        """The full (n, n) matrix."""
        A = np.zeros((self.n_states, self.n_states))
        for idx, B in self.blocks:
            A[np.ix_(idx, idx)] = B
        return A


def transition_blocks(
    object_of: ArrayLike, angle_of: ArrayLike, delta: float, *, kappa: float = DEFAULT_KAPPA
) -> BlockTransitions:
    """:func:`transition_matrix` with ``object_switch = 0``, as blocks (eq. 1).

    Objects whose views have the same azimuths share one computed block.

    Parameters
    ----------
    object_of, angle_of, delta, kappa
        As in :func:`transition_matrix` (the states' objects and azimuths, δ in radians, κ in
        1/rad², default 6.5).

    Returns
    -------
    BlockTransitions
        One block per object, ``A_b[i, j] = P(next = j | now = i)``, rows summing to 1.
    """
    obj, ang = _check_states(object_of, angle_of)
    d = check_finite(delta, "delta")
    k = check_positive(kappa, "kappa", strict=False)
    cache: dict[bytes, FloatArray] = {}
    out = []
    for o in dict.fromkeys(obj.tolist()):
        idx = np.flatnonzero(obj == o)
        a = ang[idx]
        key = a.tobytes()
        B = cache.get(key)
        if B is None:
            B = _normalised_rows(k * np.cos(a[None, :] - a[:, None] - d))  # eq. 1
            cache[key] = B
        out.append((idx.astype(np.int64), B))
    return BlockTransitions(n_states=len(obj), blocks=tuple(out))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class HmmState:
    """The online Viterbi / forward state after t observations.

    Attributes
    ----------
    log_viterbi : ndarray, shape (n,)
        ``log V_t,k`` of eq. 3 minus ``log_scale`` (the maximum is 0).
    log_forward : ndarray, shape (n,)
        ``log P(x_t = k | y_1..t)``: ``log P(y_1..t, x_t = k)`` minus ``log_likelihood``
        (log-sum-exp is 0).
    log_likelihood : float
        ``log P(y_1..t)`` under the joint chain, so that ``log_likelihood + log_forward[k]`` is
        ``log P(y_1..t, x_t = k)``.  After :func:`hmm_extend` the chain is the extended one:
        the new states' floor mass counts in it.  Diagnostic (the decisions use
        ``log_viterbi`` and ``log_forward``).
    backpointers : tuple of ndarray (n,)
        ``backpointers[t−2][k]`` = best predecessor at step t−1 of state k at step t.
    object_of, angle_of : ndarray, shape (n,)
        The state space.
    """

    log_viterbi: FloatArray
    log_forward: FloatArray
    log_likelihood: float
    backpointers: tuple[IntArray, ...]
    object_of: IntArray
    angle_of: FloatArray

    @property
    def t(self) -> int:
        """Number of observations integrated."""
        return len(self.backpointers) + 1

    @property
    def n_states(self) -> int:
        return len(self.object_of)


def _logsumexp(x: FloatArray) -> float:
    m = float(np.max(x))
    if not np.isfinite(m):
        return m
    return m + math.log(float(np.sum(np.exp(x - m))))


def _log(p: FloatArray) -> FloatArray:
    with np.errstate(divide="ignore"):
        return np.asarray(np.log(p), dtype=np.float64)


def _check_log_emission(log_emission: ArrayLike, n: int) -> FloatArray:
    e = check_array(log_emission, "log_emission", shape=(n,))
    if np.any(np.isnan(e)) or np.any(e == np.inf):
        raise InputError("log_emission must not contain NaN or +inf")
    if not np.any(np.isfinite(e)):
        raise InputError("log_emission is −inf everywhere: the observation fits no state (use a floor)")
    return e


def hmm_start(
    object_of: ArrayLike, angle_of: ArrayLike, log_emission: ArrayLike, *, log_prior: ArrayLike | None = None
) -> HmmState:
    """Eq. 3, first line: ``log V_1,k = log P(y_1 | k) + log π_k``.

    Parameters
    ----------
    object_of, angle_of : array-like, shape (n,)
        The state space (see :func:`transition_matrix`).
    log_emission : array-like, shape (n,)
        ``log P(y_1 | k)`` (eq. 2).
    log_prior : array-like, shape (n,), optional
        ``log π`` (−inf rules a state out); default uniform.

    Raises
    ------
    InputError
        Bad shapes, NaN or +inf, or a prior that gives zero probability to every state the
        first observation allows.
    """
    obj, ang = _check_states(object_of, angle_of)
    n = len(obj)
    e = _check_log_emission(log_emission, n)
    if log_prior is None:
        lp = np.full(n, -math.log(n))
    else:
        lp = check_array(log_prior, "log_prior", shape=(n,))
        if np.any(np.isnan(lp)) or np.any(lp == np.inf):
            raise InputError("log_prior must not contain NaN or +inf", source="log_prior")
    v = e + lp
    if not np.any(np.isfinite(v)):
        raise InputError(
            "log_prior + log_emission is −inf everywhere: the prior rules out every state the first "
            "observation allows; give those states prior mass",
            source="log_prior",
        )
    f_norm = _logsumexp(v)
    return HmmState(
        log_viterbi=readonly(v - np.max(v)),
        log_forward=readonly(v - f_norm),
        log_likelihood=f_norm,
        backpointers=(),
        object_of=readonly(obj),
        angle_of=readonly(ang),
    )


def hmm_step(
    state: HmmState, log_emission: ArrayLike, transitions: ArrayLike | BlockTransitions
) -> HmmState | Failed:
    """Eq. 3, second line: one online Viterbi (and forward) step with this step's transitions.

    Parameters
    ----------
    state : HmmState
    log_emission : array-like, shape (n,)
        ``log P(y_t | k)``.
    transitions : array-like, shape (n, n), or BlockTransitions
        ``A[i, j] = P(x_t = j | x_t−1 = i)`` for the motion since the last step
        (:func:`transition_matrix`, or :func:`transition_blocks` for the faster block form);
        rows sum to 1.

    Returns
    -------
    HmmState, or Failed
        ``Failed`` (falsy, DESIGN §6) when the observation has zero probability under every
        state the chain can reach (``log_emission`` is −inf on all of them, e.g. with no
        emission floor and no transitions between objects): ``V_t`` would be 0 everywhere and
        its normalisation NaN.  The caller decides, e.g. to start a new chain.
    """
    if not isinstance(state, HmmState):
        raise InputError(f"state must be an HmmState (from hmm_start); got {type(state).__name__}")
    n = state.n_states
    e = _check_log_emission(log_emission, n)
    fmax = float(np.max(state.log_forward))
    if isinstance(transitions, BlockTransitions):
        if transitions.n_states != n:
            raise InputError(f"transitions are for {transitions.n_states} states; the chain has {n}")
        back = np.arange(n)
        best = np.empty(n)
        pred = np.empty(n)
        fw = np.exp(state.log_forward - fmax)
        # Objects that share one block (same view azimuths) are stepped together: one
        # (objects, m, m) array instead of a Python loop over objects.
        groups: dict[int, list[IntArray]] = {}
        shared: dict[int, FloatArray] = {}
        for idx, B in transitions.blocks:
            groups.setdefault(id(B), []).append(idx)
            shared[id(B)] = B
        for key, members in groups.items():
            B = shared[key]  # BlockTransitions checked that the blocks partition the states
            I = np.stack(members)  # (g, m) state indices, one row per object
            cand = state.log_viterbi[I][:, :, None] + _log(B)[None]  # [object, x, k]
            b = np.argmax(cand, axis=1)
            back[I] = np.take_along_axis(I, b, axis=1)
            best[I] = np.take_along_axis(cand, b[:, None, :], axis=1)[:, 0, :]
            pred[I] = fw[I] @ B
        v = e + best  # eq. 3
    else:
        A = check_array(transitions, "transitions", shape=(n, n), finite=True)
        if np.any(A < 0) or not np.allclose(A.sum(axis=1), 1.0, atol=1e-6):
            raise InputError("transitions must be non-negative with rows summing to 1 (A[i, j] = P(j | i))")
        cand = state.log_viterbi[:, None] + _log(A)  # [x, k]
        back = np.argmax(cand, axis=0)
        v = e + cand[back, np.arange(n)]  # eq. 3
        # Forward: log Σ_x exp(f_x) a_xk, computed as a matrix product in the scaled domain.
        pred = np.exp(state.log_forward - fmax) @ A
    vmax = float(np.max(v))
    f = e + _log(pred) + fmax
    f_norm = _logsumexp(f)
    if not (np.isfinite(vmax) and np.isfinite(f_norm)):
        return Failed(
            "the observation has zero probability under every state the chain can reach "
            f"(after {state.t} observations)"
        )
    return HmmState(
        log_viterbi=readonly(v - vmax),
        log_forward=readonly(f - f_norm),
        log_likelihood=state.log_likelihood + f_norm,
        backpointers=(*state.backpointers, readonly(back.astype(np.int64))),
        object_of=state.object_of,
        angle_of=state.angle_of,
    )


def hmm_extend(state: HmmState, object_of: ArrayLike, angle_of: ArrayLike, *, log_floor: float) -> HmmState:
    """Add states (an object learnt on the fly, open set, odometry HMM paper §II-A) to a running chain.

    The new states start with score ``log_floor`` relative to the best state (e.g. log of the
    emission floor), and back-point to themselves.  The result is the chain that had the new
    states from the start with that mass: the old states keep their joint probabilities
    ``log P(y_1..t, x_t = k)``, and ``log_likelihood`` grows by the new states' share.

    Parameters
    ----------
    state : HmmState
    object_of : array-like of int, shape (m,)
        Object index of each new state.
    angle_of : array-like, shape (m,)
        View azimuth of each new state (radians).
    log_floor : float
        Log-probability (nats, ≤ 0 in practice) of the new states relative to the current best
        state, for both the Viterbi scores and the forward probabilities; no default.
    """
    obj = check_array(object_of, "object_of", shape=(None,), dtype=np.int64)
    ang = check_array(angle_of, "angle_of", shape=obj.shape, finite=True)
    m = len(obj)
    fl = check_finite(log_floor, "log_floor")
    n = state.n_states
    lf = state.log_forward + 0.0
    new_f = np.concatenate([lf, np.full(m, float(np.max(lf)) + fl)])
    norm = _logsumexp(new_f)  # log P(y_1..t) of the extended chain minus that of the old one
    backs = tuple(np.concatenate([b, np.arange(n, n + m)]) for b in state.backpointers)
    return HmmState(
        log_viterbi=readonly(np.concatenate([state.log_viterbi, np.full(m, fl)])),
        log_forward=readonly(new_f - norm),
        log_likelihood=state.log_likelihood + norm,  # the old states' joint P(y_1..t, x_t) stay
        backpointers=tuple(readonly(b.astype(np.int64)) for b in backs),
        object_of=readonly(np.concatenate([state.object_of, obj])),
        angle_of=readonly(np.concatenate([state.angle_of, ang])),
    )


def viterbi_current(state: HmmState, *, decode: str = "joint") -> int:
    """Eq. 4: the current most likely state.

    Parameters
    ----------
    state : HmmState
        After :func:`hmm_start` / :func:`hmm_step`.
    decode : {"joint", "per_object"}, default "joint"
        "joint": argmax of ``log V_t``.  "per_object": first the object whose own chain has
        the highest likelihood (:func:`object_log_likelihoods`), then its best Viterbi state.
    """
    if decode == "joint":
        return int(np.argmax(state.log_viterbi))
    if decode == "per_object":
        ll = object_log_likelihoods(state)
        best = max(ll, key=lambda o: ll[o])
        mask = state.object_of == best
        idx = np.flatnonzero(mask)
        return int(idx[np.argmax(state.log_viterbi[mask])])
    raise InputError(f"decode must be 'joint' or 'per_object'; got {decode!r}")


def viterbi_path(state: HmmState, *, end: int | None = None) -> IntArray:
    """Full back-tracking: the most likely state sequence x_1..x_t ending in ``end`` (default eq. 4)."""
    k = int(np.argmax(state.log_viterbi)) if end is None else int(end)
    if not 0 <= k < state.n_states:
        raise InputError(f"end must be a state index in 0..{state.n_states - 1}; got {end}")
    path = [k]
    for back in reversed(state.backpointers):
        k = int(back[k])
        path.append(k)
    return np.asarray(path[::-1], dtype=np.int64)


def state_posterior(state: HmmState) -> FloatArray:
    """Filtered posterior ``P(x_t = k | y_1..t)`` (forward recursion), sums to 1."""
    p = np.exp(state.log_forward - np.max(state.log_forward))
    return np.asarray(p / p.sum(), dtype=np.float64)


def object_log_likelihoods(state: HmmState) -> dict[int, float]:
    """Per-object ``log P(y_1..t, object = o)`` of the joint chain, up to a common constant.

    With no transitions between objects this is the log-likelihood of object o's own HMM
    (plus its prior), which is how the paper's "one HMM per object" chooses the object.
    """
    out: dict[int, float] = {}
    for o in np.unique(state.object_of):
        out[int(o)] = _logsumexp(state.log_forward[state.object_of == o])
    return out


def viterbi(
    log_prior: ArrayLike, log_transitions: ArrayLike, log_emissions: ArrayLike
) -> tuple[IntArray, float]:
    """Batch log-space Viterbi with time-varying transitions (eq. 3–4 with back-tracking).

    Parameters
    ----------
    log_prior : array-like, shape (n,)
        ``log π_k`` of eq. 3, first line (nats).
    log_transitions : array-like, shape (n, n) or (T − 1, n, n)
        ``log A[i, j]`` = log P(x_t = j | x_t−1 = i); one matrix for all steps or one per step.
    log_emissions : array-like, shape (T, n)
        ``log P(y_t | k)`` (eq. 2) for every step t and state k.

    Returns
    -------
    path : ndarray, shape (T,)
    log_probability : float
        ``log P(path, y_1..T)``.
    """
    lp = check_array(log_prior, "log_prior", shape=(None,))
    n = len(lp)
    le = check_array(log_emissions, "log_emissions", shape=(None, n))
    T = len(le)
    if T == 0:
        raise InputError("log_emissions has no time steps")
    la = check_array(log_transitions, "log_transitions")
    if la.shape == (n, n):
        la = np.broadcast_to(la, (max(T - 1, 0), n, n))
    elif la.shape != (T - 1, n, n):
        raise InputError(f"log_transitions must be ({n}, {n}) or ({T - 1}, {n}, {n}); got {la.shape}")
    v = lp + le[0]
    backs = []
    for t in range(1, T):
        cand = v[:, None] + la[t - 1]
        b = np.argmax(cand, axis=0)
        v = le[t] + cand[b, np.arange(n)]
        backs.append(b)
    k = int(np.argmax(v))
    score = float(v[k])
    path = [k]
    for b in reversed(backs):
        k = int(b[k])
        path.append(k)
    return np.asarray(path[::-1], dtype=np.int64), score
