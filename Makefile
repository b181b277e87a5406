# Synergistic structure-control design: one target per study.
#   make demo     set up (idempotent), build the FMUs, run the main job on its default config
#   make test     set up, build, run the whole test suite
# SUNDIALS_DIR=/path/to/sundials uses your own SUNDIALS (>= 6, static CVODE and ARKODE) instead
# of building them into build/sundials.
# WINDOWS=0 leaves the Windows binaries out of the FMUs (no mingw-w64, no Wine; the Windows
# tests skip), MACOS=0 the macOS ones (no zig); WINDOWS=0 MACOS=0 builds Linux only.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BUILD := build
SUNDIALS_DIR ?= $(abspath $(BUILD)/sundials)
SUNDIALS_WIN64_DIR ?= $(abspath $(BUILD)/sundials-win64)
SUNDIALS_MACOS_PREFIX ?= $(abspath $(BUILD)/sundials-macos)
WINDOWS ?= 1
MACOS ?= 1
WIN64 := $(filter 1 yes true,$(WINDOWS))
MAC := $(filter 1 yes true,$(MACOS))
APT_PACKAGES := build-essential cmake ninja-build dpkg-dev libtbb12 valgrind chromium chromium-driver
# the Windows cross compiler and Wine (64-bit only: wine64 alone runs 64-bit programs in a
# 64-bit prefix), without their recommendations (the 32-bit Wine and ~80 desktop libraries)
APT_WINDOWS_PACKAGES := $(if $(WIN64),gcc-mingw-w64-x86-64 wine64)
# CONFIG=path/to/your.toml runs a study target on your config instead of its default one
CONFIG ?=
RESUME ?= 0
RESUME_FLAG := $(if $(filter 1 yes true,$(RESUME)),--resume,)

.PHONY: setup system-packages python-env sundials fmus mechanism-fmus cosim demo test bench lint valgrind \
        study-stiffness study-geometry pareto pareto-reference pareto-torque codesign stabilize crosscheck \
        pendubot clean

setup: system-packages python-env sundials

