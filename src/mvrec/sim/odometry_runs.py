"""Scenarios of the odometry-based viewpoint recognition experiment (odometry HMM paper, §III).

* The **database** (§III-A): twenty floor objects "varying in size and form (monitor, boxes,
  chairs, trashcans, people, ...)": :data:`ODOMETRY_KINDS`, built by :func:`odometry_models`
  from one seed, untextured so that their geometric symmetries are listed (the recogniser
  uses geometry only, VFH).
* **floor_circle** (§III-B): one database object on the floor; the robot partially circles it
  at 0.35 ± 0.1 m/s about 1.5 m away, from a random starting angle, recording one frame every
  :data:`CIRCLE_DT` seconds (30 frames ≈ one full turn at 0.35 m/s), with odometry drift.
  Frames fall between the database's eight views.  :func:`floor_circle_run` builds one run
  with every parameter explicit; :func:`scenario_floor_circle` is the registry entry (the
  object and start come from the seed).
* **floor_multi** (§III-D): five database objects in a 1.8 m square, some closer than 1 m to
  each other; the robot drives a full circle of radius 2.2 m around them, looking inwards.

The camera is mounted as on the paper's Wifibot (height and tilt fixed, §II-B):
:data:`CAMERA_HEIGHT` above the floor, tilted :data:`CAMERA_TILT` down.

References
----------
Odometry HMM paper, ``papers/odometry_viewpoint_recognition_hmm``, §III-A–D; DESIGN §4.3.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from mvrec._checks import check_positive, check_seed
from mvrec.data import ObjectModel
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, yaw_transform
from mvrec.sim.objects import make_object
from mvrec.sim.scene import Placement, World, check_image_size, check_scenario_args, compose_floor, make_floor
from mvrec.sim.sensor import SensorModel
from mvrec.sim.trajectory import Observer, circle, odometry

if TYPE_CHECKING:
    from mvrec.sim.sequence import Scenario

__all__ = [
    "CAMERA_HEIGHT",
    "CAMERA_TILT",
    "CIRCLE_DT",
    "CIRCLE_RADIUS",
    "ODOMETRY_KINDS",
    "ODOMETRY_SIZES",
    "floor_circle_run",
    "odometry_models",
    "scenario_floor_circle",
    "scenario_floor_multi",
]

#: The twenty database objects of §III-A, by kind (repeats are different shapes and sizes).
ODOMETRY_KINDS = (
    "monitor",
    "monitor",
    "box",
    "box",
    "box",
    "chair",
    "chair",
    "bin",
    "bin",
    "person",
    "person",
    "fan",
    "fan",
    "lamp",
    "robot",
    "robot",
    "robot",
    "table",
    "bottle",
    "clock",
)
#: Size ranges (largest side, metres) for objects standing on the floor.
ODOMETRY_SIZES: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "monitor": (0.45, 0.8),
        "box": (0.25, 0.4),
        "chair": (0.8, 1.0),
        "bin": (0.3, 0.6),
        "person": (1.4, 1.8),
        "fan": (0.5, 1.1),
        "lamp": (0.45, 0.7),
        "robot": (0.4, 0.9),
        "table": (0.7, 1.0),
        "bottle": (0.3, 0.4),
        "clock": (0.3, 0.4),
    }
)
#: Camera height above the floor (metres): a small indoor robot with an RGB-D head.
CAMERA_HEIGHT = 0.6
#: Downward tilt of the camera (radians, 12°).
CAMERA_TILT = 0.21
#: Distance of the robot from the object (metres; §III-A/B: "1.5 meters away").
CIRCLE_RADIUS = 1.5
#: Seconds between frames: 30 frames cover one turn of radius 1.5 m at 0.35 m/s.
CIRCLE_DT = 2 * math.pi * CIRCLE_RADIUS / (30 * 0.35)
#: Robot speed (m/s): 0.35 ± 0.1 (§III-B), drawn uniformly.
SPEED_RANGE = (0.25, 0.45)


def odometry_models(seed: int = 0) -> tuple[ObjectModel, ...]:
    """The twenty database objects (§III-A), named ``<kind>_<nn>``, the same for the same seed.

    Untextured (uniform part colours), so each model lists its geometric symmetries.

    Raises
    ------
    InputError
        If ``seed`` is not an integer ≥ 0.
    """
    check_seed(seed)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 40]))
    children = rng.spawn(len(ODOMETRY_KINDS))
    count: dict[str, int] = {}
    out = []
    for i, (kind, child) in enumerate(zip(ODOMETRY_KINDS, children, strict=True)):
        n = count.get(kind, 0)
        count[kind] = n + 1
        lo, hi = ODOMETRY_SIZES[kind]
        size = float(child.uniform(lo, hi))
        variant = n if kind == "robot" else None
        m = make_object(kind, name=f"{kind}_{n:02d}", rng=child, size=size, textured=False, variant=variant)
        out.append(_with_id(m, i + 1))
    return tuple(out)


def _with_id(model: ObjectModel, obj_id: int) -> ObjectModel:
    import dataclasses

    return dataclasses.replace(model, obj_id=obj_id)


def _intrinsics(width: int, height: int) -> CameraIntrinsics:
    f = 525.0 * width / 640.0
    return CameraIntrinsics(fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)


def floor_circle_run(
    model: ObjectModel,
    *,
    n_frames: int,
    start_angle: float,
    speed: float = 0.35,
    object_yaw: float = 0.0,
    radius: float = CIRCLE_RADIUS,
    dt: float = CIRCLE_DT,
    seed: int = 0,
    width: int = 640,
    height: int = 480,
    sensor: SensorModel | None = None,
    trans_noise_per_m: float = 0.02,
    heading_noise_per_m: float = 0.01,
) -> Scenario:
    """One run of §III-B: the robot circles ``model`` (at the origin) from ``start_angle``.

    Parameters
    ----------
    model : ObjectModel
        The object (its frame's origin at the bottom centre, as the simulator's objects).
    n_frames : int
        Frames (the paper: 5–30).
    start_angle : float
        Polar angle of the first robot position around the object (radians, world frame).
    speed : float, default 0.35
        Robot speed (m/s); negative drives clockwise.
    object_yaw : float, default 0
        Yaw of the object in the world (radians).
    radius : float, default 1.5
        Distance of the robot's path from the object (metres).
    dt : float, default :data:`CIRCLE_DT`
        Seconds between frames.
    seed : int, default 0
        Seeds the odometry drift and the sensor noise.
    width, height : int, default 640, 480
        Image size; f = 525 px at 640 px.
    sensor : SensorModel, optional
        Default Kinect-like.
    trans_noise_per_m, heading_noise_per_m : float, default 0.02, 0.01
        Odometry drift (m/√m, rad/√m; :func:`mvrec.sim.trajectory.odometry`).

    Raises
    ------
    InputError
        If ``model`` is not an :class:`~mvrec.data.ObjectModel` with a mesh, ``seed`` is not an
        integer ≥ 0, or another argument is out of range.
    """
    from mvrec.sim.sequence import Scenario

    if not isinstance(model, ObjectModel):
        raise InputError(
            f"model must be a mvrec.data.ObjectModel; got {type(model).__name__} {model!r}", source="model"
        )
    check_seed(seed)
    check_image_size(width, height)
    r = check_positive(radius, "radius")
    if model.mesh is None:
        raise InputError(f"model {model.name!r} has no mesh to render")
    floor = make_floor(8.0, rng=np.random.default_rng(np.random.SeedSequence([int(seed), 41])))
    world = World(
        models=(model, floor),
        placements=(
            Placement(
                instance_id=1, model=model.name, T_world_obj=yaw_transform(float(object_yaw)), support=2
            ),
            Placement(
                instance_id=2, model=floor.name, T_world_obj=np.eye(4), in_database=False, background=True
            ),
        ),
        database=(model.name,),
    )
    traj = circle(
        (0.0, 0.0, 0.0),
        r,
        CAMERA_HEIGHT,
        n_frames=n_frames,
        start_angle=float(start_angle),
        speed=float(speed),
        look="center",
        tilt=CAMERA_TILT,
        dt=dt,
    )
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 42]))
    odo = odometry(
        traj, trans_noise_per_m=trans_noise_per_m, heading_noise_per_m=heading_noise_per_m, rng=rng
    )
    obs = Observer(name="robot1", intrinsics=_intrinsics(width, height), trajectory=traj, T_odom_cam=odo)
    return Scenario(
        name="floor_circle",
        world=world,
        observers=(obs,),
        sensor=SensorModel() if sensor is None else sensor,
        seed=int(seed),
    )


def scenario_floor_circle(
    *, frames: int, seed: int, width: int = 640, height: int = 480, sensor: SensorModel | None = None
) -> Scenario:
    """Registry entry: object ``seed mod 20`` of :func:`odometry_models` (seed 0), random start,
    direction, object yaw and speed in 0.35 ± 0.1 m/s, ``frames`` frames (§III-B)."""
    check_seed(seed)
    models = odometry_models(0)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 43]))
    speed = float(rng.uniform(*SPEED_RANGE)) * (1 if rng.random() < 0.5 else -1)
    return floor_circle_run(
        models[int(seed) % len(models)],
        n_frames=frames,
        start_angle=float(rng.uniform(0, 2 * math.pi)),
        speed=speed,
        object_yaw=float(rng.uniform(0, 2 * math.pi)),
        seed=int(seed),
        width=width,
        height=height,
        sensor=sensor,
    )


#: Objects in floor_multi, and the side of the square they stand in (metres).
MULTI_OBJECTS = 5
MULTI_REGION = 1.8
#: Smallest gap between two objects' footprints in floor_multi (metres): close (centres often
#: less than 1 m apart) but not touching, so a segmenter that joins footprints within 15 cm
#: (a person's legs) still sees them apart.
MULTI_CLEARANCE = 0.25
#: Radius of the robot's circle around the objects in floor_multi (metres).
MULTI_RADIUS = 2.2


def scenario_floor_multi(
    *, frames: int, seed: int, width: int = 640, height: int = 480, sensor: SensorModel | None = None
) -> Scenario:
    """Five database objects in a 1.8 m square (§III-D); the robot circles them once, 2.2 m out.

    Objects are drawn from :func:`odometry_models` (seed 0); their footprints keep
    :data:`MULTI_CLEARANCE` (0.25 m) apart, so some stand closer than 1 m to each other
    without touching.  When five big ones do not fit
    the square grows by 0.4 m (twice at most) and the circle's radius with it (half the
    square's diagonal + 0.6 m).  The robot drives one full counter-clockwise turn in
    ``frames`` frames at 0.35 m/s, the camera panned towards the centre; odometry drifts by
    0.02 m/√m and 0.01 rad/√m.
    """
    from mvrec.sim.sequence import Scenario

    check_scenario_args(frames, seed, width, height)
    models = odometry_models(0)
    r_choice, r_layout, r_odo = (
        np.random.default_rng(s) for s in np.random.SeedSequence([int(seed), 44]).spawn(3)
    )
    pick = sorted(int(i) for i in r_choice.choice(len(models), size=MULTI_OBJECTS, replace=False))
    chosen = [models[i] for i in pick]
    floor = make_floor(10.0, rng=r_layout)
    world = None
    for side in (MULTI_REGION, MULTI_REGION + 0.4, MULTI_REGION + 0.8, MULTI_REGION + 1.2):
        h = side / 2
        try:
            world = compose_floor(
                chosen,
                n_objects=MULTI_OBJECTS,
                rng=r_layout,
                floor=floor,
                region=(-h, -h, h, h),
                margin=MULTI_CLEARANCE,
            )
            break
        except InputError:
            continue  # big objects (people, tables) that do not fit: a slightly larger square
    if world is None:
        raise InputError(
            f"the {MULTI_OBJECTS} objects drawn for seed {seed} do not fit on the floor; try another seed"
        )
    radius = max(MULTI_RADIUS, h * math.sqrt(2) + 0.6)
    step = 2 * math.pi / frames
    dt = radius * step / 0.35
    traj = circle(
        (0.0, 0.0, 0.0),
        radius,
        CAMERA_HEIGHT,
        n_frames=frames,
        start_angle=float(r_odo.uniform(0, 2 * math.pi)),
        angular_step=step,
        look="center",
        tilt=CAMERA_TILT,
        dt=dt,
    )
    odo = odometry(traj, trans_noise_per_m=0.02, heading_noise_per_m=0.01, rng=r_odo)
    obs = Observer(name="robot1", intrinsics=_intrinsics(width, height), trajectory=traj, T_odom_cam=odo)
    return Scenario(
        name="floor_multi",
        world=world,
        observers=(obs,),
        sensor=SensorModel() if sensor is None else sensor,
        seed=int(seed),
    )
