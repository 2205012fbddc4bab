"""Geometry: SE(3) transforms, pinhole cameras, meshes, point clouds (bottom layer)."""

from mvrec.geometry.camera import (
    CameraIntrinsics,
    PrincipalPointWarning,
    depth_from_points,
    points_from_depth,
    project_points,
)
from mvrec.geometry.mesh import PointCloud, TriangleMesh
from mvrec.geometry.pointcloud import (
    bounding_diagonal,
    estimate_normals,
    even_stride,
    orient_normals_towards,
    plane_basis,
    plane_ransac,
    radius_search,
    voxel_downsample,
    voxel_groups,
)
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
    "PrincipalPointWarning",
    "TriangleMesh",
    "bounding_diagonal",
    "compose",
    "depth_from_points",
    "estimate_normals",
    "even_stride",
    "invert",
    "orient_normals_towards",
    "plane_basis",
    "plane_ransac",
    "points_from_depth",
    "project_points",
    "quaternion_from_transform",
    "radius_search",
    "rotation_error",
    "rotvec_from_transform",
    "transform_from_quaternion",
    "transform_from_rotation_translation",
    "transform_from_rotvec",
    "transform_points",
    "translation_error",
    "voxel_downsample",
    "voxel_groups",
    "yaw_transform",
]
