"""RGB-D sample encodings: TUM / SUN / NYU depth, Redwood logs, Open3D camera JSON, PCL calib XML."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from mvrec.data.images import write_depth_png, write_rgb
from mvrec.data.rgbd_formats import (
    _read_depth_scaled,
    read_camera_json,
    read_depth_nyu,
    read_depth_sun,
    read_depth_tum,
    read_pcl_calib_xml,
    read_pnm,
    read_redwood_log,
    read_redwood_sequence,
    read_rgbd_match,
    read_tum_sequence,
    read_tum_trajectory,
    write_redwood_log,
)
from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics, invert


@pytest.mark.data
@pytest.mark.parametrize(
    ("reader", "name", "median"),
    [
        (read_depth_tum, "TUM_depth.png", 2.4),
        (read_depth_sun, "SUN_depth.png", 2.7),
        (read_depth_nyu, "NYU_depth.pgm", 3.3),
    ],
)
def test_real_single_frames(data_dir, reader, name, median):
    d = reader(data_dir / "open3d_rgbd_samples" / "real_single_frames" / name)
    assert d.shape == (480, 640) and d.dtype == np.float32
    valid = d > 0
    assert valid.mean() > 0.5 and np.all(d >= 0)
    assert abs(float(np.median(d[valid])) - median) < 0.3
    assert d[valid].max() < 12.0


@pytest.mark.data
def test_colour_frames(data_dir):
    root = data_dir / "open3d_rgbd_samples" / "real_single_frames"
    img = read_pnm(root / "NYU_color.ppm")
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8 and img.std() > 20
    # same scene statistics as the JPEG/PNG frames: a real indoor image, not noise or black
    assert 30 < img.mean() < 220


@pytest.mark.data
def test_redwood_sequence(data_dir):
    root = data_dir / "open3d_rgbd_samples" / "synthetic_redwood_livingroom1_5frames"
    traj = read_redwood_log(root / "trajectory.log")
    odo = read_redwood_log(root / "odometry.log")
    assert len(traj) == len(odo) == 5
    np.testing.assert_allclose(odo[0][:3, 3], [2, 2, -0.3])
    for T in traj:
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-4)
    for k in range(1, 5):  # relative motions agree within a few mm
        rel_t = np.linalg.inv(traj[k - 1]) @ traj[k]
        rel_o = np.linalg.inv(odo[k - 1]) @ odo[k]
        assert np.linalg.norm(rel_t[:3, 3] - rel_o[:3, 3]) < 0.01
    K = read_camera_json(root / "camera_primesense.json")
    assert (K.fx, K.fy, K.cx, K.cy, K.width, K.height) == (525, 525, 319.5, 239.5, 640, 480)
    pairs = read_rgbd_match(root / "rgbd.match")
    assert len(pairs) == 5 and all(d.is_file() and c.is_file() for d, c in pairs)
    depth = _read_depth_scaled(pairs[0][0], scale=1000.0)
    assert depth.shape == (480, 640) and 0.5 < np.median(depth[depth > 0]) < 6


@pytest.mark.data
def test_pcl_calib_xml(data_dir):
    for xml in sorted((data_dir / "pcl_kinect_frames" / "grabber_sequence" / "calib").glob("*.xml")):
        for sensor in ("depth", "rgb"):
            K = read_pcl_calib_xml(xml, sensor=sensor, size=(640, 480))
            assert (K.fx, K.fy, K.cx, K.cy, K.width, K.height) == (525, 525, 320, 240, 640, 480)
            # the file has no image size: without one, the Kinect's is assumed, not silently
            with pytest.warns(UserWarning, match=r"no image size; 640×480 assumed"):
                assert read_pcl_calib_xml(xml, sensor=sensor) == K
        with pytest.raises(InputError, match=r"size must be \(width, height\)"):
            read_pcl_calib_xml(xml, size=(640,))


def test_redwood_round_trip(tmp_path, rng):
    from scipy.spatial.transform import Rotation

    poses = []
    for _ in range(4):
        T = np.eye(4)
        T[:3, :3] = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
        T[:3, 3] = rng.normal(size=3)
        poses.append(T)
    write_redwood_log(tmp_path / "t.log", poses)
    back = read_redwood_log(tmp_path / "t.log")
    np.testing.assert_array_equal(np.array(back), np.array(poses))
    assert (tmp_path / "t.log").read_text().splitlines()[5] == "1\t1\t2"


def test_pgm_big_endian_and_comments(tmp_path):
    vals = np.array([[1, 300], [65535, 0]], ">u2")
    p = tmp_path / "a.pgm"
    p.write_bytes(b"P5\n# comment\n2 2\n65535\n" + vals.tobytes())
    np.testing.assert_array_equal(read_pnm(p), vals.astype(np.uint16))
    q = tmp_path / "d.pgm"
    q.write_bytes(b"P5 2 1 65535\n" + np.array([2047, 700], ">u2").tobytes())
    d = read_depth_nyu(q)
    np.testing.assert_allclose(d, [[0.0, 351.3 / (1092.5 - 700)]], rtol=1e-6)


def test_camera_json_pinhole_camera_parameters(tmp_path):
    # Open3D's viewer and write_pinhole_camera_parameters nest the intrinsics beside an extrinsic
    p = tmp_path / "params.json"
    p.write_text(
        '{"class_name": "PinholeCameraParameters", "extrinsic": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, '
        '0, 0, 0, 1], "intrinsic": {"height": 480, "intrinsic_matrix": [525.0, 0.0, 0.0, 0.0, 520.0, '
        '0.0, 319.5, 239.5, 1.0], "width": 640}, "version_major": 1, "version_minor": 0}'
    )
    K = read_camera_json(p)  # was an InputError: 'missing width, height, intrinsic_matrix'
    assert (K.fx, K.fy, K.cx, K.cy, K.width, K.height) == (525, 520, 319.5, 239.5, 640, 480)


def test_a_camera_file_with_a_key_twice_is_refused(tmp_path):
    # json.loads kept the last width (320) for a 640-pixel camera without a word
    p = tmp_path / "camera.json"
    p.write_text(
        '{"width": 640, "height": 480, "width": 320, '
        '"intrinsic_matrix": [525, 0, 0, 0, 525, 0, 319.5, 239.5, 1]}'
    )
    with pytest.raises(
        InputError, match=re.escape(str(p)) + r": the JSON object holds the key 'width' twice"
    ):
        read_camera_json(p)


def test_a_camera_file_that_is_not_json_says_what_is_expected_and_how_to_make_it(tmp_path):
    # A user gave Open3D's trajectory.log as --camera: the error said only 'not valid JSON
    # (Extra data: line 1 column 3 (char 2))', not what a camera file is nor how to write one.
    log = tmp_path / "trajectory.log"
    log.write_text("0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
    form = (
        r"expected Open3D's camera intrinsics JSON, a PinholeCameraIntrinsic "
        + re.escape('{"width": W, "height": H, "intrinsic_matrix": [fx, 0, 0, 0, fy, 0, cx, cy, 1]}')
        + r" \(the 3×3 matrix column-major, pixels\), or a PinholeCameraParameters file.*"
        + re.escape("open3d.io.write_pinhole_camera_intrinsic(path, open3d.camera.PinholeCameraIntrinsic(")
    )
    with pytest.raises(
        InputError,
        match=re.escape(str(log)) + r": not valid JSON \(Extra data.*\); a \.log file is a camera "
        r"trajectory \(odometry\.log, trajectory\.log\), not intrinsics; " + form,
    ):
        read_camera_json(log)
    text = tmp_path / "camera.txt"
    text.write_text("fx 525 fy 525 cx 319.5 cy 239.5\n")
    with pytest.raises(InputError, match=r"not valid JSON \(Expecting value[^;]*\); " + form) as exc:
        read_camera_json(text)
    assert "trajectory" not in str(exc.value)
    wrong = tmp_path / "wrong.json"
    wrong.write_text('{"fx": 525}')
    with pytest.raises(InputError, match=r"missing width, height, intrinsic_matrix: " + form):
        read_camera_json(wrong)


def test_bad_inputs(tmp_path):
    p = tmp_path / "short.pgm"
    p.write_bytes(b"P5 4 4 255\n" + b"\0" * 5)
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*truncated"):
        read_pnm(p)
    p = tmp_path / "bad.log"
    p.write_text("0 0 1\n1 0 0 0\n")
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*blocks of 5 lines"):
        read_redwood_log(p)
    p = tmp_path / "cam.json"
    p.write_text('{"width": 640, "height": 480}')
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*missing intrinsic_matrix"):
        read_camera_json(p)
    p = tmp_path / "calib.xml"
    p.write_text("<rgb><focal_length_x>525</focal_length_x></rgb>")
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*no <depth>"):
        read_pcl_calib_xml(p)
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*no numeric <focal_length_y>"):
        read_pcl_calib_xml(p, sensor="rgb")
    p = tmp_path / "colour.png"
    import cv2

    cv2.imwrite(str(p), np.zeros((3, 3, 3), np.uint8))
    with pytest.raises(InputError, match=re.escape(str(p)) + ".*single-channel 16-bit"):
        read_depth_tum(p)
    with pytest.raises(InputError, match=re.escape(str(tmp_path / "none.png")) + ".*does not exist"):
        read_depth_sun(tmp_path / "none.png")


@pytest.mark.data
@pytest.mark.parametrize("name", ["TUM", "SUN"])
def test_depth_matches_open3d(data_dir, name):
    import open3d as o3d

    root = data_dir / "open3d_rgbd_samples" / "real_single_frames"
    colour = o3d.io.read_image(str(root / f"{name}_color.{'jpg' if name == 'SUN' else 'png'}"))
    raw = o3d.io.read_image(str(root / f"{name}_depth.png"))
    make = {
        "TUM": o3d.geometry.RGBDImage.create_from_tum_format,
        "SUN": o3d.geometry.RGBDImage.create_from_sun_format,
    }[name]
    theirs = np.asarray(make(colour, raw, convert_rgb_to_intensity=False).depth)
    ours = (read_depth_tum if name == "TUM" else read_depth_sun)(root / f"{name}_depth.png")
    valid = theirs > 0  # Open3D also truncates far depth to 0
    assert valid.mean() > 0.7
    np.testing.assert_array_equal(ours[valid], theirs[valid])
    assert np.all(ours[~valid & (ours > 0)] >= theirs.max() - 0.01)


@pytest.mark.data
def test_redwood_sequence_reads_as_frames(data_dir):
    # Open3D's sample: 5 pairs by rgbd.match, camera_primesense.json, odometry.log as what the
    # robot believes, trajectory.log as the truth (its rotations are 1e-6 off orthonormal).
    root = data_dir / "open3d_rgbd_samples" / "synthetic_redwood_livingroom1_5frames"
    seq = read_redwood_sequence(root, dt=0.5)
    assert len(seq) == 5 and seq.observers == ("camera",) and seq.name == root.name
    f0 = seq.frames[0]
    assert (f0.intrinsics.fx, f0.intrinsics.cx, f0.rgb.shape) == (525.0, 319.5, (480, 640, 3))
    assert 0.5 < float(np.median(f0.depth[f0.depth > 0])) < 6.0
    assert [f.t for f in seq.frames] == [0.0, 0.5, 1.0, 1.5, 2.0]
    np.testing.assert_allclose(f0.T_odom_cam[:3, 3], [2, 2, -0.3])
    np.testing.assert_allclose(
        seq.frames[3].T_world_cam, read_redwood_log(root / "trajectory.log")[3], atol=1e-5
    )
    for a, b in zip(seq.frames, seq.frames[1:], strict=False):  # odometry within a few mm of the truth
        rel_odom, rel_true = invert(a.T_odom_cam) @ b.T_odom_cam, invert(a.T_world_cam) @ b.T_world_cam
        assert np.linalg.norm(rel_odom[:3, 3] - rel_true[:3, 3]) < 0.005


def _redwood_folder(root, n=2, *, match=False):
    K = CameraIntrinsics(fx=50.0, fy=50.0, cx=15.5, cy=11.5, width=32, height=24)
    (root / "color").mkdir(parents=True)
    (root / "depth").mkdir()
    for i in range(n):
        write_rgb(root / "color" / f"{i:05d}.png", np.full((24, 32, 3), 40 * i, np.uint8))
        write_depth_png(root / "depth" / f"{i:05d}.png", np.full((24, 32), 1.0 + i, np.float32))
    if match:
        (root / "rgbd.match").write_text("".join(f"depth/{i:05d}.png color/{i:05d}.png\n" for i in range(n)))
    return K


def test_redwood_sequence_pairs_by_name_and_takes_given_intrinsics(tmp_path):
    K = _redwood_folder(tmp_path)
    (tmp_path / "color" / "notes.txt").write_text("not an image")
    seq = read_redwood_sequence(tmp_path, camera=K, observer="robot1")
    assert len(seq) == 2 and seq.observers == ("robot1",)
    assert [float(f.depth[0, 0]) for f in seq.frames] == [1.0, 2.0]
    assert all(f.T_odom_cam is None and f.T_world_cam is None for f in seq.frames)  # no .log: no pose


def test_redwood_sequence_bad_folders(tmp_path):
    with pytest.raises(InputError, match="not an existing folder"):
        read_redwood_sequence(tmp_path / "nope")
    with pytest.raises(InputError, match="no RGB-D image pairs"):
        read_redwood_sequence(tmp_path)
    K = _redwood_folder(tmp_path / "s", match=True)
    with pytest.raises(InputError, match=r"no camera\*\.json for the intrinsics; pass camera= in Python"):
        read_redwood_sequence(tmp_path / "s")
    with pytest.raises(InputError, match="dt must be a positive number"):
        read_redwood_sequence(tmp_path / "s", camera=K, dt=0)
    write_redwood_log(tmp_path / "s" / "odometry.log", [np.eye(4)] * 3)
    with pytest.raises(InputError, match=r"3 poses for 2 image pairs") as e:
        read_redwood_sequence(tmp_path / "s", camera=K)
    assert "odometry.log" in str(e.value)
    skew = np.eye(4)
    skew[0, 1] = 0.1  # not a rotation: refused, not "orthonormalised"
    write_redwood_log(tmp_path / "s" / "odometry.log", [np.eye(4), skew])
    with pytest.raises(InputError, match="rotation is not a rotation"):
        read_redwood_sequence(tmp_path / "s", camera=K)


def _tum_folder(root, depth_times, rgb_times, gt_times=None):
    """A TUM-layout folder: 32×24 images; the camera moves along x at 1 m/s and turns about z at
    1 rad/s from t = 100 s (so any pose is known in closed form)."""
    from scipy.spatial.transform import Rotation

    K = CameraIntrinsics(fx=50.0, fy=50.0, cx=15.5, cy=11.5, width=32, height=24)
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    lines = {"rgb": ["# colour images", "# file: 'x.bag'", "# timestamp filename"], "depth": []}
    for kind, times in (("rgb", rgb_times), ("depth", depth_times)):
        for k, tt in enumerate(times):
            name = f"{kind}/{tt:.6f}.png"
            if kind == "rgb":
                write_rgb(root / name, np.full((24, 32, 3), k, np.uint8))
            else:
                write_depth_png(root / name, np.full((24, 32), 1.0 + k, np.float32), depth_scale_mm=0.2)
            lines[kind].append(f"{tt:.6f} {name}")
    for kind, ls in lines.items():
        (root / f"{kind}.txt").write_text("\n".join(ls) + "\n")
    if gt_times is not None:
        rows = ["# timestamp tx ty tz qx qy qz qw"]
        for tt in gt_times:
            q = Rotation.from_euler("z", tt - 100.0).as_quat()  # x y z w
            rows.append(f"{tt:.6f} {tt - 100.0:.9f} 0 0 {q[0]:.12f} {q[1]:.12f} {q[2]:.12f} {q[3]:.12f}")
        (root / "groundtruth.txt").write_text("\n".join(rows) + "\n")
    return K


def _true_pose(tt):
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", tt - 100.0).as_matrix()
    T[0, 3] = tt - 100.0
    return T


def test_tum_sequence_pairs_by_time_and_interpolates_the_poses(tmp_path):
    depth_t = [100.0, 100.1, 100.2, 100.3, 100.4]
    rgb_t = [100.012, 100.09, 100.29, 100.41, 100.5]  # 100.2 has no colour image within 20 ms
    gt_t = [round(99.95 + 0.03 * k, 2) for k in range(18)]  # 33 Hz, up to 100.46
    K = _tum_folder(tmp_path, depth_t, rgb_t, gt_t)
    odo = tmp_path / "odo.txt"  # the robot's belief: the truth, but only until 100.15
    odo.write_text("\n".join(ln for ln in (tmp_path / "groundtruth.txt").read_text().splitlines()[:8]))
    with pytest.warns(UserWarning, match=r"1 of 5 depth images"):
        seq = read_tum_sequence(tmp_path, camera=K, odometry=odo, observer="robot1")
    assert [f.t for f in seq.frames] == [100.0, 100.1, 100.3, 100.4]
    assert [int(f.rgb[0, 0, 0]) for f in seq.frames] == [0, 1, 2, 3]  # the nearest colour image each
    assert [float(f.depth[0, 0]) for f in seq.frames] == pytest.approx([1.0, 2.0, 4.0, 5.0])  # 5000 per metre
    for f in seq.frames:  # linear position, spherical rotation between poses 30 ms apart
        np.testing.assert_allclose(f.T_world_cam, _true_pose(f.t), atol=1e-6)
    assert [f.T_odom_cam is not None for f in seq.frames] == [True, True, False, False]
    np.testing.assert_allclose(seq.frames[1].T_odom_cam, _true_pose(100.1), atol=1e-6)


def test_tum_poses_are_not_made_up_across_a_gap(tmp_path):
    gt_t = [99.95, 100.02, 100.35, 100.42]  # 0.33 s without a pose between 100.02 and 100.35
    K = _tum_folder(tmp_path, [100.0, 100.2, 100.4], [100.0, 100.2, 100.4], gt_t)
    seq = read_tum_sequence(tmp_path, camera=K)
    assert [f.T_world_cam is not None for f in seq.frames] == [True, False, True]
    assert all(f.T_odom_cam is None for f in seq.frames)


def test_tum_poses_on_the_frame_times_need_no_interpolation(tmp_path):
    # one pose per frame, 1 s apart (a robot's odometry logged with its frames): every frame
    # lies on a pose, so none needs a pose made up across the 1 s gap; all but the first
    # were refused
    times = [100.0, 101.0, 102.000001, 102.5, 103.000001]
    K = _tum_folder(tmp_path, times, times, [100.0, 101.0, 102.0, 103.0])
    seq = read_tum_sequence(tmp_path, camera=K)
    # 102.5 lies in a gap; 102.000001 and 103.000001 on poses, as another clock rounded them
    assert [f.T_world_cam is not None for f in seq.frames] == [True, True, True, False, True]
    for f in (*seq.frames[:3], seq.frames[4]):
        np.testing.assert_allclose(f.T_world_cam, _true_pose(f.t), atol=1e-5)


def test_text_files_with_a_byte_order_mark_or_not_utf8(tmp_path):
    # Windows editors save UTF-8 with a BOM: it was read as part of the first time stamp or key,
    # and a Latin-1 comment was a raw UnicodeDecodeError
    times = [100.0, 100.1]
    K = _tum_folder(tmp_path / "s", times, times)
    for name in ("rgb.txt", "depth.txt"):
        f = tmp_path / "s" / name
        f.write_bytes(b"\xef\xbb\xbf" + f.read_bytes().replace(b"# colour images", b"# images"))
    assert [f.t for f in read_tum_sequence(tmp_path / "s", camera=K).frames] == times
    cam = tmp_path / "camera.json"
    cam.write_bytes(
        b'\xef\xbb\xbf{"width": 32, "height": 24, "intrinsic_matrix": [50, 0, 0, 0, 50, 0, 15.5, 11.5, 1]}'
    )
    assert read_camera_json(cam).fx == 50.0
    latin = tmp_path / "s" / "rgb.txt"
    latin.write_bytes(b"# cam\xe9ra\n" + latin.read_bytes()[3:])
    with pytest.raises(InputError, match=r"rgb\.txt.*not UTF-8 text \(byte 5.*save it as UTF-8"):
        read_tum_sequence(tmp_path / "s", camera=K)


def test_tum_bad_inputs(tmp_path):
    K = CameraIntrinsics(fx=50.0, fy=50.0, cx=15.5, cy=11.5, width=32, height=24)
    with pytest.raises(InputError, match=r"no rgb\.txt: not a TUM RGB-D sequence folder"):
        read_tum_sequence(tmp_path, camera=K)
    _tum_folder(tmp_path / "s", [100.0], [100.5])
    with pytest.raises(
        InputError,
        match=r"no depth image has a colour image within max_dt = 0.02 s .*0\.500 s apart.*--max-dt",
    ):
        read_tum_sequence(tmp_path / "s", camera=K)
    with pytest.raises(InputError, match="max_dt must be a positive number"):
        read_tum_sequence(tmp_path / "s", camera=K, max_dt=-1)
    with pytest.raises(InputError, match=r"max_gap must be a positive number of seconds; got True"):
        read_tum_sequence(tmp_path / "s", camera=K, max_gap=True)  # a flag is no time (it was 1 s)
    (tmp_path / "s" / "depth.txt").write_text("100.0\n")
    with pytest.raises(InputError, match=r"line 1: expected 'timestamp filename'") as e:
        read_tum_sequence(tmp_path / "s", camera=K)
    assert "depth.txt" in str(e.value)
    traj = tmp_path / "t.txt"
    traj.write_text("1.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n")
    with pytest.raises(InputError, match=r"line 2: time 0\.5 is not after"):
        read_tum_trajectory(traj)
    traj.write_text("1.0 0 0 0 0 0 0 0\n")
    with pytest.raises(InputError, match="quaternion is zero"):
        read_tum_trajectory(traj)
    traj.write_text("1.0 0 0 0 0 0 1\n")
    with pytest.raises(InputError, match="expected 'timestamp tx ty tz qx qy qz qw'"):
        read_tum_trajectory(traj)


@pytest.mark.data
def test_tum_sequence_reads_the_real_tum_frame(tmp_path, data_dir):
    # Open3D's real TUM frame laid out as a one-frame TUM sequence (its 5000-per-metre depth,
    # median 2.4 m), with the PrimeSense default intrinsics Open3D's examples use.
    import shutil

    src = data_dir / "open3d_rgbd_samples" / "real_single_frames"
    (tmp_path / "rgb").mkdir()
    (tmp_path / "depth").mkdir()
    shutil.copy(src / "TUM_color.png", tmp_path / "rgb" / "1.000000.png")
    shutil.copy(src / "TUM_depth.png", tmp_path / "depth" / "1.010000.png")
    (tmp_path / "rgb.txt").write_text("# timestamp filename\n1.000000 rgb/1.000000.png\n")
    (tmp_path / "depth.txt").write_text("1.010000 depth/1.010000.png\n")
    K = CameraIntrinsics(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=640, height=480)
    seq = read_tum_sequence(tmp_path, camera=K)
    (f,) = seq.frames
    assert f.t == pytest.approx(1.01) and f.rgb.shape == (480, 640, 3) and f.T_world_cam is None
    np.testing.assert_allclose(f.depth, read_depth_tum(src / "TUM_depth.png"))
    assert float(np.median(f.depth[f.depth > 0])) == pytest.approx(2.4, abs=0.15)


def test_redwood_unpaired_images_are_named_not_dropped(tmp_path):
    # one colour image missing: pairing by position would give every later frame the wrong pose
    K = _redwood_folder(tmp_path, n=4)
    (tmp_path / "color" / "00002.png").unlink()
    write_redwood_log(tmp_path / "odometry.log", [np.eye(4)] * 3)
    with pytest.raises(InputError, match=r"depth/00002\.png has no colour image color/00002\.\*") as e:
        read_redwood_sequence(tmp_path, camera=K)
    assert "rgbd.match" in str(e.value) and "remove" in str(e.value)
    (tmp_path / "odometry.log").unlink()  # no pose log: still an error, nothing left out unsaid
    with pytest.raises(InputError, match=r"depth/00002\.png has no colour image"):
        read_redwood_sequence(tmp_path, camera=K)
    (tmp_path / "depth" / "00002.png").unlink()
    (tmp_path / "depth" / "00003.png").unlink()  # a colour image without depth
    with pytest.raises(InputError, match=r"color/00003\.png has no depth image depth/00003\.png"):
        read_redwood_sequence(tmp_path, camera=K)


def test_redwood_two_colour_images_of_one_stem_are_refused(tmp_path):
    K = _redwood_folder(tmp_path, n=2)
    write_rgb(tmp_path / "color" / "00001.jpg", np.zeros((24, 32, 3), np.uint8))
    with pytest.raises(InputError, match=r"00001\.jpg, 00001\.png.*rgbd\.match"):
        read_redwood_sequence(tmp_path, camera=K)


def test_redwood_pose_count_error_names_the_images_out_of_rgbd_match(tmp_path):
    K = _redwood_folder(tmp_path, n=3, match=True)
    (tmp_path / "rgbd.match").write_text("depth/00000.png color/00000.png\ndepth/00002.png color/00002.png\n")
    write_redwood_log(tmp_path / "trajectory.log", [np.eye(4)] * 3)
    with pytest.raises(InputError, match=r"3 poses for 2 image pairs") as e:
        read_redwood_sequence(tmp_path, camera=K)
    assert "color/00001.png" in str(e.value) and "depth/00001.png" in str(e.value)
    assert "trajectory.log" in str(e.value)


def test_redwood_missing_camera_names_the_cli_option_too(tmp_path):
    _redwood_folder(tmp_path)
    with pytest.raises(InputError, match=r"camera= in Python, or --camera FILE to mvrec run"):
        read_redwood_sequence(tmp_path)


def test_tum_left_out_depth_images_are_reported(tmp_path):
    K = _tum_folder(tmp_path, [100.0, 100.1, 100.2, 100.3], [100.0, 100.1, 100.3])
    with pytest.warns(UserWarning, match=r"1 of 4 depth images .*within max_dt = 0\.02 s.*left out") as w:
        seq = read_tum_sequence(tmp_path, camera=K)
    assert len(seq) == 3 and "depth/100.200000.png" in str(w[0].message)
    # all paired (the extra colour image is as in associate.py, and loses no depth): no warning
    _tum_folder(tmp_path / "all", [100.0, 100.1], [100.0, 100.05, 100.1])
    assert len(read_tum_sequence(tmp_path / "all", camera=K)) == 2


def test_read_sequence_passes_the_tum_tolerances_and_refuses_them_elsewhere(tmp_path):
    from mvrec.eval.run_sequence import read_sequence

    K = _tum_folder(tmp_path / "tum", [100.0, 100.1], [100.03, 100.13], [99.9, 100.3])
    with pytest.raises(InputError, match=r"within max_dt = 0\.02 s"):
        read_sequence(tmp_path / "tum", camera=K)
    seq, _ = read_sequence(tmp_path / "tum", camera=K, max_dt=0.05, max_gap=0.5)
    assert [f.t for f in seq.frames] == [100.0, 100.1]
    assert all(f.T_world_cam is not None for f in seq.frames)  # the 0.4 s gap is within 0.5 s
    seq, _ = read_sequence(tmp_path / "tum", camera=K, max_dt=0.05)
    assert all(f.T_world_cam is None for f in seq.frames)  # … and not within the default 0.1 s
    with pytest.raises(InputError, match="max_dt is a TUM timing tolerance; this is a redwood sequence"):
        read_sequence(tmp_path, layout="redwood", max_dt=0.05)


def test_tum_sequence_is_in_time_order_when_the_lists_are_not(tmp_path):
    # rgb.txt / depth.txt written by hand or merged from two recordings need not be sorted;
    # the frames (and their index) must still follow time, each with its own images and pose.
    K = _tum_folder(
        tmp_path, [100.0, 100.1, 100.2], [100.0, 100.1, 100.2], [round(99.95 + 0.05 * k, 2) for k in range(7)]
    )
    for kind in ("depth", "rgb"):
        lines = (tmp_path / f"{kind}.txt").read_text().splitlines()
        data = [ln for ln in lines if not ln.startswith("#")]
        (tmp_path / f"{kind}.txt").write_text("# shuffled\n" + "\n".join([data[2], data[0], data[1]]) + "\n")
    seq = read_tum_sequence(tmp_path, camera=K)
    assert [f.t for f in seq.frames] == [100.0, 100.1, 100.2]
    assert [f.index for f in seq.frames] == [0, 1, 2]
    assert [float(f.depth[0, 0]) for f in seq.frames] == pytest.approx([1.0, 2.0, 3.0])
    assert [int(f.rgb[0, 0, 0]) for f in seq.frames] == [0, 1, 2]
    for f in seq.frames:
        np.testing.assert_allclose(f.T_world_cam, _true_pose(f.t), atol=1e-6)


def _tum_folder_with_depth(root, depth_m, *, depth_scale_mm, n=3):
    """A TUM-layout folder (:func:`_tum_folder`) whose n depth images all hold ``depth_m``
    metres, stored at ``depth_scale_mm`` mm per unit (1.0: millimetres; 0.2: TUM's 5000 per m)."""
    times = [100.0 + 0.1 * k for k in range(n)]
    K = _tum_folder(root, times, times)
    for tt in times:
        write_depth_png(
            root / "depth" / f"{tt:.6f}.png",
            np.full((24, 32), depth_m, np.float32),
            depth_scale_mm=depth_scale_mm,
        )
    return K


def test_tum_layout_of_millimetre_depth_is_warned_of(tmp_path):
    # A user's walkthrough: millimetre depth PNGs (1.86 m = 1860) in a TUM layout were read at
    # TUM's 5000 per metre, 0.372 m, 5× too near, and nothing said so.
    from mvrec.errors import DepthScaleWarning

    K = _tum_folder_with_depth(tmp_path, 1.861, depth_scale_mm=1.0)
    with pytest.warns(DepthScaleWarning) as caught:
        seq = read_tum_sequence(tmp_path, camera=K)
    (w,) = caught
    text = str(w.message)
    assert text.startswith(f"{tmp_path / 'depth.txt'}: ")
    assert "read at TUM's 5000 units per metre" in text
    assert "median depth of 0.372 m over the first 3 frames" in text
    assert "at 1000 per metre (millimetres" in text and "it would be 1.86 m" in text
    assert "read_tum_sequence(depth_per_m=1000)" in text and "depth_per_m=5000" in text
    assert "Only 0 % of the depth values are multiples of 5" in text  # 1861 is not; TUM's are
    assert issubclass(DepthScaleWarning, UserWarning)
    # a warning, not a change: the depth is what the factor gives
    assert [float(f.depth[0, 0]) for f in seq.frames] == pytest.approx([0.3722] * 3)


def test_tum_depth_per_m_reads_another_factor_and_says_the_depth_is_meant(tmp_path):
    from mvrec.errors import DepthScaleWarning

    K = _tum_folder_with_depth(tmp_path / "mm", 1.861, depth_scale_mm=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DepthScaleWarning)
        seq = read_tum_sequence(tmp_path / "mm", camera=K, depth_per_m=1000)
        assert [float(f.depth[0, 0]) for f in seq.frames] == pytest.approx([1.861] * 3)
        # a close-up (a RealSense D405 sees from 7 cm) given at TUM's factor on purpose
        _tum_folder_with_depth(tmp_path / "near", 0.07, depth_scale_mm=0.2)
        seq = read_tum_sequence(tmp_path / "near", camera=K, depth_per_m=5000)
        assert float(seq.frames[0].depth[0, 0]) == pytest.approx(0.07)
        # TUM's own depth (millimetres × 5), at the nearest a Kinect sees: no warning by default
        _tum_folder_with_depth(tmp_path / "tum", 0.55, depth_scale_mm=0.2)
        seq = read_tum_sequence(tmp_path / "tum", camera=K)
        assert float(seq.frames[0].depth[0, 0]) == pytest.approx(0.55)
    # the default factor on the close-up warns, and says its values look like TUM's
    with pytest.warns(DepthScaleWarning, match=r"median depth of 0\.07 m.*values are multiples of 5"):
        read_tum_sequence(tmp_path / "near", camera=K)


@pytest.mark.parametrize("value", [0, -1000, float("nan"), float("inf"), True, "1000", None])
def test_tum_depth_per_m_must_be_a_positive_number(tmp_path, value):
    K = _tum_folder_with_depth(tmp_path, 1.0, depth_scale_mm=0.2, n=1)
    if value is None:  # None is the default: TUM's 5000
        assert float(read_tum_sequence(tmp_path, camera=K, depth_per_m=None).frames[0].depth[0, 0]) == 1.0
        return
    with pytest.raises(InputError, match=r"depth_per_m must be .*; got") as e:
        read_tum_sequence(tmp_path, camera=K, depth_per_m=value)
    assert e.value.source == "depth_per_m"


@pytest.mark.data
@pytest.mark.parametrize(
    ("folder", "depth_files", "median_mm"),
    [
        # real Kinect frames, millimetre TIFFs (PROVENANCE: pcd z × 1000 == depth tiff)
        ("pcl_kinect_frames/grabber_sequence/tiff", "*_depth.tiff", 878),
        # the user's walkthrough: Open3D's Redwood sample (millimetre PNGs), median 1.86 m
        ("open3d_rgbd_samples/synthetic_redwood_livingroom1_5frames", "depth/*.png", 1861),
    ],
)
def test_tum_layout_of_real_millimetre_depth_is_warned_of(tmp_path, data_dir, folder, depth_files, median_mm):
    import shutil

    from mvrec.data.images import read_depth_png
    from mvrec.errors import DepthScaleWarning

    depth = sorted((data_dir / folder).glob(depth_files))
    (tmp_path / "depth").mkdir()
    (tmp_path / "rgb").mkdir()
    lines: dict[str, list[str]] = {"depth": [], "rgb": []}
    for k, src in enumerate(depth):
        shutil.copy(src, tmp_path / "depth" / src.name)
        write_rgb(tmp_path / "rgb" / f"{k}.png", np.zeros((480, 640, 3), np.uint8))
        lines["depth"].append(f"{k:.6f} depth/{src.name}")
        lines["rgb"].append(f"{k:.6f} rgb/{k}.png")
    for kind, ls in lines.items():
        (tmp_path / f"{kind}.txt").write_text("\n".join(ls) + "\n")
    K = CameraIntrinsics(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=640, height=480)
    with pytest.warns(DepthScaleWarning) as caught:
        read_tum_sequence(tmp_path, camera=K)
    (w,) = caught
    m = re.search(
        r"median depth of ([\d.]+) m over the first (\d+) frames.* it would be ([\d.]+) m", str(w.message)
    )
    assert m is not None, str(w.message)
    assert float(m[1]) == pytest.approx(median_mm / 5000, abs=0.002) and int(m[2]) == len(depth)
    assert float(m[3]) == pytest.approx(median_mm / 1000, abs=0.01)
    seq = read_tum_sequence(tmp_path, camera=K, depth_per_m=1000)  # no warning: warnings are errors
    for f, src in zip(seq.frames, depth, strict=True):
        np.testing.assert_array_equal(f.depth, read_depth_png(src))


def test_tum_tolerance_error_carries_its_parameter(tmp_path):
    # mvrec run named its flag by replacing "max_dt" in the reader's message; the error now
    # says which argument it is and gives the message for another name of it.
    from mvrec.data.rgbd_formats import ToleranceError

    K = _tum_folder_with_depth(tmp_path, 1.0, depth_scale_mm=0.2, n=1)
    for name, value in (("max_dt", -1), ("max_gap", float("nan"))):
        with pytest.raises(ToleranceError) as e:
            read_tum_sequence(tmp_path, camera=K, **{name: value})
        assert isinstance(e.value, InputError) and e.value.source == name
        assert e.value.parameter == name and e.value.value is value
        assert e.value.detail == f"{name} must be a positive number of seconds; got {value!r}"
        assert e.value.message("--max-x") == f"--max-x must be a positive number of seconds; got {value!r}"
