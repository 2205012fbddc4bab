"""Kabsch, seeded RANSAC and ICP refinement."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mvrec.errors import ConfigError, Failed, InputError
from mvrec.geometry import rotation_error
from mvrec.perception.pose import (
    IcpConfig,
    IcpResult,
    RansacConfig,
    RansacResult,
    icp_refine,
    kabsch,
    ransac_pose,
)


def _T(rotvec: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def _apply(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ T[:3, :3].T + T[:3, 3]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_kabsch_recovers_known_transforms(seed: int) -> None:
    rng = np.random.default_rng(seed)
    T = _T(rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3))
    src = rng.uniform(-0.2, 0.2, (int(rng.integers(3, 40)), 3))
    est = kabsch(src, _apply(T, src))
    assert not isinstance(est, Failed)
    np.testing.assert_allclose(est, T, atol=1e-9)
    assert np.linalg.det(est[:3, :3]) == pytest.approx(1.0)


def test_kabsch_weights_ignore_a_zero_weight_outlier() -> None:
    rng = np.random.default_rng(0)
    T = _T(np.array([0.3, -0.2, 1.0]), np.array([0.1, 0.2, 0.9]))
    src = rng.uniform(-0.1, 0.1, (10, 3))
    dst = _apply(T, src)
    dst[0] += 0.5
    w = np.ones(10)
    w[0] = 0.0
    np.testing.assert_allclose(kabsch(src, dst, w), T, atol=1e-9)
    assert not np.allclose(kabsch(src, dst), T, atol=1e-3)


@pytest.mark.parametrize("scale", [1e-12, 1e-9, 1.0, 1e6])
def test_kabsch_does_not_depend_on_the_scale_of_the_weights(scale: float) -> None:
    """Σ wᵢ ‖R sᵢ + t − dᵢ‖² has the same minimiser for w and c·w; small weights (1e-9 on ten
    points 20 cm apart) were reported as "collinear" because the degeneracy test compared the
    weighted covariance with an absolute threshold."""
    rng = np.random.default_rng(4)
    T = _T(np.array([0.4, -0.3, 0.8]), np.array([0.1, -0.2, 0.7]))
    src = rng.uniform(-0.1, 0.1, (10, 3))
    dst = _apply(T, src) + rng.normal(0, 0.001, (10, 3))
    w = rng.uniform(0.5, 1.0, 10)
    est = kabsch(src, dst, scale * w)
    assert not isinstance(est, Failed), est
    np.testing.assert_allclose(est, kabsch(src, dst, w), atol=1e-9)
    line = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0]])
    assert isinstance(kabsch(line, line + 1, np.full(4, scale)), Failed)  # collinear at any scale


def test_kabsch_never_returns_a_reflection() -> None:
    src = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    mirrored = src * [1, 1, -1]
    T = kabsch(src, mirrored)
    assert not isinstance(T, Failed)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_fewer_than_three_or_collinear_is_failed() -> None:
    p = np.array([[0.0, 0, 0], [1, 0, 0]])
    assert isinstance(kabsch(p, p), Failed)
    assert isinstance(ransac_pose(p, p, rng=0), Failed)
    line = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]])
    r = kabsch(line, line + 1)
    assert isinstance(r, Failed) and "collinear" in r.reason
    assert not r  # falsy


def test_bad_input_raises() -> None:
    with pytest.raises(InputError, match="same number"):
        kabsch(np.zeros((4, 3)), np.zeros((5, 3)))
    with pytest.raises(InputError, match="weights"):
        kabsch(np.eye(3), np.eye(3), [1.0, -1.0, 1.0])
    with pytest.raises(InputError, match="finite"):
        kabsch(np.full((3, 3), np.nan), np.eye(3))
    with pytest.raises(ConfigError, match="max_iterations"):
        RansacConfig(max_iterations=0)
    with pytest.raises(ConfigError, match="method"):
        IcpConfig(method="plane")  # type: ignore[arg-type]


def _outlier_problem(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    T = _T(rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3))
    src = rng.uniform(-0.1, 0.1, (40, 3))
    dst = _apply(T, src) + rng.normal(0, 0.001, (40, 3))
    bad = rng.choice(40, 16, replace=False)
    dst[bad] = rng.uniform(-1, 1, (16, 3))
    truth = np.ones(40, dtype=bool)
    truth[bad] = False
    return src, dst, T, truth


def test_ransac_finds_the_inliers() -> None:
    src, dst, T, truth = _outlier_problem(1)
    r = ransac_pose(src, dst, rng=5)
    assert isinstance(r, RansacResult)
    np.testing.assert_array_equal(r.inliers, truth)
    assert np.degrees(rotation_error(r.T_target_source, T)) < 0.5
    assert r.rmse < 0.003


def test_ransac_with_a_seed_is_reproducible() -> None:
    src, dst, _, _ = _outlier_problem(2)
    cfg = RansacConfig(max_iterations=20, confidence=0.5)  # few samples: the draw matters
    a = ransac_pose(src, dst, config=cfg, rng=123)
    b = ransac_pose(src, dst, config=cfg, rng=123)
    assert isinstance(a, RansacResult) and isinstance(b, RansacResult)
    np.testing.assert_array_equal(a.T_target_source, b.T_target_source)
    np.testing.assert_array_equal(a.inliers, b.inliers)
    assert a.iterations == b.iterations
    g1, g2 = np.random.default_rng(9), np.random.default_rng(9)
    np.testing.assert_array_equal(
        ransac_pose(src, dst, config=cfg, rng=g1).T_target_source,  # type: ignore[union-attr]
        ransac_pose(src, dst, config=cfg, rng=g2).T_target_source,  # type: ignore[union-attr]
    )


def test_ransac_without_consensus_is_failed() -> None:
    rng = np.random.default_rng(3)
    src = rng.uniform(-0.1, 0.1, (10, 3))
    dst = rng.uniform(-5, 5, (10, 3))
    r = ransac_pose(src, dst, config=RansacConfig(min_inliers=8), rng=0)
    assert isinstance(r, Failed)


def _plane_box(n: int = 30, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """n² random points and normals per face on three faces of a 10 cm box corner."""
    rng = np.random.default_rng(seed)
    u, v = rng.uniform(0.0, 0.1, (2, n * n))
    z = np.zeros_like(u)
    pts = np.concatenate([np.c_[u, v, z], np.c_[u, z, v], np.c_[z, u, v]])
    nrm = np.concatenate([np.tile(e, (len(u), 1)) for e in np.eye(3)[[2, 1, 0]]])
    return pts, nrm


@pytest.mark.parametrize("method", ["point_to_plane", "point_to_point"])
def test_icp_refines_a_perturbed_pose(method: str) -> None:
    pts, _ = _plane_box(20, seed=1)
    dense, nrm = _plane_box(60, seed=2)  # the scene: other, denser samples of the same surface
    T = _T(np.array([0.2, 0.1, -0.3]), np.array([0.05, -0.02, 0.8]))
    scene, scene_n = _apply(T, dense), nrm @ T[:3, :3].T
    T0 = T @ _T(np.array([0.02, -0.02, 0.03]), np.array([0.004, -0.003, 0.002]))
    r = icp_refine(pts, scene, T0, target_normals=scene_n, config=IcpConfig(method=method, iterations=50))
    assert isinstance(r, IcpResult) and r.method == method
    assert np.degrees(rotation_error(T0, T)) > 2.0  # the start is off by more than 2°
    assert np.degrees(rotation_error(r.T_target_source, T)) < 0.5
    assert np.linalg.norm(r.T_target_source[:3, 3] - T[:3, 3]) < 0.002
    assert r.fitness > 0.95


def test_icp_far_away_is_failed_and_needs_points() -> None:
    pts, _ = _plane_box(10)
    far = np.eye(4)
    far[:3, 3] = 5.0
    assert isinstance(icp_refine(pts, pts, far), Failed)
    assert isinstance(icp_refine(pts[:2], pts, np.eye(4)), Failed)
    with pytest.raises(InputError, match="T_init"):
        icp_refine(pts, pts, np.ones((4, 4)))


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(3, 60), mirror=st.booleans())
def test_the_unweighted_kabsch_is_the_weighted_one_with_unit_weights_bit_for_bit(
    seed: int, n: int, mirror: bool
) -> None:
    from mvrec.perception.pose import _kabsch

    rng = np.random.default_rng(seed)
    src = rng.uniform(-0.2, 0.2, (n, 3))
    dst = _apply(_T(rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)), src) + rng.normal(0, 0.005, (n, 3))
    if mirror:  # the best rotation needs the reflection fix
        dst = dst * [1.0, 1.0, -1.0]
    a, b = _kabsch(src, dst), _kabsch(src, dst, np.ones(n))
    assert a is not None and b is not None
    np.testing.assert_array_equal(a, b)


@pytest.fixture
def one_open3d_thread():
    """Open3D's ICP on one thread for the test, restored after.

    A lone face leaves three directions free (the slide and turn in its plane), so the
    point-to-plane normal equations are singular there, and the threads' summation order decides
    how far a step slides: 4 of 280 repetitions of the test below failed its fitness check with
    Open3D's default two threads, none of 200 with one (2026-12-25; it had failed once in CI,
    under -OO).
    """
    import open3d as o3d

    before = o3d.utility.get_max_threads()
    o3d.utility.set_max_threads(1)
    yield
    o3d.utility.set_max_threads(before)


def test_icp_on_a_flat_face_a_metre_away_does_not_diverge(one_open3d_thread) -> None:
    """A face seen alone constrains only its plane; point-to-plane ICP linearised about the
    camera (about a metre away) jumped by up to a metre on such views, and stays on the plane
    when registered about where the face starts (module docstring)."""
    rng = np.random.default_rng(0)
    g = np.linspace(-0.05, 0.05, 21)
    face = np.c_[np.meshgrid(g, g)[0].ravel(), np.meshgrid(g, g)[1].ravel(), np.zeros(21 * 21)]
    gd = np.linspace(-0.07, 0.07, 71)
    wide = np.c_[np.meshgrid(gd, gd)[0].ravel(), np.meshgrid(gd, gd)[1].ravel(), np.zeros(71 * 71)]
    for _ in range(8):
        T = _T(rng.uniform(-0.5, 0.5, 3), np.array([0.3, -0.2, 0.9]))
        T0 = T @ _T(rng.normal(0, 0.03, 3), rng.normal(0, 0.004, 3))  # a few mm and degrees off
        scene = _apply(T, wide)
        res = icp_refine(face, scene, T0, target_normals=np.tile(T[:3, 2], (len(scene), 1)))
        assert isinstance(res, IcpResult), res
        assert res.fitness > 0.5  # it may slide and turn within the plane, which the face leaves free
        n = T[:3, 2]  # the face's normal: the direction the view constrains
        assert abs(float(n @ (res.T_target_source[:3, 3] - T[:3, 3]))) < 0.002
        assert float(res.T_target_source[:3, 2] @ n) > np.cos(np.radians(1.0))
