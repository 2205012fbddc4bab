"""The README's first Python example runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_starts_with_the_two_commands():
    text = README.read_text()
    first_block = re.search(r"```sh\n(.*?)```", text, re.S)
    assert first_block is not None
    commands = [line.split("#")[0].strip() for line in first_block.group(1).splitlines()]
    assert commands[:2] == ["make demo", "make test"]


def test_first_python_example_runs(capsys):
    code = re.search(r"```python\n(.*?)```", README.read_text(), re.S)
    assert code is not None
    exec(compile(code.group(1), str(README), "exec"), {})
    out = capsys.readouterr().out
    assert "of pixels have depth" in out and "visible at" in out


def test_own_data_example_runs_on_a_simulated_bop_folder(tmp_path, monkeypatch, capsys):
    """The second example, on the folder its text says ``mvrec simulate`` writes."""
    from mvrec.cli import main

    text = README.read_text()
    command = re.search(r"`(mvrec simulate --scenario tabletop_static [^`]*)`", text)
    assert command is not None
    monkeypatch.chdir(tmp_path)
    assert main(command.group(1).split()[1:]) == 0
    capsys.readouterr()
    code = re.findall(r"```python\n(.*?)```", text, re.S)[2]
    assert "make_recognizer" in code
    exec(compile(code, str(README), "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    # four views of a table with the eight database objects: each view reports some, all known
    assert {line.split()[0] for line in lines} == {"t=0", "t=1", "t=2", "t=3"}
    database = {"box_00", "box_01", "box_02", "can_00", "can_01", "bottle_00", "mug_00", "pencil_case_00"}
    assert {line.split()[2] for line in lines} <= database
    assert len(lines) >= 8


def test_dempster_shafer_example_runs(capsys):
    """The fourth example: train pipeline 4 on simulated office scenes, then three views."""
    from mvrec.sim.office import OFFICE_CLASSES

    code = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)[3]
    assert "IgnoranceRecognizer" in code
    exec(compile(code, str(README), "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert lines, "the example reported no object in any of the three views"
    for line in lines:
        t, _s, model, _b, belief, _d, disbelief, _i, ignorance = line.split()
        assert t in {"t=0", "t=1", "t=2"} and model in OFFICE_CLASSES
        assert abs(float(belief) + float(disbelief) + float(ignorance) - 1.0) <= 0.015


def _command_flags() -> dict[str, set[str]]:
    """Each subcommand of the CLI (``"run"``, ``"bench sim"``, ...) and its long flags."""
    import argparse

    from mvrec.cli._main import build_parser

    found: dict[str, set[str]] = {}

    def walk(parser: argparse.ArgumentParser, name: str) -> None:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            found[name] = {o for a in parser._actions for o in a.option_strings if o.startswith("--")}
            found[name].discard("--help")
        for sub in subs:
            for word, child in sub.choices.items():
                walk(child, f"{name} {word}".strip())

    walk(build_parser(), "")
    return found


def test_cooperative_example_runs_and_names_the_robot(capsys):
    """The fifth example: pipeline 1 on two simulated observers, 12 steps."""
    code = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)[4]
    assert "CooperativeRecognizer" in code
    exec(compile(code, str(README), "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 12  # one estimate per step
    named = [ln.split()[2] for ln in lines]
    truth = {ln.split("(truth ")[1].split(")")[0] for ln in lines}
    assert len(truth) == 1 and named.count(truth.pop()) >= 9  # the robot named in most steps


def test_odometry_example_runs_and_tracks_the_floor_objects(capsys):
    """The sixth example: pipeline 3 around five simulated objects, 12 steps."""
    from mvrec.sim.odometry_runs import odometry_models

    code = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)[5]
    assert "OdometryHmmRecognizer" in code
    exec(compile(code, str(README), "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 12
    names = {m.name for m in odometry_models(0)}
    tracks = [obj for ln in lines for obj in ln.split(" s ", 1)[1].split(", ") if obj]
    assert len(tracks) >= 3 * 12  # at least three of the five objects tracked in each step on average
    assert all(obj.split()[0] in names and obj.split()[1].startswith("#") for obj in tracks)


def test_the_command_line_block_lists_every_command_with_its_flags():
    # The README's usage block is what users copy from: a flag it names must exist, and every
    # flag of every command must be in it (`run --max-frames` was missing from it once). The
    # synopses are checked, not the comments, which may name other commands' flags.
    text = README.read_text()
    block = re.search(r"## Command line\n+```\n(.*?)```", text, re.S)
    assert block is not None
    flags = _command_flags()
    listed: dict[str, set[str]] = {}
    current = None
    for line in block.group(1).splitlines():
        synopsis = line.split("#")[0]
        if synopsis.startswith("mvrec "):
            words = synopsis.split()[1:]
            current = " ".join(words[:2]) if " ".join(words[:2]) in flags else words[0]
            assert current in flags, line
            listed.setdefault(current, set())
        assert current is not None, line
        listed[current] |= set(re.findall(r"--[a-z][a-z-]*", synopsis))
    assert sorted(listed) == sorted(flags)
    for command, known in flags.items():
        assert listed[command] == known, (command, listed[command] ^ known)
