"""The odometry HMM paper's evaluation (§III) in the simulator: ``mvrec bench odometry``.

* **floor_circle runs** (§III-B): every database object is circled from at least four random
  starts (5–30 frames each, 0.35 ± 0.1 m/s, 1.5 m, odometry drift), plus one full circle
  (31 frames: 12° apart at 0.35 m/s, the last one a full turn from the first).  Each run is
  rendered once and fed to both the HMM recogniser and the single-view baseline.  The estimate
  scored is that of the track within 0.5 m of the object (none: a miss).  After the
  n-th observation it is *object-correct* when its model is the true one, and
  *orientation-correct* when moreover it has an aspect within ±22.5° (half the database spacing)
  of the true aspect — the camera's azimuth in the object's frame.  Aspects that a model's
  symmetries make identical count as the same (a rotationally symmetric bin has no
  orientation to get wrong; a box's half-turn about its vertical axis gives the same view);
  ``strict`` figures without symmetries are reported too.  Rates are over the runs that have
  at least n observations (paper Fig. 4).
* **floor_multi** (§III-D): five objects, one full circle around them; the number of tracks
  alive at the end (seen at least 3 times), identity switches (at each step the estimates
  are matched one-to-one to the visible true objects within 0.5 m; a switch is a true object
  whose matched track id changes), and how many objects the final estimates recognise.
* **timing**: median seconds of ``Recognizer.step`` per frame (segmentation, VFH, kNN,
  tracking, HMM; rendering excluded).

Every distance here is between an estimate's ``T_world_obj`` translation and the true object's
**model origin**, like with like: the recognisers report the model origin (the cluster
centroid less the view's training-centroid offset, :mod:`mvrec.pipelines.odometry_hmm`), not
the cluster centroid.  So an object recognised with a wrong aspect can land beyond the 0.5 m
(by up to twice its view offset; a person's visible surface is 0.3 m off its origin) and
count as a miss.

References
----------
Odometry HMM paper §III-A–D, Fig. 4 and 6; DESIGN §4.3.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from mvrec._typing import Transform
from mvrec.data import ModelDatabase, ObjectModel, Sequence
from mvrec.data.frame import FrameGroundTruth
from mvrec.errors import InputError
from mvrec.eval.featint import MIN_VISIBLE_FRACTION, FrameScore
from mvrec.geometry import CameraIntrinsics
from mvrec.pipelines.odometry_hmm import OdometryHmmConfig, OdometryHmmRecognizer, SingleViewVfhRecognizer
from mvrec.pipelines.vfh_aspects import AspectDatabase, learn_aspects
from mvrec.sim.odometry_runs import (
    CIRCLE_DT,
    SPEED_RANGE,
    floor_circle_run,
    odometry_models,
    scenario_floor_multi,
)

__all__ = [
    "MATCH_DISTANCE",
    "ORIENTATION_TOLERANCE",
    "OdometryRun",
    "aspect_error",
    "bench_odometry",
    "oriented_share",
    "run_odometry_demo",
    "score_aspect_frame",
    "true_aspect",
]

Progress = Callable[[int, int], None]

#: Half the spacing of the 8-view database (radians, 22.5°).
ORIENTATION_TOLERANCE = math.pi / 8
#: Largest distance between an estimate and the true object it stands for (metres): the bench's
#: 0.5 m, the estimate's origin being inferred from a cluster's centroid, not a registered pose.
#: Both sides are model origins; the bench measures it horizontally, :func:`score_aspect_frame`
#: in 3-D (for frames whose up is not known).
MATCH_DISTANCE = 0.5
#: Frames of a full-circle run: 31 frames 12° apart span 360°.
FULL_CIRCLE_FRAMES = 31


def true_aspect(T_world_obj: np.ndarray, T_world_cam: np.ndarray) -> float:
    """Azimuth of the camera in the object's frame (radians): the view convention of the database."""
    d = T_world_obj[:3, :3].T @ (T_world_cam[:3, 3] - T_world_obj[:3, 3])
    return math.atan2(float(d[1]), float(d[0]))


