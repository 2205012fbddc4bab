"""Part hypotheses (Pearson's correlation, eq. 11; corr_min; null hypothesis) and their training."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mvrec.data.frame import Frame, FrameGroundTruth
from mvrec.errors import ConfigError, InputError
from mvrec.geometry import CameraIntrinsics
from mvrec.perception.cat import gravity_from_pose
from mvrec.perception.cat_segmentation import segment_cat
from mvrec.perception.part_hypotheses import (
    UNKNOWN,
    PartHypothesis,
    PartLearningConfig,
    PartLibrary,
    SegmentHypotheses,
    label_segments,
    learn_part_library,
    part_hypotheses,
    pearson,
    pearson_matrix,
)

K = CameraIntrinsics.default(320, 240)


def _around(radius: float, azimuth: float, height: float) -> tuple[float, float, float]:
    return (radius * np.cos(azimuth), radius * np.sin(azimuth), height)


@pytest.fixture(scope="module")
def trained(render_part_frame, chair_table_library):
    """The shared chair/table library and a new view of the chair."""
    chair, _, library = chair_table_library
    test = render_part_frame([chair], [1.0], _around(1.8, -1.0, 1.1), (0.0, 0.0, 0.45), 99)
    return library, test, chair


def test_pearson_known_values() -> None:
    x = np.array([0.1, 0.5, 0.4])
    assert pearson(x, x) == pytest.approx(1.0)
    assert pearson(x, 2 * x + 3) == pytest.approx(1.0)
    assert pearson(x, -x) == pytest.approx(-1.0)
    np.testing.assert_allclose(pearson(x, x[::-1]), np.corrcoef(x, x[::-1])[0, 1])
    assert pearson(x, np.full(3, 1 / 3)) == 0.0  # a flat histogram: undefined, reported as 0


@settings(max_examples=30, deadline=None)
@given(st.integers(min_value=0, max_value=10_000))
def test_pearson_matrix_matches_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = rng.random((3, 12)), rng.random((4, 12))
    expected = np.corrcoef(np.vstack([a, b]))[:3, 3:]
    np.testing.assert_allclose(pearson_matrix(a, b), expected, atol=1e-12)
    np.testing.assert_allclose(np.diag(pearson_matrix(a, a)), 1.0)


def test_pearson_bad_input() -> None:
    with pytest.raises(InputError, match="same length"):
        pearson([1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="same number of bins"):
        pearson_matrix(np.ones((2, 3)), np.ones((2, 4)))


def test_q_and_s_follow_eq_12_and_13() -> None:
    h1 = PartHypothesis(segment=1, model="a", part="p", correlation=0.8, corr_min=0.6)
    h2 = PartHypothesis(segment=1, model="b", part="p", correlation=0.5, corr_min=0.6)
    assert h1.q == 1.0  # 2·0.8/1.6 = 1, truncated to [0, 1]
    assert h2.q == pytest.approx(2 * 0.5 / 1.6)
    null = PartHypothesis(segment=1, model=UNKNOWN, part=UNKNOWN, correlation=0.0, corr_min=0.0)
    assert null.is_null and null.q == 0.0 and not h1.is_null
    from mvrec.perception.cat_segmentation import Segment

    seg = Segment(
        label=1,
        pixels=np.arange(3),
        image_shape=(2, 2),
        points_cam=np.ones((3, 3)),
        normals_cam=np.ones((3, 3)),
        mean_distance=1.0,
        area_m2=0.01,
        touches_border=False,
        histogram=np.ones(3) / 3,
    )
    sh = SegmentHypotheses(segment=seg, parts=(h1, h2), null=null)
    total = h1.q + h2.q
    assert sh.s("a", "p") == pytest.approx(h1.q * (total - h1.q) / total)
    assert sh.s("b", "p") == pytest.approx(h2.q * (total - h2.q) / total)
    assert sh.all[-1] is null
    with pytest.raises(InputError, match="no hypothesis"):
        sh.s("c", "p")


def test_library_has_every_part_with_sane_values(trained) -> None:
    library, _, chair = trained
    assert library.models == ("chair", "table")
    assert library.part_names["chair"] == chair.part_names
    for p in library.parts:
        np.testing.assert_allclose(p.histogram.sum(), 1.0)
        assert library.config.corr_min_floor <= p.corr_min <= library.config.corr_min_ceiling
        assert 0 < p.area_m2 <= p.max_area_m2 and p.n_training >= 1
    # the chair back (about 0.4 × 0.45 m, partly hidden) is between 0.05 and 0.25 m²
    assert 0.05 < library.get("chair", "back").area_m2 < 0.25
    assert len(library.for_model("chair")) + sum(m == "chair" for m, _ in library.untrained) == 3
    with pytest.raises(InputError, match="no trained part"):
        library.get("chair", "armrest")


def test_learned_library_recognises_parts_of_a_new_view(trained) -> None:
    library, (frame, gt), _ = trained
    seg = segment_cat(frame.depth, K, gravity_from_pose(frame.T_world_cam))
    truth = label_segments(seg, gt)
    hyps = {h.label: h for h in part_hypotheses(seg, library)}
    for part in ("back", "seat"):
        # the largest segment that is this part carries the right hypothesis, above corr_min
        labels = [lab for lab, mp in truth.items() if mp == ("chair", part)]
        label = max(labels, key=lambda x: hyps[x].segment.n_pixels)
        found = [h for h in hyps[label].parts if (h.model, h.part) == ("chair", part)]
        assert found, part
        assert found[0].correlation >= found[0].corr_min


def test_every_segment_has_the_null_hypothesis(trained) -> None:
    library, (frame, _), _ = trained
    seg = segment_cat(frame.depth, K, gravity_from_pose(frame.T_world_cam))
    hyps = part_hypotheses(seg, library)
    assert len(hyps) == len(seg)
    for h in hyps:
        assert h.null.is_null and h.null.segment == h.label
        assert h.all[-1] is h.null
        assert all(not p.is_null and p.correlation >= p.corr_min for p in h.parts)
        corrs = [p.correlation for p in h.parts]
        assert corrs == sorted(corrs, reverse=True)
    # an empty library still gives every segment its null hypothesis
    empty = PartLibrary(parts=(), part_names={})
    assert all(not h.parts and h.null.is_null for h in part_hypotheses(seg, empty))


def test_too_large_segments_get_no_hypothesis(trained) -> None:
    library, (frame, _), _ = trained
    seg = segment_cat(frame.depth, K, gravity_from_pose(frame.T_world_cam))
    hyps = part_hypotheses(seg, library)
    for h in hyps:
        for p in h.parts:
            pm = library.get(p.model, p.part)
            assert h.segment.area_m2 <= library.config.max_area_factor * pm.max_area_m2


def test_learning_bad_input(trained) -> None:
    _, (frame, gt), chair = trained
    with pytest.raises(InputError, match="pair up"):
        learn_part_library([frame], [], [chair])
    from mvrec.data.model import ObjectModel

    with pytest.raises(InputError, match="models is empty"):
        learn_part_library([frame], [gt], [])
    with pytest.raises(InputError, match="model 'blob' has no labelled parts"):
        learn_part_library([frame], [gt], [ObjectModel(name="blob")])
    # beside a labelled one it was left out of the library without a word, never to be recognised
    with pytest.raises(InputError, match=r"model 'blob' has no labelled parts.*label its mesh"):
        learn_part_library([frame], [gt], [chair, ObjectModel(name="blob")])
    no_pose = Frame(t=0.0, observer="cam", intrinsics=K, depth=frame.depth)
    with pytest.raises(InputError, match="T_world_cam"):
        learn_part_library([no_pose], [gt], [chair])
    with pytest.raises(InputError, match="part_mask"):
        label_segments(segment_cat(frame.depth, K, gravity_from_pose(frame.T_world_cam)), FrameGroundTruth())
    with pytest.raises(ConfigError, match="min_purity"):
        PartLearningConfig(min_purity=0.0)
    with pytest.raises(InputError, match="PartLibrary"):
        part_hypotheses([], "not a library")  # type: ignore[arg-type]


def _box_points(size: tuple[float, float, float], R_cam_world: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The corners and a grid of points of an axis-aligned box in the world frame (z up), in the camera frame."""
    axes = [np.linspace(0.0, s, 5) for s in size]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return grid @ R_cam_world.T + t


