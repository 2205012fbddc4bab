"""Observers and their trajectories: camera poses over time, true and from odometry.

Every observer is a pinhole camera mounted on a robot base that moves in the plane (x, y, yaw,
world z up).  The camera sits at a fixed ``height`` above the floor, turned by ``pan`` from the
robot's heading and tilted down by ``tilt`` (:class:`CameraMount`), so the camera frame never
rolls.  Camera frames follow OpenCV (x right, y down, z forward); robot base frames follow ROS
(x forward, y left, z up).

Trajectory builders return the *true* poses (:class:`Trajectory`); :func:`odometry` derives
the poses the robot believes, whose error accumulates along the path like wheel odometry.

Builders written by hand here: they are a few lines of SE(3) algebra each.
"""

from __future__ import annotations

import math
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mvrec._checks import (
    as_rng,
    check_array,
    check_finite,
    check_items,
    check_positive,
    check_transform,
    readonly,
)
from mvrec._typing import FloatArray, Transform
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, invert, yaw_transform

__all__ = [
    "CameraMount",
    "Observer",
    "Trajectory",
    "arc",
    "circle",
    "concatenate",
    "fixed_post",
    "look_at",
    "odometry",
    "straight",
]

#: Default period between frames (s): a 10 Hz keyframe stream.
DEFAULT_DT = 0.1


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> Transform:
    """Pose of an OpenCV camera at ``eye`` looking at ``target``, without roll.

    Parameters
    ----------
    eye : array-like, shape (3,)
        Camera centre in the world frame (metres).
    target : array-like, shape (3,)
        Point the optical axis (+z) goes through (metres).
    up : array-like, shape (3,), default (0, 0, 1)
        World direction that appears upwards in the image; the camera's +y (down) axis points
        away from it as far as possible.

    Returns
    -------
    T_world_cam : ndarray, shape (4, 4)
        Camera axes as columns: x right, y down, z towards the target.

    Raises
    ------
    InputError
        If ``eye`` and ``target`` coincide or the viewing direction is parallel to ``up``.

    Examples
    --------
    >>> T = look_at([2.0, 0.0, 1.0], [0.0, 0.0, 1.0])
    >>> (T[:3, 2].round(6) + 0.0).tolist(), (T[:3, 1].round(6) + 0.0).tolist()  # + 0.0: -0.0 prints as 0.0
    ([-1.0, 0.0, 0.0], [0.0, 0.0, -1.0])
    """
    e = check_array(eye, "eye", shape=(3,), finite=True)
    g = check_array(target, "target", shape=(3,), finite=True)
    u = check_array(up, "up", shape=(3,), finite=True)
    d = g - e
    n = float(np.linalg.norm(d))
    if n < 1e-9:
        raise InputError(f"eye and target must differ; both are {e.tolist()}")
    z = d / n
    x = np.cross(z, u)
    nx = float(np.linalg.norm(x))
    if nx < 1e-9 * max(1.0, float(np.linalg.norm(u))):
        raise InputError(
            f"the viewing direction {z.round(6).tolist()} is parallel to up={u.tolist()}; "
            "pass another up vector"
        )
    x /= nx
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, e
    return T


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraMount:
    """Where the camera sits on the robot base.

    Attributes
    ----------
    height : float
        Height of the optical centre above the floor (metres, > 0).
    tilt : float
        Downward pitch of the optical axis from the horizontal (radians, in (−π/2, π/2));
        positive looks down.
    pan : float, default 0
        Yaw of the optical axis from the robot's heading (radians); +π/2 looks to the left.
    """

    height: float
    tilt: float = 0.0
    pan: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", check_positive(self.height, "height"))
        tilt = check_finite(self.tilt, "tilt")
        if not -math.pi / 2 < tilt < math.pi / 2:
            raise InputError(f"tilt must lie in (−π/2, π/2) radians; got {tilt}")
        object.__setattr__(self, "tilt", tilt)
        object.__setattr__(self, "pan", check_finite(self.pan, "pan"))

    @property
    def T_base_cam(self) -> Transform:
        """(4, 4) camera pose in the robot base frame (x forward, y left, z up)."""
        c, s = math.cos(self.tilt), math.sin(self.tilt)
        # Camera axes in a base frame with pan 0: z forward and down, x to the right, y = z × x.
        R = np.array(
            [
                [0.0, -s, c],
                [-1.0, 0.0, 0.0],
                [0.0, -c, -s],
            ]
        )
        T = yaw_transform(self.pan, (0.0, 0.0, self.height))
        T[:3, :3] = T[:3, :3] @ R
        return T


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Trajectory:
    """True camera poses over time.

    Attributes
    ----------
    times : ndarray, shape (n,)
        Strictly increasing time stamps (s).
    T_world_cam : ndarray, shape (n, 4, 4)
        True camera poses.
    T_base_cam : ndarray, shape (4, 4), default identity
        The camera mount on the robot base; the base pose is ``T_world_cam @ inv(T_base_cam)``
        and :func:`odometry` adds its noise to the base's planar motion.
    """

    times: FloatArray
    T_world_cam: FloatArray
    T_base_cam: Transform = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        t = check_array(self.times, "times", shape=(None,), finite=True)
        if len(t) < 1:
            raise InputError("a trajectory needs at least one pose; got times of length 0")
        if np.any(np.diff(t) <= 0):
            raise InputError("times must be strictly increasing (s)")
        T = check_array(self.T_world_cam, "T_world_cam", shape=(len(t), 4, 4), finite=True)
        for i in range(len(T)):
            check_transform(T[i], f"T_world_cam[{i}]")
        object.__setattr__(self, "times", readonly(t))
        object.__setattr__(self, "T_world_cam", readonly(T))
        object.__setattr__(self, "T_base_cam", readonly(check_transform(self.T_base_cam, "T_base_cam")))

    def __len__(self) -> int:
        return len(self.times)

    @property
    def T_world_base(self) -> FloatArray:
        """(n, 4, 4) robot base poses."""
        return np.asarray(self.T_world_cam @ invert(self.T_base_cam), dtype=np.float64)

    @property
    def positions(self) -> FloatArray:
        """(n, 3) camera centres in the world frame (metres)."""
        return np.asarray(self.T_world_cam[:, :3, 3], dtype=np.float64)

    @property
    def path_length(self) -> float:
        """Distance the robot base travels in the plane (metres)."""
        p = self.T_world_base[:, :2, 3]
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _check_frames(n_frames: int, dt: float) -> tuple[int, float]:
    if isinstance(n_frames, bool) or int(n_frames) != n_frames or n_frames < 1:
        raise InputError(f"n_frames must be an integer ≥ 1; got {n_frames!r}")
    return int(n_frames), check_positive(dt, "dt")


