"""`mvrec bench cooperative --quick` and the misinterpretation metric."""

import json

import numpy as np
import pytest

from mvrec.cli import main
from mvrec.errors import InputError
from mvrec.eval.cooperative import misinterpretations

KEYS = {
    "misinterpretation",
    "localisation_error_deg_median",
    "localisation_frames",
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
    # frames whose relative orientation entered the median (None, not NaN, if there were none)
    assert 0 < figures["localisation_frames"] <= figures["frames"]
    assert isinstance(figures["localisation_error_deg_median"], float)
    for mode in ("single", "continuous"):
        assert set(figures["misinterpretation"][mode]) == {"E1", "E2"}
        assert all(0 <= v <= 1 for v in figures["misinterpretation"][mode].values())
    assert 0 <= figures["misinterpretation"]["cooperative"] <= 1
    assert (figures["frames"], figures["models"], figures["aspects"]) == (10, 5, 24)
    assert np.isfinite(figures["ms_per_roi_median"]) and figures["ms_per_belief_update_median"] > 0
    assert out.with_suffix(".png").stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().out


def test_misinterpretations_refuses_what_it_cannot_score():
    # aspect 25 of 24 is no aspect; it used to wrap to aspect 1 and count as correct
    with pytest.raises(
        InputError, match=r"aspects must be aspect indices in 0\.\.23 \(or -1 for none\); got 25"
    ):
        misinterpretations(["a"], [25], ["a"], [1])
    with pytest.raises(InputError, match=r"true_aspects_idx must be aspect indices in 0\.\.23; got -1"):
        misinterpretations(["a"], [1], ["a"], [-1])
    with pytest.raises(InputError, match=r"n_aspects must be a whole number ≥ 1; got 0"):
        misinterpretations(["a"], [3], ["a"], [3], n_aspects=0)
    with pytest.raises(InputError, match=r"tolerance_deg must be a finite angle ≥ 0 degrees; got -1"):
        misinterpretations(["a"], [3], ["a"], [3], tolerance_deg=-1)
