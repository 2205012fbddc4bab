"""The ignorance-aware DS pipeline: decisions on hand-made evidence, accumulation across views, a rendered scene."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mvrec.data import UNKNOWN, Frame, Recognizer, SceneEstimate
from mvrec.errors import ConfigError, InputError, NoDepthWarning
from mvrec.fusion.dempster_shafer import BinaryMass
from mvrec.fusion.part_masses import AbsentPart, PresentPart
from mvrec.geometry import CameraIntrinsics, invert, yaw_transform
from mvrec.perception.part_hypotheses import PartLibrary, PartModel
from mvrec.pipelines.ignorance import (
    IgnoranceConfig,
    IgnoranceKnowledge,
    IgnoranceRecognizer,
    ViewEvidence,
    ViewHypothesis,
    cautious_binary,
    detect_relations,
    group_parts,
    office_knowledge,
    train_ignorance,
)
from mvrec.sim.office import PART_GROUPS, office_models, office_scene, office_training_scenarios
from mvrec.sim.trajectory import look_at

K = CameraIntrinsics(fx=262.5, fy=262.5, cx=159.5, cy=119.5, width=320, height=240)


@pytest.fixture(scope="module")
def knowledge() -> IgnoranceKnowledge:
    """The office models with grouped parts and sampled part points; no histograms (not needed here)."""
    models = tuple(group_parts(m, PART_GROUPS[m.name]) for m in office_models(0))
    rng = np.random.default_rng(0)
    points = {}
    for m in models:
        for p in m.mesh.part_names:
            points[(m.name, p)] = m.mesh.part(p).sample_points(300, rng=rng)[0]
    library = PartLibrary(parts=(), part_names={m.name: m.mesh.part_names for m in models})
    return IgnoranceKnowledge(
        models=models, library=library, part_points=points, clouds={}, knowledge=office_knowledge()
    )


CAMERA = look_at([0.0, -2.0, 1.2], [0.0, 0.0, 0.5])
CHAIR_POSE = yaw_transform(0.0, (0.0, 0.0, 0.0))


def _present(
    part: str, seg: int, *, q: float = 0.95, s: float = 0.0, area: float = 0.2, d: float = 1.5
) -> PresentPart:
    return PresentPart(part=part, segment=seg, q=q, s=s, area_m2=area, model_area_m2=area, distance_m=d)


def _view(hyps: list[ViewHypothesis], *, depth: float, t: float = 0.0) -> ViewEvidence:
    return ViewEvidence(
        t=t,
        observer="robot1",
        T_world_cam=CAMERA,
        depth=np.full((K.height, K.width), depth, dtype=np.float32),
        intrinsics=K,
        hypotheses=tuple(hyps),
        n_segments=len(hyps),
    )


def _chair(present: list[PresentPart], absent: list[AbsentPart]) -> ViewHypothesis:
    return ViewHypothesis(
        model="chair",
        T_world_obj=CHAIR_POSE,
        present=tuple(present),
        absent=tuple(absent),
        segments=frozenset(p.segment for p in present),
    )


def test_a_known_object_with_its_parts_found_is_recognised(knowledge):
    rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full"), rng=0)
    assert isinstance(rec, Recognizer)
    ev = _view(
        [_chair([_present("seat", 1), _present("back", 2), _present("legs", 3, area=0.02)], [])], depth=2.0
    )
    est = rec.integrate([ev])
    assert [o.model for o in est.objects] == ["chair"]
    o = est.objects[0]
    assert o.belief > o.ignorance and o.belief + o.disbelief + o.ignorance == pytest.approx(1.0)
    assert np.allclose(o.T_world_obj, CHAIR_POSE)


def test_an_unknown_object_resembling_one_part_is_left_unknown(knowledge):
    # One seat-like segment; the back should stand in plain view (the space is seen empty: v = 1).
    rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full"), rng=0)
    ev = _view(
        [
            _chair(
                [_present("seat", 1)],
                [AbsentPart(part="back", visibility=1.0), AbsentPart(part="legs", visibility=0.9)],
            )
        ],
        depth=4.0,
    )
    est = rec.integrate([ev])
    assert est.objects == ()
    # The system unaware of occlusions (variant "none") takes it for a chair: the paper's false positive.
    none = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="none", decision="theory"), rng=0)
    assert [o.model for o in none.integrate([ev]).objects] == ["chair"]


def test_a_part_occluded_in_view_one_and_seen_in_view_two_changes_the_belief(knowledge):
    seat = [_present("seat", 1, area=0.15)]
    hidden = [AbsentPart(part="back", visibility=0.2), AbsentPart(part="legs", visibility=0.3)]
    cfg = IgnoranceConfig(variant="full", decision="theory")

    def belief_after(second: ViewHypothesis | None, depth2: float) -> tuple[float, float]:
        rec = IgnoranceRecognizer(knowledge, config=cfg, rng=0)
        first = rec.integrate([_view([_chair(seat, hidden)], depth=2.0)])
        b1 = first.objects[0].belief if first.objects else 0.0
        est = rec.integrate([_view([] if second is None else [second], depth=depth2, t=1.0)])
        return b1, (est.objects[0].belief if est.objects else 0.0)

    # Occluded back = ignorance: the first view alone gives only the seat's weak belief.
    # Seen present in view 2: the belief rises.
    b1, b2 = belief_after(_chair([_present("seat", 11, area=0.15), _present("back", 12)], []), 2.0)
    assert b2 > b1 > 0
    # Not hypothesised in view 2, but the space where the chair should be is seen empty (the
    # measured surface is 5 m away, behind it): disbelief, the chair is no longer chosen.
    b1, b2 = belief_after(None, 5.0)
    assert b1 > 0 and b2 < b1
    # Still occluded in view 2 (something at 0.5 m in front of it): nothing changes.
    b1, b2 = belief_after(None, 0.5)
    assert b2 == pytest.approx(b1)


def test_two_observers_in_one_step_pool_their_evidence_on_one_track(knowledge):
    # Robot 1 sees the chair's seat with its back hidden; robot 2, at the same time step, sees
    # the back.  One track takes both (issue 5: masses accumulate across observers): a chair
    # seen by both, believed more than from robot 1 alone.
    cfg = IgnoranceConfig(variant="full", decision="theory")
    hidden = [AbsentPart(part="back", visibility=0.2), AbsentPart(part="legs", visibility=0.3)]
    ev1 = _view([_chair([_present("seat", 1, area=0.15)], hidden)], depth=2.0)
    ev2 = replace(
        _view([_chair([_present("back", 2)], [AbsentPart(part="legs", visibility=0.3)])], depth=2.0),
        observer="robot2",
    )
    alone = IgnoranceRecognizer(knowledge, config=cfg, rng=0).integrate([ev1])
    rec = IgnoranceRecognizer(knowledge, config=cfg, rng=0)
    both = rec.integrate([ev1, ev2])
    assert [o.model for o in both.objects] == ["chair"] and len(rec.tracks) == 1
    o = both.objects[0]
    assert o.observers == ("robot1", "robot2")
    b_alone = alone.objects[0].belief if alone.objects else 0.0
    assert o.belief > b_alone


def test_two_tracks_of_one_model_in_the_same_space_exclude_each_other(knowledge):
    """same_model_overlap: a second track of an object, formed in a later view, shares a gene with the first.

    Views 1 and 2 each form a chair hypothesis on their own segments, 1.2 times the track
    distance apart (two tracks), with overlapping boxes: without the shared gene both enter the
    theory (one of them a false positive); with it the theory keeps one chair (§4.4, one object
    per segment).
    """
    from mvrec.pipelines.ignorance import _box_share

    size = float(np.max(np.ptp(knowledge.model("chair").mesh.vertices, axis=0)))
    shift = 1.2 * IgnoranceConfig().track_distance * size
    moved = yaw_transform(0.0, (shift, 0.0, 0.0))
    assert _box_share(knowledge.model("chair").mesh, CHAIR_POSE, moved) >= 0.1
    assert _box_share(knowledge.model("chair").mesh, CHAIR_POSE, CHAIR_POSE) == pytest.approx(1.0)

    def chairs(**kw) -> int:
        rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full", **kw), rng=0)
        parts = [_present("seat", 1), _present("back", 2), _present("legs", 3, area=0.02)]
        rec.integrate([_view([_chair(parts, [])], depth=0.5)])
        later = [_present("seat", 11), _present("back", 12), _present("legs", 13, area=0.02)]
        second = ViewHypothesis(
            model="chair",
            T_world_obj=moved,
            present=tuple(later),
            absent=(),
            segments=frozenset({11, 12, 13}),
        )
        est = rec.integrate([_view([second], depth=0.5, t=1.0)])
        assert len(rec.tracks) == 2  # beyond the track distance: a second track
        genes = rec._shared_genes(rec.tracks)
        assert bool(genes) == (kw.get("same_model_overlap", 0.1) > 0)
        if genes:
            assert genes[0] == genes[1]  # one place, one gene (held by their nulls too)
        return sum(o.model == "chair" for o in est.objects)

    assert chairs(same_model_overlap=0.0) == 2  # the old behaviour: a duplicate
    assert chairs() == 1
    with pytest.raises(ConfigError):
        IgnoranceConfig(same_model_overlap=1.5)


CLOCK_POSE = yaw_transform(0.0, (0.0, 0.0, 0.5))


def _clock(seg: int, *, area_ratio: float = 1.0, d: float = 3.0) -> ViewHypothesis:
    body = PresentPart(
        part="body", segment=seg, q=1.0, s=0.0, area_m2=0.02 * area_ratio, model_area_m2=0.02, distance_m=d
    )
    return ViewHypothesis(
        model="clock", T_world_obj=CLOCK_POSE, present=(body,), absent=(), segments=frozenset({seg})
    )


def _clock_depth(knowledge, *, offset: float) -> float:
    """Depth of a flat surface ``offset`` behind the clock's centre, seen from CAMERA (metres)."""
    pts = knowledge.part_points[("clock", "body")]
    cam = (invert(CAMERA) @ CLOCK_POSE)[:3, :3] @ pts.mean(axis=0) + (invert(CAMERA) @ CLOCK_POSE)[:3, 3]
    return float(cam[2] + offset)


