"""Geometry: SE(3) transforms, pinhole cameras, meshes, point clouds (bottom layer)."""

from mvrec.geometry.camera import (
    CameraIntrinsics,
    depth_from_points,
    points_from_depth,
    project_points,
)
from mvrec.geometry.mesh import PointCloud, TriangleMesh
from mvrec.geometry.se3 import (
    compose,
    invert,
    quaternion_from_transform,
    rotation_error,
    rotvec_from_transform,
    transform_from_quaternion,
    transform_from_rotation_translation,
    transform_from_rotvec,
    transform_points,
    translation_error,
    yaw_transform,
)

__all__ = [
    "CameraIntrinsics",
    "PointCloud",
    "TriangleMesh",
    "compose",
    "depth_from_points",
    "invert",
    "points_from_depth",
    "project_points",
    "quaternion_from_transform",
    "rotation_error",
    "rotvec_from_transform",
    "transform_from_quaternion",
    "transform_from_rotation_translation",
    "transform_from_rotvec",
    "transform_points",
    "translation_error",
    "yaw_transform",
]
