"""BOP pose errors and the BOP19 score: hand-computed cases, and a tiny simulated dataset.

Lengths are millimetres throughout (BOP's unit); mvrec's models and BopResult poses are metres.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from mvrec.data.bop import BopResult, write_bop19_csv
from mvrec.data.model import ContinuousSymmetry, ObjectModel
from mvrec.data.ply import read_ply_mesh
from mvrec.errors import InputError
from mvrec.eval.bop_metrics import (
    MSPD_THETAS_PX,
    MSSD_THETAS,
    DepthRenderer,
    add,
    add_s,
    match_poses,
    mspd,
    mssd,
    score_bop19,
    symmetry_transforms,
    vsd,
    write_scores,
)


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _v(*xs: float) -> np.ndarray:
    return np.array(xs, dtype=np.float64)


I3 = np.eye(3)
T0 = np.array([0.0, 0.0, 1000.0])
BOX = np.array([[x, y, z] for x in (-30.0, 30.0) for y in (-40.0, 40.0) for z in (-10.0, 10.0)])


# ============================================================================ MSSD / MSPD
def test_mssd_is_the_largest_point_distance() -> None:
    # pure translation (3, 4, 0): every point moves 5 mm
    assert mssd(I3, T0 + _v(3.0, 4.0, 0.0), I3, T0, BOX) == pytest.approx(5.0)
    # rotation by 90° about z: the corner (±30, ±40) moves by √2·50
    assert mssd(_rz(math.pi / 2), T0, I3, T0, BOX) == pytest.approx(50.0 * math.sqrt(2.0))


def test_mssd_discrete_symmetry_makes_the_flipped_pose_correct() -> None:
    flipped = _rz(math.pi)
    # without the symmetry, the corner (30, 40) lands on (−30, −40): 2·50 mm
    assert mssd(flipped, T0, I3, T0, BOX) == pytest.approx(100.0)
    S = np.eye(4)
    S[:3, :3] = flipped
    box = ObjectModel(name="box", symmetries_discrete=(S,))
    syms = symmetry_transforms(box)
    assert syms.shape == (2, 4, 4)
    np.testing.assert_allclose(syms[0], np.eye(4))
    assert mssd(flipped, T0, I3, T0, BOX, syms) == pytest.approx(0.0, abs=1e-9)


def test_discrete_symmetry_translation_is_converted_to_mm() -> None:
    # a half turn about the z axis through x = 10 mm: S x = R x + (20, 0, 0) mm, given in metres
    R = _rz(math.pi)
    S = np.eye(4)
    S[:3, :3] = R
    S[:3, 3] = [0.020, 0.0, 0.0]
    pts = BOX + _v(10.0, 0.0, 0.0)  # symmetric about that axis
    syms = symmetry_transforms(ObjectModel(name="m", symmetries_discrete=(S,)))
    np.testing.assert_allclose(syms[1, :3, 3], [20.0, 0.0, 0.0])
    R_g, t_g = _rx(0.4), np.array([50.0, -20.0, 900.0])
    # the estimate is the true pose composed with the symmetry: indistinguishable
    R_e, t_e = R_g @ R, R_g @ [20.0, 0.0, 0.0] + t_g
    assert mssd(R_e, t_e, R_g, t_g, pts) > 50.0
    assert mssd(R_e, t_e, R_g, t_g, pts, syms) == pytest.approx(0.0, abs=1e-9)


def test_mssd_continuous_symmetry_of_a_cylinder() -> None:
    # a ring of radius 50 mm about the z axis through x = 10 mm, turned by 0.3 rad about it
    r, angle = 50.0, 0.3
    phi = np.linspace(0.0, 2 * math.pi, 24, endpoint=False)
    ring = np.stack([r * np.cos(phi), r * np.sin(phi), np.zeros_like(phi)], axis=1)
    pts = np.concatenate([ring, ring + _v(0.0, 0.0, 100.0)]) + _v(10.0, 0.0, 0.0)
    R_e = _rz(angle)
    t_e = np.array([10.0, 0.0, 0.0]) - R_e @ [10.0, 0.0, 0.0] + T0  # the turn about that axis
    # no symmetry: every point moves along the chord 2 r sin(0.3 / 2)
    assert mssd(R_e, t_e, I3, T0, pts) == pytest.approx(2 * r * math.sin(angle / 2))
    can = ObjectModel(
        name="can", symmetries_continuous=(ContinuousSymmetry(axis=(0.0, 0.0, 2.0), offset=(0.01, 0.0, 0.0)),)
    )
    syms = symmetry_transforms(can)
    n = math.ceil(math.pi / 0.01)  # 315 steps of 2π/315: no point moves more than 0.01 d per step
    assert len(syms) == n == 315
    # the nearest step is k = 15 (0.29920 rad); what is left is a chord of the difference
    rest = abs(angle - 2 * math.pi * 15 / n)
    assert mssd(R_e, t_e, I3, T0, pts, syms) == pytest.approx(2 * r * math.sin(rest / 2), rel=1e-6)
    # a discrete flip about x through mid-height combines with every step (315 × 2 transforms)
    flip = np.eye(4)
    flip[:3, :3] = _rx(math.pi)
    both = ObjectModel(
        name="can2", symmetries_discrete=(flip,), symmetries_continuous=can.symmetries_continuous
    )
    assert len(symmetry_transforms(both)) == 2 * n


def test_mssd_and_mspd_equal_the_brute_force_minimum(rng: np.random.Generator) -> None:
    # the pruned search over 630 symmetries against every symmetry on every point
    flip = np.eye(4)
    flip[:3, :3] = _rx(math.pi)
    flip[:3, 3] = [0.0, 0.0, 0.1]  # about x through mid-height 50 mm
    can = ObjectModel(
        name="can", symmetries_discrete=(flip,), symmetries_continuous=(ContinuousSymmetry(axis=(0, 0, 1)),)
    )
    S = symmetry_transforms(can)
    Kc = np.array([[525.0, 0.0, 319.5], [0.0, 525.0, 239.5], [0.0, 0.0, 1.0]])
    for _ in range(5):
        pts = rng.normal(size=(300, 3)) * [40.0, 40.0, 60.0] + [0.0, 0.0, 50.0]
        R_g = _rx(rng.uniform(0, 3)) @ _rz(rng.uniform(0, 6))
        t_g = np.array([0.0, 0.0, 800.0]) + rng.normal(size=3) * 50
        R_e = R_g @ _rz(rng.uniform(-1, 1)) @ _rx(rng.normal() * 0.1)
        t_e = t_g + rng.normal(size=3) * 10
        pe = pts @ R_e.T + t_e
        pg = np.stack([(pts @ Si[:3, :3].T + Si[:3, 3]) @ R_g.T + t_g for Si in S])
        brute = np.sqrt(((pg - pe) ** 2).sum(-1).max(1).min())
        assert mssd(R_e, t_e, R_g, t_g, pts, S) == pytest.approx(brute, rel=1e-12)

        def uv(p: np.ndarray) -> np.ndarray:
            return p[..., :2] / p[..., 2:] * 525.0 + [319.5, 239.5]

        brute_px = np.sqrt(((uv(pg) - uv(pe)) ** 2).sum(-1).max(1).min())
        assert mspd(R_e, t_e, R_g, t_g, Kc, pts, S) == pytest.approx(brute_px, rel=1e-12)


def test_symmetry_transforms_refuses_what_bop_does_not_define() -> None:
    two = ObjectModel(
        name="ball",
        symmetries_continuous=(ContinuousSymmetry(axis=(0, 0, 1)), ContinuousSymmetry(axis=(1, 0, 0))),
    )
    with pytest.raises(InputError, match="2 continuous symmetries"):
        symmetry_transforms(two)
    with pytest.raises(InputError, match=r"max_sym_disc_step .* ≤ 1"):
        symmetry_transforms(ObjectModel(name="a"), max_sym_disc_step=5.0)


K = np.array([[100.0, 0.0, 31.5], [0.0, 100.0, 31.5], [0.0, 0.0, 1.0]])


def test_mspd_is_the_largest_pixel_distance() -> None:
    flat = np.array([[-20.0, -10.0, 0.0], [20.0, 10.0, 0.0], [20.0, -10.0, 0.0], [-20.0, 10.0, 0.0]])
    # 10 mm sideways at 1000 mm with f = 100 px: 1 px for every point
    assert mspd(I3, T0 + _v(10.0, 0.0, 0.0), I3, T0, K, flat) == pytest.approx(1.0)
    # a half turn about the optical axis: the corner (20, 10) goes to (−20, −10), 100·√(40² + 20²)/1000 px
    assert mspd(_rz(math.pi), T0, I3, T0, K, flat) == pytest.approx(math.sqrt(40**2 + 20**2) / 10)
    S = np.eye(4)
    S[:3, :3] = _rz(math.pi)
    syms = symmetry_transforms(ObjectModel(name="plate", symmetries_discrete=(S,)))
    assert mspd(_rz(math.pi), T0, I3, T0, K, flat, syms) == pytest.approx(0.0, abs=1e-9)
    # an estimate reaching behind the camera has no projection
    assert mspd(I3, [0.0, 0.0, 5.0], I3, T0, K, flat + _v(0.0, 0.0, -10.0)) == math.inf


def test_add_and_add_s() -> None:
    square = np.array([[10.0, 10.0, 0.0], [-10.0, 10.0, 0.0], [-10.0, -10.0, 0.0], [10.0, -10.0, 0.0]])
    quarter = _rz(math.pi / 2)
    # each corner (radius 10√2) moves along the chord 10√2·√2 = 20, onto the next corner
    assert add(quarter, T0, I3, T0, square) == pytest.approx(20.0)
    assert add_s(quarter, T0, I3, T0, square) == pytest.approx(0.0, abs=1e-9)
    # a 1 mm shift: every point's nearest true point is its own, so both are 1
    assert add(I3, T0 + _v(1.0, 0, 0), I3, T0, square) == pytest.approx(1.0)
    assert add_s(I3, T0 + _v(1.0, 0, 0), I3, T0, square) == pytest.approx(1.0)


def test_point_errors_refuse_bad_arrays() -> None:
    with pytest.raises(InputError, match="R_e"):
        mssd(np.ones((3, 3)), T0, I3, T0, BOX)
    with pytest.raises(InputError, match="points"):
        mssd(I3, T0, I3, T0, np.zeros((0, 3)))
    with pytest.raises(InputError, match="symmetries"):
        mssd(I3, T0, I3, T0, BOX, np.zeros((0, 4, 4)))
    with pytest.raises(InputError, match="K must be a camera matrix"):
        mspd(I3, T0, I3, T0, np.eye(3) * -1, BOX)


# ============================================================================ VSD
# A 200 × 200 mm plate facing the camera (f = 100 px, 64 × 64 px): at 1000 mm its edges fall
# on pixel borders (31.5 ± 10), so it covers columns and rows 22..41 (400 px) exactly.
PLATE = DepthRenderer(
    np.array([[-100.0, -100.0, 0.0], [100.0, -100.0, 0.0], [100.0, 100.0, 0.0], [-100.0, 100.0, 0.0]]),
    np.array([[0, 1, 2], [0, 2, 3]]),
)
D_PLATE = 200.0 * math.sqrt(2.0)


def _scene_depth(occluder_cols: slice | None = None, occluder_depth: float = 500.0) -> np.ndarray:
    """The test depth (mm): the true plate at 1000 mm on a wall at 2000 mm, and an optional occluder."""
    depth = np.full((64, 64), 2000.0)
    depth[22:42, 22:42] = 1000.0
    if occluder_cols is not None:
        depth[:, occluder_cols] = occluder_depth
    return depth


def test_depth_renderer_covers_the_expected_pixels() -> None:
    D = PLATE.distance_image(I3, T0, K, (64, 64))
    mask = D > 0
    assert mask.sum() == 400 and mask[22:42, 22:42].all()
    # a distance, not a depth: at pixel (22, 22) the ray is longer than 1000 mm by √(1 + 2·0.095²)
    assert D[22, 22] == pytest.approx(1000.0 * math.sqrt(1 + 2 * 0.095**2), rel=1e-5)


def test_vsd_is_zero_for_the_true_pose_and_one_far_off() -> None:
    depth = _scene_depth()
    np.testing.assert_allclose(vsd(I3, T0, I3, T0, depth, K, PLATE, diameter=D_PLATE), 0.0)
    far = vsd(I3, T0 + _v(200.0, 0.0, 0.0), I3, T0, depth, K, PLATE, diameter=D_PLATE)
    np.testing.assert_allclose(far, 1.0)  # no pixel in common
    # in the image corner the rays are up to 8 % longer than the depth: the test depth must be
    # compared as distances too, or most of the true plate would lie more than δ behind itself
    corner = T0 + _v(200.0, 200.0, 0.0)  # columns and rows 42..61
    depth = np.full((64, 64), 2000.0)
    depth[42:62, 42:62] = 1000.0
    np.testing.assert_allclose(vsd(I3, corner, I3, corner, depth, K, PLATE, diameter=D_PLATE), 0.0)
    # 5 px to the left (columns 37..56): 300 px in common, 200 in one mask only, as in the centre
    left = corner - _v(50.0, 0.0, 0.0)
    np.testing.assert_allclose(vsd(I3, left, I3, corner, depth, K, PLATE, diameter=D_PLATE), 0.4)


def test_vsd_hand_computed_with_an_occluder() -> None:
    shifted = T0 + _v(50.0, 0.0, 0.0)  # 5 px right: columns 27..46
    # no occluder: 300 px in common at equal distance, 200 px in only one mask: 200 / 500
    e = vsd(I3, shifted, I3, T0, _scene_depth(), K, PLATE, diameter=D_PLATE)
    np.testing.assert_allclose(e, 0.4)
    # an occluder at 500 mm hides columns 22..31: V̄ = columns 32..41 (200 px), V̂ = 32..46
    # (300 px; 42..46 lie in front of the wall), so the union is 300 px and the intersection 200
    e = vsd(I3, shifted, I3, T0, _scene_depth(slice(22, 32)), K, PLATE, diameter=D_PLATE)
    np.testing.assert_allclose(e, 100 / 300)
    # the same columns without depth count as visible (BOP19): back to 200 / 500
    e = vsd(I3, shifted, I3, T0, _scene_depth(slice(22, 32), 0.0), K, PLATE, diameter=D_PLATE)
    np.testing.assert_allclose(e, 0.4)


def test_vsd_step_cost_per_tau() -> None:
    # 30 mm further away: the same 400 px (edges at 31.5 ± 9.71), hidden behind the measured plate
    # by more than δ = 15 mm, yet visible through V̄ ∩ X̂.  |D̂ − D̄| = 30 mm × ray length
    # (1 … 1.0099) against τ·d = 14.1, 28.3, 42.4 … mm: cost 1 for τ = 0.05, 0.10 only.
    e = vsd(I3, T0 + _v(0.0, 0.0, 30.0), I3, T0, _scene_depth(), K, PLATE, diameter=D_PLATE)
    np.testing.assert_allclose(e, [1.0, 1.0] + [0.0] * 8)
    # taus in mm: 29 and 31 straddle the differences except at the border rays (≤ 30.3 mm)
    e_mm = vsd(
        I3, T0 + _v(0.0, 0.0, 30.0), I3, T0, _scene_depth(), K, PLATE,
        diameter=D_PLATE, taus=[29.0, 31.0], normalized_by_diameter=False,
    )  # fmt: skip
    np.testing.assert_allclose(e_mm, [1.0, 0.0])


def test_vsd_refuses_bad_input() -> None:
    with pytest.raises(InputError, match="renderer must be a DepthRenderer"):
        vsd(I3, T0, I3, T0, _scene_depth(), K, object(), diameter=D_PLATE)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="depth_mm must be ≥ 0"):
        vsd(I3, T0, I3, T0, -_scene_depth(), K, PLATE, diameter=D_PLATE)
    with pytest.raises(InputError, match="diameter must be > 0"):
        vsd(I3, T0, I3, T0, _scene_depth(), K, PLATE, diameter=0.0)


# ============================================================================ matching
def test_match_poses_greedy_by_score() -> None:
    # two estimates of one instance: only the best-scored one counts, even if the other is closer
    assert match_poses([[5.0], [1.0]], [0.9, 0.5], 10.0).tolist() == [0, -1]
    # ... unless its error is not below the threshold
    assert match_poses([[20.0], [1.0]], [0.9, 0.5], 10.0).tolist() == [-1, 0]
    # each estimate takes the free instance with the lowest error
    assert match_poses([[1.0, 2.0], [1.5, 9.0]], [0.9, 0.8], 10.0).tolist() == [0, 1]
    assert match_poses([[1.5, 9.0], [1.0, 2.0]], [0.8, 0.9], 10.0).tolist() == [1, 0]
    # equal scores: file order; the threshold is strict
    assert match_poses([[1.0], [1.0]], [0.5, 0.5], 10.0).tolist() == [0, -1]
    assert match_poses([[10.0]], [1.0], 10.0).tolist() == [-1]


# ============================================================================ BOP19 on a simulated dataset
@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from mvrec.sim.sequence import run_simulate

    return run_simulate(
        "tabletop", frames=1, seed=0, out=tmp_path_factory.mktemp("bop") / "ds", width=320, height=240
    )


def _gt_rows(
    root: Path, *, dx_m: float = 0.0, score: float = 1.0, t_scale: float = 1.0, time: float = 0.25
) -> list[BopResult]:
    """The ground truth of every image as results (read straight from scene_gt.json, mm → m)."""
    rows = []
    for scene in sorted((root / "test").iterdir()):
        gt = json.loads((scene / "scene_gt.json").read_text())
        for im, entries in gt.items():
            for e in entries:
                T = np.eye(4)
                T[:3, :3] = np.reshape(e["cam_R_m2c"], (3, 3))
                T[:3, 3] = np.asarray(e["cam_t_m2c"]) / 1000.0 * t_scale
                T[0, 3] += dx_m
                rows.append(
                    BopResult(
                        scene_id=int(scene.name),
                        im_id=int(im),
                        obj_id=e["obj_id"],
                        score=score,
                        T_cam_obj=T,
                        time=time,
                    )
                )
    return rows


def _targets(root: Path) -> list[tuple[int, float]]:
    """(obj_id, diameter mm) of every instance with visib_fract ≥ 0.1."""
    info = json.loads((root / "models" / "models_info.json").read_text())
    out = []
    for scene in sorted((root / "test").iterdir()):
        gt = json.loads((scene / "scene_gt.json").read_text())
        vis = json.loads((scene / "scene_gt_info.json").read_text())
        for im, entries in gt.items():
            for e, v in zip(entries, vis[im], strict=True):
                if v["visib_fract"] >= 0.1:
                    out.append((e["obj_id"], info[str(e["obj_id"])]["diameter"]))
    return out


def test_ground_truth_scores_one(dataset: Path, tmp_path: Path) -> None:
    csv = tmp_path / "gt_ds-test.csv"
    write_bop19_csv(csv, _gt_rows(dataset))
    calls: list[tuple[int, int]] = []
    out = tmp_path / "scores_bop19.json"
    s = score_bop19(dataset, csv, out=out, progress=lambda d, n: calls.append((d, n)))
    for key in ("", "_vsd", "_mssd", "_mspd"):
        assert s[f"bop19_average_recall{key}"] == 1.0
    assert s["bop19_average_time_per_image"] == 0.25
    assert s["targets"] == len(_targets(dataset)) and s["estimates"] == len(_gt_rows(dataset))
    assert all(v["ar"] == 1.0 for v in s["per_object"].values())
    assert calls == [(1, 1)]
    assert json.loads(out.read_text()) == s


def test_shift_of_2cm_gives_the_hand_computed_mssd_recall(dataset: Path, tmp_path: Path) -> None:
    csv = tmp_path / "shift.csv"
    write_bop19_csv(csv, _gt_rows(dataset, dx_m=0.02))
    s = score_bop19(dataset, csv)
    # the models have no symmetries (textured), so MSSD is the shift, 20 mm, for every target;
    # it is correct at θ when 20 < θ·d
    targets = _targets(dataset)
    expected = [sum(th * d > 20.0 for _, d in targets) / len(targets) for th in MSSD_THETAS]
    np.testing.assert_allclose(list(s["recall_mssd"].values()), expected)
    assert s["bop19_average_recall_mssd"] == pytest.approx(np.mean(expected))
    assert 0.0 < s["bop19_average_recall_vsd"] < 1.0 and 0.0 < s["bop19_average_recall_mspd"] < 1.0
    # and per object: the small cup (d ≈ 112 mm) is right from θ = 0.2 on, 7 of 10 thresholds
    per = s["per_object"]
    for o, d in targets:
        assert per[str(o)]["ar_mssd"] == pytest.approx(sum(th * d > 20.0 for th in MSSD_THETAS) / 10)
    # MSPD: a sideways shift moves a point's image by fx·20/z, most for the nearest vertex; the
    # thresholds are 5 … 50 px × 320/640
    e_px = _shift_px(dataset, 20.0)
    expected = [sum(e < th * 320 / 640 for e in e_px) / len(e_px) for th in MSPD_THETAS_PX]
    np.testing.assert_allclose(list(s["recall_mspd"].values()), expected)


def _shift_px(root: Path, dx_mm: float) -> list[float]:
    """MSPD of every target under a sideways shift of dx_mm: fx·dx / (nearest vertex depth)."""
    out = []
    for scene in sorted((root / "test").iterdir()):
        gt = json.loads((scene / "scene_gt.json").read_text())
        vis = json.loads((scene / "scene_gt_info.json").read_text())
        cams = json.loads((scene / "scene_camera.json").read_text())
        for im, entries in gt.items():
            fx = cams[im]["cam_K"][0]
            for e, v in zip(entries, vis[im], strict=True):
                if v["visib_fract"] >= 0.1:
                    pts = read_ply_mesh(root / "models" / f"obj_{e['obj_id']:06d}.ply").vertices
                    z = pts @ np.reshape(e["cam_R_m2c"], (3, 3))[2] + e["cam_t_m2c"][2]
                    out.append(fx * dx_mm / float(z.min()))
    return out


def test_only_the_best_scored_estimates_count(dataset: Path, tmp_path: Path) -> None:
    objs = [2, 3]  # two objects keep this quick
    good, far = _gt_rows(dataset, score=0.5), _gt_rows(dataset, dx_m=1.0, score=0.9)
    csv = tmp_path / "two.csv"
    write_bop19_csv(csv, good + far)
    s = score_bop19(dataset, csv, obj_ids=objs)
    # one instance each: only the top-scored estimate (the far one) is scored
    assert s["bop19_average_recall"] == 0.0 and s["estimates_scored"] == s["targets"] == 2
    write_bop19_csv(csv, [*_gt_rows(dataset, score=0.95), *far])
    assert score_bop19(dataset, csv, obj_ids=objs)["bop19_average_recall"] == 1.0


def test_targets_file_and_selection(dataset: Path, tmp_path: Path) -> None:
    csv = tmp_path / "gt.csv"
    write_bop19_csv(csv, _gt_rows(dataset, time=-1.0))
    # a targets file listing one object of image 0 with two instances where the image has one
    targets = tmp_path / "test_targets_bop19.json"
    targets.write_text(json.dumps([{"scene_id": 1, "im_id": 0, "obj_id": 3, "inst_count": 2}]))
    s = score_bop19(dataset, csv, targets=targets)
    assert s["targets"] == 2 and s["bop19_average_recall"] == 0.5
    assert s["bop19_average_time_per_image"] == -1.0  # unknown times, as BOP reports them
    assert score_bop19(dataset, csv, obj_ids=[3], scene_ids=[1])["targets"] == 1


def _expect(dataset: Path, tmp_path: Path, rows: list[BopResult], match: str, **kw: object) -> None:
    csv = tmp_path / "bad.csv"
    write_bop19_csv(csv, rows)
    with pytest.raises(InputError, match=match):
        score_bop19(dataset, csv, **kw)  # type: ignore[arg-type]


def test_bad_rows_name_the_row(dataset: Path, tmp_path: Path) -> None:
    row = _gt_rows(dataset)[0]

    def moved(**kw: int) -> BopResult:
        return BopResult(
            scene_id=kw.get("scene_id", row.scene_id),
            im_id=kw.get("im_id", row.im_id),
            obj_id=kw.get("obj_id", row.obj_id),
            score=1.0,
            T_cam_obj=row.T_cam_obj,
        )

    _expect(dataset, tmp_path, [row, moved(scene_id=7)], r"bad.csv: row 2 \(scene_id 7.*has no scene 7")
    _expect(dataset, tmp_path, [moved(im_id=5)], r"row 1 .*scene 1 has no image 5 \(its images are 0..0\)")
    _expect(dataset, tmp_path, [moved(obj_id=99)], r"row 1 .*obj_id 99 has no model")


def test_t_in_metres_is_refused(dataset: Path, tmp_path: Path) -> None:
    # file t values 1000 × too small: what a writer that forgot metres → mm gives
    _expect(dataset, tmp_path, _gt_rows(dataset, t_scale=1e-3), r"t looks like metres.*multiply t by 1000")


def test_bad_files_and_selections(dataset: Path, tmp_path: Path) -> None:
    csv = tmp_path / "gt.csv"
    write_bop19_csv(csv, _gt_rows(dataset))
    with pytest.raises(InputError, match="results file not found"):
        score_bop19(dataset, tmp_path / "none.csv")
    with pytest.raises(InputError, match="BOP dataset folder not found"):
        score_bop19(tmp_path / "nowhere", csv)
    with pytest.raises(InputError, match="split folder 'val' not found"):
        score_bop19(dataset, csv, split="val")
    with pytest.raises(InputError, match=r"obj_ids: \[42\] are not in"):
        score_bop19(dataset, csv, obj_ids=[42])
    with pytest.raises(InputError, match="scores must be the dict"):
        write_scores({"x": 1}, tmp_path / "s.json")


def test_barely_visible_instances_are_no_targets(dataset: Path, tmp_path: Path) -> None:
    copy = tmp_path / "ds"
    shutil.copytree(dataset, copy)
    info_path = copy / "test" / "000001" / "scene_gt_info.json"
    info = json.loads(info_path.read_text())
    info["0"][2]["visib_fract"] = 0.09  # below BOP's 0.1
    info_path.write_text(json.dumps(info))
    csv = tmp_path / "gt.csv"
    write_bop19_csv(csv, _gt_rows(copy))
    s = score_bop19(copy, csv)
    # one target less; its (correct) estimate is matched but counted neither way
    assert s["targets"] == len(_targets(dataset)) - 1 and s["bop19_average_recall"] == 1.0


def test_a_match_to_a_barely_visible_instance_is_no_hit(dataset: Path, tmp_path: Path) -> None:
    # make the distractor can (entry 8) a second, barely visible instance of the can (obj 3)
    copy = tmp_path / "ds"
    shutil.copytree(dataset, copy)
    scene = copy / "test" / "000001"
    gt, info = (
        json.loads((scene / "scene_gt.json").read_text()),
        json.loads((scene / "scene_gt_info.json").read_text()),
    )
    assert [gt["0"][k]["obj_id"] for k in (6, 8)] == [3, 9]
    gt["0"][8]["obj_id"] = 3
    info["0"][8]["visib_fract"] = 0.05
    (scene / "scene_gt.json").write_text(json.dumps(gt))
    (scene / "scene_gt_info.json").write_text(json.dumps(info))
    rows = [r for r in _gt_rows(copy, score=0.5) if r.obj_id == 3]  # entries 6 and 8, in file order
    hidden = dataclasses.replace(rows[1], score=0.9)
    csv = tmp_path / "can.csv"
    write_bop19_csv(csv, [rows[0], hidden])
    s = score_bop19(copy, csv, obj_ids=[3])
    # one target, so one estimate is scored: the better-scored one, which matches the hidden can
    assert s["targets"] == 1 and s["estimates_scored"] == 1 and s["bop19_average_recall"] == 0.0
    write_bop19_csv(csv, [dataclasses.replace(rows[0], score=0.95), hidden])
    assert score_bop19(copy, csv, obj_ids=[3])["bop19_average_recall"] == 1.0


def test_wrong_depth_scale_is_refused(dataset: Path, tmp_path: Path) -> None:
    copy = tmp_path / "ds"
    shutil.copytree(dataset, copy)
    cams_path = copy / "test" / "000001" / "scene_camera.json"
    cams = json.loads(cams_path.read_text())
    for c in cams.values():
        c["depth_scale"] = 1.0  # the PNGs hold 0.1 mm units
    cams_path.write_text(json.dumps(cams))
    csv = tmp_path / "gt.csv"
    write_bop19_csv(csv, _gt_rows(copy))
    with pytest.raises(
        InputError, match=r"depth/000000.png: .*depth_scale .* looks wrong: expected about 0.1"
    ):
        score_bop19(copy, csv, obj_ids=[2])


def test_models_info_is_parsed_once_per_run(
    dataset: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # score_bop19 read the models with read_bop_models, which parses models_info.json, and then
    # parsed the file again for the diameters; it now takes them from the one parse.
    csv = tmp_path / "gt.csv"
    write_bop19_csv(csv, _gt_rows(dataset))
    reads: list[str] = []
    read_text = Path.read_text

    def counted(self: Path, *args: object, **kw: object) -> str:
        reads.append(self.name)
        return read_text(self, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(Path, "read_text", counted)
    assert score_bop19(dataset, csv, obj_ids=[2])["bop19_average_recall"] == 1.0
    assert reads.count("models_info.json") == 1
    assert reads.count("scene_gt.json") == reads.count("scene_camera.json") == 1


def _edited(dataset: Path, tmp_path: Path, name: str, edit: object) -> Path:
    """A copy of ``dataset`` whose file ``name`` of scene 1 (or of models/) is edited; its path."""
    copy = tmp_path / "ds"
    shutil.copytree(dataset, copy)
    path = copy / ("models" if name == "models_info.json" else "test/000001") / name
    data = json.loads(path.read_text())
    path.write_text(edit(data) if callable(edit) else edit)  # type: ignore[operator]
    return path


def _set(key: str, value: object, entry: int | None = 0) -> object:
    def edit(data: dict) -> str:
        target = data["0"] if entry is None else data["0"][entry]
        target[key] = value
        return json.dumps(data)

    return edit


@pytest.mark.parametrize(
    ("name", "edit", "match"),
    [
        ("scene_camera.json", _set("cam_K", [1.0] * 8, None), r"image 0: cam_K must have 9 values; got 8"),
        ("scene_camera.json", _set("cam_K", [500.0, 0, 160, 0, -500.0, 120, 0, 0, 1], None), "fx, fy > 0"),
        ("scene_camera.json", _set("depth_scale", -1, None), r"image 0: depth_scale must be > 0"),
        ("scene_camera.json", "[]", r"must be a JSON object keyed by image id; got list"),
        ("scene_gt.json", _set("cam_R_m2c", [2.0] * 9), r"image 0\W+entry 0: cam_R_m2c is not a rotation"),
        (
            "scene_gt.json",
            _set("cam_t_m2c", "far"),
            r"image 0\W+entry 0: cam_t_m2c must be a list of 3 numbers",
        ),
        ("scene_gt.json", _set("obj_id", 0), r"image 0\W+entry 0: obj_id must be an integer ≥ 1"),
        (
            "scene_gt.json",
            lambda d: json.dumps({"x": d["0"]}),
            r"keys must be integer image ids \(digits 0-9 only\); got 'x'",
        ),
        ("scene_gt.json", lambda d: json.dumps({"1": d["0"]}), r"image 0\W+listed in scene_camera.json"),
        ("scene_gt_info.json", _set("visib_fract", 1.5), r"image 0\W+entry 0: visib_fract must .*\[0, 1\]"),
        ("scene_gt_info.json", lambda d: json.dumps({"0": d["0"][:-1]}), r"image 0: .*entries"),
    ],
)
def test_bad_scene_files_name_the_file_and_the_entry(
    dataset: Path, tmp_path: Path, name: str, edit: object, match: str
) -> None:
    path = _edited(dataset, tmp_path, name, edit)
    csv = tmp_path / "gt.csv"
    write_bop19_csv(csv, _gt_rows(dataset))
    with pytest.raises(InputError, match=match) as info:
        score_bop19(path.parents[2], csv)
    assert str(info.value).startswith(f"{path}: "), str(info.value)


def test_an_image_listed_twice_is_refused(dataset: Path, tmp_path: Path) -> None:
    # "0" and "00" are one image id: score_bop19 scored against whichever came last and dropped
    # the other without a word (read_bop_scene refused the file)
    def twice(d: dict) -> str:
        moved = json.loads(json.dumps(d["0"]))
        moved[0]["cam_t_m2c"][0] += 100.0
        return json.dumps({"0": d["0"], "00": moved})

    path = _edited(dataset, tmp_path, "scene_gt.json", twice)
    csv = tmp_path / "gt.csv"
    write_bop19_csv(csv, _gt_rows(dataset))
    with pytest.raises(InputError, match="lists image id 0 twice") as info:
        score_bop19(path.parents[2], csv)
    assert str(info.value).startswith(f"{path}: ")


def test_a_model_without_a_diameter_is_refused(dataset: Path, tmp_path: Path) -> None:
    def no_diameter(d: dict) -> str:
        del d["2"]["diameter"]
        return json.dumps(d)

    path = _edited(dataset, tmp_path, "models_info.json", no_diameter)
    csv = tmp_path / "gt.csv"
    write_bop19_csv(csv, _gt_rows(dataset))
    with pytest.raises(InputError, match=r"obj_id 2: diameter must be a number > 0 \(mm\); got None"):
        score_bop19(path.parents[1], csv)
