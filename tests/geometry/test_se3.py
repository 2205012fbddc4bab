import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mvrec.geometry as mg
from mvrec.errors import InputError

vec3 = st.lists(st.floats(-3, 3, allow_nan=False), min_size=3, max_size=3)


@given(vec3, vec3)
@settings(max_examples=60, deadline=None)
def test_invert_and_compose_are_consistent(rv, t):
    T = mg.transform_from_rotvec(rv, t)
    assert np.allclose(mg.compose(T, mg.invert(T)), np.eye(4), atol=1e-9)
    assert np.allclose(mg.invert(mg.invert(T)), T, atol=1e-9)


@given(vec3, vec3)
@settings(max_examples=60, deadline=None)
def test_quaternion_round_trip(rv, t):
    T = mg.transform_from_rotvec(rv, t)
    q = mg.quaternion_from_transform(T)
    assert q[0] >= 0 and np.isclose(np.linalg.norm(q), 1.0)
    assert np.allclose(mg.transform_from_quaternion(q, T[:3, 3]), T, atol=1e-9)


def test_known_values():
    T = mg.transform_from_rotvec([0, 0, np.pi / 2], [1, 2, 3])
    assert np.allclose(mg.transform_points(T, [[1, 0, 0]]), [[1, 3, 3]])
    assert np.allclose(mg.quaternion_from_transform(T), [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    assert np.isclose(mg.rotation_error(np.eye(4), T), np.pi / 2)
    assert np.isclose(mg.translation_error(np.eye(4), T), np.sqrt(14))
    assert np.allclose(mg.rotvec_from_transform(T), [0, 0, np.pi / 2])
    # chains cancel: T_a_c = T_a_b @ T_b_c
    T_b_c = mg.yaw_transform(0.3, [0.5, 0, 0])
    assert np.allclose(mg.compose(T, T_b_c), T @ T_b_c)


def test_transform_points_keeps_nan():
    out = mg.transform_points(mg.yaw_transform(1.0, [1, 0, 0]), [[np.nan, np.nan, np.nan], [0, 0, 0]])
    assert np.all(np.isnan(out[0])) and np.allclose(out[1], [1, 0, 0])


def test_bad_input():
    with pytest.raises(InputError, match=r"T must have shape \(4, 4\); got \(3, 3\)"):
        mg.invert(np.eye(3))
    with pytest.raises(InputError, match="non-zero quaternion"):
        mg.transform_from_quaternion([0, 0, 0, 0])
    with pytest.raises(InputError, match="finite"):
        mg.invert(np.full((4, 4), np.nan))