def _from_base(xy: FloatArray, yaw: FloatArray, mount: CameraMount, times: FloatArray) -> Trajectory:
    T_base_cam = mount.T_base_cam
    poses = np.stack(
        [
            yaw_transform(float(a), (float(p[0]), float(p[1]), 0.0)) @ T_base_cam
            for p, a in zip(xy, yaw, strict=True)
        ]
    )
    return Trajectory(times=times, T_world_cam=poses, T_base_cam=T_base_cam)


def _times(n: int, dt: float, t0: float) -> FloatArray:
    return float(t0) + dt * np.arange(n, dtype=np.float64)


def fixed_post(
    position: ArrayLike,
    target: ArrayLike,
    *,
    n_frames: int,
    dt: float = DEFAULT_DT,
    t0: float = 0.0,
) -> Trajectory:
    """A camera standing still at ``position`` looking at ``target``.

    Parameters
    ----------
    position : array-like, shape (3,)
        Camera centre (metres); its z is the mount height (> 0).
    target : array-like, shape (3,)
        Point looked at (metres); must not be straight above or below the camera.
    n_frames : int
        Number of frames (≥ 1).
    dt : float, default 0.1
        Seconds between frames.
    t0 : float, default 0
        Time of the first frame (s).
    """
    n, dt = _check_frames(n_frames, dt)
    p = check_array(position, "position", shape=(3,), finite=True)
    g = check_array(target, "target", shape=(3,), finite=True)
    d = g - p
    horiz = float(np.hypot(d[0], d[1]))
    if horiz < 1e-9:
        raise InputError("target must not be straight above or below the camera position")
    mount = CameraMount(height=float(p[2]), tilt=math.atan2(-d[2], horiz))
    yaw = math.atan2(d[1], d[0])
    return _from_base(np.tile(p[:2], (n, 1)), np.full(n, yaw), mount, _times(n, dt, t0))