def test_the_null_hypothesis_competes_inside_the_theory(knowledge):
    """The best theory is the recognition (§4.4); the null hypothesis of the segment is its rival."""

    def models(variant: str, hyp: ViewHypothesis, **kw) -> list[str]:
        rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant=variant, **kw), rng=0)
        return [o.model for o in rec.integrate([_view([hyp], depth=0.5)]).objects]

    # A clock matched well at 3 m: eq. 15 puts 3/4 of its mass on ignorance, yet nothing explains
    # the segment better, so it is recognised (the old "belief over ignorance" rule dropped it).
    good = _clock(1)
    assert models("full", good) == ["clock"]
    assert models("full", good, decision="belief_over_ignorance") == []
    # The same histogram on a segment 2.5 times too large (u_area = 0, eq. 14): the full system
    # leaves it to its null hypothesis (unknown); the system unaware of precision takes it.
    odd = _clock(1, area_ratio=2.5)
    assert models("full", odd) == models("present", odd) == []
    assert models("none", odd) == models("absent", odd) == ["clock"]


def test_a_lookalike_not_met_again_in_later_views_loses_belief(knowledge):
    """Across views: a view that sees the place of a found part and forms no hypothesis is evidence against it."""
    cfg = IgnoranceConfig(variant="full")
    surface = _clock_depth(knowledge, offset=0.0)  # something is there, unoccluded
    first = _view([_clock(1, d=surface)], depth=0.5, t=0.0)

    def belief(second_depth: float | None, **kw) -> float:
        rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full", **kw), rng=0)
        rec.integrate([first])
        if second_depth is not None:
            rec.integrate([_view([], depth=second_depth, t=1.0)])
        (tr,) = rec.tracks
        return rec._part_masses(tr)[0].mass.h

    b1 = belief(None)
    assert b1 > 0
    assert belief(surface) < b1  # seen, not recognised: disbelief
    assert belief(0.5) == pytest.approx(b1)  # occluded in view 2: nothing changes
    assert belief(surface, miss_disbelief=0.0) == pytest.approx(b1)  # misses off
    # A track created in view 2 is tested against view 1 as well (retro_views).
    rec = IgnoranceRecognizer(knowledge, config=cfg, rng=0)
    rec.integrate([_view([], depth=surface, t=0.0)])
    rec.integrate([_view([_clock(2, d=surface)], depth=0.5, t=1.0)])
    (tr,) = rec.tracks
    assert tr.misses["body"].mass.not_h > 0 and rec._part_masses(tr)[0].mass.h < b1
    no_retro = IgnoranceRecognizer(
        knowledge, config=IgnoranceConfig(variant="full", retro_views=False), rng=0
    )
    no_retro.integrate([_view([], depth=surface, t=0.0)])
    no_retro.integrate([_view([_clock(2, d=surface)], depth=0.5, t=1.0)])
    assert no_retro._part_masses(no_retro.tracks[0])[0].mass.h == pytest.approx(b1)