def _camera(pitch: float, yaw: float) -> np.ndarray:
    """R_cam_world of a camera looking along world +x (yawed), tilted down by ``pitch``."""
    cz, sz = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    cp, sp = np.cos(pitch), np.sin(pitch)
    # camera x right, y down, z forward; world z up
    R0 = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
    return np.asarray(Rx @ R0 @ Rz.T)


def test_segment_extent_is_height_along_gravity_and_footprint_length() -> None:
    from mvrec.perception.part_hypotheses import segment_extent

    for pitch, yaw in [(0.0, 0.0), (0.5, 0.3), (0.9, -2.0)]:
        R = _camera(pitch, yaw)
        pts = _box_points((0.06, 0.02, 0.1), R, np.array([0.1, 0.2, 1.5]))
        h, length = segment_extent(pts, R @ [0.0, 0.0, -1.0])  # gravity in the camera frame
        assert h == pytest.approx(0.1, abs=1e-6) and length == pytest.approx(0.06, abs=1e-5)
        # the length of gravity does not matter
        assert segment_extent(pts, 9.81 * (R @ [0.0, 0.0, -1.0])) == pytest.approx((h, length))


def test_segment_extent_bad_input() -> None:
    from mvrec.perception.part_hypotheses import segment_extent

    with pytest.raises(InputError, match="no points"):
        segment_extent(np.zeros((0, 3)), [0.0, 1.0, 0.0])
    with pytest.raises(InputError, match="points_cam"):
        segment_extent(np.zeros((4, 2)), [0.0, 1.0, 0.0])
    with pytest.raises(InputError, match="non-zero"):
        segment_extent(np.zeros((4, 3)), [0.0, 0.0, 0.0])