def arc(
    center: ArrayLike,
    radius: float,
    height: float,
    *,
    start_angle: float,
    end_angle: float,
    n_frames: int,
    look: str = "center",
    tilt: float | None = None,
    dt: float = DEFAULT_DT,
    t0: float = 0.0,
) -> Trajectory:
    """A robot driving along an arc of a circle, from ``start_angle`` to ``end_angle``.

    The base drives forward along the arc (counter-clockwise if ``end_angle > start_angle``);
    frames are equally spaced in angle, both ends included (one frame: at ``start_angle``).

    Parameters
    ----------
    center : array-like, shape (2,) or (3,)
        Centre of the circle (metres).  With ``look="center"`` its z (default 0) is the height of
        the point the camera looks at.
    radius : float
        Radius of the base's path (metres, > 0).
    height : float
        Camera height above the floor (metres, > 0).
    start_angle, end_angle : float
        Polar angles of the first and last positions about ``center``, from the world x axis
        (radians).
    n_frames : int
        Number of frames (≥ 1).
    look : {"center", "forward"}, default "center"
        "center": the camera is panned ±90° to look at ``center``; "forward": it looks along
        the direction of travel.
    tilt : float, optional
        Downward tilt (radians).  Default: towards ``center`` for ``look="center"``, 0.35 rad
        (20°) for ``look="forward"``.
    dt : float, default 0.1
        Seconds between frames.
    t0 : float, default 0
        Time of the first frame (s).
    """
    n, dt = _check_frames(n_frames, dt)
    c = check_array(center, "center", finite=True)
    if c.shape not in ((2,), (3,)):
        raise InputError(f"center must have shape (2,) or (3,); got {c.shape}")
    cz = float(c[2]) if c.shape == (3,) else 0.0
    r = check_positive(radius, "radius")
    h = check_positive(height, "height")
    a0 = check_finite(start_angle, "start_angle")
    a1 = check_finite(end_angle, "end_angle")
    if look not in ("center", "forward"):
        raise InputError(f"look must be 'center' or 'forward'; got {look!r}")
    direction = 1.0 if a1 >= a0 else -1.0
    if look == "center":
        mount = CameraMount(
            height=h, tilt=math.atan2(h - cz, r) if tilt is None else tilt, pan=direction * math.pi / 2
        )
    else:
        mount = CameraMount(height=h, tilt=0.35 if tilt is None else tilt)
    angles = np.linspace(a0, a1, n) if n > 1 else np.array([a0])
    xy = c[:2] + r * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    yaw = angles + direction * math.pi / 2
    return _from_base(xy, yaw, mount, _times(n, dt, t0))


def circle(
    center: ArrayLike,
    radius: float,
    height: float,
    *,
    n_frames: int,
    start_angle: float = 0.0,
    angular_step: float | None = None,
    speed: float | None = None,
    look: str = "center",
    tilt: float | None = None,
    dt: float = DEFAULT_DT,
    t0: float = 0.0,
) -> Trajectory:
    """A robot circling ``center``, the camera looking at it (or forward).

    Give at most one of ``angular_step`` and ``speed``; with neither, the ``n_frames`` frames
    cover one full turn (step 2π / n_frames, the last frame one step short of the first).

    Parameters
    ----------
    center : array-like, shape (2,) or (3,)
        Centre of the circle (metres); z (default 0) is the height looked at.
    radius : float
        Radius of the base's path (metres, > 0).
    height : float
        Camera height above the floor (metres, > 0).
    n_frames : int
        Number of frames (≥ 1).
    start_angle : float, default 0
        Polar angle of the first position about ``center`` (radians from world x).
    angular_step : float, optional
        Angle travelled between frames (radians; negative drives clockwise).
    speed : float, optional
        Linear speed of the base (m/s; negative drives clockwise); the step is
        ``speed · dt / radius``.
    look, tilt, dt, t0
        As in :func:`arc`.
    """
    n, dt = _check_frames(n_frames, dt)
    r = check_positive(radius, "radius")
    if angular_step is not None and speed is not None:
        raise InputError("give angular_step (rad per frame) or speed (m/s), not both")
    if angular_step is not None:
        step = check_finite(angular_step, "angular_step")
    elif speed is not None:
        step = check_finite(speed, "speed") * dt / r
    else:
        step = 2 * math.pi / n
    if step == 0:
        raise InputError("the angular step must be non-zero; use fixed_post for a still camera")
    a0 = check_finite(start_angle, "start_angle")
    return arc(
        center,
        r,
        height,
        start_angle=a0,
        end_angle=a0 + step * max(n - 1, 1) if n == 1 else a0 + step * (n - 1),
        n_frames=n,
        look=look,
        tilt=tilt,
        dt=dt,
        t0=t0,
    )


