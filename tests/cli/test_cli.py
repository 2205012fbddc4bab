"""The CLI: help, clean errors (exit 2, no traceback), and each subcommand on small inputs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from mvrec.cli import main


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
    for cmd in ("simulate", "show", "demo", "bench", "recognize"):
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


def test_simulate_refuses_a_non_empty_folder(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("mine")
    assert main(["simulate", "--scenario", "tabletop", "--frames", "1", "--out", str(tmp_path)]) == 2
    assert "not an empty folder" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "mine"


def test_simulate_then_show(tmp_path):
    out = tmp_path / "sim"
    assert (
        main(["simulate", "--scenario", "tabletop", "--frames", "2", "--seed", "3", "--out", str(out)]) == 0
    )
    assert (out / "models" / "models_info.json").is_file()
    sheet = tmp_path / "sheet.png"
    assert main(["show", str(out), "--out", str(sheet)]) == 0
    assert sheet.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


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
        out = tmp_path / name
        assert (
            main(["simulate", "--scenario", "floor", "--frames", "2", "--seed", "7", "--out", str(out)]) == 0
        )
        outs.append(out)
    files_a = sorted(p.relative_to(outs[0]) for p in outs[0].rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(outs[1]) for p in outs[1].rglob("*") if p.is_file())
    assert files_a == files_b and len(files_a) > 10
    for rel in files_a:
        assert (outs[0] / rel).read_bytes() == (outs[1] / rel).read_bytes(), rel
    other = tmp_path / "c"
    assert main(["simulate", "--scenario", "floor", "--frames", "2", "--seed", "8", "--out", str(other)]) == 0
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
    detections = json.loads(out.read_text())["detections"]
    assert [d["model"] for d in detections] == ["milk"]
    pose = detections[0]["pose"]
    assert len(pose) == 4 and all(len(row) == 4 for row in pose)
    assert 0.0 < detections[0]["confidence"] <= 1.0
    assert out.with_suffix(".anno").read_text().startswith("milk")
    assert "milk  confidence" in r.stdout
