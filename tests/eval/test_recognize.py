"""Real-data checks of single-view recognition (issue 6) and the ``recognize`` command.

Every check moves the model first by seeded random rigid motions, so that a method that only
works because the stored model sits near the scene's frame fails here (issue 6, DESIGN §4.2).
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from mvrec.data import ObjectModel, read_pcd, write_pcd
from mvrec.data.ply import read_ply_cloud, read_ply_mesh
from mvrec.data.scan_conf import read_scan_conf
from mvrec.data.v4r import read_anno
from mvrec.errors import ConfigError, InputError
from mvrec.eval.recognize import (
    RecognizeConfig,
    analyse_scene,
    detections_from_result,
    load_scene_cloud,
    recognize_scene,
    run_recognize,
)
from mvrec.geometry import PointCloud, TriangleMesh, invert, rotation_error
from mvrec.perception.geometric_consistency import GroupingConfig
from mvrec.perception.local_features import FrontEndConfig
from mvrec.perception.local_recognition import LocalRecognitionConfig
from mvrec.perception.verification import VerificationConfig
from mvrec.pipelines.feature_database import CloudModel, build_feature_database, models_from_folder


def _motion(seed: int, spread: float = 1.0) -> np.ndarray:
    """A random rigid motion: uniform rotation, translation uniform in ±spread metres."""
    rng = np.random.default_rng(seed)
    M = np.eye(4)
    M[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    M[:3, 3] = rng.uniform(-spread, spread, 3)
    return M


def _moved(points: np.ndarray, M: np.ndarray) -> np.ndarray:
    return np.asarray(points) @ M[:3, :3].T + M[:3, 3]


# ============================================================================ PCL milk carton
MILK = "pcl_milk_recognition"


@pytest.fixture(scope="module")
def milk(data_dir: Path) -> dict:
    root = data_dir / MILK
    model = read_pcd(root / "milk_model.pcd")
    cloud = read_pcd(root / "milk_cartoon_all_small_clorox.pcd")
    segment = read_pcd(root / "milk_scene_segment.pcd").points
    cfg = RecognizeConfig()
    return {
        "model": model,
        "cloud": cloud,
        "segment": cKDTree(segment),
        "analysis": analyse_scene(cloud, config=cfg),
        "config": cfg,
    }


def _milk_fraction(milk: dict, model_points: np.ndarray, T_cam_obj: np.ndarray) -> float:
    """Fraction of model points that the pose puts within 1 cm of the carton's scene points."""
    d, _ = milk["segment"].query(_moved(model_points, T_cam_obj))
    return float(np.mean(d <= 0.01))


@pytest.mark.data
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_milk_found_once_under_random_motion(milk: dict, seed: int) -> None:
    M = _motion(seed)
    pts = _moved(milk["model"].points, M)
    model = CloudModel(name="milk", cloud=PointCloud(points=pts, colors=milk["model"].colors))
    db = build_feature_database([model], config=milk["config"].front_end)
    result = recognize_scene(db, milk["analysis"], config=milk["config"], rng=seed)
    found = result.accepted
    assert len(found) == 1, [(h.model, h.score) for h in found]
    assert _milk_fraction(milk, pts, found[0].T_cam_obj) >= 0.8
    assert 0.0 < found[0].score <= 1.0
    # the painted (uniform blue) model colour says nothing: the colour term must be off, and said
    assert any("uniform colour" in n for n in result.notes)


@pytest.mark.data
def test_min_confidence_rejects_detections_and_says_why(milk: dict) -> None:
    M = _motion(1)
    pts = _moved(milk["model"].points, M)
    model = CloudModel(name="milk", cloud=PointCloud(points=pts, colors=milk["model"].colors))
    db = build_feature_database([model], config=milk["config"].front_end)
    found = recognize_scene(db, milk["analysis"], config=milk["config"], rng=1).accepted
    assert len(found) == 1 and found[0].score < 1.0
    strict = dataclasses.replace(milk["config"], min_confidence=found[0].score + 1e-6)
    result = recognize_scene(db, milk["analysis"], config=strict, rng=1)
    assert result.accepted == ()
    (rejected,) = [h for h in result.hypotheses if "min_confidence" in h.reason]
    assert rejected.verified is False and rejected.score == pytest.approx(found[0].score)
    assert detections_from_result(result) == []


