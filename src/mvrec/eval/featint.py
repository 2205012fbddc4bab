"""The temporal-integration paper's evaluation (§IV) in the simulator: ``mvrec bench featint``.

* **Sequences**: ``tabletop_static`` and ``tabletop_dynamic`` (:mod:`mvrec.sim.featint_scenes`);
  the full run has 5 static sequences of 7–12 views and 3 dynamic ones of 12–16 views at
  640 × 480; ``quick`` one of each with 3 views at 320 × 240 (four models).
* **Pipelines** (:mod:`mvrec.pipelines.featint`): ``single_view``, ``hypothesis_projection``
  and ``featint``, all fed the same rendered frames, each producing an intermediate result
  after every view (§IV-A).
* **Scores** (§IV-A): a detection is a true positive if its model centroid is within 3 cm of
  the centroid of a ground-truth object of the same model (one detection per object: the
  pairing per model is a minimum-distance assignment); only ground-truth objects with
  occlusion ≤ 95 % (visible fraction ≥ 0.05) count as objects to find — a detection paired
  with a more occluded one counts neither way.  Precision and recall of every intermediate
  result are averaged over the set (a view without detections has no precision and one
  without visible objects no recall; they are left out of that average); the f-score is
  ``2PR / (P + R)`` of the averages.  Rotation and translation errors are the means over the
  true positives (rotation: the angle of ``R_estᵀ R_gt``, degrees, the smallest over the
  model's symmetries when :func:`score_frame` is given the models — the bench's textured objects
  have none, a BOP dataset's ``models_info`` lists them; translation: the centroid distance, mm).
  None, not NaN, when there is no true positive.
* **Time**: milliseconds of ``Recognizer.step`` per frame by the number of views in the
  featint memory (1…10; the 10th and later views count as 10), rendering excluded.  A number
  of views never reached (quick runs) is None.
* **V4R recognition rate** (research/anchors.md §1.6–1.7): every result and ground truth is
  written as ``.anno`` files, read back, and scored as V4R's ``compute_recognition_rate``:
  TP if the translation error of the model centroid is ≤ 5 cm and the rotation error
  (the larger of the angles between the rotated z axes and between the rotated x axes) ≤ 30°;
  a pair outside the thresholds is FN + FP if the ground truth is less than 95 % occluded,
  else only an FP when its translation is off; unmatched ground truth is an FN if less than
  95 % occluded; unmatched results are FPs.  V4R tries every assignment per model and keeps
  the one with the best F-score; here the assignment (Hungarian) maximises the number of TPs,
  then the pairs that count neither way (a heavily occluded object, the translation within),
  which gives the same counts with the one or two instances per model of these scenes.
* **Files**: ``<stem>_anno/<pipeline>/<sequence>/view_NNN.anno`` (results, model-to-camera
  poses and confidences), ``.times`` beside them (ms per stage, V4R's format) and
  ``<stem>_anno/ground_truth/…`` (visible fractions).
* **Where the multi-view gain can come from** (beyond the paper): every object view is put in
  a bucket by the number of views in which the object was visible at its current place
  (:func:`views_at_place`; 1 = first seen there: just moved or added, or the first view of the
  sequence), and recall is pooled per bucket (``recall_by_views_at_place``).  At a bucket-1
  view no earlier view knows the object there, so no multi-view method can beat the single
  view on it; ``multiview_recall_bound`` is the averaged recall if every object of the other
  buckets were found on top of what the single view finds, and its gain over the single view
  — the most any multi-view pipeline could add to this single view.
* **Plots** beside the JSON: f-score against the number of views (static, dynamic), time
  against the number of views, and recall by views at the object's place.

References
----------
Fäulhammer et al., ICRA 2015, §IV, Tables I–III, Fig. 4; research/anchors.md §1.6–1.7.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from mvrec._checks import check_seed
from mvrec._typing import FloatArray, Transform
from mvrec.data import ObjectModel, SceneEstimate, Sequence
from mvrec.data.frame import FrameGroundTruth
from mvrec.data.v4r import AnnoEntry, read_anno, write_anno, write_times
from mvrec.errors import InputError
from mvrec.geometry import invert

__all__ = [
    "MIN_VISIBLE_FRACTION",
    "PIPELINES",
    "PLACE_BUCKETS",
    "TP_DISTANCE",
    "FrameScore",
    "bench_featint",
    "camera_detections",
    "model_centroid",
    "multiview_recall_bound",
    "recall_by_views_at_place",
    "recognition_rate_v4r",
    "run_featint_demo",
    "score_frame",
    "summarise",
    "views_at_place",
]

Progress = Callable[[int, int], None]

#: Pipelines of the experiment, in the order of the paper's tables.
PIPELINES = ("single_view", "hypothesis_projection", "featint")
#: True-positive distance between centroids (metres; §IV-A).
TP_DISTANCE = 0.03
#: Ground-truth objects more occluded than 95 % do not count (§IV-A).
MIN_VISIBLE_FRACTION = 0.05
#: Views of the time table (featint window T = 10).
TIME_VIEWS = 10
#: V4R's recognition-rate thresholds (compute_recognition_rate defaults).
V4R_TRANS = 0.05
V4R_ROT_DEG = 30.0
V4R_OCCLUSION = 0.95


# ----------------------------------------------------------------------------- scoring
def model_centroid(model: Any) -> FloatArray:
    """The centroid :func:`score_frame` compares, in the object frame (metres): of a model's mesh
    vertices, else of a cloud model's finite points (``CloudModel``), else the origin."""
    mesh = getattr(model, "mesh", None)
    if mesh is not None:
        return np.asarray(mesh.vertices, dtype=np.float64).mean(axis=0)
    cloud = getattr(model, "cloud", None)
    if cloud is not None:
        pts = np.asarray(cloud.points, dtype=np.float64).reshape(-1, 3)
        return pts[np.isfinite(pts).all(axis=1)].mean(axis=0)
    return np.zeros(3)


