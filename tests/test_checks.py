"""The validation helpers of the public boundary (``mvrec._checks``)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mvrec._checks import check_transform, json_object
from mvrec.errors import InputError


def _reference_accepts(T: np.ndarray, tol: float = 1e-6) -> bool:
    """The rule ``check_transform`` states, written with NumPy's own allclose and det."""
    R = T[:3, :3]
    return bool(
        np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=tol)
        and np.max(np.abs(R @ R.T - np.eye(3))) <= tol
        and abs(np.linalg.det(R) - 1.0) <= tol
    )


_OFFSETS = (0.0, 2.5e-7, 4e-7, -4e-7, 5e-7, -5e-7, 2e-6, -2e-6, 1.05e-5, -1.05e-5, 1.2e-5, -1.2e-5)
"""Offsets on both sides of the tolerances (1e-6, and 1e-6 + 1e-5 for the last row's 1).  A
rotation scaled by 1 + 4e-7 is within 1e-6 of orthonormal, but its determinant is not within
1e-6 of 1."""


def _perturbed(seed: int, where: str, offset: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = [0.3, -1.0, 2.0]
    if where == "rotation":  # off orthonormal (and det off 1) by about |offset|
        T[0, :3] *= 1.0 + offset
    elif where == "scale":  # R Rᵀ − I about 2 · offset, det − 1 about 3 · offset
        T[:3, :3] *= 1.0 + offset
    elif where == "mirror":
        T[2, :3] *= -1.0
    else:  # one entry of the last row off [0, 0, 0, 1]
        T[3, int(where)] += offset
    return T


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_check_transform_accepts_exactly_what_the_allclose_rule_accepts(seed: int) -> None:
    verdicts = set()
    for where in ("0", "1", "2", "3", "rotation", "scale", "mirror"):
        for offset in _OFFSETS:
            T = _perturbed(seed, where, offset)
            try:
                check_transform(T, "T")
                accepted = True
            except InputError:
                accepted = False
            assert accepted == _reference_accepts(T), (where, offset)
            verdicts.add(accepted)
    assert verdicts == {True, False}  # the offsets lie on both sides of the rule


def test_check_transform_names_what_is_wrong() -> None:
    with pytest.raises(InputError, match=r"T_x must have last row \[0, 0, 0, 1\]"):
        check_transform(np.diag([1.0, 1.0, 1.0, 2.0]), "T_x")
    with pytest.raises(InputError, match=r"orthonormal with det \+1.*det = -1\.000000"):
        check_transform(np.diag([1.0, 1.0, -1.0, 1.0]), "T_x")
    with pytest.raises(InputError, match=r"shape \(4, 4\)"):
        check_transform(np.eye(3), "T_x")
    with pytest.raises(InputError, match="finite"):
        check_transform(np.full((4, 4), np.nan), "T_x")


@pytest.mark.parametrize("bad", ["x", 1.5, -1])
def test_a_seed_numpy_cannot_use_is_an_input_error_naming_the_argument(bad):
    # NumPy's TypeError / ValueError came out of every simulator function given such a seed.
    from mvrec._checks import as_rng
    from mvrec.sim.objects import make_object

    with pytest.raises(InputError, match=r"rng must be a seed \(an integer ≥ 0\)"):
        as_rng(bad)
    with pytest.raises(InputError, match="rng must be a seed"):
        make_object("box", rng=bad)
    g = np.random.default_rng(3)
    assert as_rng(g) is g and as_rng(None) is not None


@pytest.mark.parametrize(
    "bad",
    [
        "0.02",
        np.str_("0.02"),
        b"0.02",
        bytearray(b"2"),
        True,
        False,
        np.bool_(True),
        np.array("0.5"),
        np.array(True),
    ],
    ids=[
        "str",
        "np.str_",
        "bytes",
        "bytearray",
        "True",
        "False",
        "np.bool_",
        "0-d str array",
        "0-d bool array",
    ],
)
def test_check_finite_and_check_positive_refuse_text_and_truth_values(bad):
    # float("0.02") and float(True) succeed, so both passed: FrontEndConfig(uniform_leaf="0.02")
    # kept the string, and True was read as 1.0 (is_count already refuses True for counts).
    from mvrec._checks import check_finite, check_positive

    with pytest.raises(InputError, match=r"^leaf must be a number; got .* \(a [a-z_]+"):
        check_finite(bad, "leaf")
    with pytest.raises(InputError, match=r"^leaf must be a number; got "):
        check_positive(bad, "leaf", strict=False)


def test_check_finite_says_what_to_do_with_text_and_with_a_truth_value():
    from mvrec._checks import check_finite

    with pytest.raises(InputError, match=r"got '0\.02' \(a str\): pass the number itself, not its text"):
        check_finite("0.02", "uniform_leaf")
    with pytest.raises(InputError, match=r"got True \(a bool\): a truth value is not a number"):
        check_finite(True, "uniform_leaf")


def test_check_finite_still_takes_every_kind_of_number_and_returns_a_python_float():
    from fractions import Fraction

    from mvrec._checks import check_finite, check_positive

    for good in (
        2,
        2.0,
        np.int64(2),
        np.uint8(2),
        np.float32(2.0),
        np.float64(2.0),
        np.array(2.0),
        Fraction(2),
    ):
        v = check_finite(good, "x")
        assert type(v) is float and v == 2.0, good
        assert type(check_positive(good, "x")) is float
    with pytest.raises(InputError, match=r"x must be a number; got None"):
        check_finite(None, "x")
    with pytest.raises(InputError, match=r"x must be a number; got array"):
        check_finite(np.array([2.0]), "x")


@pytest.mark.parametrize("big", [10**400, -(10**400)])
def test_check_finite_refuses_an_integer_beyond_a_float_with_an_input_error(big):
    # float(10**400) raises OverflowError, which escaped check_finite as a raw Python error.
    from mvrec._checks import check_finite

    with pytest.raises(InputError, match=r"x must be finite; got an integer beyond a float's range"):
        check_finite(big, "x")


def test_an_error_names_its_source_once():
    # "seed: seed must be an integer ≥ 0" (check_seed, check_items, as_rng and ~80 messages
    # that begin with the argument they are about) read the name twice.
    from mvrec.errors import ConfigError, InputError

    assert (
        str(InputError("seed must be an integer ≥ 0; got -1", source="seed"))
        == "seed must be an integer ≥ 0; got -1"
    )
    assert (
        str(InputError("models[1] must be an ObjectModel", source="models"))
        == "models[1] must be an ObjectModel"
    )
    assert str(ConfigError("k.x must be ≥ 0", source="k")) == "k.x must be ≥ 0"
    # another word that begins with the source's letters, or a message about something else: prefixed
    assert str(InputError("frames[0] has no depth", source="frame")) == "frame: frames[0] has no depth"
    assert str(InputError("must be ≥ 0; got -1", source="seed")) == "seed: must be ≥ 0; got -1"
    assert str(InputError("no such file", source="a.pcd")) == "a.pcd: no such file"
    e = InputError("seed must be ≥ 0", source="seed")
    assert (e.source, e.detail) == ("seed", "seed must be ≥ 0")


def test_json_object_refuses_a_key_twice_at_any_depth_and_keeps_the_rest():
    import json

    assert json.loads('{"a": 1, "b": {"a": 2}}', object_pairs_hook=json_object) == {"a": 1, "b": {"a": 2}}
    for text in ('{"a": 1, "a": 1}', '{"b": {"c": 1, "c": 2}}', '[{"a": 1}, {"d": 1, "d": 2}]'):
        with pytest.raises(InputError, match=r"holds the key '[acd]' twice; .*drops the first"):
            json.loads(text, object_pairs_hook=json_object)