def test_a_track_that_changes_pose_recomputes_its_seen_empty_points(knowledge):
    """empty_repool: the pooled seen-empty points of a track refer to its current pose.

    View 1 sees empty space on the left of the image (a wall 5 m away) and an occluder on the
    right; its chair hypothesis (seat found, back missing) stands where the back falls on the
    left.  View 2 finds the seat and the back, with a higher belief, further right, where view 1
    saw the occluder: the track takes that pose, and view 1's test of the back is redone under
    it.  View 3, a repeat of view 1, tests the back under the track's pose too.
    """
    from mvrec.pipelines.ignorance import _seen_empty

    size = float(np.max(np.ptp(knowledge.model("chair").mesh.vertices, axis=0)))
    half = 0.45 * IgnoranceConfig().track_distance * size  # both poses within one track
    left, right = yaw_transform(0.0, (-half, 0.0, 0.0)), yaw_transform(0.0, (half, 0.0, 0.0))
    back = knowledge.part_points[("chair", "back")]

    def columns(T_world_obj: np.ndarray) -> np.ndarray:
        T = invert(CAMERA) @ T_world_obj
        p = back @ T[:3, :3].T + T[:3, 3]
        return K.fx * p[:, 0] / p[:, 2] + K.cx

    assert columns(left).max() < columns(right).min()  # the back moves across the image
    split = int(np.rint((columns(left).max() + columns(right).min()) / 2))
    depth1 = np.full((K.height, K.width), 0.5, dtype=np.float32)
    depth1[:, :split] = 5.0
    first = ViewHypothesis(
        model="chair",
        T_world_obj=left,
        present=(_present("seat", 1, q=0.6),),
        absent=(AbsentPart(part="back", visibility=0.5),),
        segments=frozenset({1}),
    )
    second = ViewHypothesis(
        model="chair",
        T_world_obj=right,
        present=(_present("seat", 11), _present("back", 12)),
        absent=(),
        segments=frozenset({11, 12}),
    )
    eps = IgnoranceConfig().masses.epsilon
    under_left = _seen_empty(back, invert(CAMERA) @ left, depth1, K, eps)[0]
    under_right = _seen_empty(back, invert(CAMERA) @ right, depth1, K, eps)[0]
    assert under_left.mean() > under_right.mean() + 0.3  # the two poses disagree about view 1

    def back_mask(**kw) -> np.ndarray:
        rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full", **kw), rng=0)
        ev1 = ViewEvidence(
            t=0.0, observer="robot1", T_world_cam=CAMERA, depth=depth1, intrinsics=K,
            hypotheses=(first,), n_segments=1,
        )  # fmt: skip
        rec.integrate([ev1])
        rec.integrate([_view([second], depth=2.0, t=1.0)])
        # View 3 sees what view 1 saw and forms view 1's weaker hypothesis again: it joins the
        # track, whose pose stays; its missing back is tested under the track's pose.
        rec.integrate([replace(ev1, t=2.0)])
        (tr,) = rec.tracks
        assert np.allclose(tr.T_world_obj, right)  # the better hypothesis' pose
        assert tr.found_in == {0: frozenset({"seat"}), 1: frozenset({"seat", "back"}), 2: frozenset({"seat"})}
        return tr.empty["back"]

    assert IgnoranceConfig().empty_repool
    assert np.array_equal(back_mask(), under_right)
    assert np.array_equal(back_mask(empty_repool=False), under_left)  # the earlier, mixed-pose union
    # Without the kept views there is nothing to redo: the earlier masks stay.
    assert np.array_equal(back_mask(retro_views=False), under_left)


def test_untrained_parts_are_not_tested_for_empty_space_in_later_views(knowledge):
    """untrained_empty: a part the library never learned gets no eq. 17 evidence, in one view as across views."""
    library = PartLibrary(parts=(), part_names=knowledge.library.part_names, untrained=(("chair", "legs"),))
    untrained = IgnoranceKnowledge(
        models=knowledge.models,
        library=library,
        part_points=knowledge.part_points,
        clouds=knowledge.clouds,
        knowledge=knowledge.knowledge,
    )

    def empty_parts(**kw) -> dict[str, float]:
        rec = IgnoranceRecognizer(untrained, config=IgnoranceConfig(variant="full", **kw), rng=0)
        rec.integrate([_view([_chair([_present("seat", 1), _present("back", 2)], [])], depth=0.5)])
        rec.integrate([_view([], depth=5.0, t=1.0)])  # the chair's place seen empty
        (tr,) = rec.tracks
        return {p: float(m.mean()) for p, m in tr.empty.items()}

    assert not IgnoranceConfig().untrained_empty
    tested = empty_parts()
    assert set(tested) == {"seat", "back"} and min(tested.values()) > 0.5
    assert empty_parts(untrained_empty=True)["legs"] > 0.5  # the earlier behaviour
    with pytest.raises(ConfigError, match="untrained_empty must be True or False"):
        IgnoranceConfig(untrained_empty="no")