def _equivalent_yaws(model: ObjectModel) -> tuple[list[float], bool]:
    """Yaws of the model's symmetries that keep its vertical axis (and whether one is continuous)."""
    yaws = [0.0]
    for S in model.symmetries_discrete:
        R = np.asarray(S)[:3, :3]
        if abs(R[2, 2] - 1.0) < 1e-6:
            yaws.append(math.atan2(R[1, 0], R[0, 0]))
    cont = any(abs(abs(s.axis[2]) - 1.0) < 1e-6 for s in model.symmetries_continuous)
    return yaws, cont


def aspect_error(estimated: float, true: float, model: ObjectModel | None = None) -> float:
    """Smallest angle (radians) between two aspects, modulo the model's vertical symmetries."""
    yaws, cont = ([0.0], False) if model is None else _equivalent_yaws(model)
    if cont:
        return 0.0
    return min(abs(math.remainder(estimated - (true + y), 2 * math.pi)) for y in yaws)


def score_aspect_frame(
    detections: SequenceABC[tuple[str, Transform, float | None]],
    gt: FrameGroundTruth,
    models: dict[str, ObjectModel],
) -> FrameScore:
    """Score one step of a VFH pipeline against the ground truth of its frame.

    Parameters
    ----------
    detections : sequence of (model, T_cam_obj, aspect angle)
        The estimates, in the frame's camera (aspect in radians, the database's convention;
        None when unknown).
    gt : FrameGroundTruth
    models : dict of model name to ObjectModel
        For the true objects' vertical symmetries.

    Returns
    -------
    FrameScore
        Estimates and true database objects are paired one to one (Hungarian) by the 3-D
        distance between the estimate's translation and the true model origin (both model
        origins: the VFH recognisers report the origin, :mod:`mvrec.pipelines.odometry_hmm`),
        at most :data:`MATCH_DISTANCE`, whatever their models.  TP: paired with an object of
        its model that is at least :data:`~mvrec.eval.featint.MIN_VISIBLE_FRACTION` visible (one that is
        less visible: neither TP nor FP); every other estimate is an FP; FN: the counted objects
        without a TP.  ``rot_err_deg`` holds the TPs' aspect errors (:func:`aspect_error`, modulo
        the model's vertical symmetries, degrees; NaN without an aspect), ``trans_err_mm`` their
        distances (origin to origin, millimetres).
    """
    objs = [g for g in gt.objects if g.in_database]
    counted = {g.instance_id for g in objs if g.visible_fraction >= MIN_VISIBLE_FRACTION}
    tp = fp = 0
    rot: list[float] = []
    trans: list[float] = []
    found: set[int] = set()
    if detections and objs:
        P = np.array([np.asarray(T)[:3, 3] for _, T, _ in detections])
        Q = np.array([np.asarray(g.T_cam_obj)[:3, 3] for g in objs])  # model origins
        D = np.linalg.norm(P[:, None] - Q[None], axis=2)
        rows, cols = linear_sum_assignment(np.where(D <= MATCH_DISTANCE, D, 1e6))
        pairs = {int(i): int(j) for i, j in zip(rows, cols, strict=True) if D[i, j] <= MATCH_DISTANCE}
    else:
        pairs = {}
    for i, (name, _, aspect) in enumerate(detections):
        j = pairs.get(i)
        if j is None or objs[j].model != name:
            fp += 1
            continue
        g = objs[j]
        if g.instance_id not in counted:
            continue
        tp += 1
        found.add(g.instance_id)
        true = true_aspect(np.asarray(g.T_cam_obj), np.eye(4))
        rot.append(
            float("nan") if aspect is None else math.degrees(aspect_error(aspect, true, models.get(name)))
        )
        trans.append(1e3 * float(D[i, j]))
    return FrameScore.of(tp, fp, found, counted, rot, trans)


