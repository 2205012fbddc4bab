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


def _scaled(s: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] *= s
    return T


@pytest.mark.parametrize(
    ("T", "match"),
    [
        (_scaled(1000.0), "orthonormal"),  # a pose in millimetres-per-metre scale
        (np.diag([1.0, 1.0, -1.0, 1.0]), r"det = -1"),  # a reflection, not a rotation
        (np.vstack([np.eye(4)[:3], [1.0, 0.0, 0.0, 1.0]]), r"last row \[0, 0, 0, 1\]"),
    ],
)
def test_pose_functions_refuse_non_rigid_matrices(T, match):
    # Each of these used to answer: invert() of a ×1000 matrix returned it unchanged (Rᵀ, not
    # R⁻¹), rotation_error() called it 0 rad, quaternion_from_transform() the identity.
    for f in (
        mg.invert,
        mg.rotvec_from_transform,
        mg.quaternion_from_transform,
        lambda T: mg.compose(np.eye(4), T),
        lambda T: mg.rotation_error(np.eye(4), T),
        lambda T: mg.transform_points(T, [[0.0, 0.0, 1.0]]),
    ):
        with pytest.raises(InputError, match=match):
            f(T)


def test_transform_from_rotation_translation_refuses_non_rotations():
    with pytest.raises(InputError, match=r"R must be a rotation: .* det = 8"):
        mg.transform_from_rotation_translation(2 * np.eye(3), [0, 0, 0])
    with pytest.raises(InputError, match=r"R must be a rotation: .* det = -1"):
        mg.transform_from_rotation_translation(np.diag([1.0, 1.0, -1.0]), [0, 0, 0])
    # a rotation read from a file with 9 printed digits is still one
    R = np.round(mg.yaw_transform(0.3)[:3, :3], 9)
    assert np.allclose(mg.transform_from_rotation_translation(R, [1, 2, 3])[:3, :3], R)


def test_transform_points_refuses_a_nan_pose():
    # NaN *points* stay NaN; a NaN pose turned every point into NaN without a word
    with pytest.raises(InputError, match="T_to_from must be finite"):
        mg.transform_points(np.full((4, 4), np.nan), [[0.0, 0.0, 0.0]])
    with pytest.raises(InputError, match=r"points_from must have shape \(\.\.\., 3\); got \(\)"):
        mg.transform_points(np.eye(4), 5.0)  # was a raw IndexError


def test_yaw_must_be_a_number():
    with pytest.raises(InputError, match="yaw must be a number; got 'a'"):
        mg.yaw_transform("a")
    with pytest.raises(InputError, match="yaw must be finite"):
        mg.yaw_transform(float("nan"))


@pytest.mark.parametrize("angle", [1e-10, 1e-8, 1e-6, 1e-4])
def test_rotation_error_keeps_its_digits_near_zero_and_pi(angle):
    # arccos((tr − 1) / 2) lost the angle to rounding: 1e-8 rad came out as 0, and 1e-4 rad
    # short of π as π − 1.0000000414e-4 (both ends of the range; refinement and symmetric
    # objects live there).
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    assert mg.rotation_error(np.eye(4), mg.transform_from_rotvec(angle * axis)) == pytest.approx(
        angle, rel=1e-6
    )
    near_pi = mg.transform_from_rotvec((np.pi - angle) * axis)
    assert np.pi - mg.rotation_error(np.eye(4), near_pi) == pytest.approx(angle, rel=1e-6)
    # and it is the same angle as the rotation vector's norm (the log map)
    assert mg.rotation_error(np.eye(4), near_pi) == pytest.approx(
        np.linalg.norm(mg.rotvec_from_transform(near_pi)), abs=1e-15
    )


@given(vec3, vec3)
@settings(max_examples=60, deadline=None)
def test_rotation_error_is_the_relative_rotation_angle(rv_a, rv_b):
    A, B = mg.transform_from_rotvec(rv_a), mg.transform_from_rotvec(rv_b)
    want = np.linalg.norm(mg.rotvec_from_transform(mg.invert(A) @ B))
    assert mg.rotation_error(A, B) == pytest.approx(want, abs=1e-9)
    assert mg.rotation_error(A, B) == mg.rotation_error(B, A)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0.6, -0.8, 0]])
def test_quaternion_of_a_half_turn_does_not_depend_on_rounding(axis):
    # At π, w = cos(π/2) ≈ 6e-17 and "w ≥ 0" no longer picks one of ±q: yaw π and yaw −π
    # (the same matrix to 1e-16, e.g. either side of the ±π wrap) gave (0, 0, 0, 1) and
    # (0, 0, 0, −1).  The tie is now broken by the largest of x, y, z being positive.
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    q_plus = mg.quaternion_from_transform(mg.transform_from_rotvec(np.pi * a))
    q_minus = mg.quaternion_from_transform(mg.transform_from_rotvec(-np.pi * a))
    assert np.allclose(q_plus, q_minus, rtol=0, atol=1e-15)
    assert q_plus[0] >= 0 and q_plus[1:][np.argmax(np.abs(q_plus[1:]))] > 0
    assert np.allclose(np.abs(q_plus[1:]), np.abs(a))
    assert np.allclose(mg.transform_from_quaternion(q_plus), mg.transform_from_rotvec(np.pi * a), atol=1e-12)


def test_quaternion_across_the_yaw_wrap():
    q = [mg.quaternion_from_transform(mg.yaw_transform(y)) for y in (np.pi, -np.pi, 3 * np.pi)]
    assert np.allclose(q[0], q[1], rtol=0, atol=1e-15) and np.allclose(q[0], q[2], rtol=0, atol=1e-15)
    assert np.allclose(q[0], [0, 0, 0, 1])
