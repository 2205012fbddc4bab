# mvrec — the two commands a new user runs: `make demo` and `make test`.
# Each creates .venv, installs what is missing (Python packages, and the system library
# libusb-1.0-0 that Open3D's wheel links against), then does its job.

PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3 2>/dev/null)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.mvrec-installed

.PHONY: demo test lint bench clean sysdeps

demo: $(STAMP)
	$(BIN)/mvrec demo

test: $(STAMP) lint
	$(BIN)/python -m pytest
	@# The docstring examples (STYLE §10), a few seconds: they are documentation users copy.
	$(BIN)/python -m pytest -q --doctest-modules src/mvrec
	@# Validation must not rely on `assert` (STYLE §5): the fast unit tests again under -OO.
	PYTHONOPTIMIZE=2 $(BIN)/python -m pytest -q -p no:cacheprovider -W ignore::pytest.PytestConfigWarning \
		-m "not slow" tests/geometry tests/data tests/fusion tests/perception

lint: $(STAMP)
	$(BIN)/ruff check src tests
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/mvrec bench sim --json out/bench/sim.json

sysdeps:
	@sh scripts/sysdeps.sh "$(PYTHON)"

$(STAMP): pyproject.toml scripts/sysdeps.sh
	@sh scripts/sysdeps.sh "$(PYTHON)"
	@test -x $(BIN)/python || "$(PYTHON)" -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,lint]'
	@touch $(STAMP)

clean:
	rm -rf $(VENV) out build src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
