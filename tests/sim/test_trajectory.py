"""Trajectories, camera mounts, odometry and observers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, invert, rotation_error, translation_error
from mvrec.sim.trajectory import (
    CameraMount,
    Observer,
    Trajectory,
    arc,
    circle,
    concatenate,
    fixed_post,
    look_at,
    odometry,
    straight,
)


def _is_rotation(R: np.ndarray) -> bool:
    return bool(np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0))


def _looks_at(T_world_cam: np.ndarray, target: np.ndarray) -> float:
    """Angle (rad) between the camera's +z and the direction to the target."""
    d = target - T_world_cam[:3, 3]
    z = T_world_cam[:3, 2]
    return math.atan2(float(np.linalg.norm(np.cross(z, d))), float(z @ d))


@pytest.mark.parametrize(
    ("eye", "target"),
    [((2.0, 0.5, 1.4), (0.0, 0.0, 0.7)), ((-1.0, -3.0, 0.3), (0.2, 0.1, 0.9)), ((0, 0, 1), (1, 1, 1))],
)
def test_look_at_is_an_opencv_camera_pointing_at_the_target(eye, target) -> None:
    T = look_at(eye, target)
    assert _is_rotation(T[:3, :3])
    assert np.allclose(T[:3, 3], eye)
    assert _looks_at(T, np.asarray(target, float)) < 1e-9
    assert T[2, 1] < 0  # +y (image down) points down in the world
    assert abs(T[2, 0]) < 1e-12  # no roll: x stays horizontal
    # The target projects to the principal point.
    p_cam = invert(T) @ np.append(target, 1.0)
    assert np.allclose(p_cam[:2], 0, atol=1e-9) and p_cam[2] > 0


def test_look_at_rejects_degenerate_input() -> None:
    with pytest.raises(InputError, match="must differ"):
        look_at((1, 1, 1), (1, 1, 1))
    with pytest.raises(InputError, match="parallel to up"):
        look_at((0, 0, 2), (0, 0, 0))


def test_mount_level_camera_looks_forward() -> None:
    T = CameraMount(height=0.5).T_base_cam
    assert np.allclose(T[:3, 2], [1, 0, 0]) and np.allclose(T[:3, 0], [0, -1, 0])
    assert np.allclose(T[:3, 1], [0, 0, -1]) and T[2, 3] == 0.5
    tilted = CameraMount(height=0.5, tilt=0.3).T_base_cam
    assert tilted[2, 2] == pytest.approx(-math.sin(0.3))
    with pytest.raises(InputError, match="tilt"):
        CameraMount(height=1.0, tilt=2.0)


def test_circle_poses_lie_on_the_circle_and_look_at_the_centre() -> None:
    c = np.array([0.3, -0.2, 0.75])
    tr = circle(c, 1.2, 1.3, n_frames=12, start_angle=0.5)
    assert len(tr) == 12 and np.allclose(np.diff(tr.times), 0.1)
    p = tr.positions
    assert np.allclose(np.linalg.norm(p[:, :2] - c[:2], axis=1), 1.2)
    assert np.allclose(p[:, 2], 1.3)
    assert all(_looks_at(T, c) < 1e-9 for T in tr.T_world_cam)
    ang = np.unwrap(np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0]))
    assert np.allclose(np.diff(ang), 2 * math.pi / 12) and ang[0] == pytest.approx(0.5)
    # Base moves forward along the tangent (counter-clockwise), z up.
    base = tr.T_world_base
    assert np.allclose(base[:, :3, 2], [0, 0, 1]) and np.allclose(base[:, 2, 3], 0)
    v = np.diff(base[:, :2, 3], axis=0)
    assert np.all(np.einsum("ij,ij->i", v, base[:-1, :2, 0]) > 0)


def test_circle_speed_and_step() -> None:
    tr = circle((0, 0), 2.0, 1.0, n_frames=5, speed=-0.4, dt=0.5)
    step = np.linalg.norm(np.diff(tr.positions[:, :2], axis=0), axis=1)
    assert np.allclose(step, 2 * 2.0 * math.sin(0.1 / 2))  # chord of 0.1 rad
    assert tr.times[-1] == pytest.approx(2.0)
    with pytest.raises(InputError, match="not both"):
        circle((0, 0), 1.0, 1.0, n_frames=3, speed=0.1, angular_step=0.1)
    with pytest.raises(InputError, match="n_frames"):
        circle((0, 0), 1.0, 1.0, n_frames=0)


def test_arc_straight_fixed_post_and_concatenate() -> None:
    s = straight((-2.0, -1.0), (0.0, -1.0), height=0.6, n_frames=5)
    assert np.allclose(s.positions[[0, -1], :2], [[-2, -1], [0, -1]])
    assert np.allclose(s.T_world_base[:, :3, 0], [1, 0, 0])
    a = arc((0.0, 0.0), 1.0, 0.6, start_angle=-math.pi / 2, end_angle=0.0, n_frames=4, look="forward")
    assert np.allclose(a.T_world_cam[0], s.T_world_cam[-1])  # continues where the line ends
    both = concatenate([s, a])
    assert len(both) == 5 + 3 and np.allclose(np.diff(both.times), 0.1)
    with pytest.raises(InputError, match="mount"):
        concatenate([s, arc((0, 0), 1.0, 0.9, start_angle=0.0, end_angle=1.0, n_frames=3)])
    f = fixed_post((2.0, 1.0, 1.1), (0.0, 0.0, 0.5), n_frames=3, dt=0.2, t0=1.0)
    assert np.allclose(f.times, [1.0, 1.2, 1.4])
    assert all(_looks_at(T, np.array([0.0, 0.0, 0.5])) < 1e-9 for T in f.T_world_cam)


