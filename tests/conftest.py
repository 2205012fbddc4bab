"""Shared fixtures: where the real data lives, and the rule for when it is missing."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def _data_root() -> Path:
    env = os.environ.get("MVREC_DATA")
    return Path(env) if env else (REPO_ROOT / ".." / "shared" / "data").resolve()


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """``../shared/data`` (or ``$MVREC_DATA``).

    Missing data is a skip for users, but a failure when ``MVREC_REQUIRE_DATA=1`` (CI).
    """
    root = _data_root()
    if not root.is_dir():
        msg = f"real data not found at {root}; set MVREC_DATA to the folder holding shared/data"
        if os.environ.get("MVREC_REQUIRE_DATA") == "1":
            pytest.fail(msg + " (MVREC_REQUIRE_DATA=1, so this is a failure)")
        pytest.skip(msg)
    return root


@pytest.fixture()
def rng():
    import numpy as np

    return np.random.default_rng(12345)