def test_recognize_config_checks_its_thresholds() -> None:
    with pytest.raises(ConfigError, match="min_confidence"):
        RecognizeConfig(min_confidence=1.5)
    with pytest.raises(ConfigError, match="nms_fraction"):
        RecognizeConfig(nms_fraction=0.0)


@pytest.mark.data
def test_run_recognize_writes_json_and_anno(milk: dict, data_dir: Path, tmp_path: Path) -> None:
    M = _motion(7)
    pts = _moved(milk["model"].points, M)
    models = tmp_path / "models"
    models.mkdir()
    write_pcd(models / "milk.pcd", PointCloud(points=pts, colors=milk["model"].colors))
    out = tmp_path / "det.json"
    anno = tmp_path / "det.anno"
    seen: list[tuple[int, int]] = []
    res = run_recognize(
        models,
        data_dir / MILK / "milk_cartoon_all_small_clorox.pcd",
        json_out=out,
        anno_out=anno,
        progress=lambda i, n: seen.append((i, n)),
    )
    on_disk = json.loads(out.read_text())
    assert set(on_disk) == {"detections"}
    assert on_disk["detections"] == res["detections"]
    assert [d["model"] for d in on_disk["detections"]] == ["milk"]
    det = on_disk["detections"][0]
    T = np.array(det["pose"])
    assert T.shape == (4, 4) and 0.0 < det["confidence"] <= 1.0
    # written float32 → the fraction is checked on the points as stored
    stored = read_pcd(models / "milk.pcd").points
    assert _milk_fraction(milk, stored, T) >= 0.8
    entries = read_anno(anno)
    assert [e.name for e in entries] == ["milk"]
    np.testing.assert_allclose(entries[0].T_cam_obj, T, atol=1e-9)
    assert seen and seen[-1] == (2, 2)
    # the same detection under a stricter min_confidence: nothing reported, and a note says
    # what was dropped (the CLI printed only "no known object found")
    strict = RecognizeConfig(min_confidence=min(1.0, det["confidence"] + 1e-6))
    res = run_recognize(models, data_dir / MILK / "milk_cartoon_all_small_clorox.pcd", config=strict)
    assert res["detections"] == []
    assert any(
        n.startswith(
            f"1 verified detection under min_confidence {strict.min_confidence:g} dropped (the best: milk at"
        )
        for n in res["notes"]
    ), res["notes"]


def test_run_recognize_nothing_found_gives_empty_list(milk: dict, tmp_path: Path) -> None:
    # a model that is not in the scene: a small sphere-like blob far from anything known
    rng = np.random.default_rng(0)
    v = rng.normal(size=(3000, 3))
    v = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True)
    models = tmp_path / "models"
    models.mkdir()
    write_pcd(models / "ball.pcd", PointCloud(points=v))
    scene = tmp_path / "scene.pcd"
    # a plane seen from 1 m: nothing ball-shaped in it
    g = np.stack(np.meshgrid(np.linspace(-0.3, 0.3, 120), np.linspace(-0.3, 0.3, 120)), -1).reshape(-1, 2)
    write_pcd(scene, PointCloud(points=np.column_stack([g, np.full(len(g), 1.0)])))
    out = tmp_path / "det.json"
    res = run_recognize(models, scene, json_out=out)
    assert res["detections"] == []
    assert json.loads(out.read_text()) == {"detections": []}


