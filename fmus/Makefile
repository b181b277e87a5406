# Builds every FMU in models/ as FMI 2.0 and FMI 3.0 Co-Simulation (.fmu in $(OUT)/fmi2, $(OUT)/fmi3),
# each archive with the binaries of every platform:
#   Linux x86_64      gcc                       binaries/linux64,  binaries/x86_64-linux
#   Windows x86_64    Debian's mingw-w64 gcc    binaries/win64,    binaries/x86_64-windows
#   macOS (11+)       zig cc (PyPI's ziglang)   binaries/darwin64 (x86_64 + arm64 in one file),
#                                               binaries/x86_64-darwin, binaries/aarch64-darwin
#   make -C fmus                      with SUNDIALS from ../build/sundials* (tools/build_sundials.sh)
#   make -C fmus WINDOWS=0 MACOS=0    Linux only (no mingw-w64, no zig needed)
#   make -C fmus SUNDIALS_DIR=/opt/sundials   with your own SUNDIALS >= 6 (static CVODE and ARKODE)
# Every binary links SUNDIALS statically and exports only the fmi2* (fmi3*) functions; the
# DLLs also link libgcc statically and import only Windows system DLLs (KERNEL32, msvcrt), the
# dylibs link only libSystem. The C flags are the same for every platform.
# Each model lists what it links in models/<Name>/sources.mk (SOURCES := ..., paths from here),
# besides its own model.c and the FMI glue, and the mechanism kernel it is written for
# (LINKAGE := mechanism: the folder whose linkage_vars.h its model.c includes, on its include
# path; the kernel's sources are in SOURCES).
# Each FMU carries documentation/index.html (with the platforms and how each is tested) and
# documentation/<Name>_ref.csv, the default experiment's outputs simulated with fmpy at build
# time (tools/make_reference.py).

