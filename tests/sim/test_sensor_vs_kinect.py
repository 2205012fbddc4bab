"""The simulated sensor's plane-fit residual spread agrees with real Kinect frames.

Real frames: PCL's grabber sequence (floor at 0.7–1.7 m, tilted about 45° to the optical axis)
and PCL's pairwise room (a wall at about 2.5 m).  For each real frame the dominant plane is
found (RANSAC, then least squares on the inliers); the region is the set of pixels within
3 cm of it.  The simulator renders that same plane (same pose in the camera frame) and
applies the default sensor model; both depth images are stored as whole millimetres, as the
real data is; then the *same* function fits a plane to each over the *same* region and
returns the robust standard deviation (1.4826 · MAD) of the point-to-plane residuals.

Measured (2026-12): floor 2.33 mm real vs 1.44 mm sim; wall 14.7 mm real vs 9.7 mm sim.
The simulator is less noisy because it has no low-frequency Kinect distortion and no
unevenness of real floors and walls; the test asks for agreement within a factor of two.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mvrec.geometry import CameraIntrinsics, TriangleMesh, points_from_depth
from mvrec.sim.render import Renderer, RenderInstance
from mvrec.sim.sensor import SensorModel, apply_sensor

pytestmark = pytest.mark.data

# PROVENANCE.md of pcl_kinect_frames: registered depth, f = 525 px, principal point (320, 240).
K = CameraIntrinsics(fx=525.0, fy=525.0, cx=320.0, cy=240.0, width=640, height=480)
REGION_BAND_M = 0.03


def fit_plane(depth_m: np.ndarray, region: np.ndarray) -> tuple[np.ndarray, float, float]:
    """RANSAC (Open3D, 1 cm, on every 4th point) then least squares (SVD) on all inliers.

    Returns the unit normal n, offset d (n·x + d = 0) and the robust std (1.4826 · MAD, metres)
    of the point-to-plane residuals of all region points within 3 cm of the refitted plane.
    """
    import open3d as o3d

    pts = points_from_depth(np.where(region, depth_m, 0.0).astype(np.float32), K).reshape(-1, 3)
    pts = pts[np.isfinite(pts[:, 0])]
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts[::4]))
    o3d.utility.random.seed(0)
    (a, b, c, e), _ = cloud.segment_plane(distance_threshold=0.01, ransac_n=3, num_iterations=300)
    q = pts[np.abs(pts @ np.array([a, b, c]) + e) < 0.01]
    centre = q.mean(axis=0)
    n = np.linalg.svd(q - centre, full_matrices=False)[2][2]
    res = (pts - centre) @ n
    res = res[np.abs(res) < REGION_BAND_M]
    mad = float(np.median(np.abs(res - np.median(res))))
    return n, float(-centre @ n), 1.4826 * mad


def dominant_plane_region(depth_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Fit the dominant plane of the whole frame, then refit on the pixels within 3 cm of it."""
    n, d, _ = fit_plane(depth_m, depth_m > 0)
    pts = points_from_depth(depth_m, K)
    region = np.nan_to_num(np.abs(pts @ n + d), nan=1.0) < REGION_BAND_M
    n, d, spread = fit_plane(depth_m, region)
    return region, n, d, spread


def simulate_plane(n: np.ndarray, d: float, *, rng: int) -> np.ndarray:
    """Render the plane n·x + d = 0 (camera frame) with the default sensor; whole millimetres."""
    z_axis = n / np.linalg.norm(n)
    x_axis = np.cross([0.0, 1.0, 0.0], z_axis)
    x_axis /= np.linalg.norm(x_axis)
    T_cam_plane = np.eye(4)
    T_cam_plane[:3, :3] = np.stack([x_axis, np.cross(z_axis, x_axis), z_axis], axis=1)
    T_cam_plane[:3, 3] = -d * z_axis
    s = 10.0
    plane = TriangleMesh(
        vertices=np.array([[-s, -s, 0.0], [s, -s, 0.0], [s, s, 0.0], [-s, s, 0.0]]),
        triangles=np.array([[0, 1, 2], [0, 2, 3]]),
    )
    ideal = Renderer([RenderInstance(1, plane, T_cam_plane)]).render(K, np.eye(4), visibility=False)
    _, depth = apply_sensor(None, ideal.depth, SensorModel(), rng=rng, intrinsics=K)
    return np.rint(depth * 1000.0) / 1000.0


def compare(depth_real: np.ndarray) -> tuple[float, float, float]:
    region, n, d, real = dominant_plane_region(depth_real)
    sim = fit_plane(simulate_plane(n, d, rng=0), region)[2]
    return real, sim, float(np.median(depth_real[region]))


def test_floor_of_grabber_sequence(data_dir: Path):
    import cv2

    files = sorted((data_dir / "pcl_kinect_frames" / "grabber_sequence" / "tiff").glob("*_depth.tiff"))
    assert files, "grabber_sequence depth TIFFs missing"
    raw = cv2.imread(str(files[0]), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.shape == (480, 640)
    real, sim, z = compare(raw.astype(np.float32) / 1000.0)
    print(f"grabber floor, median z {z:.2f} m: real {real * 1e3:.2f} mm, sim {sim * 1e3:.2f} mm")
    assert 0.5 <= sim / real <= 2.0


def test_wall_of_pairwise_room(data_dir: Path):
    import open3d as o3d

    path = data_dir / "pcl_kinect_frames" / "pairwise_room" / "capture0001.pcd"
    cloud = o3d.io.read_point_cloud(str(path), remove_nan_points=False, remove_infinite_points=False)
    z = np.asarray(cloud.points)[:, 2].reshape(480, 640)
    depth = np.where(np.isfinite(z), z, 0.0).astype(np.float32)
    real, sim, zmed = compare(depth)
    print(f"room wall, median z {zmed:.2f} m: real {real * 1e3:.2f} mm, sim {sim * 1e3:.2f} mm")
    assert zmed > 2.0  # a far plane: the quadratic term of σ(z) dominates
    assert 0.5 <= sim / real <= 2.0
