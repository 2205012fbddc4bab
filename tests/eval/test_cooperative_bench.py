"""`mvrec bench cooperative --quick` and the misinterpretation metric."""

import json

import numpy as np

from mvrec.cli import main
from mvrec.eval.cooperative import misinterpretations

KEYS = {
    "misinterpretation",
    "localisation_error_deg_median",
    "identity_frames_to_unique",
    "ms_per_roi_median",
    "ms_per_belief_update_median",
    "frames",
    "models",
    "aspects",
}


def test_misinterpretation_is_wrong_model_or_more_than_15_degrees():
    wrong = misinterpretations(
        ["a", "a", "a", "b", "a", ""],
        [3, 4, 5, 3, 23, -1],
        ["a"] * 6,
        [3, 3, 3, 3, 0, 3],
    )
    # same; 15° off (tolerated); 30° off; wrong model; 15° off across 0°; no estimate
    assert wrong.tolist() == [False, False, True, True, False, True]


def test_bench_quick_writes_the_json_and_plot(tmp_path, capsys):
    out = tmp_path / "bench" / "cooperative.json"
    assert main(["bench", "cooperative", "--quick", "--seed", "1", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert set(figures) == KEYS
    assert set(figures["misinterpretation"]) == {"single", "continuous", "cooperative"}
    for mode in ("single", "continuous"):
        assert set(figures["misinterpretation"][mode]) == {"E1", "E2"}
        assert all(0 <= v <= 1 for v in figures["misinterpretation"][mode].values())
    assert 0 <= figures["misinterpretation"]["cooperative"] <= 1
    assert (figures["frames"], figures["models"], figures["aspects"]) == (10, 5, 24)
    assert np.isfinite(figures["ms_per_roi_median"]) and figures["ms_per_belief_update_median"] > 0
    assert out.with_suffix(".png").stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().out
