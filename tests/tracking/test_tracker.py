"""Multi-object tracker: new tracks, gating, one-to-one assignment, crossing and close objects."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import ConfigError, InputError
from mvrec.tracking import TrackerConfig, tracker_start, tracker_step, with_payload


@pytest.mark.parametrize(("gap", "distance"), [(0.9, 0.6), (0.4, 0.25)])
def test_two_static_objects_keep_their_ids(rng, gap, distance):
    """Default thresholds for objects 0.9 m apart; close objects (0.4 m) need tighter ones."""
    cfg = TrackerConfig(gate_distance=distance, new_track_distance=distance)
    truth = np.array([[1.0, 0.0, 0.3], [1.0, gap, 0.3]])
    st = tracker_start()
    for k in range(20):
        z = truth + rng.normal(scale=0.03, size=truth.shape)
        order = np.array([1, 0]) if k % 2 else np.array([0, 1])  # measurements come in any order
        st, tid = tracker_step(st, z[order], 0.1 * k, config=cfg)
        # Object i keeps track i + 1 whatever the order (sorted ids could not see a swap).
        assert tid.tolist() == (order + 1).tolist(), k
    assert len(st.tracks) == 2
    for i, tr in enumerate(sorted(st.tracks, key=lambda tr: tr.track_id)):
        assert np.linalg.norm(truth[i] - tr.position) < 0.03


def test_crossing_objects_do_not_swap():
    """Two objects moving towards each other pass 0.3 m apart; assignment keeps identities."""
    cfg = TrackerConfig(process_noise=0.3, gate_distance=0.25, new_track_distance=0.25)
    st = tracker_start()
    for k in range(21):
        a = np.array([-1.0 + 0.1 * k, -0.15, 0.0])
        b = np.array([1.0 - 0.1 * k, 0.15, 0.0])
        st, tid = tracker_step(st, np.stack([a, b]), 0.1 * k, config=cfg)
        assert tid.tolist() == [1, 2]
    assert len(st.tracks) == 2


def test_close_measurement_that_loses_the_assignment_is_dropped():
    st, tid = tracker_step(tracker_start(), [[0.0, 0.0, 0.0]], 0.0)
    # A second cluster 0.1 m away (a split segment): no new track.
    st, tid = tracker_step(st, [[0.02, 0.0, 0.0], [0.12, 0.0, 0.0]], 0.1)
    assert tid.tolist() == [1, -1] and len(st.tracks) == 1
    # 1 m away: a new object.
    st, tid = tracker_step(st, [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], 0.2)
    assert tid.tolist() == [1, 2]


def test_deletion_after_misses_only_when_in_view():
    cfg = TrackerConfig(max_misses=3)
    st, _ = tracker_step(tracker_start(), [[0.0, 0.0, 0.0]], 0.0, config=cfg)
    for k in range(1, 10):
        st, _ = tracker_step(st, np.zeros((0, 3)), 0.1 * k, config=cfg, in_view=[False])
    assert len(st.tracks) == 1
    for k in range(10, 13):
        st, _ = tracker_step(st, np.zeros((0, 3)), 0.1 * k, config=cfg)
    assert st.tracks == () and st.deleted == (1,)


def test_in_view_takes_flags_not_numbers():
    # 0.5 (a visible fraction, say) became True without a word.
    st, _ = tracker_step(tracker_start(), [[0.0, 0.0, 0.0]], 0.0)
    with pytest.raises(InputError, match=r"in_view must be one True/False per track .* \[0\.5\]"):
        tracker_step(st, np.zeros((0, 3)), 0.1, in_view=[0.5])
    kept, _ = tracker_step(st, np.zeros((0, 3)), 0.1, in_view=[0])
    assert kept.tracks[0].misses == 0  # 0 is out of view: no miss counted


def test_payload_and_bad_input():
    st, _ = tracker_step(tracker_start(), [[0.0, 0.0, 0.0]], 0.0)
    st = with_payload(st, 1, "hmm")
    st, _ = tracker_step(st, [[0.01, 0.0, 0.0]], 0.1)
    assert st.tracks[0].payload == "hmm"
    with pytest.raises(InputError, match="must not go backwards"):
        tracker_step(st, [[0.0, 0.0, 0.0]], 0.0)
    with pytest.raises(InputError, match=r"shape \(m, 3\)"):
        tracker_step(st, [[0.0, 0.0]], 1.0)
    with pytest.raises(InputError, match="max_misses"):
        TrackerConfig(max_misses=0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        # None and NaN raised raw TypeError / ValueError from int()
        ({"max_misses": None}, r"TrackerConfig\.max_misses must be an integer ≥ 1; got None"),
        ({"max_misses": float("nan")}, r"TrackerConfig\.max_misses must be an integer ≥ 1; got nan"),
        ({"max_misses": 2.5}, r"TrackerConfig\.max_misses must be an integer ≥ 1; got 2\.5"),
        ({"gate_distance": -1.0}, r"TrackerConfig\.gate_distance must be > 0; got -1\.0"),
    ],
)
def test_config_errors_are_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        TrackerConfig(**kwargs)


def test_config_whole_numbers_become_ints():
    assert TrackerConfig(max_misses=3.0).max_misses == 3
    assert type(TrackerConfig(max_misses=3.0).max_misses) is int


def test_step_checks_config_and_empty_measurement_shapes():
    with pytest.raises(ConfigError, match="config must be a TrackerConfig; got dict"):
        tracker_step(
            tracker_start(), [[0.0, 0.0, 0.0]], 0.0, config={"gate_distance": 1.0}
        )  # was AttributeError
    with pytest.raises(InputError, match=r"measurements must have shape \(m, 3\); got \(0, 2\)"):
        tracker_step(tracker_start(), np.zeros((0, 2)), 0.0)  # 2-D centroids, none this frame
    # an empty list and an empty (0, 3) array are no measurements
    for empty in ([], np.zeros((0, 3))):
        st, tid = tracker_step(tracker_start(), empty, 0.0)
        assert st.tracks == () and tid.shape == (0,)


def test_single_frame_and_repeated_time():
    st, tid = tracker_step(tracker_start(), [[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]], 5.0)
    assert tid.tolist() == [1, 2] and st.t == 5.0
    # dt = 0 (two sensors in one instant): no process noise is added, the update still happens
    st2, tid2 = tracker_step(st, [[1.05, 0.0, 0.0]], 5.0)
    assert tid2.tolist() == [1]
    P0, P1 = st.tracks[0].kalman.P, st2.tracks[0].kalman.P
    assert np.all(np.diag(P1) < np.diag(P0)) and st2.tracks[0].hits == 2
    assert np.array_equal(st2.tracks[1].kalman.P, st.tracks[1].kalman.P)  # unmeasured, not grown