def straight(
    start: ArrayLike,
    end: ArrayLike,
    *,
    height: float,
    n_frames: int,
    tilt: float = 0.35,
    pan: float = 0.0,
    dt: float = DEFAULT_DT,
    t0: float = 0.0,
) -> Trajectory:
    """A robot driving a straight line from ``start`` to ``end`` (both ends included).

    Parameters
    ----------
    start, end : array-like, shape (2,)
        Base positions on the floor (metres); they must differ.
    height : float
        Camera height (metres, > 0).
    n_frames : int
        Number of frames (≥ 1).
    tilt : float, default 0.35
        Downward tilt of the camera (radians, 20°).
    pan : float, default 0
        Camera yaw from the heading (radians).
    dt, t0
        As in :func:`arc`.
    """
    n, dt = _check_frames(n_frames, dt)
    a = check_array(start, "start", shape=(2,), finite=True)
    b = check_array(end, "end", shape=(2,), finite=True)
    d = b - a
    if float(np.linalg.norm(d)) < 1e-9:
        raise InputError(f"start and end must differ; both are {a.tolist()}")
    s = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
    xy = a + s[:, None] * d
    mount = CameraMount(height=height, tilt=tilt, pan=pan)
    return _from_base(xy, np.full(n, math.atan2(d[1], d[0])), mount, _times(n, dt, t0))


def concatenate(trajectories: SequenceABC[Trajectory], *, dt: float | None = None) -> Trajectory:
    """Join trajectories of one robot: each part's times are shifted to follow the previous.

    Parameters
    ----------
    trajectories : sequence of Trajectory
        Parts with the same camera mount.  A part whose first pose repeats the previous part's
        last pose (e.g. a straight line followed by an arc that starts where it ended) has that
        duplicate dropped.
    dt : float, optional
        Seconds between the last frame of one part and the first of the next; default the
        first part's frame period (0.1 s if it has one frame).

    Raises
    ------
    InputError
        If ``trajectories`` is not a list or tuple of Trajectory (one Trajectory alone too),
        is empty, or its parts have different camera mounts.
    """
    parts = check_items(trajectories, "trajectories", Trajectory)
    if not parts:
        raise InputError("concatenate needs at least one trajectory; got none")
    mount = parts[0].T_base_cam
    for i, p in enumerate(parts):
        if not np.allclose(p.T_base_cam, mount, atol=1e-9):
            raise InputError(
                f"trajectories[{i}] has another camera mount than trajectories[0]; one robot, one mount"
            )
    if dt is None:
        dt = float(parts[0].times[1] - parts[0].times[0]) if len(parts[0]) > 1 else DEFAULT_DT
    gap = check_positive(dt, "dt")
    times = [parts[0].times]
    poses = [parts[0].T_world_cam]
    for p in parts[1:]:
        t, T = p.times, p.T_world_cam
        if np.allclose(T[0], poses[-1][-1], atol=1e-9):
            t, T = t[1:], T[1:]
            if len(t) == 0:
                continue
        times.append(t - t[0] + times[-1][-1] + gap)
        poses.append(T)
    return Trajectory(times=np.concatenate(times), T_world_cam=np.concatenate(poses), T_base_cam=mount)