def oriented_share(score: FrameScore) -> float | None:
    """Of the objects to find in one step, the share found with their aspect within ±22.5°.

    ``score`` is a :func:`score_aspect_frame` result; an aspect error of at most
    :data:`ORIENTATION_TOLERANCE` (the odometry bench's) counts, NaN (no aspect) does not.
    None when no object was to be found.
    """
    if not score.counted:
        return None
    limit = math.degrees(ORIENTATION_TOLERANCE) + 1e-9
    return sum(1 for e in score.rot_err_deg if e <= limit) / len(score.counted)


@dataclass(frozen=True, slots=True, kw_only=True)
class OdometryRun:
    """Per-observation outcome of one floor_circle run for one recogniser."""

    model: str
    n_frames: int
    object_correct: tuple[bool, ...]
    orientation_correct: tuple[bool, ...]
    orientation_strict: tuple[bool, ...]


def _score_run(
    estimates: list[Any], seq: Sequence, model: ObjectModel
) -> tuple[list[bool], list[bool], list[bool]]:
    obj, ori, strict = [], [], []
    for est, frame, gt in zip(estimates, seq.frames, seq.ground_truth or (), strict=True):
        g = gt.objects[0]
        # The estimate of the track at the object's place (odometry ≈ world: the drift is a
        # few centimetres over a run); none within 0.5 m counts as a miss.
        p = np.asarray(g.T_world_obj)[:2, 3]
        near = [
            (float(np.linalg.norm(np.asarray(o.T_world_obj)[:2, 3] - p)), o)
            for o in est.objects
            if o.T_world_obj is not None
        ]
        best = min(near, key=lambda x: x[0])[1] if near and min(d for d, _ in near) <= 0.5 else None
        if best is None:
            obj.append(False)
            ori.append(False)
            strict.append(False)
            continue
        # the right model is object-correct with or without an aspect (as score_aspect_frame
        # counts it); an estimate without an aspect has no orientation to be right about
        ok = best.model == model.name
        obj.append(ok)
        if best.aspect_angle is None:
            ori.append(False)
            strict.append(False)
            continue
        a_true = true_aspect(np.asarray(g.T_world_obj), np.asarray(frame.T_world_cam))
        ori.append(ok and aspect_error(best.aspect_angle, a_true, model) <= ORIENTATION_TOLERANCE + 1e-9)
        strict.append(ok and aspect_error(best.aspect_angle, a_true) <= ORIENTATION_TOLERANCE + 1e-9)
    return obj, ori, strict


def _curve(runs: list[OdometryRun], attr: str, n_max: int) -> list[float]:
    out = []
    for n in range(1, n_max + 1):
        vals = [getattr(r, attr)[n - 1] for r in runs if r.n_frames >= n]
        out.append(float(np.mean(vals)) if vals else float("nan"))
    return out


def _run_both(
    seq: Sequence, hmm: OdometryHmmRecognizer, single: SingleViewVfhRecognizer
) -> tuple[list[Any], list[Any]]:
    hmm.reset()
    single.reset()
    a, b = [], []
    for _, frames in seq.steps():
        a.append(hmm.step(frames))
        b.append(single.step(frames))
    return a, b


