"""The cooperative scenario: true aspects, layout, tracker ROIs."""

import math

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import yaw_transform
from mvrec.sim import SCENARIOS
from mvrec.sim.cooperative import (
    LAB_LIGHTING,
    CooperativeGeometry,
    TrackerRoiModel,
    aspect_angle,
    lab_floor,
    scenario_cooperative,
    tracker_roi,
    true_aspects,
    with_tracker_rois,
)
from mvrec.sim.scene import Lighting
from mvrec.sim.trajectory import look_at


def test_aspect_angle_on_a_constructed_case():
    # object at (1, 2) facing +y (yaw 90°); camera at (1, 5): straight ahead of the object -> 0°
    T_obj = yaw_transform(math.pi / 2, (1.0, 2.0, 0.0))
    cam_ahead = look_at([1.0, 5.0, 0.7], [1.0, 2.0, 0.3])
    assert aspect_angle(T_obj, cam_ahead) == pytest.approx(0.0, abs=1e-9)
    # camera at (-2, 2): to the object's left (its +y is world -x) -> 90°
    cam_left = look_at([-2.0, 2.0, 0.7], [1.0, 2.0, 0.3])
    assert aspect_angle(T_obj, cam_left) == pytest.approx(math.pi / 2)
    # camera 20° to the right of straight behind -> 180° + 20°
    a = math.radians(90 + 180 + 20)
    cam = look_at([1 + 3 * math.cos(a), 2 + 3 * math.sin(a), 0.7], [1.0, 2.0, 0.3])
    assert math.degrees(aspect_angle(T_obj, cam)) == pytest.approx(200.0)


@pytest.fixture(scope="module")
def tiny():
    sc = scenario_cooperative(frames=4, seed=3, width=160, height=120)
    return sc, sc.simulate()


def test_scenario_layout(tiny):
    sc, seq = tiny
    assert "cooperative" in SCENARIOS
    assert [o.name for o in sc.observers] == ["E1", "E2"]
    assert len(sc.world.database) == 5 and len(seq) == 8
    # the observers are about 190° apart, seen from the arc's centre (the world origin)
    b = [
        math.degrees(math.atan2(o.trajectory.positions[0, 1], o.trajectory.positions[0, 0]))
        for o in sc.observers
    ]
    assert (b[1] - b[0]) % 360 == pytest.approx(190.0)
    # the target turns while it drives: its yaw changes over the sequence
    poses = [sc.world.placements_at(t)[0].T_world_obj for t in sc.observers[0].trajectory.times]
    yaws = [math.atan2(T[1, 0], T[0, 0]) for T in poses]
    assert abs(math.remainder(yaws[-1] - yaws[0], 2 * math.pi)) > math.radians(90)


def test_true_aspects_match_the_definition(tiny):
    _, seq = tiny
    ta = true_aspects(seq)
    assert set(ta) == {"E1", "E2"}
    for k, (f, g) in enumerate(zip(seq.frames, seq.ground_truth, strict=True)):
        o = g.by_instance(1)
        i = k // 2
        d = o.T_world_obj[:3, :3].T @ (f.T_world_cam[:3, 3] - o.T_world_obj[:3, 3])
        alpha = math.atan2(d[1], d[0]) % (2 * math.pi)
        assert ta[f.observer]["angle"][i] == pytest.approx(alpha)
        assert ta[f.observer]["index"][i] == round(alpha / math.radians(15)) % 24
    # seen from opposite sides, the two observers' aspects differ by roughly 190° ± the path's parallax
    diff = np.degrees(ta["E1"]["angle"] - ta["E2"]["angle"]) % 360
    assert np.all((diff > 120) & (diff < 240))


def test_true_aspects_refuse_a_fractional_count_and_aspect_angle_a_non_pose(tiny):
    # n_aspects = 2.5 became 2 aspects of 180° without a word; a 3 × 3 matrix gave a bearing.
    _, seq = tiny
    for bad in (2.5, 0, True):
        with pytest.raises(InputError, match="n_aspects must be an integer ≥ 1"):
            true_aspects(seq, n_aspects=bad)
    assert len(true_aspects(seq, n_aspects=24.0)["E1"]["index"]) == len(seq.frames) // 2
    with pytest.raises(InputError, match="T_world_cam"):
        aspect_angle(np.eye(4), np.eye(3))
    with pytest.raises(InputError, match="T_world_obj"):
        aspect_angle(np.full((4, 4), np.nan), np.eye(4))


