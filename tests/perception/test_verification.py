"""Hypothesis verification: visibility, inliers, colour, and the global choice."""

from __future__ import annotations

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, points_from_depth, voxel_downsample
from mvrec.perception.verification import (
    Hypothesis,
    HypothesisEvaluation,
    ModelCloud,
    VerificationConfig,
    VerificationScene,
    evaluate_hypothesis,
    select_hypotheses,
    smooth_segments,
    verify_hypotheses,
    visible_model_points,
)

K = CameraIntrinsics(fx=300.0, fy=300.0, cx=79.5, cy=59.5, width=160, height=120)
HALF = 0.05  # a 10 cm cube
Z_BOX = 1.0  # its centre, on the optical axis
Z_WALL = 1.5


def _scene_depth() -> np.ndarray:
    """Depth of a 10 cm cube at 1 m (front face at 0.95 m) in front of a wall at 1.5 m."""
    v, u = np.mgrid[0 : K.height, 0 : K.width]
    x = (u - K.cx) / K.fx
    y = (v - K.cy) / K.fy
    z_front = Z_BOX - HALF
    on_box = (np.abs(x * z_front) < HALF) & (np.abs(y * z_front) < HALF)
    return np.where(on_box, z_front, Z_WALL).astype(np.float32)


def _scene(colour: bool = True, organised: bool = True) -> VerificationScene:
    depth = _scene_depth()
    pts = points_from_depth(depth, K).reshape(-1, 3)
    nrm = np.tile([0.0, 0.0, -1.0], (len(pts), 1))
    cols = None
    if colour:
        on_box = (depth < 1.0).reshape(-1)
        cols = np.where(on_box[:, None], [200, 30, 30], [128, 128, 128]).astype(np.uint8)
    if organised:
        return VerificationScene.from_points(pts, nrm, cols, intrinsics=K, depth=depth)
    return VerificationScene.from_points(pts, nrm, cols)


def _cube(rgb: tuple[int, int, int] | None = (200, 30, 30), n: int = 41) -> ModelCloud:
    g = np.linspace(-HALF, HALF, n)
    u, v = (a.ravel() for a in np.meshgrid(g, g))
    faces, normals = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.empty((len(u), 3))
            p[:, axis] = sign * HALF
            p[:, (axis + 1) % 3] = u
            p[:, (axis + 2) % 3] = v
            nn = np.zeros((len(u), 3))
            nn[:, axis] = sign
            faces.append(p)
            normals.append(nn)
    pts, nrm = np.concatenate(faces), np.concatenate(normals)
    cols = None
    if rgb is not None:  # the faces in the given colour, the top face white (not one uniform colour)
        cols = np.tile(np.array(rgb, dtype=np.uint8), (len(pts), 1))
        cols[np.isclose(pts[:, 1], -HALF)] = 255
    return ModelCloud.from_points("cube", pts, nrm, cols)