def _multi(
    db: AspectDatabase, config: OdometryHmmConfig, frames: int, seed: int, width: int, height: int
) -> tuple[dict[str, Any], dict[str, Any]]:
    sc = scenario_floor_multi(frames=frames, seed=seed, width=width, height=height)
    seq = sc.simulate()
    rec = OdometryHmmRecognizer(db, config=config, rng=seed)
    last_track: dict[int, int] = {}
    switches = 0
    estimates = []
    for (_, frames_t), gt in zip(seq.steps(), seq.ground_truth or (), strict=True):
        est = rec.step(frames_t)
        estimates.append(est)
        # Match this step's estimates to the visible true objects (Hungarian, ≤ 0.5 m apart);
        # an object whose matched track id changes is an identity switch.
        objs = [g for g in gt.objects if g.visible_fraction >= 0.05]
        ests = [o for o in est.objects if o.T_world_obj is not None]
        if not objs or not ests:
            continue
        P = np.array([np.asarray(g.T_world_obj)[:2, 3] for g in objs])
        Q = np.array([np.asarray(o.T_world_obj)[:2, 3] for o in ests])
        D = np.linalg.norm(P[:, None] - Q[None], axis=2)
        for i, j in zip(*linear_sum_assignment(np.where(D <= 0.5, D, 1e6)), strict=True):
            if D[i, j] > 0.5:
                continue
            iid, tid = objs[i].instance_id, ests[j].track_id
            if iid in last_track and last_track[iid] != tid:
                switches += 1
            last_track[iid] = tid
    final = {tr.track_id: tr for tr in rec.tracker.tracks if tr.hits >= 3}
    truth = [(g.model, np.asarray(g.T_world_obj)[:3, 3]) for g in (seq.ground_truth or ())[-1].objects]
    recognised = 0
    last_est: dict[int, Any] = {}
    for e in estimates:
        for o in e.objects:
            last_est[o.track_id] = o
    for name, p in truth:
        # The final estimate of each track (its model origin) against the true origin.
        near = [
            (float(np.linalg.norm(np.asarray(last_est[tid].T_world_obj)[:2, 3] - p[:2])), tid)
            for tid in final
            if tid in last_est and last_est[tid].T_world_obj is not None
        ]
        if near:
            d, tid = min(near)
            if d <= 0.5 and tid in last_est and last_est[tid].model == name:
                recognised += 1
    traj = np.array([f.T_odom_cam[:3, 3] for f in seq.frames if f.T_odom_cam is not None])
    plot = {
        "robot": traj,
        "tracks": {tid: tr.position for tid, tr in final.items()},
        "truth": truth,
        "labels": {tid: last_est[tid].model for tid in final if tid in last_est},
    }
    return (
        {"objects": len(truth), "tracks": len(final), "id_switches": switches, "recognised": recognised},
        plot,
    )


