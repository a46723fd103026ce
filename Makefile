# Quick start: `make demo` runs the main mission, `make test` runs lint and the tests.
# Each target bootstraps a local virtual environment in .venv.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow lint format clean

$(STAMP): pyproject.toml
	@echo "== creating $(VENV) and installing encircle (pip install -e '.[dev]'): numpy, scipy,"
	@echo "   OpenCV, shapely, pydantic, typer, rich, matplotlib, foxglove-sdk, mcap, and the dev"
	@echo "   tools pytest, pytest-xdist, hypothesis, ruff, mypy, dask, ray, cyclonedds, rosbags; two"
	@echo "   minutes on a fresh machine"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $(STAMP)
	@echo "== installed; activate with: . $(VENV)/bin/activate"

demo: $(STAMP)
	@echo "== running paper-encircle (sec. 8.3) into runs/demo: figures, GIF, MCAP and a summary"
	$(BIN)/encircle run paper-encircle --out runs/demo --force

lint: $(STAMP)
	$(BIN)/ruff check src tests examples scripts
	$(BIN)/ruff format --check src tests examples scripts
	$(BIN)/mypy

format: $(STAMP)
	$(BIN)/ruff format src tests examples scripts
	$(BIN)/ruff check --fix src tests examples scripts

# the tests on every core (pytest-xdist), within CI's 15 min on two cores; the few marked slow
# (a second seed of a long mission, a full-length mission) run with `make test-slow`
test: lint
	$(BIN)/python -m pytest -n auto --dist worksteal

test-slow: $(STAMP)
	$(BIN)/python -m pytest -n auto --dist worksteal -m slow

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis
