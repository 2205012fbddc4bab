"""Low-level inference: Monte Carlo alignment of model clouds to groups of segments."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import ConfigError, InputError
from mvrec.geometry import CameraIntrinsics, rotation_error, translation_error
from mvrec.perception.cat import gravity_from_pose
from mvrec.perception.cat_segmentation import segment_cat
from mvrec.perception.part_alignment import AlignmentConfig, align_objects, model_cloud, model_clouds
from mvrec.perception.part_hypotheses import (
    UNKNOWN,
    PartHypothesis,
    SegmentHypotheses,
    label_segments,
    part_hypotheses,
)

K = CameraIntrinsics.default(320, 240)


def _around(radius: float, azimuth: float, height: float) -> tuple[float, float, float]:
    return (radius * np.cos(azimuth), radius * np.sin(azimuth), height)


def _oracle(seg, truth, drop=()):
    """Hypotheses from the ground truth: each labelled segment gets its true part (minus ``drop``)."""
    out = []
    for s in seg.segments:
        mp = truth.get(s.label)
        parts = ()
        if mp is not None and mp[1] not in drop:
            parts = (PartHypothesis(segment=s.label, model=mp[0], part=mp[1], correlation=0.9, corr_min=0.5),)
        null = PartHypothesis(segment=s.label, model=UNKNOWN, part=UNKNOWN, correlation=0.0, corr_min=0.0)
        out.append(SegmentHypotheses(segment=s, parts=parts, null=null))
    return tuple(out)


@pytest.fixture(scope="module")
def setup(render_part_frame, chair_table_library):
    chair, table, library = chair_table_library
    clouds = model_clouds([chair, table])
    frame, gt = render_part_frame([chair], [-2.0], _around(1.8, 0.3, 1.1), (0.0, 0.0, 0.45), 99)
    g = gravity_from_pose(frame.T_world_cam)
    seg = segment_cat(frame.depth, K, g)
    return library, clouds, frame, gt, g, seg


def test_rendered_chair_is_aligned_within_a_few_cm_and_degrees(setup) -> None:
    library, clouds, frame, gt, g, seg = setup
    objs = align_objects(part_hypotheses(seg, library), library, clouds, frame.depth, K, g, rng=0)
    chairs = [o for o in objs if o.model == "chair"]
    assert chairs
    best = chairs[0]  # the best-scoring chair hypothesis
    T_true = gt.objects[0].T_cam_obj
    assert translation_error(best.T_cam_obj, T_true) < 0.03
    assert np.degrees(rotation_error(best.T_cam_obj, T_true)) < 3.0
    assert {"seat", "back"} <= set(best.part_names)
    assert best.free_space_violation < 0.1
    # upright: the model's z axis is "up" (−gravity) in the camera frame
    np.testing.assert_allclose(best.T_cam_obj[:3, 2], -g / np.linalg.norm(g), atol=1e-9)
    scores = [o.score for o in objs]
    assert scores == sorted(scores, reverse=True)


def test_missing_parts_are_listed(setup) -> None:
    library, clouds, frame, gt, g, seg = setup
    truth = label_segments(seg, gt)
    objs = align_objects(_oracle(seg, truth, drop=("legs",)), library, clouds, frame.depth, K, g, rng=1)
    assert objs and all(o.model == "chair" for o in objs)
    best = objs[0]
    assert best.missing == ("legs",)
    assert best.part_names == ("seat", "back")
    assert best.untrained == ()
    T_true = gt.objects[0].T_cam_obj
    assert translation_error(best.T_cam_obj, T_true) < 0.03
    assert np.degrees(rotation_error(best.T_cam_obj, T_true)) < 3.0
    assert set(best.segments) <= {lab for lab, (_, part) in truth.items() if part != "legs"}


def test_evidence_carries_the_quantities_of_eq_12_to_16(setup) -> None:
    library, clouds, frame, _, g, seg = setup
    hyps = part_hypotheses(seg, library)
    by_label = {h.label: h for h in hyps}
    objs = align_objects(hyps, library, clouds, frame.depth, K, g, rng=0)
    best = next(o for o in objs if o.model == "chair")
    for part in best.parts:
        assert part.model_area_m2 == library.get("chair", part.part).area_m2
        for ev in part.segments:
            h = by_label[ev.segment]
            hyp = next(p for p in h.parts if (p.model, p.part) == ("chair", part.part))
            assert (ev.correlation, ev.corr_min, ev.q) == (hyp.correlation, hyp.corr_min, hyp.q)
            assert ev.s == pytest.approx(h.s("chair", part.part))
            assert ev.area_px == h.segment.n_pixels and ev.area_m2 == h.segment.area_m2
            assert ev.distance == h.segment.mean_distance
            assert AlignmentConfig().min_segment_fit <= ev.fit <= 1.0
        assert part.area_px == sum(ev.area_px for ev in part.segments)
        assert 1.0 < part.distance < 3.0


def test_same_seed_same_hypotheses(setup) -> None:
    library, clouds, frame, _, g, seg = setup
    hyps = part_hypotheses(seg, library)
    a = align_objects(hyps, library, clouds, frame.depth, K, g, rng=7)
    b = align_objects(hyps, library, clouds, frame.depth, K, g, rng=7)
    assert [o.model for o in a] == [o.model for o in b]
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.T_cam_obj, y.T_cam_obj)
        assert x.segments == y.segments and x.score == y.score


def test_no_part_hypotheses_no_objects(setup) -> None:
    library, clouds, frame, _, g, seg = setup
    nulls = _oracle(seg, {})
    assert align_objects(nulls, library, clouds, frame.depth, K, g, rng=0) == ()
    assert align_objects((), library, clouds, frame.depth, K, g, rng=0) == ()


def test_model_cloud_nearest_matches_brute_force(setup) -> None:
    from scipy.spatial import cKDTree

    _, clouds, *_ = setup
    cloud = clouds["chair"]
    assert cloud.part_names == ("seat", "back", "legs")
    rng = np.random.default_rng(0)
    lo, hi = cloud.points.min(axis=0), cloud.points.max(axis=0)
    q = rng.uniform(lo, hi, (500, 3))
    parts = rng.integers(0, 3, 500)
    d, j = cloud.nearest(q, parts, 0.05)
    for p in range(3):
        exact, _ = cKDTree(cloud.part_points(p)).query(q[parts == p])
        dp = d[parts == p]
        hit = np.isfinite(dp)
        # found neighbours are of the right part, within the cap, and nearest up to a voxel
        assert np.all(cloud.part_index[j[parts == p][hit]] == p)
        assert np.all(dp[hit] <= 0.05)
        assert np.all(dp[hit] - exact[hit] <= np.sqrt(3) * cloud.voxel + 1e-12)
        # every point whose true nearest is well inside the cap is found
        assert np.all(hit[exact < 0.05 - np.sqrt(3) * cloud.voxel])


def test_bad_inputs_raise(setup) -> None:
    library, clouds, frame, _, g, seg = setup
    hyps = part_hypotheses(seg, library)
    with pytest.raises(InputError, match="shape"):
        align_objects(hyps, library, clouds, np.zeros((5, 5), np.float32), K, g)
    with pytest.raises(InputError, match="non-zero"):
        align_objects(hyps, library, clouds, frame.depth, K, [0.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match="min_segment_fit"):
        AlignmentConfig(min_segment_fit=0.0)
    with pytest.raises(ConfigError, match="trials_per_model"):
        AlignmentConfig(trials_per_model=0)
    from mvrec.data.model import ObjectModel

    with pytest.raises(InputError, match="with a mesh"):
        model_cloud(ObjectModel(name="blob"))


def test_pose_prior_drops_inadmissible_poses_before_the_ranking(setup) -> None:
    """``pose_ok`` (the altitude bounds): a rejected pose does not take an admissible one's place."""
    library, clouds, frame, _, g, seg = setup
    hyps = part_hypotheses(seg, library)
    one = AlignmentConfig(max_per_model=1)
    (best,) = [
        o
        for o in align_objects(hyps, library, clouds, frame.depth, K, g, config=one, rng=0)
        if o.model == "chair"
    ]
    calls: list[str] = []

    def away_from_best(model: str, T_cam_obj: np.ndarray) -> bool:
        calls.append(model)
        return model != "chair" or float(np.linalg.norm(T_cam_obj[:3, 3] - best.T_cam_obj[:3, 3])) > 0.2

    objs = align_objects(hyps, library, clouds, frame.depth, K, g, config=one, rng=0, pose_ok=away_from_best)
    assert "chair" in calls
    assert all(away_from_best(o.model, o.T_cam_obj) for o in objs)
    assert not [o for o in objs if o.model == "chair"]  # this view shows one chair: no other pose fits
    none = align_objects(hyps, library, clouds, frame.depth, K, g, rng=0, pose_ok=lambda m, T: False)
    assert none == ()