def _plots(out_dir: Path, report: dict[str, Any], multi_plot: dict[str, Any]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    n = np.arange(1, len(report["hmm"]["object"]) + 1)
    fig, ax = plt.subplots(figsize=(6, 4))
    for key, style in (("single", "--"), ("hmm", "-")):
        lab = "single view" if key == "single" else "HMM"
        ax.plot(n, 100 * np.array(report[key]["object"]), style, color="C0", label=f"object, {lab}")
        ax.plot(n, 100 * np.array(report[key]["orientation"]), style, color="C3", label=f"orientation, {lab}")
    ax.set_xlabel("number of observations")
    ax.set_ylabel("recognition rate (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title("floor_circle: recognition vs observations (cf. paper Fig. 4)", fontsize=10)
    p1 = out_dir / "odometry_recognition_rate.png"
    fig.tight_layout()
    fig.savefig(p1, dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 5))
    r = multi_plot["robot"]
    ax.plot(r[:, 0], r[:, 1], "k-", lw=1, label="robot (odometry)")
    for name, p in multi_plot["truth"]:
        ax.plot(p[0], p[1], "o", color="red", ms=8)
        ax.annotate(name, (p[0], p[1]), fontsize=7, xytext=(4, -10), textcoords="offset points")
    for i, (tid, p) in enumerate(multi_plot["tracks"].items()):
        ax.plot(p[0], p[1], "x", color=f"C{i % 10}", ms=10, mew=2)
        ax.annotate(
            f"#{tid} {multi_plot['labels'].get(tid, '?')}",
            (p[0], p[1]),
            fontsize=7,
            xytext=(4, 4),
            textcoords="offset points",
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("floor_multi: true objects (o), tracks (x) (cf. paper Fig. 6)", fontsize=9)
    ax.grid(alpha=0.3)
    p2 = out_dir / "odometry_multi_map.png"
    fig.tight_layout()
    fig.savefig(p2, dpi=100)
    plt.close(fig)
    return [str(p1), str(p2)]


def bench_odometry(
    *,
    quick: bool = False,
    rng: int = 0,
    out_dir: str | os.PathLike[str] | None = None,
    config: OdometryHmmConfig | None = None,
    cache_dir: str | None = None,
    progress: Progress | None = None,
    runs_per_object: int = 4,
    image_size: tuple[int, int] = (640, 480),
    multi_frames: int = 40,
) -> dict[str, Any]:
    """Run the §III experiments and return the figures of ``mvrec bench odometry``.

    Parameters
    ----------
    quick : bool, default False
        3 objects, one 6-frame run and one full circle each, at 320 × 240 (with
        ``pixel_stride=1``, the same point density); floor_multi with 12 frames.  For tests.
        The full run: 20 objects × (4 random runs + 1 full circle) at 640 × 480, floor_multi
        with 40 frames.
    rng : int, default 0
        Seed of everything (run parameters, odometry drift, sensor noise, RANSAC).
    out_dir : path-like, optional
        Where to save the two PNG plots; None saves none.
    config : OdometryHmmConfig, optional
        Recogniser configuration (default: the pipeline's defaults).
    cache_dir : str, optional
        Descriptor cache of the aspect database (:class:`mvrec.data.ModelDatabase`).
    progress : callable(done, total), optional
    runs_per_object, image_size, multi_frames : int, (int, int), int
        The full run's random runs per object (default 4, the paper's "at least four"), image
        size (default 640 × 480; the pixel stride of ``config`` applies on top) and floor_multi
        frames (default 40).  Ignored with ``quick``.

    Returns
    -------
    dict
        ``single`` / ``hmm``: ``object`` and ``orientation`` rates per number of observations;
        ``full_circle``; ``multi``; ``ms_per_frame_median``; plus ``strict_orientation``,
        ``runs``, ``plots``, ``settings``.
    """
    if isinstance(rng, bool) or not isinstance(rng, int | np.integer) or rng < 0:
        raise InputError(f"rng (seed) must be an integer ≥ 0; got {rng!r}", source="seed")
    seed = int(rng)
    base = OdometryHmmConfig() if config is None else config
    if quick:
        width, height = 320, 240
        cfg = OdometryHmmConfig(**{**_fields(base), "pixel_stride": 1})
        models = [m for m in odometry_models(0) if m.name in ("monitor_00", "chair_00", "robot_00")]
        runs_per_model, n_range, multi_frames = 1, (6, 6), 12
    else:
        width, height = (int(v) for v in image_size)
        cfg = base
        models = list(odometry_models(0))
        runs_per_model, n_range = int(runs_per_object), (5, 30)
    f = 525.0 * width / 640.0
    K = CameraIntrinsics(fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)
    mdb = ModelDatabase(models=tuple(models), cache_dir=cache_dir)
    db = learn_aspects(
        models,
        intrinsics=K,
        segmentation=cfg.segmentation,
        pixel_stride=cfg.pixel_stride,
        database=mdb,
        rng=seed,
    )
    gen = np.random.default_rng(np.random.SeedSequence([seed, 45]))
    plan = []
    for m in models:
        for _ in range(runs_per_model):
            s = float(gen.uniform(*SPEED_RANGE)) * (1 if gen.random() < 0.5 else -1)
            plan.append((m, int(gen.integers(n_range[0], n_range[1] + 1)), s, False))
        plan.append((m, FULL_CIRCLE_FRAMES, 0.35 * (1 if gen.random() < 0.5 else -1), True))
    total = len(plan) + 1
    hmm = OdometryHmmRecognizer(db, config=cfg, rng=seed)
    single = SingleViewVfhRecognizer(db, config=cfg, rng=seed)
    runs_h: list[OdometryRun] = []
    runs_s: list[OdometryRun] = []
    full_h: list[OdometryRun] = []
    full_s: list[OdometryRun] = []
    for i, (m, n, speed, full) in enumerate(plan):
        sc = floor_circle_run(
            m,
            n_frames=n,
            start_angle=float(gen.uniform(0, 2 * math.pi)),
            speed=speed,
            object_yaw=float(gen.uniform(0, 2 * math.pi)),
            dt=CIRCLE_DT,
            seed=seed * 1000 + i,
            width=width,
            height=height,
        )
        seq = sc.simulate()
        est_h, est_s = _run_both(seq, hmm, single)
        for ests, sink, fsink in ((est_h, runs_h, full_h), (est_s, runs_s, full_s)):
            o, r, st = _score_run(ests, seq, m)
            run = OdometryRun(
                model=m.name,
                n_frames=n,
                object_correct=tuple(o),
                orientation_correct=tuple(r),
                orientation_strict=tuple(st),
            )
            (fsink if full else sink).append(run)
        if progress is not None:
            progress(i + 1, total)
    n_max = n_range[1]
    all_h, all_s = runs_h + full_h, runs_s + full_s
    multi, multi_plot = _multi(db, cfg, multi_frames, seed, width, height)
    if progress is not None:
        progress(total, total)
    timings = hmm.timings
    report: dict[str, Any] = {
        "single": {
            "object": _curve(all_s, "object_correct", n_max),
            "orientation": _curve(all_s, "orientation_correct", n_max),
        },
        "hmm": {
            "object": _curve(all_h, "object_correct", n_max),
            "orientation": _curve(all_h, "orientation_correct", n_max),
        },
        "full_circle": {
            "single_object": float(np.mean([r.object_correct[-1] for r in full_s])),
            "single_orientation": float(np.mean([r.orientation_correct[-1] for r in full_s])),
            "hmm_object": float(np.mean([r.object_correct[-1] for r in full_h])),
            "hmm_orientation": float(np.mean([r.orientation_correct[-1] for r in full_h])),
            "single_orientation_strict": float(np.mean([r.orientation_strict[-1] for r in full_s])),
            "hmm_orientation_strict": float(np.mean([r.orientation_strict[-1] for r in full_h])),
        },
        "multi": multi,
        "ms_per_frame_median": float(1e3 * np.median(timings)) if timings else float("nan"),
        "strict_orientation": {
            "single": _curve(all_s, "orientation_strict", n_max),
            "hmm": _curve(all_h, "orientation_strict", n_max),
        },
        "runs": {"random": len(runs_h), "full_circle": len(full_h), "objects": len(models)},
        "settings": {
            "quick": bool(quick),
            "seed": seed,
            "image": [width, height],
            "config": cfg.to_json(),
            "orientation_tolerance_deg": math.degrees(ORIENTATION_TOLERANCE),
        },
    }
    report["plots"] = [] if out_dir is None else _plots(Path(out_dir), report, multi_plot)
    return report


def _fields(cfg: OdometryHmmConfig) -> dict[str, Any]:
    from dataclasses import fields

    return {f.name: getattr(cfg, f.name) for f in fields(cfg)}


def run_odometry_demo(
    out_dir: str | os.PathLike[str], *, seed: int = 0, progress: Progress | None = None
) -> str:
    """The odometry-HMM part of ``mvrec demo``: the quick experiment, HMM against single view.

    Runs :func:`bench_odometry` with ``quick=True`` (3 objects, a 6-frame run and a full circle
    each at 320 × 240, and a 12-frame ``floor_multi`` run), saves its two plots in ``out_dir``
    and returns a printable comparison.
    """
    out = Path(out_dir)
    figures = bench_odometry(
        quick=True, rng=seed, out_dir=out, cache_dir=str(out / "cache"), progress=progress
    )
    fc, multi = figures["full_circle"], figures["multi"]
    runs = figures["runs"]
    lines = [
        f"odometry HMM viewpoint recognition ({runs['objects']} objects × 8 views, "
        f"{runs['full_circle']} full circles): recognised after a full circle",
        f"  single view   object {fc['single_object']:6.1%}   orientation {fc['single_orientation']:6.1%}",
        f"  HMM           object {fc['hmm_object']:6.1%}   orientation {fc['hmm_orientation']:6.1%}",
        f"  floor_multi: {multi['objects']} objects, {multi['tracks']} tracks, "
        f"{multi['id_switches']} identity switches; {figures['ms_per_frame_median']:.1f} ms per frame",
        "  plots: " + ", ".join(str(p) for p in figures["plots"]),
    ]
    return "\n".join(lines)