def _segment(label: int, points: np.ndarray, histogram: np.ndarray):
    from mvrec.perception.cat_segmentation import Segment

    n = len(points)
    return Segment(
        label=label,
        pixels=np.arange(n),
        image_shape=(1, n),
        points_cam=points,
        normals_cam=np.tile([0.0, 0.0, -1.0], (n, 1)),
        mean_distance=1.5,
        area_m2=0.005,
        touches_border=False,
        histogram=histogram,
    )


def test_extent_test_drops_hypotheses_of_segments_taller_or_longer_than_the_part() -> None:
    """max_extent_factor: a segment with the cup's histogram but a bottle's height, or a bowl's
    width, gets no cup hypothesis; with None (the default) every one does."""
    from mvrec.perception.part_hypotheses import PartModel

    rng = np.random.default_rng(3)
    hist = rng.random(48)
    hist /= hist.sum()
    cup = PartModel(
        model="cup", part="body", histogram=hist, corr_min=0.5, area_m2=0.005, max_area_m2=0.01,
        area_px=80.0, n_training=7, max_height_m=0.08, max_length_m=0.08,
    )  # fmt: skip
    R = _camera(0.6, 0.4)
    g = R @ [0.0, 0.0, -1.0]
    t = np.array([0.0, 0.1, 1.4])
    segs = [
        _segment(1, _box_points((0.07, 0.05, 0.075), R, t), hist),  # a cup: fits
        _segment(2, _box_points((0.07, 0.05, 0.2), R, t), hist),  # a bottle: too tall
        _segment(3, _box_points((0.2, 0.05, 0.05), R, t), hist),  # a bowl: too long
        _segment(4, _box_points((0.085, 0.05, 0.085), R, t), hist),  # within the factor's 1.2
    ]
    on = PartLibrary(
        parts=(cup,), part_names={"cup": ("body",)}, config=PartLearningConfig(max_extent_factor=1.2)
    )
    found = {h.label: [p.model for p in h.parts] for h in part_hypotheses(segs, on, gravity_cam=g)}
    assert found == {1: ["cup"], 2: [], 3: [], 4: ["cup"]}
    off = PartLibrary(parts=(cup,), part_names={"cup": ("body",)})
    assert off.config.max_extent_factor is None
    for gravity in (None, g):  # without the factor, gravity changes nothing
        assert all(h.parts for h in part_hypotheses(segs, off, gravity_cam=gravity))
    with pytest.raises(InputError, match="needs gravity_cam"):
        part_hypotheses(segs, on)
    # a part whose extent is not known (inf) is never dropped by it
    unknown = PartLibrary(
        parts=(PartModel(**{**{f: getattr(cup, f) for f in cup.__slots__}, "max_height_m": np.inf}),),
        part_names={"cup": ("body",)},
        config=PartLearningConfig(max_extent_factor=1.2),
    )
    found = {h.label: bool(h.parts) for h in part_hypotheses(segs, unknown, gravity_cam=g)}
    assert found == {1: True, 2: True, 3: False, 4: True}