def test_scene_in_millimetres_is_read_in_metres(tmp_path: Path) -> None:
    pts = np.random.default_rng(0).uniform(-100.0, 100.0, (20, 3))
    vp = np.array([10.0, 20.0, 30.0, 1.0, 0.0, 0.0, 0.0])
    write_pcd(tmp_path / "s.pcd", PointCloud(points=pts, viewpoint=vp), data="ascii")
    cloud = load_scene_cloud(tmp_path / "s.pcd", units="mm")
    np.testing.assert_allclose(cloud.points, pts * 1e-3, rtol=1e-6)
    np.testing.assert_allclose(cloud.viewpoint[:3], [0.01, 0.02, 0.03])
    # Read as metres, the same file would be a scene 300 m across: the units are named.
    with pytest.raises(InputError, match=r"the scene is \d+ m across.*--units mm"):
        load_scene_cloud(tmp_path / "s.pcd")
    write_pcd(tmp_path / "m.pcd", PointCloud(points=pts * 1e-3))  # metres, read as millimetres
    with pytest.raises(InputError, match=r"mvrec recognize --scene-units m; or drop --units mm"):
        load_scene_cloud(tmp_path / "m.pcd", units="mm")
    np.testing.assert_allclose(load_scene_cloud(tmp_path / "m.pcd").points, pts * 1e-3, rtol=1e-6)


def test_a_scene_beyond_the_distance_filter_says_so() -> None:
    # An organised camera cloud 4 m away: the 2.5 m filter (§III-C) empties it, and the note says so.
    v, u = np.mgrid[0:30, 0:40].astype(float)
    z = np.full(v.shape, 4.0)
    organised = np.stack([(u - 20) * z / 50, (v - 15) * z / 50, z], axis=-1)
    notes = analyse_scene(PointCloud(points=organised), viewpoint=(0.0, 0.0, 0.0)).notes
    assert any("farther than the 2.5 m distance filter" in n and "4.00 m" in n for n in notes), notes


def test_the_notes_do_not_count_sift_keypoints_that_recognize_never_detects() -> None:
    # `mvrec recognize` printed "note: 0 SIFT keypoints, N uniform 3-D keypoints" for every
    # scene, an organised coloured Kinect cloud too: its front end has no SIFT by design (a file
    # has no image), so the count read as a failure and told nothing.
    v, u = np.mgrid[0:60, 0:80].astype(float)
    z = 1.0 + 0.1 * np.sin(u / 7.0) * np.cos(v / 5.0)
    organised = np.stack([(u - 40) * z / 100, (v - 30) * z / 100, z], axis=-1)
    colours = np.random.default_rng(0).integers(0, 256, (60, 80, 3), dtype=np.uint8)
    cloud = PointCloud(points=organised, colors=colours)
    analysis = analyse_scene(cloud, viewpoint=(0.0, 0.0, 0.0))
    assert len(analysis.view.features) > 0
    assert not any("SIFT" in n or "keypoints" in n for n in analysis.notes), analysis.notes
    # A front end configured with SIFT keeps the front end's notes: SIFT off, and the counts.
    with_sift = RecognizeConfig(front_end=FrontEndConfig(descriptors=("sift", "shot")))
    notes = analyse_scene(cloud, viewpoint=(0.0, 0.0, 0.0), config=with_sift).notes
    assert any(n.startswith("0 SIFT keypoints, ") for n in notes), notes


@pytest.mark.data
def test_colour_note_only_when_a_models_colour_went_unused(milk: dict, data_dir: Path) -> None:
    # The Kinect scene without its colours, and the carton cut out of it as the model, with and
    # without colour: "scene has no colour: colour term of verification off" is said when the
    # model has colour (its score was measured without it), and for a colourless model nothing
    # is said about colour (the front end's "no colour: colour terms off" repeated it for every
    # scene without colour, a laser scan's too).
    plain = PointCloud(points=milk["cloud"].points)
    analysis = analyse_scene(plain, config=milk["config"])
    segment = read_pcd(data_dir / MILK / "milk_scene_segment_color.pcd")
    M = _motion(5)
    for colors in (segment.colors, None):
        model = CloudModel(name="carton", cloud=PointCloud(points=_moved(segment.points, M), colors=colors))
        db = build_feature_database([model], config=milk["config"].front_end)
        result = recognize_scene(db, analysis, config=milk["config"], rng=0)
        assert [h.model for h in result.accepted] == ["carton"]
        colour_notes = [n for n in result.notes if "colour" in n]
        if colors is None:
            assert colour_notes == [], result.notes
        else:
            assert colour_notes == ["scene has no colour: colour term of verification off"], result.notes