def test_trajectory_validates() -> None:
    with pytest.raises(InputError, match="strictly increasing"):
        Trajectory(times=[0.0, 0.0], T_world_cam=np.stack([np.eye(4)] * 2))
    with pytest.raises(InputError, match="shape"):
        Trajectory(times=[0.0, 1.0], T_world_cam=np.stack([np.eye(4)] * 3))


def test_odometry_zero_noise_is_the_truth() -> None:
    tr = circle((0, 0, 0.7), 1.5, 1.2, n_frames=20)
    odo = odometry(tr, trans_noise_per_m=0.0, heading_noise_per_m=0.0, rng=1)
    assert np.allclose(odo, tr.T_world_cam, atol=1e-12)


def test_odometry_starts_at_the_truth_and_drift_grows_with_distance() -> None:
    tr = straight((0.0, 0.0), (20.0, 0.0), height=0.5, n_frames=101)
    errs = []
    for seed in range(60):
        odo = odometry(tr, trans_noise_per_m=0.02, heading_noise_per_m=0.01, rng=seed)
        assert np.array_equal(odo[0], tr.T_world_cam[0])
        errs.append([translation_error(odo[i], tr.T_world_cam[i]) for i in (10, 50, 100)])
        assert all(_is_rotation(T[:3, :3]) for T in odo)
        # Planar drift: the camera stays at its height, the base never rolls.
        assert np.allclose(odo[:, 2, 3], 0.5)
    e = np.sqrt(np.mean(np.square(errs), axis=0))  # RMS error at 2, 10 and 20 m
    assert e[0] < e[1] < e[2]
    # Translation noise alone: RMS per axis is σ√L (2 axes).
    assert e[0] == pytest.approx(0.02 * math.sqrt(2 * 2), rel=0.5)
    same = odometry(tr, rng=7)
    assert np.array_equal(same, odometry(tr, rng=7))


def test_odometry_heading_noise_per_rad() -> None:
    tr = fixed_post((0, 0, 1.0), (1, 0, 1.0), n_frames=5)
    still = odometry(tr, trans_noise_per_m=0.1, heading_noise_per_m=0.1, heading_noise_per_rad=1.0, rng=0)
    assert np.allclose(still, tr.T_world_cam)  # a robot that does not move does not drift
    spin = circle((0, 0), 0.3, 1.0, n_frames=30)
    odo = odometry(spin, trans_noise_per_m=0.0, heading_noise_per_m=0.0, heading_noise_per_rad=0.05, rng=0)
    assert rotation_error(odo[-1], spin.T_world_cam[-1]) > 0
    with pytest.raises(InputError, match="trans_noise_per_m"):
        odometry(spin, trans_noise_per_m=-1.0, rng=0)


def test_observer_defaults_to_perfect_odometry_and_checks_lengths() -> None:
    tr = circle((0, 0), 1.0, 1.0, n_frames=4)
    K = CameraIntrinsics.default(160, 120)
    ob = Observer(name="robot1", intrinsics=K, trajectory=tr)
    assert np.array_equal(ob.T_odom_cam, tr.T_world_cam) and len(ob) == 4
    with pytest.raises(InputError, match="T_odom_cam"):
        Observer(name="robot1", intrinsics=K, trajectory=tr, T_odom_cam=np.stack([np.eye(4)] * 3))
    with pytest.raises(InputError, match="observer name"):
        Observer(name="", intrinsics=K, trajectory=tr)


def test_odometry_refuses_a_base_that_is_not_upright() -> None:
    # A trajectory of look_at poses with the default (identity) mount: its "base" is the
    # camera itself, whose z axis looks forward, not up.  Planar wheel noise applied there
    # would roll the camera and move it up and down.
    poses = np.stack([look_at([2 * math.cos(a), 2 * math.sin(a), 1.0], [0, 0, 0.5]) for a in (0.0, 0.3, 0.6)])
    tr = Trajectory(times=[0.0, 0.1, 0.2], T_world_cam=poses)
    with pytest.raises(InputError, match=r"T_base_cam.*z axis"):
        odometry(tr, rng=0)
    # With the camera's mount the base is upright and odometry works.
    mount = CameraMount(height=1.0, tilt=math.atan2(0.5, 2.0), pan=0.0).T_base_cam
    upright = Trajectory(times=[0.0, 0.1, 0.2], T_world_cam=poses, T_base_cam=mount)
    odo = odometry(upright, rng=0)
    assert np.allclose(odo[:, 2, 3], 1.0) and np.allclose(odo[:, 2, 0], 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("parts", "match"),
    [
        # each raised AttributeError ('NoneType' / 'int' has no attribute 'T_base_cam') or TypeError
        (None, "trajectories must be a tuple or list of Trajectory; got NoneType"),
        ([1, 2], r"trajectories\[0\] must be a Trajectory; got int"),
        ("line", r"trajectories must be a tuple or list of Trajectory; got 'line'"),
    ],
)
def test_concatenate_names_a_wrong_type(parts, match) -> None:
    with pytest.raises(InputError, match=match):
        concatenate(parts)


def test_concatenate_of_one_trajectory_not_in_a_list() -> None:
    s = straight((0, 0), (1, 0), height=0.7, n_frames=3)
    with pytest.raises(InputError, match="got one Trajectory: put it in a list"):
        concatenate(s)
    with pytest.raises(InputError, match=r"trajectories\[1\] must be a Trajectory; got ndarray"):
        concatenate([s, s.T_world_cam])
    assert np.array_equal(concatenate((s,)).T_world_cam, s.T_world_cam)
