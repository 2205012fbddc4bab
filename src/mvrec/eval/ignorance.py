"""The ignorance paper's evaluation (§5) in the simulator, and beyond it across views: ``mvrec bench ignorance``.

* **Sets** (§5): ``easy`` (14 office scenes) and ``hard`` (12 scenes, many unknown objects,
  heavy occlusion, objects cut by the border) from :mod:`mvrec.sim.office`, one view each;
  ``combined`` pools both.  The part histograms are learned from the 18 labelled training
  scenes (:func:`mvrec.pipelines.ignorance.train_ignorance`), each with up to
  :data:`mvrec.sim.office.TRAINING_LOOKALIKES` unknown desk objects behind the known ones (0 by
  default, as the paper; ``settings.scenes.training_lookalikes``).
* **Variants** (§5, the four systems): ``none`` (no knowledge of perceptual limitations),
  ``absent`` (occlusion and field of view, eq. 17–19), ``present`` (precision: area and distance,
  eq. 14–16) and ``full`` (both).  Each scene's views go once through the front end; the four
  variants fuse the same evidence (:meth:`IgnoranceRecognizer.observe` /
  :meth:`IgnoranceRecognizer.integrate`).
* **Counting** (§5, eq. 21–22), :func:`count_scene`: NO is the number of *visible known
  objects* — database objects with at least :data:`MIN_VISIBLE_FRACTION` of their pixels and
  :data:`MIN_VISIBLE_PX` pixels visible in some view so far.  An estimate naming a database model
  is *correct* when it is matched one-to-one (Hungarian, by distance) to a visible known object
  of that model whose origin lies within :func:`match_distance` of the estimate's; every other
  estimate naming a model is a *false positive* (a wrong class, an unknown object called known,
  a second estimate of one object), except one that names a present but not visible known
  object correctly (neither right nor wrong: it is not in NO; one such estimate per object,
  matched one-to-one as well, so a second one is a false positive).  Estimates ``unknown`` are
  never counted.  FN = NO − correct.  ``correct = TP/NO``, ``incorrect = FP/NO``,
  ``E1 = (FN + FP)/NO`` (eq. 21), ``E2 = (0.2 FN + FP)/NO`` (eq. 22), each summed over the
  set's scenes before dividing, as the paper's rates are relative to the set's NO.
* **Across views** (beyond the paper): each hard scene seen in 5 views along an arc; after
  n = 1..5 views, the full system's accumulated estimate is counted against the objects
  visible in views 1..n (``multiview.E1_by_views``, ``E2_by_views``).
* **Per class** (``by_class``, :func:`count_scene_by_class`): the same counts for each class,
  and the classes the training left without any part model (``training``), so that a class
  the front end never finds is named rather than hidden in the totals.
* **Timing**: median seconds per scene of the full system (front end + fusion of one view;
  rendering excluded): wall-clock ``s_per_scene_median`` and CPU ``cpu_s_per_scene_median``
  (the process's CPU time; on a shared machine the wall clock also counts other jobs).

References
----------
Ignorance paper (``papers/ignorance_dempster_shafer_scene_understanding``) §5, eq. 21–22,
Fig. 5; DESIGN §4.4.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from mvrec._checks import check_seed
from mvrec.data import UNKNOWN, FrameGroundTruth, ObjectEstimate, ObjectModel, SceneEstimate
from mvrec.errors import Failed, InputError
from mvrec.fusion.part_masses import IgnoranceVariant

if TYPE_CHECKING:
    from mvrec.pipelines.ignorance import IgnoranceConfig

__all__ = [
    "FN_WEIGHT",
    "MIN_VISIBLE_FRACTION",
    "MIN_VISIBLE_PX",
    "VARIANTS",
    "SceneCount",
    "bench_ignorance",
    "count_scene",
    "count_scene_by_class",
    "e1",
    "e2",
    "error_rates",
    "match_distance",
    "run_ignorance_demo",
    "visible_known",
]

Progress = Callable[[int, int], None]

#: The four systems of §5, in the order of Fig. 5.
VARIANTS: tuple[IgnoranceVariant, ...] = ("none", "absent", "present", "full")
#: Weight of a false negative in E2 (eq. 22).
FN_WEIGHT = 0.2
#: A known object counts in NO when at least this fraction of it is visible in some view
#: (unitless).  Not in the paper ("visible known objects"); 10 % is about what a person can name.
MIN_VISIBLE_FRACTION = 0.10
#: … and at least this many pixels of the sensor image show it: §4's segment minimum, 100 px,
#: at the paper's (the sensor's) resolution.  The count does not depend on the recogniser: at
#: ``IgnoranceConfig.pixel_stride`` 2 an object of 100–399 px can form no segment of 100
#: strided px, so it is a false negative of every variant.
MIN_VISIBLE_PX = 100
#: Cost of an inadmissible pair in the Hungarian matching (metres; far above any match distance).
_NO_PAIR = 1e6


# ------------------------------------------------------------------------------------ metrics
def e1(fn: float, fp: float, no: float) -> float | Failed:
    """Total error rate ``E1 = (FN + FP) / NO`` (eq. 21); :class:`Failed` if NO = 0."""
    if no <= 0:
        return Failed("no visible known objects (NO = 0): E1 is undefined")
    return (float(fn) + float(fp)) / float(no)


def e2(fn: float, fp: float, no: float) -> float | Failed:
    """Weighted error rate ``E2 = (0.2 FN + FP) / NO`` (eq. 22); :class:`Failed` if NO = 0."""
    if no <= 0:
        return Failed("no visible known objects (NO = 0): E2 is undefined")
    return (FN_WEIGHT * float(fn) + float(fp)) / float(no)


@dataclass(frozen=True, slots=True)
class SceneCount:
    """Outcome of one scene (or the sum over scenes): true/false positives, false negatives, NO."""

    tp: int
    fp: int
    fn: int
    no: int

    def __add__(self, other: SceneCount) -> SceneCount:
        return SceneCount(self.tp + other.tp, self.fp + other.fp, self.fn + other.fn, self.no + other.no)


def error_rates(count: SceneCount) -> dict[str, float] | Failed:
    """``{"correct", "incorrect", "E1", "E2"}`` relative to NO (§5); :class:`Failed` if NO = 0."""
    if count.no <= 0:
        return Failed("no visible known objects (NO = 0): the rates are undefined")
    no = float(count.no)
    return {
        "correct": count.tp / no,
        "incorrect": count.fp / no,
        "E1": (count.fn + count.fp) / no,  # eq. 21
        "E2": (FN_WEIGHT * count.fn + count.fp) / no,  # eq. 22
    }


def match_distance(model: ObjectModel) -> float:
    """Largest distance between an estimate's origin and the true one to count as the same object.

    Half the model's largest bounding-box side, at least 0.15 m (metres): a table 1.5 m long may
    be placed 0.75 m off along its length by an alignment of its top, a mouse 15 cm.
    """
    if model.mesh is None:
        return 0.15
    v = np.asarray(model.mesh.vertices)
    return max(0.15, 0.5 * float(np.max(v.max(axis=0) - v.min(axis=0))))


def visible_known(
    ground_truth: SequenceABC[FrameGroundTruth],
    database: SequenceABC[str],
    *,
    min_fraction: float = MIN_VISIBLE_FRACTION,
    min_px: int = MIN_VISIBLE_PX,
) -> dict[int, tuple[str, np.ndarray]]:
    """Known objects visible in any of the given frames: instance id → (model, world position (3,))."""
    db = set(database)
    out: dict[int, tuple[str, np.ndarray]] = {}
    for gt in ground_truth:
        for g in gt.objects:
            if g.model in db and g.visible_fraction >= min_fraction and g.px_count_visib >= min_px:
                if g.T_world_obj is None:
                    raise InputError(
                        f"ground truth of {g.model!r} (instance {g.instance_id}) has no T_world_obj; "
                        "the counting matches world positions",
                        source="ground_truth",
                    )
                out[g.instance_id] = (g.model, np.asarray(g.T_world_obj)[:3, 3].copy())
    return out


def _summed(by_class: Mapping[str, SceneCount]) -> SceneCount:
    total = SceneCount(0, 0, 0, 0)
    for c in by_class.values():
        total = total + c
    return total


def count_scene(
    estimate: SceneEstimate,
    ground_truth: SequenceABC[FrameGroundTruth],
    models: Mapping[str, ObjectModel],
    *,
    min_fraction: float = MIN_VISIBLE_FRACTION,
    min_px: int = MIN_VISIBLE_PX,
) -> SceneCount:
    """Count one scene as §5 does (module docstring): the sum of :func:`count_scene_by_class`.

    Parameters
    ----------
    estimate : SceneEstimate
        The recogniser's estimate after the views of ``ground_truth``; positions in the world
        frame of the ground truth.
    ground_truth : sequence of FrameGroundTruth
        Of every view seen so far (an object visible in one of them is in NO).
    models : mapping of name to ObjectModel
        The database models (their names are the known classes).
    min_fraction, min_px
        Visibility thresholds of NO.

    Returns
    -------
    SceneCount
    """
    return _summed(
        count_scene_by_class(estimate, ground_truth, models, min_fraction=min_fraction, min_px=min_px)
    )


def _one_to_one(
    claims: SequenceABC[ObjectEstimate],
    objects: Mapping[int, tuple[str, np.ndarray]],
    models: Mapping[str, ObjectModel],
) -> set[int]:
    """Indices of the claims paired one-to-one (Hungarian, by distance) with an object of their
    own model whose position is within :func:`match_distance` of theirs."""
    ids = sorted(objects)
    if not claims or not ids:
        return set()
    C = np.full((len(claims), len(ids)), _NO_PAIR)
    for i, o in enumerate(claims):
        p = np.asarray(o.T_world_obj)[:3, 3]
        for j, iid in enumerate(ids):
            name, q = objects[iid]
            d = float(np.linalg.norm(p - q))
            if o.model == name and d <= match_distance(models[name]):
                C[i, j] = d
    return {int(i) for i, j in zip(*linear_sum_assignment(C), strict=True) if C[i, j] < _NO_PAIR}


def count_scene_by_class(
    estimate: SceneEstimate,
    ground_truth: SequenceABC[FrameGroundTruth],
    models: Mapping[str, ObjectModel],
    *,
    min_fraction: float = MIN_VISIBLE_FRACTION,
    min_px: int = MIN_VISIBLE_PX,
) -> dict[str, SceneCount]:
    """:func:`count_scene` per class: every model of ``models`` (and any other model an estimate
    names) → its :class:`SceneCount`.

    A true positive and a false negative belong to the class of the visible object, a false
    positive to the class the estimate names; the matching only pairs an estimate with an object
    of its own class, so the counts of all classes add up to :func:`count_scene`'s.  Parameters
    as :func:`count_scene`.
    """
    if not isinstance(estimate, SceneEstimate):
        raise InputError(
            f"estimate must be a SceneEstimate; got {type(estimate).__name__}", source="estimate"
        )
    gts = list(ground_truth)
    if not gts:
        raise InputError(
            "ground_truth is empty; give the ground truth of the views seen", source="ground_truth"
        )
    visible = visible_known(gts, list(models), min_fraction=min_fraction, min_px=min_px)
    present: dict[int, tuple[str, np.ndarray]] = {}
    for g in gts[-1].objects:
        if g.model in models and g.T_world_obj is not None:
            present[g.instance_id] = (g.model, np.asarray(g.T_world_obj)[:3, 3].copy())
    claims = [o for o in estimate.objects if o.model != UNKNOWN and o.T_world_obj is not None]
    tp = dict.fromkeys(models, 0)
    fp = dict.fromkeys(models, 0)
    matched = _one_to_one(claims, visible, models)
    for i in matched:
        tp[claims[i].model] += 1
    # Right about a known object that is there but not visible enough to be in NO: not counted.
    # One estimate per such object: a second one is a false positive, as on a visible object.
    rest = [i for i in range(len(claims)) if i not in matched]
    hidden = {iid: v for iid, v in present.items() if iid not in visible}
    excused = {rest[k] for k in _one_to_one([claims[i] for i in rest], hidden, models)}
    for i, o in enumerate(claims):
        if i not in matched and i not in excused:
            # a model outside the database is a false positive too, under its name
            fp[o.model] = fp.get(o.model, 0) + 1
    no = dict.fromkeys(models, 0)
    for name, _ in visible.values():
        no[name] += 1
    return {
        m: SceneCount(tp=tp.get(m, 0), fp=n_fp, fn=no.get(m, 0) - tp.get(m, 0), no=no.get(m, 0))
        for m, n_fp in fp.items()
    }


def _count_json(count: SceneCount) -> dict[str, int]:
    return {"TP": count.tp, "FP": count.fp, "FN": count.fn, "NO": count.no}


def _rates_json(count: SceneCount) -> dict[str, float | None]:
    r = error_rates(count)
    if isinstance(r, Failed):
        return {"correct": None, "incorrect": None, "E1": None, "E2": None}
    return {k: float(v) for k, v in r.items()}


# ------------------------------------------------------------------------------------- plots
_SETTINGS_NAMES = {
    "paper": "the paper's front end",
    "rgbd": "RGB-D front end (IgnoranceConfig.rgbd())",
    "custom": "custom settings (settings.config)",
}
"""How the JSON's ``settings.front_end`` and the plots name the bench's pipeline settings."""


def _plots(out_dir: Path, report: dict[str, Any]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    sets = ("combined", "easy", "hard")
    metrics = ("correct", "incorrect", "E1", "E2")
    labels = {"none": "No uncert.", "absent": "Absent", "present": "Present", "full": "Full"}
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    width = 0.2
    for ax, name in zip(axes, sets, strict=True):
        x = np.arange(len(metrics))
        for k, v in enumerate(VARIANTS):
            vals = [report[name][v][m] for m in metrics]
            ys = [100 * (y if y is not None else 0.0) for y in vals]
            ax.bar(x + (k - 1.5) * width, ys, width, label=labels[v], color=f"C{k}")
        ax.set_xticks(x, ["correct", "incorrect", "E1", "E2"])
        ax.set_title(f"({'abc'[sets.index(name)]}) {name}", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("% of visible known objects (NO)")
    axes[0].legend(fontsize=8)
    front_end = report.get("settings", {}).get("front_end", _SETTINGS_NAMES["paper"])
    fig.suptitle(f"Ignorance-aware recognition, four systems (cf. paper Fig. 5); {front_end}", fontsize=11)
    fig.tight_layout()
    p1 = out_dir / "ignorance_fig5.png"
    fig.savefig(p1, dpi=100)
    plt.close(fig)
    mv = report["multiview"]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    n = np.arange(1, len(mv["E1_by_views"]) + 1)
    for key, lab, c in (("E1_by_views", "E1", "C3"), ("E2_by_views", "E2", "C0")):
        ys = [100 * (y if y is not None else np.nan) for y in mv[key]]
        ax.plot(n, ys, "o-", color=c, label=f"{lab}, views accumulated (NO of views 1..n)")
    if "single_E1_by_views" in mv:
        for key, lab, c in (("single_E1_by_views", "E1", "C3"), ("single_E2_by_views", "E2", "C0")):
            ys = [100 * (y if y is not None else np.nan) for y in mv[key]]
            ax.plot(n, ys, "x--", color=c, alpha=0.7, label=f"{lab}, last view only (NO of views 1..n)")
    if "single_own_E1_by_views" in mv:
        for key, lab, c in (("single_own_E1_by_views", "E1", "C3"), ("single_own_E2_by_views", "E2", "C0")):
            ys = [100 * (y if y is not None else np.nan) for y in mv[key]]
            ax.plot(n, ys, "+:", color=c, alpha=0.5, label=f"{lab}, last view only (NO of that view)")
    ax.set_xticks(n)
    ax.set_xlabel("number of views")
    ax.set_ylabel("error rate (% of NO)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"hard scenes: error rates vs views (beyond the paper)\n{front_end}", fontsize=10)
    fig.tight_layout()
    p2 = out_dir / "ignorance_multiview.png"
    fig.savefig(p2, dpi=100)
    plt.close(fig)
    return [str(p1), str(p2)]


# ------------------------------------------------------------------------------------- bench
def _run_sets(
    scenarios: SequenceABC[Any],
    recognizers: Mapping[IgnoranceVariant, Any],
    observer: Any,
    models: Mapping[str, ObjectModel],
    times: list[tuple[float, float]],
    tick: Callable[[], None],
) -> dict[IgnoranceVariant, dict[str, SceneCount]]:
    """Single-view experiment on ``scenarios``: per variant, per class, counts summed over scenes."""
    totals: dict[IgnoranceVariant, dict[str, SceneCount]] = {v: {} for v in recognizers}
    for sc in scenarios:
        seq = sc.simulate()
        gts = list(seq.ground_truth or ())
        frame = seq.frames[0]
        t0, c0 = time.perf_counter(), time.process_time()
        evidence = observer.observe(frame)
        t_front, c_front = time.perf_counter() - t0, time.process_time() - c0
        for v, rec in recognizers.items():
            rec.reset()
            t1, c1 = time.perf_counter(), time.process_time()
            est = rec.integrate([evidence], t=frame.t)
            if v == "full":
                times.append((t_front + time.perf_counter() - t1, c_front + time.process_time() - c1))
            for m, c in count_scene_by_class(est, gts[:1], models).items():
                totals[v][m] = totals[v].get(m, SceneCount(0, 0, 0, 0)) + c
        tick()
    return totals


def bench_ignorance(
    *,
    quick: bool = False,
    seed: int = 0,
    json_path: str | os.PathLike[str] | None = None,
    progress: Progress | None = None,
    config: IgnoranceConfig | None = None,
) -> dict[str, Any]:
    """Run the §5 experiment and the multi-view extension; write the JSON of ``mvrec bench ignorance``.

    Parameters
    ----------
    quick : bool, default False
        A tiny run for tests (well under a minute): 1 easy and 1 hard scene rendered at
        320 × 240 and used whole (``pixel_stride=1``: the same pixels as the full run's), 4
        training scenes, multi-view over 1 hard scene.  The full run: 14 easy, 12 hard, 18
        training scenes, multi-view over the 12 hard scenes, rendered at 640 × 480 and used at
        the pipeline's default ``pixel_stride`` (2).
    seed : int, default 0
        Seed of the scenes, the sensor noise and the pipeline's random search.
    json_path : path-like, optional
        Where to write the JSON; the two PNG plots go beside it (``ignorance_fig5.png``,
        ``ignorance_multiview.png``).  None writes nothing.
    progress : callable(done, total), optional
    config : IgnoranceConfig, optional
        The pipeline's settings for training and every variant (its ``variant`` is replaced by
        each of the four); default ``IgnoranceConfig()``, the paper's system.  With ``quick``
        its ``pixel_stride`` is replaced by 1, as for the default.  E.g. the colour test
        (``learning=PartLearningConfig(colour_bins=8)``), not in the paper.

    Returns
    -------
    dict
        ``easy`` / ``hard`` / ``combined`` → variant → ``{"correct", "incorrect", "E1", "E2"}``;
        ``reduction_full_vs_none`` → ``{"E1", "E2"}`` (relative, on combined);
        ``multiview`` → ``{"E1_by_views", "E2_by_views"}`` (1..5 views of the hard scenes, and the
        same system on the last view alone, ``single_*``, counted against the same objects, those
        visible in views 1..n: what the robot knows of the scene after n views either way; and
        ``single_own_*``, the last view alone counted against the objects visible in that view
        only: how good the single view is at what it sees); ``s_per_scene_median``;
        ``by_class`` → variant → class → ``{"TP", "FP", "FN", "NO"}`` (combined single views);
        ``training`` → ``{"untrained_parts", "unrecognisable_models"}`` (the parts the training
        scenes gave no segment of, and the classes left with no trained part, which no variant
        can recognise); plus ``counts``, ``plots``, ``settings``.
    """
    from mvrec.pipelines.ignorance import IgnoranceConfig, IgnoranceRecognizer, train_ignorance
    from mvrec.sim.office import (
        EASY_SCENES,
        HARD_SCENES,
        TRAINING_LOOKALIKES,
        office_models,
        office_set,
        office_training_scenarios,
    )

    s = check_seed(seed)
    if config is not None and not isinstance(config, IgnoranceConfig):
        raise InputError(f"config must be an IgnoranceConfig; got {type(config).__name__}", source="config")
    base = IgnoranceConfig() if config is None else config
    settings_name = _SETTINGS_NAMES[
        "paper" if base == IgnoranceConfig() else "rgbd" if base == IgnoranceConfig.rgbd() else "custom"
    ]
    if quick:
        width, height = 320, 240
        n_easy, n_hard, n_train, n_multi = 1, 1, 4, 1
        base = replace(base, pixel_stride=1)
    else:
        width, height = 640, 480
        n_easy, n_hard, n_train, n_multi = EASY_SCENES, HARD_SCENES, 18, HARD_SCENES
    n_views = 5
    db = office_models(0)
    models = {m.name: m for m in db}
    total = n_train + n_easy + n_hard + n_multi + 1
    done = [0]

    def tick() -> None:
        done[0] += 1
        if progress is not None:
            progress(min(done[0], total), total)

    train = office_training_scenarios(
        seed=s, n_scenes=n_train, width=width, height=height, models=db, lookalikes=TRAINING_LOOKALIKES
    )
    trained = train_ignorance(db, train, config=base, rng=s)
    for _ in range(n_train):
        tick()
    recs = {v: IgnoranceRecognizer(trained, config=replace(base, variant=v), rng=s) for v in VARIANTS}
    observer = recs["full"]
    times: list[tuple[float, float]] = []
    easy = office_set("easy", seed=s, n_scenes=n_easy, width=width, height=height, models=db)
    hard = office_set("hard", seed=s, n_scenes=n_hard, width=width, height=height, models=db)
    k_easy = _run_sets(easy, recs, observer, models, times, tick)
    k_hard = _run_sets(hard, recs, observer, models, times, tick)
    c_easy = {v: _summed(k_easy[v]) for v in VARIANTS}
    c_hard = {v: _summed(k_hard[v]) for v in VARIANTS}
    report: dict[str, Any] = {}
    counts: dict[str, dict[str, dict[str, int]]] = {}
    for name, cnt in (
        ("easy", c_easy),
        ("hard", c_hard),
        ("combined", {v: c_easy[v] + c_hard[v] for v in VARIANTS}),
    ):
        report[name] = {v: _rates_json(cnt[v]) for v in VARIANTS}
        counts[name] = {v: _count_json(c) for v, c in cnt.items()}
    # Per class on combined: which classes the front end and the fusion find (and never find).
    report["by_class"] = {
        v: {
            m: _count_json(
                k_easy[v].get(m, SceneCount(0, 0, 0, 0)) + k_hard[v].get(m, SceneCount(0, 0, 0, 0))
            )
            for m in sorted(set(k_easy[v]) | set(k_hard[v]))
        }
        for v in VARIANTS
    }
    library = trained.library
    report["training"] = {
        "untrained_parts": [list(mp) for mp in library.untrained],
        "unrecognisable_models": list(library.unrecognisable),
    }
    red: dict[str, float | None] = {}
    for k in ("E1", "E2"):
        a, b = report["combined"]["none"][k], report["combined"]["full"][k]
        red[k] = None if a is None or b is None or a == 0 else float(1.0 - b / a)
    report["reduction_full_vs_none"] = red

    # Across views: the full system accumulating, and the same system on the last view alone.
    multi = office_set(
        "hard", seed=s, frames=n_views, n_scenes=n_multi, width=width, height=height, models=db
    )
    acc = [SceneCount(0, 0, 0, 0) for _ in range(n_views)]
    last = [SceneCount(0, 0, 0, 0) for _ in range(n_views)]
    own = [SceneCount(0, 0, 0, 0) for _ in range(n_views)]
    single = IgnoranceRecognizer(trained, config=replace(base, variant="full"), rng=s)
    for sc in multi:
        seq = sc.simulate()
        gts = list(seq.ground_truth or ())
        observer.reset()
        for n, (frame, _gt) in enumerate(zip(seq.frames, gts, strict=True)):
            ev = observer.observe(frame)
            est = observer.integrate([ev], t=frame.t)
            acc[n] = acc[n] + count_scene(est, gts[: n + 1], models)
            single.reset()
            est1 = single.integrate([ev], t=frame.t)
            last[n] = last[n] + count_scene(est1, gts[: n + 1], models)
            own[n] = own[n] + count_scene(est1, gts[n : n + 1], models)
        tick()
    mv: dict[str, list[float | None]] = {
        "E1_by_views": [],
        "E2_by_views": [],
        "single_E1_by_views": [],
        "single_E2_by_views": [],
        "single_own_E1_by_views": [],
        "single_own_E2_by_views": [],
    }
    for n in range(n_views):
        for key, c_n in (("", acc[n]), ("single_", last[n]), ("single_own_", own[n])):
            r = _rates_json(c_n)
            mv[f"{key}E1_by_views"].append(r["E1"])
            mv[f"{key}E2_by_views"].append(r["E2"])
    mv_counts = [_count_json(c) for c in acc]
    report["multiview"] = mv
    report["s_per_scene_median"] = float(np.median([w for w, _ in times])) if times else None
    report["cpu_s_per_scene_median"] = float(np.median([c for _, c in times])) if times else None
    report["counts"] = {**counts, "multiview": mv_counts}
    report["settings"] = {
        "quick": bool(quick),
        "seed": s,
        "image": [width, height],
        "scenes": {
            "easy": n_easy,
            "hard": n_hard,
            "training": n_train,
            "training_lookalikes": TRAINING_LOOKALIKES,
            "multiview": n_multi,
            "views": n_views,
        },
        "min_visible_fraction": MIN_VISIBLE_FRACTION,
        "min_visible_px": MIN_VISIBLE_PX,
        "config": base.to_json(),
        "front_end": settings_name,
    }
    report["plots"] = []
    if json_path is not None:
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        report["plots"] = _plots(path.parent, report)
        path.write_text(json.dumps(report, indent=2, sort_keys=True))
    tick()
    return report


def run_ignorance_demo(
    out_dir: str | os.PathLike[str], *, seed: int = 0, progress: Progress | None = None
) -> str:
    """The Dempster–Shafer part of ``mvrec demo``: full multi-view system against its single-view baseline.

    One hard office scene seen in five views (rendered at 320 × 240 and used whole, part
    histograms from 6 training scenes): after each view, the full system accumulating over the
    views is counted against the same system on that view alone and against the variant without
    ignorance; and, beside them, the full system accumulating with the RGB-D front end
    (:meth:`~mvrec.pipelines.ignorance.IgnoranceConfig.rgbd`, trained on the same scenes).
    Saves ``ignorance_demo.png`` in ``out_dir`` and returns the printed comparison.
    """
    from mvrec.pipelines.ignorance import IgnoranceConfig, IgnoranceRecognizer, train_ignorance
    from mvrec.sim.office import TRAINING_LOOKALIKES, office_models, office_scene, office_training_scenarios

    s = check_seed(seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    db = office_models(0)
    models = {m.name: m for m in db}
    width, height, n_views = 320, 240, 5
    train = office_training_scenarios(
        seed=s, n_scenes=6, width=width, height=height, models=db, lookalikes=TRAINING_LOOKALIKES
    )
    train_seqs = [sc.simulate() for sc in train]  # rendered once for both front ends
    base = IgnoranceConfig(pixel_stride=1)  # 320 × 240 used whole: the bench's pixels
    trained = train_ignorance(db, train_seqs, config=base, rng=s)
    rgbd = replace(IgnoranceConfig.rgbd(), pixel_stride=1)
    rgbd_multi = IgnoranceRecognizer(train_ignorance(db, train_seqs, config=rgbd, rng=s), config=rgbd, rng=s)
    multi = IgnoranceRecognizer(trained, config=replace(base, variant="full"), rng=s)
    single = IgnoranceRecognizer(trained, config=replace(base, variant="full"), rng=s)
    none = IgnoranceRecognizer(trained, config=replace(base, variant="none"), rng=s)
    sc = office_scene("hard", frames=n_views, seed=100 * s + 1, width=width, height=height, models=db)
    seq = sc.simulate()
    gts = list(seq.ground_truth or ())
    rows = []
    for n, frame in enumerate(seq.frames):
        ev = multi.observe(frame)
        est_m = multi.integrate([ev], t=frame.t)
        single.reset()
        none.reset()
        est_s = single.integrate([ev], t=frame.t)
        est_n = none.integrate([ev], t=frame.t)
        est_r = rgbd_multi.step([frame])
        rows.append(
            (
                count_scene(est_m, gts[: n + 1], models),
                count_scene(est_s, gts[: n + 1], models),
                count_scene(est_n, gts[: n + 1], models),
                count_scene(est_r, gts[: n + 1], models),
            )
        )
        if progress is not None:
            progress(n + 1, n_views)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def rate(c: SceneCount, key: str) -> float:
        r = error_rates(c)
        return float("nan") if isinstance(r, Failed) else 100 * r[key]

    x = np.arange(1, n_views + 1)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for k, (lab, style) in enumerate(
        (
            ("full, views accumulated", "o-"),
            ("full, this view only", "x--"),
            ("no uncertainty, this view only", "s:"),
            ("full, views accumulated, RGB-D front end", "d-"),
        )
    ):
        ax.plot(x, [rate(r[k], "E2") for r in rows], style, label=f"E2, {lab}")
    ax.set_xticks(x)
    ax.set_xlabel("view")
    ax.set_ylabel("E2 (% of visible known objects)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Dempster–Shafer scene understanding: one hard scene", fontsize=10)
    fig.tight_layout()
    plot = out / "ignorance_demo.png"
    fig.savefig(plot, dpi=100)
    plt.close(fig)
    lines = [
        "ignorance-aware DS recognition, one hard office scene, 5 views (TP/FP/FN of NO, the known",
        "objects visible in views 1..n, for all four; the last column with the RGB-D front end,",
        "IgnoranceConfig.rgbd()):",
    ]
    for n, (a, b, c, d) in enumerate(rows, start=1):
        lines.append(
            f"  view {n}: accumulated {a.tp}/{a.fp}/{a.fn} of {a.no}   single view {b.tp}/{b.fp}/{b.fn}"
            f"   no-uncertainty {c.tp}/{c.fp}/{c.fn}   RGB-D accumulated {d.tp}/{d.fp}/{d.fn}"
        )
    lines.append(f"  plot: {plot}")
    return "\n".join(lines)
