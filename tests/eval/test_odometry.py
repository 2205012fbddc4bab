"""``mvrec bench odometry --quick``: the JSON keys of issue 4 and the two plots; scoring helpers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mvrec.cli import main
from mvrec.data import ContinuousSymmetry, ObjectModel
from mvrec.eval.odometry import aspect_error, true_aspect
from mvrec.geometry import yaw_transform


def test_true_aspect_and_symmetric_error():
    T_obj = yaw_transform(math.pi / 2, (1.0, 0.0, 0.0))
    T_cam = yaw_transform(0.0, (1.0, 2.0, 0.5))
    assert true_aspect(T_obj, T_cam) == pytest.approx(0.0)  # camera along the object's x axis
    assert aspect_error(0.1, 2 * math.pi - 0.1) == pytest.approx(0.2)
    half_turn = np.round(yaw_transform(math.pi), 12)
    box = ObjectModel(name="b", symmetries_discrete=(half_turn,))
    assert aspect_error(math.pi + 0.1, 0.0, box) == pytest.approx(0.1)
    can = ObjectModel(name="c", symmetries_continuous=(ContinuousSymmetry(axis=(0.0, 0.0, 1.0)),))
    assert aspect_error(2.0, 0.0, can) == 0.0


@pytest.mark.slow
def test_bench_odometry_quick_via_cli(tmp_path, capsys):
    out = tmp_path / "odometry.json"
    assert main(["bench", "odometry", "--quick", "--seed", "0", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    for key in ("single", "hmm"):
        assert set(r[key]) >= {"object", "orientation"} and len(r[key]["object"]) == 6
        assert all(0.0 <= v <= 1.0 for v in r[key]["object"] + r[key]["orientation"])
    assert set(r["full_circle"]) >= {"single_object", "single_orientation", "hmm_object", "hmm_orientation"}
    assert set(r["multi"]) == {"objects", "tracks", "id_switches", "recognised"}
    assert r["multi"]["objects"] == 5 and r["ms_per_frame_median"] > 0
    assert (tmp_path / "odometry_recognition_rate.png").stat().st_size > 1000
    assert (tmp_path / "odometry_multi_map.png").stat().st_size > 1000
    assert "wrote" in capsys.readouterr().out
