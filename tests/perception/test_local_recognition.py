"""The single-view recognition core on a constructed scene: group → RANSAC → ICP → verify."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, points_from_depth, rotation_error
from mvrec.perception.correspondences import Correspondences
from mvrec.perception.local_recognition import (
    LocalRecognitionConfig,
    hypotheses_from_correspondences,
    recognize,
    suppress_interpenetrating,
)
from mvrec.perception.verification import Hypothesis, ModelCloud, VerificationScene

K = CameraIntrinsics(fx=300.0, fy=300.0, cx=79.5, cy=59.5, width=160, height=120)
HALF = 0.05


def _cube_points(n: int = 41) -> tuple[np.ndarray, np.ndarray]:
    g = np.linspace(-HALF, HALF, n)
    u, v = (a.ravel() for a in np.meshgrid(g, g))
    pts, nrm = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.empty((len(u), 3))
            p[:, axis] = sign * HALF
            p[:, (axis + 1) % 3] = u
            p[:, (axis + 2) % 3] = v
            nn = np.zeros((len(u), 3))
            nn[:, axis] = sign
            pts.append(p)
            nrm.append(nn)
    return np.concatenate(pts), np.concatenate(nrm)


def _pose() -> np.ndarray:
    a = np.radians(30.0)
    T = np.eye(4)
    T[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    T[:3, 3] = (0.0, 0.12, 1.0)  # below the optical axis: the top face is seen too (ICP constrained)
    return T


@pytest.fixture(scope="module")
def world() -> dict:
    pts, nrm = _cube_points()
    T = _pose()
    # render the cube (turned 30° about y) in front of a wall by a z-buffer of dense samples
    dense, dense_n = _cube_points(101)
    cam = dense @ T[:3, :3].T + T[:3, 3]
    cam_n = dense_n @ T[:3, :3].T
    facing = np.einsum("ij,ij->i", cam_n, -cam) > 0
    wall_g = np.linspace(-0.4, 0.4, 250)
    wu, wv = (a.ravel() for a in np.meshgrid(wall_g, wall_g))
    wall = np.c_[wu, wv, np.full_like(wu, 1.5)]
    from mvrec.geometry import depth_from_points

    depth = depth_from_points(np.r_[cam[facing], wall], K)
    scene_pts = points_from_depth(depth, K).reshape(-1, 3)
    ok = np.all(np.isfinite(scene_pts), axis=1)
    scene_pts = scene_pts[ok]
    # normals: the cube's for points near it, the wall's otherwise
    from scipy.spatial import cKDTree

    d, i = cKDTree(cam[facing]).query(scene_pts)
    scene_n = np.where((d < 0.005)[:, None], cam_n[facing][i], [0.0, 0.0, -1.0])
    scene = VerificationScene.from_points(scene_pts, scene_n, intrinsics=K, depth=depth)
    model = ModelCloud.from_points("cube", pts, nrm)
    return {"pts": pts, "nrm": nrm, "T": T, "scene": scene, "model": model}


def _correspondences(world: dict, n_in: int, n_out: int, seed: int = 0) -> Correspondences:
    rng = np.random.default_rng(seed)
    T = world["T"]
    pts, nrm = world["pts"], world["nrm"]
    front = np.flatnonzero(np.einsum("ij,ij->i", nrm @ T[:3, :3].T, -(pts @ T[:3, :3].T + T[:3, 3])) > 0)
    idx = rng.choice(front, n_in, replace=False)
    m, mn = pts[idx], nrm[idx]
    s = m @ T[:3, :3].T + T[:3, 3] + rng.normal(0, 0.001, (n_in, 3))
    sn = mn @ T[:3, :3].T
    om = pts[rng.choice(len(pts), n_out)]
    omn = nrm[rng.choice(len(pts), n_out)]
    os_ = rng.uniform([-0.5, -0.4, 1.0], [0.5, 0.4, 1.5], (n_out, 3))
    osn = np.tile([0.0, 0.0, -1.0], (n_out, 1))
    return Correspondences(
        model="cube",
        model_points=np.r_[m, om],
        model_normals=np.r_[mn, omn],
        scene_points=np.r_[s, os_],
        scene_normals=np.r_[sn, osn],
        distances=rng.uniform(0, 1, n_in + n_out),
        views=np.zeros(n_in + n_out, dtype=np.int64),
    )


def test_recognize_finds_the_cube_and_rejects_the_rest(world: dict) -> None:
    corr = _correspondences(world, 15, 60)
    res = recognize([corr], {"cube": world["model"]}, world["scene"], rng=0)
    assert len(res.accepted) == 1
    h = res.accepted[0]
    assert np.degrees(rotation_error(h.T_cam_obj, world["T"])) < 2.0
    assert np.linalg.norm(h.T_cam_obj[:3, 3] - world["T"][:3, 3]) < 0.005
    assert h.score > 0.7 and h.n_support >= 7
    assert h.correspondences is not None and len(h.correspondences) >= 7
    assert any("no colour" in n for n in res.notes)


def test_same_seed_same_hypotheses(world: dict) -> None:
    corr = _correspondences(world, 12, 80, seed=1)
    a = hypotheses_from_correspondences([corr], {"cube": world["model"]}, world["scene"], rng=7)
    b = hypotheses_from_correspondences([corr], {"cube": world["model"]}, world["scene"], rng=7)
    assert len(a) == len(b) >= 1
    for x, y in zip(a, b, strict=True):
        # RANSAC is bit-for-bit reproducible (test_pose); Open3D's ICP sums in parallel threads,
        # so its poses agree to round-off only
        np.testing.assert_allclose(x.T_cam_obj, y.T_cam_obj, rtol=0, atol=1e-12)
        assert (x.n_support, x.n_inliers) == (y.n_support, y.n_inliers)
        assert x.verified is None


def test_too_few_correspondences_give_no_hypothesis(world: dict) -> None:
    corr = _correspondences(world, 2, 0)
    assert hypotheses_from_correspondences([corr], {"cube": world["model"]}, world["scene"], rng=0) == []
    res = recognize([Correspondences.empty("cube")], {"cube": world["model"]}, world["scene"])
    assert res.accepted == () and res.notes


def test_bad_input(world: dict) -> None:
    corr = _correspondences(world, 10, 0)
    with pytest.raises(InputError, match="no cloud"):
        recognize([corr], {}, world["scene"])
    with pytest.raises(InputError, match="VerificationScene"):
        recognize([corr], {"cube": world["model"]}, "scene")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="dedup_distance"):
        LocalRecognitionConfig(dedup_distance=0.0)


def test_duplicate_cluster_with_fewer_inliers_skips_icp(world: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    import mvrec.perception.local_recognition as lr

    corr = _correspondences(world, 20, 0, seed=2)
    whole, part = np.arange(20), np.arange(10)  # the same object twice: a second, smaller cluster
    monkeypatch.setattr(lr, "group_correspondences", lambda c, config=None: [part, whole])
    refined: list[int] = []
    real = lr._refine

    def counting(model, T0, scene, cfg):  # type: ignore[no-untyped-def]
        refined.append(1)
        return real(model, T0, scene, cfg)

    monkeypatch.setattr(lr, "_refine", counting)
    hyps = hypotheses_from_correspondences([corr], {"cube": world["model"]}, world["scene"], rng=0)
    assert len(refined) == 1  # the larger cluster first; its duplicate never reaches ICP
    assert len(hyps) == 1 and hyps[0].n_support == 20


def _placed(model: str, x: float, score: float) -> Hypothesis:
    T = np.eye(4)
    T[:3, 3] = (x, 0.0, 1.0)
    return Hypothesis(model=model, T_cam_obj=T, n_support=10, n_inliers=10, score=score, verified=True)


def test_suppress_interpenetrating_keeps_the_better_of_one_model_at_one_place(world: dict) -> None:
    cube = world["model"]  # centred at its origin
    r = cube.radius  # about half the space diagonal
    clouds = {"cube": cube, "other": cube}
    weak, strong = _placed("cube", 0.0, 0.6), _placed("cube", 0.3 * r, 0.9)
    apart = _placed("cube", 0.3 * r + 0.7 * r, 0.5)  # 0.7 r from the strong one: both stay
    twin = _placed("other", 0.0, 0.95)  # another model at the same place never suppresses
    kept = suppress_interpenetrating([weak, strong, apart, twin], clouds, 0.5)
    assert kept == [twin, strong, apart]  # highest score first; the weak cube is gone
    assert suppress_interpenetrating([weak, strong], clouds, 0.2) == [strong, weak]  # 0.3 r > 0.2 r
    with pytest.raises(InputError, match="no model cloud"):
        suppress_interpenetrating([_placed("mug", 0.0, 0.5)], clouds, 0.5)
    with pytest.raises(InputError, match="fraction"):
        suppress_interpenetrating([weak], clouds, 0.0)
