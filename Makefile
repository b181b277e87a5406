# Synergistic structure-control design: one target per study.
#   make demo     set up (idempotent), build the FMUs, run the main job on its default config
#   make test     set up, build, run the whole test suite
# SUNDIALS_DIR=/path/to/sundials uses your own SUNDIALS (>= 6, static libraries) instead of
# building CVODE into build/sundials.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BUILD := build
SUNDIALS_DIR ?= $(abspath $(BUILD)/sundials)
APT_PACKAGES := build-essential cmake ninja-build dpkg-dev libtbb12 valgrind chromium chromium-driver
RESUME ?= 0
RESUME_FLAG := $(if $(filter 1 yes true,$(RESUME)),--resume,)

.PHONY: setup system-packages python-env sundials fmus demo test bench lint valgrind \
        study-stiffness study-geometry pareto stabilize crosscheck clean

setup: system-packages python-env sundials

# Debian packages: compilers, CMake/Ninja for CVODE, valgrind for the leak check, libtbb12
# for the second co-simulation engine, chromium and chromium-driver for the browser test of
# the Pareto front page. Skipped when already present.
system-packages:
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages: $$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	fi

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev,dask]'
	touch $@

python-env: $(VENV)/.installed

sundials: system-packages
	@if [ "$(SUNDIALS_DIR)" = "$(abspath $(BUILD)/sundials)" ]; then bash tools/build_sundials.sh $(SUNDIALS_DIR); fi

fmus: setup
	$(MAKE) -C fmus PYTHON=$(abspath $(PY)) SUNDIALS_DIR=$(SUNDIALS_DIR) OUT=$(abspath $(BUILD)/fmus)

demo: fmus
	$(PY) -m pipeline demo --config configs/demo.toml

test: fmus
	$(PY) -m ruff check pipeline tests tools
	$(PY) -m pytest tests

bench: fmus
	$(PY) tools/bench.py

valgrind: fmus
	bash tools/valgrind_check.sh
	bash tools/valgrind_stabilizer.sh

study-stiffness: fmus
	$(PY) -m pipeline stiffness --config configs/stiffness.toml $(RESUME_FLAG)

study-geometry: fmus
	$(PY) -m pipeline geometry --config configs/geometry.toml $(RESUME_FLAG)

pareto: fmus
	$(PY) -m pipeline pareto --config configs/pareto.toml $(RESUME_FLAG)

stabilize: fmus
	$(PY) -m pipeline stabilize --config configs/stabilize.toml

crosscheck: fmus
	$(PY) -m pipeline crosscheck --config configs/crosscheck.toml

clean:
	rm -rf $(BUILD) results