def test_misses_accumulate_by_the_chosen_rule(knowledge):
    """miss_accumulation: the same miss seen twice counts once (cautious) or twice (Dempster)."""
    surface = _clock_depth(knowledge, offset=0.0)

    def miss(rule: str, n: int) -> float:
        rec = IgnoranceRecognizer(
            knowledge, config=IgnoranceConfig(variant="full", miss_accumulation=rule), rng=0
        )
        rec.integrate([_view([_clock(1, d=surface)], depth=0.5, t=0.0)])
        for k in range(n):
            rec.integrate([_view([], depth=surface, t=1.0 + k)])
        return rec.tracks[0].misses["body"].mass.not_h

    once = miss("cautious", 1)
    assert once > 0
    assert miss("cautious", 3) == pytest.approx(once)  # idempotent: one failure repeated
    assert miss("dempster", 3) > miss("dempster", 1) + 0.05  # independent failures pile up
    with pytest.raises(ConfigError, match="miss_accumulation"):
        IgnoranceConfig(miss_accumulation="max")


def test_cautious_misses_count_once_like_repeated_finds(knowledge):
    """Issue 5, across views: with miss_accumulation="cautious" a repeated miss counts once, as a repeated find does."""
    surface = _clock_depth(knowledge, offset=0.0)  # the place of the clock is seen, a surface there

    def mass(finds: int, misses: int, **kw) -> BinaryMass:
        rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full", **kw), rng=0)
        for k in range(finds):
            rec.integrate([_view([_clock(1 + k, d=surface)], depth=0.5, t=float(k))])
        for k in range(misses):
            rec.integrate([_view([], depth=surface, t=10.0 + k)])
        (tr,) = rec.tracks
        return rec._part_masses(tr)[0].mass

    assert IgnoranceConfig().miss_accumulation == "dempster"  # the default (see its docstring)
    found = mass(1, 0)
    assert mass(3, 0).h == pytest.approx(found.h)  # the same find three times: counted once
    once, thrice = mass(1, 1, miss_accumulation="cautious"), mass(1, 3, miss_accumulation="cautious")
    assert once.h < found.h and once.not_h > found.not_h  # a miss in plain view is evidence against
    assert thrice.as_tuple() == pytest.approx(once.as_tuple())  # … counted once however often repeated
    # As independent failures (Dempster's rule), the same three misses pile up disbelief.
    independent = mass(1, 3)
    assert independent.not_h > thrice.not_h + 0.05 and independent.h < thrice.h


def test_null_context_gives_the_null_its_tracks_positive_relations(knowledge):
    """null_context: the unknown object standing where a clock on the table stands is above the table too."""
    models = {m.name: m for m in knowledge.models}
    top = float(models["table"].mesh.vertices[:, 2].max())
    on_table = yaw_transform(0.0, (0.1, 0.0, top))

    def hyp(model: str, seg: int, T) -> ViewHypothesis:
        part = models[model].part_names[0]
        pp = PresentPart(
            part=part, segment=seg, q=0.9, s=0.0, area_m2=0.02, model_area_m2=0.02, distance_m=2.0
        )
        return ViewHypothesis(model=model, T_world_obj=T, present=(pp,), absent=(), segments=frozenset({seg}))

    table = yaw_transform(0.0, (0.0, 0.0, 0.0))
    rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full", null_context=True), rng=0)
    rec.integrate([_view([hyp("table", 1, table), hyp("clock", 2, on_table)], depth=0.5)])
    tracks = list(rec.tracks)
    rel = detect_relations([models[t.model] for t in tracks], [t.T_world_obj for t in tracks])
    clock = next(j for j, t in enumerate(tracks) if t.model == "clock")
    out, kb = rec._null_context(tracks, rel, rec.knowledge.knowledge)
    nulls = [r for r in out if r.subject >= len(tracks)]
    assert [(r.relation, tracks[r.object].model) for r in nulls if r.subject == len(tracks) + clock] == [
        ("above", "table")
    ]
    assert kb.prior(UNKNOWN, "above", "table") is kb.prior("clock", "above", "table")
    # only positive priors are copied: no null inherits a categorical rejection
    assert all(kb.prior(UNKNOWN, r.relation, tracks[r.object].model).h > 0 for r in nulls)
    assert rec.knowledge.knowledge.prior(UNKNOWN, "above", "table") is None  # the knowledge is not changed


def test_relations_from_poses():
    models = {m.name: m for m in office_models(0)}
    table = yaw_transform(0.0, (0.0, 0.0, 0.0))
    top = float(models["table"].mesh.vertices[:, 2].max())
    cup = yaw_transform(0.0, (0.2, 0.0, top))
    chair = yaw_transform(0.0, (0.0, 0.75, 0.0))
    rel = detect_relations([models["table"], models["cup"], models["chair"]], [table, cup, chair])
    triples = {(r.subject, r.relation, r.object) for r in rel}
    assert (1, "above", 0) in triples and (0, "below", 1) in triples
    assert (2, "above", 0) not in triples
    assert ((2, "beside", 0) in triples) == ((0, "beside", 2) in triples)


