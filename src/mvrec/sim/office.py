"""Office scenes of the ignorance / Dempster–Shafer experiment (ignorance paper, §5).

The paper's test material, rebuilt in the simulator:

* **Database** (§5): nine known classes — chair, clock, cup, lamp, laptop, monitor, mouse,
  pencil case, table — :data:`OFFICE_CLASSES`, built once by :func:`office_models` (named by
  their class).  Five are *complex* (several parts, :data:`COMPLEX_CLASSES`); the parts the
  recogniser reasons about are :data:`OFFICE_PARTS`, each a group of the simulator's labelled
  mesh parts (:data:`PART_GROUPS`): the mouse's wheel and the clock's face and stand are too
  small to be segments of their own and belong to the single part "body", as the paper treats
  those classes as one-part objects.
* **office_easy** (§5, "test set (2)", 14 scenes): a tidy office — a desk (the known table) with
  three to five known desk objects and at most one unknown object on it, a known chair beside
  it, seen from 1.3–2.6 m (several distances); occlusions happen (objects behind one another
  on the desk, the chair in front of the desk) but the scene is tidy.
* **office_hard** (§5, "test set (3)", 12 scenes): numerous, prevailing unknown objects — four
  to seven on the desk, among them objects that resemble known parts (a mug like the cup, flat
  boxes like the pencil case or the laptop's base, a bowl like the lamp's shade), and two to
  four big ones on the floor between the camera and the desk (bins, fans, robots,
  boxes) that occlude it heavily; the camera is close (1.0–1.6 m) and aims off the desk's
  centre, so objects are cut by the image border.  One scene in four is "completely unrelated
  to the office": no desk, unknown objects on the floor with at most one known chair.
* **Training scenes** (§5, "training set (1)", 18 scenes): known objects fully visible from a
  short distance (0.9–1.3 m), with no unknown objects: :func:`office_training_scenarios`.  Their
  ground-truth part masks (``FrameGroundTruth.part_mask``) label the segments from which the
  model part histograms are learned.  Optionally (``lookalikes``, not in the paper) unknown desk
  objects stand behind the known ones, never hiding them, as negatives of the thresholds.

Every scene has a wall behind the desk (background, not in the ground truth): an office has
walls, and without one the space behind the desk would have no depth data, so a missing part's
place could never be seen to be empty (eq. 17).  The camera looks at the desk's long side.

Every scene is a :class:`~mvrec.sim.sequence.Scenario` of one observer ("robot1"): with
``frames = 1`` one view; with more, the camera drives along an arc around the desk (a quarter of
a turn over five views, :data:`MULTIVIEW_SPAN`), keeping its height and aim, so that parts hidden
in the first view come into sight.  The ground-truth semantic relations (above, below, beside)
are ``scenario.world.relations`` (:func:`mvrec.sim.scene.support_relations`): desk objects are
``above`` the table (and the table ``below`` them), objects on the same support closer than
10 cm are ``beside`` each other; :func:`relations_by_name` lists them by model name.

The registry builders :func:`scenario_office_easy` and :func:`scenario_office_hard` have the
signature of :data:`mvrec.sim.sequence.SCENARIOS`; the seed picks the scene.  The benchmark's
sets are :func:`office_set` ("easy": 14 scenes, "hard": 12).

References
----------
Ignorance paper (``papers/ignorance_dempster_shafer_scene_understanding``) §5, Fig. 3–5;
DESIGN §4.4.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from collections.abc import Sequence as SequenceABC
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from mvrec._checks import check_seed
from mvrec.data import ObjectModel
from mvrec.errors import InputError
from mvrec.geometry import (
    CameraIntrinsics,
    TriangleMesh,
    invert,
    project_points,
    transform_points,
    yaw_transform,
)
from mvrec.sim.objects import make_object
from mvrec.sim.scene import (
    Placement,
    SupportSurface,
    World,
    check_scenario_args,
    compose_tabletop,
    footprint,
    footprint_distance,
    make_floor,
    support_relations,
)
from mvrec.sim.scene import _sample_pose as _pose_on_surface
from mvrec.sim.sensor import SensorModel
from mvrec.sim.trajectory import Observer, Trajectory, look_at, odometry

if TYPE_CHECKING:
    from mvrec.sim.sequence import Scenario

__all__ = [
    "COMPLEX_CLASSES",
    "DESK_CLASSES",
    "EASY_SCENES",
    "HARD_SCENES",
    "MULTIVIEW_SPAN",
    "OFFICE_CLASSES",
    "OFFICE_PARTS",
    "OFFICE_SIZES",
    "PART_GROUPS",
    "TRAINING_LOOKALIKES",
    "TRAINING_SCENES",
    "UNKNOWN_KINDS_DESK",
    "UNKNOWN_KINDS_FLOOR",
    "UNKNOWN_KINDS_UNRELATED",
    "office_models",
    "office_scene",
    "office_set",
    "office_training_scenarios",
    "relations_by_name",
    "scenario_office_easy",
    "scenario_office_hard",
]

#: The nine known classes of §5 (model names are the class names).
OFFICE_CLASSES = ("chair", "clock", "cup", "lamp", "laptop", "monitor", "mouse", "pencil_case", "table")
#: The five classes "composed of more than one part" (§5).
COMPLEX_CLASSES = ("chair", "lamp", "laptop", "monitor", "table")
#: Known classes that stand on the desk.
DESK_CLASSES = ("clock", "cup", "lamp", "laptop", "monitor", "mouse", "pencil_case")

#: Recogniser part → simulator mesh parts (:data:`mvrec.sim.objects.OBJECT_KINDS` part names).
PART_GROUPS: Mapping[str, Mapping[str, tuple[str, ...]]] = MappingProxyType(
    {
        "chair": MappingProxyType({"seat": ("seat",), "back": ("back",), "legs": ("legs",)}),
        "clock": MappingProxyType({"body": ("body", "face", "stand")}),
        "cup": MappingProxyType({"body": ("body",)}),
        "lamp": MappingProxyType({"base": ("base",), "arm": ("arm",), "shade": ("shade",)}),
        "laptop": MappingProxyType({"base": ("base",), "lid": ("lid",)}),
        "monitor": MappingProxyType({"screen": ("screen",), "stand": ("stand", "base")}),
        "mouse": MappingProxyType({"body": ("body", "wheel")}),
        "pencil_case": MappingProxyType({"body": ("body",)}),
        "table": MappingProxyType({"top": ("top",), "legs": ("legs",)}),
    }
)
#: The parts the recogniser reasons about, per class (keys of :data:`PART_GROUPS`).
OFFICE_PARTS: Mapping[str, tuple[str, ...]] = MappingProxyType({k: tuple(v) for k, v in PART_GROUPS.items()})

#: Size ranges (largest side, metres) of the office objects: desk-sized, narrower than the library's.
OFFICE_SIZES: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "chair": (0.85, 1.0),
        "clock": (0.2, 0.28),
        "cup": (0.09, 0.12),
        "lamp": (0.4, 0.55),
        "laptop": (0.32, 0.4),
        "monitor": (0.45, 0.6),
        "mouse": (0.1, 0.12),
        "pencil_case": (0.18, 0.25),
        "table": (1.3, 1.6),
        # unknown objects
        "box": (0.08, 0.3),
        "can": (0.08, 0.16),
        "bottle": (0.18, 0.32),
        "mug": (0.08, 0.12),
        "bowl": (0.14, 0.24),
        "bin": (0.35, 0.55),
        "fan": (0.5, 1.0),
        "robot": (0.5, 0.9),
        "person": (1.5, 1.85),
    }
)
#: Unknown kinds on the desk; mug, box and bowl resemble the cup, the pencil case / laptop base
#: and the lamp's shade.
UNKNOWN_KINDS_DESK = ("box", "can", "bottle", "mug", "bowl", "box", "mug")
#: Unknown kinds on the floor in front of the desk (big occluders in the hard set).
UNKNOWN_KINDS_FLOOR = ("bin", "fan", "robot", "box")
#: Unknown kinds of the scenes unrelated to the office (people too).
UNKNOWN_KINDS_UNRELATED = ("bin", "fan", "robot", "person", "box")

#: Scenes per set (§5: 14 easy, 12 hard) and training scenes (§5: 18).
EASY_SCENES = 14
HARD_SCENES = 12
TRAINING_SCENES = 18
#: Unknown desk objects tried in each training scene by ``mvrec bench ignorance`` (the
#: ``lookalikes`` of :func:`office_training_scenarios`; not in the paper, whose training scenes
#: hold none).  0, as the paper: 3 was no worse on held-out seeds 1 and 2 but raised the full
#: system's E1 on held-out seed 4 (``docs/decisions/ignorance.md``, 2026-12-25).
TRAINING_LOOKALIKES = 0
#: Angle the camera covers around the desk over five views (radians, a quarter turn).
MULTIVIEW_SPAN = math.pi / 2


def _rng(*key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(k) for k in key]))


def _named(kind: str, name: str, rng: np.random.Generator) -> ObjectModel:
    lo, hi = OFFICE_SIZES[kind]
    return make_object(kind, name=name, rng=rng, size=float(rng.uniform(lo, hi)))


def office_models(seed: int = 0) -> tuple[ObjectModel, ...]:
    """The nine database models of §5, named by their class, the same for the same seed.

    Parameters
    ----------
    seed : int, default 0
        Seed of their shapes and textures.  Training and test scenes must use the same models.

    Returns
    -------
    tuple of ObjectModel
        In the order of :data:`OFFICE_CLASSES`, ``obj_id`` 1..9.
    """
    check_seed(seed)
    children = _rng(seed, 50).spawn(len(OFFICE_CLASSES))
    out = []
    for i, (kind, child) in enumerate(zip(OFFICE_CLASSES, children, strict=True)):
        out.append(dataclasses.replace(_named(kind, kind, child), obj_id=i + 1))
    return tuple(out)


def relations_by_name(world: World, t: float = 0.0) -> tuple[tuple[str, str, str], ...]:
    """Ground-truth relations at time ``t`` as ``(model_a, relation, model_b)``, sorted.

    Unknown objects appear under their model names (``unknown_<kind>_<n>``).

    Raises
    ------
    InputError
        If ``world`` is not a World (a Scenario's is its ``.world``), or ``t`` is not finite.
    """
    if not isinstance(world, World):
        hint = ": pass its .world" if hasattr(world, "world") and isinstance(world.world, World) else ""
        raise InputError(f"world must be a World; got {type(world).__name__}{hint}", source="world")
    by_id = {p.instance_id: p.model for p in world.placements_at(t)}
    return tuple(sorted((by_id[r.a], r.relation, by_id[r.b]) for r in world.relations_at(t)))


def _check_database(models: SequenceABC[ObjectModel] | None) -> list[ObjectModel]:
    """``models`` (default :func:`office_models` ``(0)``) as a list holding the nine classes."""
    if models is None:
        return list(office_models(0))
    if isinstance(models, ObjectModel | str) or not isinstance(models, Iterable):
        got = "one ObjectModel: put it in a list" if isinstance(models, ObjectModel) else repr(models)
        raise InputError(f"models must be a sequence of ObjectModel; got {got}", source="models")
    db = list(models)
    for i, m in enumerate(db):
        if not isinstance(m, ObjectModel):
            raise InputError(f"models[{i}] must be an ObjectModel; got {type(m).__name__}", source="models")
    missing = sorted(set(OFFICE_CLASSES) - {m.name for m in db})
    if missing:
        raise InputError(
            f"models must contain the nine office classes; missing {missing} (office_models() has them all)",
            source="models",
        )
    return db


def _check_n_scenes(n_scenes: int, top: int | None = None) -> int:
    span = f"in 1..{top}" if top is not None else "≥ 1"
    if (
        isinstance(n_scenes, bool)
        or not isinstance(n_scenes, int | np.integer)
        or not 1 <= n_scenes <= (n_scenes if top is None else top)
    ):
        raise InputError(f"n_scenes must be an integer {span}; got {n_scenes!r}", source="n_scenes")
    return int(n_scenes)


def _intrinsics(width: int, height: int) -> CameraIntrinsics:
    f = 525.0 * width / 640.0
    return CameraIntrinsics(fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)


def _place_on_floor(
    models: SequenceABC[ObjectModel],
    *,
    centres: SequenceABC[tuple[float, float]],
    spread: float,
    obstacles: list[np.ndarray],
    floor_id: int,
    first_id: int,
    database: SequenceABC[str],
    rng: np.random.Generator,
    yaw_towards: tuple[float, float] | None = None,
    margin: float = 0.03,
    max_tries: int = 200,
) -> list[Placement]:
    """Place each model on the floor near its centre (± ``spread`` m), clear of ``obstacles``.

    Objects that do not fit after ``max_tries`` are left out (the scene has one object fewer).
    """
    out: list[Placement] = []
    for m, c in zip(models, centres, strict=True):
        mesh = m.mesh
        if mesh is None:
            continue
        z0 = -float(mesh.vertices[:, 2].min())
        for _ in range(max_tries):
            x = c[0] + float(rng.uniform(-spread, spread))
            y = c[1] + float(rng.uniform(-spread, spread))
            if yaw_towards is not None:
                yaw = math.atan2(yaw_towards[1] - y, yaw_towards[0] - x) + float(rng.normal(0.0, 0.3))
            else:
                yaw = float(rng.uniform(0.0, 2 * math.pi))
            T = yaw_transform(yaw, (x, y, z0))
            fp = footprint(mesh, T)
            if all(footprint_distance(fp, o) >= margin for o in obstacles):
                obstacles.append(fp)
                out.append(
                    Placement(
                        instance_id=first_id + len(out),
                        model=m.name,
                        T_world_obj=T,
                        in_database=m.name in database,
                        support=floor_id,
                    )
                )
                break
    return out


def _odometry_of_camera_path(
    traj: Trajectory, *, trans_noise_per_m: float, heading_noise_per_m: float, rng: np.random.Generator
) -> np.ndarray:
    """Odometry of a camera whose tilt changes from frame to frame (:func:`_camera_path`).

    No fixed mount fits such a path, so each frame gets the upright base under its camera
    (floor point below the optical centre, yaw of the optical axis); the planar drift of
    :func:`mvrec.sim.trajectory.odometry` is added to those bases and each frame's own
    base-to-camera transform is put back, so the believed camera keeps its height and tilt
    and never rolls.
    """
    T = traj.T_world_cam
    bases = np.stack(
        [yaw_transform(math.atan2(p[1, 2], p[0, 2]), (float(p[0, 3]), float(p[1, 3]), 0.0)) for p in T]
    )
    odo_base = odometry(
        Trajectory(times=traj.times, T_world_cam=bases),
        trans_noise_per_m=trans_noise_per_m,
        heading_noise_per_m=heading_noise_per_m,
        rng=rng,
    )
    T_base_cam = np.linalg.inv(bases) @ T
    out = odo_base @ T_base_cam
    out[0] = T[0]  # the odometry frame is the world frame at the first pose, exactly
    return np.asarray(out, dtype=np.float64)


def _camera_path(
    target: np.ndarray,
    *,
    azimuth: float,
    distance: float,
    height: float,
    frames: int,
    span: float,
    aim_offset: np.ndarray,
    dt: float = 1.0,
) -> Trajectory:
    """Camera on an arc of radius ``distance`` about ``target``, looking at ``target + offset``."""
    if frames == 1:
        angles = np.array([azimuth])
    else:
        angles = azimuth + np.linspace(0.0, span * (frames - 1) / 4, frames)
    poses = []
    for a in angles:
        eye = np.array(
            [target[0] + distance * math.cos(a), target[1] + distance * math.sin(a), height], dtype=np.float64
        )
        # The aim offset is lateral in the camera's frame of the first view, so the cut stays
        # on the same side while the camera moves.
        poses.append(look_at(eye, target + aim_offset))
    return Trajectory(times=np.arange(frames, dtype=np.float64) * dt, T_world_cam=np.stack(poses))


def _with_wall(
    world: World, *, facing: float, distance: float, centre: np.ndarray, rng: np.random.Generator
) -> World:
    """The world with a wall (background, 12 m × 12 m) ``distance`` behind ``centre``, facing ``facing``.

    ``facing`` is the polar angle (radians, world x–y plane) of the wall's normal: the camera's
    side.  An office has walls; without one, the space behind the desk has no depth data and
    the free-space test of eq. 17 could never see a missing part's place to be empty.
    """
    wall = make_floor(12.0, rng=rng, name="wall")
    T = np.eye(4)
    T[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # R_x(−90°): +z → +y
    T[2, 3] = 6.0  # lower edge on the floor
    n = np.array([math.cos(facing), math.sin(facing)])
    Y = yaw_transform(facing - math.pi / 2, (*(centre[:2] - distance * n), 0.0))
    wid = max(p.instance_id for p in world.placements) + 1
    place = Placement(instance_id=wid, model=wall.name, T_world_obj=Y @ T, in_database=False, background=True)
    return dataclasses.replace(world, models=(*world.models, wall), placements=(*world.placements, place))


def _unknowns(kinds: SequenceABC[str], rng: np.random.Generator, prefix: str) -> list[ObjectModel]:
    count: dict[str, int] = {}
    out = []
    for k in kinds:
        n = count.get(k, 0)
        count[k] = n + 1
        out.append(_named(k, f"{prefix}{k}_{n}", rng))
    return out


def _office_world(
    models: SequenceABC[ObjectModel],
    *,
    hard: bool,
    rng: np.random.Generator,
) -> tuple[World, np.ndarray, float, float]:
    """An office world: desk objects, the chair, unknown objects.

    Returns (world, centre of the desk top, camera azimuth, half-width of the desk).
    """
    by_name = {m.name: m for m in models}
    table = by_name["table"]
    desk_known = [by_name[c] for c in DESK_CLASSES]
    if hard:
        n_known = int(rng.integers(2, 5))
        n_unknown = int(rng.integers(4, 8))
    else:
        n_known = int(rng.integers(3, 6))
        n_unknown = int(rng.integers(0, 2))
    pick = rng.choice(len(desk_known), size=n_known, replace=False)
    chosen = [desk_known[int(i)] for i in sorted(pick)]
    u_kinds = [UNKNOWN_KINDS_DESK[int(i)] for i in rng.integers(0, len(UNKNOWN_KINDS_DESK), n_unknown)]
    distractors = _unknowns(u_kinds, rng, "unknown_desk_")
    world = None
    for n_try in range(6):
        try:
            world = compose_tabletop(
                chosen,
                n_objects=len(chosen),
                distractors=distractors[: max(0, len(distractors) - n_try)],
                rng=rng,
                table=table,
                table_in_database=True,
                margin=0.03,
            )
            break
        except InputError:
            continue  # too many for this desk: one unknown fewer
    if world is None:
        raise InputError("the desk objects do not fit on the table for this seed; try another seed")
    top = world.surface(1)
    centre = np.array([*top.polygon.mean(axis=0), top.height])
    floor_id = max(p.instance_id for p in world.placements)
    # The camera looks at the desk's long side (+y, the table is longest along x).
    azimuth = math.pi / 2 + float(rng.uniform(-math.pi / 3, math.pi / 3))
    extent = top.polygon.max(axis=0) - top.polygon.min(axis=0)
    obstacles = [footprint(table.mesh, world.placements[0].T_world_obj)] if table.mesh is not None else []
    floor_models: list[ObjectModel] = []
    centres: list[tuple[float, float]] = []
    # The chair: pushed to the desk on the camera's side, somewhere along it.
    along = float(rng.uniform(-1.0, 1.0)) * max(extent[0] / 2 - 0.3, 0.0)
    floor_models.append(by_name["chair"])
    centres.append((centre[0] + along, centre[1] + extent[1] / 2 + 0.35))
    if hard:
        n_floor = int(rng.integers(2, 5))
        f_kinds = [UNKNOWN_KINDS_FLOOR[int(i)] for i in rng.integers(0, len(UNKNOWN_KINDS_FLOOR), n_floor)]
        for m in _unknowns(f_kinds, rng, "unknown_floor_"):
            floor_models.append(m)
            # Between the camera and the desk, 0.2–0.5 m in front of its edge, spread sideways.
            d = extent[1] / 2 + float(rng.uniform(0.2, 0.5))
            a = azimuth + float(rng.normal(0.0, 0.35))
            centres.append((centre[0] + d * math.cos(a), centre[1] + d * math.sin(a)))
    placed = _place_on_floor(
        floor_models,
        centres=centres,
        spread=0.15,
        obstacles=obstacles,
        floor_id=floor_id,
        first_id=floor_id + 1,
        database=world.database,
        rng=rng,
        yaw_towards=(float(centre[0]), float(centre[1])),
    )
    all_models = list(world.models) + [
        m for m in floor_models if m.name not in {x.name for x in world.models}
    ]
    placements = [*world.placements, *placed]
    database = tuple(dict.fromkeys([*world.database, *(m.name for m in models)]))
    for m in models:
        if m.name not in {x.name for x in all_models}:
            all_models.append(m)
    placements = [dataclasses.replace(p, in_database=p.model in database) for p in placements]
    out: World = World(
        models=tuple(all_models),
        placements=tuple(placements),
        relations=support_relations(placements, {m.name: m for m in all_models}),
        surfaces=world.surfaces,
        database=database,
        margin=world.margin,
    )
    out = _with_wall(
        out, facing=math.pi / 2, distance=extent[1] / 2 + float(rng.uniform(0.3, 1.0)), centre=centre, rng=rng
    )
    return out, centre, azimuth, float(extent[1] / 2)


def _unrelated_world(
    models: SequenceABC[ObjectModel], *, rng: np.random.Generator
) -> tuple[World, np.ndarray, float, float]:
    """A scene "completely unrelated to the office" (§5): unknown objects on the floor, maybe a chair."""
    by_name = {m.name: m for m in models}
    floor_model = make_floor(8.0, rng=rng)
    n = int(rng.integers(4, 7))
    kinds = [UNKNOWN_KINDS_UNRELATED[int(i)] for i in rng.integers(0, len(UNKNOWN_KINDS_UNRELATED), n)]
    kinds += [UNKNOWN_KINDS_DESK[int(i)] for i in rng.integers(0, len(UNKNOWN_KINDS_DESK), 2)]
    objs = _unknowns(kinds, rng, "unknown_floor_")
    if rng.random() < 0.5:
        objs.insert(0, by_name["chair"])
    floor_id = 1
    centres = [(float(rng.uniform(-0.8, 0.8)), float(rng.uniform(-0.8, 0.8))) for _ in objs]
    placed = _place_on_floor(
        objs,
        centres=centres,
        spread=0.3,
        obstacles=[],
        floor_id=floor_id,
        first_id=2,
        database=[m.name for m in models],
        rng=rng,
    )
    T = np.eye(4)
    T[2, 3] = -float(floor_model.mesh.vertices[:, 2].max())  # type: ignore[union-attr]
    fl = Placement(instance_id=1, model=floor_model.name, T_world_obj=T, in_database=False, background=True)
    all_models = [*models, *[m for m in objs if m.name not in by_name], floor_model]
    placements = [fl, *placed]
    world = World(
        models=tuple(all_models),
        placements=tuple(placements),
        relations=support_relations(placements, {m.name: m for m in all_models}),
        surfaces=(
            SupportSurface(
                instance_id=1,
                height=0.0,
                polygon=np.array([[-1.5, -1.5], [1.5, -1.5], [1.5, 1.5], [-1.5, 1.5]]),
            ),
        ),
        database=tuple(m.name for m in models),
    )
    azimuth = float(rng.uniform(0, 2 * math.pi))
    world = _with_wall(
        world, facing=azimuth, distance=float(rng.uniform(1.5, 2.5)), centre=np.zeros(3), rng=rng
    )
    return world, np.array([0.0, 0.0, 0.3]), azimuth, 0.8


def office_scene(
    difficulty: str,
    *,
    frames: int,
    seed: int,
    width: int = 640,
    height: int = 480,
    sensor: SensorModel | None = None,
    models: SequenceABC[ObjectModel] | None = None,
) -> Scenario:
    """One office scene of the easy or hard set (module docstring), seen in ``frames`` views.

    Parameters
    ----------
    difficulty : {"easy", "hard"}
    frames : int
        Views (≥ 1).  One view: a fixed camera; more: the camera drives along an arc about the
        desk, :data:`MULTIVIEW_SPAN` / 4 between views, so that occluded parts appear.
    seed : int
        Seed of the layout, the unknown objects, the camera and the sensor noise.
    width, height : int, default 640, 480
        Image size (pixels); f = 525 px at 640.
    sensor : SensorModel, optional
        Default Kinect-like.
    models : sequence of ObjectModel, optional
        The database (default :func:`office_models` ``(0)``); the same models as the training scenes.

    Returns
    -------
    Scenario
        Named ``office_easy`` or ``office_hard``; ``world.database`` lists the nine classes and
        ``world.relations`` the ground-truth relations.

    Raises
    ------
    InputError
        On an unknown difficulty or bad arguments.
    """
    from mvrec.sim.sequence import Scenario

    if difficulty not in ("easy", "hard"):
        raise InputError(f"difficulty must be 'easy' or 'hard'; got {difficulty!r}", source="difficulty")
    check_scenario_args(frames, seed, width, height)
    db = _check_database(models)
    hard = difficulty == "hard"
    r_world, r_cam, r_odo = _rng(seed, 51 if hard else 52).spawn(3)
    unrelated = hard and int(seed) % 4 == 3
    if unrelated:
        world, target, azimuth, half_width = _unrelated_world(db, rng=r_world)
    else:
        world, target, azimuth, half_width = _office_world(db, hard=hard, rng=r_world)
    if hard:
        distance = half_width + float(r_cam.uniform(0.7, 1.2))
        cam_h = target[2] + float(r_cam.uniform(0.15, 0.45))
        lateral = float(r_cam.choice([-1.0, 1.0])) * float(r_cam.uniform(0.25, 0.45))
    else:
        distance = half_width + float(r_cam.uniform(0.9, 2.0))
        cam_h = target[2] + float(r_cam.uniform(0.4, 0.8))
        lateral = float(r_cam.normal(0.0, 0.05))
    perp = np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])
    traj = _camera_path(
        target,
        azimuth=azimuth,
        distance=distance,
        height=cam_h,
        frames=frames,
        span=MULTIVIEW_SPAN,
        aim_offset=lateral * perp + np.array([0.0, 0.0, -0.1]),
    )
    odo = _odometry_of_camera_path(traj, trans_noise_per_m=0.01, heading_noise_per_m=0.005, rng=r_odo)
    obs = Observer(name="robot1", intrinsics=_intrinsics(width, height), trajectory=traj, T_odom_cam=odo)
    return Scenario(
        name=f"office_{difficulty}",
        world=world,
        observers=(obs,),
        sensor=SensorModel() if sensor is None else sensor,
        seed=int(seed),
    )


def scenario_office_easy(
    *, frames: int, seed: int, width: int = 640, height: int = 480, sensor: SensorModel | None = None
) -> Scenario:
    """Registry entry: one scene of the easy set (:func:`office_scene` ``("easy", ...)``)."""
    return office_scene("easy", frames=frames, seed=seed, width=width, height=height, sensor=sensor)


def scenario_office_hard(
    *, frames: int, seed: int, width: int = 640, height: int = 480, sensor: SensorModel | None = None
) -> Scenario:
    """Registry entry: one scene of the hard set (:func:`office_scene` ``("hard", ...)``)."""
    return office_scene("hard", frames=frames, seed=seed, width=width, height=height, sensor=sensor)


def office_set(
    difficulty: str,
    *,
    seed: int = 0,
    frames: int = 1,
    n_scenes: int | None = None,
    width: int = 640,
    height: int = 480,
    models: SequenceABC[ObjectModel] | None = None,
) -> tuple[Scenario, ...]:
    """The benchmark's set: 14 easy or 12 hard scenes (§5), scene i built from seed ``100·seed + i``.

    Parameters
    ----------
    difficulty : {"easy", "hard"}
    seed : int, default 0
    frames : int, default 1
        Views per scene.
    n_scenes : int, optional
        Fewer scenes (the first ones), for quick runs; default the paper's count.
    width, height, models
        As in :func:`office_scene`.
    """
    check_seed(seed)
    full = EASY_SCENES if difficulty == "easy" else HARD_SCENES
    n = full if n_scenes is None else _check_n_scenes(n_scenes, full)
    return tuple(
        office_scene(
            difficulty, frames=frames, seed=100 * int(seed) + i, width=width, height=height, models=models
        )
        for i in range(n)
    )


def office_training_scenarios(
    *,
    seed: int = 0,
    n_scenes: int = TRAINING_SCENES,
    width: int = 640,
    height: int = 480,
    models: SequenceABC[ObjectModel] | None = None,
    sensor: SensorModel | None = None,
    lookalikes: int = 0,
) -> tuple[Scenario, ...]:
    """Labelled training scenes (§5, "training set"): known objects, fully visible, close up.

    Scene i puts the desk with two or three known desk objects (cycling through all seven) and
    the chair beside it — or, every third scene, the chair alone — in front of a camera 0.9–1.3 m
    away (the table and the chair from 1.6–2.0 m so that they fit in the image), with no unknown
    objects.  Render them with ``scenario.simulate()``; the ground truth's ``part_mask`` and
    ``part_names`` label each pixel's part (group them with :data:`PART_GROUPS`).

    Parameters
    ----------
    seed : int, default 0
    n_scenes : int, default 18
    width, height : int
    models : sequence of ObjectModel, optional
        Default :func:`office_models` ``(0)``.
    sensor : SensorModel, optional
        Default Kinect-like.
    lookalikes : int, default 0
        Unknown desk objects tried on the desk of each scene (not in the paper; 0: none, the
        paper's training set), drawn like the hard scenes' (:data:`UNKNOWN_KINDS_DESK`: mugs,
        boxes, bowls, cans, bottles).  They are not in the database, so their segments are
        negatives of every part's ``corr_min`` (Youden's J in
        :func:`mvrec.perception.part_hypotheses.learn_part_library`).  Each stands on the table
        top wholly inside the image and never in front of a known object other than the table
        (its bounding box projected into the image overlaps no known object's unless it lies
        wholly behind it), so the known objects are seen as without it; one that finds no
        such place in 200 tries is left out.  They come from their own random stream: the
        known objects, the camera and the noise are those of ``lookalikes = 0``.
    """
    from mvrec.sim.sequence import Scenario

    check_scenario_args(1, seed, width, height)
    n_scenes = _check_n_scenes(n_scenes)
    if isinstance(lookalikes, bool) or not isinstance(lookalikes, int | np.integer) or lookalikes < 0:
        raise InputError(
            f"lookalikes must be an integer ≥ 0 (unknown objects per training scene); got {lookalikes!r}",
            source="lookalikes",
        )
    db = _check_database(models)
    by_name = {m.name: m for m in db}
    out = []
    K = _intrinsics(width, height)
    for i in range(int(n_scenes)):
        rng = _rng(seed, 53, i)
        desk = [by_name[DESK_CLASSES[(2 * i + k) % len(DESK_CLASSES)]] for k in range(2 + i % 2)]
        world = compose_tabletop(
            desk, n_objects=len(desk), rng=rng, table=by_name["table"], table_in_database=True, margin=0.05
        )
        top = world.surface(1)
        centre = np.array([*top.polygon.mean(axis=0), top.height])
        floor_id = max(p.instance_id for p in world.placements)
        extent = top.polygon.max(axis=0) - top.polygon.min(axis=0)
        obstacles = [footprint(by_name["table"].mesh, world.placements[0].T_world_obj)]  # type: ignore[arg-type]
        placed = _place_on_floor(
            [by_name["chair"]],
            centres=[(centre[0] + extent[0] / 2 + 0.45, centre[1])],
            spread=0.05,
            obstacles=obstacles,
            floor_id=floor_id,
            first_id=floor_id + 1,
            database=OFFICE_CLASSES,
            rng=rng,
            yaw_towards=(float(centre[0]), float(centre[1])),
        )
        models_all = list(world.models) + [m for m in db if m.name not in {x.name for x in world.models}]
        database = tuple(m.name for m in db)
        placements = [
            dataclasses.replace(p, in_database=p.model in database) for p in (*world.placements, *placed)
        ]
        world = World(
            models=tuple(models_all),
            placements=tuple(placements),
            relations=support_relations(placements, {m.name: m for m in models_all}),
            surfaces=world.surfaces,
            database=database,
        )
        world = _with_wall(world, facing=math.pi / 2, distance=extent[1] / 2 + 0.6, centre=centre, rng=rng)
        azimuth = math.pi / 2 + float(rng.uniform(-0.5, 0.5))
        far = i % 3 == 2
        if far:  # the big objects: table and chair from further away
            d, target = extent[1] / 2 + float(rng.uniform(1.6, 2.0)), centre + np.array([0.4, 0.0, -0.2])
        else:  # desk objects close up
            d, target = extent[1] / 2 + float(rng.uniform(0.5, 0.9)), centre
        eye = target + np.array([d * math.cos(azimuth), d * math.sin(azimuth), float(rng.uniform(0.4, 0.7))])
        traj = Trajectory(times=np.zeros(1), T_world_cam=look_at(eye, target)[None])
        if lookalikes:
            world = _with_lookalikes(world, int(lookalikes), traj.T_world_cam[0], K, _rng(seed, 59, i))
        out.append(
            Scenario(
                name="office_training",
                world=world,
                observers=(Observer(name="robot1", intrinsics=K, trajectory=traj),),
                sensor=SensorModel() if sensor is None else sensor,
                seed=int(seed) * 1000 + i,
            )
        )
    return tuple(out)


def _image_box(
    mesh: TriangleMesh, T_world_obj: np.ndarray, T_cam_world: np.ndarray, K: CameraIntrinsics
) -> tuple[float, float, float, float, float, float] | None:
    """(u_min, v_min, u_max, v_max, z_min, z_max) of the mesh's bounding box seen by the camera;
    None if a corner is behind it."""
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    p = transform_points(T_cam_world @ T_world_obj, corners)
    if np.any(p[:, 2] <= 0.05):
        return None
    uv = project_points(p, K)
    u, v = uv[:, 0], uv[:, 1]
    return (
        float(u.min()),
        float(v.min()),
        float(u.max()),
        float(v.max()),
        float(p[:, 2].min()),
        float(p[:, 2].max()),
    )


def _with_lookalikes(
    world: World, n: int, T_world_cam: np.ndarray, K: CameraIntrinsics, rng: np.random.Generator
) -> World:
    """The training world with up to ``n`` unknown desk objects on the table top (instance 1),
    each wholly in the image and hiding no known object but the table."""
    by_name = {m.name: m for m in world.models}
    T_cw = invert(T_world_cam)
    known = []
    for p in world.placements:
        mesh = by_name[p.model].mesh
        if p.in_database and not p.background and p.instance_id != 1 and mesh is not None:
            box = _image_box(mesh, p.T_world_obj, T_cw, K)
            if box is not None:
                known.append(box)
    top = world.surface(1)
    obstacles = [
        footprint(by_name[p.model].mesh, p.T_world_obj)  # type: ignore[arg-type]
        for p in world.placements
        if p.support == 1 and by_name[p.model].mesh is not None
    ]
    kinds = [UNKNOWN_KINDS_DESK[int(j)] for j in rng.integers(0, len(UNKNOWN_KINDS_DESK), n)]
    next_id = max(p.instance_id for p in world.placements) + 1
    models, placements = list(world.models), list(world.placements)
    for m in _unknowns(kinds, rng, "unknown_desk_"):
        mesh = m.mesh
        assert mesh is not None
        for _ in range(200):
            T = _pose_on_surface(mesh, top, obstacles, margin=0.03, rng=rng, max_tries=1)
            if T is None:
                continue
            b = _image_box(mesh, T, T_cw, K)
            if b is None or b[0] < 0 or b[1] < 0 or b[2] > K.width - 1 or b[3] > K.height - 1:
                continue  # not wholly in the image
            if any(
                b[0] <= k[2] and k[0] <= b[2] and b[1] <= k[3] and k[1] <= b[3] and b[4] < k[5] for k in known
            ):
                continue  # could hide a known object
            obstacles.append(footprint(mesh, T))
            models.append(m)
            placements.append(
                Placement(instance_id=next_id, model=m.name, T_world_obj=T, in_database=False, support=1)
            )
            next_id += 1
            break
    if len(placements) == len(world.placements):
        return world
    all_models = {x.name: x for x in models}
    return dataclasses.replace(
        world,
        models=tuple(models),
        placements=tuple(placements),
        relations=support_relations(placements, all_models),
    )
