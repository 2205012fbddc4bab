"""`mvrec demo` — the README's first command — writes its contact sheet and every plot."""

import pytest

from mvrec.cli import main


@pytest.mark.slow
def test_demo_writes_the_contact_sheet_and_the_comparisons(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in (
        "contact_sheet.png",
        "cooperative.png",
        "odometry_recognition_rate.png",
        "odometry_multi_map.png",
        "featint_demo.png",
        "ignorance_demo.png",
    ):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG", name
    assert "cooperative" in out and "single view" in out and "HMM" in out
    assert "featint" in out and "single_view" in out
    assert "ignorance-aware DS recognition" in out and "accumulated" in out
    assert out.count("RGB-D accumulated") == 5  # the RGB-D front end beside the paper's, at each view
