# Two entry points for a fresh machine: `make run` (set up + main job) and `make test` (set up + tests).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# MuJoCo renders offscreen through EGL (Mesa) unless the caller chose another backend (osmesa, glfw).
MUJOCO_GL ?= egl
export MUJOCO_GL
# One BLAS thread per process: the 3 x 3 and n x 3 products of the filters are slower threaded, and the test
# workers (pytest -n 2) would fight over the two cores.
OPENBLAS_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS

.PHONY: setup run test lint lock bench rounds

setup: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

run: setup
	$(BIN)/uavgnc mission ldc2021 --seed 0

test: setup
	$(BIN)/python -m pytest -n 2 -q

lint: setup
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/lint-imports

lock:
	$(BIN)/python -m pip install --quiet uv
	$(BIN)/uv pip compile pyproject.toml --extra dev --extra bench -o requirements.lock --python-version 3.11

bench: setup
	$(BIN)/python benchmarks/sim_speed.py

# Issue 12's acceptance: four full LDC 2021 rounds on the built-in arena and on the two arena files of
# examples/arenas (fast perception, two processes); prints the score sheets and the checks, exit 1 on a failure.
rounds: setup
	$(BIN)/python benchmarks/ldc2021_rounds.py --rounds 4 --jobs 2