def test_config_and_input_errors(knowledge):
    with pytest.raises(ConfigError, match="variant"):
        IgnoranceConfig(variant="some")
    with pytest.raises(ConfigError, match="pixel_stride"):
        IgnoranceConfig(pixel_stride=0)
    assert IgnoranceConfig(variant="absent").masses.variant == "absent"
    rec = IgnoranceRecognizer(knowledge)
    with pytest.raises(InputError, match="ViewEvidence"):
        rec.integrate(["not evidence"])  # type: ignore[list-item]
    with pytest.raises(InputError, match="frames is empty"):
        rec.step([])
    K = CameraIntrinsics.default()
    good = Frame(
        t=0.0,
        observer="r",
        intrinsics=K,
        depth=np.ones((K.height, K.width), np.float32),
        T_world_cam=np.eye(4),
    )
    with pytest.raises(InputError, match=r"frames\[1\] .* has no depth image"):
        rec.step([good, replace(good, observer="s", depth=None)])
    assert rec._n_views == 0  # the good frame was not counted either
    rec.step([replace(good, t=2.0)])
    with pytest.raises(InputError, match=r"t = 1 s, earlier than t = 2 s"):
        rec.step([replace(good, t=1.0)])  # an older view would be fused as the newest
    assert rec._n_views == 1
    rec.step([replace(good, t=1.0, observer="s")])  # another robot's clock
    with pytest.raises(InputError, match="training is empty"):
        train_ignorance(office_models(0), [])


def test_a_switch_between_odometry_and_ground_truth_poses_is_refused(knowledge):
    # The tracks are kept in the world of the poses integrated so far; a frame with odometry
    # after frames with ground truth only (or the other way) was fused in the other frame.
    K = CameraIntrinsics.default(32, 24)
    truth = Frame(
        t=0.0, observer="r", intrinsics=K, depth=np.ones((24, 32), np.float32), T_world_cam=np.eye(4)
    )
    odometry = replace(truth, t=1.0, T_odom_cam=np.eye(4))
    rec = IgnoranceRecognizer(knowledge)
    with pytest.raises(
        InputError, match=r"frames\[1\] .* pose from odometry, the frames before it from ground"
    ):
        rec.step([truth, replace(odometry, observer="s")])
    assert rec._n_views == 0
    rec.step([truth])
    with pytest.raises(InputError, match="two different reference frames"):
        rec.step([odometry])
    assert rec._n_views == 1
    rec.reset()  # a new sequence may use the other kind
    rec.step([odometry])


def test_the_same_observer_twice_in_one_step_is_refused(knowledge):
    # Both frames were fused as independent views: one view's evidence counted twice.
    K = CameraIntrinsics.default(32, 24)
    f = Frame(t=0.0, observer="r", intrinsics=K, depth=np.ones((24, 32), np.float32), T_world_cam=np.eye(4))
    rec = IgnoranceRecognizer(knowledge)
    with pytest.raises(InputError, match=r"frames\[1\]: observer 'r' has a second frame in one step"):
        rec.step([f, f])
    assert rec._n_views == 0


def test_rendered_scene_end_to_end():
    """Train on two labelled scenes, run a two-view hard scene through step(): a valid estimate."""
    db = office_models(0)
    cfg = IgnoranceConfig(pixel_stride=2)
    kn = train_ignorance(
        db, office_training_scenarios(n_scenes=2, width=320, height=240, models=db), config=cfg
    )
    assert kn.library.parts  # some parts were learned
    rec = IgnoranceRecognizer(kn, config=cfg, rng=0)
    seq = office_scene("hard", frames=2, seed=1, width=320, height=240, models=db).simulate()
    out = [rec.step(frames) for _, frames in seq.steps()]
    assert all(isinstance(e, SceneEstimate) for e in out) and out[-1].notes
    for o in out[-1].objects:
        assert o.model in {m.name for m in db} and o.belief > 0
        assert o.belief + o.disbelief + o.ignorance == pytest.approx(1.0)
        assert o.observers == ("robot1",)
    assert all(tr.views >= 1 for tr in rec.tracks)
    # The world frame is the odometry frame: the first camera pose there is the frame's own.
    assert np.allclose(invert(seq.frames[0].T_odom_cam) @ seq.frames[0].T_odom_cam, np.eye(4))

    # The search has its own generator: fusing view 1 (which runs the genetic search) leaves
    # the front end's hypotheses of view 2 as they are without it.
    (_, f1), (_, f2) = list(seq.steps())[:2]
    fused = IgnoranceRecognizer(kn, config=cfg, rng=0)
    ev1 = fused.observe(f1[0])
    assert ev1.hypotheses  # so the search below draws from its generator
    fused.integrate([ev1])
    ev2 = fused.observe(f2[0])
    alone = IgnoranceRecognizer(kn, config=cfg, rng=0)
    alone.observe(f1[0])
    ev2_alone = alone.observe(f2[0])
    assert [h.model for h in ev2.hypotheses] == [h.model for h in ev2_alone.hypotheses]
    for a, b in zip(ev2.hypotheses, ev2_alone.hypotheses, strict=True):
        assert np.array_equal(a.T_world_obj, b.T_world_obj) and a.segments == b.segments

    # reset() replays the run, from a Generator too (it restarted from the consumed one).
    def run(rec: IgnoranceRecognizer) -> list:
        rec.reset()
        ests = [rec.step(frames) for _, frames in seq.steps()]
        return [
            [(o.model, o.track_id, o.belief, tuple(np.ravel(o.T_world_obj))) for o in e.objects] for e in ests
        ]

    replay = IgnoranceRecognizer(kn, config=cfg, rng=np.random.default_rng(7))
    assert run(replay) == run(replay)
    draws = []
    for _ in range(2):
        replay.reset()
        draws.append((replay._rng_align.random(), replay._rng_search.random()))
    assert draws[0] == draws[1]


def _mass(h: float, n: float) -> BinaryMass:
    return BinaryMass.from_support(h, n)


