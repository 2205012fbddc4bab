"""SHOT-352 (ours), FPFH-33 (Open3D) and SIFT-128 (OpenCV) of the featint front end."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mvrec.data.frame import Frame
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics
from mvrec.perception.descriptors import (
    FPFH_BINS,
    SHOT_BINS,
    detect_sift,
    fpfh_descriptors,
    shot_descriptors,
    shot_frames,
)
from mvrec.perception.local_features import FrontEndConfig, analyse_frame


def _surface(rng: np.random.Generator, n: int = 6000, size: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Random points on a wavy height field z = h(x, y), with unit normals facing -z (the 'sensor')."""
    xy = rng.random((n, 2)) * size
    x, y = xy[:, 0], xy[:, 1]
    z = 1.0 + 0.03 * np.sin(25 * x) * np.cos(17 * y) + 0.02 * np.sin(40 * y + 3 * x)
    dzdx = 0.03 * 25 * np.cos(25 * x) * np.cos(17 * y) + 0.02 * 3 * np.cos(40 * y + 3 * x)
    dzdy = -0.03 * 17 * np.sin(25 * x) * np.sin(17 * y) + 0.02 * 40 * np.cos(40 * y + 3 * x)
    p = np.stack([x, y, z], axis=1)
    nrm = np.stack([dzdx, dzdy, -np.ones(n)], axis=1)
    return p, nrm / np.linalg.norm(nrm, axis=1, keepdims=True)


def _inner(p: np.ndarray, size: float = 0.3, margin: float = 0.06) -> np.ndarray:
    return np.flatnonzero(np.all((p[:, :2] > margin) & (p[:, :2] < size - margin), axis=1))


def _rigid(seed: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = np.random.default_rng(seed).uniform(-2, 2, 3)
    return T


def test_shot_has_pcl_layout_and_unit_norm(rng: np.random.Generator) -> None:
    p, n = _surface(rng)
    idx = _inner(p)[:50]
    d = shot_descriptors(p[idx], n[idx], p, n, radius=0.04)
    assert d.shape == (50, SHOT_BINS) == (50, 352) and d.dtype == np.float32
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-6)
    assert (d >= 0).all()
    # 32 volumes × 11 cosine bins: on a surface whose normals stay near the frame's z, the votes
    # fall in the top cosine bins (cos θ ≈ 1 is bin 10 of each volume)
    per_bin = d.reshape(50, 32, 11).sum(axis=(0, 1))
    assert per_bin.argmax() == 10 and per_bin[:5].sum() < 0.01 * per_bin.sum()


def test_shot_is_invariant_to_a_rigid_motion(rng: np.random.Generator) -> None:
    p, n = _surface(rng)
    idx = _inner(p)[:200]
    d0 = shot_descriptors(p[idx], n[idx], p, n, radius=0.04)
    for seed in (1, 2, 3):
        T = _rigid(seed)
        R, t = T[:3, :3], T[:3, 3]
        d1 = shot_descriptors(p[idx] @ R.T + t, n[idx] @ R.T, p @ R.T + t, n @ R.T, radius=0.04)
        assert np.abs(d1 - d0).max() < 1e-4


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_shot_frames_rotate_with_the_cloud(seed: int) -> None:
    p, n = _surface(np.random.default_rng(seed), n=3000)
    idx = _inner(p)[:40]
    F0, ok0 = shot_frames(p[idx], n[idx], p, 0.04)
    T = _rigid(seed)
    R, t = T[:3, :3], T[:3, 3]
    F1, ok1 = shot_frames(p[idx] @ R.T + t, n[idx] @ R.T, p @ R.T + t, 0.04)
    assert np.array_equal(ok0, ok1) and ok0.all()
    assert np.allclose(F1, F0 @ R.T, atol=1e-6)  # each axis rotates; no sign flips
    assert np.all(np.einsum("kj,kj->k", F0[:, 2], n[idx]) >= 0)  # z on the normal's side


def test_shot_separates_different_points(rng: np.random.Generator) -> None:
    p, n = _surface(rng)
    idx = _inner(p)[:100]
    d = shot_descriptors(p[idx], n[idx], p, n)
    T = _rigid(7)
    R, t = T[:3, :3], T[:3, 3]
    e = shot_descriptors(p[idx] @ R.T + t, n[idx] @ R.T, p @ R.T + t, n @ R.T)
    # the nearest descriptor (L1) of each moved keypoint is its own unmoved one
    dist = np.abs(e[:, None, :] - d[None, :, :]).sum(axis=2)
    assert (dist.argmin(axis=1) == np.arange(100)).mean() > 0.9


def test_shot_without_support_is_all_zero(rng: np.random.Generator) -> None:
    p, n = _surface(rng, n=500)
    lonely = np.array([[5.0, 5.0, 5.0]])
    d = shot_descriptors(lonely, np.array([[0.0, 0.0, -1.0]]), p, n)
    assert d.shape == (1, 352) and not d.any()
    assert shot_descriptors(np.zeros((0, 3)), np.zeros((0, 3)), p, n).shape == (0, 352)
    with pytest.raises(InputError, match="keypoint_normals"):
        shot_descriptors(p[:3], n[:2], p, n)