def _at(x: float = 0.0, y: float = 0.0, z: float = Z_BOX, yaw_deg: float = 0.0) -> np.ndarray:
    a = np.radians(yaw_deg)
    T = np.eye(4)
    T[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    T[:3, 3] = (x, y, z)
    return T


def test_only_the_front_face_is_visible() -> None:
    cube, scene = _cube(), _scene()
    vis = visible_model_points(cube, _at(), scene)
    front = np.isclose(cube.points[:, 2], -HALF, atol=1e-3)
    assert vis.any()
    assert not vis[~front].any()  # back and side faces: turned away or hidden by the model
    assert vis[front].mean() > 0.9


def test_a_model_behind_the_wall_is_occluded() -> None:
    cube, scene = _cube(), _scene()
    assert not visible_model_points(cube, _at(z=2.0), scene).any()
    # beside the box, in front of the wall: visible (and unexplained)
    e = evaluate_hypothesis(cube, _at(x=0.3, z=1.2), scene)
    assert e.n_visible > 100 and e.n_explained == 0 and e.fitness == 0.0


def test_unorganised_scene_builds_its_own_zbuffer() -> None:
    cube = _cube()
    a = visible_model_points(cube, _at(), _scene(organised=True))
    b = visible_model_points(cube, _at(), _scene(organised=False))
    assert abs(int(a.sum()) - int(b.sum())) < 0.1 * a.sum()
    assert not visible_model_points(cube, _at(z=2.0), _scene(organised=False)).any()


def test_right_pose_accepted_wrong_pose_rejected() -> None:
    cube, scene = _cube(), _scene()
    hyps = [
        Hypothesis(model="cube", T_cam_obj=_at()),
        Hypothesis(model="cube", T_cam_obj=_at(x=0.06, z=0.97, yaw_deg=35.0)),
    ]
    out, notes = verify_hypotheses(hyps, {"cube": cube}, scene, rng=0)
    assert [h.verified for h in out] == [True, False]
    assert out[0].score > 0.85 > 2 * out[1].score
    assert out[1].reason
    assert out[0].visible_fraction == pytest.approx(1 / 6, abs=0.03)
    assert notes == ()  # colour used: nothing switched off


def test_two_hypotheses_claiming_the_same_points_one_chosen() -> None:
    cube, scene = _cube(), _scene()
    hyps = [
        Hypothesis(model="cube", T_cam_obj=_at(x=0.002)),
        Hypothesis(model="cube", T_cam_obj=_at()),
        Hypothesis(model="cube", T_cam_obj=_at(y=-0.002)),
    ]
    out, _ = verify_hypotheses(hyps, {"cube": cube}, scene, rng=1)
    assert sum(bool(h.verified) for h in out) == 1
    assert all(h.score > 0.8 for h in out)  # each alone explains the box well
    assert any("best consistent subset" in h.reason for h in out)


def test_colour_disagreement_lowers_the_score_and_colourless_says_so() -> None:
    scene = _scene()
    red = evaluate_hypothesis(_cube((200, 30, 30)), _at(), scene)
    blue = evaluate_hypothesis(_cube((20, 40, 220)), _at(), scene)
    assert red.color_used and blue.color_used
    assert blue.fitness < 0.8 * red.fitness
    _, notes = verify_hypotheses(
        [Hypothesis(model="cube", T_cam_obj=_at())], {"cube": _cube()}, _scene(False)
    )
    assert any("no colour" in n for n in notes)
    g = np.random.default_rng(0).normal(size=(50, 3))
    painted = ModelCloud.from_points("p", g, g, np.full((50, 3), 7, dtype=np.uint8))  # uniform: dropped
    assert painted.colors is None and painted.notes


def test_smooth_region_partly_explained_does_not_count() -> None:
    # a flat 10 cm square pushed into the wall explains a patch of a large smooth region
    g = np.linspace(-HALF, HALF, 21)
    u, v = (a.ravel() for a in np.meshgrid(g, g))
    tile = ModelCloud.from_points("tile", np.c_[u, v, np.zeros_like(u)], np.tile([0.0, 0, -1], (len(u), 1)))
    T = _at(x=0.3, z=Z_WALL)
    scene = _scene(colour=False)
    on = evaluate_hypothesis(tile, T, scene)
    off = evaluate_hypothesis(tile, T, scene, config=VerificationConfig(smooth_check=False))
    assert off.fitness > 0.8
    assert on.fitness < 0.1


def test_select_is_reproducible_and_empty_without_candidates() -> None:
    cube, scene = _cube(), _scene()
    evals = [evaluate_hypothesis(cube, _at(x=dx), scene) for dx in (0.0, 0.001, 0.002)]
    a = select_hypotheses(evals, len(scene), rng=3)
    b = select_hypotheses(evals, len(scene), rng=3)
    np.testing.assert_array_equal(a, b)
    assert a.sum() == 1
    assert not select_hypotheses(evals, len(scene), candidates=np.zeros(3, dtype=bool)).any()


def test_smooth_segments_split_at_creases() -> None:
    g = np.linspace(0, 0.1, 21)
    u, v = (a.ravel() for a in np.meshgrid(g, g))
    floor = np.c_[u, v, np.zeros_like(u)]
    wall = np.c_[u, np.zeros_like(u), v + 0.005]
    n = np.r_[np.tile([0, 0, 1.0], (len(u), 1)), np.tile([0, 1.0, 0], (len(u), 1))]
    lab = smooth_segments(np.r_[floor, wall], n)
    assert len(np.unique(lab[: len(u)])) == 1 and len(np.unique(lab[len(u) :])) == 1
    assert lab[0] != lab[-1]


def test_dense_cloud_adapters_match_from_points() -> None:
    from mvrec.perception.local_features import DenseCloud

    depth = _scene_depth()
    pts = points_from_depth(depth, K).reshape(-1, 3)
    nrm = np.tile([0.0, 0.0, -1.0], (len(pts), 1))
    a = VerificationScene.from_dense_cloud(DenseCloud(points=pts, normals=nrm), intrinsics=K, depth=depth)
    b = VerificationScene.from_points(pts, nrm, intrinsics=K, depth=depth)
    np.testing.assert_array_equal(a.points, b.points)
    cube = _cube(None)
    c = ModelCloud.from_dense_cloud("cube", DenseCloud(points=cube.points, normals=cube.normals))
    np.testing.assert_array_equal(c.points, ModelCloud.from_points("cube", cube.points, cube.normals).points)
    with pytest.raises(InputError, match="DenseCloud"):
        VerificationScene.from_dense_cloud(pts)  # type: ignore[arg-type]


def test_bad_input() -> None:
    with pytest.raises(InputError, match="not among the models"):
        verify_hypotheses([Hypothesis(model="mug", T_cam_obj=np.eye(4))], {"cube": _cube()}, _scene())
    with pytest.raises(InputError, match="T_cam_obj"):
        Hypothesis(model="cube", T_cam_obj=np.ones((4, 4)))
    with pytest.raises(InputError, match="no points"):
        VerificationScene.from_points(np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(InputError, match="intrinsics"):
        VerificationScene(points=np.zeros((1, 3)) + 1, normals=np.ones((1, 3)), depth=np.zeros((2, 2)))
    # a depth map is a z-buffer from the origin: a viewpoint elsewhere made the facing test and
    # the occlusion test disagree on where the sensor is, silently
    depth = _scene_depth()
    pts = points_from_depth(depth, K).reshape(-1, 3)
    with pytest.raises(InputError, match="viewpoint"):
        VerificationScene.from_points(
            pts,
            np.tile([0.0, 0.0, -1.0], (len(pts), 1)),
            intrinsics=K,
            depth=depth,
            viewpoint=(0.0, 0.0, 3.0),
        )


def test_half_hidden_cube_needs_the_cluttered_scene_floor() -> None:
    """A cube whose front face is half behind an occluder: 1/12 of its points visible.

    The generic floor (0.15, V4R's code default) rejects it; the multi-view pipelines' floor
    (0.05, ``featint.VERIFY_MIN_VISIBLE_FRACTION``) accepts the right pose and still rejects a
    wrong one.
    """
    from mvrec.pipelines.featint import FeatIntConfig

    depth = _scene_depth()
    _v, u = np.mgrid[0 : K.height, 0 : K.width]
    occluder = (u - K.cx) / K.fx < 0.0  # the left half of the image, a board at 0.8 m
    depth = np.where(occluder, 0.8, depth).astype(np.float32)
    pts = points_from_depth(depth, K).reshape(-1, 3)
    nrm = np.tile([0.0, 0.0, -1.0], (len(pts), 1))
    on_box = (depth < 1.0) & (depth > 0.9)
    cols = np.where(on_box.reshape(-1)[:, None], [200, 30, 30], [128, 128, 128]).astype(np.uint8)
    scene = VerificationScene.from_points(pts, nrm, cols, intrinsics=K, depth=depth)
    hyps = [
        Hypothesis(model="cube", T_cam_obj=_at()),
        Hypothesis(model="cube", T_cam_obj=_at(x=0.06, z=0.97, yaw_deg=35.0)),
    ]
    generic, _ = verify_hypotheses(hyps, {"cube": _cube()}, scene, rng=0)
    assert generic[0].visible_fraction == pytest.approx(1 / 12, abs=0.02)
    assert not generic[0].verified and "visible fraction" in generic[0].reason
    cluttered = FeatIntConfig().recognition.verification
    assert cluttered.min_visible_fraction == pytest.approx(0.05)
    out, _ = verify_hypotheses(hyps, {"cube": _cube()}, scene, config=cluttered, rng=0)
    assert [h.verified for h in out] == [True, False]
    assert out[0].score > 0.85


def _select_by_scatter(evals: list[HypothesisEvaluation], n_scene: int, rng: int) -> np.ndarray:
    """The global choice as first written: every move's objective scattered from scratch."""
    cfg = VerificationConfig()

    def objective(active: np.ndarray) -> float:
        best = np.zeros(n_scene)
        count = np.zeros(n_scene, dtype=np.int64)
        unexplained = 0
        for k in np.flatnonzero(active):
            np.maximum.at(best, evals[k].scene_indices, evals[k].scene_weights)
            count[evals[k].scene_indices] += 1
            unexplained += evals[k].n_unexplained
        duplicity = int(np.maximum(count - 1, 0).sum())
        return float(best.sum() - unexplained - duplicity)

    h = len(evals)
    active, current, order = np.zeros(h, dtype=bool), 0.0, np.random.default_rng(rng).permutation(h)
    for _ in range(cfg.max_moves):
        on = [k for k in order if active[k]]
        off = [k for k in order if not active[k]]
        moves = []
        for k in off + on:
            s = active.copy()
            s[k] = not s[k]
            moves.append(s)
        for i in on:
            for j in off:
                if np.intersect1d(evals[i].scene_indices, evals[j].scene_indices).size:
                    s = active.copy()
                    s[i], s[j] = False, True
                    moves.append(s)
        best_gain, best_state = 1e-9, None
        for s in moves:
            gain = objective(s) - current
            if gain > best_gain:
                best_gain, best_state = gain, s
        if best_state is None:
            return active
        active, current = best_state, current + best_gain
    return active


@pytest.mark.parametrize("seed", range(20))
def test_select_makes_the_same_choice_as_scattering_every_move(seed: int) -> None:
    # overlapping random claims, some with zero weight (a smooth region not counted)
    gen = np.random.default_rng(seed)
    n_scene = 400
    evals = []
    for _ in range(int(gen.integers(2, 12))):
        start = int(gen.integers(0, n_scene - 60))
        idx = np.unique(gen.integers(start, start + 60, size=50))
        w = gen.random(len(idx)) * (gen.random(len(idx)) > 0.1)
        n_vis = int(gen.integers(len(idx), 3 * len(idx)))
        n_expl = int(gen.integers(n_vis // 2, n_vis + 1))
        evals.append(
            HypothesisEvaluation(
                n_model=200,
                n_visible=n_vis,
                n_explained=n_expl,
                fitness=0.5,
                scene_indices=idx.astype(np.int64),
                scene_weights=w,
                color_used=False,
            )
        )
    got = select_hypotheses(evals, n_scene, rng=seed)
    np.testing.assert_array_equal(got, _select_by_scatter(evals, n_scene, seed))


def test_from_points_segments_are_smooth_segments_of_the_downsampled_cloud() -> None:
    depth = _scene_depth()
    pts = points_from_depth(depth, K).reshape(-1, 3)
    nrm = np.tile([0.0, 0.0, -1.0], (len(pts), 1))
    nrm[pts[:, 0] > 0.2] = [0.0, -0.2, -1.0] / np.linalg.norm([0.0, -0.2, -1.0])  # a second region
    scene = VerificationScene.from_points(pts, nrm, intrinsics=K, depth=depth)
    cent, avg, _ = voxel_downsample(pts, 0.005, colors=nrm)
    assert avg is not None
    lab = smooth_segments(cent, avg / np.linalg.norm(avg, axis=1, keepdims=True))
    assert scene.segments is not None and len(np.unique(scene.segments)) > 1
    np.testing.assert_array_equal(scene.segments, lab)