PYTHON ?= ../.venv/bin/python
BUILD ?= ../build
SUNDIALS_DIR ?= $(BUILD)/sundials
SUNDIALS_WIN64_DIR ?= $(BUILD)/sundials-win64
SUNDIALS_MACOS_PREFIX ?= $(BUILD)/sundials-macos
OUT ?= $(BUILD)/fmus
WINDOWS ?= 1
MACOS ?= 1
MODELS := $(patsubst models/%/model.c,%,$(wildcard models/*/model.c))
WIN64 := $(filter 1 yes true,$(WINDOWS))
MAC := $(filter 1 yes true,$(MACOS))

# the FMI 2.0 / 3.0 headers of the standard, vendored (include/README.md)
FMI_HEADERS := include
SUNDIALS_COMPONENTS := cvode arkode nvecserial sunmatrixdense sunlinsoldense sunnonlinsolnewton \
  sunnonlinsolfixedpoint generic
sundials_libs = $(foreach l,$(SUNDIALS_COMPONENTS),\
  $(firstword $(wildcard $(1)/lib/libsundials_$(l).a $(1)/lib64/libsundials_$(l).a)))
SUNDIALS_LIBS := $(call sundials_libs,$(SUNDIALS_DIR))
# $(call check_sundials,libraries,what,hint): a recipe line that fails unless both integrators are there
check_sundials = @test -n "$(filter %cvode.a,$(1))" -a -n "$(filter %arkode.a,$(1))" || \
  { echo "no static CVODE and ARKODE in $(2) ($(3))"; exit 1; }

CC ?= gcc
CFLAGS ?= -O2
CFLAGS += -std=c11 -Wall -Wextra -Werror -fPIC -fvisibility=hidden
CPPFLAGS += -I$(FMI_HEADERS) -I$(SUNDIALS_DIR)/include
LDLIBS := $(SUNDIALS_LIBS) -lm

# Windows: the same C flags; -static links libgcc (and any other runtime library) into the
# DLL, -s drops the debug sections of mingw's static runtime; no timestamp and a fixed
# preferred image base (not one hashed from the output path) make the DLL reproducible.
WIN64_CC ?= x86_64-w64-mingw32-gcc
WIN64_SUNDIALS_LIBS := $(call sundials_libs,$(SUNDIALS_WIN64_DIR))
WIN64_CPPFLAGS := -I$(FMI_HEADERS) -I$(SUNDIALS_WIN64_DIR)/include
WIN64_LDFLAGS := -shared -static -s -Wl,--exclude-libs,ALL -Wl,--no-insert-timestamp -Wl,--disable-auto-image-base
WIN64_LDLIBS := $(WIN64_SUNDIALS_LIBS) -lm

# macOS: zig's clang for x86_64 and arm64, macOS 11 and later, the same C flags; -s drops the
# debug map (object paths), the install name is the FMU's file name. zig ad-hoc signs the
# arm64 dylibs, as macOS requires. Built and inspected here, never run.
MAC_ARCHS := x86_64 aarch64
MACOS_MIN := 11.0
ifeq ($(origin ZIG),undefined)
ZIG := $(if $(MAC),$(shell $(PYTHON) -c "import os, ziglang; print(os.path.join(os.path.dirname(ziglang.__file__), 'zig'))" 2>/dev/null))
endif
export ZIG_GLOBAL_CACHE_DIR ?= $(abspath $(BUILD))/zig-cache
export ZIG_LOCAL_CACHE_DIR ?= $(abspath $(BUILD))/zig-cache
mac_cc = $(ZIG) cc -target $(1)-macos.$(MACOS_MIN)
mac_libs = $(call sundials_libs,$(SUNDIALS_MACOS_PREFIX)-$(1))

HEADERS := $(wildcard core/*.h linkage/*.h mechanism/*.h control/*.h tests/*.h $(FMI_HEADERS)/*.h) \
  $(if $(GENERIC),$(wildcard generic/*.h) $(GENERIC)/linkage_vars.h)
OBJ := $(OUT)/obj
WOBJ := $(OUT)/obj-win64
MOBJ := $(OUT)/obj-macos

# models/<Name>/sources.mk sets SOURCES and LINKAGE; SOURCES.<Name> and LINKAGE.<Name> keep them
define read_sources
SOURCES :=
LINKAGE :=
$$(if $$(wildcard models/$(1)/sources.mk),,$$(error models/$(1)/sources.mk is missing: list what $(1) links, e.g. SOURCES := core/instance.c))
include models/$(1)/sources.mk
$$(if $$(LINKAGE),$$(if $$(wildcard $$(LINKAGE)/linkage_vars.h),,$$(error models/$(1)/sources.mk: LINKAGE = $$(LINKAGE) has no linkage_vars.h)))
SOURCES.$(1) := $$(SOURCES)
LINKAGE.$(1) := $$(LINKAGE)
endef
$(foreach m,$(MODELS),$(eval $(call read_sources,$(m))))
objects = $(patsubst %.c,$(1)/%.o,$(2))

# GENERIC=<dir> (absolute): every model on the generic kernel (generic/) instead of its own,
# with the tables python -m pipeline.mechanisms generated from a description into <dir>
# (make fmus MECHANISM=configs/mechanisms/<name>.toml at the top does both)
GENERIC ?=
ifneq ($(GENERIC),)
$(if $(wildcard $(GENERIC)/linkage_vars.h $(GENERIC)/tables.c),,$(error GENERIC = $(GENERIC) has no linkage_vars.h and tables.c: run python -m pipeline.mechanisms <file.toml> $(GENERIC)))
GENERIC_SOURCES := generic/generic.c generic/generic_cs.c $(GENERIC)/tables.c
$(foreach m,$(MODELS),$(eval SOURCES.$(m) := $(filter-out $(LINKAGE.$(m))/%,$(SOURCES.$(m))) $(GENERIC_SOURCES)))
$(foreach m,$(MODELS),$(eval LINKAGE.$(m) := $(GENERIC)))
KERNEL_CPPFLAGS := -Igeneric
endif
# the kernel the interface probe (tests/linkage_probe.c) links: the generic one or the five-bar's
PROBE_KERNEL := $(if $(GENERIC),$(GENERIC),mechanism)
PROBE_SOURCES := $(if $(GENERIC),$(GENERIC_SOURCES),mechanism/mechanism.c mechanism/mechanism_cs.c mechanism/params.c)

# the platforms in the archives; a change of WINDOWS or MACOS repackages every FMU
PLATFORMS := linux $(if $(WIN64),win64) $(if $(MAC),macos)
PLATFORMS_STAMP := $(OBJ)/platforms
$(shell mkdir -p $(OBJ) && (echo "$(PLATFORMS)" | cmp -s - $(PLATFORMS_STAMP) || echo "$(PLATFORMS)" > $(PLATFORMS_STAMP)))

.PHONY: all clean check-sundials check-win64 check-macos
.SECONDARY:
.DELETE_ON_ERROR:
all: check-sundials $(if $(WIN64),check-win64) $(if $(MAC),check-macos) \
  $(foreach m,$(MODELS),$(OUT)/fmi2/$(m).fmu $(OUT)/fmi3/$(m).fmu) $(OUT)/bin/linkage_probe \
  $(if $(GENERIC),,$(OUT)/bin/mechanism_probe $(OUT)/bin/cheb_probe $(OUT)/bin/fmu_loop \
    $(OUT)/bin/zd_designs $(OUT)/bin/closed_loop \
    $(OUT)/bin/fmi_run $(if $(WIN64),$(OUT)/bin/fmi_run.exe))

check-sundials:
	$(call check_sundials,$(SUNDIALS_LIBS),SUNDIALS_DIR=$(SUNDIALS_DIR),run tools/build_sundials.sh or set SUNDIALS_DIR)

check-win64:
	@command -v $(WIN64_CC) >/dev/null || { echo "$(WIN64_CC) not found: the FMUs carry a Windows binary by default. Install gcc-mingw-w64-x86-64 (make setup does), or build without Windows with WINDOWS=0"; exit 1; }
	$(call check_sundials,$(WIN64_SUNDIALS_LIBS),SUNDIALS_WIN64_DIR=$(SUNDIALS_WIN64_DIR),run tools/build_sundials.sh PREFIX win64 or build with WINDOWS=0)

check-macos:
	@test -x "$(ZIG)" || { echo "no zig (ZIG=$(ZIG)): the FMUs carry macOS binaries by default. pip install ziglang (make setup does), or build without macOS with MACOS=0"; exit 1; }
	$(call check_sundials,$(call mac_libs,x86_64),$(SUNDIALS_MACOS_PREFIX)-x86_64,run tools/build_sundials.sh PREFIX macos-x86_64 or build with MACOS=0)
	$(call check_sundials,$(call mac_libs,aarch64),$(SUNDIALS_MACOS_PREFIX)-aarch64,run tools/build_sundials.sh PREFIX macos-aarch64 or build with MACOS=0)

$(OBJ)/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(KERNEL_CPPFLAGS) $(MODEL_CPPFLAGS) $(CFLAGS) $(if $(findstring _cs,$<),-fcx-limited-range) -c $< -o $@

$(WOBJ)/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(WIN64_CC) $(WIN64_CPPFLAGS) $(KERNEL_CPPFLAGS) $(MODEL_CPPFLAGS) $(CFLAGS) $(if $(findstring _cs,$<),-fcx-limited-range) -c $< -o $@

# $(call mac_rules,arch)
define mac_rules
$(MOBJ)-$(1)/%.o: %.c $(HEADERS)
	@mkdir -p $$(dir $$@)
	$$(call mac_cc,$(1)) -I$(FMI_HEADERS) -I$(SUNDIALS_MACOS_PREFIX)-$(1)/include $$(KERNEL_CPPFLAGS) $$(MODEL_CPPFLAGS) $$(CFLAGS) $$(if $$(findstring _cs,$$<),-fcx-limited-range) -c $$< -o $$@
endef
$(foreach a,$(MAC_ARCHS),$(eval $(call mac_rules,$(a))))

# $(call model_rules,Name): the model description writer, and every binary of the model
define model_rules
# the model's own source finds its kernel's linkage_vars.h
$(foreach o,$(OBJ) $(WOBJ) $(foreach a,$(MAC_ARCHS),$(MOBJ)-$(a)),$(o)/models/$(1)/model.o): \
  MODEL_CPPFLAGS := $(if $(LINKAGE.$(1)),-I$(LINKAGE.$(1)))

# model description and documentation table come from the model's own variable table
$(OBJ)/$(1)/describe: $(call objects,$(OBJ),models/$(1)/model.c core/describe.c $(SOURCES.$(1))) $(SUNDIALS_LIBS)
	@mkdir -p $$(dir $$@)
	$$(CC) $$(filter %.o,$$^) $$(LDLIBS) -o $$@

$(OBJ)/$(1)/fmi%.so: $(call objects,$(OBJ),models/$(1)/model.c core/fmi%_glue.c $(SOURCES.$(1))) $(SUNDIALS_LIBS)
	@mkdir -p $$(dir $$@)
	$$(CC) -shared -Wl,--exclude-libs,ALL -Wl,-z,defs $$(filter %.o,$$^) $$(LDLIBS) -o $$@

$(WOBJ)/$(1)/fmi%.dll: $(call objects,$(WOBJ),models/$(1)/model.c core/fmi%_glue.c $(SOURCES.$(1))) $(WIN64_SUNDIALS_LIBS)
	@mkdir -p $$(dir $$@)
	$$(WIN64_CC) $$(WIN64_LDFLAGS) $$(filter %.o,$$^) $$(WIN64_LDLIBS) -o $$@

$(foreach a,$(MAC_ARCHS),
$(MOBJ)-$(a)/$(1)/fmi%.dylib: $(call objects,$(MOBJ)-$(a),models/$(1)/model.c core/fmi%_glue.c $(SOURCES.$(1))) $(call mac_libs,$(a))
	@mkdir -p $$(dir $$@)
	$$(call mac_cc,$(a)) -shared -s -Wl,-install_name,@rpath/$(1).dylib $$(filter %.o,$$^) $$(call mac_libs,$(a)) -lm -o $$@
)

# FMI 2 has one macOS folder, darwin64: both architectures in one universal file
$(MOBJ)/$(1)/fmi2.dylib: $(foreach a,$(MAC_ARCHS),$(MOBJ)-$(a)/$(1)/fmi2.dylib) ../tools/lipo.py
	@mkdir -p $$(dir $$@)
	$$(PYTHON) ../tools/lipo.py $$@ $$(filter %.dylib,$$^)

$(OUT)/fmi2/$(1).fmu: $(foreach b,$(call binaries2,$(1)),$(firstword $(subst =, ,$(b)))) $(PACKAGE_DEPS.$(1))
	$$(call package,2,$(1))

$(OUT)/fmi3/$(1).fmu: $(foreach b,$(call binaries3,$(1)),$(firstword $(subst =, ,$(b)))) $(PACKAGE_DEPS.$(1))
	$$(call package,3,$(1))
endef

# what goes into binaries/ of the archive: built file=folder/file name
binaries2 = $(OBJ)/$(1)/fmi2.so=linux64/$(1).so \
  $(if $(WIN64),$(WOBJ)/$(1)/fmi2.dll=win64/$(1).dll) \
  $(if $(MAC),$(MOBJ)/$(1)/fmi2.dylib=darwin64/$(1).dylib)
binaries3 = $(OBJ)/$(1)/fmi3.so=x86_64-linux/$(1).so \
  $(if $(WIN64),$(WOBJ)/$(1)/fmi3.dll=x86_64-windows/$(1).dll) \
  $(if $(MAC),$(foreach a,$(MAC_ARCHS),$(MOBJ)-$(a)/$(1)/fmi3.dylib=$(a)-darwin/$(1).dylib))
# the documentation's prose: the model's own, or the one generated from the description
doc_template = $(if $(GENERIC),$(GENERIC)/documentation/$(1).html,models/$(1)/documentation.html)
$(foreach m,$(MODELS),$(eval PACKAGE_DEPS.$(m) := $(OBJ)/$(m)/describe $(call doc_template,$(m)) \
  ../tools/make_reference.py ../tools/make_documentation.py $(PLATFORMS_STAMP)))

# $(call stage_binary,binaries folder,built file folder/name): one shell command
stage_binary = mkdir -p $(dir $(1)/$(word 2,$(2))) && cp $(word 1,$(2)) $(1)/$(word 2,$(2));

# stage<v>/ is the FMU's tree; it is zipped once without the reference result, simulated,
# and zipped again with documentation/<Name>_ref.csv
# $(call package,version,model)
define package
	@rm -rf $(OBJ)/$(2)/stage$(1) && mkdir -p $(OBJ)/$(2)/stage$(1)/documentation $(dir $@)
	$(foreach b,$(call binaries$(1),$(2)),$(call stage_binary,$(OBJ)/$(2)/stage$(1)/binaries,$(subst =, ,$(b))))
	$(OBJ)/$(2)/describe $(1) > $(OBJ)/$(2)/stage$(1)/modelDescription.xml
	$(PYTHON) ../tools/make_documentation.py $(call doc_template,$(2)) $(OBJ)/$(2)/describe $(OBJ)/$(2)/stage$(1)/documentation/index.html $(OBJ)/$(2)/stage$(1)/binaries
	cd $(OBJ)/$(2)/stage$(1) && rm -f ../noref$(1).fmu && $(abspath $(PYTHON)) -m zipfile -c ../noref$(1).fmu modelDescription.xml binaries documentation
	$(PYTHON) ../tools/make_reference.py $(OBJ)/$(2)/noref$(1).fmu $(OBJ)/$(2)/stage$(1)/documentation/$(2)_ref.csv
	cd $(OBJ)/$(2)/stage$(1) && rm -f $(abspath $@) && $(abspath $(PYTHON)) -m zipfile -c $(abspath $@) modelDescription.xml binaries documentation
endef

$(foreach m,$(MODELS),$(eval $(call model_rules,$(m))))

# test and benchmark helpers: the kernel's numbers as JSON, the Chebyshev paths' errors, the
# raw C loops over the FMI API (the valgrind driver, one design at a time), and the FMI 2/3
# driver of the cross-platform check, for Linux and for Windows (under Wine)
$(OUT)/bin/mechanism_probe: $(OBJ)/tests/mechanism_probe.o $(OBJ)/mechanism/mechanism.o $(OBJ)/mechanism/mechanism_cs.o
	@mkdir -p $(dir $@)
	$(CC) $^ -lm -o $@

# the kernel's numbers through linkage.h only, for holding two kernels against each other
$(OBJ)/tests/linkage_probe.o: MODEL_CPPFLAGS := -I$(PROBE_KERNEL)
$(OUT)/bin/linkage_probe: $(OBJ)/tests/linkage_probe.o $(call objects,$(OBJ),$(PROBE_SOURCES))
	@mkdir -p $(dir $@)
	$(CC) $^ -lm -o $@

$(OUT)/bin/cheb_probe: $(OBJ)/tests/cheb_probe.o $(OBJ)/core/chebyshev.o
	@mkdir -p $(dir $@)
	$(CC) $^ -lm -o $@

$(OUT)/bin/fmu_loop: $(OBJ)/tests/fmu_loop.o
	@mkdir -p $(dir $@)
	$(CC) $^ -ldl -o $@

$(OUT)/bin/zd_designs: $(OBJ)/tests/zd_designs.o
	@mkdir -p $(dir $@)
	$(CC) $^ -ldl -o $@

$(OUT)/bin/closed_loop: $(OBJ)/tests/closed_loop.o
	@mkdir -p $(dir $@)
	$(CC) $^ -ldl -lm -o $@

$(OUT)/bin/fmi_run: $(OBJ)/tests/fmi_run.o
	@mkdir -p $(dir $@)
	$(CC) $^ -ldl -lm -o $@

$(OUT)/bin/fmi_run.exe: $(WOBJ)/tests/fmi_run.o
	@mkdir -p $(dir $@)
	$(WIN64_CC) -static -s -Wl,--no-insert-timestamp $^ -lm -o $@

clean:
	rm -rf $(OUT)
