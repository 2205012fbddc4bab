"""The cooperative recogniser: database round trip, the four modes, errors, hand-checked maths."""

import dataclasses
import math

import numpy as np
import pytest

from mvrec.data import Frame, ModelDatabase, Recognizer
from mvrec.errors import InputError
from mvrec.fusion import aspect_transition_matrix, initial_belief, update_belief
from mvrec.geometry import CameraIntrinsics
from mvrec.pipelines import (
    AppearanceFeatures,
    CooperativeConfig,
    CooperativeRecognizer,
    ViewGeometry,
    build_database,
    read_views,
    render_views,
    shift_aspects,
    triangulate_rays,
    write_views,
)
from mvrec.sim.cooperative import cooperative_models, scenario_cooperative, simulate_cooperative, true_aspects

FEATS = AppearanceFeatures(n_points=300, n_reference_points=1000)
GEOM = ViewGeometry(width=192, height=144, focal_px=200.0)


def test_one_belief_update_with_tau_by_hand():
    # 1 model, 4 aspects, uniform window 1: ATM rows [1/3 on a−1, a, a+1]
    A = aspect_transition_matrix(1, 4)
    s0 = dataclasses.replace(initial_belief(1, 4), belief=np.array([[0.7, 0.1, 0.1, 0.1]]))
    h = np.array([[0.5, 0.2, 0.1, 0.2]])
    s1 = update_belief(s0, [h], A, tau=0.1, rule_out_after=0)
    prior = np.array([0.8, 0.2, 0.2, 0.2])  # BEL + τ (eq. 14)
    pi = np.array(
        [
            (prior[3] + prior[0] + prior[1]) / 3,
            (prior[0] + prior[1] + prior[2]) / 3,
            (prior[1] + prior[2] + prior[3]) / 3,
            (prior[2] + prior[3] + prior[0]) / 3,
        ]
    )  # eq. 10: π_i = Σ_j P(i | j)(BEL_j + τ) = [0.4, 0.4, 0.2, 0.4]
    bel = h[0] * pi / (h[0] * pi).sum()  # eq. 12
    assert np.allclose(s1.belief[0], bel)
    assert np.allclose(s1.belief[0], [0.2 / 0.38, 0.08 / 0.38, 0.02 / 0.38, 0.08 / 0.38])


def test_shift_aspects_and_triangulation():
    h = np.array([[1.0, 2.0, 3.0, 4.0]])
    assert np.allclose(shift_aspects(h, 1), [[4.0, 1.0, 2.0, 3.0]])
    assert np.allclose(shift_aspects(h, 1.25), 0.75 * np.roll(h, 1, axis=1) + 0.25 * np.roll(h, 2, axis=1))
    p = triangulate_rays([[0, 0, 1], [4, 0, 1]], [[1, 1, 0], [-1, 1, 0]])
    assert np.allclose(p, [2, 2, 1])
    assert triangulate_rays([[0, 0, 0], [1, 0, 0]], [[0, 1, 0], [0, 1, 0]]) is None


@pytest.fixture(scope="module")
def models():
    return cooperative_models(rng=0)


@pytest.fixture(scope="module")
def views(models):
    return render_views(models[:2], n_aspects=4, geometry=GEOM)


def test_database_round_trip(tmp_path, views, models):
    write_views(tmp_path, views)
    assert (tmp_path / "robot_00" / "90.png").exists() and (tmp_path / "robot_00" / "90_mask.png").exists()
    back = read_views(tmp_path)
    assert back.models == views.models and back.angles_deg == (0.0, 90.0, 180.0, 270.0)
    for a, b in zip(views.rgb[1], back.rgb[1], strict=True):
        assert np.array_equal(a, b)
    for a, b in zip(views.roi[0], back.roi[0], strict=True):
        assert np.array_equal(a, b)
    db1 = build_database(views=views, features=FEATS)
    db2 = build_database(views=back, features=FEATS)
    assert np.array_equal(db1.references.ecdfs, db2.references.ecdfs)
    assert db1.references.counts.shape == (2, 4)