def test_max_extent_factor_must_be_positive_or_none() -> None:
    assert PartLearningConfig().max_extent_factor is None
    assert PartLearningConfig(max_extent_factor=1.1).max_extent_factor == 1.1
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError, match="max_extent_factor"):
            PartLearningConfig(max_extent_factor=bad)


def test_library_learns_each_parts_largest_extent(trained) -> None:
    library, _, _ = trained
    for p in library.parts:
        assert 0.0 < p.max_height_m < 2.0 and 0.0 < p.max_length_m < 2.5, (p.model, p.part)
    # a chair's back stands about 0.4 m high, its seat is flat
    back, seat = library.get("chair", "back"), library.get("chair", "seat")
    assert 0.2 < back.max_height_m < 0.7
    assert seat.max_height_m < back.max_height_m and seat.max_length_m > 0.3


# ----------------------------------------------------------------------------- the colour test


def test_colour_histogram_bins_rg_chromaticity_and_skips_dark_pixels() -> None:
    from mvrec.perception.part_hypotheses import colour_histogram

    rgb = np.zeros((2, 3, 3), dtype=np.uint8)
    rgb[0, 0] = (200, 0, 0)  # r = 1, g = 0: the last r bin, the first g bin
    rgb[0, 1] = (100, 0, 0)  # the same colour, darker: the same bin
    rgb[0, 2] = (0, 90, 0)  # r = 0, g = 1
    rgb[1, 0] = (60, 60, 60)  # grey: r = g = 1/3
    rgb[1, 1] = (5, 5, 5)  # too dark (sum 15 < 30): left out
    h = colour_histogram(rgb, [0, 1, 2, 3, 4], bins=4)
    assert h.shape == (16,)
    expected = np.zeros(16)
    expected[3 * 4 + 0] = 2 / 4
    expected[0 * 4 + 3] = 1 / 4
    expected[1 * 4 + 1] = 1 / 4
    np.testing.assert_allclose(h, expected)
    assert not colour_histogram(rgb, [4], bins=4).any()  # only a dark pixel: all zero
    with pytest.raises(InputError, match="registered"):
        colour_histogram(rgb, [6], bins=4)
    with pytest.raises(InputError, match=r"\(H, W, 3\)"):
        colour_histogram(np.zeros((2, 3)), [0], bins=4)


def test_colour_bins_must_be_none_or_at_least_two() -> None:
    assert PartLearningConfig().colour_bins is None
    assert PartLearningConfig(colour_bins=8).colour_bins == 8
    for bad in (1, 0, 2.5, True):
        with pytest.raises(ConfigError, match="colour_bins"):
            PartLearningConfig(colour_bins=bad)
    with pytest.raises(ConfigError, match="colour_min_sum"):
        PartLearningConfig(colour_min_sum=800.0)


def test_colour_test_drops_hypotheses_of_segments_of_another_colour() -> None:
    """A segment with the cup's CAT histogram but another colour gets no cup hypothesis; without
    colour_bins (the default) it does, and the colour image is not needed."""
    from mvrec.perception.part_hypotheses import PartModel, colour_histogram

    rng = np.random.default_rng(4)
    hist = rng.random(48)
    hist /= hist.sum()
    rgb = np.zeros((1, 40, 3), dtype=np.uint8)
    rgb[0, :20] = np.array([180, 40, 30]) + rng.integers(0, 20, (20, 3))  # the cup's red
    rgb[0, 20:] = np.array([30, 40, 180]) + rng.integers(0, 20, (20, 3))  # a blue mug
    red = colour_histogram(rgb, np.arange(20), bins=4)
    cup = PartModel(
        model="cup", part="body", histogram=hist, corr_min=0.5, area_m2=0.005, max_area_m2=0.01,
        area_px=80.0, n_training=7, colour_histogram=red, colour_corr_min=0.6,
    )  # fmt: skip
    pts = np.tile([0.0, 0.0, 1.5], (20, 1))
    segs = [_segment(1, pts, hist), _segment(2, pts, hist)]
    object.__setattr__(segs[1], "pixels", np.arange(20, 40))
    for s in segs:
        object.__setattr__(s, "image_shape", (1, 40))
    on = PartLibrary(parts=(cup,), part_names={"cup": ("body",)}, config=PartLearningConfig(colour_bins=4))
    found = {h.label: [p.model for p in h.parts] for h in part_hypotheses(segs, on, rgb=rgb)}
    assert found == {1: ["cup"], 2: []}
    off = PartLibrary(parts=(cup,), part_names={"cup": ("body",)})
    assert all(h.parts for h in part_hypotheses(segs, off))
    with pytest.raises(InputError, match="needs rgb"):
        part_hypotheses(segs, on)
    with pytest.raises(InputError, match=r"rgb is 1 × 80 pixels but the segments are of a 1 × 40 image"):
        part_hypotheses(segs, on, rgb=np.zeros((1, 80, 3), np.uint8))  # not the segmented image's
    # a library whose config asks for colour but whose parts have none was not learned with it
    plain = PartModel(**{**{f: getattr(cup, f) for f in cup.__slots__}, "colour_histogram": None})
    bad = PartLibrary(parts=(plain,), part_names={"cup": ("body",)}, config=PartLearningConfig(colour_bins=4))
    with pytest.raises(InputError, match="no 4×4 colour histogram"):
        part_hypotheses(segs, bad, rgb=rgb)


