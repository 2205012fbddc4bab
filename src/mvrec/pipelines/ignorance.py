"""Ignorance-aware scene understanding with Dempster–Shafer theory, across views (a Recognizer).

The system of ``papers/ignorance_dempster_shafer_scene_understanding`` (§4), end to end, and
extended to many views and observers:

1. **Features and segmentation** (§4): CAT features of the depth image, as 8-bit maps, mean
   shift, Canny, closing, segments ≥ 100 px (:func:`mvrec.perception.cat_segmentation.segment_cat`).
2. **Part hypotheses** (§4, eq. 11): Pearson correlation of each segment's CAT histogram with
   the learned model parts' (:func:`mvrec.perception.part_hypotheses.part_hypotheses`); every
   segment also keeps the null hypothesis.
3. **Low-level inference** (§4): Monte Carlo alignment of the model clouds to groups of
   segments (:mod:`mvrec.perception.part_alignment`), giving object hypotheses with a pose,
   the parts they explain and the parts they miss.
4. **Part masses** (§4.1–4.2, eq. 12–19, :mod:`mvrec.fusion.part_masses`): a found part from q,
   s, u_area and u_dist; a missing part from its visibility in the depth map (eq. 17–18), the
   model part's points projected with the hypothesis' pose.  The variant (§5's four systems:
   ``none``, ``absent``, ``present``, ``full``) decides which ignorance is modelled.
   Hypotheses whose origin lies outside the class's altitude bounds above the floor (§4;
   :data:`OFFICE_ALTITUDES`) are not formed: the alignment skips such poses before it ranks
   its trials (``altitude_in_alignment``).
5. **Across views** (beyond the paper): every object hypothesis joins an *object track*
   (same model, position within ``track_distance`` of the model's size).  The masses of each
   found part of the track accumulate over views and observers (Denœux's cautious rule after a
   discount, :func:`cautious_binary`), and so do the masses of the track's null hypothesis.  For
   a missing part, the model points seen in empty space (eq. 17) are pooled over the views
   (``absent_accumulation``) and eq. 18–19 applied to the pooled visibility; when the track
   takes a better hypothesis' pose, the pooled points are recomputed under it from the kept
   views (``empty_repool``).  In a view where a track is in the field of view but no hypothesis
   of it was formed, all its trained parts (``untrained_empty``) are tested as missing at the
   track's pose: where they are hidden they carry ignorance and change
   nothing, where the space is seen to be empty they carry disbelief; and where the place of a
   found part is seen, unoccluded, with a surface there, yet the front end formed no hypothesis
   of the track (a lookalike not met again), that *miss* is disbelief of strength
   ``miss_disbelief`` (:meth:`IgnoranceRecognizer._missed`), combined over views by Dempster's
   rule (``miss_accumulation``); a track is not missed in a view that found its twin, a track
   of the same model on the same place (``twin_not_missed``).  A track created in a later view
   is also tested against the earlier views (``retro_views``): a lookalike met only in view 4
   was in view, and not recognised, in views 1–3 (those misses count once,
   ``retro_miss_accumulation``).  So a part occluded in view 1 (ignorance) and seen in view 2 —
   present or absent — changes the belief, and evidence against a hypothesis accumulates as
   well as evidence for it.
6. **High-level inference** (§4.3–4.4, :mod:`mvrec.fusion.scene_theory`): the tracks are the
   object hypotheses of one scene problem (their genes are all the segments they ever explained,
   so two tracks that explained the same segment exclude each other), and every track has a
   rival *null hypothesis* on the same segments ("unknown object", §4) whose masses come from
   eq. 13 and 16 with the null's strength ``q_0`` (:func:`mvrec.fusion.part_masses.null_part_mass`);
   the metric stage weighs the accumulated part masses with the positive/negative part weights
   (eq. 20), the semantic stage adds the priors of the relations detected between the tracks'
   poses (above, below, beside; :data:`OFFICE_RELATION_PRIORS`) — and, with ``null_context``
   (default), each track's positive priors to its null too, which stands in the same place — the
   scene stage scales and combines, and the genetic algorithm finds the scene theory of highest m(h) (the paper's
   fitness).
7. **Decision** (``decision="theory"``, the paper's): the known objects of the best theory are
   the recognitions; a track whose null hypothesis the theory holds is unknown.  Each reported
   object carries its (belief, disbelief, ignorance).  The variants differ only in their masses,
   so ignorance changes decisions through the competition with the null hypothesis: a far or
   odd-sized segment (eq. 14–16) or a part missing in plain view (eq. 19) lowers the object's
   belief below its null's.  mvrec's extra rules ("belief_over_ignorance": belief larger than
   ignorance too; "belief": larger than disbelief) remain as options; the first rejected every
   object beyond d_max / 2 = 2 m, since eq. 15 alone puts half of each part's mass on ignorance
   there.

The world frame of the estimates is the odometry frame (``Frame.T_odom_cam``), or the true
pose (``T_world_cam``) for frames without odometry.  Gravity for θ comes from the same pose.

The front end works on every ``pixel_stride``-th pixel (default 2) for speed.

With a single view, step 5 is the identity up to the discount α of the accumulation (default
0.9: every single-view found-part mass keeps 10 % more ignorance), so the single-view system is
the paper's; :class:`IgnoranceRecognizer` with :meth:`~IgnoranceRecognizer.reset` before every view
is the single-view baseline.

Written by hand: the data flow between the front end and the fusion (tracks, relation
detection, the part groups of the office models) is this pipeline's; each algorithm is in its
own module.

References
----------
Ignorance paper §4–5, eq. 8–22, Fig. 2; DESIGN §4.4.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from mvrec._checks import as_rng, check_finite, fresh_rng, replayable_seed
from mvrec._config_json import config_from_json
from mvrec._typing import DepthImage, FloatArray, Transform
from mvrec.data import UNKNOWN, Frame, FrameGroundTruth, ObjectEstimate, ObjectModel, SceneEstimate
from mvrec.data.recognizer import (
    DepthGate,
    one_frame_per_observer,
    one_pose_source,
    step_frames,
    time_ordered,
)
from mvrec.errors import ConfigError, ImageScaleWarning, InputError
from mvrec.fusion.dempster_shafer import BinaryCombination, BinaryMass, combine_binary
from mvrec.fusion.part_masses import (
    VARIANTS,
    AbsentPart,
    AccumulationConfig,
    IgnoranceVariant,
    PartMassConfig,
    PartTrack,
    PresentPart,
    absent_part_mass,
    accumulate_parts,
    null_part_mass,
    part_visibility,
    present_part_mass,
)
from mvrec.fusion.scene_theory import (
    ObjectHypothesis,
    PartMass,
    PartWeight,
    Relation,
    SceneKnowledge,
    SceneTheoryConfig,
    metric_mass,
    prepare_scene,
    search_ga,
)
from mvrec.geometry import CameraIntrinsics, TriangleMesh, invert
from mvrec.perception.cat import gravity_from_pose
from mvrec.perception.cat_segmentation import CatSegmentationConfig, segment_cat
from mvrec.perception.part_alignment import AlignmentConfig, ModelCloud, align_objects, model_clouds
from mvrec.perception.part_hypotheses import (
    PartLearningConfig,
    PartLibrary,
    learn_part_library,
    part_hypotheses,
)

__all__ = [
    "DESK_ALTITUDE",
    "OFFICE_ALTITUDES",
    "OFFICE_PART_WEIGHTS",
    "OFFICE_RELATION_PRIORS",
    "IgnoranceConfig",
    "IgnoranceKnowledge",
    "IgnoranceRecognizer",
    "ObjectTrack",
    "ViewEvidence",
    "ViewHypothesis",
    "cautious_binary",
    "detect_relations",
    "group_ground_truth",
    "group_parts",
    "office_knowledge",
    "single_part",
    "train_ignorance",
]

Progress = Callable[[int, int], None]

#: Human-provided part weights (positive, negative) of the complex office classes (§4.3, eq. 20).
#: The paper uses such weights but publishes none; these are mvrec's: flat patches (a table top,
#: a screen, a seat) are common, so finding one is weak evidence (positive < 1) while missing
#: one where it should be seen is strong (negative > 1); thin parts (legs, arms, stands) are
#: often lost by the segmentation, so missing them is weak evidence (negative < 1).
OFFICE_PART_WEIGHTS: Mapping[tuple[str, str], PartWeight] = MappingProxyType(
    {
        ("table", "top"): PartWeight(positive=0.6, negative=1.5),
        ("table", "legs"): PartWeight(positive=1.0, negative=0.5),
        ("chair", "seat"): PartWeight(positive=0.7, negative=1.2),
        ("chair", "back"): PartWeight(positive=0.8, negative=1.2),
        ("chair", "legs"): PartWeight(positive=1.0, negative=0.5),
        ("monitor", "screen"): PartWeight(positive=0.7, negative=1.5),
        ("monitor", "stand"): PartWeight(positive=1.0, negative=0.7),
        ("lamp", "base"): PartWeight(positive=0.8, negative=0.8),
        ("lamp", "arm"): PartWeight(positive=1.0, negative=0.5),
        ("lamp", "shade"): PartWeight(positive=1.2, negative=1.2),
        ("laptop", "base"): PartWeight(positive=0.8, negative=1.0),
        ("laptop", "lid"): PartWeight(positive=0.8, negative=1.0),
    }
)

_DESK = ("clock", "cup", "lamp", "laptop", "monitor", "mouse", "pencil_case")

#: Altitude of a desk object (its bottom above the floor, metres): from 0.58, between the
#: highest chair seat (0.57 m) and the lowest desk top (0.60 m) of :func:`mvrec.sim.office.office_models`
#: (seeds 0–199; seats 0.40–0.57 m, desk tops 0.60–1.01 m), up to 1.4 m for a shelf.  No scene
#: puts a desk object on the floor, and a lower bound at the floor let lamp bases, clocks and
#: monitors be fitted to it (docs/decisions/ignorance.md).
DESK_ALTITUDE: tuple[float, float] = (0.58, 1.4)

#: Altitude bounds of each class (§4: "boundaries for altitude above the ground level"): the
#: height of the object frame's origin (the bottom of the object) above the floor, metres, in
#: the world frame (z up, floor at z = 0).  Hypotheses outside are not formed.  mvrec's values,
#: for the office of :mod:`mvrec.sim.office` (the paper publishes none): furniture stands on the
#: floor (±8 cm for the alignment's error), desk objects on a desk, :data:`DESK_ALTITUDE`.
#: A user whose cups may lie on the floor or on a chair widens these (``IgnoranceConfig.altitudes``).
OFFICE_ALTITUDES: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "chair": (-0.08, 0.08),
        "table": (-0.08, 0.08),
        **dict.fromkeys(_DESK, DESK_ALTITUDE),
    }
)


def _relation_priors() -> dict[tuple[str, str, str], BinaryMass]:
    pos = BinaryMass.from_support(0.3, 0.0)
    weak = BinaryMass.from_support(0.15, 0.0)
    never = BinaryMass(0.0, 1.0, 0.0)
    rules: dict[tuple[str, str, str], BinaryMass] = {}
    for d in _DESK:  # 7 + 7: desk objects stand on the table
        rules[(d, "above", "table")] = pos
        rules[("table", "below", d)] = weak
    rules[("chair", "beside", "table")] = pos  # 15
    rules[("table", "beside", "chair")] = weak  # 16
    rules[("mouse", "beside", "laptop")] = weak  # 17
    rules[("mouse", "beside", "monitor")] = weak  # 18
    rules[("chair", "above", "table")] = never  # 19: a chair is never on a desk
    rules[("table", "above", "table")] = never  # 20
    rules[("monitor", "above", "chair")] = never  # 21: (the paper's "chair above monitor", reversed)
    return rules


#: The 21 semantic relation priors of the office (§4, §5: "21 semantic relations"), mvrec's
#: values: positive (m(h) = 0.3 or 0.15) for the usual desk layout, categorical rejection
#: (m(h_n) = 1) for impossible ones.
OFFICE_RELATION_PRIORS: Mapping[tuple[str, str, str], BinaryMass] = MappingProxyType(_relation_priors())


def office_knowledge() -> SceneKnowledge:
    """Part weights and relation priors of the office scenes (:data:`OFFICE_PART_WEIGHTS`, …)."""
    return SceneKnowledge(
        part_weights=dict(OFFICE_PART_WEIGHTS), relation_priors=dict(OFFICE_RELATION_PRIORS)
    )


# ------------------------------------------------------------------------------------ config
@dataclass(frozen=True, slots=True, kw_only=True)
class IgnoranceConfig:
    """Every parameter of the ignorance-aware DS pipeline (units, defaults, sources).

    The defaults that are mvrec's choices were made on held-out seeds of ``mvrec bench
    ignorance``; what was measured for each (bench figures, the alternatives tried) is kept in
    ``docs/decisions/ignorance.md``.

    Attributes
    ----------
    variant : {"none", "absent", "present", "full"}, default "full"
        §5's four systems: no ignorance, absent-part ignorance only (occlusion and field of view,
        eq. 17–19), present-part ignorance only (area and distance, eq. 14–16), both.
    segmentation : CatSegmentationConfig
        §4: CAT radius, mean shift (10 px, 20), Canny, 3×3 closing, 100 px: its defaults.
    learning : PartLearningConfig
        Training of the part histograms (purity 0.6, per-part ``corr_min`` by Youden's J).  Its
        segmentation is replaced by ``segmentation``, so training and scenes agree.
    alignment : AlignmentConfig
        Low-level inference (§4): Monte Carlo trials, 4-DoF ICP, grouping: its defaults.
    masses : PartMassConfig
        Eq. 12–19: d_max 4 m (the simulator's sensor range), ε 2 cm, the null's q_0 (eq. 13), the
        unaware variants' masses.  Its ``variant`` is replaced
        by ``variant``.
    accumulation : AccumulationConfig
        Across views: discount α = 0.9 of each view's mass before it is combined.
    present_accumulation : {"cautious", "dempster"}, default "cautious"
        The rule that combines one found part's (discounted) masses of successive views.
        "dempster": Dempster's rule (:func:`mvrec.fusion.part_masses.accumulate_parts`), which
        treats the views as independent sources, so the same lookalike seen five times ends up
        nearly certain.  "cautious": Denœux's normalised cautious rule (:func:`cautious_binary`),
        made for sources that are not independent, as views of one static scene are not: it is
        idempotent (a view that repeats what is known changes nothing), a more committed view
        raises the belief, a vacuous (occluded) view leaves it, and evidence for and against
        still combine.  mvrec's choice (the paper has one view).
    theory : SceneTheoryConfig
        Scene stage (scale 0.1, §4.4) and the genetic algorithm.
    pixel_stride : int, default 2
        Every ``pixel_stride``-th row and column of the depth image is used, in training and on
        the scenes (2: 320 × 240 of a 640 × 480 frame), so the segments' 100 px minimum means
        400 px of the full image.  Not in the paper (Kinect Fusion clouds, up to a minute per
        scene); needed for the ≤ 2 s per scene budget: at full resolution the mean-shift filter
        alone takes about 1.5 s.  Full resolution, or smaller segments at stride 2, train every
        class and find more objects, but bring more false positives than true ones.
    model_points : int, default 300
        Points sampled per model part for the visibility test of eq. 17 (unitless).  300 points
        resolve a visibility to ±3 %; more costs time linearly.
    track_distance : float, default 0.35
        A hypothesis joins a track of the same model whose origin is within this fraction of
        the model's largest side (unitless; 0.35 × 1.5 m = 0.5 m for the desk, 4 cm for a mouse).
    track_min_distance : float, default 0.05
        … but at least this far (metres).
    relation_height : float, default 0.08
        "above"/"below": the subject's bottom within this of the object's top (metres); "beside":
        the two bottoms within it.
    relation_gap : float, default 0.15
        "beside": horizontal gap between the bounding boxes below this (metres).  The simulator's
        ground truth uses 0.10 m between footprints; boxes are a little larger.
    altitudes : mapping of model name to (min, max), default :data:`OFFICE_ALTITUDES`
        Height of a hypothesis' origin above the floor (world z, metres) allowed per model (§4's
        altitude boundaries); models not listed are not limited.
    absent_accumulation : {"union", "dempster"}, default "union"
        How the evidence about a missing part accumulates over views.  "dempster": each view's
        absent-part mass (eq. 19 from that view's visibility v) is combined view by view like
        the found parts' masses, by ``present_accumulation``'s rule (the cautious rule by
        default; Dempster's rule with ``present_accumulation="dempster"``).  "union": the model points of the part seen in empty space
        (eq. 17) are pooled over views, and eq. 18–19 are applied once to the pooled
        visibility — so a part whose place was half seen from one side and half from the other
        is seen absent (v = 1), which no single view shows (v ≤ ½, m(h_u) = 1), and one view's
        evidence is not counted again in every later view.  Identical for a single view.  mvrec's
        extension (the issue's "Across views").
    decision : {"theory", "belief_over_ignorance", "belief"}, default "theory"
        Which objects of the best scene theory are reported as known.  "theory": all of them
        (§4.4: the best theory *is* the recognition; the null hypotheses compete inside it,
        module docstring).  "belief_over_ignorance": only those whose belief also exceeds their
        ignorance (``m(h) > m(h_u)``), the others postponed "until enough information is
        gathered" (§3); "belief": those whose belief exceeds their disbelief.  Not in the paper;
        with d_max = 4 m (eq. 15) the first rejects every found part beyond 2 m.
    min_belief : float, default 0.0
        A reported object also needs semantic m(h) above this (unitless); 0: no extra condition.
    miss_disbelief : float, default 0.5
        Across views: the disbelief of a found part whose place a later (or earlier) view saw —
        in view and unoccluded: a surface there or empty space — without forming a hypothesis
        of the track (module docstring, step 5), unitless in [0, 1]; scaled by ``clip(2 w, 0,
        1)`` with w the fraction of the part's model points so seen (about half of a part faces
        the camera), then discounted by α (``accumulation``) like every view's mass.  Not 1
        because the front end also misses true parts: it formed a hypothesis of a true object
        in about half of the views that saw it (and of a lookalike in about 40 %).  0 turns
        misses off.  Only in the absent-aware variants, with ``absent_accumulation="union"``
        (the default).  Points seen in empty space also count here, so such a part gets both
        this and eq. 19's disbelief (``miss_includes_empty=False`` separates them).  Beyond the
        paper.
    surface_margin : float, default 0.03
        A model point counts as unoccluded for a miss when the measured depth is not more than
        this in front of it (metres); about the alignment's error (``AlignmentConfig``'s 2 cm
        fit distance) plus depth noise.
    retro_views : bool, default True
        Test a track created in a later view against the earlier views of the same recogniser
        (their depth maps are kept until :meth:`~IgnoranceRecognizer.reset`, about 0.3 MB per
        640 × 480 view at ``pixel_stride=2``: reset long runs): seen empty (eq. 17) or missed
        there.  mvrec's extension.
    miss_includes_empty : bool, default True
        Whether model points seen in empty space count in the w of ``miss_disbelief`` (True) or
        only points at a measured surface (False).
    miss_accumulation : {"dempster", "cautious"}, default "dempster"
        The rule that combines the misses (``miss_disbelief``) of successive views: Dempster's
        rule (each view's miss an independent failure of the front end, so n full misses give
        ``1 − (1 − m)^n``) or the idempotent cautious rule (:func:`cautious_binary`: a repeated
        miss counts once, as a repeated find does with ``present_accumulation="cautious"``).
        With "cautious" and a miss of 0.5, lookalikes survive; with a miss strong enough to
        remove them (0.7–0.9), true objects found in the first views are lost.  Neither rule
        makes E1 and E2 fall at every view.  Beyond the paper.
    retro_miss_accumulation : {"cautious", "dempster"}, default "cautious"
        The rule that combines the misses a new track gets from the views before it existed
        (``retro_views``).  Those views all missed the object before the front end first formed
        it, the same failure repeated, so by default they count once (the cautious rule, as
        repeated finds do); the misses of later views still follow ``miss_accumulation``.  With
        Dempster's rule a true object the front end found only from view 3 on carried
        1 − 0.5² = 0.75 disbelief from views 1 and 2, which its finds, combined cautiously,
        never outweighed.  Beyond the paper.
    null_context : bool, default True
        Give each track's null hypothesis (the unknown object on the same segments) the track's
        positive relation priors as subject (:meth:`IgnoranceRecognizer._null_context`): the
        unknown object standing where a clock on the desk stands is "above the table" too, so a
        relation prior (m(h) = 0.3) no longer lifts a lookalike over its own null by context
        alone; relation priors still decide between rival known objects, and categorical
        rejections are not copied.  mvrec's choice; False is the paper's behaviour (it attaches
        no context to the null).
    altitude_in_alignment : bool, default True
        Apply the altitude bounds (``altitudes``, §4) inside the Monte Carlo alignment
        (``pose_ok`` of :func:`mvrec.perception.part_alignment.align_objects`): a trial whose
        pose is out of bounds is neither refined nor ranked among the ``max_per_model`` best.
        With False the bounds are applied to the alignment's output, and the floor — flat,
        horizontal and larger than a table top — can take every table place, leaving the desk
        itself without a hypothesis.  mvrec's (the paper does not say where its bounds act).
    same_model_overlap : float, default 0.1
        Across views: two tracks of the same model whose bounding boxes, at the tracks' poses,
        share at least this fraction of the box volume (unitless, in [0, 1]; 0 turns the rule
        off) exclude each other in the scene theory, as two hypotheses on one segment do.  §4.4
        regards each classified segment as a gene, so a theory explains a surface by one object
        at most; but a surface seen in two views is two segments, so a second track of one
        object, formed from a later view's segments beyond ``track_distance``, shared no gene
        with the first and both entered the theory.  Two objects of one model cannot
        interpenetrate, so such a pair gets a shared gene, held by their null hypotheses too
        (:meth:`IgnoranceRecognizer._shared_genes`): the theory holds one of the two tracks or
        one unknown object there.  The share is estimated on an 8 × 8 × 8 grid of cell centres
        of each box tested in the other, the larger of the two directions (:func:`_box_share`).
        mvrec's extension (the paper has one view).
    twin_not_missed : bool, default True
        Across views: a track gets no evidence from a view that found its twin, a track of
        the same model whose bounding box shares at least ``same_model_overlap`` of its volume
        (:meth:`IgnoranceRecognizer._share_space`): neither a miss (``miss_disbelief``) nor the
        seen-empty space of its missing parts (eq. 17) under its own pose.  Such a pair is one
        object seen twice (two tracks formed from different views' segments); the front end
        found it in this view, only under the other track's id and pose, so the view is not
        evidence that it is gone.  The rule spares a lookalike's twin too.  mvrec's (the paper
        has one view).
    empty_repool : bool, default True
        With ``absent_accumulation="union"``, the pooled visibility of eq. 18 refers to one
        pose, the track's: when a track takes the pose of a better hypothesis (higher per-view
        belief), the seen-empty points pooled so far are recomputed under the new pose from the
        kept views (:meth:`IgnoranceRecognizer._repooled`; each view tests the parts it did not
        find), and a view whose hypothesis joins the track without changing its pose tests its
        missing parts under the track's pose, not under its own hypothesis' pose.  With False
        each view's masks are pooled under that view's hypothesis' pose and kept, and a union of
        points of different poses can show a true object's part in empty space that no single
        pose puts there.  The recomputation needs ``retro_views`` (the kept depth maps);
        identical for a single view.  mvrec's (the paper has one view).
    untrained_empty : bool, default False
        Whether parts that the library could not learn (:attr:`PartLibrary.untrained`: no
        training segment, such as thin arms, legs and the laptop's flat base) are tested for
        empty space (eq. 17) in the views that formed no hypothesis of a track.  A single view's
        hypothesis never tests them
        (:attr:`mvrec.perception.part_alignment.ObjectHypothesis.missing` lists trained parts
        only), so False is the same rule across views.  With True such a part could only ever
        collect disbelief: the alignment's pose errors put a thin part's points into empty
        space.  mvrec's.
    """

    variant: IgnoranceVariant = "full"
    segmentation: CatSegmentationConfig = field(default_factory=CatSegmentationConfig)
    learning: PartLearningConfig = field(default_factory=PartLearningConfig)
    alignment: AlignmentConfig = field(default_factory=AlignmentConfig)
    masses: PartMassConfig = field(default_factory=PartMassConfig)
    accumulation: AccumulationConfig = field(default_factory=AccumulationConfig)
    present_accumulation: str = "cautious"
    theory: SceneTheoryConfig = field(default_factory=SceneTheoryConfig)
    pixel_stride: int = 2
    model_points: int = 300
    track_distance: float = 0.35
    track_min_distance: float = 0.05
    relation_height: float = 0.08
    relation_gap: float = 0.15
    altitudes: Mapping[str, tuple[float, float]] = field(default_factory=lambda: dict(OFFICE_ALTITUDES))
    absent_accumulation: str = "union"
    decision: str = "theory"
    min_belief: float = 0.0
    miss_disbelief: float = 0.5
    surface_margin: float = 0.03
    retro_views: bool = True
    miss_includes_empty: bool = True
    miss_accumulation: str = "dempster"
    retro_miss_accumulation: str = "cautious"
    null_context: bool = True
    altitude_in_alignment: bool = True
    same_model_overlap: float = 0.1
    twin_not_missed: bool = True
    empty_repool: bool = True
    untrained_empty: bool = False

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ConfigError(
                f"variant must be one of {list(VARIANTS)} (§5's four systems); got {self.variant!r}"
            )
        checks = (
            ("segmentation", CatSegmentationConfig),
            ("learning", PartLearningConfig),
            ("alignment", AlignmentConfig),
            ("masses", PartMassConfig),
            ("accumulation", AccumulationConfig),
            ("theory", SceneTheoryConfig),
        )
        for name, typ in checks:
            if not isinstance(getattr(self, name), typ):
                raise ConfigError(
                    f"IgnoranceConfig.{name} must be a {typ.__name__}; got {type(getattr(self, name)).__name__}"
                )
        for name, lo in (("pixel_stride", 1), ("model_points", 10)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
                raise ConfigError(f"IgnoranceConfig.{name} must be an integer ≥ {lo}; got {v!r}")
        for name in ("track_distance", "track_min_distance", "relation_height", "relation_gap"):
            if check_finite(getattr(self, name), f"IgnoranceConfig.{name}") <= 0:
                raise ConfigError(
                    f"IgnoranceConfig.{name} must be a positive number; got {getattr(self, name)!r}"
                )
        for name in (
            "retro_views",
            "miss_includes_empty",
            "null_context",
            "altitude_in_alignment",
            "empty_repool",
            "untrained_empty",
            "twin_not_missed",
        ):
            if not isinstance(getattr(self, name), bool | np.bool_):
                raise ConfigError(
                    f"IgnoranceConfig.{name} must be True or False; got {getattr(self, name)!r}"
                )
        if self.present_accumulation not in ("cautious", "dempster"):
            raise ConfigError(
                f"present_accumulation must be 'cautious' or 'dempster'; got {self.present_accumulation!r}"
            )
        if self.absent_accumulation not in ("union", "dempster"):
            raise ConfigError(
                f"absent_accumulation must be 'union' or 'dempster'; got {self.absent_accumulation!r}"
            )
        if self.miss_accumulation not in ("cautious", "dempster"):
            raise ConfigError(
                f"miss_accumulation must be 'cautious' or 'dempster'; got {self.miss_accumulation!r}"
            )
        if self.retro_miss_accumulation not in ("cautious", "dempster"):
            raise ConfigError(
                "retro_miss_accumulation must be 'cautious' or 'dempster'; "
                f"got {self.retro_miss_accumulation!r}"
            )
        if self.decision not in ("theory", "belief_over_ignorance", "belief"):
            raise ConfigError(
                f"decision must be 'theory', 'belief_over_ignorance' or 'belief'; got {self.decision!r}"
            )
        if check_finite(self.surface_margin, "surface_margin") < 0:
            raise ConfigError(f"surface_margin must be a distance ≥ 0 (metres); got {self.surface_margin!r}")
        if not 0.0 <= check_finite(self.miss_disbelief, "miss_disbelief") <= 1.0:
            raise ConfigError(f"miss_disbelief is a mass and must lie in [0, 1]; got {self.miss_disbelief!r}")
        v = self.same_model_overlap
        if not 0.0 <= check_finite(v, "same_model_overlap") <= 1.0:
            raise ConfigError(
                f"same_model_overlap is a fraction of a box volume in [0, 1] (0: off); got {v!r}"
            )
        if not 0.0 <= check_finite(self.min_belief, "min_belief") < 1.0:
            raise ConfigError(f"min_belief must lie in [0, 1); got {self.min_belief!r}")
        object.__setattr__(self, "altitudes", _checked_altitudes(self.altitudes))
        object.__setattr__(self, "masses", replace(self.masses, variant=self.variant))
        object.__setattr__(self, "learning", replace(self.learning, segmentation=self.segmentation))

    def to_json(self) -> str:
        """The configuration as JSON (nested configs as objects)."""

        def plain(x: Any) -> Any:
            if hasattr(x, "__dataclass_fields__"):
                return {f.name: plain(getattr(x, f.name)) for f in fields(x)}
            return x

        return json.dumps(plain(self), sort_keys=True)

    @classmethod
    def rgbd(cls) -> IgnoranceConfig:
        """The paper's system with mvrec's front end for RGB-D frames (not in the paper).

        Three changes to the defaults, each an option described where it lives:

        * ``segmentation.support_segments=True``: segments also from 3-D clusters above the
          horizontal supports (desk tops), which the small objects need
          (:attr:`CatSegmentationConfig.support_segments`);
        * ``segmentation.min_pixels=50``: segments down to 50 px of the strided image;
        * ``learning.colour_bins=8``: the colour test of the part hypotheses
          (:attr:`PartLearningConfig.colour_bins`), which rejects the lookalikes those smaller
          segments bring.

        Frames then need their colour image, registered to the depth image.  On the held-out
        seeds 1–4 of ``mvrec bench ignorance`` the full system's E1 fell from 0.65–0.76 to
        0.39–0.56 and E2 from 0.17–0.23 to 0.09–0.11, at 0.27–0.37 s per scene
        (``docs/decisions/ignorance.md``, 2026-12-25, "a colour test").
        """
        return cls(
            segmentation=CatSegmentationConfig(support_segments=True, min_pixels=50),
            learning=PartLearningConfig(colour_bins=8),
        )

    @classmethod
    def from_json(cls, text: str) -> IgnoranceConfig:
        """Inverse of :meth:`to_json`: ``IgnoranceConfig.from_json(c.to_json()) == c``.

        Nested configs are JSON objects of their fields; a field left out takes its default,
        so a file may hold only what it changes.  As in the constructor, ``learning``'s
        segmentation and ``masses``' variant are replaced by ``segmentation`` and ``variant``.
        Read by :func:`mvrec._config_json.config_from_json`, as every pipeline's config is.

        Raises
        ------
        ConfigError
            If ``text`` is not a JSON object, a key names no field (the message names it, where
            it is, and the known fields), a nested config is not an object, an ``altitudes``
            entry is not a (min, max) pair, or a value is out of range (the configs' own checks).
        """
        return config_from_json(cls, text)


def _checked_altitudes(value: object) -> dict[str, tuple[float, float]]:
    """``IgnoranceConfig.altitudes`` checked: model name → (min, max) metres, min ≤ max, no NaN
    (±inf is "no bound"); a copy of float pairs.  ConfigError naming the model otherwise."""
    if not isinstance(value, Mapping):
        raise ConfigError(
            f"IgnoranceConfig.altitudes must be a mapping of model name to (min, max) metres above the "
            f"floor; got {type(value).__name__} {value!r}"
        )
    out: dict[str, tuple[float, float]] = {}
    for model, pair in value.items():
        ok = (
            isinstance(model, str)
            and isinstance(pair, tuple | list)
            and len(pair) == 2
            and all(
                isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)
                for v in pair
            )
        )
        if ok:
            lo, hi = float(pair[0]), float(pair[1])
            ok = not (math.isnan(lo) or math.isnan(hi)) and lo <= hi
        if not ok:
            raise ConfigError(
                f"IgnoranceConfig.altitudes[{model!r}] must be (min, max), metres above the floor with "
                f"min ≤ max (±inf: no bound); got {pair!r}"
            )
        out[model] = (lo, hi)
    return out


# ----------------------------------------------------------------------------------- strides
def _strided_intrinsics(K: CameraIntrinsics, stride: int) -> CameraIntrinsics:
    """Intrinsics of the image made of every ``stride``-th row and column (pixel (0, 0) kept)."""
    if stride == 1:
        return K
    return CameraIntrinsics(
        fx=K.fx / stride,
        fy=K.fy / stride,
        cx=K.cx / stride,
        cy=K.cy / stride,
        width=-(-K.width // stride),
        height=-(-K.height // stride),
    )


def _require_depth_and_pose(frame: Frame, where: str) -> None:
    """Raise InputError unless ``frame`` has the depth and the pose this pipeline needs."""
    if frame.depth is None or (frame.T_odom_cam is None and frame.T_world_cam is None):
        what = "depth image" if frame.depth is None else "pose (T_odom_cam or T_world_cam)"
        raise InputError(
            f"{where} (observer {frame.observer!r}, t={frame.t}) has no {what}; this pipeline needs "
            "both: depth for the front end, the pose for gravity and the world frame",
            source="frames",
        )


def _strided_frame(frame: Frame, stride: int) -> Frame:
    if stride == 1 or frame.depth is None:
        return frame
    depth = np.ascontiguousarray(np.asarray(frame.depth)[::stride, ::stride])
    rgb = None if frame.rgb is None else np.ascontiguousarray(np.asarray(frame.rgb)[::stride, ::stride])
    return replace(
        frame,
        depth=depth,
        rgb=rgb,
        mask=None,
        rois=(),
        intrinsics=_strided_intrinsics(frame.intrinsics, stride),
    )


def _strided_truth(gt: FrameGroundTruth, stride: int) -> FrameGroundTruth:
    if stride == 1:
        return gt
    im = None if gt.instance_mask is None else np.asarray(gt.instance_mask)[::stride, ::stride]
    pm = None if gt.part_mask is None else np.asarray(gt.part_mask)[::stride, ::stride]
    return replace(gt, instance_mask=im, part_mask=pm)


# --------------------------------------------------------------------------------- knowledge
def group_parts(model: ObjectModel, groups: Mapping[str, Sequence[str]]) -> ObjectModel:
    """The model with its mesh parts merged into the recogniser's parts (``groups``: part → mesh parts).

    Raises
    ------
    InputError
        If the model has no part labels or a group names a mesh part it does not have.
    """
    mesh = model.mesh
    if mesh is None or mesh.triangle_parts is None:
        raise InputError(f"model {model.name!r} has no labelled mesh; its parts cannot be grouped")
    new_names = tuple(groups)
    remap = np.full(len(mesh.part_names), -1, dtype=np.int64)
    for g, (_, members) in enumerate(groups.items()):
        for m in members:
            if m not in mesh.part_names:
                raise InputError(
                    f"part group of {model.name!r} names {m!r}; the mesh has {list(mesh.part_names)}"
                )
            remap[mesh.part_names.index(m)] = g
    if np.any(remap < 0):
        left = [mesh.part_names[i] for i in np.flatnonzero(remap < 0)]
        raise InputError(
            f"part groups of {model.name!r} leave mesh parts {left} out; give every part a group"
        )
    new_mesh = replace(mesh, triangle_parts=remap[np.asarray(mesh.triangle_parts)], part_names=new_names)
    return replace(model, mesh=new_mesh)


def single_part(model: ObjectModel, part: str = "body") -> ObjectModel:
    """The model as one part named ``part``: every triangle of its mesh labelled 0.

    For a one-piece object whose mesh carries no part labels, as a BOP dataset's models do
    (:func:`mvrec.data.bop.read_bop_models`).  :func:`train_ignorance` then learns its part from
    training frames whose ground truth has only instance masks (BOP's ``mask_visib``).  The
    paper's complex objects (§5: chair, lamp, laptop, monitor, table) need their parts labelled.

    Raises
    ------
    InputError
        If the model has no mesh, or ``part`` is not a non-empty string.
    """
    if not isinstance(model, ObjectModel):
        raise InputError(f"model must be an ObjectModel; got {type(model).__name__}", source="model")
    if not isinstance(part, str) or not part:
        raise InputError(f"part must be a non-empty name; got {part!r}", source="part")
    mesh = model.mesh
    if mesh is None:
        raise InputError(
            f"model {model.name!r} has no mesh; one part needs the triangles to label", source="model"
        )
    labels = np.zeros(len(mesh.triangles), dtype=np.int64)
    return replace(model, mesh=replace(mesh, triangle_parts=labels, part_names=(part,)))


def _one_part_truth(gt: FrameGroundTruth, models: Mapping[str, ObjectModel], where: str) -> FrameGroundTruth:
    """The ground truth with a part mask made from its instance mask: each visible instance is
    one part (``instance_id * 1000 + 1``), which is right for one-part models only.

    InputError naming the model if a known model of several parts is visible in the frame, or if
    the ground truth has no instance mask either."""
    if gt.instance_mask is None:
        raise InputError(
            f"{where}: the ground truth has neither a part mask nor an instance mask; the part histograms "
            "are learnt from labelled pixels (FrameGroundTruth.part_mask, or instance_mask for one-part "
            "models)",
            source="training",
        )
    inst = np.asarray(gt.instance_mask).astype(np.int64)
    seen = set(np.unique(inst).tolist())
    names: dict[str, tuple[str, ...]] = {}
    for o in gt.objects:
        m = models.get(o.model)
        parts = ("object",) if m is None else m.part_names  # an unknown object: one negative part
        if len(parts) > 1 and o.instance_id in seen:  # (no parts: learn_part_library says so)
            raise InputError(
                f"{where} has no part mask, and {o.model!r} (instance {o.instance_id}) is visible with "
                f"{len(parts)} parts {list(parts)}: an instance mask cannot tell them apart. Give the "
                "frames part masks (FrameGroundTruth.part_mask: instance_id * 1000 + part index + 1), or "
                "make the model one part (single_part)",
                source="training",
            )
        names[o.model] = parts
    return replace(gt, part_mask=np.where(inst > 0, inst * 1000 + 1, 0), part_names=names)


def group_ground_truth(
    gt: FrameGroundTruth, groups: Mapping[str, Mapping[str, Sequence[str]]]
) -> FrameGroundTruth:
    """A frame's ground truth with part masks relabelled by the part groups (models without groups unchanged)."""
    if gt.part_mask is None:
        raise InputError("the ground truth has no part mask; render the training frames with part masks")
    pm = np.asarray(gt.part_mask).copy()
    names = dict(gt.part_names)
    src = np.asarray(gt.part_mask)
    for o in gt.objects:
        g = groups.get(o.model)
        old = gt.part_names.get(o.model)
        if g is None or not old:
            continue
        for gi, (_, members) in enumerate(g.items()):
            for m in members:
                if m in old:
                    pm[src == o.instance_id * 1000 + old.index(m) + 1] = o.instance_id * 1000 + gi + 1
        names[o.model] = tuple(g)
    return replace(gt, part_mask=pm, part_names=names)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class IgnoranceKnowledge:
    """What the pipeline knows: the models (parts grouped), their part histograms and point samples.

    Attributes
    ----------
    models : tuple of ObjectModel
        The database models with the recogniser's parts.
    library : PartLibrary
        Learned part histograms, thresholds and areas (§4).
    part_points : mapping of (model, part) to (n, 3) array
        Points sampled on each part's surface in the object frame (eq. 17's model points).
    clouds : mapping of model name to ModelCloud
        The part-labelled model clouds of the Monte Carlo alignment (§4).
    knowledge : SceneKnowledge
        Part weights and relation priors (§4.3–4.4).
    focal_px : float, optional
        Focal length (pixels) of the training images as the segmentation saw them (``fx`` over
        ``pixel_stride``, the median over the training frames); None if not known.  Segment
        sizes are pixels (``CatSegmentationConfig.min_pixels``), so frames at another scale
        find other segments: :class:`IgnoranceRecognizer` warns
        (:class:`~mvrec.errors.ImageScaleWarning`) when a frame's differs by more than
        :data:`SCALE_TOLERANCE`.
    """

    models: tuple[ObjectModel, ...]
    library: PartLibrary
    part_points: Mapping[tuple[str, str], FloatArray]
    clouds: Mapping[str, ModelCloud]
    knowledge: SceneKnowledge
    focal_px: float | None = None

    def model(self, name: str) -> ObjectModel:
        """The (part-grouped) model called ``name``."""
        for m in self.models:
            if m.name == name:
                return m
        raise InputError(f"no model {name!r}; the knowledge has {[m.name for m in self.models]}")


def _sample_parts(
    models: Sequence[ObjectModel], n: int, rng: np.random.Generator
) -> dict[tuple[str, str], FloatArray]:
    out: dict[tuple[str, str], FloatArray] = {}
    for m in models:
        mesh = m.mesh
        if mesh is None:
            continue
        for name in mesh.part_names:
            pts, _ = mesh.part(name).sample_points(n, rng=rng)
            out[(m.name, name)] = np.asarray(pts, dtype=np.float64)
    return out


def train_ignorance(
    models: Sequence[ObjectModel],
    training: Sequence[Any],
    *,
    config: IgnoranceConfig | None = None,
    part_groups: Mapping[str, Mapping[str, Sequence[str]]] | None = None,
    knowledge: SceneKnowledge | None = None,
    progress: Progress | None = None,
    rng: int | np.random.Generator | None = 0,
) -> IgnoranceKnowledge:
    """Learn the part histograms from labelled training scenes (§5, "training set").

    Parameters
    ----------
    models : sequence of ObjectModel
        The database models (with labelled mesh parts; a one-piece model without labels, such
        as a BOP dataset's, as :func:`single_part` makes it).
    training : sequence of Scenario or Sequence
        Labelled training scenes (:func:`mvrec.sim.office.office_training_scenarios`, or a
        recorded :class:`~mvrec.data.Sequence` with ground truth, e.g. from
        :func:`mvrec.data.bop.read_bop_dataset`), rendered here if they are scenarios.  Their
        ground truth needs part masks; a frame with only an instance mask is used when every
        known model visible in it has one part (each instance is then its part).
    config : IgnoranceConfig, optional
        Segmentation and learning parameters (the variant does not matter here).
    part_groups : mapping, optional
        Recogniser parts of each class as groups of mesh parts; default
        :data:`mvrec.sim.office.PART_GROUPS` for the classes it lists.
    knowledge : SceneKnowledge, optional
        Part weights and relation priors; default :func:`office_knowledge`.
    progress : callable(done, total), optional
        After each training scene.
    rng : int or Generator, default 0
        For the model point samples.

    Returns
    -------
    IgnoranceKnowledge

    Raises
    ------
    InputError
        If no training scene is given, a scene lacks ground truth, a model lacks parts, or a
        frame without a part mask shows a known model of several parts.
    """
    from mvrec.data import Sequence as FrameSequence

    cfg = IgnoranceConfig() if config is None else config
    if part_groups is None:
        from mvrec.sim.office import PART_GROUPS

        part_groups = PART_GROUPS
    items = list(training)
    if not items:
        raise InputError(
            "training is empty; give labelled training scenes (office_training_scenarios)", source="training"
        )
    grouped = tuple(group_parts(m, part_groups[m.name]) if m.name in part_groups else m for m in models)
    by_name = {m.name: m for m in grouped}
    frames: list[Frame] = []
    gts: list[FrameGroundTruth] = []
    for i, item in enumerate(items):
        seq = item if isinstance(item, FrameSequence) else item.simulate()
        if seq.ground_truth is None:
            raise InputError(
                f"training scene {i} has no ground truth; it must be labelled", source="training"
            )
        for k, (f, g) in enumerate(zip(seq.frames, seq.ground_truth, strict=True)):
            if g.part_mask is None:  # one-part models: their instance masks are their part masks
                g = _one_part_truth(g, by_name, f"training scene {i}, frame {k}")
            frames.append(_strided_frame(f, cfg.pixel_stride))
            gts.append(_strided_truth(group_ground_truth(g, part_groups), cfg.pixel_stride))
        if progress is not None:
            progress(i + 1, len(items))
    library = learn_part_library(frames, gts, grouped, config=cfg.learning)
    gen = as_rng(rng)
    points = _sample_parts(grouped, cfg.model_points, gen)
    return IgnoranceKnowledge(
        models=grouped,
        library=library,
        part_points=points,
        clouds=model_clouds(grouped, rng=gen),
        knowledge=office_knowledge() if knowledge is None else knowledge,
        focal_px=float(np.median([f.intrinsics.fx for f in frames])),  # the strided frames'
    )


SCALE_TOLERANCE = 0.25
"""Relative difference (unitless) between a frame's focal length in pixels, over
``pixel_stride``, and the training images' (:attr:`IgnoranceKnowledge.focal_px`) beyond which
:class:`IgnoranceRecognizer` warns (:class:`~mvrec.errors.ImageScaleWarning`): an object then
covers (1 ± 0.25)² ≈ 0.56–1.56 times the pixels it would have in training, so the 100 px
segment minimum and the learnt part histograms stand for other segments."""


def _scale_notes(frames: Sequence[Frame], knowledge: IgnoranceKnowledge, stride: int) -> list[str]:
    """An :class:`~mvrec.errors.ImageScaleWarning` and a note for each frame whose pixel scale
    is not the training images' (:data:`SCALE_TOLERANCE`)."""
    trained = knowledge.focal_px
    if trained is None:
        return []
    notes = []
    for f in frames:
        seen = f.intrinsics.fx / stride
        if abs(seen / trained - 1.0) <= SCALE_TOLERANCE:
            continue
        note = (
            f"frame {f.index} of {f.observer!r} (t={f.t:g} s) is seen at a focal length of {seen:.0f} px "
            f"({f.intrinsics.width} × {f.intrinsics.height}, pixel_stride {stride}), the knowledge was "
            f"trained at {trained:.0f} px: segments are counted in pixels, so objects cover "
            f"{(seen / trained) ** 2:.2g}× the pixels they covered in training and other segments are "
            "found. Train on images of this size, or set IgnoranceConfig.pixel_stride so that the two "
            "match (the same config for training and recognition)"
        )
        warnings.warn(note, ImageScaleWarning, stacklevel=3)
        notes.append(note)
    return notes


# ------------------------------------------------------------------------------ view evidence
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ViewHypothesis:
    """One object hypothesis of one view, with its raw part evidence (variant-independent).

    Attributes
    ----------
    model : str
    T_world_obj : (4, 4) array
    present : tuple of PresentPart
        Found parts (segment ids are global: unique across views).
    absent : tuple of AbsentPart
        Missing parts with their visibility (eq. 18).
    segments : frozenset of int
        Global ids of the segments it explains.
    """

    model: str
    T_world_obj: Transform
    present: tuple[PresentPart, ...]
    absent: tuple[AbsentPart, ...]
    segments: frozenset[int]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ViewEvidence:
    """What the front end found in one frame (:meth:`IgnoranceRecognizer.observe`).

    Attributes
    ----------
    t : float
        Seconds.
    observer : str
    T_world_cam : (4, 4) array
        Pose used (odometry, else true).
    depth : (H, W) float32 array
        The depth map, kept for the absent-part test of other tracks (eq. 17).
    intrinsics : CameraIntrinsics
    hypotheses : tuple of ViewHypothesis
    n_segments : int
        Segments of the view (all of them, also those without a part hypothesis).
    notes : tuple of str
    """

    t: float
    observer: str
    T_world_cam: Transform
    depth: DepthImage
    intrinsics: CameraIntrinsics
    hypotheses: tuple[ViewHypothesis, ...]
    n_segments: int
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ObjectTrack:
    """The accumulated evidence about one object hypothesis over views (across views, step 5).

    Attributes
    ----------
    track_id : int
    model : str
    T_world_obj : (4, 4) array
        Pose of the hypothesis with the highest per-view belief so far.
    best_belief : float
        That belief (metric stage of its view, unweighted by relations).
    parts : mapping of part name to PartTrack
    segments : frozenset of int
        Every global segment id its hypotheses explained.
    views : int
        Views that contributed (as present or absent evidence).
    observers : tuple of str
    empty : mapping of part name to (n,) bool array
        With ``absent_accumulation="union"``: which of the part's model points
        (:attr:`IgnoranceKnowledge.part_points`) some view has seen to lie in empty space
        (eq. 17), in a view where the part was not found.
    nulls : mapping of part name to PartTrack
        The null hypothesis' (unknown object's) mass on the segments of each found part
        (:func:`mvrec.fusion.part_masses.null_part_mass`), accumulated over the views in which
        the part was found, by the same rule as the part's own mass.
    misses : mapping of part name to PartTrack
        Disbelief from views that saw the place of a found part but formed no hypothesis of the
        track (:meth:`IgnoranceRecognizer._missed`), combined over views by the rule
        ``IgnoranceConfig.miss_accumulation`` (default Dempster's rule).
    found_in : mapping of int to frozenset of str
        For each view that formed a hypothesis of the track (its index among the views the
        recogniser integrated since :meth:`~IgnoranceRecognizer.reset`), the parts it found;
        the other parts are the ones that view tests for empty space
        (``IgnoranceConfig.empty_repool``).
    """

    track_id: int
    model: str
    T_world_obj: Transform
    best_belief: float
    parts: Mapping[str, PartTrack]
    segments: frozenset[int]
    views: int = 0
    observers: tuple[str, ...] = ()
    empty: Mapping[str, np.ndarray] = field(default_factory=dict)
    nulls: Mapping[str, PartTrack] = field(default_factory=dict)
    misses: Mapping[str, PartTrack] = field(default_factory=dict)
    found_in: Mapping[int, frozenset[str]] = field(default_factory=dict)


# -------------------------------------------------------------------------------- relations
def _world_box(mesh: TriangleMesh, T: Transform) -> tuple[FloatArray, FloatArray]:
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    w = corners @ T[:3, :3].T + T[:3, 3]
    return w.min(axis=0), w.max(axis=0)


def detect_relations(
    models: Sequence[ObjectModel],
    poses: Sequence[Transform],
    *,
    height_tolerance: float = 0.08,
    gap: float = 0.15,
) -> tuple[Relation, ...]:
    """Semantic relations (above, below, beside) between posed models, from their world bounding boxes.

    ``i above j`` (and ``j below i``) when i's bottom is within ``height_tolerance`` of j's top
    and i's centre lies over j's box; ``i beside j`` (both ways) when their bottoms are within
    ``height_tolerance`` and the horizontal gap between their boxes is below ``gap`` (metres).

    Parameters
    ----------
    models : sequence of ObjectModel
        With meshes.
    poses : sequence of (4, 4) arrays
        ``T_world_obj`` of each (world z up).
    """
    if len(models) != len(poses):
        raise InputError(f"models and poses must pair up; got {len(models)} and {len(poses)}")
    boxes = []
    for m, T in zip(models, poses, strict=True):
        if m.mesh is None:
            raise InputError(f"model {m.name!r} has no mesh; relations need its extent")
        boxes.append(_world_box(m.mesh, np.asarray(T, dtype=np.float64)))
    out: list[Relation] = []
    n = len(boxes)
    for i in range(n):
        lo_i, hi_i = boxes[i]
        c_i = (lo_i + hi_i) / 2
        for j in range(n):
            if i == j:
                continue
            lo_j, hi_j = boxes[j]
            over = lo_j[0] <= c_i[0] <= hi_j[0] and lo_j[1] <= c_i[1] <= hi_j[1]
            if over and abs(lo_i[2] - hi_j[2]) <= height_tolerance:
                out.append(Relation(i, "above", j))
                out.append(Relation(j, "below", i))
            elif j > i and abs(lo_i[2] - lo_j[2]) <= height_tolerance:
                dx = max(lo_j[0] - hi_i[0], lo_i[0] - hi_j[0], 0.0)
                dy = max(lo_j[1] - hi_i[1], lo_i[1] - hi_j[1], 0.0)
                if math.hypot(dx, dy) < gap:
                    out.append(Relation(i, "beside", j))
                    out.append(Relation(j, "beside", i))
    return tuple(out)


def cautious_binary(m1: BinaryMass, m2: BinaryMass) -> BinaryMass:
    """Denœux's normalised cautious rule of two non-dogmatic masses on the binary frame.

    Each mass is the conjunctive sum of two simple support functions, on {h} with weight
    ``w_h = m(h_u) / (m(h) + m(h_u))`` and on {¬h} with ``w_n = m(h_u) / (m(h_n) + m(h_u))``
    (its canonical decomposition); the rule keeps the smaller weight of each, recombines
    (``m(h) ∝ (1 − w_h) w_n``, ``m(h_n) ∝ w_h (1 − w_n)``, ``m(h_u) ∝ w_h w_n``) and normalises
    the conflict ``(1 − w_h)(1 − w_n)`` away.  It is commutative, associative and idempotent
    (``cautious_binary(m, m) == m``), and the vacuous mass is its neutral element.  A dogmatic
    mass (``m(h_u) = 0``) has no decomposition; it is returned as is when met (callers discount
    first: with α < 1 no view mass is dogmatic).

    Written by hand (a few lines; no maintained library has it).

    References
    ----------
    T. Denœux, "Conjunctive and disjunctive combination of belief functions induced by
    nondistinct bodies of evidence", Artificial Intelligence 172 (2008) 234–264.

    Examples
    --------
    >>> m = BinaryMass(0.5, 0.1, 0.4)
    >>> [round(x, 9) for x in cautious_binary(m, m).as_tuple()]
    [0.5, 0.1, 0.4]
    >>> [round(x, 4) for x in cautious_binary(m, BinaryMass(0.7, 0.0, 0.3)).as_tuple()]
    [0.6512, 0.0698, 0.2791]
    """
    if m1.ignorance <= 0.0:
        return m1
    if m2.ignorance <= 0.0:
        return m2
    w_h = min(m1.ignorance / (m1.h + m1.ignorance), m2.ignorance / (m2.h + m2.ignorance))
    w_n = min(m1.ignorance / (m1.not_h + m1.ignorance), m2.ignorance / (m2.not_h + m2.ignorance))
    h, n, u = (1.0 - w_h) * w_n, w_h * (1.0 - w_n), w_h * w_n
    total = h + n + u  # 1 − conflict; > 0 since w_h, w_n > 0
    return BinaryMass(h / total, n / total, max(1.0 - h / total - n / total, 0.0))


def _seen_empty(
    points_obj: FloatArray, T_cam_obj: Transform, depth: np.ndarray, K: CameraIntrinsics, epsilon: float
) -> tuple[np.ndarray, int]:
    """Per model point: does the measured surface lie more than ε behind it (eq. 17's T(k − d − ε))?

    Returns the (n,) bool mask and the number of points in front of the camera inside the image.
    Points outside the image or on pixels without depth are not seen empty.  The per-point form
    of :func:`mvrec.fusion.part_masses.part_visibility` (which returns counts only).
    """
    p = points_obj @ T_cam_obj[:3, :3].T + T_cam_obj[:3, 3]
    z = p[:, 2]
    out = np.zeros(len(p), dtype=bool)
    front = z > 1e-6
    u = np.full(len(p), -1, dtype=np.int64)
    v = np.full(len(p), -1, dtype=np.int64)
    u[front] = np.rint(K.fx * p[front, 0] / z[front] + K.cx).astype(np.int64)
    v[front] = np.rint(K.fy * p[front, 1] / z[front] + K.cy).astype(np.int64)
    inside = front & (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)
    k = depth[v[inside], u[inside]]
    out[inside] = (k > 0) & (k - z[inside] - epsilon > 0)  # eq. 17
    return out, int(np.count_nonzero(inside))


def _seen_surface(
    points_obj: FloatArray,
    T_cam_obj: Transform,
    depth: np.ndarray,
    K: CameraIntrinsics,
    margin: float,
    *,
    include_empty: bool = True,
    empty_margin: float = 0.02,
) -> float:
    """Fraction of a part's model points whose pixel shows a surface within ``margin`` of the point's depth.

    The part's place is in view and not occluded, and something is there: had the front end
    recognised it, the part would have been found.  (Points seen in empty space, eq. 17, and
    occluded points do not count.)
    """
    p = points_obj @ T_cam_obj[:3, :3].T + T_cam_obj[:3, 3]
    z = p[:, 2]
    front = z > 1e-6
    if not np.any(front):
        return 0.0
    u = np.rint(K.fx * p[front, 0] / z[front] + K.cx).astype(np.int64)
    v = np.rint(K.fy * p[front, 1] / z[front] + K.cy).astype(np.int64)
    inside = (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)
    k = depth[v[inside], u[inside]]
    zi = z[front][inside]
    seen = (k > 0) & (k >= zi - margin)  # nothing in front of it
    if not include_empty:
        seen &= k - zi - empty_margin <= 0  # … but not seen empty (that is eq. 17's evidence)
    return float(np.count_nonzero(seen)) / len(p)


def _box_share(mesh: TriangleMesh, T_a: Transform, T_b: Transform, cells: int = 8) -> float:
    """Fraction of the volume of a model's bounding box at pose ``T_a`` that lies inside the same box at ``T_b``.

    Estimated on the ``cells``³ cell centres of a regular grid of each box, tested in the other
    box; the larger of the two directions (unitless, 0 for disjoint boxes, 1 for equal poses).
    """
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    axes = [lo[i] + (np.arange(cells) + 0.5) * (hi[i] - lo[i]) / cells for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    best = 0.0
    for T_from, T_to in ((T_a, T_b), (T_b, T_a)):
        T = invert(np.asarray(T_to, dtype=np.float64)) @ np.asarray(T_from, dtype=np.float64)
        q = grid @ T[:3, :3].T + T[:3, 3]
        inside = np.all((q >= lo) & (q <= hi), axis=1)
        best = max(best, float(np.count_nonzero(inside)) / len(grid))
    return best


# ------------------------------------------------------------------------------- recogniser
_SEGMENT_STRIDE = 100_000
"""Global segment id = view number × this + segment label (labels stay far below it)."""


class IgnoranceRecognizer(DepthGate):
    """The ignorance-aware DS system as a :class:`~mvrec.data.Recognizer`, accumulating over views.

    Parameters
    ----------
    knowledge : IgnoranceKnowledge
        From :func:`train_ignorance`.
    config : IgnoranceConfig, optional
    rng : int, Generator or None, default 0
        Seeds the Monte Carlo alignment and the genetic search (same seed, same result; every
        :meth:`reset` starts again from it, a Generator from its state when given; None draws
        fresh entropy, not reproducible).  Each
        has its own generator, spawned from this one (``Generator.spawn``), so a change to the
        fusion or the search leaves the front end's hypotheses of every later view as they
        were, and two variants compared on one scene differ only where their fusion differs.

    Notes
    -----
    :meth:`step` = :meth:`observe` on each frame (the front end, variant-independent) then
    :meth:`integrate` (masses of the configured variant, tracks, scene theory).  The bench runs
    :meth:`observe` once and :meth:`integrate` for each variant.

    :meth:`step` skips a frame without any depth pixel (a dropped frame, all zero) with a
    :class:`~mvrec.errors.NoDepthWarning` and a note
    (:func:`~mvrec.data.recognizer.frames_with_depth`): it is not a view, so no track is fused
    with it; a step of only such frames reports no object.  :meth:`check_depth_seen` raises
    after a sequence none of whose frames had depth.
    """

    name = "ignorance"

    def __init__(
        self,
        knowledge: IgnoranceKnowledge,
        *,
        config: IgnoranceConfig | None = None,
        rng: int | np.random.Generator | None = 0,
    ) -> None:
        if not isinstance(knowledge, IgnoranceKnowledge):
            raise InputError(
                f"knowledge must be an IgnoranceKnowledge (train_ignorance); got {type(knowledge).__name__}"
            )
        self.knowledge = knowledge
        self.config = IgnoranceConfig() if config is None else config
        if not isinstance(self.config, IgnoranceConfig):
            raise InputError(f"config must be an IgnoranceConfig; got {type(self.config).__name__}")
        self._seed = replayable_seed(rng)
        self._models = {m.name: m for m in knowledge.models}
        self._size = {
            m.name: float(np.max(np.ptp(m.mesh.vertices, axis=0))) if m.mesh is not None else 0.1
            for m in knowledge.models
        }
        untrained = () if self.config.untrained_empty else set(knowledge.library.untrained)
        self._tested = {  # per model: the parts whose place eq. 17 tests (untrained_empty)
            m.name: tuple(n for n in m.part_names if (m.name, n) not in untrained) for m in knowledge.models
        }
        lost = knowledge.library.unrecognisable
        self._untrained_note = (
            f"{', '.join(lost)}: no part could be learned from the training scenes (too few training "
            "segments; PartLibrary.untrained), so never recognised"
            if lost
            else None
        )
        self.reset()

    # -------------------------------------------------------------------------- state
    def reset(self) -> None:
        """Forget every track and view."""
        self._rng_align, self._rng_search = fresh_rng(self._seed).spawn(2)
        self._tracks: list[ObjectTrack] = []
        self._past: list[ViewEvidence] = []
        self._n_fused = 0  # views integrated (the index of ObjectTrack.found_in)
        self._next_track = 1
        self._n_views = 0
        self._last_t: dict[str, float] = {}  # latest t per observer integrated by step()
        self._pose_source: str | None = None  # the kind of pose of the frames step() integrated
        self._reset_depth_counts()  # frames step() integrated / left out for no depth

    @property
    def tracks(self) -> tuple[ObjectTrack, ...]:
        """The object tracks so far."""
        return tuple(self._tracks)

    # ----------------------------------------------------------------------- front end
    def observe(self, frame: Frame) -> ViewEvidence:
        """The front end on one frame: segments, part hypotheses, alignment, raw part evidence.

        Raises
        ------
        InputError
            If the frame has no depth or no pose.
        """
        if not isinstance(frame, Frame):
            raise InputError(f"frame must be a Frame; got {type(frame).__name__}")
        _require_depth_and_pose(frame, "frame")
        colour_bins = self.knowledge.library.config.colour_bins
        if colour_bins is not None and frame.rgb is None:
            raise InputError(
                f"frame (observer {frame.observer!r}, t={frame.t}) has no colour image, which the "
                f"colour test needs (the part library was learned with colour_bins={colour_bins}); "
                "give RGB-D frames, or train with learning.colour_bins=None",
                source="frames",
            )
        T_wc = frame.T_odom_cam if frame.T_odom_cam is not None else frame.T_world_cam
        T_world_cam = np.asarray(T_wc, dtype=np.float64)
        view = self._n_views
        self._n_views += 1
        small = _strided_frame(frame, self.config.pixel_stride)
        K = small.intrinsics
        depth = np.asarray(small.depth, dtype=np.float32)
        gravity = gravity_from_pose(T_world_cam)
        seg = segment_cat(depth, K, gravity, config=self.config.segmentation)  # §4
        hyps = part_hypotheses(seg, self.knowledge.library, gravity_cam=gravity, rgb=small.rgb)  # eq. 11
        altitudes = self.config.altitudes

        def within_altitude(model: str, T_cam_obj: Transform) -> bool:
            lo, hi = altitudes.get(model, (-math.inf, math.inf))
            return bool(lo <= float((T_world_cam @ T_cam_obj)[2, 3]) <= hi)

        aligned = align_objects(
            hyps,
            self.knowledge.library,
            self.knowledge.clouds,
            depth,
            K,
            gravity,
            config=self.config.alignment,
            rng=self._rng_align,
            # §4's altitude bounds inside the alignment, so that inadmissible poses (a table
            # top fitted to the floor) do not crowd out the admissible ones
            pose_ok=within_altitude if self.config.altitude_in_alignment else None,
        )
        out = []
        notes = []
        for ob in aligned:
            z = float((T_world_cam @ ob.T_cam_obj)[2, 3])
            lo, hi = self.config.altitudes.get(ob.model, (-math.inf, math.inf))
            if not lo <= z <= hi:  # §4: altitude boundaries of the known objects
                notes.append(f"{ob.model} hypothesis at altitude {z:.2f} m dropped (allowed {lo}..{hi} m)")
                continue
            present = [
                PresentPart(
                    part=pe.part,
                    segment=view * _SEGMENT_STRIDE + pe.segment_labels[0],
                    q=pe.q,  # eq. 12
                    s=min(pe.s, pe.q),  # eq. 13
                    area_m2=pe.area_m2,  # A_S of eq. 14
                    model_area_m2=pe.model_area_m2,  # A_M of eq. 14
                    distance_m=pe.distance,  # d of eq. 15
                )
                for pe in ob.parts
            ]
            absent = []
            for part in ob.missing:  # untrained parts can never be found: no evidence either way
                vis = part_visibility(  # eq. 17–18
                    self.knowledge.part_points[(ob.model, part)],
                    ob.T_cam_obj,
                    depth,
                    K,
                    epsilon=self.config.masses.epsilon,
                )
                absent.append(AbsentPart(part=part, visibility=vis.v))
            out.append(
                ViewHypothesis(
                    model=ob.model,
                    T_world_obj=T_world_cam @ ob.T_cam_obj,
                    present=tuple(present),
                    absent=tuple(absent),
                    segments=frozenset(view * _SEGMENT_STRIDE + lab for lab in ob.segments),
                )
            )
        return ViewEvidence(
            t=float(frame.t),
            observer=frame.observer,
            T_world_cam=T_world_cam,
            depth=depth,
            intrinsics=K,
            hypotheses=tuple(out),
            n_segments=len(seg.segments),
            notes=tuple(notes),
        )

    # ------------------------------------------------------------------------- fusion
    def _view_masses(
        self, h: ViewHypothesis
    ) -> tuple[dict[str, BinaryMass], dict[str, BinaryMass], dict[str, BinaryMass]]:
        """(found parts, missing parts, null hypothesis on each found part's segments) of one view."""
        cfg = self.config.masses
        present = {p.part: present_part_mass(p, cfg) for p in h.present}  # eq. 12–16
        absent = {a.part: absent_part_mass(a, cfg) for a in h.absent}  # eq. 17–19
        nulls = {p.part: null_part_mass(p, cfg) for p in h.present}  # eq. 13, 16 for the null
        return present, absent, nulls

    def _view_belief(self, h: ViewHypothesis) -> float:
        """Metric-stage m(h) of one view's hypothesis (eq. 20 and eq. 6 over its parts)."""
        hyp = ObjectHypothesis.from_evidence(
            h.model, h.present, h.absent, config=self.config.masses, segments=h.segments
        )
        return metric_mass(hyp, self.knowledge.knowledge).h

    def _track_for(self, h: ViewHypothesis) -> ObjectTrack | None:
        """The nearest track of the same model within the track distance, or None."""
        p = h.T_world_obj[:3, 3]
        limit = max(self.config.track_min_distance, self.config.track_distance * self._size[h.model])
        best, best_d = None, math.inf
        for tr in self._tracks:
            if tr.model != h.model:
                continue
            d = float(np.linalg.norm(tr.T_world_obj[:3, 3] - p))
            if d <= limit and d < best_d:
                best, best_d = tr, d
        return best

    def _tested_parts(self, model: str) -> tuple[str, ...]:
        """The parts of ``model`` whose place is tested for empty space (eq. 17)."""
        return self._tested[model]

    def _absent_all(self, tr: ObjectTrack, ev: ViewEvidence) -> dict[str, BinaryMass] | None:
        """Every part of a track not hypothesised in this view, tested as absent (eq. 17–19); None if out of view."""
        T_cam_obj = invert(ev.T_world_cam) @ tr.T_world_obj
        out: dict[str, BinaryMass] = {}
        in_view = 0
        for part in self._tested_parts(tr.model):
            vis = part_visibility(
                self.knowledge.part_points[(tr.model, part)],
                T_cam_obj,
                ev.depth,
                ev.intrinsics,
                epsilon=self.config.masses.epsilon,
            )
            in_view += vis.n_in_image
            out[part] = absent_part_mass(AbsentPart(part=part, visibility=vis.v), self.config.masses)
        return out if in_view > 0 else None

    def _cautious_parts(
        self,
        tracks: Mapping[str, PartTrack],
        present: Mapping[str, BinaryMass],
        absent: Mapping[str, BinaryMass],
        observer: str,
    ) -> dict[str, PartTrack]:
        """Part tracks updated with one view by the cautious rule, after the discount α."""
        alpha = self.config.accumulation.reliability
        out = dict(tracks)
        for found, masses in ((True, present), (False, absent)):
            for name, m in masses.items():
                tr = out.get(name, PartTrack())
                new = m.scaled(alpha) if alpha < 1.0 else m
                out[name] = replace(
                    tr,
                    mass=cautious_binary(tr.mass, new),
                    views=tr.views + 1,
                    present_views=tr.present_views + int(found),
                    absent_views=tr.absent_views + int(not found),
                    observers=tr.observers if observer in tr.observers else (*tr.observers, observer),
                )
        return out

    def _missed(self, tr: ObjectTrack, T_cam_obj: Transform, ev: ViewEvidence) -> dict[str, BinaryMass]:
        """Disbelief for the found parts of a track that this view saw but did not recognise.

        For each part found in an earlier view, w is the fraction of its model points whose pixel
        shows a surface at the point's depth (in view, not occluded, something there); at most
        about half of a part's surface faces the camera (the rest hides behind it), so
        ``m(h_n) = miss_disbelief · clip(2 w, 0, 1)``: full strength when the whole visible half is
        seen.  Scaled by ``miss_disbelief`` (< 1) since the front end misses true parts too.
        Only in the absent-aware variants (it is evidence from the part's visibility).
        """
        cfg = self.config
        if cfg.miss_disbelief <= 0.0 or not cfg.masses.absent_aware:
            return {}
        out: dict[str, BinaryMass] = {}
        for part, pt in tr.parts.items():
            if pt.present_views == 0:
                continue
            w = _seen_surface(
                self.knowledge.part_points[(tr.model, part)],
                T_cam_obj,
                ev.depth,
                ev.intrinsics,
                cfg.surface_margin,
                include_empty=cfg.miss_includes_empty,
                empty_margin=cfg.masses.epsilon,
            )
            n = cfg.miss_disbelief * float(np.clip(2.0 * w, 0.0, 1.0))
            if n > 0.0:
                out[part] = BinaryMass(0.0, n, 1.0 - n)
        return out

    def _pool_empty(
        self, tr: ObjectTrack, parts: Sequence[str], T_cam_obj: Transform, ev: ViewEvidence
    ) -> tuple[dict[str, np.ndarray], int]:
        """The track's seen-empty masks with this view's added for ``parts`` (and the points in view)."""
        out = dict(tr.empty)
        in_view = 0
        for part in parts:
            pts = self.knowledge.part_points[(tr.model, part)]
            mask, n_in = _seen_empty(pts, T_cam_obj, ev.depth, ev.intrinsics, self.config.masses.epsilon)
            in_view += n_in
            prev = out.get(part)
            out[part] = mask if prev is None else (prev | mask)
        return out, in_view

    def _repooled(self, tr: ObjectTrack, T_world_obj: Transform) -> ObjectTrack:
        """The track with its seen-empty points recomputed from the kept views under a new pose.

        In each earlier view, the parts that view did not find (:attr:`ObjectTrack.found_in`)
        are tested, as they were under the old pose (``IgnoranceConfig.empty_repool``).
        """
        tr = replace(tr, empty={})
        for i, past in enumerate(self._past):
            found = tr.found_in.get(i, frozenset())
            parts = [p for p in self._tested_parts(tr.model) if p not in found]
            tr = replace(
                tr, empty=self._pool_empty(tr, parts, invert(past.T_world_cam) @ T_world_obj, past)[0]
            )
        return tr

    def _part_masses(self, tr: ObjectTrack) -> tuple[PartMass, ...]:
        """The track's part masses for the metric stage: the accumulated found-part mass
        (``present_accumulation``), combined by Dempster's rule (eq. 6) with the accumulated
        misses (``miss_accumulation``) and with the absent-part mass (eq. 18–19) of the pooled
        visibility."""
        out = []
        for part in self._models[tr.model].part_names:
            pt = tr.parts.get(part)
            mask = tr.empty.get(part)
            if pt is None and mask is None:
                continue
            mass = pt.mass if pt is not None else BinaryMass.vacuous()
            miss = tr.misses.get(part)
            if miss is not None and not miss.mass.is_vacuous:
                both = combine_binary(mass, miss.mass)
                mass = both.mass if isinstance(both, BinaryCombination) else mass
            if mask is not None:
                absent = absent_part_mass(
                    AbsentPart(part=part, visibility=float(mask.mean())), self.config.masses
                )
                both = combine_binary(mass, absent)
                mass = both.mass if isinstance(both, BinaryCombination) else mass  # total conflict: seen wins
            out.append(PartMass(part=part, mass=mass, found=mass.h > mass.not_h))
        return tuple(out)

    def _integrate_view(self, ev: ViewEvidence) -> None:
        acc = self.config.accumulation
        union = self.config.absent_accumulation == "union"
        # One hypothesis per track and view: the one of highest belief.
        beliefs = [self._view_belief(h) for h in ev.hypotheses]
        order: list[int] = [int(k) for k in np.argsort(-np.asarray(beliefs), kind="stable")]
        taken: set[int] = set()
        created: set[int] = set()
        updates: dict[int, ObjectTrack] = {}
        for k in order:
            h, belief = ev.hypotheses[int(k)], beliefs[int(k)]
            tr = self._track_for(h)
            if tr is not None and tr.track_id in taken:
                # A weaker alternative of a track already updated in this view: its segments
                # join the track's genes (so rival tracks on them stay exclusive), not its masses.
                cur = updates[tr.track_id]
                updates[tr.track_id] = replace(cur, segments=cur.segments | h.segments)
                continue
            present, absent, null_masses = self._view_masses(h)
            if tr is None:
                tr = ObjectTrack(
                    track_id=self._next_track,
                    model=h.model,
                    T_world_obj=h.T_world_obj,
                    best_belief=belief,
                    parts={},
                    segments=frozenset(),
                )
                self._next_track += 1
                self._tracks.append(tr)
                created.add(tr.track_id)
            taken.add(tr.track_id)
            empty = tr.empty
            better = belief > tr.best_belief
            if union:
                if better and tr.empty and self.config.empty_repool and self.config.retro_views:
                    tr = self._repooled(tr, h.T_world_obj)  # the track's pose changes
                # with empty_repool, every pooled point refers to the track's (new) pose
                T_pool = h.T_world_obj if (better or not self.config.empty_repool) else tr.T_world_obj
                T_cam_obj = invert(ev.T_world_cam) @ T_pool
                empty = self._pool_empty(tr, [a.part for a in h.absent], T_cam_obj, ev)[0]
                absent = {}
            if self.config.present_accumulation == "cautious":
                parts = self._cautious_parts(tr.parts, present, absent, ev.observer)
                nulls = self._cautious_parts(tr.nulls, null_masses, {}, ev.observer)
            else:
                parts = accumulate_parts(tr.parts, present, absent, observer=ev.observer, config=acc)
                nulls = accumulate_parts(tr.nulls, null_masses, {}, observer=ev.observer, config=acc)
            updates[tr.track_id] = replace(
                tr,
                parts=parts,
                empty=empty,
                nulls=nulls,
                T_world_obj=h.T_world_obj if better else tr.T_world_obj,
                best_belief=max(belief, tr.best_belief),
                segments=tr.segments | h.segments,
                views=tr.views + 1,
                observers=tr.observers if ev.observer in tr.observers else (*tr.observers, ev.observer),
                found_in={**tr.found_in, self._n_fused: frozenset(p.part for p in h.present)},
            )
        for tr in self._tracks:
            if tr.track_id in taken:
                if tr.track_id in created and self.config.retro_views:
                    # A new track: the earlier views saw (or not) the place where it stands.
                    cur = updates[tr.track_id]
                    for past in self._past:
                        cur = self._unseen(cur, past, retro=True) or cur
                    updates[tr.track_id] = cur
                continue
            if self.config.twin_not_missed and any(self._share_space(tr, updates[k]) for k in taken):
                continue  # its twin was found in this view: no miss, no seen-empty space
            new_tr = self._unseen(tr, ev)
            if new_tr is not None:
                updates[tr.track_id] = new_tr
        self._tracks = [updates.get(tr.track_id, tr) for tr in self._tracks]
        if self.config.retro_views:
            self._past.append(ev)  # so self._past[i] is the view of found_in's key i
        self._n_fused += 1

    def _share_space(self, a: ObjectTrack, b: ObjectTrack) -> bool:
        """Whether two tracks are of one model and their bounding boxes, at the tracks' poses,
        share at least ``same_model_overlap`` of the volume (:func:`_box_share`; never with the
        rule off or a model without a mesh): one object, tracked twice."""
        limit = float(self.config.same_model_overlap)
        mesh = self._models[a.model].mesh
        return (
            limit > 0.0
            and mesh is not None
            and a.model == b.model
            and _box_share(mesh, a.T_world_obj, b.T_world_obj) >= limit
        )

    def _unseen(self, tr: ObjectTrack, ev: ViewEvidence, retro: bool = False) -> ObjectTrack | None:
        """A track updated with a view that formed no hypothesis of it; None if it was out of view.

        ``retro``: ``ev`` is a view from before the track existed (``retro_views``), whose miss
        is combined by ``retro_miss_accumulation`` instead of ``miss_accumulation``.
        """
        acc = self.config.accumulation
        T_cam_obj = invert(ev.T_world_cam) @ tr.T_world_obj
        if self.config.absent_accumulation == "union":
            empty, in_view = self._pool_empty(tr, self._tested_parts(tr.model), T_cam_obj, ev)
            if not in_view:
                return None
            missed = self._missed(tr, T_cam_obj, ev)
            rule = self.config.retro_miss_accumulation if retro else self.config.miss_accumulation
            if rule == "cautious":  # non-distinct, as the finds
                misses = self._cautious_parts(tr.misses, {}, missed, ev.observer)
            else:  # misses from different views as independent failures of the front end
                misses = accumulate_parts(tr.misses, {}, missed, observer=ev.observer, config=acc)
            return replace(tr, empty=empty, misses=misses, views=tr.views + 1)
        absent_all = self._absent_all(tr, ev)
        if absent_all is None:
            return None
        if self.config.present_accumulation == "cautious":
            parts = self._cautious_parts(tr.parts, {}, absent_all, ev.observer)
        else:
            parts = accumulate_parts(tr.parts, {}, absent_all, observer=ev.observer, config=acc)
        return replace(tr, parts=parts, views=tr.views + 1)

    def _null_context(
        self, tracks: Sequence[ObjectTrack], relations: Sequence[Relation], knowledge: SceneKnowledge
    ) -> tuple[tuple[Relation, ...], SceneKnowledge]:
        """Relations and rules that give each track's null hypothesis its track's positive context.

        The null of a track covers the same segments, so it stands where the track stands: if
        the track is "above the table", so is the unknown object its segments may be.  Each
        positive relation prior (m(h) > 0, not a categorical rejection) of a track as subject is
        also given to its null (rule ``(unknown, relation, object model)``, the largest such
        prior of the knowledge), so a relation prior lifts an object over its own null only
        through the part evidence, not by the context alone (``IgnoranceConfig.null_context``).
        """
        null_of: dict[int, int] = {}
        for j, tr in enumerate(tracks):
            if tr.nulls:
                null_of[j] = len(tracks) + len(null_of)
        rules = dict(knowledge.relation_priors)
        out = list(relations)
        for r in relations:
            prior = knowledge.prior(tracks[r.subject].model, r.relation, tracks[r.object].model)
            if r.subject not in null_of or prior is None or prior.h <= 0.0 or prior.not_h > 0.0:
                continue
            key = (UNKNOWN, r.relation, tracks[r.object].model)
            if key not in rules or rules[key].h < prior.h:
                rules[key] = prior
            out.append(Relation(subject=null_of[r.subject], relation=r.relation, object=r.object))
        return tuple(out), replace(knowledge, relation_priors=rules)

    def _shared_genes(self, tracks: Sequence[ObjectTrack]) -> dict[int, frozenset[int]]:
        """Virtual genes shared by tracks of one model that occupy the same space (``same_model_overlap``).

        Returns, for the index of each such track in ``tracks``, the ids of the genes it shares
        (negative, so they never meet a real segment id ≥ 0): one gene per pair whose bounding
        boxes share at least ``same_model_overlap`` of their volume (:func:`_box_share`).  §4.4
        (each segment a gene, one object per segment): the place is one gene, so a theory holds
        one of the two tracks or one of their null hypotheses (which carry the same genes), and
        the one object there is counted once, not once per track.
        """
        out: dict[int, set[int]] = {}
        gene = -1
        for a, ta in enumerate(tracks):
            for b in range(a + 1, len(tracks)):
                if not self._share_space(ta, tracks[b]):
                    continue
                out.setdefault(a, set()).add(gene)
                out.setdefault(b, set()).add(gene)
                gene -= 1
        return {j: frozenset(g) for j, g in out.items()}

    def _decided(self, mass: BinaryMass) -> bool:
        """Whether an object of the best theory is reported as known (``IgnoranceConfig.decision``)."""
        if mass.h <= self.config.min_belief:
            return False
        if self.config.decision == "theory":
            return True
        if mass.h <= mass.not_h:  # the evidence leans against it
            return False
        return self.config.decision == "belief" or mass.h > mass.ignorance

    def integrate(self, evidence: Sequence[ViewEvidence], *, t: float | None = None) -> SceneEstimate:
        """Fuse views into the tracks and return the best scene theory (steps 4–6).

        Parameters
        ----------
        evidence : sequence of ViewEvidence
            The views of this time step (one per observer), from :meth:`observe` (of any
            recogniser with the same knowledge).
        t : float, optional
            Time of the estimate; default the latest view's.
        """
        evs = list(evidence)
        for i, ev in enumerate(evs):
            if not isinstance(ev, ViewEvidence):
                raise InputError(
                    f"evidence[{i}] must be a ViewEvidence (from observe); got {type(ev).__name__}"
                )
            self._integrate_view(ev)
        t_out = float(t) if t is not None else (max(e.t for e in evs) if evs else 0.0)
        notes: list[str] = [] if self._untrained_note is None else [self._untrained_note]
        tracks = [tr for tr in self._tracks if tr.segments]
        if not tracks:
            if evs and not any(e.hypotheses for e in evs):
                notes.append("no object hypothesis in this step: every segment is unknown")
            return SceneEstimate(t=t_out, objects=(), notes=tuple(notes))
        shared = self._shared_genes(tracks)
        hyps = [
            ObjectHypothesis(
                model=tr.model,
                segments=tr.segments | shared.get(j, frozenset()),
                parts=self._part_masses(tr),
                T_world_obj=tr.T_world_obj,
                label=str(tr.track_id),
            )
            for j, tr in enumerate(tracks)
        ]
        relations = detect_relations(
            [self._models[tr.model] for tr in tracks],
            [tr.T_world_obj for tr in tracks],
            height_tolerance=self.config.relation_height,
            gap=self.config.relation_gap,
        )
        # The null hypotheses (§4: "a null hypothesis … attached to each segment"): for every
        # track, "its segments are an unknown object", with the null's masses on the segments
        # of each found part (eq. 13, 16 with q_0).  It covers the same segments, so the theory
        # holds either the object or its null (or a rival): the null competes with the object
        # in the paper's fitness m(h) (scene_theory module docstring).
        nulls = [
            ObjectHypothesis(
                model=UNKNOWN,
                segments=tr.segments | shared.get(j, frozenset()),
                parts=tuple(PartMass(part=n, mass=pt.mass, found=True) for n, pt in tr.nulls.items()),
                label=f"null of {tr.track_id}",
            )
            for j, tr in enumerate(tracks)
            if self.config.masses.null_q > 0 and tr.nulls
        ]
        knowledge = self.knowledge.knowledge
        if self.config.null_context and nulls:
            relations, knowledge = self._null_context(tracks, relations, knowledge)
        problem = prepare_scene([*hyps, *nulls], relations, knowledge, self.config.theory)
        theory = search_ga(problem, rng=self._rng_search)
        objects = []
        postponed = 0
        unknown = 0
        for j, mass in zip(theory.chosen, theory.object_masses, strict=True):
            if j >= len(tracks):
                unknown += 1
                continue
            tr = tracks[j]
            if not self._decided(mass):
                postponed += 1
                continue
            objects.append(
                ObjectEstimate(
                    track_id=tr.track_id,
                    model=tr.model,
                    confidence=mass.h,
                    T_world_obj=tr.T_world_obj,
                    belief=mass.h,
                    disbelief=mass.not_h,
                    ignorance=mass.ignorance,
                    observers=tr.observers,
                    distribution={tr.model: mass.h, UNKNOWN: 1.0 - mass.h},
                )
            )
        notes.append(
            f"scene theory: {len(theory.chosen) - unknown} of {len(tracks)} tracks chosen, {unknown} left to "
            f"their null hypothesis (unknown), m(h) = {theory.mass.h:.4g} ({theory.evaluations} theories "
            f"evaluated); {len(objects)} reported, {postponed} not decided ({self.config.decision!r} rule)"
        )
        return SceneEstimate(t=t_out, objects=tuple(objects), notes=tuple(notes))

    def step(self, frames: Sequence[Frame]) -> SceneEstimate:
        """Integrate all observers' frames of one time step (:meth:`observe` then :meth:`integrate`).

        Raises
        ------
        InputError
            A frame without depth or pose, two frames of one observer
            (:func:`~mvrec.data.recognizer.one_frame_per_observer`), or older than a frame of
            its observer already
            integrated (:func:`~mvrec.data.recognizer.time_ordered`), or with another kind of
            pose (odometry, ground truth) than the frames before it
            (:func:`~mvrec.data.recognizer.one_pose_source`); checked before any frame changes
            the state.
        """
        fs = step_frames(frames)
        for i, f in enumerate(fs):  # before observe() counts any view
            _require_depth_and_pose(f, f"frames[{i}]")
        one_frame_per_observer(fs)  # Dempster's rule takes the views as independent sources
        # the tracks are in the world of the first poses: odometry and ground truth are two
        source = one_pose_source(fs, self._pose_source)
        self._last_t = time_ordered(fs, self._last_t)
        self._pose_source = source
        usable, skipped = self._usable_frames(fs, stride=self.config.pixel_stride)
        skipped = [*_scale_notes(usable, self.knowledge, self.config.pixel_stride), *skipped]
        t = max(float(f.t) for f in fs)
        if not usable:
            return SceneEstimate(t=t, objects=(), notes=tuple(skipped))
        est = self.integrate([self.observe(f) for f in usable], t=t)
        return replace(est, notes=(*est.notes, *skipped)) if skipped else est