def test_shot_is_fast_enough(rng: np.random.Generator) -> None:
    p, n = _surface(rng, n=20000, size=0.7)
    idx = rng.choice(len(p), 800, replace=False)
    t0 = time.perf_counter()
    d = shot_descriptors(p[idx], n[idx], p, n, radius=0.04)
    dt = time.perf_counter() - t0
    assert d.shape == (800, 352)
    assert dt < 2.0, f"SHOT took {dt:.2f} s for 800 keypoints on 20k points"


def test_fpfh_is_invariant_to_a_rigid_motion(rng: np.random.Generator) -> None:
    p, n = _surface(rng, n=4000)
    idx = _inner(p)[:100]
    f0 = fpfh_descriptors(p, n, idx, radius=0.04)
    assert f0.shape == (100, FPFH_BINS) == (100, 33)
    assert np.allclose(f0.reshape(100, 3, 11).sum(axis=2), 200.0, atol=1e-2)  # Open3D: 100 + 100
    T = _rigid(5)
    R, t = T[:3, :3], T[:3, 3]
    f1 = fpfh_descriptors(p @ R.T + t, n @ R.T, idx, radius=0.04)
    assert np.abs(f1 - f0).max() < 1e-2
    with pytest.raises(InputError, match="indices"):
        fpfh_descriptors(p, n, [len(p)])


def test_fpfh_refuses_a_neighbour_limit_below_one_and_fractional_indices(rng: np.random.Generator) -> None:
    # Open3D's hybrid search with max_nn = 0 crashed the interpreter (segmentation fault), index
    # 1.5 was truncated to keypoint 1 and a boolean mask read as indices 0 and 1, without a word.
    p, n = _surface(rng, n=500)
    for bad in (0, -1, 2.5, True, "100", None):
        with pytest.raises(InputError, match=r"max_nn must be an integer ≥ 1.*got"):
            fpfh_descriptors(p, n, [0], max_nn=bad)
    with pytest.raises(InputError, match=r"indices must be integers \(positions in surface\); got float64"):
        fpfh_descriptors(p, n, [1.5])
    with pytest.raises(InputError, match=r"got bool: for a boolean mask pass np.flatnonzero"):
        fpfh_descriptors(p, n, np.arange(len(p)) < 3)  # a mask, not three indices 0, 0, 1 ...
    assert fpfh_descriptors(p, n, np.array([1, 2], dtype=np.int32), max_nn=np.int64(50)).shape == (
        2,
        FPFH_BINS,
    )
    assert fpfh_descriptors(p, n, []).shape == (0, FPFH_BINS)


def _textured_frame() -> tuple[Frame, np.ndarray]:
    """A 160×120 view of a textured box (simulator)."""
    from mvrec.sim.objects import make_object
    from mvrec.sim.render import Renderer, RenderInstance
    from mvrec.sim.trajectory import look_at

    model = make_object("box", rng=3, size=0.25)
    assert model.mesh is not None
    K = CameraIntrinsics.default().scaled(0.25)
    T = look_at([0.25, -0.45, 0.35], [0.0, 0.0, 0.08])
    r = Renderer([RenderInstance(1, model.mesh, np.eye(4))]).render(K, T, visibility=False)
    return Frame(t=0.0, observer="cam", intrinsics=K, rgb=r.rgb, depth=r.depth), T


def test_sift_keypoints_lifted_through_depth_lie_on_the_depth() -> None:
    frame, _ = _textured_frame()
    view = analyse_frame(frame, config=FrontEndConfig(descriptors=("sift",)))
    f = view.features
    sift = f.descriptors["sift"]
    assert len(f) > 10 and sift.shape == (len(f), 128) and np.any(sift != 0, axis=1).all()
    K = frame.intrinsics
    assert frame.depth is not None
    u = np.rint(K.fx * f.points[:, 0] / f.points[:, 2] + K.cx).astype(int)
    v = np.rint(K.fy * f.points[:, 1] / f.points[:, 2] + K.cy).astype(int)
    assert np.allclose(f.points[:, 2], frame.depth[v, u], atol=1e-6)
    assert np.all(np.einsum("ij,ij->i", f.normals, -f.points) > 0)  # facing the sensor


def test_detect_sift_on_a_blank_image_finds_nothing() -> None:
    uv, d = detect_sift(np.full((60, 80, 3), 128, dtype=np.uint8))
    assert uv.shape == (0, 2) and d.shape == (0, 128)
    with pytest.raises(InputError, match="mask"):
        detect_sift(np.zeros((60, 80, 3), dtype=np.uint8), mask=np.ones((10, 10)))


def test_detect_sift_refuses_a_negative_number_of_features() -> None:
    # OpenCV keeps the best nfeatures only when nfeatures > 0, so -1 silently meant "all", and
    # int(2.5) cut a fraction to 2; 0 still means all (OpenCV's default).
    img = np.zeros((60, 80, 3), dtype=np.uint8)
    for bad in (-1, 2.5, "10", True):
        with pytest.raises(InputError, match=r"n_features must be an integer ≥ 0"):
            detect_sift(img, n_features=bad)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"contrast_threshold must be >= 0"):
        detect_sift(img, contrast_threshold=-0.1)
    with pytest.raises(InputError, match=r"edge_threshold must be a number; got '10'"):
        detect_sift(img, edge_threshold="10")  # type: ignore[arg-type]
    assert detect_sift(img, n_features=0)[0].shape == (0, 2)