@given(
    st.floats(0.0, 0.6),
    st.floats(0.0, 0.3),
    st.floats(0.0, 0.6),
    st.floats(0.0, 0.3),
    st.floats(0.0, 0.6),
    st.floats(0.0, 0.3),
)
def test_cautious_rule_is_idempotent_commutative_associative(a, b, c, d, e, f):
    m1, m2, m3 = _mass(a, b), _mass(c, d), _mass(e, f)
    assert cautious_binary(m1, m1).as_tuple() == pytest.approx(m1.as_tuple(), abs=1e-9)
    assert cautious_binary(m1, BinaryMass.vacuous()).as_tuple() == pytest.approx(m1.as_tuple(), abs=1e-9)
    assert cautious_binary(m1, m2).as_tuple() == pytest.approx(cautious_binary(m2, m1).as_tuple(), abs=1e-9)
    left = cautious_binary(cautious_binary(m1, m2), m3)
    right = cautious_binary(m1, cautious_binary(m2, m3))
    assert left.as_tuple() == pytest.approx(right.as_tuple(), abs=1e-9)
    # Without evidence against, the belief is the more committed source's (not their Dempster sum).
    p1, p2 = _mass(a, 0.0), _mass(c, 0.0)
    assert cautious_binary(p1, p2).h == pytest.approx(max(a, c), abs=1e-9)


def test_the_misses_of_the_views_before_a_track_existed_count_once(knowledge):
    """retro_miss_accumulation: a track first formed in view 3 was missed in views 1 and 2 for
    one reason; by default those misses combine cautiously (as one), by Dempster's rule on request."""
    surface = _clock_depth(knowledge, offset=0.0)  # the clock's place seen, unoccluded

    def miss(**kw) -> float:
        rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full", **kw), rng=0)
        for t in range(n_before):
            rec.integrate([_view([], depth=surface, t=float(t))])
        rec.integrate([_view([_clock(2, d=surface)], depth=0.5, t=float(n_before))])
        (tr,) = rec.tracks
        return tr.misses["body"].mass.not_h

    n_before = 1
    one = miss()
    assert 0 < one < 1
    n_before = 2
    assert miss() == pytest.approx(one)  # the second retro miss adds nothing
    assert miss(retro_miss_accumulation="dempster") == pytest.approx(1 - (1 - one) ** 2)
    with pytest.raises(ConfigError, match="retro_miss_accumulation"):
        IgnoranceConfig(retro_miss_accumulation="max")


def test_desk_objects_are_bounded_to_desk_heights_of_the_simulator_office() -> None:
    """``OFFICE_ALTITUDES``: a desk object may stand on every desk top of the office libraries,
    not on the floor nor on a chair seat (where the front end fitted lamp bases and clocks)."""
    from mvrec.pipelines.ignorance import OFFICE_ALTITUDES

    desk = ("clock", "cup", "lamp", "laptop", "monitor", "mouse", "pencil_case")
    for seed in range(12):
        by_name = {m.name: m.mesh for m in office_models(seed)}
        table, chair = by_name["table"], by_name["chair"]
        assert table is not None and chair is not None
        top = float(np.asarray(table.vertices)[:, 2].max())
        seat_tris = np.asarray(chair.triangles)[
            np.asarray(chair.triangle_parts) == chair.part_names.index("seat")
        ]
        seat = float(np.asarray(chair.vertices)[seat_tris.ravel(), 2].max())
        for name in desk:
            lo, hi = OFFICE_ALTITUDES[name]
            assert lo <= top <= hi, (seed, name, top)
            assert not lo <= seat <= hi, (seed, name, seat)
            assert not lo <= 0.0 <= hi, name
    for name in ("chair", "table"):
        lo, hi = OFFICE_ALTITUDES[name]
        assert lo <= 0.0 <= hi


def test_classes_without_a_trained_part_are_named_in_every_estimate(knowledge):
    """A class the training gave no part model can never be recognised: the estimate says so."""
    names = tuple(sorted(m.name for m in knowledge.models))
    assert knowledge.library.unrecognisable == names  # the fixture trains no part
    rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full"), rng=0)
    for ev in ([_view([], depth=2.0)], [_view([_chair([_present("seat", 1)], [])], depth=2.0)]):
        notes = rec.integrate(ev).notes
        assert any("never recognised" in n and ", ".join(names) in n for n in notes), notes
    seat = PartModel(
        model="chair", part="seat", histogram=np.full(48, 1 / 48), corr_min=0.5, area_m2=0.2,
        max_area_m2=0.25, area_px=900.0, n_training=3,
    )  # fmt: skip
    lib = replace(knowledge.library, parts=(seat,))
    assert lib.unrecognisable == tuple(n for n in names if n != "chair")
    rec2 = IgnoranceRecognizer(replace(knowledge, library=lib), config=IgnoranceConfig(), rng=0)
    notes = rec2.integrate([_view([], depth=2.0)]).notes
    assert not any("chair" in n for n in notes if "never recognised" in n)
    assert any("never recognised" in n and "cup" in n for n in notes)


def test_a_track_whose_twin_was_found_in_a_view_is_not_missed_in_it(knowledge):
    """twin_not_missed: two tracks of one model on one place (their boxes share space) are one
    object seen twice; when a view finds it as the one, the other is not charged a miss."""
    # 0.1 m along the clock's face: beyond the track distance (0.35 × its 0.23 m), inside its box
    twin = replace(_clock(2), T_world_obj=CLOCK_POSE @ yaw_transform(0.0, (0.0, 0.1, 0.0)))
    surface = _clock_depth(knowledge, offset=0.0)  # the place seen, unoccluded

    def twin_miss(**kw) -> float:
        rec = IgnoranceRecognizer(knowledge, config=IgnoranceConfig(variant="full", **kw), rng=0)
        rec.integrate([_view([_clock(1), twin], depth=surface, t=0.0)])
        assert len(rec.tracks) == 2  # two tracks, not one
        rec.integrate([_view([_clock(3)], depth=surface, t=1.0)])
        (b,) = [tr for tr in rec.tracks if not np.allclose(tr.T_world_obj, CLOCK_POSE)]
        miss = b.misses.get("body")
        return 0.0 if miss is None else miss.mass.not_h

    assert twin_miss() == 0.0
    assert twin_miss(twin_not_missed=False) > 0.0
    # without the shared box (rule off), the twin is missed as any unseen track
    assert twin_miss(same_model_overlap=0.0) > 0.0