def test_database_cache_does_not_rerender(tmp_path, models, monkeypatch):
    cache = ModelDatabase(models=models[:2], cache_dir=str(tmp_path))
    db = build_database(models[:2], features=FEATS, n_aspects=4, geometry=GEOM, cache=cache)
    import mvrec.pipelines.appearance_database as ad

    def boom(*a, **k):
        raise AssertionError("rendered again")

    monkeypatch.setattr(ad, "render_views", boom)
    fresh = ModelDatabase(models=models[:2], cache_dir=str(tmp_path))  # a new run, same folder
    again = build_database(models[:2], features=FEATS, n_aspects=4, geometry=GEOM, cache=fresh)
    assert np.array_equal(db.references.ecdfs, again.references.ecdfs)


@pytest.fixture(scope="module")
def tiny():
    sc = scenario_cooperative(frames=6, seed=1, width=192, height=144)
    seq = simulate_cooperative(sc)
    ms = tuple(sc.world.model(n) for n in sc.world.database)
    cfg = CooperativeConfig(n_points=300, n_reference_points=1000)
    geom = ViewGeometry(width=192, height=144, focal_px=sc.observers[0].intrinsics.fx)
    db = build_database(ms, features=cfg.features, geometry=geom)
    return sc, seq, db, cfg


@pytest.mark.parametrize("mode", ["single", "continuous", "cooperative", "localisation"])
def test_modes_run_on_a_tiny_scenario(tiny, mode):
    _, seq, db, cfg = tiny
    rec = CooperativeRecognizer(db, ["E1", "E2"], dataclasses.replace(cfg, mode=mode))
    assert isinstance(rec, Recognizer)
    outs = [rec.step(fs) for _, fs in seq.steps()]
    assert len(outs) == 6
    for est in outs:
        for o in est.objects:
            assert o.model in db.models and 0 <= o.aspect_index < 24
    if mode == "cooperative":
        assert all(len(e.objects) == 1 for e in outs)
        truth = true_aspects(seq)
        true_shift = (truth["E1"]["angle"][2] - truth["E2"]["angle"][2]) / math.radians(15)
        est_shift = rec.history[2].shifts["E2"]
        assert abs(math.remainder(est_shift - true_shift, 24)) < 1.5  # from triangulation, not GT
        assert np.isclose(rec.joint_belief.belief.sum(), 1.0)
    if mode == "localisation":
        assert rec.history[-1].identity is not None and np.isclose(rec.history[-1].identity.sum(), 1.0)
        assert 0 <= rec.history[-1].relative_orientation_deg["E2"] < 360
        # the identity and orientation are in the estimate's notes too, not only in history
        (note,) = [n for n in outs[-1].notes if n.startswith("localisation: identity net")]
        z = rec.history[-1].identity
        assert db.models[int(np.argmax(z))] in note
        assert f"E2 turned {rec.history[-1].relative_orientation_deg['E2']:.0f}° from E1" in note
    if mode != "cooperative":  # one estimate per observer of the one object (track 1)
        assert all(o.track_id == 1 and len(o.observers) == 1 for e in outs for o in e.objects)
    # same seed, same result
    rec.reset()
    again = [rec.step(fs) for _, fs in seq.steps()]
    assert [[o.model for o in e.objects] for e in again] == [[o.model for o in e.objects] for e in outs]


def test_identity_net_settles_on_the_true_model(tiny):
    # a short sequence of clean views of one model (another floor texture than the database's),
    # seen by E1 from aspects 0, 1, 2, ... and by E2 from the opposite side
    sc, _, db, cfg = tiny
    target = 3
    model = sc.world.model(db.models[target])
    geom = ViewGeometry(width=192, height=144, focal_px=sc.observers[0].intrinsics.fx)
    views = render_views([model], n_aspects=24, geometry=geom, rng=99)
    K = CameraIntrinsics(fx=geom.focal_px, fy=geom.focal_px, cx=95.5, cy=71.5, width=192, height=144)
    rec = CooperativeRecognizer(db, ["E1", "E2"], dataclasses.replace(cfg, mode="localisation"))
    for t in range(5):
        frames = [
            Frame(
                t=float(t),
                observer=o,
                intrinsics=K,
                rgb=views.rgb[0][a],
                mask=views.roi[0][a].astype(np.int32),
            )
            for o, a in (("E1", t), ("E2", (t + 12) % 24))
        ]
        rec.step(frames)
    z = rec.identity_belief.belief[:, 0]
    assert int(np.argmax(z)) == target and z.max() > 0.9


