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
	# would compile what it imports again. (Its numba kernels are compiled at install.)
	$(BIN)/python -m compileall -q -j 0 fmfc_ros sim_node test conftest.py
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) $(PYTEST_ARGS)

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/run_all.py

install: $(VENV)/.installed

$(VENV)/.requirements: requirements.txt constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	# Byte-compiled at install, and it must stay so: this environment sets
	# PYTHONDONTWRITEBYTECODE=1, so nothing is compiled later and, left uncompiled, every
	# process recompiled all it imported (a fresh-clone suite run took 2266 s instead of
	# 1386 s). compileall does it on every core, pip one file after the other (this step
	# took 66.6 s with pip's compiling, 49.8 s so; 2026-12-22).
	$(BIN)/pip install --quiet --no-compile -r requirements.txt -c constraints.txt
	$(BIN)/python -m compileall -q -j 0 "$$($(BIN)/python -c 'import sysconfig; print(sysconfig.get_path("purelib"))')"
	touch $@

$(VENV)/.installed: $(VENV)/.requirements $(SOURCES)
	rm -rf build *.egg-info
	$(BIN)/pip install --quiet --no-deps --no-build-isolation --force-reinstall .
	rm -rf build *.egg-info
	# Compile every numba kernel into its cache, for both copies at once (one per core):
	# the installed package's (run outside the source tree to import it), so that the first
	# run is no slower than the next, and this tree's (its cache sits beside the sources;
	# the tests start their processes from here), so that the first tests do not all
	# compile them at once.
	(cd / && exec $(abspath $(BIN))/python -m fmfc_ros.engine.precompile) & installed=$$!; \
	    $(BIN)/python -m fmfc_ros.engine.precompile && wait $$installed
	touch $@

clean:
	rm -rf $(VENV) build install log *.egg-info