@pytest.mark.data
def test_a_laser_scan_gets_no_note_about_what_every_scan_lacks(data_dir: Path) -> None:
    # `mvrec recognize` on a Stanford bunny scan printed "unorganised cloud: no distance filter
    # (no optical axis)" and "no colour: colour terms off": a scan is unorganised and has no
    # colour, and neither changed anything (the cloud is used whole; colour is verification's,
    # which says so itself when it matters).
    scan = read_ply_cloud(data_dir / BUNNY / "data" / "bun090.ply").finite()
    notes = analyse_scene(scan, viewpoint=SCANNER).notes
    assert not any("distance filter" in n or "colour" in n for n in notes), notes


@pytest.mark.data
def test_hypotheses_dropped_for_another_models_detection_are_named(milk: dict, data_dir: Path) -> None:
    # The milk carton cut out of the scene twice, with and without colour, as two models: both
    # explain the same scene points, verification keeps one, and the user saw one detection
    # without a word about the other.  The note names it and the one reported.
    M = _motion(3)
    models = []
    for name in ("milk_scene_segment", "milk_scene_segment_color"):
        seg = read_pcd(data_dir / MILK / f"{name}.pcd")
        models.append(
            CloudModel(name=name, cloud=PointCloud(points=_moved(seg.points, M), colors=seg.colors))
        )
    db = build_feature_database(models, config=milk["config"].front_end)
    result = recognize_scene(db, milk["analysis"], config=milk["config"], rng=0)
    (winner,) = result.accepted
    (other,) = {m.name for m in models} - {winner.model}
    (dropped,) = [h for h in result.hypotheses if h.model == other]
    assert dropped.verified is False and dropped.reason.startswith("not in the best consistent subset")
    expected = (
        f"a hypothesis of {other} (confidence {dropped.score:.3f}) explained the same scene points as "
        f"{winner.model} and was not reported: of hypotheses of different models on the same points, "
        "verification keeps one"
    )
    assert expected in result.notes, result.notes
    # one model alone: nothing of the kind
    alone = build_feature_database(models[:1], config=milk["config"].front_end)
    notes = recognize_scene(alone, milk["analysis"], config=milk["config"], rng=0).notes
    assert not any("explained the same scene points" in n for n in notes), notes


def _blob(tmp_path: Path, name: str, size: float, seed: int) -> None:
    """A cloud of random points in a cube ``size`` metres on a side, as ``name.pcd``."""
    pts = np.random.default_rng(seed).uniform(0.0, size, (200, 3))
    write_pcd(tmp_path / f"{name}.pcd", PointCloud(points=pts))


def test_a_scene_among_the_models_is_warned_about(tmp_path: Path) -> None:
    # A 2 m scene cloud left in a folder of 20 cm objects was trained as a model without a word
    # (it lies inside the 5 mm – 10 m of the size check).  Over 1 m and over 3 × the median of
    # the others, it is named, with its size; nothing is refused.
    for i in range(3):
        _blob(tmp_path, f"object{i}", 0.12, i)  # 0.21 m across
    _blob(tmp_path, "room", 1.2, 9)  # 2.1 m across
    with pytest.warns(UserWarning, match=r"room\.pcd: this model is 2\.\d\d m across .* the other 3 models"):
        models = models_from_folder(tmp_path)
    assert [m.name for m in models] == ["object0", "object1", "object2", "room"]
    # Large models among large ones (furniture, or scenes alone) are left alone.
    for i in range(3):
        (tmp_path / f"object{i}.pcd").unlink()
    _blob(tmp_path, "table", 0.6, 4)  # 1.04 m across: the room is 2 × that
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert [m.name for m in models_from_folder(tmp_path)] == ["room", "table"]