def _apply(T: np.ndarray, p: FloatArray) -> FloatArray:
    return np.asarray(T[:3, :3] @ p + T[:3, 3], dtype=np.float64)


def _rot_deg(A: np.ndarray, B: np.ndarray, model: Any = None) -> float:
    """Angle of ``R_Aᵀ R_B`` (degrees), the smallest over ``model``'s symmetries ``R_B S``.

    A continuous symmetry about axis ``a`` leaves only the angle between ``R_A a`` and
    ``R_B S a`` (the smallest rotation taking one to the other is one of the equivalent poses).
    """
    RA, RB = A[:3, :3], B[:3, :3]
    # a model without symmetry lists (a CloudModel) is scored by the plain angle
    syms = [np.eye(3)] + [np.asarray(S)[:3, :3] for S in getattr(model, "symmetries_discrete", ())]
    axes = [np.asarray(c.axis, dtype=np.float64) for c in getattr(model, "symmetries_continuous", ())]
    best = math.pi
    for S in syms:
        if axes:
            for a in axes:
                c = float(np.clip((RA @ a) @ (RB @ S @ a), -1.0, 1.0))
                best = min(best, math.acos(c))
        else:
            R = RA.T @ RB @ S
            best = min(best, math.acos(float(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))
    return math.degrees(best)


@dataclass(frozen=True, slots=True)
class FrameScore:
    """Outcome of one intermediate result.

    Attributes
    ----------
    tp, fp, fn : int
    rot_err_deg, trans_err_mm : tuple of float
        Errors of the true positives.
    found : frozenset of int
        Instance ids of the ground-truth objects found (the TPs).
    counted : frozenset of int
        Instance ids of the objects to find (visible fraction ≥ :data:`MIN_VISIBLE_FRACTION`).
    """

    tp: int
    fp: int
    fn: int
    rot_err_deg: tuple[float, ...]
    trans_err_mm: tuple[float, ...]
    found: frozenset[int] = frozenset()
    counted: frozenset[int] = frozenset()

    @classmethod
    def of(
        cls, tp: int, fp: int, found: set[int], counted: set[int], rot: list[float], trans: list[float]
    ) -> FrameScore:
        """The score of a frame's TPs and FPs; FN are the counted objects not found."""
        return cls(
            tp=tp,
            fp=fp,
            fn=len(counted - found),
            rot_err_deg=tuple(rot),
            trans_err_mm=tuple(trans),
            found=frozenset(found),
            counted=frozenset(counted),
        )

    @property
    def precision(self) -> float | None:
        """tp / (tp + fp), None without detections."""
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else None

    @property
    def recall(self) -> float | None:
        """tp / (tp + fn), None without objects to find."""
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else None


def score_frame(
    detections: SequenceABC[tuple[str, Transform]],
    gt: FrameGroundTruth,
    centroids: dict[str, FloatArray],
    *,
    models: Mapping[str, Any] | None = None,
) -> FrameScore:
    """Score one intermediate result against the ground truth of its frame (§IV-A).

    Parameters
    ----------
    detections : sequence of (model, T_cam_obj)
        What the recogniser reported, poses in the camera frame.
    gt : FrameGroundTruth
        The frame's ground truth (database objects and distractors).
    centroids : dict of model name to (3,) array
        Model centroids in the object frame.
    models : mapping of model name to ObjectModel, optional
        For the rotation errors of the TPs modulo each model's symmetries (BOP's
        ``symmetries_discrete`` / ``symmetries_continuous``); None: the plain angle of
        ``R_estᵀ R_gt``.  The TPs themselves depend on the centroids only.

    Returns
    -------
    FrameScore
        TP: centroid within :data:`TP_DISTANCE` of an unpaired ground-truth object of the same
        model (pairs chosen per model by minimum total distance).  FN: ground-truth database
        objects with visible fraction ≥ :data:`MIN_VISIBLE_FRACTION` left without a TP.
        A detection paired with a more occluded object is neither.
    """
    tp = fp = 0
    rot: list[float] = []
    trans: list[float] = []
    found: set[int] = set()
    for name in {m for m, _ in detections}:
        dets = [T for m, T in detections if m == name]
        gts = [g for g in gt.objects if g.model == name and g.in_database]
        c = centroids.get(name, np.zeros(3))
        if not gts:
            fp += len(dets)
            continue
        P = np.array([_apply(np.asarray(T), c) for T in dets])
        Q = np.array([_apply(np.asarray(g.T_cam_obj), c) for g in gts])
        D = np.linalg.norm(P[:, None] - Q[None], axis=2)
        rows, cols = linear_sum_assignment(np.where(D <= TP_DISTANCE, D, 1e3))
        paired = set()
        for i, j in zip(rows, cols, strict=True):
            if D[i, j] > TP_DISTANCE:
                continue
            paired.add(int(i))
            g = gts[j]
            if g.visible_fraction < MIN_VISIBLE_FRACTION:
                continue  # an object that does not count: neither TP nor FP
            tp += 1
            found.add(g.instance_id)
            model = None if models is None else models.get(name)
            rot.append(_rot_deg(np.asarray(dets[i]), np.asarray(g.T_cam_obj), model))
            trans.append(1e3 * float(D[i, j]))
        fp += len(dets) - len(paired)
    counted = {
        g.instance_id for g in gt.objects if g.in_database and g.visible_fraction >= MIN_VISIBLE_FRACTION
    }
    return FrameScore.of(tp, fp, found, counted, rot, trans)


def views_at_place(gts: SequenceABC[FrameGroundTruth]) -> list[dict[int, int]] | None:
    """Per frame, for every database object: in how many views so far it was visible where it is now.

    An object counts a view when its visible fraction is ≥ :data:`MIN_VISIBLE_FRACTION`; the
    count starts again when its world pose changes (moved or added; poses equal to 1e-6).  1
    means the object is seen at its place for the first time: the correspondence memory holds
    nothing of it there, so a multi-view method cannot do better than the single view.  None
    when a frame's ground truth has no world poses.
    """
    last: dict[int, np.ndarray] = {}
    seen: dict[int, int] = {}
    out: list[dict[int, int]] = []
    for gt in gts:
        row: dict[int, int] = {}
        for g in gt.objects:
            if not g.in_database:
                continue
            if g.T_world_obj is None:
                return None
            T = np.asarray(g.T_world_obj)
            iid = g.instance_id
            if iid not in last or not np.allclose(last[iid], T, atol=1e-6):
                seen[iid] = 0
            last[iid] = T
            if g.visible_fraction >= MIN_VISIBLE_FRACTION:
                seen[iid] += 1
            row[iid] = seen[iid]
        out.append(row)
    return out


#: Buckets of :func:`recall_by_views_at_place`.
PLACE_BUCKETS = ("1", "2", "3+")


def recall_by_views_at_place(
    runs: SequenceABC[tuple[SequenceABC[FrameScore], SequenceABC[dict[int, int]]]],
) -> dict[str, dict[str, float | int | None]]:
    """Recall pooled over object views, by :func:`views_at_place` (``"1"``, ``"2"``, ``"3+"``).

    ``runs`` holds, per sequence, the frame scores of one pipeline and the views-at-place table.
    Returns per bucket ``{"recall": found / n or None, "n": object views}``.
    """
    hit = dict.fromkeys(PLACE_BUCKETS, 0)
    n = dict.fromkeys(PLACE_BUCKETS, 0)
    for scores, places in runs:
        for sc, place in zip(scores, places, strict=True):
            for iid in sc.counted:
                b = PLACE_BUCKETS[min(place.get(iid, 1), 3) - 1]
                n[b] += 1
                hit[b] += iid in sc.found
    return {b: {"recall": hit[b] / n[b] if n[b] else None, "n": n[b]} for b in PLACE_BUCKETS}


def multiview_recall_bound(
    runs: SequenceABC[tuple[SequenceABC[FrameScore], SequenceABC[dict[int, int]]]],
) -> float | None:
    """Recall (averaged over results, as :func:`summarise`) if every object seen at its place before were found.

    The objects seen at their place for the first time keep the pipeline's own outcome; fed the
    single view's scores, this is the most any multi-view method can reach over that single
    view, since at such a view no earlier view knows the object there.
    """
    rec = []
    for scores, places in runs:
        for sc, place in zip(scores, places, strict=True):
            if sc.counted:
                ok = {i for i in sc.counted if i in sc.found or place.get(i, 1) >= 2}
                rec.append(len(ok) / len(sc.counted))
    return float(np.mean(rec)) if rec else None


def _mean(values: SequenceABC[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.mean(v)) if v else None


def _harmonic(P: float | None, R: float | None) -> float | None:
    """2PR / (P + R); None without objects to find, 0 when nothing was found."""
    if R is None:
        return None
    if P is None or P + R == 0:
        return 0.0  # no detection at all (P undefined) while there were objects: nothing found
    return 2 * P * R / (P + R)


def summarise(scores: SequenceABC[FrameScore]) -> dict[str, float | None]:
    """Averages over intermediate results: precision, recall, f-score, mean TP pose errors.

    Returns
    -------
    dict
        ``precision``, ``recall`` (means of the per-result values that exist), ``f_score``
        (``2PR / (P + R)`` of those), ``rot_err_deg_mean``, ``trans_err_mm_mean`` (over all
        TPs whose error is known: a NaN error, an estimate without an aspect, is left out), ``tp``, ``fp``, ``fn`` (totals) and ``total_precision``, ``total_recall``
        (ratios of the totals, Table II).  None where undefined.
    """
    P = _mean([s.precision for s in scores])
    R = _mean([s.recall for s in scores])
    F = _harmonic(P, R)
    tp = sum(s.tp for s in scores)
    fp = sum(s.fp for s in scores)
    fn = sum(s.fn for s in scores)
    # a TP without an orientation (score_aspect_frame's NaN: no aspect) has no rotation error
    rot = [r for s in scores for r in s.rot_err_deg if math.isfinite(r)]
    tr = [t for s in scores for t in s.trans_err_mm if math.isfinite(t)]
    return {
        "precision": P,
        "recall": R,
        "f_score": F,
        "rot_err_deg_mean": float(np.mean(rot)) if rot else None,
        "trans_err_mm_mean": float(np.mean(tr)) if tr else None,
        "tp": tp,
        "fp": fp,
        "fn": fn,
        "total_precision": tp / (tp + fp) if tp + fp else None,
        "total_recall": tp / (tp + fn) if tp + fn else None,
    }


def _f_of(s: FrameScore) -> float | None:
    """F-score of one intermediate result (0 when nothing was found, None with nothing to find)."""
    if s.tp + s.fn == 0:
        return None
    if s.tp == 0:
        return 0.0
    p, r = s.tp / (s.tp + s.fp), s.tp / (s.tp + s.fn)
    return 2 * p * r / (p + r)


# ------------------------------------------------------------------------- V4R .anno
def _v4r_rot_deg(T_est: np.ndarray, T_gt: np.ndarray) -> float:
    """max(angle between rotated z axes, angle between rotated x axes), degrees (V4R)."""
    out = 0.0
    for k in (2, 0):
        c = float(np.clip(T_est[:3, k] @ T_gt[:3, k], -1.0, 1.0))
        out = max(out, math.degrees(math.acos(c)))
    return out


def recognition_rate_v4r(
    results_dir: str | os.PathLike[str],
    gt_dir: str | os.PathLike[str],
    centroids: dict[str, FloatArray],
    *,
    trans_thresh: float = V4R_TRANS,
    rot_thresh_deg: float = V4R_ROT_DEG,
    occlusion_thresh: float = V4R_OCCLUSION,
) -> dict[str, float | int | None]:
    """V4R's recognition rate from ``.anno`` files (research/anchors.md §1.7).

    Parameters
    ----------
    results_dir, gt_dir : path-like
        ``<dir>/<sequence>/<view>.anno``; ground-truth values are visible fractions.
        Every ground-truth file must have a result file (an empty one for no detections).
    centroids : dict of model name to (3,) array
        Model centroids (object frame) for the translation error.
    trans_thresh, rot_thresh_deg, occlusion_thresh : float
        V4R defaults 0.05 m, 30°, 0.95.

    Returns
    -------
    dict
        ``tp``, ``fp``, ``fn``, ``precision``, ``recall``, ``f_score`` (None when undefined),
        ``views``.

    Raises
    ------
    InputError
        If a result file is missing or a file does not parse.
    """
    gt_root, res_root = Path(gt_dir), Path(results_dir)
    tp = fp = fn = 0
    n_views = 0
    for gt_file in sorted(gt_root.glob("*/*.anno")):
        rel = gt_file.relative_to(gt_root)
        res_file = res_root / rel
        if not res_file.is_file():
            raise InputError(
                f"no result file for ground truth {rel}; expected {res_file}", source=str(res_root)
            )
        n_views += 1
        gts, res = read_anno(gt_file), read_anno(res_file)
        for e in gts:
            if not 0.0 <= e.value <= 1.0:  # e.g. −1, "unknown": its occlusion would be 2, never counted
                raise InputError(
                    f"ground-truth value of {e.name!r} is {e.value:g}; here it must be the object's "
                    "visible fraction in [0, 1] (occlusion = 1 − value, counted when < 0.95)",
                    source=str(gt_file),
                )
        for name in {e.name for e in gts} | {e.name for e in res}:
            G = [e for e in gts if e.name == name]
            Rr = [e for e in res if e.name == name]
            c = centroids.get(name, np.zeros(3))
            ok = np.zeros((len(Rr), len(G)), dtype=bool)
            terr = np.zeros((len(Rr), len(G)))
            for i, r in enumerate(Rr):
                for j, g in enumerate(G):
                    terr[i, j] = float(np.linalg.norm(_apply(r.T_cam_obj, c) - _apply(g.T_cam_obj, c)))
                    ok[i, j] = (
                        terr[i, j] <= trans_thresh
                        and _v4r_rot_deg(r.T_cam_obj, g.T_cam_obj) <= rot_thresh_deg
                    )
            # a pair outside the thresholds with a heavily occluded object, its translation
            # within: neither FP nor FN (every other non-TP pair costs what leaving both
            # unpaired would)
            hidden = np.array([(1.0 - g.value) >= occlusion_thresh for g in G], dtype=bool)
            excused = ~ok & hidden[None, :] & (terr <= trans_thresh)
            pairs: list[tuple[int, int]] = []
            if len(Rr) and len(G):
                # most TPs first, then most excused pairs (fewest FP + FN: V4R's best F-score),
                # then smallest translation error
                cost = np.where(ok, 0.0, np.where(excused, 0.5, 1.0)) + 1e-3 * np.minimum(terr, 1.0)
                rows, cols = linear_sum_assignment(cost)
                pairs = [(int(i), int(j)) for i, j in zip(rows, cols, strict=True)]
            used_r = {i for i, _ in pairs}
            used_g = {j for _, j in pairs}
            for i, j in pairs:
                visible_enough = (1.0 - G[j].value) < occlusion_thresh
                if ok[i, j]:
                    tp += 1
                elif visible_enough:
                    fn += 1
                    fp += 1
                elif terr[i, j] > trans_thresh:
                    fp += 1
            fp += len(Rr) - len(used_r)
            fn += sum(1 for j, g in enumerate(G) if j not in used_g and (1.0 - g.value) < occlusion_thresh)
    P = tp / (tp + fp) if tp + fp else None
    R = tp / (tp + fn) if tp + fn else None
    F = (2 * P * R / (P + R) if P + R > 0 else 0.0) if P is not None and R is not None else None
    return {"tp": tp, "fp": fp, "fn": fn, "precision": P, "recall": R, "f_score": F, "views": n_views}


def _write_annos(
    root: Path, seq_name: str, view: int, detections: SequenceABC[tuple[str, Transform, float]]
) -> None:
    (root / seq_name).mkdir(parents=True, exist_ok=True)
    write_anno(
        root / seq_name / f"view_{view:03d}.anno",
        [AnnoEntry(name=m, value=float(np.clip(c, 0.0, 1.0)), T_cam_obj=T) for m, T, c in detections],
    )


def _write_gt_annos(root: Path, seq_name: str, view: int, gt: FrameGroundTruth) -> None:
    (root / seq_name).mkdir(parents=True, exist_ok=True)
    write_anno(
        root / seq_name / f"view_{view:03d}.anno",
        [
            AnnoEntry(name=g.model, value=g.visible_fraction, T_cam_obj=g.T_cam_obj)
            for g in gt.objects
            if g.in_database
        ],
    )


# ------------------------------------------------------------------------------- runs
@dataclass(frozen=True, slots=True, kw_only=True)
class _Plan:
    set_name: str
    seed: int
    frames: int


def _plan(quick: bool, seed: int) -> list[_Plan]:
    if quick:
        return [
            _Plan(set_name="static", seed=seed * 100, frames=3),
            _Plan(set_name="dynamic", seed=seed * 100 + 1, frames=3),
        ]
    gen = np.random.default_rng(np.random.SeedSequence([int(seed), 62]))
    out = [_Plan(set_name="static", seed=seed * 100 + i, frames=int(gen.integers(7, 13))) for i in range(5)]
    out += [
        _Plan(set_name="dynamic", seed=seed * 100 + 50 + i, frames=int(gen.integers(12, 17)))
        for i in range(3)
    ]
    return out


def camera_detections(est: SceneEstimate, T_world_cam: Transform) -> list[tuple[str, Transform, float]]:
    """(model, T_cam_obj, confidence) of the estimates that carry a pose, in the camera at ``T_world_cam``."""
    T_cam_world = invert(T_world_cam)
    return [
        (o.model, T_cam_world @ np.asarray(o.T_world_obj), float(o.confidence))
        for o in est.objects
        if o.T_world_obj is not None
    ]


@dataclass(slots=True)
class _Record:
    """Per pipeline: scores and step times of every intermediate result, by set and view number."""

    scores: dict[str, list[list[FrameScore]]]
    ms: dict[str, list[list[float]]]
    cpu_ms: dict[str, list[list[float]]]


def _run_sequence(
    seq: Sequence,
    recognizers: dict[str, Any],
    records: dict[str, _Record],
    set_name: str,
    centroids: dict[str, FloatArray],
    anno_root: Path,
) -> list[dict[int, int]] | None:
    """Run every recogniser over ``seq``; return its :func:`views_at_place` table."""
    from mvrec.pipelines.featint import camera_pose_of

    gts = seq.ground_truth or ()
    steps = list(seq.steps())
    places = views_at_place(gts)
    for view, gt in enumerate(gts):
        _write_gt_annos(anno_root / "ground_truth", seq.name, view, gt)
    for name, rec in recognizers.items():
        rec.reset()
        scores: list[FrameScore] = []
        times: list[float] = []
        cpu: list[float] = []
        for view, ((_, frames), gt) in enumerate(zip(steps, gts, strict=True)):
            t0, c0 = time.perf_counter(), time.process_time()
            est = rec.step(frames)
            times.append(1e3 * (time.perf_counter() - t0))
            cpu.append(1e3 * (time.process_time() - c0))
            dets = camera_detections(est, camera_pose_of(frames[0]))
            scores.append(score_frame([(m, T) for m, T, _ in dets], gt, centroids))
            _write_annos(anno_root / name, seq.name, view, dets)
            stages = getattr(rec, "timings", None)
            if stages:
                write_times(
                    anno_root / name / seq.name / f"view_{view:03d}.times",
                    [(1e3 * sec, stage) for stage, sec in stages[-1].items()],
                )
        records[name].scores.setdefault(set_name, []).append(scores)
        records[name].ms.setdefault(set_name, []).append(times)
        records[name].cpu_ms.setdefault(set_name, []).append(cpu)
    return places


def _ms_by_views(runs: list[list[float]], window: int = TIME_VIEWS) -> dict[str, float | None]:
    """Median ms per step by the number of views in the memory (1 … window; later views count as window).

    Medians, not means: the machines are shared, and one frame slowed by another job should not
    move the figure."""
    buckets: dict[int, list[float]] = {k: [] for k in range(1, window + 1)}
    for times in runs:
        for i, ms in enumerate(times):
            buckets[min(i + 1, window)].append(ms)
    return {str(k): (float(np.median(v)) if v else None) for k, v in buckets.items()}


def _f_by_views(runs: list[list[FrameScore]]) -> list[float | None]:
    n = max((len(r) for r in runs), default=0)
    return [summarise([r[k] for r in runs if len(r) > k])["f_score"] for k in range(n)]


def _save(fig: Any, path: Path) -> str:
    """Lay out, write (100 dpi) and close a matplotlib figure; return its path."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return str(path)


def _plots(out_dir: Path, stem: str, report: dict[str, Any]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    out_dir.mkdir(parents=True, exist_ok=True)
    styles = {
        "single_view": ("-.", "C2", "single view"),
        "hypothesis_projection": ("--", "C3", "hypothesis projection"),
        "featint": ("-", "C0", "featint"),
    }
    sets = [s for s in ("static", "dynamic") if any(report["f_score_by_views"][p].get(s) for p in PIPELINES)]
    fig, axes = plt.subplots(1, max(len(sets), 1), figsize=(5 * max(len(sets), 1), 3.8), squeeze=False)
    for ax, s in zip(axes[0], sets, strict=False):
        for p in PIPELINES:
            ys = report["f_score_by_views"][p].get(s, [])
            xs = [i + 1 for i, y in enumerate(ys) if y is not None]
            ls, c, lab = styles[p]
            ax.plot(xs, [y for y in ys if y is not None], ls, color=c, marker="o", ms=3, label=lab)
        ax.set_xlabel("number of views observed")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("f-score")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.set_title(f"{s} tabletops (cf. paper Fig. 4)", fontsize=10)
        ax.legend(loc="lower right", fontsize=8)
    p1 = _save(fig, out_dir / f"{stem}_fscore_by_views.png")
    fig, ax = plt.subplots(figsize=(5, 3.8))
    for p in PIPELINES:
        d = report["ms_by_views_all"][p]
        xs = [int(k) for k, v in d.items() if v is not None]
        ls, c, lab = styles[p]
        ax.plot(xs, [d[str(k)] / 1e3 for k in xs], ls, color=c, marker="o", ms=3, label=lab)
    ax.set_xlabel("number of views observed (featint memory, T = 10)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("time per frame (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("computation time (cf. paper Fig. 4d, Table III)", fontsize=10)
    out = [p1, _save(fig, out_dir / f"{stem}_time_by_views.png")]
    by_place = report.get("recall_by_views_at_place", {})
    if sets and by_place:
        fig, axes = plt.subplots(1, len(sets), figsize=(5 * len(sets), 3.8), squeeze=False)
        width = 0.8 / len(PIPELINES)
        for ax, s in zip(axes[0], sets, strict=False):
            for k, p in enumerate(PIPELINES):
                vals = [by_place[p][s][b]["recall"] for b in PLACE_BUCKETS]
                _, c, lab = styles[p]
                xb = [i + (k - 1) * width for i in range(len(PLACE_BUCKETS))]
                ax.bar(xb, [v if v is not None else 0.0 for v in vals], width, color=c, label=lab)
            ns = [by_place["featint"][s][b]["n"] for b in PLACE_BUCKETS]
            ax.set_xticks(range(len(PLACE_BUCKETS)))
            ax.set_xticklabels([f"{b}\n({n} object views)" for b, n in zip(PLACE_BUCKETS, ns, strict=True)])
            ax.set_xlabel("views in which the object was visible at its current place")
            ax.set_ylabel("recall")
            ax.set_ylim(0, 1.02)
            ax.grid(alpha=0.3, axis="y")
            ax.set_title(f"{s} tabletops: recall by views at the object's place", fontsize=10)
            ax.legend(loc="upper left", fontsize=8)
        out.append(_save(fig, out_dir / f"{stem}_recall_by_place.png"))
    return out


def _load_models(models_dir: str | None, quick: bool, units: str = "m") -> list[ObjectModel]:
    if models_dir is None:
        from mvrec.sim.featint_scenes import featint_models

        return list(featint_models(0))[: 4 if quick else None]
    from mvrec.pipelines.featint import models_for_bench

    found = list(models_for_bench(models_dir, units=units))
    meshes = [m for m in found if isinstance(m, ObjectModel) and m.mesh is not None]
    if len(meshes) < 2:
        raise InputError(
            f"the simulated tables need at least two mesh models (PLY/OBJ with faces) to render; "
            f"found {len(meshes)} among {len(found)} model files",
            source=str(models_dir),
        )
    return meshes


def bench_featint(
    *,
    quick: bool,
    seed: int,
    models_dir: str | None,
    json_path: str,
    progress: Progress | None = None,
    units: str = "m",
) -> dict[str, Any]:
    """Run the §IV experiment and write the figures of ``mvrec bench featint`` as JSON.

    Parameters
    ----------
    quick : bool
        The first four database models, one static and one dynamic sequence of 3 views at
        320 × 240, training views at 320 × 240 (for tests, < 60 s); otherwise all eight models, 5 static sequences of 7–12 views and 3 dynamic ones of 12–16 views at
        640 × 480.
    seed : int
        Seed of the sequences (layouts, camera paths, events, noise) and of RANSAC.
    models_dir : str, optional
        A folder of model meshes (PLY/OBJ) replacing the simulated object set.
    json_path : str
        Where the JSON goes; the plots, the ``.anno`` files (``<stem>_anno/``) and the model
        descriptor cache (``<stem>_cache/``, keyed by content hash) go beside it.
    progress : callable(done, total), optional
        Called after every sequence.
    units : {"m", "mm"}, default "m"
        Units of the files of ``models_dir``.

    Returns
    -------
    dict
        Per pipeline (``single_view``, ``hypothesis_projection``, ``featint``) and set
        (``static``, ``dynamic``): ``precision``, ``recall``, ``f_score``,
        ``rot_err_deg_mean``, ``trans_err_mm_mean``; ``featint.ms_per_frame_by_views`` (median wall ms)
        (``"1"`` … ``"10"``); ``v4r_recognition_rate`` per pipeline and set;
        ``f_score_by_views``; ``recall_by_views_at_place`` (per pipeline and set, buckets
        ``"1"``, ``"2"``, ``"3+"`` of ``{"recall", "n"}``); ``multiview_recall_bound`` (per set,
        ``{"recall", "gain_over_single_view"}``); ``totals``; ``ms_by_views_all`` and ``cpu_ms_per_frame_by_views``
        (process CPU time, all threads) for every pipeline; ``plots``; ``settings``.  Also
        written to ``json_path``.

    Raises
    ------
    InputError
        On a bad seed, an unusable models folder or a JSON path that cannot be written.
    """
    check_seed(seed)
    out_json = Path(json_path)
    try:
        out_json.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder for the JSON ({exc})", source=str(json_path)) from None
    from mvrec.pipelines.featint import FeatIntConfig, build_database, make_recognizer
    from mvrec.sim.featint_scenes import featint_tabletop_run

    width, height = (320, 240) if quick else (640, 480)
    models = _load_models(models_dir, quick, units)
    centroids = {m.name: model_centroid(m) for m in models}
    t_db = time.perf_counter()
    database = build_database(
        models, quick=quick, seed=int(seed), cache_dir=str(out_json.parent / f"{out_json.stem}_cache")
    )
    db_seconds = time.perf_counter() - t_db
    config = FeatIntConfig()
    recognizers = {name: make_recognizer(name, database, config=config, rng=int(seed)) for name in PIPELINES}
    records = {name: _Record(scores={}, ms={}, cpu_ms={}) for name in PIPELINES}
    anno_root = out_json.parent / f"{out_json.stem}_anno"
    if anno_root.exists():
        import shutil

        shutil.rmtree(anno_root)
    plan = _plan(quick, int(seed))
    places: dict[str, list[list[dict[int, int]] | None]] = {"static": [], "dynamic": []}
    seq_info = []
    for i, p in enumerate(plan):
        sc = featint_tabletop_run(
            models, frames=p.frames, seed=p.seed, dynamic=p.set_name == "dynamic", width=width, height=height
        )
        seq = sc.simulate()
        seq = Sequence(
            frames=seq.frames,
            ground_truth=seq.ground_truth,
            events=seq.events,
            models=seq.models,
            name=f"{p.set_name}_{i:02d}",
        )
        places[p.set_name].append(_run_sequence(seq, recognizers, records, p.set_name, centroids, anno_root))
        seq_info.append(
            {
                "name": seq.name,
                "set": p.set_name,
                "views": p.frames,
                "seed": p.seed,
                "events": len(seq.events),
            }
        )
        if progress is not None:
            progress(i + 1, len(plan))
    report: dict[str, Any] = {}
    keys = ("precision", "recall", "f_score", "rot_err_deg_mean", "trans_err_mm_mean")
    totals: dict[str, Any] = {}
    v4r: dict[str, Any] = {}
    for name in PIPELINES:
        report[name] = {}
        totals[name] = {}
        v4r[name] = {}
        for s in ("static", "dynamic"):
            flat = [x for run in records[name].scores.get(s, []) for x in run]
            summ = summarise(flat)
            report[name][s] = {k: summ[k] for k in keys}
            totals[name][s] = {k: summ[k] for k in ("tp", "fp", "fn", "total_precision", "total_recall")}
    for name in PIPELINES:
        for s in ("static", "dynamic"):
            gt_dir = anno_root / "ground_truth"
            sub_gt = anno_root / "_v4r" / s / "gt"
            sub_res = anno_root / "_v4r" / s / name
            _link_set(gt_dir, sub_gt, s)
            _link_set(anno_root / name, sub_res, s)
            v4r[name][s] = recognition_rate_v4r(sub_res, sub_gt, centroids)
    all_ms = {
        name: [t for s in ("static", "dynamic") for t in records[name].ms.get(s, [])] for name in PIPELINES
    }
    report["featint"]["ms_per_frame_by_views"] = _ms_by_views(all_ms["featint"])
    all_cpu = {
        name: [t for s in ("static", "dynamic") for t in records[name].cpu_ms.get(s, [])]
        for name in PIPELINES
    }
    report["cpu_ms_per_frame_by_views"] = {name: _ms_by_views(all_cpu[name]) for name in PIPELINES}
    report["v4r_recognition_rate"] = v4r
    report["recall_by_views_at_place"], report["multiview_recall_bound"] = _by_place(records, places, report)
    report["totals"] = totals
    report["f_score_by_views"] = {
        name: {s: _f_by_views(records[name].scores.get(s, [])) for s in ("static", "dynamic")}
        for name in PIPELINES
    }
    report["ms_by_views_all"] = {name: _ms_by_views(all_ms[name]) for name in PIPELINES}
    report["ms_per_frame_mean"] = {
        name: float(np.mean([t for run in all_ms[name] for t in run])) for name in PIPELINES
    }
    report["sequences"] = seq_info
    report["settings"] = {
        "quick": bool(quick),
        "seed": int(seed),
        "image": [width, height],
        "models": [m.name for m in models],
        "models_dir": models_dir,
        "models_units": units,
        "database_seconds": db_seconds,
        "config": config.to_json(),
        "tp_distance_m": TP_DISTANCE,
        "min_visible_fraction": MIN_VISIBLE_FRACTION,
        "anno_dir": str(anno_root),
    }
    report["plots"] = _plots(out_json.parent, out_json.stem, report)
    try:
        out_json.write_text(json.dumps(report, indent=2))
    except OSError as exc:
        raise InputError(f"cannot write the JSON ({exc})", source=str(json_path)) from None
    return report


def _by_place(
    records: dict[str, _Record],
    places: dict[str, list[list[dict[int, int]] | None]],
    report: dict[str, Any],
) -> tuple[dict[str, Any], dict[str, Any]]:
    """``recall_by_views_at_place`` per pipeline and set, and the multi-view bound per set.

    ``places`` holds per set one :func:`views_at_place` table per sequence (None: no world poses).
    """
    by_place: dict[str, Any] = {}
    bound: dict[str, Any] = {}
    for s in ("static", "dynamic"):
        runs = {
            name: [
                (sc, pl)
                for sc, pl in zip(records[name].scores.get(s, []), places[s], strict=True)
                if pl is not None
            ]
            for name in PIPELINES
        }
        for name in PIPELINES:
            by_place.setdefault(name, {})[s] = recall_by_views_at_place(runs[name])
        R = multiview_recall_bound(runs["single_view"])
        sv = report["single_view"][s]["recall"]
        bound[s] = {
            "recall": R,
            "gain_over_single_view": R - sv if R is not None and sv is not None else None,
        }
    return by_place, bound


def _link_set(src_root: Path, dst_root: Path, set_name: str) -> None:
    """Copy the sequences of one set (folders named ``<set>_NN``) from ``src_root`` to ``dst_root``."""
    import shutil

    dst_root.mkdir(parents=True, exist_ok=True)
    for d in sorted(src_root.glob(f"{set_name}_*")):
        if d.is_dir():
            shutil.copytree(d, dst_root / d.name, dirs_exist_ok=True)


def run_featint_demo(
    out_dir: str | os.PathLike[str], *, seed: int = 0, progress: Progress | None = None
) -> str:
    """The featint part of ``mvrec demo``: a small static tabletop, featint against single view.

    A 5-view ``tabletop_static`` sequence at 640 × 480 (database from eight 320 × 240 training
    views per model) is recognised by both pipelines; the
    f-score after each view is plotted in ``out_dir/featint_demo.png`` and the comparison
    returned as printable text.
    """
    from mvrec.pipelines.featint import FeatIntConfig, build_database, camera_pose_of, make_recognizer
    from mvrec.sim.featint_scenes import featint_models, featint_tabletop_run

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    models = list(featint_models(0))
    centroids = {m.name: model_centroid(m) for m in models}
    database = build_database(models, quick=True, seed=int(seed))
    seq = featint_tabletop_run(
        models, frames=5, seed=int(seed), dynamic=False, width=640, height=480
    ).simulate()
    config = FeatIntConfig()
    rows: dict[str, list[FrameScore]] = {}
    ms: dict[str, float] = {}
    names = ("single_view", "featint")
    for k, name in enumerate(names):
        rec = make_recognizer(name, database, config=config, rng=int(seed))
        scores = []
        t0 = time.perf_counter()
        for (_, frames), gt in zip(seq.steps(), seq.ground_truth or (), strict=True):
            est = rec.step(frames)
            dets = camera_detections(est, camera_pose_of(frames[0]))
            scores.append(score_frame([(m, T) for m, T, _ in dets], gt, centroids))
        ms[name] = 1e3 * (time.perf_counter() - t0) / max(len(scores), 1)
        rows[name] = scores
        if progress is not None:
            progress(k + 1, len(names))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for name, ls in zip(names, ("-.", "-"), strict=True):
        f = [_f_of(s) for s in rows[name]]
        ax.plot(
            [i + 1 for i, v in enumerate(f) if v is not None],
            [v for v in f if v is not None],
            ls,
            marker="o",
            label=name.replace("_", " "),
        )
    from matplotlib.ticker import MaxNLocator

    ax.set_xlabel("view")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("f-score")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("featint vs single view, one static tabletop", fontsize=10)
    fig.tight_layout()
    plot = out / "featint_demo.png"
    fig.savefig(plot, dpi=100)
    plt.close(fig)
    lines = [
        f"featint (accumulated correspondences, T = 10) vs single view: {len(seq)} views of a static tabletop"
    ]
    for name in names:
        s = summarise(rows[name])

        def fmt(v: float | None) -> str:
            return "  –  " if v is None else f"{v:5.2f}"

        lines.append(
            f"  {name:<12} precision {fmt(s['precision'])}  recall {fmt(s['recall'])}  "
            f"f-score {fmt(s['f_score'])}  {ms[name]:7.0f} ms/frame"
        )
    lines.append(f"  plot: {plot}")
    return "\n".join(lines)