def _coloured(
    frame: Frame, gt: FrameGroundTruth, colours: dict[int, tuple[int, int, int]], seed: int
) -> Frame:
    """``frame`` with a colour image: each part (part-mask value) its colour, the rest grey, with noise."""
    from dataclasses import replace

    rng = np.random.default_rng(seed)
    pm = np.asarray(gt.part_mask)
    rgb = np.full((*pm.shape, 3), 120.0)
    for value, c in colours.items():
        rgb[pm == value] = c
    rgb = np.clip(rgb * rng.uniform(0.7, 1.0, (*pm.shape, 1)) + rng.normal(0, 4, rgb.shape), 0, 255)
    return replace(frame, rgb=rgb.astype(np.uint8))


def test_library_learns_part_colours_and_the_colour_test_tells_a_recoloured_chair(render_part_frame) -> None:
    """Trained on a chair with a red back and a green seat, the colour test keeps the chair's
    hypotheses on a new view of it and drops them when the same chair is blue."""
    from mvrec.sim.objects import make_object

    chair = make_object("chair", rng=0)
    names = chair.part_names
    colours = {1001 + i: ((200, 40, 40) if n == "back" else (40, 190, 50)) for i, n in enumerate(names)}
    train = [
        render_part_frame([chair], [yaw], _around(1.9, az, 1.2), (0.0, 0.0, 0.45), seed)
        for seed, (yaw, az) in enumerate([(0.3, -0.4), (2.0, 0.5)])
    ]
    frames = [_coloured(f, g, {k + 1000 * (g.objects[0].instance_id - 1): c for k, c in colours.items()}, i)
              for i, (f, g) in enumerate(train)]  # fmt: skip
    cfg = PartLearningConfig(colour_bins=4)
    library = learn_part_library(frames, [g for _, g in train], [chair], config=cfg)
    assert library.parts
    for p in library.parts:
        assert p.colour_histogram is not None and p.colour_histogram.shape == (16,)
        assert p.colour_histogram.sum() == pytest.approx(1.0)
        assert -1.0 <= p.colour_corr_min <= cfg.corr_min_ceiling
    back = library.get(chair.name, "back")  # red: r ≈ 0.71 (bin 2 of 4), g ≈ 0.14 (bin 0)
    assert back.colour_histogram is not None
    assert int(np.argmax(back.colour_histogram)) == 2 * 4 + 0
    with pytest.raises(InputError, match="no colour image"):
        learn_part_library([f for f, _ in train], [g for _, g in train], [chair], config=cfg)

    test, gt = render_part_frame([chair], [1.0], _around(1.8, -1.0, 1.1), (0.0, 0.0, 0.45), 99)
    shift = 1000 * (gt.objects[0].instance_id - 1)
    own = _coloured(test, gt, {k + shift: c for k, c in colours.items()}, 7)
    blue = _coloured(test, gt, {k + shift: (40, 60, 200) for k in colours}, 7)
    gravity = gravity_from_pose(test.T_world_cam)
    seg = segment_cat(test.depth, test.intrinsics, gravity, config=cfg.segmentation)
    labels = label_segments(seg, gt)

    def chair_hyps(rgb: np.ndarray) -> int:
        hs = part_hypotheses(seg, library, rgb=rgb)
        return sum(1 for h in hs if h.label in labels for p in h.parts if p.model == chair.name)

    assert chair_hyps(np.asarray(own.rgb)) >= 1
    assert chair_hyps(np.asarray(blue.rgb)) == 0