def odometry(
    trajectory: Trajectory,
    *,
    trans_noise_per_m: float = 0.02,
    heading_noise_per_m: float = 0.01,
    heading_noise_per_rad: float = 0.0,
    rng: np.random.Generator | int | None = None,
) -> FloatArray:
    """Camera poses as a robot's wheel odometry reports them, drifting from the truth.

    The odometry frame coincides with the world frame at the first pose, so
    ``T_odom_cam[0] == T_world_cam[0]``.  Between consecutive frames, the true base motion
    ``ΔT = inv(T_world_base[i−1]) @ T_world_base[i]`` is perturbed in the base's plane, and the
    noisy increments are chained, so the error accumulates like a random walk: over a path of
    length L the position error grows like ``trans_noise_per_m · √L`` plus the lever arm of the
    accumulated heading error.

    Parameters
    ----------
    trajectory : Trajectory
        True poses.  Its base frames ``T_world_cam @ inv(T_base_cam)`` must be upright (z axis
        = world z): build it with :func:`circle`, :func:`arc`, :func:`straight` or
        :func:`fixed_post`, or give a hand-made one the camera's mount
        (``T_base_cam=CameraMount(...).T_base_cam``).
    trans_noise_per_m : float, default 0.02
        Standard deviation of the position error along x and y of the base, per √metre
        travelled (m/√m): a step of d metres gets N(0, trans_noise_per_m² · d) on each axis.
    heading_noise_per_m : float, default 0.01
        Standard deviation of the heading error per √metre travelled (rad/√m).
    heading_noise_per_rad : float, default 0
        Standard deviation of the heading error per √radian turned (rad/√rad).
    rng : Generator or int, optional
        Randomness (STYLE §8).

    Returns
    -------
    T_odom_cam : ndarray, shape (n, 4, 4)
        With all noises 0 this equals ``trajectory.T_world_cam`` (to rounding).

    Raises
    ------
    InputError
        If a noise is negative or not finite, or a base frame is not upright: wheel noise
        in the plane of a base whose z axis is not world z would roll the camera and move it
        up and down (the default identity ``T_base_cam`` makes the OpenCV camera, z forward,
        its own base).
    """
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"trajectory must be a Trajectory; got {type(trajectory).__name__}")
    sig_t = check_positive(trans_noise_per_m, "trans_noise_per_m", strict=False)
    sig_h = check_positive(heading_noise_per_m, "heading_noise_per_m", strict=False)
    sig_r = check_positive(heading_noise_per_rad, "heading_noise_per_rad", strict=False)
    rng = as_rng(rng)
    T_base_cam = trajectory.T_base_cam
    T_world_base = trajectory.T_world_base
    tilted = np.flatnonzero(np.abs(T_world_base[:, 2, 2] - 1.0) > 1e-6)
    if len(tilted):
        i = int(tilted[0])
        raise InputError(
            f"odometry drifts in the floor plane, so the robot base T_world_cam @ inv(T_base_cam) "
            f"must have its z axis along world z; at pose {i} it is "
            f"{T_world_base[i, :3, 2].round(6).tolist()} ({len(tilted)} of {len(T_world_base)} poses "
            "tilted).  Give the trajectory the camera's mount, "
            "T_base_cam=CameraMount(height=..., tilt=..., pan=...).T_base_cam, or build it with "
            "circle, arc, straight or fixed_post"
        )
    n = len(trajectory)
    # Relative base motions inv(T[i-1]) @ T[i], batched.
    R_prev_T = np.transpose(T_world_base[:-1, :3, :3], (0, 2, 1))
    dT = np.zeros((n - 1, 4, 4))
    dT[:, :3, :3] = R_prev_T @ T_world_base[1:, :3, :3]
    dT[:, :3, 3] = np.einsum("nij,nj->ni", R_prev_T, T_world_base[1:, :3, 3] - T_world_base[:-1, :3, 3])
    dT[:, 3, 3] = 1.0
    dist = np.hypot(dT[:, 0, 3], dT[:, 1, 3])
    turn = np.abs(np.arctan2(dT[:, 1, 0], dT[:, 0, 0]))
    noise = rng.standard_normal((n - 1, 3))
    dx = sig_t * np.sqrt(dist) * noise[:, 0]
    dy = sig_t * np.sqrt(dist) * noise[:, 1]
    dyaw = noise[:, 2] * np.sqrt(sig_h**2 * dist + sig_r**2 * turn)
    out = np.empty_like(trajectory.T_world_cam)
    out[0] = trajectory.T_world_cam[0]
    T_odom_base = T_world_base[0].copy()
    N = np.eye(4)
    for i in range(1, n):
        c, s = math.cos(dyaw[i - 1]), math.sin(dyaw[i - 1])
        N[:2, :2] = ((c, -s), (s, c))
        N[0, 3], N[1, 3] = dx[i - 1], dy[i - 1]
        T_odom_base = T_odom_base @ dT[i - 1] @ N
        out[i] = T_odom_base @ T_base_cam
    return out


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Observer:
    """A named camera on a trajectory, with the poses its odometry reports.

    Attributes
    ----------
    name : str
        Observer name (non-empty), used in frames and files.
    intrinsics : CameraIntrinsics
        Pinhole camera.
    trajectory : Trajectory
        True poses over time.
    T_odom_cam : ndarray, shape (n, 4, 4), optional
        Odometry poses, one per trajectory pose; default: the true poses (perfect odometry).
    """

    name: str
    intrinsics: CameraIntrinsics
    trajectory: Trajectory
    T_odom_cam: FloatArray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or any(c.isspace() for c in self.name):
            raise InputError(f"observer name must be a non-empty string without spaces; got {self.name!r}")
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise InputError(f"intrinsics must be a CameraIntrinsics; got {type(self.intrinsics).__name__}")
        if not isinstance(self.trajectory, Trajectory):
            raise InputError(f"trajectory must be a Trajectory; got {type(self.trajectory).__name__}")
        n = len(self.trajectory)
        if self.T_odom_cam is None:
            odo = self.trajectory.T_world_cam
        else:
            odo = check_array(self.T_odom_cam, "T_odom_cam", shape=(n, 4, 4), finite=True)
            for i in range(n):
                check_transform(odo[i], f"T_odom_cam[{i}]")
        object.__setattr__(self, "T_odom_cam", readonly(np.asarray(odo, dtype=np.float64)))

    def __len__(self) -> int:
        return len(self.trajectory)
