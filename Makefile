# Two commands for a new user:  `make demo` (set up and run the main job), `make test`.
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV ?= .venv
BIN := $(VENV)/bin
# DVC stages call `kedro`: put the project's environment first on the PATH
export PATH := $(abspath $(BIN)):$(PATH)
export KEDRO_DISABLE_TELEMETRY := true
export MUJOCO_GL ?= egl

.PHONY: setup system-deps demo test test-fast lint mlflow-ui mlflow-server mlflow-server-stop viz clean

setup: system-deps $(VENV)/.installed

system-deps:
	@scripts/install_system_deps.sh

$(VENV)/.installed: pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info[:2] == (3, 11), "cbet-pipeline needs Python 3.11, found " + sys.version.split()[0]'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[dev]"
	@touch $@

DATASET ?= blockpush
# the stage the main job ends with: the fork road's main job is the visual chain (the paper's CARLA experiment)
DEMO_STAGE = $(if $(filter fork kitchen_visual,$(DATASET)),evaluate_visual,evaluate)

demo: setup  ## the main job through DVC, then print the results; DATASET=kitchen for the kitchen, DATASET=fork or kitchen_visual for a visual chain (the fork road, the paper's kitchen from two cameras)
	$(BIN)/dvc repro $(DEMO_STAGE)@$(DATASET)
	$(BIN)/python -m cbet_pipeline.report --dataset $(DATASET)

test: setup
	$(BIN)/python -m pytest -n 2 --dist loadgroup --no-loadscope-reorder  # two workers (the cores), in collection order: tests/conftest.py puts the tiny project's readers last, and it builds beside the others

test-fast: setup  ## the edit loop: unit tests only, without the integration and slow ones (make test runs all)
	$(BIN)/python -m pytest -n 2 -m "not integration and not slow"

lint: setup  ## ruff, and the import-layer contract of pyproject.toml
	$(BIN)/ruff check src tests scripts studies benchmarks
	$(BIN)/ruff format --check src tests scripts studies benchmarks
	$(BIN)/lint-imports

mlflow-ui: setup
	$(BIN)/mlflow ui --backend-store-uri sqlite:///mlflow.db

mlflow-server: setup  ## a shared MLflow server on http://127.0.0.1:5000 (PostgreSQL, proxied artifacts, all under data/mlflow-server; MLFLOW_HOST, MLFLOW_PORT); `kedro run --env server` logs to it
	@scripts/mlflow_server.sh start

mlflow-server-stop:  ## stops the server of `make mlflow-server` started from another shell (Ctrl-C there does the same)
	@scripts/mlflow_server.sh stop

viz: setup  ## the pipelines' graph in Kedro-Viz on http://127.0.0.1:4141 (VIZ_FLAGS, e.g. "--pipeline train")
	$(BIN)/kedro viz run --host 127.0.0.1 --port 4141 --no-browser $(VIZ_FLAGS)

clean:  ## the pipelines' data; not the MLflow server's database and artifacts (data/mlflow-server)
	find data -mindepth 2 -maxdepth 2 ! -name .gitkeep ! -path data/mlflow-server/\* -exec rm -rf {} +