def _frame(observer="E1", mask=None, rgb=None):
    K = CameraIntrinsics(fx=100, fy=100, cx=31.5, cy=23.5, width=64, height=48)
    if rgb is None:
        rgb = np.zeros((48, 64, 3), np.uint8)
    return Frame(t=0.0, observer=observer, intrinsics=K, rgb=rgb, mask=mask, T_world_cam=np.eye(4))


def test_bad_input(tiny):
    _, _, db, cfg = tiny
    rec = CooperativeRecognizer(db, ["E1", "E2"], dataclasses.replace(cfg, mode="single"))
    with pytest.raises(InputError, match="unknown observer 'E3'"):
        rec.step([_frame("E3", mask=np.ones((48, 64), np.int32))])
    with pytest.raises(InputError, match="has no mask"):
        rec.step([_frame("E1")])
    with pytest.raises(InputError, match="two frames of observer"):
        m = np.zeros((48, 64), np.int32)
        rec.step([_frame("E1", mask=m), _frame("E1", mask=m)])
    # empty ROI and ROI without edges: skipped with a note at run time ...
    m = np.zeros((48, 64), np.int32)
    m[10:20, 10:20] = 1
    est = rec.step([_frame("E1", mask=np.zeros((48, 64), np.int32)), _frame("E2", mask=m)])
    assert est.objects == () and any("roi is empty" in n for n in est.notes)
    assert any("0 edge point" in n for n in est.notes)
    # ... but errors for the front end on its own
    from mvrec.pipelines import roi_hypotheses

    with pytest.raises(InputError, match="roi is empty"):
        roi_hypotheses(np.zeros((48, 64, 3), np.uint8), np.zeros((48, 64), bool), db, rng=0)
    with pytest.raises(InputError, match="at least 2"):
        roi_hypotheses(np.zeros((48, 64, 3), np.uint8), m > 0, db, rng=0)
    # mismatched model / aspect counts
    with pytest.raises(InputError, match="needs 36"):
        CooperativeRecognizer(db, ["E1"], dataclasses.replace(cfg, aspect_step_deg=10.0))
    from mvrec.perception import KuiperReferences

    with pytest.raises(InputError, match="same, non-zero number of aspects"):
        KuiperReferences.from_points([[np.full((3, 2), 0.5)] * 24, [np.full((3, 2), 0.5)] * 23])
    with pytest.raises(InputError, match="front end"):
        CooperativeRecognizer(db, ["E1"], dataclasses.replace(cfg, canny_low=10.0))
    with pytest.raises(InputError, match="non-empty and unique"):
        CooperativeRecognizer(db, ["E1", "E1"], cfg)
    with pytest.raises(InputError, match=r"no database for observers \['E2'\]"):
        CooperativeRecognizer({"E1": db}, ["E1", "E2"], cfg)
    other = dataclasses.replace(db, models=tuple(reversed(db.models)))
    with pytest.raises(InputError, match="same models × aspects"):
        CooperativeRecognizer({"E1": db, "E2": other}, ["E1", "E2"], cfg)
    assert CooperativeRecognizer({"E1": db, "E2": db}, ["E1", "E2"], cfg).database is db
    with pytest.raises(InputError, match="mode must be one of"):
        CooperativeConfig(mode="psychic")
    with pytest.raises(InputError, match="ambient"):
        ViewGeometry(ambient=1.2)
    with pytest.raises(InputError, match="non-zero 3-vector"):
        ViewGeometry(light_dir_world=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("mode", ["continuous", "cooperative", "localisation"])
def test_a_frame_older_than_one_integrated_is_refused(tiny, mode):
    # Each step is one ATM transition of the nets (§3): an older frame was integrated as one
    # step further on, and the estimate's t went back.
    _, _, db, cfg = tiny
    rec = CooperativeRecognizer(db, ["E1", "E2"], dataclasses.replace(cfg, mode=mode))
    m = np.zeros((48, 64), np.int32)
    m[10:20, 10:20] = 1
    at = [dataclasses.replace(_frame(o, mask=m), t=2.0) for o in ("E1", "E2")]
    rec.step(at)
    n = len(rec.history)
    with pytest.raises(InputError, match=r"frames\[1\] .* earlier than t = 2 s"):
        rec.step([at[0], dataclasses.replace(at[1], t=1.0)])
    assert len(rec.history) == n  # refused before any state changed
    rec.reset()
    rec.step([dataclasses.replace(f, t=1.0) for f in at])
    single = CooperativeRecognizer(db, ["E1", "E2"], dataclasses.replace(cfg, mode="single"))
    single.step(at)
    single.step([dataclasses.replace(f, t=1.0) for f in at])  # no memory: any order


def test_cooperative_mode_refuses_frames_without_a_world_pose(tiny):
    # Paper §4: verification assumes known observer positions; without them the aspects cannot
    # be mapped into the reference observer's frame, which used to happen silently.
    _, seq, db, cfg = tiny
    (_, (e1, e2)), *_ = seq.steps()
    rec = CooperativeRecognizer(db, ["E1", "E2"], cfg)
    no_pose = [dataclasses.replace(e1, T_world_cam=None, T_odom_cam=None), e2]
    with pytest.raises(InputError, match=r"frames\[0\]: .*'E1' .*no T_world_cam.*mode='localisation'"):
        rec.step(no_pose)
    # Odometry is each robot's own frame: it does not stand in for the world pose, and says so.
    odom_only = [e1, dataclasses.replace(e2, T_world_cam=None, T_odom_cam=e2.T_world_cam)]
    with pytest.raises(InputError, match=r"frames\[1\]: .*'E2' .*only T_odom_cam, which is not used"):
        rec.step(odom_only)
    # A refused step changes nothing: the next good step gives what a fresh recogniser gives.
    assert rec.history == []
    good = rec.step([e1, e2])
    fresh = CooperativeRecognizer(db, ["E1", "E2"], cfg).step([e1, e2])
    assert good.to_dict() == fresh.to_dict()
    # The modes that map nothing, and a cooperative net of one observer, need no pose.
    for mode, observers in (
        ("continuous", ["E1", "E2"]),
        ("localisation", ["E1", "E2"]),
        ("cooperative", ["E1"]),
    ):
        r = CooperativeRecognizer(db, observers, dataclasses.replace(cfg, mode=mode))
        r.step(no_pose[: len(observers)])


def test_cooperative_mode_leaves_out_hypotheses_it_cannot_map(tiny):
    # An observer's hypotheses are in its own aspect frame; they may enter the joint net only
    # mapped into the reference observer's (eq. 11).  When the shift is unknown — no object
    # position yet, or no frame of the reference observer this step — they used to enter
    # unmapped (shift 0), i.e. as evidence for the wrong aspects.
    _, seq, db, cfg = tiny
    steps = [fs for _, fs in seq.steps()]
    e1, e2 = steps[0]
    atm = aspect_transition_matrix(db.n_models, db.n_aspects)

    def atm_only(state):  # what the joint net must do with no usable evidence
        return update_belief(
            state,
            [],
            atm,
            tau=cfg.tau,
            rule_out_below=cfg.rule_out_below,
            rule_out_after=cfg.rule_out_after,
        ).belief

    # 1. E1's ROI is empty: only E2's ray, so the object's position is still unknown
    rec = CooperativeRecognizer(db, ["E1", "E2"], cfg)
    before = rec.joint_belief
    est = rec.step([dataclasses.replace(e1, mask=np.zeros_like(e1.mask)), e2])
    assert "E2" in rec.history[-1].hypotheses
    assert "E2" not in rec.history[-1].shifts
    assert np.allclose(rec.joint_belief.belief, atm_only(before))
    assert any("E2" in n and "left out" in n for n in est.notes)
    # 2. the position is known, but the reference observer E1 sends no frame
    rec = CooperativeRecognizer(db, ["E1", "E2"], cfg)
    rec.step(steps[0])
    before = rec.joint_belief
    est = rec.step([steps[1][1]])
    assert "E2" in rec.history[-1].hypotheses and rec.history[-1].shifts == {}
    assert np.allclose(rec.joint_belief.belief, atm_only(before))
    assert any("E2" in n and "left out" in n for n in est.notes)
    # 3. with both, E2 is mapped and used
    rec.step(steps[2])
    assert set(rec.history[-1].shifts) == {"E1", "E2"} and rec.history[-1].shifts["E1"] == 0.0


@pytest.mark.parametrize("mode", ["continuous", "localisation"])
def test_an_observer_without_a_frame_still_moves_by_the_atm(tiny, mode):
    # The ATM is one time step (§3: t_{k-1} -> t_k) and every step() is one.  An observer
    # that sends no frame at a step must still have its net moved by the ATM, as one whose
    # frame is skipped does; it used to stay where it was, one transition behind the target.
    _, seq, db, cfg = tiny
    steps = [fs for _, fs in seq.steps()]
    atm = aspect_transition_matrix(db.n_models, db.n_aspects)
    rec = CooperativeRecognizer(db, ["E1", "E2"], dataclasses.replace(cfg, mode=mode))
    rec.step(steps[0])
    before = rec.beliefs["E2"]
    est = rec.step([steps[1][0]])  # only E1
    want = update_belief(
        before, [], atm, tau=cfg.tau, rule_out_below=cfg.rule_out_below, rule_out_after=cfg.rule_out_after
    )
    assert rec.beliefs["E2"].steps == before.steps + 1
    assert np.allclose(rec.beliefs["E2"].belief, want.belief)
    assert [o.observers for o in est.objects] == [("E1",)]  # no estimate without a frame


def test_cooperative_net_survives_tiny_hypotheses_of_both_observers(tiny, monkeypatch):
    # Each observer's p-values ~1e-170 (a poor ROI): their product (eq. 11) underflowed to 0
    # and the joint net was reset to uniform as a "total conflict", losing what it had learnt.
    import mvrec.pipelines.cooperative as coop

    _, seq, db, cfg = tiny
    steps = [fs for _, fs in seq.steps()]
    rec = CooperativeRecognizer(db, ["E1", "E2"], cfg)
    rec.step(steps[0])
    real = coop.roi_hypotheses
    monkeypatch.setattr(coop, "roi_hypotheses", lambda *a, **k: real(*a, **k) * 1e-170)
    est = rec.step(steps[1])
    assert not any("total conflict" in n for n in est.notes)
    monkeypatch.setattr(coop, "roi_hypotheses", real)
    again = CooperativeRecognizer(db, ["E1", "E2"], cfg)
    again.step(steps[0])
    again.step(steps[1])
    assert np.allclose(rec.joint_belief.belief, again.joint_belief.belief)  # the scale changes nothing


@pytest.mark.parametrize(
    ("cls", "name"),
    [
        (CooperativeConfig, "tau"),
        (CooperativeConfig, "identity_tau"),
        (CooperativeConfig, "rule_out_below"),
        (CooperativeConfig, "atm_sigma"),
        (CooperativeConfig, "aspect_step_deg"),
        (ViewGeometry, "look_height"),
        (ViewGeometry, "camera_bearing"),
    ],
)
@pytest.mark.parametrize("bad", ["10", True], ids=["'10'", "True"])
def test_real_config_fields_refuse_text_and_truth_values(cls, name, bad):
    # float("10") and float(True) passed the range checks, and the config kept the string or the
    # bool; look_height and camera_bearing were not checked at all.
    with pytest.raises(InputError, match=rf"{cls.__name__}\.{name} must be a number; got .*\(a (str|bool)\)"):
        cls(**{name: bad})