def test_a_blank_depth_frame_is_skipped_with_a_warning(knowledge):
    # A dropped (all-zero) depth frame was fused as a view that saw nothing, silently.
    K = CameraIntrinsics.default(32, 24)
    good = Frame(
        t=0.0, observer="r", intrinsics=K, depth=np.ones((24, 32), np.float32), T_world_cam=np.eye(4)
    )
    blank = replace(good, t=1.0, index=1, depth=np.zeros((24, 32), np.float32))
    rec = IgnoranceRecognizer(knowledge)
    rec.step([good])
    with pytest.warns(
        NoDepthWarning, match=r"ignorance: frame 1 of observer 'r' at t=1 s .* every pixel is 0"
    ):
        est = rec.step([blank])
    assert est.objects == () and est.t == 1.0 and any("skipped" in n for n in est.notes)
    assert rec._n_views == 1  # not a view
    with pytest.warns(NoDepthWarning, match="observer 's'"):  # left out of a step, the rest fused
        est = rec.step([replace(good, t=2.0), replace(blank, t=2.0, observer="s")])
    assert rec._n_views == 2 and any("'s'" in n for n in est.notes)
    rec.check_depth_seen()
    rec.reset()
    with pytest.warns(NoDepthWarning):
        rec.step([blank])
    with pytest.raises(
        InputError, match=r"ignorance: none of the 1 frames had a depth pixel, .*unit or scale"
    ):
        rec.check_depth_seen()


@pytest.mark.parametrize(
    "name",
    [
        "track_distance",
        "track_min_distance",
        "relation_height",
        "relation_gap",
        "surface_margin",
        "miss_disbelief",
        "same_model_overlap",
        "min_belief",
    ],
)
@pytest.mark.parametrize("bad", ["0.1", True, False], ids=["'0.1'", "True", "False"])
def test_real_config_fields_refuse_text_and_truth_values(name, bad):
    # float("0.1") passed miss_disbelief and min_belief, and isinstance(True, int) let True and
    # False through the distance checks: the config kept the string or the bool.
    with pytest.raises(InputError, match=rf"{name} must be a number; got .*\(a (str|bool)\)"):
        IgnoranceConfig(**{name: bad})


def test_frames_at_another_pixel_scale_than_training_warn(knowledge):
    # Knowledge trained on 320 × 240 images was applied to 640 × 480 frames without a word, though
    # its 100 px segments and part histograms then stand for other segments (a user's README
    # variation gave other objects). The frame is used, with an ImageScaleWarning and a note.
    from mvrec.errors import ImageScaleWarning

    trained = replace(knowledge, focal_px=262.5)  # 320 × 240 at f = 262.5 px, pixel_stride 1
    small = CameraIntrinsics.default(32, 24)
    big = replace(small, fx=2 * 262.5, fy=2 * 262.5)
    frame = Frame(
        t=0.0, observer="r", intrinsics=big, depth=np.ones((24, 32), np.float32), T_world_cam=np.eye(4)
    )
    rec = IgnoranceRecognizer(trained, config=IgnoranceConfig(pixel_stride=1))
    with pytest.warns(
        ImageScaleWarning, match=r"focal length of 525 px .* trained at 262 px: .* 4× the pixels"
    ):
        est = rec.step([frame])
    assert any("trained at 262 px" in n for n in est.notes)
    # pixel_stride 2 on the big frames matches the training's scale: no warning (warnings are errors)
    est = IgnoranceRecognizer(trained, config=IgnoranceConfig(pixel_stride=2)).step([frame])
    assert not any("trained at" in n for n in est.notes)
    # so does a frame at the training's own scale
    same = replace(frame, intrinsics=replace(small, fx=262.5, fy=262.5))
    assert not any(
        "trained at" in n
        for n in IgnoranceRecognizer(trained, config=IgnoranceConfig(pixel_stride=1)).step([same]).notes
    )


def test_train_ignorance_records_the_pixel_scale_it_learnt_at():
    models = office_models(0)
    training = office_training_scenarios(seed=0, n_scenes=1, width=160, height=120, models=models)
    knowledge = train_ignorance(models, training, config=IgnoranceConfig(pixel_stride=2))
    assert knowledge.focal_px == pytest.approx(training[0].observers[0].intrinsics.fx / 2)


