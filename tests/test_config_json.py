"""mvrec._config_json: every pipeline's Config.from_json reads what to_json wrote, or a part of it."""

from __future__ import annotations

import pytest

from mvrec.errors import ConfigError
from mvrec.fusion.correspondence_memory import SemanticRegion
from mvrec.perception.local_features import FrontEndConfig
from mvrec.pipelines.featint import FeatIntConfig
from mvrec.pipelines.ignorance import IgnoranceConfig
from mvrec.pipelines.odometry_hmm import OdometryHmmConfig

CONFIGS = (FeatIntConfig, FrontEndConfig, IgnoranceConfig, OdometryHmmConfig)


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_an_empty_object_is_the_default_and_the_default_round_trips(cls):
    assert cls.from_json("{}") == cls()
    assert cls.from_json(cls().to_json()) == cls()


def test_a_partial_file_changes_only_what_it_names():
    # FeatIntConfig.from_json('{"memory": {}}') raised KeyError 'recognition': only a whole
    # to_json was read
    cfg = FeatIntConfig.from_json('{"recognition": {"icp": {"iterations": 7}}, "match_kinds": ["sift"]}')
    assert cfg.recognition.icp.iterations == 7
    assert cfg.match_kinds == ("sift",)
    assert cfg.front_end == FeatIntConfig().front_end and cfg.memory == FeatIntConfig().memory
    assert OdometryHmmConfig.from_json('{"up_hint": [0, 0, 1]}').up_hint == (0.0, 0.0, 1.0)
    assert FrontEndConfig.from_json('{"descriptors": ["sift", "fpfh"]}').descriptors == ("sift", "fpfh")


def test_tuples_of_configs_and_pairs_are_rebuilt():
    cfg = FeatIntConfig(
        regions=(SemanticRegion(name="desk", centre=(1.0, 2.0, 0.7)),), match_k=(("sift", 2), ("shot", 4))
    )
    back = FeatIntConfig.from_json(cfg.to_json())
    assert back == cfg
    assert isinstance(back.regions[0], SemanticRegion) and back.regions[0].centre == (1.0, 2.0, 0.7)


@pytest.mark.parametrize(
    ("cls", "text", "match"),
    [
        (
            FrontEndConfig,
            '{"sift_featurs": 100}',
            r"unknown FrontEndConfig keys \['sift_featurs'\]; known: \[.*'sift_features'",
        ),
        (
            FeatIntConfig,
            '{"recognition": {"icp": {"max_iter": 7}}}',
            r"unknown FeatIntConfig\.recognition\.icp keys \['max_iter'\]",
        ),
        (FeatIntConfig, "[1]", r"FeatIntConfig must be a JSON object of its fields; got list \[1\]"),
        (
            FeatIntConfig,
            '{"memory": 3}',
            r"FeatIntConfig\.memory must be a JSON object of its fields; got int 3",
        ),
        (
            FeatIntConfig,
            '{"regions": [{"name": "desk"}]}',
            r"FeatIntConfig\.regions\[0\] needs the keys \['centre'\] \(they have no default\)",
        ),
        (
            FeatIntConfig,
            '{"regions": [{"name": "desk", "centre": [1, 2]}]}',
            r"FeatIntConfig\.regions\[0\]\.centre must be a list of 3 values \(float, float, float\); got \[1, 2\]",
        ),
        (
            OdometryHmmConfig,
            '{"up_hint": [0, -1, "0"]}',
            r"OdometryHmmConfig\.up_hint\[2\] must be a number; got the text '0': write it without quotes",
        ),
        (
            OdometryHmmConfig,
            '{"k": 4, "k": 6}',
            r"OdometryHmmConfig\.from_json: the JSON object holds the key 'k' twice",
        ),
        (
            OdometryHmmConfig,
            "{'k': 4}",
            r"OdometryHmmConfig\.from_json takes the JSON text of to_json; got invalid JSON",
        ),
        (OdometryHmmConfig, '{"kappa": [1]}', r"OdometryHmmConfig\.from_json: kappa must be a number"),
        (OdometryHmmConfig, '{"decode": "max"}', r"decode must be 'joint' or 'per_object'"),
    ],
)
def test_a_bad_file_is_refused_naming_the_key(cls, text, match):
    with pytest.raises(ConfigError, match=match):
        cls.from_json(text)


def test_up_hint_is_checked_when_the_config_is_made():
    # OdometryHmmConfig(up_hint=(0, 1)) was accepted and failed at the first frame's floor estimate
    for bad, match in (((0, 1), r"shape \(3\)"), ((0, 0, 0), "non-zero"), ((0, float("nan"), 1), "finite")):
        with pytest.raises(ConfigError, match=f"up_hint.*{match}|{match}.*up_hint"):
            OdometryHmmConfig(up_hint=bad)  # type: ignore[arg-type]


def test_altitudes_are_checked_when_the_config_is_made():
    # IgnoranceConfig(altitudes={"cup": (1.0,)}) was accepted and failed unpacking (lo, hi) in a step
    for bad in (
        {"cup": (1.0,)},
        {"cup": (1.4, 0.58)},
        {"cup": (float("nan"), 1.0)},
        {"cup": ("0", 1)},
        {"cup": (True, 1)},
    ):
        with pytest.raises(ConfigError, match=r"IgnoranceConfig\.altitudes\['cup'\] must be \(min, max\)"):
            IgnoranceConfig(altitudes=bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="altitudes must be a mapping"):
        IgnoranceConfig(altitudes=[("cup", (0.5, 1.0))])  # type: ignore[arg-type]
    cfg = IgnoranceConfig(altitudes={"cup": (0, float("inf"))})
    assert cfg.altitudes == {"cup": (0.0, float("inf"))}
    assert IgnoranceConfig.from_json(cfg.to_json()) == cfg
