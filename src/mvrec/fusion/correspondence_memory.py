"""Multi-view correspondence memory of the temporal-integration paper (§III-B, §III-D).

The memory keeps the model–scene keypoint correspondences of the last ``T`` views of one
semantic region, each with the pose of the camera that observed it in the region's reference
frame (the odometry frame, refined by ICP between views, in :mod:`mvrec.pipelines.featint`).
At time t the stored correspondences are transferred into the current camera frame with the
relative camera pose ``T_camnow_camthen`` and merged with the current view's ones by
Algorithm 1, **newest first**: a correspondence ``c = {s_τ, m}`` of an older view is
*redundant* and dropped if the set accumulated so far holds a ``{s_t+, m'}`` of the same model
with

* its scene keypoint within 5 mm:  ``‖s_τ − s_t+‖₂ ≤ 0.005 m``                     (eq. 5)
* normals aligned:                 ``1 − n_s,τᵀ n_s,t+ ≤ 0.2``                        (eq. 6)
* model keypoints within 5 mm:     ``‖m − m'‖₂ ≤ 0.005 m``                            (eq. 7)

Eq. 6 is printed as ``nᵀn ≤ 0.2``, which would call *perpendicular* normals redundant; read
as in DESIGN §4.2, ``1 − nᵀn ≤ 0.2`` (aligned normals).  The correspondences of one view
are never compared with each other (Algorithm 1 checks a view's set against the accumulated
set only).

**Window** (§III-D, §IV-A): the ``T`` most recent views, the current one included (T = 10;
T = 1 is the single-view pipeline).  **Verified hypotheses** (§III-F): the correspondences of
the cluster behind a verified hypothesis are kept beyond the window, until the hypothesis
has been absent for ``T`` views as a whole.  A hypothesis is "the same" at a later view when
it is of the same model and its object origin lies within :attr:`MemoryConfig.track_radius`
of the earlier one in the reference frame (the paper does not say how hypotheses are
identified over time; 3 cm is its true-positive distance).

**Semantic regions** (§III-B): one memory per annotated region; the region whose centre is
closest to the camera is chosen at each step (:func:`choose_region`).

Written by hand: the merging rule and window are the paper's own; no library offers them.
Spatial search is SciPy's kd-tree.

All functions are pure: they take a frozen :class:`MemoryState` and return a new one (STYLE §4).

References
----------
Fäulhammer et al., "Temporal integration of feature correspondences for enhanced recognition
in cluttered and dynamic environments", ICRA 2015, §III-B, §III-D (eq. 5–7, Algorithm 1), §III-F.
"""

from __future__ import annotations

from collections.abc import Mapping
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from mvrec._checks import check_array, check_positive, check_transform, readonly
from mvrec._typing import BoolArray, Transform
from mvrec.errors import ConfigError, InputError
from mvrec.geometry import invert
from mvrec.perception.correspondences import Correspondences