@pytest.mark.data
def test_the_scene_warning_spares_the_real_models_and_names_a_real_scene(
    data_dir: Path, tmp_path: Path
) -> None:
    # All the object models of the test data in one folder (milk carton and its cut-outs, bunny
    # scans and meshes, PCL face templates, YCB meshes written as PLY: 0.13-0.34 m across) draw
    # no warning; the smallest real scene (an mOSD table top, 1.33 m across, its longest side
    # under 1 m) beside the milk models, the largest of them, does.
    import shutil

    from mvrec.data.obj import read_obj
    from mvrec.data.ply import write_ply

    everything = tmp_path / "all"
    everything.mkdir()
    for name in ("milk_model", "milk_scene_segment", "milk_scene_segment_color"):
        shutil.copy(data_dir / MILK / f"{name}.pcd", everything)
    for f in (data_dir / BUNNY).rglob("*.ply"):
        shutil.copy(f, everything)
    for f in (data_dir / "pcl_kinect_frames" / "template_alignment").glob("object_template_*.pcd"):
        shutil.copy(f, everything)
    for d in sorted((data_dir / "ycb_video_meshes_subset").iterdir()):
        if d.is_dir():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # missing texture images (PROVENANCE.md)
                write_ply(everything / f"{d.name}.ply", read_obj(d / "textured_simple_reoriented.obj"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(models_from_folder(everything)) == 29
    milk_and_scene = tmp_path / "milk"
    milk_and_scene.mkdir()
    for name in ("milk_model", "milk_scene_segment", "milk_scene_segment_color"):
        shutil.copy(data_dir / MILK / f"{name}.pcd", milk_and_scene)
    shutil.copy(data_dir / "osd_mosd_subset" / "test" / "test0.pcd", milk_and_scene)
    with pytest.warns(
        UserWarning, match=r"test0\.pcd: this model is 1\.33 m across .*0\.34 m\): is it a scene"
    ):
        models_from_folder(milk_and_scene)


def test_run_recognize_bad_input(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="models folder not found"):
        run_recognize(tmp_path / "nope", tmp_path / "scene.pcd")
    (tmp_path / "m").mkdir()
    write_pcd(tmp_path / "m" / "a.pcd", PointCloud(points=np.random.default_rng(0).normal(size=(50, 3))))
    (tmp_path / "scene.xyz").write_text("0 0 0\n")
    with pytest.raises(InputError, match=r"\.pcd or \.ply"):
        run_recognize(tmp_path / "m", tmp_path / "scene.xyz")
    with pytest.raises(InputError, match="units"):
        run_recognize(tmp_path / "m", tmp_path / "scene.xyz", units="cm")


# ============================================================================ Stanford bunny
BUNNY = "stanford_bunny_scans"
SCANNER = (0.0, 0.0, 1.0)
"""The Cyberware scanner looks at the bunny from +z in every scan frame: normals oriented to
(0, 0, 1) agree in sign with the outward normals of the registered reconstruction for 97 % of
the points of all ten scans (checked here); the PLY files carry no viewpoint."""

# The bunny is 15 cm across: V4R's 2 cm keypoint spacing would leave ~80 keypoints on it, so
# the bunny checks sample keypoints every 1 cm with a 3 cm SHOT support, at 3 mm resolution,
# and accept clusters of 5 correspondences (the paper's setting for the small Willow objects;
# with 7, ear_back failed for two of three motions).
BUNNY_CONFIG = RecognizeConfig(
    front_end=FrontEndConfig(
        descriptors=("shot",),
        uniform_leaf=0.01,
        support_radius=0.03,
        cloud_resolution=0.003,
        normal_radius=0.009,
    ),
    recognition=LocalRecognitionConfig(
        grouping=GroupingConfig(min_cluster_size=5), verification=VerificationConfig(resolution=0.003)
    ),
)


@pytest.fixture(scope="module")
def bunny(data_dir: Path) -> dict:
    root = data_dir / BUNNY
    conf = read_scan_conf(root / "data" / "bun.conf")
    scans = {}
    for name in conf.T_world_scan:
        cloud = read_ply_cloud(root / "data" / name).finite()
        scans[name] = analyse_scene(cloud, viewpoint=SCANNER, config=BUNNY_CONFIG)
    return {"conf": conf, "scans": scans, "root": root}


def _errors(T_est: np.ndarray, T_gt: np.ndarray, centroid: np.ndarray) -> tuple[float, float]:
    """Rotation error (degrees) and translation error at the model centroid (metres; V4R's
    recognition-rate definition, research/anchors.md §1.7)."""
    rot = np.degrees(rotation_error(T_est, T_gt))
    trans = float(np.linalg.norm(_moved(centroid[None], T_est) - _moved(centroid[None], T_gt)))
    return rot, trans


def _bunny_passes(bunny: dict, db, T_world_model: np.ndarray, skip: str | None) -> dict[str, bool]:
    centroid = np.asarray(db.clouds["bunny"].points).mean(axis=0)
    out = {}
    for name, analysis in bunny["scans"].items():
        if name == skip:
            continue
        result = recognize_scene(db, analysis, config=BUNNY_CONFIG, rng=0)
        found = result.accepted
        T_gt = invert(bunny["conf"].T_world_scan[name]) @ T_world_model  # T_scan_model
        ok = len(found) == 1
        if ok:
            rot, trans = _errors(found[0].T_cam_obj, T_gt, centroid)
            ok = rot <= 5.0 and trans <= 0.01
        out[name] = ok
        assert all(d["model"] == "bunny" for d in detections_from_result(result))
    return out


@pytest.mark.data
@pytest.mark.parametrize("seed", [11, 12])
def test_bunny_reconstruction_found_in_every_scan(bunny: dict, seed: int) -> None:
    import open3d as o3d

    M = _motion(seed, spread=0.5)
    mesh = read_ply_mesh(bunny["root"] / "reconstruction" / "bun_zipper.ply")
    V = _moved(mesh.vertices, M)
    om = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(np.array(mesh.triangles))
    )
    om.compute_vertex_normals()  # outward: the zipper mesh is consistently wound (volume > 0)
    model = CloudModel(name="bunny", cloud=PointCloud(points=V, normals=np.asarray(om.vertex_normals)))
    db = build_feature_database([model], config=BUNNY_CONFIG.front_end)
    passes = _bunny_passes(bunny, db, invert(M), skip=None)
    assert all(passes.values()), passes


BUN000_PASSES = 4
"""Scans (of 9) in which scan bun000 as the model is found within 5° / 1 cm: measured 5 / 6 / 4
/ 4 / 5 for motion seeds 21–25 (the test uses 21) since ``RecognizeConfig.nms_fraction`` drops a
second, flipped instance 4 cm from the right one in bun090 (seed 22); 5 / 5 / 4 / 4 / 5 before,
since ICP is registered about where the model starts (6 / 4 / 4 / 4 / 4 before that; grouping
seeds by degree; 4 / 6 / 4 / 4 / 4 by descriptor distance), so the floor is 4.  bun180, top2 and ear_back, which see little of what bun000
sees, failed for every seed."""


@pytest.mark.data
def test_bunny_scan_as_model_partial_overlap(bunny: dict) -> None:
    M = _motion(21, spread=0.5)
    scan = read_ply_cloud(bunny["root"] / "data" / "bun000.ply").finite()
    model = CloudModel(
        name="bunny",
        cloud=PointCloud(points=_moved(scan.points, M)),
        viewpoint=_moved(np.array([SCANNER]), M)[0],  # the scanner, moved with the scan
    )
    db = build_feature_database([model], config=BUNNY_CONFIG.front_end)
    T_world_model = bunny["conf"].T_world_scan["bun000.ply"] @ invert(M)
    passes = _bunny_passes(bunny, db, T_world_model, skip="bun000.ply")
    print(f"bun000 as the model: {sum(passes.values())}/9 scans pass", passes)
    assert sum(passes.values()) >= BUN000_PASSES, passes


@pytest.mark.data
def test_a_scan_without_a_sensor_position_is_named_in_the_notes(data_dir: Path) -> None:
    # A registered laser scan (PLY: no viewpoint) around the origin: normals turned towards the
    # origin are a guess, and the notes say so; with --viewpoint, or for a Kinect cloud in its
    # camera's frame (the origin is the camera), they do not.
    scan = read_ply_cloud(data_dir / BUNNY / "data" / "bun000.ply")
    kinect = load_scene_cloud(data_dir / "pcl_milk_recognition" / "milk_cartoon_all_small_clorox.pcd")

    def warned(cloud: PointCloud, viewpoint=None) -> bool:
        return any(
            "no sensor position is known" in n for n in analyse_scene(cloud, viewpoint=viewpoint).notes
        )

    assert warned(scan)
    assert not warned(scan, SCANNER)
    assert not warned(kinect)


@pytest.mark.data
def test_the_bunny_mesh_has_no_colour_so_a_scenes_colour_changes_nothing(data_dir: Path) -> None:
    # The bunny reconstruction has no colour, but its model cloud kept the grey shading of its
    # rendered training views as colour: `mvrec recognize` said "scene has no colour: colour term
    # of verification off" for it on a laser scan, as if the mesh had colour, and in a coloured
    # scene the colour term compared that shading with the scene's colours (the bunny in this
    # tan-painted scan scored 0.70 instead of 0.94).  Now its model cloud has no colour: nothing
    # is said on the scan, the coloured scan says the model has none, and both give the same
    # pose and score.
    mesh = read_ply_mesh(data_dir / BUNNY / "reconstruction" / "bun_zipper_res2.ply")
    assert mesh.texture is None and mesh.vertex_colors is None
    M = _motion(13, spread=0.5)
    model = ObjectModel(
        name="bunny", mesh=TriangleMesh(vertices=_moved(mesh.vertices, M), triangles=mesh.triangles)
    )
    db = build_feature_database([model], config=BUNNY_CONFIG.front_end)
    assert db.clouds["bunny"].colors is None
    scan = read_ply_cloud(data_dir / BUNNY / "data" / "bun045.ply").finite()
    rng = np.random.default_rng(0)
    tan = np.clip(np.array([190, 150, 110]) + rng.normal(0, 15, (len(scan.points), 3)), 0, 255)
    painted = PointCloud(points=scan.points, colors=tan.astype(np.uint8))
    results = []
    for cloud in (scan, painted):
        analysis = analyse_scene(cloud, viewpoint=SCANNER, config=BUNNY_CONFIG)
        results.append(recognize_scene(db, analysis, config=BUNNY_CONFIG, rng=0))
    plain, coloured = results
    assert [h.model for h in plain.accepted] == ["bunny"], plain.notes
    assert not any("colour" in n for n in plain.notes), plain.notes
    assert [n for n in coloured.notes if "colour" in n] == [
        "model 'bunny' has no colour: colour term off for it"
    ]
    assert [h.model for h in coloured.accepted] == ["bunny"]
    # equal up to Open3D's threaded sums (poses were seen to differ by 2e-16)
    assert coloured.accepted[0].score == pytest.approx(plain.accepted[0].score, abs=1e-9)
    np.testing.assert_allclose(coloured.accepted[0].T_cam_obj, plain.accepted[0].T_cam_obj, atol=1e-9)
