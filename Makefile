# Set-up is automatic: the first `make run` or `make test` creates .venv, installs the
# pinned requirements and the package itself (a real install, so the ament index and
# share/fmfc_ros/config exist as after colcon), and reinstalls when sources change.
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
SOURCES := $(shell find fmfc_ros sim_node config resource -type f -not -path '*/__pycache__/*') \
           setup.py setup.cfg package.xml
# DDS stays on this machine unless the caller chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export AMENT_PREFIX_PATH := $(abspath $(VENV))$(if $(AMENT_PREFIX_PATH),:$(AMENT_PREFIX_PATH))

.PHONY: run test bench install clean
run: $(VENV)/.installed
	$(BIN)/fmfc launch --controller fipd --trajectory square --scenario nominal

# Two workers (pytest-xdist), one per core (a run on 2026-12-22 kept 1.6 of the 2 cores
# busy on average). `make test PYTEST_WORKERS=0` runs it in one process.
PYTEST_WORKERS ?= 2
test: $(VENV)/.installed
	# The tests start their subprocesses from this tree (`python -m fmfc_ros.cli`), and with
	# PYTHONDONTWRITEBYTECODE=1 set here nothing would ever compile it: every one of them
	# would compile what it imports again.
	$(BIN)/python -m compileall -q fmfc_ros sim_node test conftest.py
	# The same for this tree's numba kernels (their cache sits beside the sources, apart
	# from the installed copy's): compiled once here, not by the first tests at once.
	$(BIN)/python -m fmfc_ros.warm
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) $(PYTEST_ARGS)

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/run_all.py

install: $(VENV)/.installed

$(VENV)/.requirements: requirements.txt constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	# Byte-compiled at install (pip's default), and it must stay so: this environment sets
	# PYTHONDONTWRITEBYTECODE=1, so nothing is compiled later and, installed with
	# --no-compile, every process recompiled all it imported (a fresh-clone suite run took
	# 2266 s instead of 1386 s).
	$(BIN)/pip install --quiet -r requirements.txt -c constraints.txt
	touch $@

$(VENV)/.installed: $(VENV)/.requirements $(SOURCES)
	rm -rf build *.egg-info
	$(BIN)/pip install --quiet --no-deps --no-build-isolation --force-reinstall .
	rm -rf build *.egg-info
	# Compile every numba kernel of the installed package into its cache, so that the
	# first run is no slower than the next (run outside the source tree to import it).
	cd / && $(abspath $(BIN))/python -m fmfc_ros.warm
	touch $@

clean:
	rm -rf $(VENV) build install log *.egg-info