__all__ = [
    "MemoryConfig",
    "MemoryState",
    "SemanticRegion",
    "StoredView",
    "VerifiedRecord",
    "choose_region",
    "memory_add_view",
    "memory_merge",
    "memory_start",
    "memory_update_verified",
    "redundant_mask",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class MemoryConfig:
    """Parameters of the correspondence memory (§III-D).

    Attributes
    ----------
    window : int, default 10
        T, the number of most recent views whose correspondences are merged, the current one
        included (views; §IV-A "up to T = 10 most recent views").  1 = single view.
    scene_radius : float, default 0.005
        Scene keypoints closer than this are candidates for redundancy (metres; eq. 5).
    normal_threshold : float, default 0.2
        Largest ``1 − n·n`` of the two scene normals for redundancy (eq. 6, read as aligned
        normals; DESIGN §4.2).
    model_radius : float, default 0.005
        Model keypoints closer than this complete a redundancy (metres; eq. 7).
    keep_verified : bool, default True
        Keep the correspondences of verified hypotheses until the hypothesis has been absent
        for ``window`` views (§III-F).  The single-view baseline switches it off.
    track_radius : float, default 0.03
        A verified hypothesis at a later view is the same one if it is of the same model and
        its origin is within this distance in the reference frame (metres; not in the paper,
        which does not say how hypotheses are identified over time; 3 cm is its
        true-positive distance, §IV-A).
    """

    window: int = 10
    scene_radius: float = 0.005
    normal_threshold: float = 0.2
    model_radius: float = 0.005
    keep_verified: bool = True
    track_radius: float = 0.03

    def __post_init__(self) -> None:
        w = self.window
        if (
            isinstance(w, bool)
            or not isinstance(w, int | np.integer | float | np.floating)
            or not np.isfinite(w)
            or int(w) != w
            or w < 1
        ):
            raise ConfigError(f"window must be an integer ≥ 1 (views; §IV-A: T = 10); got {w!r}")
        for name in ("scene_radius", "model_radius", "track_radius"):
            check_positive(getattr(self, name), name)
        nt = self.normal_threshold
        if (
            isinstance(nt, bool)
            or not isinstance(nt, int | np.integer | float | np.floating)
            or not 0.0 <= float(nt) <= 2.0
        ):
            raise ConfigError(
                f"normal_threshold must lie in [0, 2] (1 − n·n, eq. 6; default 0.2); got {nt!r}"
            )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class StoredView:
    """The correspondences of one past view, with the pose of its camera.

    Attributes
    ----------
    view : int
        View index (increasing over the sequence).
    T_ref_cam : (4, 4) float64
        Pose of the view's camera in the memory's reference frame.
    correspondences : mapping of model name to Correspondences
        In the frame of that view's camera.
    """

    view: int
    T_ref_cam: Transform
    correspondences: Mapping[str, Correspondences]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class VerifiedRecord:
    """A verified hypothesis whose cluster is kept beyond the window (§III-F).

    Attributes
    ----------
    model : str
    T_ref_obj : (4, 4) float64
        Its latest pose in the reference frame.
    last_seen : int
        The last view in which it was verified.
    correspondences : Correspondences
        The cluster that generated it, scene side in the reference frame.
    """

    model: str
    T_ref_obj: Transform
    last_seen: int
    correspondences: Correspondences


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MemoryState:
    """The memory of one semantic region: stored views (newest last) and verified clusters."""

    config: MemoryConfig = field(default_factory=MemoryConfig)
    views: tuple[StoredView, ...] = ()
    verified: tuple[VerifiedRecord, ...] = ()

    @property
    def latest_view(self) -> int | None:
        """Index of the newest stored view, None if empty."""
        return self.views[-1].view if self.views else None

    @property
    def n_correspondences(self) -> int:
        """Stored correspondences over all views and verified clusters (before merging)."""
        return sum(len(c) for v in self.views for c in v.correspondences.values()) + sum(
            len(r.correspondences) for r in self.verified
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class SemanticRegion:
    """An annotated region of interest of the environment (§III-B, Fig. 3).

    Attributes
    ----------
    name : str
        E.g. ``"kitchenette"``.
    centre : (float, float, float)
        Centre in the world (odometry) frame, metres.
    """

    name: str
    centre: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"region name must be a non-empty string; got {self.name!r}")
        c = check_array(self.centre, "centre", shape=(3,), finite=True)
        object.__setattr__(self, "centre", tuple(float(x) for x in c))


def memory_start(config: MemoryConfig | None = None) -> MemoryState:
    """An empty memory."""
    cfg = MemoryConfig() if config is None else config
    if not isinstance(cfg, MemoryConfig):
        raise InputError(f"config must be a MemoryConfig; got {type(cfg).__name__}")
    return MemoryState(config=cfg)


def choose_region(regions: SequenceABC[SemanticRegion], position: ArrayLike) -> str:
    """The name of the region whose centre is closest to ``position`` (§III-B).

    Parameters
    ----------
    regions : sequence of SemanticRegion
        At least one.
    position : (3,) array
        The robot's (camera's) position in the world frame, metres.

    Raises
    ------
    InputError
        If ``regions`` is empty or ``position`` is not a finite 3-vector.
    """
    regs = list(regions)
    if not regs:
        raise InputError("regions is empty; give at least one SemanticRegion", source="regions")
    p = check_array(position, "position", shape=(3,), finite=True)
    d = [float(np.linalg.norm(np.asarray(r.centre) - p)) for r in regs]
    return regs[int(np.argmin(d))].name


def redundant_mask(
    accumulated: Correspondences, candidates: Correspondences, config: MemoryConfig | None = None
) -> BoolArray:
    """Which ``candidates`` are redundant with respect to ``accumulated`` (eq. 5–7).

    Both sets must be in the same camera frame and of the same model.

    Returns
    -------
    (len(candidates),) bool
        True where some accumulated pair has its scene keypoint within ``scene_radius``
        (eq. 5), an aligned normal, ``1 − n·n ≤ normal_threshold`` (eq. 6), and its model
        keypoint within ``model_radius`` (eq. 7).
    """
    cfg = MemoryConfig() if config is None else config
    if not isinstance(accumulated, Correspondences) or not isinstance(candidates, Correspondences):
        raise InputError(
            "accumulated and candidates must be Correspondences; got "
            f"{type(accumulated).__name__} and {type(candidates).__name__}"
        )
    if accumulated.model != candidates.model:
        raise InputError(
            f"redundancy is checked within one model; got {accumulated.model!r} and {candidates.model!r}"
        )
    out = np.zeros(len(candidates), dtype=bool)
    if not len(accumulated) or not len(candidates):
        return out
    tree = cKDTree(accumulated.scene_points)
    near = tree.query_ball_point(candidates.scene_points, r=cfg.scene_radius)  # eq. 5
    counts = np.fromiter((len(x) for x in near), dtype=np.int64, count=len(near))
    if not counts.any():
        return out
    i = np.repeat(np.arange(len(candidates)), counts)  # candidate of each (candidate, neighbour) pair
    k = np.fromiter((j for x in near for j in x), dtype=np.int64, count=int(counts.sum()))
    out[i[_same_keypoint(accumulated, k, candidates, i, cfg)]] = True
    return out


def _same_keypoint(
    a: Correspondences, ia: np.ndarray, b: Correspondences, ib: np.ndarray, cfg: MemoryConfig
) -> BoolArray:
    """Eq. 6 and eq. 7 for the pairs ``(a[ia], b[ib])`` whose scene keypoints are close (eq. 5)."""
    dots = np.einsum("ij,ij->i", a.scene_normals[ia], b.scene_normals[ib])
    aligned = 1.0 - dots <= cfg.normal_threshold  # eq. 6
    dm = np.linalg.norm(a.model_points[ia] - b.model_points[ib], axis=1)
    return aligned & (dm <= cfg.model_radius)  # eq. 7


def _check_state(state: object) -> MemoryState:
    if not isinstance(state, MemoryState):
        raise InputError(
            f"state must be a MemoryState; got {type(state).__name__}. Start one with memory_start(config)",
            source="state",
        )
    return state


def _check_view(state: MemoryState, view: int) -> int:
    if isinstance(view, bool) or not isinstance(view, int | np.integer):
        raise InputError(f"view must be an integer view index; got {view!r}", source="view")
    if state.latest_view is not None and view <= state.latest_view:
        raise InputError(f"view indices must increase; got {view} after {state.latest_view}", source="view")
    return int(view)


def memory_add_view(
    state: MemoryState,
    view: int,
    T_ref_cam: ArrayLike,
    correspondences: Mapping[str, Correspondences],
) -> MemoryState:
    """The memory with one more view, older views beyond the window dropped (§III-D).

    Parameters
    ----------
    state : MemoryState
    view : int
        Index of the new view; larger than every stored one.
    T_ref_cam : (4, 4) array
        Pose of the view's camera in the reference frame.
    correspondences : mapping of model name to Correspondences
        The view's single-view correspondences (eq. 3–4), in its camera frame.

    Returns
    -------
    MemoryState
        Holding the ``window`` newest views (this one included) and the verified records
        still alive (absent for fewer than ``window`` views).
    """
    v = _check_view(_check_state(state), view)
    T = readonly(check_transform(T_ref_cam, "T_ref_cam"))
    if not isinstance(correspondences, Mapping):
        raise InputError(
            f"correspondences must be a mapping of model name to Correspondences; got "
            f"{type(correspondences).__name__}. Key each set by its model: {{c.model: c for c in sets}}",
            source="correspondences",
        )
    corr: dict[str, Correspondences] = {}
    for name, c in correspondences.items():
        if not isinstance(c, Correspondences):
            raise InputError(f"correspondences[{name!r}] must be a Correspondences; got {type(c).__name__}")
        corr[name] = c
    W = state.config.window
    views = (*state.views, StoredView(view=v, T_ref_cam=T, correspondences=corr))
    views = tuple(s for s in views if v - s.view < W)  # the T most recent views
    verified = tuple(r for r in state.verified if v - r.last_seen <= W)
    return MemoryState(config=state.config, views=views, verified=verified)


def memory_merge(state: MemoryState, T_ref_cam: ArrayLike) -> dict[str, Correspondences]:
    """Every stored correspondence transferred into the camera at ``T_ref_cam``, redundancy removed.

    Algorithm 1: views are visited newest first; each view's correspondences of a model are
    moved into the current camera frame (``T_camnow_camthen = T_camnow_ref · T_ref_camthen``)
    and the ones redundant by eq. 5–7 with the set accumulated so far are dropped.  The kept
    clusters of verified hypotheses come last (they are the oldest information).

    Parameters
    ----------
    state : MemoryState
    T_ref_cam : (4, 4) array
        Pose of the current camera in the reference frame.

    Returns
    -------
    dict of model name to Correspondences
        In the current camera frame; ``views`` keeps the index of the view each pair came from.
    """
    _check_state(state)
    T_cam_ref = invert(check_transform(T_ref_cam, "T_ref_cam"))
    cfg = state.config
    groups: dict[str, list[Correspondences]] = {}
    for sv in reversed(state.views):  # newest first
        T_now_then = T_cam_ref @ sv.T_ref_cam
        for c in sv.correspondences.values():
            if len(c):
                groups.setdefault(c.model, []).append(c.transformed(T_now_then))
    if cfg.keep_verified:
        for r in sorted(state.verified, key=lambda r: -r.last_seen):
            if len(r.correspondences):
                groups.setdefault(r.correspondences.model, []).append(
                    r.correspondences.transformed(T_cam_ref)
                )
    return {name: _merge_in_order(parts, cfg) for name, parts in groups.items()}


def _merge_in_order(parts: SequenceABC[Correspondences], cfg: MemoryConfig) -> Correspondences:
    """Algorithm 1 for one model: ``parts`` in order, each pair dropped when redundant (eq. 5–7)
    with a pair kept from an earlier part.

    The same result as adding the parts one by one and testing each against what was kept
    (:func:`redundant_mask`), from one k-d tree over all parts instead of one per part: the
    close pairs (eq. 5) are listed once, those between different parts checked by eq. 6–7,
    and the parts then visited in order, where a pair is dropped when one of its close pairs
    from an earlier part was kept.
    """
    if len(parts) == 1:
        return parts[0]
    allc = Correspondences.concatenate(parts)
    part = np.repeat(np.arange(len(parts)), [len(p) for p in parts])
    close = cKDTree(allc.scene_points).query_pairs(cfg.scene_radius, output_type="ndarray")  # eq. 5
    a, b = close[:, 0], close[:, 1]
    later = part[a] > part[b]  # a: the pair of the earlier part, b: the candidate
    a, b = np.where(later, b, a), np.where(later, a, b)
    cross = part[a] < part[b]
    a, b = a[cross], b[cross]
    hit = _same_keypoint(allc, a, allc, b, cfg)  # eq. 6–7
    a, b = a[hit], b[hit]
    order = np.argsort(part[b], kind="stable")
    a, b = a[order], b[order]
    bounds = np.searchsorted(part[b], np.arange(len(parts) + 1))
    kept = np.ones(len(allc), dtype=bool)
    for k in range(1, len(parts)):  # the earlier parts' pairs are settled when part k comes
        sa, sb = a[bounds[k] : bounds[k + 1]], b[bounds[k] : bounds[k + 1]]
        kept[sb[kept[sa]]] = False
    return allc if kept.all() else allc.subset(kept)  # Algorithm 1, line 4


def memory_update_verified(
    state: MemoryState,
    view: int,
    T_ref_cam: ArrayLike,
    hypotheses: SequenceABC[tuple[str, Transform, Correspondences]],
) -> MemoryState:
    """Record the clusters of this view's verified hypotheses (§III-F).

    Parameters
    ----------
    state : MemoryState
    view : int
        The current view (the newest stored one).
    T_ref_cam : (4, 4) array
        Pose of the current camera in the reference frame.
    hypotheses : sequence of (model, T_cam_obj, cluster)
        Each verified hypothesis: model name, pose in the current camera frame and the
        correspondences that generated it (current camera frame).

    Returns
    -------
    MemoryState
        A verified hypothesis matching a record (same model, origin within ``track_radius``)
        refreshes it (new pose, ``last_seen = view``, the union of both clusters with
        redundancy removed); others start new records.  With ``keep_verified`` off the state
        is returned unchanged.
    """
    _check_state(state)
    if isinstance(view, bool) or not isinstance(view, int | np.integer):
        raise InputError(f"view must be an integer view index; got {view!r}", source="view")
    if state.latest_view is not None and view < state.latest_view:
        raise InputError(
            f"view must be the current view: the newest stored view is {state.latest_view}; got {view}",
            source="view",
        )
    if not state.config.keep_verified:
        return state
    T_rc = check_transform(T_ref_cam, "T_ref_cam")
    records = list(state.verified)
    for i, hyp in enumerate(hypotheses):
        if not isinstance(hyp, tuple | list) or len(hyp) != 3:
            raise InputError(f"hypotheses[{i}] must be a (model, T_cam_obj, cluster) triple; got {hyp!r}")
        model, T_cam_obj, cluster = hyp
        if not isinstance(cluster, Correspondences):
            raise InputError(
                f"hypotheses[{i}] cluster must be a Correspondences; got {type(cluster).__name__}"
            )
        if cluster.model != model:
            raise InputError(f"cluster of model {cluster.model!r} given for a hypothesis of {model!r}")
        T_ref_obj = T_rc @ check_transform(T_cam_obj, "T_cam_obj")
        c_ref = cluster.transformed(T_rc)
        match = None
        for i, r in enumerate(records):
            if (
                r.model == model
                and np.linalg.norm(r.T_ref_obj[:3, 3] - T_ref_obj[:3, 3]) <= state.config.track_radius
            ):
                match = i
                break
        if match is None:
            records.append(
                VerifiedRecord(
                    model=model, T_ref_obj=readonly(T_ref_obj), last_seen=int(view), correspondences=c_ref
                )
            )
            continue
        old = records[match]
        keep = ~redundant_mask(c_ref, old.correspondences, state.config)
        merged = Correspondences.concatenate([c_ref, old.correspondences.subset(keep)])
        records[match] = VerifiedRecord(
            model=model, T_ref_obj=readonly(T_ref_obj), last_seen=int(view), correspondences=merged
        )
    return MemoryState(config=state.config, views=state.views, verified=tuple(records))