def test_a_saved_config_loads_back_nested_configs_and_altitudes_included():
    # to_json had no inverse: a configuration saved beside a bench's results could not be
    # loaded to run it again.
    from mvrec.fusion.part_masses import AccumulationConfig
    from mvrec.fusion.scene_theory import SceneTheoryConfig
    from mvrec.perception.cat import CatConfig
    from mvrec.perception.cat_segmentation import CatSegmentationConfig

    default = IgnoranceConfig()
    assert IgnoranceConfig.from_json(default.to_json()) == default
    changed = IgnoranceConfig(
        variant="present",
        segmentation=CatSegmentationConfig(min_pixels=60, cat=CatConfig(radius=0.03)),
        accumulation=AccumulationConfig(reliability=0.8),
        theory=SceneTheoryConfig(generations=12, fitness="margin"),
        present_accumulation="dempster",
        altitudes={"cup": (0.0, 1.5), "chair": (-0.1, 0.1)},
        retro_views=False,
        same_model_overlap=0.25,
    )
    back = IgnoranceConfig.from_json(changed.to_json())
    assert back == changed and back != default
    assert back.learning.segmentation.cat.radius == 0.03  # training follows the scene's segmentation
    assert back.masses.variant == "present" and back.altitudes["cup"] == (0.0, 1.5)
    # a file may hold only what it changes
    assert IgnoranceConfig.from_json('{"theory": {"generations": 12}}').theory.generations == 12


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('{"pixel_strid": 1}', r"unknown IgnoranceConfig keys \['pixel_strid'\]; known: \[.*'pixel_stride'"),
        (
            '{"segmentation": {"cat": {"radus": 0.03}}}',
            r"unknown IgnoranceConfig\.segmentation\.cat keys \['radus'\]; known: \[.*'radius'",
        ),
        ('{"theory": 12}', r"IgnoranceConfig\.theory must be a JSON object of its fields; got int 12"),
        (
            '{"altitudes": {"cup": [0.5]}}',
            r"IgnoranceConfig\.altitudes\['cup'\] must be a list of 2 values \(float, float\); got \[0\.5\]",
        ),
        (  # min above max: the constructor's own check, with the unit
            '{"altitudes": {"cup": [1.4, 0.58]}}',
            r"IgnoranceConfig\.altitudes\['cup'\] must be \(min, max\), metres above the floor with min ≤ max",
        ),
        (
            '{"learning": {"colour_bins": "8"}}',
            r"IgnoranceConfig\.learning\.colour_bins must be a number; got the text '8'",
        ),
        ('{"pixel_stride": 0}', r"pixel_stride must be an integer ≥ 1"),
        (  # a number written as text: said so, not "convert text with float()"
            '{"masses": {"null_q": "0.2"}}',
            r"IgnoranceConfig\.masses\.null_q must be a number; got the text '0\.2': write it without quotes",
        ),
        (
            '{"surface_margin": [0.03]}',
            r"IgnoranceConfig\.from_json: surface_margin must be a number; got \[0\.03\]",
        ),
        ("[1, 2]", r"IgnoranceConfig must be a JSON object of its fields; got list"),
        ("{'variant': 'full'}", r"takes the JSON text of to_json; got invalid JSON"),
        (  # json.loads keeps the last of two equal keys: the file's radius 0.02 was lost
            '{"segmentation": {"cat": {"radius": 0.02, "radius": 0.03}}}',
            r"IgnoranceConfig\.from_json: the JSON object holds the key 'radius' twice.*remove one",
        ),
    ],
)
def test_a_config_file_with_an_unknown_key_or_a_bad_value_is_refused_naming_it(text, match):
    with pytest.raises(ConfigError, match=match):
        IgnoranceConfig.from_json(text)


def test_the_front_end_gives_the_part_hypotheses_gravity_for_the_extent_test():
    """With PartLearningConfig.max_extent_factor the part hypotheses need gravity; the recogniser
    passes the frame's, so observe() runs; a factor too large to drop anything gives the
    hypotheses of no test (None, the default), and a tight one no more."""
    from mvrec.perception.part_hypotheses import PartLearningConfig

    db = office_models(0)
    training = office_training_scenarios(seed=0, n_scenes=2, width=320, height=240, models=db)
    seq = office_scene("easy", frames=1, seed=1, width=320, height=240, models=db).simulate()
    found = []
    for factor in (None, 1e6, 1.0):
        cfg = IgnoranceConfig(pixel_stride=2, learning=PartLearningConfig(max_extent_factor=factor))
        kn = train_ignorance(db, training, config=cfg)
        assert kn.library.config.max_extent_factor == factor
        ev = IgnoranceRecognizer(kn, config=cfg, rng=0).observe(seq.frames[0])
        found.append([(h.model, h.segments) for h in ev.hypotheses])
    assert found[0] and found[1] == found[0]
    assert len(found[2]) <= len(found[0])
    back = IgnoranceConfig.from_json(cfg.to_json())
    assert back == cfg and back.learning.max_extent_factor == 1.0


def test_the_front_end_gives_the_part_hypotheses_the_colour_image_for_the_colour_test():
    """With PartLearningConfig.colour_bins the library learns each part's colours from the
    training scenes' colour images (strided like the depth), and observe() passes the frame's;
    a frame without colour is refused naming it; the config round-trips through JSON."""
    from mvrec.perception.part_hypotheses import PartLearningConfig

    db = office_models(0)
    training = office_training_scenarios(seed=0, n_scenes=2, width=320, height=240, models=db)
    frame = office_scene("easy", frames=1, seed=1, width=320, height=240, models=db).simulate().frames[0]
    cfg = IgnoranceConfig(pixel_stride=2, learning=PartLearningConfig(colour_bins=8))
    kn = train_ignorance(db, training, config=cfg)
    assert kn.library.parts
    for p in kn.library.parts:
        assert p.colour_histogram is not None and p.colour_histogram.shape == (64,)
        assert p.colour_histogram.sum() == pytest.approx(1.0)
    ev = IgnoranceRecognizer(kn, config=cfg, rng=0).observe(frame)
    plain = IgnoranceConfig(pixel_stride=2)
    ev_plain = IgnoranceRecognizer(train_ignorance(db, training, config=plain), config=plain, rng=0).observe(
        frame
    )
    assert ev_plain.hypotheses  # so that "fewer" below can mean something
    assert len(ev.hypotheses) <= len(ev_plain.hypotheses)
    with pytest.raises(InputError, match=r"observer 'robot1'.* no colour image.*colour_bins=8"):
        IgnoranceRecognizer(kn, config=cfg, rng=0).observe(replace(frame, rgb=None))
    back = IgnoranceConfig.from_json(cfg.to_json())
    assert back == cfg and back.learning.colour_bins == 8


def test_the_rgbd_preset_is_the_paper_system_with_the_three_front_end_options():
    """IgnoranceConfig.rgbd(): support segments, 50 px segments and the colour test; everything
    else the defaults; training segments as the scenes' (the learning's segmentation replaced)."""
    from dataclasses import replace as dc_replace

    from mvrec.perception.cat_segmentation import CatSegmentationConfig
    from mvrec.perception.part_hypotheses import PartLearningConfig

    cfg = IgnoranceConfig.rgbd()
    seg = CatSegmentationConfig(support_segments=True, min_pixels=50)
    assert cfg.segmentation == seg and cfg.learning.segmentation == seg
    assert cfg.learning == PartLearningConfig(segmentation=seg, colour_bins=8)
    default = IgnoranceConfig()
    assert dc_replace(cfg, segmentation=default.segmentation, learning=default.learning) == default
    assert IgnoranceConfig.from_json(cfg.to_json()) == cfg