# Debian packages: compilers, CMake/Ninja for SUNDIALS, valgrind for the leak check, libtbb12
# for the second co-simulation engine, chromium and chromium-driver for the browser test of
# the Pareto front page, mingw-w64 and Wine for the Windows binaries and their test. Skipped
# when already present.
system-packages:
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	lean=$$(for p in $(APT_WINDOWS_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing$$lean" ]; then \
	  echo "installing Debian packages:" $$missing $$lean; \
	  apt-get update -qq; \
	fi; \
	if [ -n "$$missing" ]; then \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	fi; \
	if [ -n "$$lean" ]; then \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$lean >/dev/null; \
	fi

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev,dask]'
	touch $@

# zig's C compiler for the macOS binaries (the ziglang wheel: zig itself, from PyPI)
$(VENV)/.installed-macos: $(VENV)/.installed
	$(PY) -m pip install -q -e '.[macos]'
	touch $@

python-env: $(VENV)/.installed $(if $(MAC),$(VENV)/.installed-macos)

# build/sundials (Linux), build/sundials-win64 (Windows), build/sundials-macos-{x86_64,aarch64}
# (macOS), unless you bring your own
sundials: system-packages python-env
	@if [ "$(SUNDIALS_DIR)" = "$(abspath $(BUILD)/sundials)" ]; then bash tools/build_sundials.sh $(SUNDIALS_DIR) linux; fi
	@if [ -n "$(WIN64)" ] && [ "$(SUNDIALS_WIN64_DIR)" = "$(abspath $(BUILD)/sundials-win64)" ]; then \
	  bash tools/build_sundials.sh $(SUNDIALS_WIN64_DIR) win64; fi
	@if [ -n "$(MAC)" ] && [ "$(SUNDIALS_MACOS_PREFIX)" = "$(abspath $(BUILD)/sundials-macos)" ]; then \
	  export ZIG=$$($(PY) -c "import os, ziglang; print(os.path.join(os.path.dirname(ziglang.__file__), 'zig'))") \
	    ZIG_GLOBAL_CACHE_DIR=$(abspath $(BUILD))/zig-cache ZIG_LOCAL_CACHE_DIR=$(abspath $(BUILD))/zig-cache; \
	  for arch in x86_64 aarch64; do \
	    bash tools/build_sundials.sh $(SUNDIALS_MACOS_PREFIX)-$$arch macos-$$arch || exit 1; done; fi

FMU_MAKE = $(MAKE) -C fmus PYTHON=$(abspath $(PY)) SUNDIALS_DIR=$(SUNDIALS_DIR) \
	  SUNDIALS_WIN64_DIR=$(SUNDIALS_WIN64_DIR) SUNDIALS_MACOS_PREFIX=$(SUNDIALS_MACOS_PREFIX) \
	  WINDOWS=$(if $(WIN64),1,0) MACOS=$(if $(MAC),1,0)
# $(call mechanism_fmus,configs/mechanisms/<name>.toml): validate the description, generate the
# generic kernel's tables into build/mechanisms/<name>, build the three FMUs on them into
# build/fmus/<name>/fmi2 and fmi3
mechanism_name = $(basename $(notdir $(1)))
define mechanism_fmus
	$(PY) -m pipeline.mechanisms $(1) $(BUILD)/mechanisms/$(call mechanism_name,$(1))
	$(FMU_MAKE) GENERIC=$(abspath $(BUILD)/mechanisms/$(call mechanism_name,$(1))) \
	  OUT=$(abspath $(BUILD)/fmus/$(call mechanism_name,$(1)))
endef

# MECHANISM=configs/mechanisms/<name>.toml builds that mechanism's FMUs instead of the
# five-bar's on its hand-written kernel
fmus: setup
	$(if $(MECHANISM),$(call mechanism_fmus,$(MECHANISM)),$(FMU_MAKE) OUT=$(abspath $(BUILD)/fmus))

# the FMUs of the descriptions the tests use (make test)
mechanism-fmus: setup
	$(call mechanism_fmus,configs/mechanisms/pendubot.toml)
	$(call mechanism_fmus,configs/mechanisms/fivebar.toml)

# the C step loop of the co-simulation master (pipeline/cosim/fast_loop.py's FastMaster); it
# calls the FMUs through the functions fmpy loaded, so it links nothing
COSIM_CFLAGS := -O2 -std=c11 -Wall -Wextra -Werror -fPIC -fvisibility=hidden -ffp-contract=off
cosim: $(BUILD)/cosim/libfast_loop.so

$(BUILD)/cosim/libfast_loop.so: pipeline/cosim/fast_loop.c
	@mkdir -p $(@D)
	$(CC) $(COSIM_CFLAGS) -shared -o $@ $<

demo: fmus cosim
	$(PY) -m pipeline demo --config configs/demo.toml

test: fmus mechanism-fmus cosim
	$(PY) -m ruff check pipeline tests tools
	SYNERGY_WINDOWS=$(if $(WIN64),1,0) SYNERGY_MACOS=$(if $(MAC),1,0) $(PY) -m pytest tests

bench: fmus cosim
	$(PY) tools/bench.py

valgrind: fmus
	bash tools/valgrind_check.sh
	bash tools/valgrind_stabilizer.sh
	bash tools/valgrind_mechanism.sh
	bash tools/valgrind_closed_loop.sh

study-stiffness: fmus
	$(PY) -m pipeline stiffness --config $(or $(CONFIG),configs/stiffness.toml) $(RESUME_FLAG)

study-geometry: fmus
	$(PY) -m pipeline geometry --config $(or $(CONFIG),configs/geometry.toml) $(RESUME_FLAG)

pareto: fmus
	$(PY) -m pipeline pareto --config $(or $(CONFIG),configs/pareto.toml) $(RESUME_FLAG)

# the best-known front the default Pareto study is tested against (tests/support/data), and the
# default study over 5 seeds against it (results/pareto_reference): long, not part of CI
pareto-reference: fmus
	$(PY) tools/pareto_reference.py

# the default front with and without a peak-torque limit (TAU_MAX [N m], default 0.07)
pareto-torque: fmus
	$(PY) tools/pareto_torque_limit.py $(if $(TAU_MAX),--tau-max $(TAU_MAX))

# the closed-loop co-design: structure and controller weights together, plant + controller
# FMUs co-simulated under perturbed plants and an actuator limit (starts from results/pareto)
codesign: fmus cosim
	$(PY) -m pipeline codesign --config $(or $(CONFIG),configs/codesign.toml) $(RESUME_FLAG)

stabilize: fmus
	$(PY) -m pipeline stabilize --config $(or $(CONFIG),configs/stabilize.toml)

# the spring pendubot (docs/pendubot.md): its FMUs from its description, then its cost map and
# J1 optimum, its Pareto front, the closed loop at the J1 optimum and the closed-loop
# co-design from that front (results/pendubot_*)
pendubot: setup cosim
	$(MAKE) fmus MECHANISM=configs/mechanisms/pendubot.toml
	$(PY) -m pipeline stiffness --config configs/pendubot_stiffness.toml
	$(PY) -m pipeline pareto --config configs/pendubot_pareto.toml $(RESUME_FLAG)
	$(PY) -m pipeline stabilize --config configs/pendubot_stabilize.toml
	$(PY) -m pipeline codesign --config configs/pendubot_codesign.toml $(RESUME_FLAG)

crosscheck: fmus
	$(PY) -m pipeline crosscheck --config $(or $(CONFIG),configs/crosscheck.toml)

clean:
	rm -rf $(BUILD) results
