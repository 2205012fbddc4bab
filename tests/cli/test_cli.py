"""The CLI: help, clean errors (exit 2, no traceback), and each subcommand on small inputs."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from mvrec.cli import main
from mvrec.errors import InputError


def _simulated(folder, scenario: str, frames: int, seed: int):
    """``mvrec simulate`` into ``folder`` (which it creates), checked to succeed; returns it."""
    argv = ["--scenario", scenario, "--frames", str(frames), "--seed", str(seed), "--out", str(folder)]
    assert main(["simulate", *argv]) == 0
    return folder


def _one_model_tabletop(folder, frames: int, seed: int):
    """A simulated tabletop_static BOP folder whose database is box_02 alone (a short run)."""
    sim = _simulated(folder, "tabletop_static", frames, seed)
    info = json.loads((sim / "dataset_info.json").read_text())
    info["models"] = ["box_02"]
    (sim / "dataset_info.json").write_text(json.dumps(info))
    return sim


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", "import sys; from mvrec.cli import main; sys.exit(main())", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("simulate", "show", "demo", "bench", "recognize", "run", "bop-score"):
        assert cmd in out


def test_python_dash_m_runs_the_cli():
    done = subprocess.run(
        [sys.executable, "-m", "mvrec", "bench", "sim"], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 2 and "--json" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "--scenario", "moon", "--out", "x"], "invalid choice: 'moon'"),
        (
            ["simulate", "--scenario", "tabletop", "--frames", "0", "--out", "x"],
            "expected a whole number ≥ 1",
        ),
        (["show", "/nonexistent/folder"], "/nonexistent/folder"),
        (["bench", "sim"], "--json"),
        (["bench", "featint", "--models", "/nonexistent/models", "--json", "x.json"], "/nonexistent/models"),
        (["recognize", "--models", "/nonexistent/models", "--scene", "s.pcd"], "/nonexistent/models"),
        (["recognize", "--models", ".", "--scene", "/nonexistent/scene.pcd"], "/nonexistent/scene.pcd"),
        (["recognize", "--models", ".", "--scene", "."], "--scene . is a folder; give a file"),
        (["recognize", "--models", "README.md", "--scene", "README.md"], "--models README.md is a file"),
        (["show", "README.md"], "README.md: is a file; expected a BOP dataset folder"),
        (["recognize", "--models", ".", "--scene", "README.md", "--units", "km"], "invalid choice: 'km'"),
        (
            ["recognize", "--models", ".", "--scene", "README.md", "--min-confidence", "1.5"],
            "--min-confidence",
        ),
        (
            ["recognize", "--models", ".", "--scene", "README.md", "--viewpoint", "0", "nan", "0"],
            "argument --viewpoint: expected a finite number, got nan",
        ),
        (["run", "--sequence", "/nonexistent/seq"], "/nonexistent/seq: does not exist"),
        (["run", "--sequence", "README.md"], "--sequence README.md is a file; give a folder"),
        (["run", "--sequence", "src"], "not a sequence folder of a known layout"),
        (["run", "--sequence", "src", "--layout", "tum"], "--camera is needed"),
        (["run", "--sequence", "src", "--layout", "bop", "--odometry", "README.md"], "--odometry is for TUM"),
        (["run", "--sequence", "src", "--layout", "bop", "--max-dt", "0.05"], "--max-dt is for TUM"),
        (
            ["run", "--sequence", "src", "--layout", "tum", "--camera", "README.md", "--max-gap", "0"],
            "--max-gap must be a positive number of seconds; got 0.0",
        ),
        (["run", "--sequence", "src", "--pipeline", "magic"], "invalid choice: 'magic'"),
        (
            ["run", "--sequence", "src", "--max-frames", "0"],
            "argument --max-frames: expected a whole number ≥ 1, got 0",
        ),
        (
            ["run", "--sequence", "src", "--max-frames", "2.5"],
            "argument --max-frames: expected a whole number ≥ 1, got '2.5'",
        ),
        (
            ["recognize", "--models", ".", "--scene", "README.md", "--keypoint-spacing", "0"],
            "--keypoint-spacing: expected a finite number > 0, got 0",
        ),
        (
            ["recognize", "--models", ".", "--scene", "README.md", "--resolution", "fine"],
            "--resolution: expected a number > 0, got 'fine'",
        ),
        (
            ["recognize", "--models", ".", "--scene", "README.md", "--min-cluster", "2"],
            "--min-cluster: min_cluster_size must be an integer ≥ 3",
        ),
    ],
)
def test_bad_input_exits_2_without_traceback(args, message):
    r = _run(*args)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize(
    ("command", "flag"),
    [
        (["bench", "ignorance", "--quick", "--json", "{f}/figures.json"], "--json"),
        (["bench", "sim", "--quick", "--json", "{f}/figures.json"], "--json"),
        (["demo", "--out", "{f}/demo"], "--out"),
        (["simulate", "--scenario", "tabletop", "--frames", "1", "--out", "{f}/sim"], "--out"),
        (["show", "{d}", "--out", "{f}/sheet.png"], "--out"),
    ],
)
def test_an_unwritable_output_fails_before_the_work(tmp_path, capsys, command, flag):
    """An output under a file cannot be created: exit 2 at once, before any progress is shown."""
    a_file = tmp_path / "a_file"
    a_file.write_text("mine")
    args = [c.format(f=a_file, d=tmp_path) for c in command]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert flag in err and "a_file" in err and "is a file, not a folder" in err
    assert "/" not in err.split("error:")[0]  # no progress line ("bench ignorance: 1/40") before it
    assert a_file.read_text() == "mine"


def _no_work(monkeypatch, *targets: str) -> None:
    """Make each ``module.function`` in ``targets`` fail the test if a command calls it."""
    import importlib

    for target in targets:
        module, name = target.rsplit(".", 1)

        def work(*_: object, _target: str = target, **__: object) -> None:
            raise AssertionError(f"{_target} ran: the output was not checked before the work")

        monkeypatch.setattr(importlib.import_module(module), name, work)


_UNWRITABLE = "/proc/mvrec-test"
"""A place that cannot be written even by root, whom ``os.access`` tells every place can."""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs Linux's /proc")
@pytest.mark.parametrize(
    ("command", "flag", "value", "work"),
    [
        (
            ["run", "--sequence", "{sim}", "--pipeline", "single_view", "--json", "{p}"],
            "--json",
            "/proc/x.json",
            "mvrec.eval.run_sequence.run_sequence",
        ),
        (
            ["run", "--sequence", "{sim}", "--cache", "{p}"],
            "--cache",
            "/proc",
            "mvrec.eval.run_sequence.run_sequence",
        ),
        (
            ["run", "--sequence", "{sim}", "--compare", "--bop-csv", "{p}"],
            "--bop-csv",
            "/proc/x.csv",
            "mvrec.eval.run_sequence.run_sequence",
        ),
        (
            ["bop-score", "--dataset", "{sim}", "--results", "{sim}/dataset_info.json", "--json", "{p}"],
            "--json",
            "/proc/x.json",
            "mvrec.eval.bop_metrics.score_bop19",
        ),
        (["show", "{sim}", "--out", "{p}"], "--out", "/proc/x.png", "mvrec.eval.demo.show_folder"),
        (
            ["bench", "sim", "--quick", "--json", "{p}"],
            "--json",
            "/proc/x.json",
            "mvrec.sim.bench.bench_render",
        ),
        (
            ["bench", "cooperative", "--quick", "--json", "{p}"],
            "--json",
            "/proc/x.json",
            "mvrec.eval.cooperative.bench_cooperative",
        ),
        (["demo", "--out", "{p}"], "--out", "/proc", "mvrec.eval.demo.run_demo"),
        (
            ["recognize", "--models", "{sim}/models", "--scene", "{scene}", "--json", "{p}"],
            "--json",
            "/proc/x.json",
            "mvrec.eval.recognize.run_recognize",
        ),
    ],
)
def test_an_output_root_cannot_write_is_refused_before_the_work(
    tmp_path_factory, monkeypatch, capsys, command, flag, value, work
):
    # As root, `mvrec run ... --json /sys/x.json` ran 42 s and then failed "Permission denied",
    # without naming --json: the check asked os.access, which says yes to root. The check now
    # writes (and removes) a file there; os.access saying yes stands for running as root.
    sim = tmp_path_factory.getbasetemp() / "unwritable_sim"
    if not sim.exists():
        _simulated(sim, "tabletop", 1, 0)
    scene = next(sim.glob("models/*.ply"))
    monkeypatch.setattr("os.access", lambda *_, **__: True)
    _no_work(monkeypatch, work)
    capsys.readouterr()
    assert main([c.format(sim=sim, scene=scene, p=value) for c in command]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mvrec: error: {flag}") and value in err, err
    assert "/proc" in err and ("No such file or directory" in err or "Permission denied" in err), err
    assert "choose a place you can write to" in err and err.count("\n") == 1


def test_show_checks_its_default_output_before_the_work(monkeypatch, capsys):
    # Without --out, show writes DIR/contact_sheet.png: a dataset folder that cannot be written
    # (here /proc/self, which is no dataset either) is named with the flag that would fix it.
    monkeypatch.setattr("os.access", lambda *_, **__: True)
    _no_work(monkeypatch, "mvrec.eval.demo.show_folder")
    assert main(["show", "/proc/self"]) == 2
    err = capsys.readouterr().err
    assert "--out: not given, so the default DIR/contact_sheet.png, /proc/self/contact_sheet.png," in err


def test_the_output_check_keeps_an_existing_file_and_leaves_no_new_one(tmp_path, monkeypatch, capsys):
    # The check opens the output for appending: an existing file is not truncated, a new one
    # is removed again, and so is the file written in an output folder to check it.
    _no_work(monkeypatch, "mvrec.sim.bench.bench_render")
    kept = tmp_path / "kept.json"
    kept.write_text("mine")
    with pytest.raises(AssertionError, match="bench_render ran"):
        main(["bench", "sim", "--quick", "--json", str(kept)])
    assert kept.read_text() == "mine"
    with pytest.raises(AssertionError, match="bench_render ran"):
        main(["bench", "sim", "--quick", "--json", str(tmp_path / "new" / "x.json")])
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["kept.json", "new"]


def test_a_refused_simulation_leaves_no_empty_folder(tmp_path, capsys, monkeypatch):
    # the --out folder was created before the scenario refused --frames 1, so a user found an
    # empty folder named like a result; a folder that was there already stays. The CLI now
    # refuses --frames before it creates anything; a refusal by the simulation itself, after
    # the folder is made, still removes it.
    import mvrec.sim.sequence

    out = tmp_path / "new" / "sim"
    assert main(["simulate", "--scenario", "tabletop_static", "--frames", "1", "--out", str(out)]) == 2
    assert "--frames must be ≥ 2 for --scenario tabletop_static" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()

    def refused(*_: object, **__: object) -> None:
        raise InputError("refused by the scenario")

    monkeypatch.setattr(mvrec.sim.sequence, "run_simulate", refused)
    assert main(["simulate", "--scenario", "tabletop", "--out", str(out)]) == 2
    assert "refused by the scenario" in capsys.readouterr().err
    assert not out.exists()
    out.mkdir()
    assert main(["simulate", "--scenario", "tabletop", "--out", str(out)]) == 2
    assert out.is_dir()


def test_an_output_file_that_is_a_folder_is_refused(tmp_path, capsys):
    assert main(["bench", "sim", "--quick", "--json", str(tmp_path)]) == 2
    assert "is a folder; give a file name" in capsys.readouterr().err
    (tmp_path / "x.json").write_text("{}")
    assert main(["demo", "--out", str(tmp_path / "x.json")]) == 2
    assert "is a file; give a folder" in capsys.readouterr().err


def test_a_late_file_system_error_is_one_line(tmp_path, capsys, monkeypatch):
    """A write that fails after the checks (here a full disk) ends with one line and status 2."""
    import mvrec.sim.bench

    def full_disk(**_: object) -> None:
        raise OSError(28, "No space left on device", str(tmp_path / "figures.json"))

    monkeypatch.setattr(mvrec.sim.bench, "bench_render", full_disk)
    assert main(["bench", "sim", "--quick", "--json", str(tmp_path / "figures.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "figures.json: No space left on device" in err
    with pytest.raises(OSError):
        main(["--debug", "bench", "sim", "--quick", "--json", str(tmp_path / "figures.json")])


def test_a_disk_that_fills_up_at_the_end_is_named_by_its_flag(tmp_path, capsys, monkeypatch):
    # A write that fails after the checks said only "No space left on device", or the file's
    # path: Python gives a failed write no file name. The message now names the flag too.
    import errno
    import pathlib

    import mvrec.eval.cooperative
    import mvrec.sim.bench
    import mvrec.sim.sequence

    def full(*_: object, **__: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    out = tmp_path / "figures.json"
    monkeypatch.setattr(mvrec.sim.bench, "bench_render", lambda **_: {"frames": 1})
    monkeypatch.setattr(pathlib.Path, "write_text", full)  # the CLI's own write of the JSON
    assert main(["bench", "sim", "--quick", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"mvrec: error: --json {out}: No space left on device" in err and err.count("\n") == 1
    monkeypatch.undo()
    monkeypatch.setattr(mvrec.eval.cooperative, "bench_cooperative", full)  # a library's write
    assert main(["bench", "cooperative", "--quick", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"mvrec: error: --json {out}: No space left on device while writing the output" in err

    def image_full(*_: object, **__: object) -> None:  # a file inside the output folder
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "sim" / "rgb" / "0.png"))

    monkeypatch.setattr(mvrec.sim.sequence, "run_simulate", image_full)
    assert main(["simulate", "--scenario", "tabletop", "--out", str(tmp_path / "sim")]) == 2
    err = capsys.readouterr().err
    assert f"mvrec: error: --out {tmp_path / 'sim'}: {tmp_path / 'sim' / 'rgb' / '0.png'}: No space" in err

    def unreadable(*_: object, **__: object) -> None:  # not an output: the file's own message
        raise OSError(errno.EIO, "Input/output error", str(tmp_path / "elsewhere.ply"))

    monkeypatch.setattr(mvrec.sim.bench, "bench_render", unreadable)
    assert main(["bench", "sim", "--quick", "--json", str(out)]) == 2
    assert capsys.readouterr().err.startswith(f"mvrec: error: {tmp_path / 'elsewhere.ply'}: Input/output")


def test_simulate_refuses_a_non_empty_folder(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("mine")
    assert main(["simulate", "--scenario", "tabletop", "--frames", "1", "--out", str(tmp_path)]) == 2
    assert "not an empty folder" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "mine"


@pytest.mark.parametrize("scenario", ["cooperative", "tabletop_static", "tabletop_dynamic"])
def test_simulate_names_frames_and_the_scenario_s_minimum(tmp_path, capsys, scenario):
    # `--frames 1` was refused as "frames: frames must be an integer ≥ 2 views (...)", a
    # Python argument's message that did not name the flag; the help gave no minimum.
    out = tmp_path / "sim"
    assert main(["simulate", "--scenario", scenario, "--frames", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert (
        err.startswith(f"mvrec: error: --frames must be ≥ 2 for --scenario {scenario} (") and "got 1" in err
    )
    assert not out.exists()
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "at least 1, 2 for cooperative, tabletop_static and tabletop_dynamic" in help_text


def test_simulate_s_frame_minimums_are_the_scenarios():
    # The CLI says the minimum first; the scenario builders are what refuse fewer frames.
    from mvrec.cli._commands import _min_frames
    from mvrec.sim.sequence import SCENARIOS

    least = _min_frames()
    assert set(least) <= set(SCENARIOS)
    for name, build in SCENARIOS.items():
        n = least.get(name, (1, ""))[0]
        if n > 1:
            with pytest.raises(InputError):
                build(frames=n - 1, seed=0)
        build(frames=n, seed=0)


def test_simulate_writes_the_image_size_given_with_intrinsics_scaled(tmp_path):
    # `mvrec simulate` always rendered 640 × 480 (the size had no flag), too big for a quick try.
    # The focal length scales with the width (525 px at 640), the principal point stays centred.
    from mvrec.data.images import read_depth_png, read_mask_png, read_rgb

    out = tmp_path / "sim"
    argv = ["--scenario", "tabletop", "--frames", "1", "--width", "160", "--height", "120", "--out", str(out)]
    assert main(["simulate", *argv]) == 0
    scene = out / "test" / "000001"
    assert read_rgb(scene / "rgb" / "000000.png").shape == (120, 160, 3)
    assert read_depth_png(scene / "depth" / "000000.png").shape == (120, 160)
    masks = sorted((scene / "mask_visib").glob("*.png"))
    assert masks and all(read_mask_png(m).shape == (120, 160) for m in masks)
    f = 525.0 * 160 / 640
    K = [f, 0.0, 79.5, 0.0, f, 59.5, 0.0, 0.0, 1.0]
    cameras = json.loads((scene / "scene_camera.json").read_text())
    assert cameras and all(np.allclose(c["cam_K"], K) for c in cameras.values())
    camera = json.loads((out / "camera.json").read_text())
    assert (camera["width"], camera["height"]) == (160, 120)
    assert np.allclose([camera["fx"], camera["fy"], camera["cx"], camera["cy"]], [f, f, 79.5, 59.5])


def test_simulate_keeps_each_scenario_s_own_image_size_unless_one_is_given(tmp_path):
    # The cooperative scenario renders the paper's 384 × 288 camera (400 px focal length); the
    # CLI's 640 × 480 defaults replaced it, so `mvrec simulate --scenario cooperative` wrote
    # another camera than the bench's.  Without --width/--height each scenario keeps its own.
    for scenario, size, f in (("cooperative", (384, 288), 400.0), ("tabletop", (640, 480), 525.0)):
        out = tmp_path / scenario
        assert main(["simulate", "--scenario", scenario, "--frames", "2", "--out", str(out)]) == 0
        camera = json.loads((out / "camera.json").read_text())
        assert (camera["width"], camera["height"]) == size and camera["fx"] == pytest.approx(f)
    out = tmp_path / "given"
    argv = [
        "--scenario",
        "cooperative",
        "--frames",
        "2",
        "--width",
        "192",
        "--height",
        "144",
        "--out",
        str(out),
    ]
    assert main(["simulate", *argv]) == 0
    camera = json.loads((out / "camera.json").read_text())
    assert (camera["width"], camera["height"]) == (192, 144) and camera["fx"] == pytest.approx(200.0)


@pytest.mark.parametrize("flag", ["--width", "--height"])
@pytest.mark.parametrize("value", ["0", "-3", "15", "4097", "100000", "2.5", "wide"])
def test_simulate_refuses_an_image_size_outside_the_simulator_s_range(tmp_path, capsys, flag, value):
    out = tmp_path / "sim"
    with pytest.raises(SystemExit) as exc:  # argparse's refusal, before any work
        main(["simulate", "--scenario", "tabletop", "--frames", "1", flag, value, "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert err.startswith(f"mvrec: error: argument {flag}: expected a whole number in 16..4096 pixels, got ")
    assert f"got {value}" in err or f"got {value!r}" in err
    assert not out.exists()


def test_simulate_s_image_size_range_is_the_scenarios():
    # The CLI refuses a size at parse time; the scenario builders are what refuse it in Python.
    from mvrec.cli._commands import _min_frames
    from mvrec.sim.scene import IMAGE_SIDE_PX
    from mvrec.sim.sequence import SCENARIOS

    lo, hi = IMAGE_SIDE_PX
    least = _min_frames()
    for name, build in SCENARIOS.items():
        n = least.get(name, (1, ""))[0]
        for width, height, refused in ((lo - 1, lo, "width"), (lo, hi + 1, "height")):
            with pytest.raises(InputError, match=f"^{refused} must be an integer in {lo}..{hi} pixels"):
                build(frames=n, seed=0, width=width, height=height)
        sc = build(frames=n, seed=0, width=lo, height=hi)
        assert all((o.intrinsics.width, o.intrinsics.height) == (lo, hi) for o in sc.observers)


def test_simulate_out_that_is_a_file_is_called_a_file(tmp_path, capsys):
    a_file = tmp_path / "a_file"
    a_file.write_text("mine")
    assert main(["simulate", "--scenario", "tabletop", "--frames", "1", "--out", str(a_file)]) == 2
    assert f"--out {a_file} is a file; give a folder" in capsys.readouterr().err
    assert a_file.read_text() == "mine"


def test_simulate_then_show(tmp_path):
    out = _simulated(tmp_path / "sim", "tabletop", 2, 3)
    assert (out / "models" / "models_info.json").is_file()
    sheet = tmp_path / "sheet.png"
    assert main(["show", str(out), "--out", str(sheet)]) == 0
    assert sheet.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("files", "folders", "layout"),
    [(("rgb.txt", "depth.txt"), (), "TUM RGB-D"), ((), ("color", "depth"), "Open3D (Redwood)")],
)
def test_show_names_run_for_a_recording_that_is_not_bop(tmp_path, capsys, files, folders, layout):
    # A user tried `mvrec show` on a Redwood and a TUM folder first: it said only that the
    # folder has neither models/ nor test/. It reads BOP datasets only, and now says which
    # command reads the folder given.
    for name in files:
        (tmp_path / name).write_text("")
    for name in folders:
        (tmp_path / name).mkdir()
    assert main(["show", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path} is a recording in the {layout} layout, and show reads BOP datasets only" in err
    assert f"`mvrec run --sequence {tmp_path}` reads this one" in err
    assert not (tmp_path / "contact_sheet.png").exists()


def test_bench_sim_quick_writes_its_figures(tmp_path):
    path = tmp_path / "sim.json"
    assert main(["bench", "sim", "--quick", "--json", str(path)]) == 0
    figures = json.loads(path.read_text())
    assert figures["objects"] == 10
    assert figures["frames"] >= 1
    assert figures["ms_per_frame_median"] > 0


def test_same_seed_same_files(tmp_path):
    outs = []
    for name in ("a", "b"):
        outs.append(_simulated(tmp_path / name, "floor", 2, 7))
    files_a = sorted(p.relative_to(outs[0]) for p in outs[0].rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(outs[1]) for p in outs[1].rglob("*") if p.is_file())
    assert files_a == files_b and len(files_a) > 10
    for rel in files_a:
        assert (outs[0] / rel).read_bytes() == (outs[1] / rel).read_bytes(), rel
    other = _simulated(tmp_path / "c", "floor", 2, 8)
    assert (other / "test" / "000001" / "scene_gt.json").read_bytes() != (
        outs[0] / "test" / "000001" / "scene_gt.json"
    ).read_bytes()


@pytest.mark.data
def test_recognize_finds_the_milk_carton(tmp_path, data_dir):
    # The user's command end to end on the real Kinect scene: one detection, JSON and .anno written.
    import shutil

    src = data_dir / "pcl_milk_recognition"
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(src / "milk_model.pcd", models / "milk.pcd")
    out = tmp_path / "out" / "milk.json"
    r = _run(
        "recognize",
        "--models",
        str(models),
        "--scene",
        str(src / "milk_cartoon_all_small_clorox.pcd"),
        "--json",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    assert "SIFT" not in r.stdout  # "note: 0 SIFT keypoints" was printed, though SIFT is never used
    detections = json.loads(out.read_text())["detections"]
    assert [d["model"] for d in detections] == ["milk"]
    pose = detections[0]["pose"]
    assert len(pose) == 4 and all(len(row) == 4 for row in pose)
    assert 0.0 < detections[0]["confidence"] <= 1.0
    assert out.with_suffix(".anno").read_text().startswith("milk")
    assert "milk  confidence" in r.stdout
    assert "models: milk\n" in r.stdout  # which models were loaded is said


@pytest.mark.data
def test_recognize_says_which_models_lost_to_another_on_the_same_points(tmp_path, data_dir, capsys):
    # A user's folder: the milk model and the carton cut twice out of the scene (with and without
    # colour).  One detection was printed and nothing about the others; the cut-out that lost in
    # verification is now named in a note, with the one reported.
    import shutil

    src = data_dir / "pcl_milk_recognition"
    models = tmp_path / "models"
    models.mkdir()
    for name in ("milk_model", "milk_scene_segment", "milk_scene_segment_color"):
        shutil.copy(src / f"{name}.pcd", models)
    out = tmp_path / "d.json"
    argv = ["recognize", "--models", str(models), "--scene", str(src / "milk_cartoon_all_small_clorox.pcd")]
    assert main([*argv, "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    (d,) = json.loads(out.read_text())["detections"]
    (other,) = {"milk_scene_segment", "milk_scene_segment_color"} - {d["model"]}
    notes = [line for line in printed.splitlines() if line.startswith("note: ")]
    assert any(
        n.startswith(f"note: a hypothesis of {other} (confidence ")
        and f"explained the same scene points as {d['model']} and was not reported" in n
        for n in notes
    ), printed


@pytest.mark.data
def test_recognize_prints_poses_in_metres_for_millimetre_files(tmp_path, data_dir, capsys):
    # The milk carton and its scene written in millimetres, read with --units mm: the printed
    # pose is the JSON's, in metres, and says so (a translation of 0.16 read as 0.16 mm).
    from mvrec.data import read_pcd, write_pcd
    from mvrec.geometry import PointCloud

    src = data_dir / "pcl_milk_recognition"
    files = {
        "milk_model.pcd": tmp_path / "models" / "milk.pcd",
        "milk_cartoon_all_small_clorox.pcd": tmp_path / "scene.pcd",
    }
    (tmp_path / "models").mkdir()
    for name, to in files.items():
        cloud = read_pcd(src / name)
        write_pcd(to, PointCloud(points=np.asarray(cloud.points) * 1e3, colors=cloud.colors))
    out = tmp_path / "milk.json"
    argv = ["recognize", "--models", str(tmp_path / "models"), "--scene", str(tmp_path / "scene.pcd")]
    assert main([*argv, "--units", "mm", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    (d,) = json.loads(out.read_text())["detections"]
    assert 0.05 < np.linalg.norm(np.array(d["pose"])[:3, 3]) < 1.0  # metres
    assert "milk  confidence" in printed and "pose (model to scene, metres):" in printed
    shown = printed.split("metres):")[1].split()[:16]
    assert np.allclose(np.array(shown, dtype=float).reshape(4, 4), d["pose"], atol=1e-4)


@pytest.mark.data
def test_recognize_takes_millimetre_models_with_a_metre_scene(tmp_path, data_dir, capsys):
    # Millimetre meshes or clouds and a Kinect cloud in metres: --units read both files in one
    # unit, so "give --units mm" (for the models) was followed by "drop --units mm" (for the
    # scene), and no command could run.  --scene-units sets the scene's.
    from mvrec.data import read_pcd, write_pcd
    from mvrec.geometry import PointCloud

    src = data_dir / "pcl_milk_recognition"
    models = tmp_path / "models"
    models.mkdir()
    cloud = read_pcd(src / "milk_model.pcd")
    write_pcd(models / "milk.pcd", PointCloud(points=np.asarray(cloud.points) * 1e3, colors=cloud.colors))
    scene = src / "milk_cartoon_all_small_clorox.pcd"
    argv = ["recognize", "--models", str(models), "--scene", str(scene), "--units", "mm"]
    assert main(argv) == 2
    assert "--scene-units m" in capsys.readouterr().err
    out = tmp_path / "milk.json"
    assert main([*argv, "--scene-units", "m", "--json", str(out)]) == 0
    (d,) = json.loads(out.read_text())["detections"]
    assert d["model"] == "milk" and d["confidence"] > 0.9
    assert 0.05 < np.linalg.norm(np.array(d["pose"])[:3, 3]) < 1.0  # metres, the scene's frame


def test_recognize_scale_flags_are_read_in_the_files_units():
    # --units mm: a 10 mm keypoint spacing is 0.01 m inside; verification shares the resolution.
    import argparse

    from mvrec.cli._commands import _scaled
    from mvrec.eval.recognize import RecognizeConfig

    def args(units: str) -> argparse.Namespace:
        return argparse.Namespace(
            units=units,
            keypoint_spacing=10.0,
            support_radius=30.0,
            resolution=3.0,
            normal_radius=9.0,
            min_cluster=5,
        )

    cfg = _scaled(RecognizeConfig(), args("mm"))
    fe = cfg.front_end
    assert (fe.uniform_leaf, fe.support_radius, fe.cloud_resolution, fe.normal_radius) == pytest.approx(
        (0.01, 0.03, 0.003, 0.009)
    )
    assert cfg.recognition.verification.resolution == pytest.approx(0.003)
    assert cfg.recognition.grouping.min_cluster_size == 5
    # The same numbers read as metres are no object's feature sizes: refused, naming the flag.
    with pytest.raises(InputError, match=r"--keypoint-spacing 10 is 10 m.*add --units mm"):
        _scaled(RecognizeConfig(), args("m"))
    none = argparse.Namespace(
        units="m",
        keypoint_spacing=None,
        support_radius=None,
        resolution=None,
        normal_radius=None,
        min_cluster=None,
    )
    assert _scaled(RecognizeConfig(), none) == RecognizeConfig()


@pytest.mark.data
@pytest.mark.parametrize("scan", ["bun180.ply", "ear_back.ply"])
def test_recognize_finds_the_bunny_with_its_scale_flags(tmp_path, data_dir, capsys, scan):
    """The command the help gives for the bunny, on a real scan, the model moved by a seeded rigid
    motion: one detection, within 5° and 1 cm of the registration in bun.conf.  These two scans
    need the scale flags: with V4R's defaults (and --viewpoint) the other eight were found, these
    not.  Without --viewpoint the scans' normals point every way and nearly nothing is found."""

    from scipy.spatial.transform import Rotation

    from mvrec.data.ply import read_ply_mesh, write_ply
    from mvrec.data.scan_conf import read_scan_conf
    from mvrec.geometry import invert, rotation_error

    root = data_dir / "stanford_bunny_scans"
    rng = np.random.default_rng(41)
    M = np.eye(4)
    M[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    M[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    mesh = read_ply_mesh(root / "reconstruction" / "bun_zipper.ply").transformed(M)
    models = tmp_path / "models"
    models.mkdir()
    write_ply(models / "bunny.ply", mesh)
    out = tmp_path / "bunny.json"
    scale = "--keypoint-spacing 0.01 --support-radius 0.03 --resolution 0.003 --normal-radius 0.009"
    argv = ["recognize", "--models", str(models), "--scene", str(root / "data" / scan), "--json", str(out)]
    assert main([*argv, *scale.split(), "--min-cluster", "5", "--viewpoint", "0", "0", "1"]) == 0
    detections = json.loads(out.read_text())["detections"]
    assert [d["model"] for d in detections] == ["bunny"], capsys.readouterr().out
    T = np.array(detections[0]["pose"])
    T_gt = invert(read_scan_conf(root / "data" / "bun.conf").T_world_scan[scan]) @ invert(M)
    centroid = mesh.vertices.mean(axis=0)
    assert np.degrees(rotation_error(T, T_gt)) <= 5.0
    assert np.linalg.norm(T[:3, :3] @ centroid + T[:3, 3] - (T_gt[:3, :3] @ centroid + T_gt[:3, 3])) <= 0.01


def test_recognize_help_states_the_configs_scale_defaults(capsys):
    # The help's defaults are written out (the CLI does not import the pipeline to build its
    # parser); they must be the config's.
    from mvrec.eval.recognize import RecognizeConfig

    with pytest.raises(SystemExit):
        main(["recognize", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    cfg = RecognizeConfig()
    fe = cfg.front_end
    for flag, value in (
        ("--keypoint-spacing D voxel side of the uniform keypoint sampling", fe.uniform_leaf),
        ("--support-radius R radius of the SHOT descriptor support", fe.support_radius),
        ("--resolution D voxel side of the dense clouds", fe.cloud_resolution),
        ("--normal-radius R neighbourhood of the normals", fe.normal_radius),
    ):
        start = text.index(flag)
        assert f"(default {value:g} m" in text[start : start + 160], flag
    assert cfg.recognition.verification.resolution == fe.cloud_resolution
    assert f"(default {cfg.recognition.grouping.min_cluster_size}, the paper's" in text


@pytest.mark.data
def test_recognize_reads_one_folder_per_model_and_warns_in_one_line(tmp_path, data_dir):
    # YCB's layout (<object>/textured_simple_reoriented.obj); the cracker box's .mtl names a
    # texture that is not there, which the CLI reports as one warning line, not Python's
    # file:line form.  The scene is the side of the mesh that faces a camera.
    import shutil

    from mvrec.data import write_pcd
    from mvrec.data.obj import read_obj
    from mvrec.geometry import PointCloud

    src = data_dir / "ycb_video_meshes_subset" / "YcbCrackerBox"
    models = tmp_path / "models" / "cracker_box"
    models.mkdir(parents=True)
    for f in src.iterdir():
        shutil.copy(f, models / f.name)
    with pytest.warns(UserWarning, match="texture"):
        mesh = read_obj(models / "textured_simple_reoriented.obj")
    from scipy.spatial.transform import Rotation

    pts, normals = mesh.sample_points(30000, rng=np.random.default_rng(0))
    R = Rotation.from_euler("xyz", [35, 40, 10], degrees=True).as_matrix()  # three faces in view
    centre = pts.mean(axis=0)
    pts = (pts - centre) @ R.T + np.array([0.0, 0.0, 0.8])  # 0.8 m in front of a camera at the origin
    seen = np.einsum("ij,ij->i", normals @ R.T, -pts) > 0  # the faces towards it (the box is convex)
    scene = tmp_path / "scene.pcd"
    write_pcd(scene, PointCloud(points=pts[seen]))
    out = tmp_path / "d.json"
    r = _run("recognize", "--models", str(tmp_path / "models"), "--scene", str(scene), "--json", str(out))
    assert r.returncode == 0, r.stderr
    assert "mvrec: warning: " in r.stderr and "texture file" in r.stderr
    assert "UserWarning" not in r.stderr
    detections = json.loads(out.read_text())["detections"]
    assert [d["model"] for d in detections] == ["cracker_box"]
    T = np.array(detections[0]["pose"])
    assert np.linalg.norm(T[:3, :3] @ centre + T[:3, 3] - [0.0, 0.0, 0.8]) <= 0.01


@pytest.mark.data
def test_recognize_cache_skips_the_model_training_on_the_next_scene(tmp_path, data_dir, capsys):
    # Same models and settings, second scene: the milk carton's features come from the cache
    # and the detection is the same.
    import shutil

    src = data_dir / "pcl_milk_recognition"
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(src / "milk_model.pcd", models / "milk.pcd")
    scene = str(src / "milk_cartoon_all_small_clorox.pcd")
    runs = []
    for k in range(2):
        out = tmp_path / f"run{k}.json"
        argv = ["recognize", "--models", str(models), "--scene", scene, "--cache", str(tmp_path / "cache")]
        assert main([*argv, "--json", str(out)]) == 0
        runs.append((capsys.readouterr().out, json.loads(out.read_text())["detections"]))
    assert "models from the cache" not in runs[0][0]
    assert "models from the cache: milk" in runs[1][0]
    assert [d["model"] for d in runs[1][1]] == ["milk"]
    assert np.allclose(runs[0][1][0]["pose"], runs[1][1][0]["pose"], atol=1e-9)
    # Other settings are another key: not read from the cache.
    assert main([*argv, "--keypoint-spacing", "0.03"]) == 0
    assert "models from the cache" not in capsys.readouterr().out


def test_run_reports_world_poses_of_the_simulated_objects(tmp_path, capsys):
    # `mvrec run --compare` on the BOP folder `mvrec simulate` writes, with the dataset's own
    # models: every object featint reports at every step stands within 3 cm of a true object of
    # its model (the featint bench's TP rule), in the world frame the JSON says; both pipelines
    # are scored against the folder's ground truth, and the printed figures are the JSON's.
    from mvrec.data import read_bop_dataset

    sim = _simulated(tmp_path / "sim", "tabletop_static", 3, 4)
    out = tmp_path / "run.json"
    argv = [
        "run",
        "--sequence",
        str(sim),
        "--compare",
        "--json",
        str(out),
        "--cache",
        str(tmp_path / "cache"),
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    result = json.loads(out.read_text())
    assert list(result["runs"]) == ["featint", "single_view"]
    featint = result["runs"]["featint"]
    assert len(featint["steps"]) == 3
    sequence, _ = read_bop_dataset(sim)
    truth = [
        (g.model, (f.T_world_cam @ g.T_cam_obj)[:3, 3])
        for f in sequence.frames
        for g in sequence.ground_truth_of(f).objects
        if g.in_database
    ]
    found = [o for step in featint["steps"] for o in step["objects"]]
    assert found, printed
    for o in found:
        p = np.array(o["pose"])[:3, 3]
        assert min(np.linalg.norm(p - q) for m, q in truth if m == o["model"]) <= 0.03, o
    assert sum(step["tp"] for step in featint["steps"]) == len(found) == featint["score"]["tp"]
    assert printed.count("t=") == 3
    for name, run in result["runs"].items():
        assert f"{name}: " in printed and f"recall {run['score']['recall']:.3f}" in printed
        # a TP is a centroid within 3 cm; the share also within 30° of the true rotation is printed
        s = run["score"]
        assert 0.0 <= s["pose_recall"] <= s["recall"] and f"pose within 30° {s['pose_recall']:.3f}" in printed


def test_run_prints_each_step_s_notes_under_it(tmp_path, capsys):
    # The reason objects vanish from a step (featint's "camera ICP failed ... odometry kept")
    # was only in --json. Each step's notes now follow its line, indented, in the JSON's order.
    sim = _one_model_tabletop(tmp_path / "sim", 2, 4)
    out = tmp_path / "run.json"
    capsys.readouterr()
    assert main(["run", "--sequence", str(sim), "--pipeline", "single_view", "--json", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    steps = json.loads(out.read_text())["runs"]["single_view"]["steps"]
    assert all(step["notes"] for step in steps)  # each view's keypoints, at least
    starts = [i for i, line in enumerate(lines) if line.startswith("t=")]
    assert len(starts) == len(steps) == 2
    for start, step in zip(starts, steps, strict=True):
        under = [line for line in lines[start + 1 :] if line.startswith("  - ")]
        under = under[: len(step["notes"])]
        assert under == [f"  - {note}" for note in step["notes"]], (under, step["notes"])
        assert lines[start + 1 : start + 1 + len(under)] == under


def test_run_json_documents_its_own_format_and_how_to_get_scene_estimates(tmp_path, capsys):
    # A user fed a step of `mvrec run --json` to SceneEstimate.from_dict, which failed: the run
    # JSON is a format of its own ("pose", "aspect_deg"), not to_dict's ("T_world_obj",
    # "aspect_angle_deg"). The help, the README and run_sequence's docstring now say so, name
    # every key, and give the recipe for SceneEstimates, whose poses are the JSON's.
    import re
    from pathlib import Path

    from mvrec.data import SceneEstimate
    from mvrec.eval.run_sequence import read_sequence, run_sequence
    from mvrec.pipelines.featint import build_database, make_recognizer

    sim = _one_model_tabletop(tmp_path / "sim", 2, 4)
    out = tmp_path / "run.json"
    argv = ["run", "--sequence", str(sim), "--pipeline", "single_view", "--json", str(out)]
    assert main([*argv, "--cache", str(tmp_path / "cache")]) == 0
    steps = json.loads(out.read_text())["runs"]["single_view"]["steps"]
    with pytest.raises(InputError, match="not an estimate as to_dict writes it"):
        SceneEstimate.from_dict(steps[0])
    # the recipe the docs give (with the pipeline run here)
    sequence, models = read_sequence(sim)
    rec = make_recognizer("single_view", build_database(models, cache_dir=str(tmp_path / "cache")))
    estimates = [rec.step(frames) for _, frames in sequence.steps()]
    found = 0
    for estimate, step in zip(estimates, steps, strict=True):
        assert [o.model for o in estimate.objects] == [o["model"] for o in step["objects"]]
        for o, listed in zip(estimate.objects, step["objects"], strict=True):
            np.testing.assert_allclose(o.T_world_obj, listed["pose"], atol=1e-12)
            found += 1
    assert found
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    readme = " ".join((Path(__file__).resolve().parents[2] / "README.md").read_text().split())
    (paragraph,) = re.findall(r"`mvrec run --json OUT` writes .*? are the JSON's poses\.", readme)
    doc = " ".join(run_sequence.__doc__.split())
    keys = {k for step in steps for k in step} | {k for step in steps for o in step["objects"] for k in o}
    keys.add("aspect_deg")  # the VFH pipelines'
    for text in (help_text, paragraph, doc):
        assert "SceneEstimate.to_dict" in text and "model-to-world" in text and "make_recognizer" in text
        unnamed = sorted(k for k in keys if f'"{k}"' not in text and f"``{k}``" not in text)
        assert not unnamed, unnamed
    assert (
        "rec = make_recognizer(" in paragraph and "rec.step(frames) for _, frames in sequence.steps()" in doc
    )


def test_run_says_a_note_of_every_step_once_and_caps_a_step_s(monkeypatch, capsys, tmp_path):
    # A note at every step (a colourless model's "colour term off") would repeat under each
    # step: it is said once; a step with very many notes shows the first ones and a count.
    import mvrec.cli._commands as commands
    import mvrec.eval.run_sequence

    many = [f"hypothesis {k} dropped" for k in range(commands.MAX_STEP_NOTES + 3)]
    steps = [
        {"t": 0.0, "objects": [], "notes": ["model 'x' has no colour: colour term off for it", "0 SIFT"]},
        {"t": 1.0, "objects": [], "notes": [*many, "model 'x' has no colour: colour term off for it"]},
    ]
    result = {
        "database": {"models": ["x"], "no_keypoints": []},
        "runs": {"featint": {"steps": steps, "score": None, "seconds": 1.0}},
        "seconds_database": 0.0,
    }
    monkeypatch.setattr(mvrec.eval.run_sequence, "run_sequence", lambda *_, **__: result)
    sim = _simulated(tmp_path / "sim", "tabletop", 2, 0)
    capsys.readouterr()
    assert main(["run", "--sequence", str(sim)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == "note (at every step): model 'x' has no colour: colour term off for it"
    assert lines[2:4] == ["t=0.000 s: no known object", "  - 0 SIFT"]
    assert lines[4] == "t=1.000 s: no known object"
    assert lines[5 : 5 + commands.MAX_STEP_NOTES] == [f"  - {n}" for n in many[: commands.MAX_STEP_NOTES]]
    assert lines[5 + commands.MAX_STEP_NOTES] == "  - and 3 more notes (--json lists them all)"
    assert sum("colour term off" in line for line in lines) == 1


def test_run_takes_a_bop_dataset_s_models_from_elsewhere(tmp_path, capsys):
    # BOP ships a dataset's test split and its models as archives of their own
    # (ycbv_test_bop19.zip, ycbv_models.zip): a folder with test/ but no models/ runs with
    # --models naming the BOP models folder, read as the dataset's own models, so the ground
    # truth is scored; without it the error names the missing file and says what to give.
    sim = _one_model_tabletop(tmp_path / "sim", 2, 4)
    models = (sim / "models").rename(tmp_path / "bop_models")
    out = tmp_path / "run.json"
    capsys.readouterr()
    argv = ["run", "--sequence", str(sim), "--pipeline", "single_view"]
    assert main([*argv, "--models", str(models), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    result = json.loads(out.read_text())
    assert result["database"]["models"] == ["box_02"] and "score_note" not in result
    score = result["runs"]["single_view"]["score"]
    assert score is not None and score["tp"] > 0 and f"recall {score['recall']:.3f}" in printed
    r = _run(*argv)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    # The reader's message, the one source (the CLI had a second, worded otherwise).
    assert f"{sim / 'models' / 'models_info.json'}: file not found: the dataset has no models" in r.stderr
    assert (
        "pass the BOP models folder (models_info.json, obj_XXXXXX.ply) as models_dir= (--models" in r.stderr
    )
    # A folder of meshes is not one: its files' names cannot be matched to the obj_ids.
    assert main([*argv, "--models", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path / 'models_info.json'}: file not found, so models_dir is not a BOP models folder" in err
    assert "cannot be matched to the ground truth's obj_ids" in err


def test_run_max_frames_runs_and_scores_the_first_frames_only(tmp_path, capsys):
    # A long recording tried on a few frames: --max-frames 2 of a 3-frame BOP folder runs two
    # steps, scored against those two frames' ground truth only (the score's counts are the
    # steps'), and says that it left frames out.
    sim = _one_model_tabletop(tmp_path / "sim", 3, 4)
    out = tmp_path / "run.json"
    capsys.readouterr()
    argv = ["run", "--sequence", str(sim), "--pipeline", "single_view", "--json", str(out)]
    assert main([*argv, "--max-frames", "2"]) == 0
    printed = capsys.readouterr().out
    run = json.loads(out.read_text())["runs"]["single_view"]
    assert len(run["steps"]) == 2 and printed.count("t=") == 2
    assert "the first 2 of 3 frames (--max-frames), database: box_02" in printed
    for key in ("tp", "fp", "fn"):
        assert run["score"][key] == sum(step[key] for step in run["steps"])
    assert run["score"]["tp"] + run["score"]["fn"] > 0  # box_02 is seen in those frames
    assert main([*argv, "--max-frames", "5"]) == 0  # more than there are: all of them
    printed = capsys.readouterr().out
    assert printed.count("t=") == 3 and "3 frames, database: box_02" in printed


def test_run_odometry_hmm_on_a_simulated_floor_run(tmp_path, capsys):
    # `mvrec run --pipeline odometry_hmm --compare` on the BOP folder of `mvrec simulate
    # --scenario floor_multi`: the aspect database is learnt from the camera mount measured on
    # the first frame's floor (the simulated robot's: 0.6 m, 0.21 rad), every estimate stands
    # at a true object (within the 0.5 m the scoring pairs at), and the printed scores are the
    # JSON's.
    import math

    from mvrec.data import read_bop_dataset
    from mvrec.sim.odometry_runs import CAMERA_HEIGHT, CAMERA_TILT

    sim = _simulated(tmp_path / "sim", "floor_multi", 6, 1)
    out = tmp_path / "run.json"
    assert (
        main(["run", "--sequence", str(sim), "--pipeline", "odometry_hmm", "--compare", "--json", str(out)])
        == 0
    )
    printed = capsys.readouterr().out
    result = json.loads(out.read_text())
    assert list(result["runs"]) == ["odometry_hmm", "single_view_vfh"] and "database" not in result
    mount = result["aspect_database"]
    assert abs(mount["camera_height"] - CAMERA_HEIGHT) < 0.01
    assert abs(mount["camera_tilt_deg"] - math.degrees(CAMERA_TILT)) < 1.0
    assert mount["views"] == 8 * len(mount["models"]) and mount["left_out"] == []
    sequence, _ = read_bop_dataset(sim)
    for frame, step in zip(sequence.frames, result["runs"]["odometry_hmm"]["steps"], strict=True):
        truth = [(frame.T_world_cam @ g.T_cam_obj)[:3, 3] for g in sequence.ground_truth_of(frame).objects]
        assert step["objects"], step
        for o in step["objects"]:  # the odometry frame drifts by centimetres over six frames
            p = np.array(o["pose"])[:3, 3]
            assert min(np.linalg.norm(p[:2] - q[:2]) for q in truth) <= 0.5, o
            assert -180.0 <= o["aspect_deg"] <= 180.0
    assert printed.count("t=") == 6 and "aspect " in printed
    for name, run in result["runs"].items():
        s = run["score"]
        assert s["tp"] == sum(step["tp"] for step in run["steps"]) > 0
        assert f"{name}: " in printed and f"recall {s['recall']:.3f}" in printed
        assert f"aspect within 22.5° {s['orientation_recall']:.3f}" in printed


def test_run_odometry_hmm_refuses_clouds_and_a_first_frame_without_floor(tmp_path):
    # The VFH views are rendered from meshes; the camera mount is measured on the first
    # frame's floor.  Both are said before anything is trained.
    from mvrec.data import CameraIntrinsics, Frame, ObjectModel, Sequence
    from mvrec.errors import InputError
    from mvrec.eval.run_sequence import run_sequence
    from mvrec.geometry import PointCloud
    from mvrec.pipelines.feature_database import CloudModel
    from mvrec.sim.objects import make_object

    K = CameraIntrinsics(fx=50.0, fy=50.0, cx=31.5, cy=23.5, width=64, height=48)
    wall = Frame(
        t=0.0, observer="r", intrinsics=K, depth=np.full((48, 64), 1.5, np.float32), T_world_cam=np.eye(4)
    )
    seq = Sequence(frames=(wall,))
    box = make_object("box", name="box", rng=0, size=0.3)
    cloud = CloudModel(name="scan", cloud=PointCloud(points=np.asarray(box.mesh.vertices)))
    with pytest.raises(InputError, match="models without a mesh: scan"):
        run_sequence(seq, [box, cloud], pipelines=("odometry_hmm",))
    with pytest.raises(InputError, match=r"first frame \(t=0 s\) shows no floor"):
        run_sequence(seq, [box], pipelines=("odometry_hmm", "single_view_vfh"))
    with pytest.raises(InputError, match="pipelines must be distinct names among"):
        run_sequence(seq, [ObjectModel(name="x")], pipelines=("odometry",))


@pytest.mark.data
def test_run_reads_an_open3d_recording(tmp_path, data_dir, capsys):
    # Open3D's living-room sample (no known object in it) through the Redwood reader, the
    # featint pipeline taking odometry.log's poses: five steps, nothing reported.
    from mvrec.data.ply import write_ply
    from mvrec.sim.objects import make_object

    models = tmp_path / "models"
    models.mkdir()
    write_ply(models / "box.ply", make_object("box", name="box", rng=0, size=0.15).mesh)
    seq = data_dir / "open3d_rgbd_samples" / "synthetic_redwood_livingroom1_5frames"
    assert main(["run", "--sequence", str(seq), "--models", str(models)]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("t=")]
    assert lines == [f"t={k:.3f} s: no known object" for k in range(5)]


def test_run_refuses_frames_without_a_pose_before_training(tmp_path, capsys):
    # A TUM folder without --odometry or groundtruth.txt: featint cannot transfer anything
    # between views, and says how to fix it before the database is built.
    from mvrec.data.images import write_depth_png, write_rgb

    (tmp_path / "rgb").mkdir()
    (tmp_path / "depth").mkdir()
    write_rgb(tmp_path / "rgb" / "1.png", np.zeros((24, 32, 3), np.uint8))
    write_depth_png(tmp_path / "depth" / "1.png", np.ones((24, 32), np.float32), depth_scale_mm=0.2)
    (tmp_path / "rgb.txt").write_text("1.0 rgb/1.png\n")
    (tmp_path / "depth.txt").write_text("1.0 depth/1.png\n")
    camera = tmp_path / "camera.json"
    camera.write_text(
        json.dumps({"width": 32, "height": 24, "intrinsic_matrix": [50, 0, 0, 0, 50, 0, 15.5, 11.5, 1]})
    )
    r = _run("run", "--sequence", str(tmp_path), "--models", "/nonexistent", "--camera", str(camera))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "1 of 1 frames have no camera pose" in r.stderr and "give --odometry" in r.stderr
    assert "or use --pipeline single_view" in r.stderr
    # without --max-gap the message gives the reader's default tolerance (the CLI kept a copy)
    assert "gaps over 0.1 s; --max-gap sets it" in r.stderr
    # The odometry HMM has no pose-free baseline to point to: single_view_vfh needs poses too.
    argv = ["run", "--sequence", str(tmp_path), "--models", "/nonexistent", "--camera", str(camera)]
    assert main([*argv, "--pipeline", "odometry_hmm"]) == 2
    err = capsys.readouterr().err
    assert "the odometry_hmm pipeline needs one per frame: give --odometry" in err
    assert "single_view" not in err


def test_run_takes_tum_timing_tolerances(tmp_path):
    # Colour images 40 ms after their depth images: TUM's 20 ms pairs none; --max-dt 0.05 pairs
    # them all, and the run goes on to the next check (no pose per frame).
    from mvrec.data.images import write_depth_png, write_rgb

    (tmp_path / "rgb").mkdir()
    (tmp_path / "depth").mkdir()
    for k in range(2):
        write_rgb(tmp_path / "rgb" / f"{k}.png", np.zeros((24, 32, 3), np.uint8))
        write_depth_png(tmp_path / "depth" / f"{k}.png", np.ones((24, 32), np.float32), depth_scale_mm=0.2)
    (tmp_path / "rgb.txt").write_text("1.04 rgb/0.png\n2.04 rgb/1.png\n")
    (tmp_path / "depth.txt").write_text("1.0 depth/0.png\n2.0 depth/1.png\n")
    camera = tmp_path / "camera.json"
    camera.write_text(
        json.dumps({"width": 32, "height": 24, "intrinsic_matrix": [50, 0, 0, 0, 50, 0, 15.5, 11.5, 1]})
    )
    argv = ["run", "--sequence", str(tmp_path), "--models", "/nonexistent", "--camera", str(camera)]
    r = _run(*argv)
    assert r.returncode == 2 and "no depth image has a colour image within max_dt = 0.02 s" in r.stderr
    r = _run(*argv, "--max-dt", "0.05", "--max-gap", "0.5")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert (
        "2 of 2 frames have no camera pose" in r.stderr and "gaps over 0.5 s; --max-gap sets it" in r.stderr
    )


def _tum_folder_of_millimetre_depth(folder):
    """A one-frame TUM layout in ``folder`` whose depth PNG holds millimetres (1.861 m), and its
    camera JSON's path."""
    from mvrec.data.images import write_depth_png, write_rgb

    (folder / "rgb").mkdir()
    (folder / "depth").mkdir()
    write_rgb(folder / "rgb" / "1.png", np.zeros((24, 32, 3), np.uint8))
    write_depth_png(folder / "depth" / "1.png", np.full((24, 32), 1.861, np.float32), depth_scale_mm=1.0)
    (folder / "rgb.txt").write_text("1.0 rgb/1.png\n")
    (folder / "depth.txt").write_text("1.0 depth/1.png\n")
    camera = folder / "camera.json"
    camera.write_text(
        json.dumps({"width": 32, "height": 24, "intrinsic_matrix": [50, 0, 0, 0, 50, 0, 15.5, 11.5, 1]})
    )
    return camera


def test_run_warns_of_millimetre_depth_in_a_tum_layout(tmp_path):
    # Millimetre depth PNGs in a TUM layout were read at TUM's 5000 per metre, 5× too near,
    # and mvrec run went on without a word; the reader's warning is shown as mvrec's.
    camera = _tum_folder_of_millimetre_depth(tmp_path)
    r = _run("run", "--sequence", str(tmp_path), "--models", "/nonexistent", "--camera", str(camera))
    assert r.returncode == 2 and "1 of 1 frames have no camera pose" in r.stderr  # the run's next check
    warned = [ln for ln in r.stderr.splitlines() if ln.startswith("mvrec: warning: ")]
    assert len(warned) == 1 and "median depth of 0.372 m" in warned[0] and "it would be 1.86 m" in warned[0]
    assert "DepthScaleWarning" not in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    ("command", "message"),
    [
        (["recognize", "--models", ".", "--scene", "README.md", "--json", "{t}/res.anno"], "ending in .json"),
        (["bench", "cooperative", "--quick", "--json", "{t}/coop.png"], "ending in .json"),
        (["show", "{t}", "--out", "{t}/sheet.txt"], "ending in .png, got '.txt'"),
        (
            ["simulate", "--scenario", "tabletop", "--seed", "-5", "--out", "{t}/sim"],
            "argument --seed: expected a whole",
        ),
        (
            ["run", "--sequence", "src", "--pipeline", "single_view", "--compare"],
            "single_view is itself a baseline",
        ),
        (["run", "--sequence", "src", "--units", "mm"], "no --models was given"),
        (
            ["recognize", "--models", ".", "--scene", "README.md", "--support-radius", "2"],
            "--support-radius 2 is 2 m, above the 0.5 m",
        ),
    ],
)
def test_arguments_that_would_lose_or_misread_output_are_refused(tmp_path, capsys, command, message):
    try:
        code = main([c.format(t=tmp_path) for c in command])
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "sim").exists()  # nothing left behind


@pytest.mark.parametrize(
    ("command", "usage"),
    [
        (["run", "--sequence", "x", "--unknown-flag"], "usage: mvrec run [-h] --sequence SEQUENCE"),
        (["recognize", "--models", "a", "--scene", "b", "extra"], "usage: mvrec recognize [-h]"),
        (["bench", "sim", "--json", "x.json", "--unknown-flag"], "usage: mvrec bench sim [-h]"),
    ],
)
def test_an_unknown_argument_shows_the_subcommand_s_usage(capsys, command, usage):
    # `mvrec run ... --unknown-flag` showed `usage: mvrec [-h] ...`, which lists no flag of run's.
    with pytest.raises(SystemExit) as exc:
        main(command)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(usage) and f"mvrec: error: unrecognized arguments: {command[-1]}" in err


def test_run_refuses_odometry_for_some_frames_only(tmp_path, capsys):
    # A BOP folder whose scene_mvrec.json lost one image's odometry: that frame would take the
    # ground-truth pose, another reference frame, so the run stops before training.
    seq = _simulated(tmp_path / "seq", "tabletop", 3, 0)
    capsys.readouterr()
    (path,) = seq.glob("test/*/scene_mvrec.json")
    meta = json.loads(path.read_text())
    del meta["images"]["1"]["T_odom_cam"]
    path.write_text(json.dumps(meta))
    assert main(["run", "--sequence", str(seq)]) == 2
    err = capsys.readouterr().err
    assert "1 of 3 frames have no odometry pose" in err and "another reference frame" in err


def test_debug_after_the_subcommand_shows_the_traceback(tmp_path):
    # `mvrec recognize ... --debug` was "unrecognized arguments": the flag now works anywhere.
    a_file = tmp_path / "a_file"
    a_file.write_text("mine")
    with pytest.raises(InputError, match="is a file, not a folder"):
        main(["bench", "sim", "--quick", "--json", str(a_file / "x.json"), "--debug"])


def test_run_single_view_says_when_poses_are_in_the_camera_frame(tmp_path, capsys):
    # single_view runs on frames without a camera pose, and then reports poses in the camera
    # frame; they were printed as the world poses the other steps give, without a word.
    from mvrec.data import read_bop_dataset

    seq = _simulated(tmp_path / "seq", "tabletop_static", 2, 4)
    (scene,) = seq.glob("test/*")
    meta = json.loads((scene / "scene_mvrec.json").read_text())
    for image in meta["images"].values():
        del image["T_odom_cam"]
    (scene / "scene_mvrec.json").write_text(json.dumps(meta))
    cameras = json.loads((scene / "scene_camera.json").read_text())
    for cam in cameras.values():
        del cam["cam_R_w2c"], cam["cam_t_w2c"]
    (scene / "scene_camera.json").write_text(json.dumps(cameras))
    sequence, _ = read_bop_dataset(seq)
    assert all(f.T_odom_cam is None and f.T_world_cam is None for f in sequence.frames)
    out = tmp_path / "run.json"
    capsys.readouterr()
    assert main(["run", "--sequence", str(seq), "--pipeline", "single_view", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "note: 2 of 2 frames have no camera pose" in printed and "camera frame" in printed
    steps = [ln for ln in printed.splitlines() if ln.startswith("t=")]
    assert len(steps) == 2 and all(
        ln.startswith(f"t={k}.000 s (camera frame): ") for k, ln in enumerate(steps)
    )
    found = 0
    for frame, step in zip(
        sequence.frames, json.loads(out.read_text())["runs"]["single_view"]["steps"], strict=True
    ):
        truth = [(g.model, g.T_cam_obj[:3, 3]) for g in sequence.ground_truth_of(frame).objects]
        for o in step["objects"]:  # the poses are indeed the camera's
            p = np.array(o["pose"])[:3, 3]
            assert min(np.linalg.norm(p - q) for m, q in truth if m == o["model"]) <= 0.03, o
            found += 1
    assert found


def test_run_refuses_units_where_bop_fixes_them(tmp_path, capsys, monkeypatch):
    # BOP models are millimetres by the format, and the reader converts them: --units had no
    # effect on a BOP dataset's own models (--units m was taken without a word, and so was
    # either unit with --models naming a BOP models folder).  It is refused, before any work.
    import mvrec.eval.run_sequence as rs

    def no_run(*args, **kwargs):
        raise AssertionError("the run started")

    monkeypatch.setattr(rs, "run_sequence", no_run)
    sim = _simulated(tmp_path / "sim", "tabletop_static", 2, 4)
    capsys.readouterr()
    argv = ["run", "--sequence", str(sim), "--pipeline", "single_view"]
    assert main([*argv, "--units", "m"]) == 2
    err = capsys.readouterr().err
    assert "--units is the unit of the --models files, and no --models was given" in err
    assert "BOP fixes its models' units (millimetres" in err and "drop --units" in err
    bop_models = (sim / "models").rename(tmp_path / "bop_models")
    for units in ("m", "mm"):
        assert main([*argv, "--models", str(bop_models), "--units", units]) == 2
        err = capsys.readouterr().err
        assert f"--units {units} does not apply: --models {bop_models} is read as the BOP dataset's" in err
        assert "BOP fixes its models' units (millimetres" in err and "drop --units" in err


def test_run_units_still_apply_to_a_folder_of_meshes(tmp_path, capsys, monkeypatch):
    # --models replacing a BOP dataset's own models with a folder of meshes reads them in --units.
    import mvrec.pipelines.feature_database as fd

    asked = []

    def models_from_folder(path, *, units="m"):
        asked.append(units)
        raise InputError("stop here")

    monkeypatch.setattr(fd, "models_from_folder", models_from_folder)
    sim = _simulated(tmp_path / "sim", "tabletop_static", 2, 4)
    (tmp_path / "meshes").mkdir()
    argv = ["run", "--sequence", str(sim), "--pipeline", "single_view", "--models", str(tmp_path / "meshes")]
    assert main([*argv, "--units", "mm"]) == 2
    assert main(argv) == 2
    assert asked == ["mm", "m"]


def test_bench_featint_refuses_units_without_models(tmp_path, capsys, monkeypatch):
    # `bench featint --units m` without --models: the simulated objects have no files to read
    # in a unit; the explicit default was taken without a word.
    import mvrec.eval.featint as featint

    def no_bench(**kwargs):
        raise AssertionError("the bench started")

    monkeypatch.setattr(featint, "bench_featint", no_bench)
    assert main(["bench", "featint", "--quick", "--units", "m", "--json", str(tmp_path / "f.json")]) == 2
    assert "--units is the unit of the --models files, and no --models was given" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
@pytest.mark.parametrize(("flag", "name"), [("--max-dt", "max_dt"), ("--max-gap", "max_gap")])
def test_run_checks_tum_tolerances_as_read_sequence_does(tmp_path, capsys, flag, name, value):
    # The CLI had its own range check for --max-dt / --max-gap, with another message than
    # read_tum_sequence's; the reader's check is the one, and the CLI names its flag in it.
    from mvrec.eval.run_sequence import read_sequence

    camera = tmp_path / "camera.json"
    camera.write_text("{}")
    with pytest.raises(InputError) as exc:
        read_sequence(tmp_path, layout="tum", camera=camera, **{name: float(value)})
    assert exc.value.source == name
    expected = f"{flag} must be a positive number of seconds; got {float(value)!r}"
    assert exc.value.detail == expected.replace(flag, name)
    argv = ["run", "--sequence", str(tmp_path), "--layout", "tum", "--camera", str(camera), flag, value]
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's refusal (the old, second check)
        code = stop.code
    assert code == 2
    assert capsys.readouterr().err == f"mvrec: error: {expected}\n"


def test_run_tum_tolerance_that_is_no_number(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["run", "--sequence", "src", "--max-dt", "fast"])
    assert stop.value.code == 2
    assert "argument --max-dt: expected a number of seconds, got 'fast'" in capsys.readouterr().err


def test_run_depth_per_m_reads_millimetre_depth_of_a_tum_layout(tmp_path):
    # The reader's depth_per_m had no flag: mvrec run could only read TUM's 5000 per metre, so a
    # user with millimetre PNGs in a TUM layout had to rewrite them. --depth-per-m 1000 reads them
    # as meant (no warning: the scale was given), and is refused for another layout.
    camera = _tum_folder_of_millimetre_depth(tmp_path)
    args = ("run", "--sequence", str(tmp_path), "--models", "/nonexistent", "--camera", str(camera))
    r = _run(*args, "--depth-per-m", "1000")
    assert r.returncode == 2 and "1 of 1 frames have no camera pose" in r.stderr  # read, then the pose check
    assert "mvrec: warning" not in r.stderr and "Traceback" not in r.stderr
    r = _run(*args, "--depth-per-m", "0")
    assert r.returncode == 2 and "--depth-per-m" in r.stderr and "Traceback" not in r.stderr
    r = _run("run", "--sequence", str(tmp_path / "nope"), "--layout", "redwood", "--depth-per-m", "1000")
    assert r.returncode == 2 and "--depth-per-m is for TUM sequences" in r.stderr


@pytest.fixture(scope="module")
def tiny_bop(tmp_path_factory):
    """A 2-frame tabletop_static BOP folder at 320×240 whose database is box_02 alone.

    Written by ``run_simulate``, what ``mvrec simulate`` calls, since the command has no image
    size flag (its 640×480 would take four times as long to render and to score)."""
    from mvrec.sim.sequence import run_simulate

    sim = tmp_path_factory.mktemp("bopcli") / "tiny"
    run_simulate("tabletop_static", frames=2, seed=4, out=sim, width=320, height=240)
    info = json.loads((sim / "dataset_info.json").read_text())
    info["models"] = ["box_02"]
    (sim / "dataset_info.json").write_text(json.dumps(info))
    return sim


def _gt_csv(sim, path, *, with_visib_score: bool = True):
    """A BOP19 CSV of the dataset's ground-truth poses, from scene_gt.json as BOP writes it
    (R row-major, t in mm), scored by visib_fract so that the targets rank first."""
    lines = ["scene_id,im_id,obj_id,score,R,t,time"]
    for scene in sorted((sim / "test").iterdir()):
        gt = json.loads((scene / "scene_gt.json").read_text())
        info = json.loads((scene / "scene_gt_info.json").read_text())
        for im, entries in gt.items():
            for e, i in zip(entries, info[im], strict=True):
                R = " ".join(repr(float(v)) for v in e["cam_R_m2c"])
                t = " ".join(repr(float(v)) for v in e["cam_t_m2c"])
                score = i["visib_fract"] if with_visib_score else 1.0
                lines.append(f"{int(scene.name)},{im},{e['obj_id']},{score},{R},{t},0.25")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_run_writes_bop19_csvs_that_bop_score_scores(tiny_bop, tmp_path, capsys):
    # `mvrec run --compare --bop-csv` writes each pipeline's estimates as BOP19 rows, the
    # baseline's beside the given file under BOP's METHOD_DATASET-SPLIT name; every row is an
    # estimate of the run's JSON in its image's camera; `mvrec bop-score` scores both files,
    # printing the AR the scores JSON holds under scores_bop19.json's keys.
    from mvrec.data import read_bop_dataset
    from mvrec.data.bop import read_bop19_csv
    from mvrec.pipelines.featint import camera_pose_of

    main_csv = tmp_path / "featint_tiny-test.csv"
    run_json = tmp_path / "run.json"
    argv = ["run", "--sequence", str(tiny_bop), "--compare", "--bop-csv", str(main_csv)]
    assert main([*argv, "--json", str(run_json), "--cache", str(tmp_path / "cache")]) == 0
    printed = capsys.readouterr().out
    baseline_csv = tmp_path / "single-view_tiny-test.csv"
    assert f"wrote {main_csv} (featint's" in printed and f"wrote {baseline_csv} (single_view's" in printed
    assert sorted(p.name for p in tmp_path.glob("*.csv")) == sorted([baseline_csv.name, main_csv.name])
    sequence, models = read_bop_dataset(tiny_bop)
    (box,) = [m for m in models if m.name == "box_02"]
    runs = json.loads(run_json.read_text())["runs"]
    for name, path in (("featint", main_csv), ("single_view", baseline_csv)):
        rows = read_bop19_csv(path)
        steps = runs[name]["steps"]
        expected = [
            (f, o) for f, step in zip(sequence.frames, steps, strict=True) for o in step["objects"]
        ]  # one observer: a frame per step, im_id = its frame number
        assert expected and len(rows) == len(expected), name
        for row, (f, o) in zip(rows, expected, strict=True):
            assert (row.scene_id, row.im_id, row.obj_id) == (1, f.index, box.obj_id)
            assert row.score == o["confidence"] and row.time > 0
            T_cam_obj = np.linalg.inv(camera_pose_of(f)) @ np.array(o["pose"])
            np.testing.assert_allclose(row.T_cam_obj, T_cam_obj, atol=1e-9)
        scores_json = tmp_path / f"scores_{name}.json"
        assert (
            main(
                ["bop-score", "--dataset", str(tiny_bop), "--results", str(path), "--json", str(scores_json)]
            )
            == 0
        )
        out = capsys.readouterr().out
        scores = json.loads(scores_json.read_text())
        for key in (
            "bop19_average_recall",
            "bop19_average_recall_vsd",
            "bop19_average_recall_mssd",
            "bop19_average_recall_mspd",
            "bop19_average_time_per_image",
        ):
            assert key in scores
        assert 0.0 <= scores["bop19_average_recall"] <= 1.0
        assert f"AR       {scores['bop19_average_recall']:.3f}" in out
        assert f"AR_MSSD  {scores['bop19_average_recall_mssd']:.3f}" in out
        assert f"mean time per image {scores['bop19_average_time_per_image']:.3f} s" in out
        assert "objects: the database's (box_02; dataset_info.json)" in out
        assert list(scores["per_object"]) == [str(box.obj_id)]  # the database only
        assert any(line.split()[:2] == [str(box.obj_id), "box_02"] for line in out.splitlines())


def test_bop_score_of_the_ground_truth_is_one(tiny_bop, tmp_path, capsys):
    # The ground-truth poses as a results file score AR = 1 through the CLI: over the database
    # objects (the default here) and over every object, the simulated table and distractors too.
    from mvrec.data.bop import read_bop_obj_ids

    csv_path = _gt_csv(tiny_bop, tmp_path / "truth_tiny-test.csv")
    names = read_bop_obj_ids(tiny_bop / "models")
    for objects, listed in ((None, {"box_02"}), ("all", set(names))):
        out_json = tmp_path / f"scores_{objects}.json"
        argv = ["bop-score", "--dataset", str(tiny_bop), "--results", str(csv_path), "--json", str(out_json)]
        assert main(argv + ([] if objects is None else ["--objects", objects])) == 0
        out = capsys.readouterr().out
        scores = json.loads(out_json.read_text())
        for key in ("", "_vsd", "_mssd", "_mspd"):
            assert scores[f"bop19_average_recall{key}"] == 1.0, (objects, key)
        assert scores["bop19_average_time_per_image"] == 0.25
        assert "AR       1.000" in out and "mean time per image 0.250 s" in out
        by_id = {v: k for k, v in names.items()}
        assert {by_id[int(o)] for o in scores["per_object"]} <= listed
        assert "box_02" in {by_id[int(o)] for o in scores["per_object"]}
        if objects == "all":
            assert "table" in {by_id[int(o)] for o in scores["per_object"]}


def test_bop_score_refuses_bad_input_in_one_line_naming_it(tiny_bop, tmp_path, capsys):
    import shutil

    truth = _gt_csv(tiny_bop, tmp_path / "truth.csv")
    base = ["bop-score", "--dataset", str(tiny_bop)]

    def refused(*argv: str) -> str:
        capsys.readouterr()
        assert main(list(argv)) == 2
        err = capsys.readouterr().err
        assert err.startswith("mvrec: error: ") and err.count("\n") == 1, err
        return err

    missing = tmp_path / "missing.csv"
    r = _run(*base, "--results", str(missing))  # as a user runs it: no traceback
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert f"--results {missing} is not an existing file" in r.stderr
    unknown = tmp_path / "unknown_image.csv"
    lines = truth.read_text().splitlines()
    cells = lines[1].split(",")
    cells[1] = "99"  # an im_id the scene does not have
    unknown.write_text("\n".join([lines[0], ",".join(cells)]) + "\n")
    err = refused(*base, "--results", str(unknown))
    assert f"{unknown}: row 1" in err and "has no image 99" in err
    assert "--split val" in refused(*base, "--results", str(truth), "--split", "val")
    assert f"--dataset {tmp_path / 'nope'} is not an existing folder" in refused(
        "bop-score", "--dataset", str(tmp_path / "nope"), "--results", str(truth)
    )
    assert "ending in .json" in refused(*base, "--results", str(truth), "--json", str(tmp_path / "s.txt"))
    # plain BOP data (no mvrec dataset_info.json): every object by default; "database" says why not
    plain = tmp_path / "plain"
    shutil.copytree(tiny_bop, plain)
    (plain / "dataset_info.json").unlink()
    err = refused("bop-score", "--dataset", str(plain), "--results", str(truth), "--objects", "database")
    assert f"--objects database: {plain / 'dataset_info.json'}" in err and "--objects all" in err
    capsys.readouterr()
    assert main(["bop-score", "--dataset", str(plain), "--results", str(truth)]) == 0
    assert "objects: all 11 of the models\n" in capsys.readouterr().out
    (plain / "models").rename(tmp_path / "bop_models")
    err = refused("bop-score", "--dataset", str(plain), "--results", str(truth))
    assert "give the dataset's BOP models folder as --models" in err
    argv = [
        "bop-score",
        "--dataset",
        str(plain),
        "--results",
        str(truth),
        "--models",
        str(tmp_path / "bop_models"),
    ]
    assert main(argv) == 0
    assert "AR       1.000" in capsys.readouterr().out


def test_run_bop_csv_is_refused_where_it_cannot_be_written(tiny_bop, tmp_path, capsys, monkeypatch):
    # Before any work: a sequence without BOP ids (Open3D's layout), a file not named .csv, and
    # a --compare baseline that would take the given file's own name.
    _no_work(monkeypatch, "mvrec.eval.run_sequence.run_sequence")
    redwood = tmp_path / "redwood"  # Open3D's layout, as detect_layout knows it
    (redwood / "color").mkdir(parents=True)
    (redwood / "depth").mkdir()
    cases = [
        (
            ["--sequence", str(redwood), "--models", str(tmp_path), "--bop-csv", str(tmp_path / "r.csv")],
            "a BOP19 results file names each image by its BOP scene_id and im_id",
        ),
        (
            ["--sequence", str(tiny_bop), "--bop-csv", str(tmp_path / "r.txt")],
            "expected a file name ending in .csv",
        ),
        (
            ["--sequence", str(tiny_bop), "--compare", "--bop-csv", str(tmp_path / "single-view_x-test.csv")],
            "is the name the baseline single_view's CSV takes beside it; name it for featint, e.g. ",
        ),
    ]
    for argv, message in cases:
        assert main(["run", *argv]) == 2
        err = capsys.readouterr().err
        assert err.startswith("mvrec: error: --bop-csv") and message in err and err.count("\n") == 1, err
    assert not list(tmp_path.glob("*.csv"))


def test_bench_ignorance_takes_the_pipelines_settings_from_a_config_file(tmp_path, monkeypatch, capsys):
    """--config: a JSON of IgnoranceConfig (only what it changes) reaches bench_ignorance as the
    config; a missing file or an unknown key exits 2 naming the file, before any work."""
    import mvrec.eval.ignorance as bench_module
    from mvrec.perception.part_hypotheses import PartLearningConfig
    from mvrec.pipelines.ignorance import IgnoranceConfig

    seen = []

    def fake(**kw):
        seen.append(kw["config"])
        return {"ok": True}

    monkeypatch.setattr(bench_module, "bench_ignorance", fake)
    cfg = tmp_path / "colour.json"
    cfg.write_text('{"learning": {"colour_bins": 8}}')
    out = str(tmp_path / "b.json")
    assert main(["bench", "ignorance", "--quick", "--config", str(cfg), "--json", out]) == 0
    assert seen[-1] == IgnoranceConfig(learning=PartLearningConfig(colour_bins=8))
    assert main(["bench", "ignorance", "--quick", "--json", out]) == 0
    assert seen[-1] is None  # no file: the paper's system
    assert main(["bench", "ignorance", "--quick", "--rgbd", "--json", out]) == 0
    assert seen[-1] == IgnoranceConfig.rgbd()
    with pytest.raises(SystemExit) as exc:  # one or the other
        main(["bench", "ignorance", "--rgbd", "--config", str(cfg), "--json", out])
    assert exc.value.code == 2
    capsys.readouterr()
    _no_work(monkeypatch, "mvrec.eval.ignorance.bench_ignorance")
    assert main(["bench", "ignorance", "--config", str(tmp_path / "none.json"), "--json", out]) == 2
    err = capsys.readouterr().err
    assert "--config" in err and "none.json" in err and "no such file" in err and "Traceback" not in err
    cfg.write_text('{"learning": {"colour_binz": 8}}')
    assert main(["bench", "ignorance", "--config", str(cfg), "--json", out]) == 2
    err = capsys.readouterr().err
    assert "colour.json" in err and "colour_binz" in err and "Traceback" not in err
    cfg.write_text('{"pixel_stride": 1, "miss_disbelief": 0.25, "pixel_stride": 2}')  # json.loads kept 2
    assert main(["bench", "ignorance", "--config", str(cfg), "--json", out]) == 2
    err = capsys.readouterr().err
    assert "colour.json" in err and "'pixel_stride' twice" in err and "Traceback" not in err
    cfg.write_text('{"masses": {"null_q": "0.2"}}')  # a number as text
    assert main(["bench", "ignorance", "--config", str(cfg), "--json", out]) == 2
    err = capsys.readouterr().err
    assert "colour.json" in err and "null_q" in err and "without quotes" in err and "Traceback" not in err
    cfg.write_text('{"surface_margin": [0.03]}')  # refused by the config's own number check
    assert main(["bench", "ignorance", "--config", str(cfg), "--json", out]) == 2
    err = capsys.readouterr().err
    assert "colour.json" in err and "surface_margin must be a number" in err and "Traceback" not in err


def test_bench_ignorance_refuses_a_config_that_is_not_one():
    from mvrec.errors import InputError
    from mvrec.eval.ignorance import bench_ignorance

    with pytest.raises(InputError, match="config must be an IgnoranceConfig; got dict"):
        bench_ignorance(quick=True, config={"learning": {"colour_bins": 8}})  # type: ignore[arg-type]


def test_a_bop_csv_that_cannot_be_written_is_one_line_naming_the_file(
    tiny_bop, tmp_path, capsys, monkeypatch
):
    # --bop-csv was listed among main's output flags, for a write that fails after the checks
    # (a disk that fills up), but write_bop19_csv reports such a failure as an InputError naming
    # the file, so main's OSError handler never saw one: through the CLI the message names the
    # file (the given one, or the baseline's beside it), in one line and without a traceback.
    import errno
    import io
    import pathlib

    from mvrec.data.bop import write_bop19_csv

    class Full(io.StringIO):
        def write(self, _: str) -> int:
            raise OSError(errno.ENOSPC, "No space left on device")

    def writes_the_csvs(*_: object, bop_csv: object, **__: object) -> None:
        real_open = pathlib.Path.open
        monkeypatch.setattr(
            pathlib.Path, "open", lambda p, *a, **k: Full() if p.suffix == ".csv" else real_open(p, *a, **k)
        )
        for path in reversed(bop_csv.paths.values()):  # type: ignore[attr-defined]  # the baseline's first
            write_bop19_csv(path, [])

    given = tmp_path / "featint_tiny-test.csv"
    baseline = tmp_path / "single-view_tiny-test.csv"
    capsys.readouterr()
    for compare, failed in (([], given), (["--compare"], baseline)):
        monkeypatch.setattr("mvrec.eval.run_sequence.run_sequence", writes_the_csvs)
        assert main(["run", "--sequence", str(tiny_bop), *compare, "--bop-csv", str(given)]) == 2
        err = capsys.readouterr().err
        assert err == f"mvrec: error: {failed}: cannot write the file (No space left on device)\n", err
        monkeypatch.undo()
    # and a folder, before any work
    _no_work(monkeypatch, "mvrec.eval.run_sequence.run_sequence")
    assert main(["run", "--sequence", str(tiny_bop), "--bop-csv", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert (
        err
        == f"mvrec: error: --bop-csv {tmp_path} is a folder; give a file name such as {tmp_path / 'out.csv'}\n"
    )
    assert not list(tmp_path.glob("*.csv"))
