# mobman_ros: one venv, built from requirements.txt, and the commands that use it.
#   make demo   - the main command (see README.md)
#   make test   - ruff, then the whole pytest suite (fast and integration tests)
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := test

VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip --disable-pip-version-check
STAMP := $(VENV)/.installed

# ROS environment for every recipe (see shared notes ros2-pip.md sections 1 and 5):
# discovery stays on this machine, logs stay in the tree, and the only RMW is the default one.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_LOG_DIR := $(CURDIR)/.ros_log
unexport ROS_LOCALHOST_ONLY RMW_IMPLEMENTATION
# One BLAS thread: a numpy worker thread must not starve the rclpy executor of the 2 cores.
export OPENBLAS_NUM_THREADS := 1

.PHONY: venv test test-fast test-repeat lint demo bench stress clean

# The venv is rebuilt when the pins or the package metadata change. `pip install -e .` gives
# the importable package and the console scripts but NOT the share/ data_files (PEP 660), so
# code and tests read config/ from the source tree; `pip install .` or colcon install share/.
$(STAMP): requirements.txt setup.py setup.cfg package.xml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PIP) install -q -r requirements.txt
	$(PIP) install -q --no-deps -e .
	touch $@

venv: $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

test: lint
	$(PY) -m pytest -q test/

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not integration and not stress" test/

# `make test` N times on a fresh clone of the committed HEAD, one core kept busy by a CPU
# hog (test/repeat.sh): one line per run, then "K of N passed"; fails if any run failed.
N ?= 5
test-repeat:
	bash test/repeat.sh $(N)

# The main job: planner, fake robot and recorder on the paper's obstacle scenario, with a
# replan mid-execution, ending with a bag in runs/ and its review (README, "The demo").
demo: $(STAMP)
	$(PY) -m mobman_ros.demo

# Issue 5's table (bench/, about 4 minutes; the first run also fills runs/bench/best_known.json):
# bench-only libraries (Pinocchio, cma, DEAP) go into the same venv, held to the project's pins.
bench: $(STAMP)
	$(PIP) install -q -r bench/requirements.txt -c requirements.txt
	$(PY) -m bench

# -m stress overrides the default "-m 'not stress'" in pyproject.toml; exit 5 = none collected yet.
stress: $(STAMP)
	rm -rf runs/stress
	status=0; \
	$(PY) -m pytest -q -m stress test/ || status=$$?; \
	MOBMAN_PROPERTY_PROFILE=thorough $(PY) -m pytest -q test/properties || status=$$?; \
	$(PY) test/stress/report.py runs/stress; \
	[ $$status -eq 0 ] || [ $$status -eq 5 ]

# Keeps $(VENV): other work in this tree uses it. `rm -rf .venv` to rebuild it from scratch.
clean:
	rm -rf .ros_log build install log dist .pytest_cache .ruff_cache .hypothesis *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +
