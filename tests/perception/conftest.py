"""Simulated part-labelled frames shared by the DS front-end tests (part hypotheses, alignment)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from mvrec.data.frame import Frame, FrameGroundTruth, ObjectGroundTruth
from mvrec.geometry import CameraIntrinsics, invert, yaw_transform

PART_K = CameraIntrinsics.default(320, 240)


def around(radius: float, azimuth: float, height: float) -> tuple[float, float, float]:
    """A camera position on a circle around the origin (metres, radians)."""
    return (radius * np.cos(azimuth), radius * np.sin(azimuth), height)


def _render_part_frame(models, yaws, eye, target, seed) -> tuple[Frame, FrameGroundTruth]:
    """One simulated frame (floor + models side by side) with its part-mask ground truth."""
    from mvrec.sim.render import RenderInstance, render_instances
    from mvrec.sim.scene import make_floor
    from mvrec.sim.sensor import SensorModel, apply_sensor
    from mvrec.sim.trajectory import look_at

    inst = [RenderInstance(1, make_floor(6.0, rng=1).mesh, np.eye(4))]
    poses = []
    for i, (m, yaw) in enumerate(zip(models, yaws, strict=True)):
        poses.append(yaw_transform(yaw, (1.2 * i, 0.0, 0.0)))
        inst.append(RenderInstance(i + 2, m.mesh, poses[-1]))
    T_world_cam = look_at(eye, target)
    r = render_instances(inst, PART_K, T_world_cam)
    _, depth = apply_sensor(None, r.depth, SensorModel.kinect(), rng=seed, intrinsics=PART_K)
    part_mask = np.where(r.instance_mask == 1, 0, r.part_mask)  # the floor has no parts
    objects = tuple(
        ObjectGroundTruth(instance_id=i + 2, model=m.name, T_cam_obj=invert(T_world_cam) @ T)
        for i, (m, T) in enumerate(zip(models, poses, strict=True))
    )
    gt = FrameGroundTruth(
        objects=objects, part_mask=part_mask, part_names={m.name: m.part_names for m in models}
    )
    return Frame(t=0.0, observer="cam", intrinsics=PART_K, depth=depth, T_world_cam=T_world_cam), gt


@pytest.fixture(scope="session")
def render_part_frame() -> Callable[..., tuple[Frame, FrameGroundTruth]]:
    """``render(models, yaws, eye, target, seed) -> (Frame, FrameGroundTruth)`` at 320×240."""
    return _render_part_frame


@pytest.fixture(scope="session")
def chair_table_library():
    """A chair, a table and the part library learned from 3 views of the chair and 2 of the table."""
    from mvrec.perception.part_hypotheses import learn_part_library
    from mvrec.sim.objects import make_object

    chair, table = make_object("chair", rng=0), make_object("table", rng=1)
    train = [
        _render_part_frame([chair], [yaw], around(1.9, az, 1.2), (0.0, 0.0, 0.45), seed)
        for seed, (yaw, az) in enumerate([(0.3, -0.4), (2.0, 0.5), (-1.5, 1.8)])
    ]
    train += [
        _render_part_frame([table], [yaw], around(2.4, az, 1.4), (0.0, 0.0, 0.4), 10 + seed)
        for seed, (yaw, az) in enumerate([(0.3, -0.4), (1.0, 2.0)])
    ]
    library = learn_part_library([f for f, _ in train], [g for _, g in train], [chair, table])
    return chair, table, library