def test_tracker_rois(tiny):
    _, seq = tiny
    no_lag = TrackerRoiModel(lag_prob=0.0)  # (with 4 frames a lagging hull is far off)
    noisy = with_tracker_rois(seq, model=no_lag, rng=0)
    again = with_tracker_rois(seq, model=no_lag, rng=0)
    for f, g, h in zip(noisy.frames, seq.ground_truth, again.frames, strict=True):
        assert f.mask is not None and f.mask.dtype == np.int32 and set(np.unique(f.mask)) <= {0, 1}
        assert np.array_equal(f.mask, h.mask)  # same seed, same ROI
        vis = g.instance_mask == 1
        if vis.any():
            assert (f.mask.astype(bool) & vis).sum() > 0.5 * vis.sum()
    exact = with_tracker_rois(seq, model=TrackerRoiModel.exact(), rng=0)
    vis = seq.ground_truth[0].instance_mask == 1
    hull = exact.frames[0].mask.astype(bool)
    assert np.all(hull[vis])  # the hull holds the object and background between its parts
    assert hull.sum() >= vis.sum()


def test_tracker_roi_dilates_erodes_shifts():
    m = np.zeros((40, 40), bool)
    m[10:20, 10:20] = True
    assert tracker_roi(m, radius_px=2, offset_px=(0, 0)).sum() > m.sum()
    assert tracker_roi(m, radius_px=-2, offset_px=(0, 0)).sum() < m.sum()
    shifted = tracker_roi(m, radius_px=0, offset_px=(5, -3))
    assert shifted[7:17, 15:25].all() and shifted.sum() == m.sum()
    assert not tracker_roi(np.zeros((5, 5), bool), radius_px=1, offset_px=(0, 0)).any()


def test_the_scenario_is_rendered_under_its_own_light(tiny):
    sc, seq = tiny
    assert sc.lighting == LAB_LIGHTING
    dim = scenario_cooperative(frames=4, seed=3, width=160, height=120, lighting=Lighting(ambient=0.1))
    obj = seq.ground_truth[0].instance_mask == 1  # the robot's sides are lit by the ambient share
    a, b = seq.frames[0].rgb[obj].astype(float), dim.simulate().frames[0].rgb[obj].astype(float)
    assert a.mean() > b.mean() + 10


def test_bad_input():
    with pytest.raises(InputError, match="frames ≥ 2"):
        scenario_cooperative(frames=1, seed=0)
    with pytest.raises(InputError, match="offset_rho"):
        TrackerRoiModel(offset_rho=1.0)
    with pytest.raises(InputError, match="ambient"):
        Lighting(ambient=1.5)
    with pytest.raises(InputError, match="non-zero"):
        Lighting(light_dir_world=(0.0, 0.0, 0.0))
    with pytest.raises(InputError, match="lighting"):
        scenario_cooperative(frames=4, seed=0, lighting=(0.5, (0, 0, 1)))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("contrast", "match"),
    [
        (float("nan"), "contrast must be finite; got nan"),  # was accepted: every texel became 0
        (-0.5, r"contrast must be > 0; got -0\.5"),  # was accepted: the texture inverted
        (0.0, r"contrast must be > 0; got 0\.0"),  # outside the documented range
        ("high", "contrast must be a number; got 'high'"),  # was Python's ValueError
    ],
)
def test_lab_floor_checks_the_contrast(contrast, match):
    with pytest.raises(InputError, match=match):
        lab_floor(rng=0, contrast=contrast)


def test_lab_floor_contrast_scales_the_texture():
    plain, full, lively = (lab_floor(rng=0, contrast=c).mesh.texture.astype(float) for c in (0.3, 1.0, 2.0))
    assert plain.std() < full.std() < lively.std()
    assert abs(plain.mean() - full.mean()) < 1.0


@pytest.mark.parametrize(
    ("contrast", "match"),
    [
        (
            "high",
            r"^CooperativeGeometry\.floor_contrast must be a number; got 'high' \(a str\)",
        ),  # was TypeError
        (None, r"^CooperativeGeometry\.floor_contrast must be a number; got None"),  # was TypeError
        (True, r"^CooperativeGeometry\.floor_contrast must be a number; got True"),
        (float("nan"), r"^CooperativeGeometry\.floor_contrast must be finite; got nan"),
        (1.5, r"^CooperativeGeometry\.floor_contrast must lie in \(0, 1\]; got 1\.5"),
        (0.0, r"^CooperativeGeometry\.floor_contrast must lie in \(0, 1\]; got 0\.0"),
    ],
)
def test_geometry_checks_floor_contrast_is_a_number_before_its_range(contrast, match):
    # The range comparison ran before the number check: a string gave Python's
    # "'<' not supported between instances of 'int' and 'str'", naming no field.
    with pytest.raises(InputError, match=match):
        CooperativeGeometry(floor_contrast=contrast)
    assert CooperativeGeometry(floor_contrast=0.3).floor_contrast == 0.3
