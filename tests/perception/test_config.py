"""Whole-number fields of the perception configs: a value of the wrong type is a ConfigError."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec._checks import is_count
from mvrec.errors import ConfigError, InputError
from mvrec.perception import (
    AlignmentConfig,
    CatConfig,
    CatSegmentationConfig,
    FrontEndConfig,
    GroupingConfig,
    IcpConfig,
    LocalRecognitionConfig,
    PartLearningConfig,
    RansacConfig,
    SegmentationConfig,
    VerificationConfig,
)

# One whole-number field of each config. `int(v) != v` raised Python's ValueError for "x" and
# TypeError for None, and True passed as 1.
FIELDS = [
    (RansacConfig, "max_iterations", "max_iterations must be a positive integer"),
    (RansacConfig, "min_inliers", "min_inliers must be an integer ≥ 3"),
    (IcpConfig, "iterations", "iterations must be an integer ≥ 0"),
    (GroupingConfig, "min_cluster_size", "min_cluster_size must be an integer ≥ 3"),
    (GroupingConfig, "max_clusters", "max_clusters must be a positive integer"),
    (VerificationConfig, "max_moves", "max_moves must be an integer ≥ 0"),
    (LocalRecognitionConfig, "icp_max_points", "icp_max_points must be an integer ≥ 3"),
    (FrontEndConfig, "normal_k", "normal_k must be an integer ≥ 3"),
    (FrontEndConfig, "normal_window", "normal_window must be an odd integer ≥ 3"),
    (FrontEndConfig, "sift_features", "sift_features must be an integer ≥ 0"),
    (AlignmentConfig, "trials_per_model", "AlignmentConfig.trials_per_model must be a positive integer"),
    (AlignmentConfig, "refine_rounds", "refine_rounds must be an integer ≥ 0"),
    (CatConfig, "n_directions", "CatConfig.n_directions must be a positive integer"),
    (CatSegmentationConfig, "min_pixels", "CatSegmentationConfig.min_pixels must be a positive integer"),
    (CatSegmentationConfig, "border_margin", "border_margin must be an integer ≥ 0"),
    (PartLearningConfig, "min_training_segments", "min_training_segments must be an integer ≥ 1"),
]


@pytest.mark.parametrize(("cls", "name", "message"), FIELDS, ids=[f"{c.__name__}.{n}" for c, n, _ in FIELDS])
@pytest.mark.parametrize(
    "bad", ["x", None, True, 2.5, float("nan")], ids=["str", "None", "True", "2.5", "nan"]
)
def test_integer_fields_of_the_wrong_type_are_config_errors(cls, name, message, bad):
    with pytest.raises(ConfigError, match=message):
        cls(**{name: bad})


@pytest.mark.parametrize(
    "name",
    ["min_points", "max_points", "ransac_iterations", "max_walls"],
    ids=lambda n: f"SegmentationConfig.{n}",
)
@pytest.mark.parametrize("bad", ["x", None, True], ids=["str", "None", "True"])
def test_segmentation_counts_of_the_wrong_type_are_input_errors(name, bad):
    with pytest.raises(InputError, match=f"{name} must be an integer"):
        SegmentationConfig(**{name: bad})


def test_whole_numbers_of_any_numeric_type_still_pass():
    assert RansacConfig(max_iterations=np.int64(50), min_inliers=3.0).max_iterations == 50
    assert GroupingConfig(min_cluster_size=np.int32(4)).min_cluster_size == 4
    assert is_count(0, 0) and is_count(7.0, 3) and is_count(np.uint8(3), 3)
    assert not any(is_count(v, 0) for v in ("3", None, True, np.inf, -1, 0.5, [3]))


# One real-valued field of each config.  float("0.02") and float(True) succeed, so the
# check_positive / check_finite behind these passed text and truth values: FrontEndConfig(
# uniform_leaf="0.02") kept the string "0.02", and True was read as 1.0.
REAL_FIELDS = [
    (FrontEndConfig, "uniform_leaf"),
    (FrontEndConfig, "sift_contrast_threshold"),
    (RansacConfig, "inlier_threshold"),
    (IcpConfig, "max_correspondence_distance"),
    (GroupingConfig, "consensus_distance"),
    (VerificationConfig, "resolution"),
    (VerificationConfig, "unexplained_weight"),
    (LocalRecognitionConfig, "dedup_distance"),
    (AlignmentConfig, "fit_distance"),
    (AlignmentConfig, "min_score"),
    (CatConfig, "radius"),
    (CatConfig, "inverse_depth_sigma"),
    (CatSegmentationConfig, "depth_jump"),
    (PartLearningConfig, "max_area_factor"),
    (SegmentationConfig, "plane_distance"),
]


@pytest.mark.parametrize(("cls", "name"), REAL_FIELDS, ids=[f"{c.__name__}.{n}" for c, n in REAL_FIELDS])
@pytest.mark.parametrize(
    "bad", ["0.02", b"0.02", True, np.bool_(False)], ids=["str", "bytes", "True", "np.False_"]
)
def test_real_fields_refuse_text_and_truth_values(cls, name, bad):
    with pytest.raises(InputError, match=rf"{name} must be a number; got .*\(a (str|bytes|bool)"):
        cls(**{name: bad})


def test_a_real_field_given_a_number_keeps_its_value():
    assert FrontEndConfig(uniform_leaf=0.03).uniform_leaf == 0.03
    assert SegmentationConfig(plane_distance=np.float32(0.5)).plane_distance == 0.5
    assert (
        type(SegmentationConfig(plane_distance=np.float32(0.5)).plane_distance) is float
    )  # the checked float


# Real-valued fields whose range check went around check_finite: float(x) took "0.5" and True
# (the config kept the string or the bool), and a bare comparison raised Python's TypeError for
# a string.  SegmentationConfig.footprint_merge was not checked at all.
RANGE_FIELDS = [
    (FrontEndConfig, "planar_threshold"),
    (RansacConfig, "confidence"),
    (VerificationConfig, "min_visible_fraction"),
    (VerificationConfig, "min_fitness"),
    (VerificationConfig, "smooth_min_ratio"),
    (VerificationConfig, "min_normal_view_dot"),
    (LocalRecognitionConfig, "min_prefit"),
    (AlignmentConfig, "min_segment_fit"),
    (AlignmentConfig, "refine_decay"),
    (PartLearningConfig, "min_purity"),
    (PartLearningConfig, "corr_min_floor"),
    (PartLearningConfig, "corr_min_ceiling"),
    (SegmentationConfig, "footprint_merge"),
]


@pytest.mark.parametrize(("cls", "name"), RANGE_FIELDS, ids=[f"{c.__name__}.{n}" for c, n in RANGE_FIELDS])
@pytest.mark.parametrize("bad", ["0.01", "0.5", True, False], ids=["'0.01'", "'0.5'", "True", "False"])
def test_range_checked_real_fields_refuse_text_and_truth_values(cls, name, bad):
    with pytest.raises(InputError, match=rf"^{name} must be a number; got .*\(a (str|bool)\)"):
        cls(**{name: bad})


def test_footprint_merge_is_a_distance_of_at_least_zero():
    with pytest.raises(InputError, match=r"footprint_merge must be >= 0; got -0\.1"):
        SegmentationConfig(footprint_merge=-0.1)
    with pytest.raises(InputError, match=r"footprint_merge must be finite; got nan"):
        SegmentationConfig(footprint_merge=float("nan"))
    assert SegmentationConfig(footprint=True, footprint_merge=np.float32(0.25)).footprint_merge == 0.25
